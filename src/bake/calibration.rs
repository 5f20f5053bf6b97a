//! `auto`'s coefficients, measured on this machine the first time `auto` has to choose
//! between the bakers on a software device, and kept beside the pipeline cache
//! ([`crate::env::cache_dir`], `auto-<device>-<threads>t.json`).
//!
//! The cost model ([`super::auto`]) counts work in units: lattice points × directions
//! for the ray tracer, triangles drawn × views and framebuffer pixels for texel mapping.
//! How the units combine was fitted on the shipped scenes on the development VM
//! (`bash benches/auto.sh`); what one unit costs depends on the machine (cores, their
//! speed, the driver), so it is measured: four small bakes of synthetic terrains, each
//! twice (about 1.5 s in all on the 2-core development VM), one for the ray tracer and
//! three for the rasteriser (one almost empty for its fixed cost, one heavy in
//! triangles, one heavy in pixels), each against its time on the development VM. A file
//! from another model version, device or thread count is measured again.

use super::{Backend, BakeOptions};
use crate::error::{Error, Result};
use crate::gpu::Context;
use crate::progress::NoProgress;
use crate::scene::Scene;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Bumped whenever the units the model counts change: a stored file of another
/// version is measured again.
const MODEL_VERSION: u32 = 3;

/// What one unit of work costs on this machine.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Coefficients {
    /// Milliseconds of one thread per cpu unit (a lattice point and direction).
    pub cpu_ms_per_point: f64,
    /// Milliseconds per triangle drawn in one light view.
    pub vulkan_ms_per_triangle: f64,
    /// Milliseconds per framebuffer pixel counted.
    pub vulkan_ms_per_pixel: f64,
    /// Milliseconds per view and lumel (host work per view that grows with the map).
    pub vulkan_ms_per_view_lumel: f64,
    /// Milliseconds every Vulkan bake costs besides its draws (pipelines, buffers).
    pub vulkan_fixed_ms: f64,
}

impl Coefficients {
    /// Fitted on the 2-core development VM (lavapipe, 2 threads; `bash
    /// benches/auto.sh`, two runs, 2026-12-21: every shipped scene at 256², `normal`,
    /// and a generated 1024² heightmap, each time the geometric mean of the runs; the
    /// worst predicted / measured of the fit 1.32× for the cpu and 1.15× for Vulkan,
    /// each coefficient the one that minimised it); what `auto` uses where nothing can
    /// be measured, and what calibration scales.
    pub const DEVELOPMENT: Coefficients = Coefficients {
        cpu_ms_per_point: 5.27e-4,
        vulkan_ms_per_triangle: 1.65e-4,
        vulkan_ms_per_pixel: 4.5e-5,
        vulkan_ms_per_view_lumel: 1.4e-4,
        vulkan_fixed_ms: 80.0,
    };

    /// How much faster (< 1) or slower this machine's host is than the development
    /// VM's, for host-side work the model does not calibrate alone (the Vulkan baker's
    /// lamp term).
    pub fn host_scale(&self) -> f64 {
        self.cpu_ms_per_point / Self::DEVELOPMENT.cpu_ms_per_point
    }
}

/// Where the coefficients came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    /// Read from the cache folder.
    Stored,
    /// Measured by this run (and stored where the cache folder allows).
    Measured,
    /// The development VM's: the calibration could not run.
    Development,
}

impl Source {
    /// The `--stats` word.
    pub fn name(self) -> &'static str {
        match self {
            Source::Stored => "stored",
            Source::Measured => "measured",
            Source::Development => "development",
        }
    }
}

/// The calibration `auto` works with.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// Unit costs.
    pub coefficients: Coefficients,
    /// Where they came from.
    pub source: Source,
    /// Milliseconds measuring them took (0 when stored).
    pub measured_in_ms: f64,
    /// Why the development coefficients answer, where measuring failed.
    pub failure: Option<String>,
}

impl Calibration {
    /// The development VM's coefficients, with why they answer (None: nothing asked
    /// for a measurement).
    pub fn development(failure: Option<String>) -> Calibration {
        Calibration {
            coefficients: Coefficients::DEVELOPMENT,
            source: Source::Development,
            measured_in_ms: 0.0,
            failure,
        }
    }
}

/// The file as stored.
#[derive(Debug, Serialize, Deserialize)]
struct Stored {
    model: u32,
    device: String,
    threads: usize,
    coefficients: Coefficients,
    /// The calibration bakes' measured milliseconds, for whoever reads the file.
    measured_ms: [f64; 4],
}

