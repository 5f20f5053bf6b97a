//! `lumel profile`: repeated bakes per backend, and the 2007 phase table of their medians.

use crate::bake::{bake_cpu, BakeOptions, BakeStats, Phase, Reduce};
use crate::error::Result;
use crate::progress::NoProgress;
use crate::scene::Scene;
use serde::Serialize;

/// A way to bake that `profile` compares.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Variant {
    /// Vulkan, counting on the device.
    Gpu,
    /// Vulkan, reading every frame back (2007).
    Readback,
    /// The cpu ray tracer.
    Cpu,
}

impl Variant {
    /// The label used in tables and JSON.
    pub fn label(self) -> &'static str {
        match self {
            Variant::Gpu => "vulkan-gpu",
            Variant::Readback => "vulkan-readback",
            Variant::Cpu => "cpu",
        }
    }
}

/// Median, minimum and maximum of some runs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct Spread {
    /// The median (mean of the middle two for an even count).
    pub median: f64,
    /// The smallest.
    pub min: f64,
    /// The largest.
    pub max: f64,
}

impl Spread {
    /// The spread of `v` (empty → zeros).
    pub fn of(v: &[f64]) -> Spread {
        if v.is_empty() {
            return Spread {
                median: 0.0,
                min: 0.0,
                max: 0.0,
            };
        }
        let mut s = v.to_vec();
        s.sort_by(f64::total_cmp);
        let n = s.len();
        let median = if n % 2 == 1 {
            s[n / 2]
        } else {
            (s[n / 2 - 1] + s[n / 2]) / 2.0
        };
        Spread {
            median,
            min: s[0],
            max: s[n - 1],
        }
    }
}

/// The 2007 study's breakdown of a bake: what `profile` reports for every backend.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StudyPhase {
    /// Loading and setting up (vulkan: starting Vulkan too).
    Prepare,
    /// Rasterising the light views (cpu: its ray tracing).
    Render,
    /// Copies between device and host.
    Transfer,
    /// Counting and accumulating.
    Evaluate,
    /// Blur and writing the file.
    Write,
}

/// The study's phases, in order.
pub const PHASES: [StudyPhase; 5] = [
    StudyPhase::Prepare,
    StudyPhase::Render,
    StudyPhase::Transfer,
    StudyPhase::Evaluate,
    StudyPhase::Write,
];

impl StudyPhase {
    /// Its name in JSON, CSV and tables.
    pub fn name(self) -> &'static str {
        match self {
            StudyPhase::Prepare => "prepare",
            StudyPhase::Render => "render",
            StudyPhase::Transfer => "transfer",
            StudyPhase::Evaluate => "evaluate",
            StudyPhase::Write => "write",
        }
    }

    /// This phase's milliseconds in a bake's stats: cpu has no render, transfer or
    /// evaluate of its own; its trace is both the rendering and the evaluation, reported
    /// as render.
    pub fn of(self, s: &BakeStats) -> f64 {
        let get = |p: Phase| s.phases_ms.get(p).unwrap_or(0.0);
        let cpu = s.cpu().is_some();
        match self {
            StudyPhase::Prepare if cpu => get(Phase::Prepare) + get(Phase::Load),
            StudyPhase::Prepare => get(Phase::Prepare) + get(Phase::Load) + get(Phase::Init),
            StudyPhase::Render if cpu => get(Phase::Trace),
            // The device's horizon sky is the sky's light pass.
            StudyPhase::Render => get(Phase::Render) + get(Phase::Sky),
            StudyPhase::Transfer => get(Phase::Transfer),
            StudyPhase::Evaluate => get(Phase::Evaluate),
            StudyPhase::Write => get(Phase::Write) + get(Phase::Blur),
        }
    }
}

/// Spreads per study phase, in order; serialised as a JSON object.
#[derive(Debug, Clone)]
pub struct PhaseSpreads(pub Vec<(StudyPhase, Spread)>);

impl PhaseSpreads {
    /// The spread of `p`.
    pub fn get(&self, p: StudyPhase) -> Spread {
        self.0
            .iter()
            .find(|e| e.0 == p)
            .map(|e| e.1)
            .unwrap_or(Spread {
                median: 0.0,
                min: 0.0,
                max: 0.0,
            })
    }
}

