//! `lumel profile`: repeated bakes per backend, and the 2007 phase table of their medians.

use crate::bake::{bake_cpu, BakeOptions, BakeStats, Reduce};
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

/// The 2007 study's phases, in order: what `profile` reports for every backend.
pub const PHASES: [&str; 5] = ["prepare", "render", "transfer", "evaluate", "write"];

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
    pub phases_ms: serde_json::Map<String, serde_json::Value>,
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
}

/// The stats' value for a 2007 phase: cpu has no render/transfer/evaluate of its own,
/// its trace is both the rendering and the evaluation; reported as render.
fn phase_value(s: &BakeStats, phase: &str) -> f64 {
    let get = |p: &str| s.phase_ms(p).unwrap_or(0.0);
    match (s.backend, phase) {
        ("cpu", "render") => get("trace"),
        ("cpu", "prepare") => get("prepare") + get("load"),
        ("vulkan", "prepare") => get("prepare") + get("load") + get("init"),
        (_, "write") => get("write") + get("blur"),
        (_, p) => get(p),
    }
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
        source,
    })?;
    let out = dir.join("lightmap.exr");
    let mut all = Vec::new();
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
            _ => crate::gpu::bake(scene, &o, 0.0, &NoProgress)?,
        };
        let t = std::time::Instant::now();
        crate::output::write(&baked.lightmap, &out, crate::output::Format::Exr)?;
        baked.stats.phase("write", crate::bake::ms_since(t));
        baked.stats.total_ms = crate::bake::ms_since(start);
        if run > 0 {
            all.push(baked.stats);
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    let mut phases_ms = serde_json::Map::new();
    for p in PHASES {
        let v: Vec<f64> = all.iter().map(|s| phase_value(s, p)).collect();
        phases_ms.insert(
            p.to_string(),
            serde_json::to_value(Spread::of(&v)).unwrap_or_default(),
        );
    }
    let totals: Vec<f64> = all.iter().map(|s| s.total_ms).collect();
    let rps: Vec<f64> = all.iter().filter_map(|s| s.rays_per_s).collect();
    let first = all.first();
    Ok(VariantProfile {
        variant,
        label: variant.label(),
        device: first.and_then(|s| s.device.clone()),
        phases_ms,
        total_ms: Spread::of(&totals),
        bytes_read_back: first.and_then(|s| s.bytes_read_back),
        pixels: first.and_then(|s| s.pixels),
        rays: first.and_then(|s| s.rays),
        rays_per_s: (!rps.is_empty()).then(|| Spread::of(&rps).median),
        runs: all,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spread_takes_the_middle() {
        let s = Spread::of(&[5.0, 1.0, 3.0]);
        assert_eq!((s.median, s.min, s.max), (3.0, 1.0, 5.0));
        assert_eq!(Spread::of(&[4.0, 1.0, 3.0, 2.0]).median, 2.5);
    }
}