/// The coefficients for `ctx`'s device at this run's thread count: stored ones when a
/// file of this model version is there, else measured now and stored.
pub fn for_context(ctx: &Context) -> Calibration {
    let threads = rayon::current_num_threads();
    let path = stored_path(ctx, threads);
    if let Some(stored) = path
        .as_deref()
        .and_then(|p| read(p, &ctx.info.name, threads))
    {
        return Calibration {
            coefficients: stored,
            source: Source::Stored,
            measured_in_ms: 0.0,
            failure: None,
        };
    }
    let t = Instant::now();
    match measure(ctx) {
        Ok((coefficients, measured_ms)) => {
            if let Some(p) = &path {
                let stored = Stored {
                    model: MODEL_VERSION,
                    device: ctx.info.name.clone(),
                    threads,
                    coefficients,
                    measured_ms,
                };
                write(p, &stored);
            }
            Calibration {
                coefficients,
                source: Source::Measured,
                measured_in_ms: crate::progress::ms_since(t),
                failure: None,
            }
        }
        Err(e) => Calibration::development(Some(e.to_string())),
    }
}

/// Where `ctx`'s device keeps its calibration for `threads` threads.
fn stored_path(ctx: &Context, threads: usize) -> Option<PathBuf> {
    crate::env::cache_dir()
        .map(|d| d.join(format!("auto-{}-{threads}t.json", ctx.info.cache_key())))
}

/// How far a stored calibration's prediction may be from the bake it chose before the
/// calibration is measured again: the promise `auto` keeps (docs/benchmarks.md).
pub const STALE_RATIO: f64 = 1.5;

/// Bakes shorter than this say little about the coefficients (fixed costs and noise:
/// the test suite's 32² bakes) and never make a calibration stale.
pub const STALE_MIN_MS: f64 = 1000.0;

/// After a bake that `auto` chose with a stored calibration: when it took `measured`
/// ms (at least [`STALE_MIN_MS`]) against `predicted`, more than [`STALE_RATIO`] either
/// way, the stored file is removed so that the next `auto` measures this machine
/// again, and the line saying so comes back. This machine's speed drifts (the development VM's by 2× within hours:
/// village's Vulkan bake was predicted at 2.29× its time by a calibration stored that
/// morning, at 0.94× by one measured then, `bash benches/auto.sh`), and a new release's
/// bakers may cost otherwise than the one that measured it.
pub fn forget_if_stale(ctx: &Context, predicted: f64, measured: f64) -> Option<String> {
    let path = stored_path(ctx, rayon::current_num_threads())?;
    forget_stale(&path, predicted, measured)
}

fn forget_stale(path: &Path, predicted: f64, measured: f64) -> Option<String> {
    let ratio = predicted / measured;
    let stale = measured >= STALE_MIN_MS
        && ratio.is_finite()
        && !(1.0 / STALE_RATIO..=STALE_RATIO).contains(&ratio);
    if !stale || std::fs::remove_file(path).is_err() {
        return None;
    }
    Some(format!(
        "auto: this bake took {measured:.0} ms against {predicted:.0} predicted ({ratio:.2}×); the stored calibration ({}) is measured again at the next auto bake",
        path.display()
    ))
}

/// A stored file's coefficients if it is this model's, device's and thread count's and
/// every coefficient is a positive number.
fn read(path: &Path, device: &str, threads: usize) -> Option<Coefficients> {
    let s: Stored = serde_json::from_str(&std::fs::read_to_string(path).ok()?).ok()?;
    let c = s.coefficients;
    let positive = [
        c.cpu_ms_per_point,
        c.vulkan_ms_per_triangle,
        c.vulkan_ms_per_pixel,
        c.vulkan_ms_per_view_lumel,
        c.vulkan_fixed_ms,
    ]
    .iter()
    .all(|v| v.is_finite() && *v > 0.0);
    (s.model == MODEL_VERSION && s.device == device && s.threads == threads && positive)
        .then_some(c)
}

/// Writes beside and renames, so that two bakes calibrating at once leave one whole
/// file; a folder that cannot be written only means measuring again next time.
fn write(path: &Path, stored: &Stored) {
    let Some(dir) = path.parent() else { return };
    let Ok(text) = serde_json::to_string_pretty(stored) else {
        return;
    };
    let tmp = dir.join(format!(".auto-{}.tmp", std::process::id()));
    let ok = std::fs::create_dir_all(dir).is_ok() && std::fs::write(&tmp, text).is_ok();
    if !ok || std::fs::rename(&tmp, path).is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
}