impl Serialize for PhaseSpreads {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for (p, v) in &self.0 {
            m.serialize_entry(p.name(), v)?;
        }
        m.end()
    }
}

/// One backend's runs, summarised.
#[derive(Debug, Clone, Serialize)]
pub struct VariantProfile {
    /// Which backend.
    pub variant: Variant,
    /// Its label.
    pub label: &'static str,
    /// The device's name (vulkan) or null.
    pub device: Option<String>,
    /// Phase → spread of its ms, for [`PHASES`] (cpu: its trace counts as render).
    pub phases_ms: PhaseSpreads,
    /// Spread of the total ms.
    pub total_ms: Spread,
    /// Bytes read back from the device per bake (vulkan).
    pub bytes_read_back: Option<u64>,
    /// Pixels counted per bake (vulkan).
    pub pixels: Option<u64>,
    /// Rays per bake (cpu) and the median rays per second.
    pub rays: Option<u64>,
    /// Median rays per second in the trace phase (cpu).
    pub rays_per_s: Option<f64>,
    /// The stats of every timed run.
    pub runs: Vec<BakeStats>,
    /// The last run's lightmap (for error against a reference).
    #[serde(skip)]
    pub last: Option<crate::lightmap::Lightmap>,
}

/// Bakes `scene` with `variant` `runs` times after one warm-up run, writing each
/// lightmap to a temporary file so the write phase is real.
pub fn profile_variant(
    scene: &Scene,
    opts: &BakeOptions,
    variant: Variant,
    runs: u32,
) -> Result<VariantProfile> {
    let dir = std::env::temp_dir().join(format!("lumel-profile-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|source| crate::Error::Io {
        context: format!("creating {}", dir.display()),
        cause: source,
    })?;
    let out = dir.join("lightmap.exr");
    let mut all = Vec::new();
    let mut last = None;
    for run in 0..=runs {
        let mut o = opts.clone();
        o.reduce = if variant == Variant::Readback {
            Reduce::Readback
        } else {
            Reduce::Gpu
        };
        let start = std::time::Instant::now();
        let mut baked = match variant {
            Variant::Cpu => bake_cpu(scene, &o, 0.0, &NoProgress)?,
            _ => crate::bake::vulkan::bake(scene, &o, 0.0, &NoProgress)?,
        };
        let t = std::time::Instant::now();
        crate::lightmap::files::write(&baked.lightmap, &out, crate::lightmap::files::Format::Exr)?;
        baked
            .stats
            .phases_ms
            .set(Phase::Write, crate::bake::ms_since(t));
        baked.stats.total_ms = crate::bake::ms_since(start);
        if run > 0 {
            all.push(baked.stats);
            last = Some(baked.lightmap);
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    let phases_ms = PhaseSpreads(
        PHASES
            .iter()
            .map(|&p| {
                let v: Vec<f64> = all.iter().map(|s| p.of(s)).collect();
                (p, Spread::of(&v))
            })
            .collect(),
    );
    let totals: Vec<f64> = all.iter().map(|s| s.total_ms).collect();
    let rps: Vec<f64> = all
        .iter()
        .filter_map(|s| s.cpu().map(|c| c.rays_per_s))
        .collect();
    let first = all.first();
    Ok(VariantProfile {
        variant,
        label: variant.label(),
        device: first.and_then(|s| s.vulkan().map(|v| v.device.clone())),
        phases_ms,
        total_ms: Spread::of(&totals),
        bytes_read_back: first.and_then(|s| s.vulkan().map(|v| v.bytes_read_back)),
        pixels: first.and_then(|s| s.vulkan().map(|v| v.pixels)),
        rays: first.and_then(|s| s.cpu().map(|c| c.rays)),
        rays_per_s: (!rps.is_empty()).then(|| Spread::of(&rps).median),
        runs: all,
        last,
    })
}

/// What `profile --sweep` varies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum SweepParam {
    /// Heightmap side N of a generated N×N terrain (the 2007 study's Abbildung 6).
    Terrain,
    /// Number of meshes scattered on the scene's terrain (Abbildung 7).
    Meshes,
    /// `--quality`, by its index in [`crate::bake::quality::Quality::ALL`]: time and error
    /// against `reference` (see [`crate::tools::quality_sweep`]).
    Quality,
    /// Number of lamps (`type = 3`) spread over the scene's terrain.
    Lamps,
    /// Time samples T of the scene's sun paths (`type = 4`).
    Sun,
    /// `--bounces N`: time and error against the cpu `reference` with the same bounces.
    Bounces,
}

impl SweepParam {
    /// The name used on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            SweepParam::Terrain => "terrain",
            SweepParam::Meshes => "meshes",
            SweepParam::Quality => "quality",
            SweepParam::Lamps => "lamps",
            SweepParam::Sun => "sun",
            SweepParam::Bounces => "bounces",
        }
    }

    /// The chart's x-axis label.
    pub fn axis_label(self) -> &'static str {
        match self {
            SweepParam::Terrain => "heightmap side (vertices)",
            SweepParam::Meshes => "meshes (trees of 152 and rocks of 320 triangles)",
            SweepParam::Quality => "quality",
            SweepParam::Lamps => "lamps (point lights)",
            SweepParam::Sun => "sun-path samples T over the path",
            SweepParam::Bounces => "diffuse bounces",
        }
    }
}

/// A parsed `--sweep PARAM=V1,V2,...`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Sweep {
    /// What varies.
    pub param: SweepParam,
    /// Its values, in the order given.
    pub values: Vec<u32>,
}

impl std::str::FromStr for Sweep {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        let usage = "expected terrain=N1,N2,... (heightmap sides 2–8192), meshes=M1,M2,... (0–100000), lamps=L1,L2,... (0–10000), sun=T1,T2,... (sun-path samples, 1–10000), bounces=N1,N2,... (0–8) or quality=Q1,Q2,... (draft, normal, high)";
        let (k, v) = s.split_once('=').ok_or(usage)?;
        if k.trim() == "quality" {
            let values = v
                .split(',')
                .map(|x| {
                    crate::bake::quality::Quality::parse(x.trim())
                        .filter(|q| *q != crate::bake::quality::Quality::Reference)
                        .map(|q| q as u32)
                })
                .collect::<Option<Vec<u32>>>()
                .filter(|v| !v.is_empty())
                .ok_or(usage)?;
            return Ok(Sweep {
                param: SweepParam::Quality,
                values,
            });
        }
        let (param, range) = match k.trim() {
            "terrain" => (SweepParam::Terrain, 2..=8192),
            "meshes" => (SweepParam::Meshes, 0..=100_000),
            "lamps" => (SweepParam::Lamps, 0..=10_000),
            "sun" => (SweepParam::Sun, 1..=10_000),
            "bounces" => (SweepParam::Bounces, 0..=crate::scene::MAX_BOUNCES),
            _ => return Err(usage.into()),
        };
        let values = v
            .split(',')
            .map(|x| x.trim().parse::<u32>().ok().filter(|n| range.contains(n)))
            .collect::<Option<Vec<u32>>>()
            .filter(|v| !v.is_empty())
            .ok_or(usage)?;
        Ok(Sweep { param, values })
    }
}