/// One calibration bake: a synthetic terrain of `cells`² cells and `lumels`² lumels at
/// `quality`, with a sun and a sky of `sky` directions (0: the sun alone; None: the
/// quality's own sky).
struct Probe {
    cells: u32,
    lumels: u32,
    quality: crate::quality::Quality,
    sky: Option<u32>,
}

/// The ray tracer's probe, then the rasteriser's: almost nothing (its fixed cost),
/// many triangles on few lumels, many pixels over few triangles. Each is 0.1–0.3 s on
/// the development VM.
const PROBES: [Probe; 4] = [
    // A lumel a cell, as the shipped scenes have it (a lumel over many cells grows
    // the adaptive lattice: 48² lumels over 128² cells cost 0.85 s).
    Probe {
        cells: 96,
        lumels: 96,
        quality: crate::quality::Quality::Normal,
        sky: None,
    },
    Probe {
        cells: 8,
        lumels: 8,
        quality: crate::quality::Quality::Draft,
        sky: Some(0),
    },
    Probe {
        cells: 128,
        lumels: 32,
        quality: crate::quality::Quality::Draft,
        sky: Some(16),
    },
    Probe {
        cells: 16,
        lumels: 256,
        quality: crate::quality::Quality::Draft,
        sky: Some(16),
    },
];

/// The probes' milliseconds on the development VM (the faster of two runs each, as
/// [`measure`] times them; read from the calibration file it stores, 2026-12-21), the
/// machine [`Coefficients::DEVELOPMENT`] was fitted on.
const DEVELOPMENT_MS: [f64; 4] = [345.0, 9.0, 180.0, 185.0];

/// Bakes the probes; returns this machine's coefficients (the development VM's, each
/// scaled by how much slower or faster its probe ran here) and the four milliseconds.
fn measure(ctx: &Context) -> Result<(Coefficients, [f64; 4])> {
    let dir = ProbeDir::new()?;
    let mut ms = [0.0; 4];
    for (k, probe) in PROBES.iter().enumerate() {
        let backend = if k == 0 {
            Backend::Cpu
        } else {
            Backend::Vulkan
        };
        let (scene, opts) = dir.scene(probe, backend)?;
        // The faster of two runs: the first pays for page faults and caches.
        ms[k] = best_of_two(|| {
            let t = Instant::now();
            match backend {
                Backend::Cpu => super::bake_cpu(&scene, &opts, 0.0, &NoProgress).map(drop)?,
                _ => super::vulkan::bake_on(ctx, &scene, &opts, &NoProgress, [0.0; 2], t)
                    .map(drop)?,
            }
            Ok(crate::progress::ms_since(t))
        })?;
    }
    Ok((scaled(ms), ms))
}

/// The development coefficients scaled by `ms` against [`DEVELOPMENT_MS`]: the cpu's by
/// its probe, the fixed cost by the empty probe, triangles by the triangle probe and
/// pixels and view-lumels by the pixel probe, each less that fixed cost.
fn scaled(ms: [f64; 4]) -> Coefficients {
    let d = Coefficients::DEVELOPMENT;
    let ratio = |here: f64, there: f64| (here / there).clamp(1e-3, 1e3);
    let fixed = ratio(ms[1], DEVELOPMENT_MS[1]);
    let less_fixed = |k: usize| {
        ratio(
            (ms[k] - ms[1]).max(1.0),
            (DEVELOPMENT_MS[k] - DEVELOPMENT_MS[1]).max(1.0),
        )
    };
    Coefficients {
        cpu_ms_per_point: d.cpu_ms_per_point * ratio(ms[0], DEVELOPMENT_MS[0]),
        vulkan_ms_per_triangle: d.vulkan_ms_per_triangle * less_fixed(2),
        vulkan_ms_per_pixel: d.vulkan_ms_per_pixel * less_fixed(3),
        // The pixel probe's lumels are its work as much as its pixels.
        vulkan_ms_per_view_lumel: d.vulkan_ms_per_view_lumel * less_fixed(3),
        vulkan_fixed_ms: d.vulkan_fixed_ms * fixed,
    }
}

fn best_of_two(mut f: impl FnMut() -> Result<f64>) -> Result<f64> {
    Ok(f()?.min(f()?))
}