/// The scene for one point of a sweep, made from `base`:
/// - terrain = N: the terrain's heightmap replaced by a generated N×N one (hills, seed
///   1; same size and height scale), and no meshes, as in the study's Abbildung 6;
/// - meshes = M: the scene's own meshes replaced by M scattered ones (trees and rocks
///   in turn, seed 1) standing on its terrain;
/// - lamps = L: the scene's lamps replaced by L like its first (colour, range, height
///   over the ground; else warm white, the default range, 4 units up) spread over the
///   terrain on a Kronecker (R2) sequence;
/// - sun = T: every sun path's step set so that it has T samples.
pub fn sweep_scene(base: &Scene, param: SweepParam, value: u32) -> Scene {
    use crate::geometry::mesh::{placement, shapes};
    use crate::tools::generate;
    use std::sync::Arc;
    let mut s = base.clone();
    s.memo = Default::default();
    match param {
        SweepParam::Quality | SweepParam::Bounces => {}
        SweepParam::Lamps => s.lights = spread_lamps(&s, value),
        SweepParam::Sun => {
            for l in &mut s.lights {
                if let crate::scene::lighting::LightKind::SunPath(p) = &mut l.kind {
                    p.step = (p.to - p.from) * 60.0 / value.max(1) as f64;
                }
            }
        }
        SweepParam::Terrain => {
            let n = value as usize;
            s.terrain.heightmap = crate::scene::heightmap::Heightmap {
                width: n,
                height: n,
                values: generate::heights(n, n, 1, generate::Style::Hills),
                kind: crate::scene::heightmap::SampleKind::Grey,
                geo: None,
                nodata_value: None,
                holes: Vec::new(),
            };
            s.meshes.clear();
        }
        SweepParam::Meshes => {
            let hm = &s.terrain.heightmap;
            let placed = generate::scatter_on(
                &hm.values,
                [hm.width, hm.height],
                s.terrain.size,
                s.terrain.height,
                value.div_ceil(2),
                value / 2,
                1,
            );
            let tree = Arc::new(shapes::tree(1));
            let rock = Arc::new(shapes::rock(2));
            s.meshes = placed
                .iter()
                .enumerate()
                .map(|(k, p)| crate::scene::MeshSpec {
                    name: format!("sweep{k}"),
                    file: std::path::PathBuf::from(match p.prop {
                        generate::Prop::Tree => "tree (generated)",
                        generate::Prop::Rock => "rock (generated)",
                    }),
                    position: p.position,
                    rotation_deg: glam::Vec3::new(0.0, p.yaw, 0.0),
                    scale: glam::Vec3::splat(p.scale),
                    line: 0,
                    mesh: match p.prop {
                        generate::Prop::Tree => tree.clone(),
                        generate::Prop::Rock => rock.clone(),
                    },
                    transform: placement(
                        p.position,
                        glam::Vec3::new(0.0, p.yaw, 0.0),
                        glam::Vec3::splat(p.scale),
                    ),
                    lightmap: true,
                    albedo: None,
                })
                .collect();
        }
    }
    s
}

/// Whether `param` can vary on `scene`: a sun sweep needs a sun path.
pub fn sweep_applies(scene: &Scene, param: SweepParam) -> std::result::Result<(), String> {
    use crate::scene::lighting::LightKind;
    let has_path = scene
        .lights
        .iter()
        .any(|l| matches!(l.kind, LightKind::SunPath(_)));
    if param == SweepParam::Sun && !has_path {
        return Err("--sweep sun=... needs a scene with a sun path (`type = 4`)".into());
    }
    Ok(())
}

/// The scene's lights with its lamps replaced by `n` like its first, spread over the
/// terrain (see [`sweep_scene`]).
fn spread_lamps(s: &Scene, n: u32) -> Vec<crate::scene::lighting::Light> {
    use crate::scene::lighting::{Light, LightKind};
    let terrain = crate::geometry::terrain::Terrain::from_spec(&s.terrain);
    let [sx, sz] = s.terrain.size;
    let first = s.lights.iter().find_map(|l| match l.kind {
        LightKind::Point { position, range } => Some((
            l.color,
            range,
            position.y - terrain.height_at(position.x, position.z),
        )),
        _ => None,
    });
    let (color, range, up) = first.unwrap_or(([1.0, 0.75, 0.45], sx.max(sz) / 8.0, 4.0));
    let mut lights: Vec<Light> = s
        .lights
        .iter()
        .filter(|l| !matches!(l.kind, LightKind::Point { .. }))
        .cloned()
        .collect();
    // R2: the plastic number's reciprocal powers, the most even 2-D Kronecker sequence.
    let (a1, a2) = (0.754_877_666_246_692_7_f64, 0.569_840_290_998_053_3_f64);
    for k in 0..n as u64 {
        let u = (0.5 + a1 * k as f64).fract() * 0.9 + 0.05;
        let v = (0.5 + a2 * k as f64).fract() * 0.9 + 0.05;
        let (x, z) = ((u * sx as f64) as f32, (v * sz as f64) as f32);
        lights.push(Light {
            name: format!("sweep lamp {k}"),
            kind: LightKind::Point {
                position: glam::Vec3::new(x, terrain.height_at(x, z) + up, z),
                range,
            },
            color,
        });
    }
    lights
}

/// The header of a sweep's CSV: one row per backend and value.
pub fn csv_header() -> Vec<String> {
    let mut h: Vec<String> = [
        "param",
        "value",
        "backend",
        "device",
        "runs",
        "total_median_ms",
        "total_min_ms",
        "total_max_ms",
    ]
    .map(String::from)
    .to_vec();
    h.extend(PHASES.iter().map(|p| format!("{}_median_ms", p.name())));
    h.extend(["bytes_read_back", "pixels", "rays", "mesh_triangles"].map(String::from));
    h
}

/// The CSV fields of `r`, measured at `param = value`.
pub fn csv_row(param: SweepParam, value: u32, r: &VariantProfile) -> Vec<String> {
    let opt = |v: Option<u64>| v.map(|v| v.to_string()).unwrap_or_default();
    let mut row = vec![
        param.name().to_string(),
        value.to_string(),
        r.label.to_string(),
        r.device.clone().unwrap_or_default(),
        r.runs.len().to_string(),
        format!("{:.3}", r.total_ms.median),
        format!("{:.3}", r.total_ms.min),
        format!("{:.3}", r.total_ms.max),
    ];
    row.extend(
        PHASES
            .iter()
            .map(|&p| format!("{:.3}", r.phases_ms.get(p).median)),
    );
    let tris = r.runs.first().map(|s| s.mesh_triangles);
    row.extend([
        opt(r.bytes_read_back),
        opt(r.pixels),
        opt(r.rays),
        opt(tris),
    ]);
    row
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_lamp_and_sun_sweeps_change_only_those_lights() {
        use crate::scene::lighting::LightKind;
        let dir = std::env::temp_dir().join(format!("lumel-sweep-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let hm: Vec<u16> = (0..81u32).map(|k| (k % 9) as u16 * 4000).collect();
        image::ImageBuffer::<image::Luma<u16>, _>::from_raw(9, 9, hm)
            .unwrap()
            .save(dir.join("h.png"))
            .unwrap();
        let text = "[terrain]\nsize = 32\nheight = 4\nheightmap = h.png\n\
                    [light]\ntype = 1\n\
                    [light]\ntype = 3\nx = 16\ny = 9\nz = 16\nrange = 5\nred = 10\n\
                    [light]\ntype = 4\nlatitude = 45\nday = 80\nfrom = 6\nto = 18\n";
        let base = Scene::parse(&dir.join("s.ini"), text).unwrap();
        let t = crate::geometry::terrain::Terrain::from_spec(&base.terrain);
        let up = 9.0 - t.height_at(16.0, 16.0);
        let s = sweep_scene(&base, SweepParam::Lamps, 7);
        let lamps: Vec<_> = s
            .lights
            .iter()
            .filter_map(|l| match l.kind {
                LightKind::Point { position, range } => Some((position, range, l.color)),
                _ => None,
            })
            .collect();
        assert_eq!(lamps.len(), 7);
        assert_eq!(s.lights.len(), 9, "the sky and the sun path stay");
        for (p, r, c) in &lamps {
            assert!((p.y - t.height_at(p.x, p.z) - up).abs() < 1e-4, "{p}");
            assert!(p.x > 1.0 && p.x < 31.0 && p.z > 1.0 && p.z < 31.0, "{p}");
            assert!(*r == 5.0 && (c[0] - 10.0 / 255.0).abs() < 1e-6, "{r} {c:?}");
        }
        // Spread out: no two lamps closer than a cell.
        for (i, a) in lamps.iter().enumerate() {
            for b in &lamps[i + 1..] {
                assert!(a.0.distance(b.0) > 4.0, "{} {}", a.0, b.0);
            }
        }
        let s = sweep_scene(&base, SweepParam::Sun, 12);
        let paths: Vec<_> = s
            .lights
            .iter()
            .filter_map(|l| match &l.kind {
                LightKind::SunPath(p) => Some(p.sample_count()),
                _ => None,
            })
            .collect();
        assert_eq!(paths, vec![12]);
        assert!(sweep_applies(&base, SweepParam::Sun).is_ok());
        let no_path = sweep_scene(&base, SweepParam::Lamps, 0);
        assert_eq!(no_path.lights.len(), 2);
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn spread_takes_the_middle() {
        let s = Spread::of(&[5.0, 1.0, 3.0]);
        assert_eq!((s.median, s.min, s.max), (3.0, 1.0, 5.0));
        assert_eq!(Spread::of(&[4.0, 1.0, 3.0, 2.0]).median, 2.5);
    }
}