/// A temporary folder for the probes' heightmaps, removed when dropped.
struct ProbeDir(PathBuf);

impl ProbeDir {
    fn new() -> Result<ProbeDir> {
        let dir = std::env::temp_dir().join(format!("lumel-calibration-{}", std::process::id()));
        std::fs::create_dir_all(&dir)
            .map_err(|e| Error::Usage(format!("{}: {e}", dir.display())))?;
        Ok(ProbeDir(dir))
    }

    /// The probe's scene (rolling hills, so that shadows fall and rays travel) and the
    /// options `backend` bakes it with.
    fn scene(&self, p: &Probe, backend: Backend) -> Result<(Scene, BakeOptions)> {
        let n = p.cells + 1;
        let hm = self.0.join(format!("h{n}.png"));
        let wave = |x: u32, y: u32| {
            let (u, v) = (x as f64 / n as f64, y as f64 / n as f64);
            let tau = std::f64::consts::TAU;
            0.5 + 0.25 * (tau * 3.0 * u).sin() * (tau * 2.0 * v).cos()
                + 0.15 * (tau * 5.0 * (u + v)).sin()
        };
        let img = image::ImageBuffer::<image::Luma<u16>, _>::from_fn(n, n, |x, y| {
            image::Luma([(wave(x, y) * 65535.0).round() as u16])
        });
        img.save(&hm)
            .map_err(|e| Error::Usage(format!("{}: {e}", hm.display())))?;
        let sky = if p.sky == Some(0) {
            ""
        } else {
            "[light]\ntype = 1\nred = 110\ngreen = 120\nblue = 140\n"
        };
        let text = format!(
            "[terrain]\nsize = {}\nheight = {}\nheightmap = {}\nlightmapsize = {}\n{sky}\
             [light]\ntype = 2\npitch = 35\nyaw = 30\nred = 255\ngreen = 230\nblue = 200\n",
            p.cells,
            p.cells as f64 / 4.0,
            hm.file_name().and_then(|f| f.to_str()).unwrap_or_default(),
            p.lumels
        );
        let scene = Scene::parse(&self.0.join("probe.ini"), &text)?;
        let mut opts = BakeOptions::from_scene(&scene);
        opts.quality = p.quality;
        opts.sky_samples = p.sky.filter(|&k| k > 0);
        opts.backend = backend;
        opts.blur = 0.0;
        Ok((scene, opts))
    }
}

impl Drop for ProbeDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_machine_twice_as_slow_gets_twice_the_coefficients() {
        let d = Coefficients::DEVELOPMENT;
        let here = scaled(DEVELOPMENT_MS);
        assert!((here.cpu_ms_per_point / d.cpu_ms_per_point - 1.0).abs() < 1e-12);
        let slow = scaled(DEVELOPMENT_MS.map(|m| 2.0 * m));
        for (a, b) in [
            (slow.cpu_ms_per_point, d.cpu_ms_per_point),
            (slow.vulkan_ms_per_triangle, d.vulkan_ms_per_triangle),
            (slow.vulkan_ms_per_pixel, d.vulkan_ms_per_pixel),
            (slow.vulkan_ms_per_view_lumel, d.vulkan_ms_per_view_lumel),
            (slow.vulkan_fixed_ms, d.vulkan_fixed_ms),
        ] {
            assert!((a / b - 2.0).abs() < 1e-9, "{a} / {b}");
        }
        // Only the rasteriser's triangles slower: only its coefficient moves.
        let mut ms = DEVELOPMENT_MS;
        ms[2] = DEVELOPMENT_MS[1] + 3.0 * (DEVELOPMENT_MS[2] - DEVELOPMENT_MS[1]);
        let tri = scaled(ms);
        assert!((tri.vulkan_ms_per_triangle / d.vulkan_ms_per_triangle - 3.0).abs() < 1e-9);
        assert_eq!(tri.vulkan_ms_per_pixel, d.vulkan_ms_per_pixel);
        assert_eq!(tri.cpu_ms_per_point, d.cpu_ms_per_point);
    }

    #[test]
    fn a_stored_file_is_used_only_for_its_model_device_and_threads() {
        let dir = std::env::temp_dir().join(format!("lumel-cal-test-{}", std::process::id()));
        let path = dir.join("auto.json");
        let stored = |model, device: &str, threads, cpu| Stored {
            model,
            device: device.into(),
            threads,
            coefficients: Coefficients {
                cpu_ms_per_point: cpu,
                ..Coefficients::DEVELOPMENT
            },
            measured_ms: DEVELOPMENT_MS,
        };
        write(&path, &stored(MODEL_VERSION, "dev", 2, 1e-3));
        assert_eq!(
            read(&path, "dev", 2).map(|c| c.cpu_ms_per_point),
            Some(1e-3)
        );
        assert_eq!(read(&path, "other", 2), None);
        assert_eq!(read(&path, "dev", 4), None);
        write(&path, &stored(MODEL_VERSION + 1, "dev", 2, 1e-3));
        assert_eq!(read(&path, "dev", 2), None);
        write(&path, &stored(MODEL_VERSION, "dev", 2, -1.0));
        assert_eq!(read(&path, "dev", 2), None);
        std::fs::write(&path, "{ not json").unwrap();
        assert_eq!(read(&path, "dev", 2), None);
        // Nothing left beside it but the file.
        let names: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, ["auto.json"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_stored_file_whose_prediction_missed_by_more_than_half_is_forgotten() {
        let dir = std::env::temp_dir().join(format!("lumel-stale-test-{}", std::process::id()));
        let path = dir.join("auto.json");
        let stored = Stored {
            model: MODEL_VERSION,
            device: "dev".into(),
            threads: 2,
            coefficients: Coefficients::DEVELOPMENT,
            measured_ms: DEVELOPMENT_MS,
        };
        write(&path, &stored);
        // Within 1.5× either way: kept.
        for (predicted, measured) in [(1400.0, 1000.0), (700.0, 1000.0), (1000.0, 1000.0)] {
            assert_eq!(forget_stale(&path, predicted, measured), None);
            assert!(read(&path, "dev", 2).is_some());
        }
        // A bake under a second never counts.
        assert_eq!(forget_stale(&path, 3000.0, 900.0), None);
        assert!(path.exists());
        // Village's Vulkan bake under the morning's calibration: 3172 predicted, 1387 ms.
        let line = forget_stale(&path, 3172.0, 1387.0).expect("forgotten");
        assert!(line.contains("2.29×"), "{line}");
        assert!(!path.exists());
        // Nothing to forget twice; and too fast as much as too slow.
        assert_eq!(forget_stale(&path, 3172.0, 1387.0), None);
        write(&path, &stored);
        assert!(forget_stale(&path, 600.0, 1000.0).is_some());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// CI at 5532722 failed here: a stored calibration predicted 8837.097113941993 ms
    /// where the measuring bake had predicted …994, because serde_json parses floats
    /// to within an ulp unless its `float_roundtrip` feature is on. Every coefficient
    /// written must read back bit for bit, or "stored" and "measured" disagree.
    #[test]
    fn stored_coefficients_read_back_bit_for_bit() {
        let dir = std::env::temp_dir().join(format!("lumel-cal-bits-{}", std::process::id()));
        let path = dir.join("auto.json");
        // Deterministic values spread over the magnitudes coefficients take (1e-9 … 1e3).
        let mut x = 0x9E37_79B9_7F4A_7C15u64;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let mantissa = (x >> 11) as f64 / (1u64 << 53) as f64;
            (1.0 + mantissa) * 10f64.powi((x % 13) as i32 - 9)
        };
        for _ in 0..200 {
            let c = Coefficients {
                cpu_ms_per_point: next(),
                vulkan_ms_per_triangle: next(),
                vulkan_ms_per_pixel: next(),
                vulkan_ms_per_view_lumel: next(),
                vulkan_fixed_ms: next(),
            };
            let stored = Stored {
                model: MODEL_VERSION,
                device: "dev".into(),
                threads: 2,
                coefficients: c,
                measured_ms: DEVELOPMENT_MS,
            };
            write(&path, &stored);
            let back = read(&path, "dev", 2).expect("a file just written reads back");
            assert_eq!(
                [
                    back.cpu_ms_per_point,
                    back.vulkan_ms_per_triangle,
                    back.vulkan_ms_per_pixel,
                    back.vulkan_ms_per_view_lumel,
                    back.vulkan_fixed_ms
                ]
                .map(f64::to_bits),
                [
                    c.cpu_ms_per_point,
                    c.vulkan_ms_per_triangle,
                    c.vulkan_ms_per_pixel,
                    c.vulkan_ms_per_view_lumel,
                    c.vulkan_fixed_ms
                ]
                .map(f64::to_bits),
            );
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
