//! `--backend auto` (SPEC §6): the baker expected to finish first on this machine at
//! the requested quality, and why, in one line.
//!
//! A hardware GPU rasterises a light view in well under a millisecond, so it wins
//! whenever it is there. A software device (lavapipe) rasterises on the same cores the
//! ray tracer would use, and which is faster depends on the scene: texel mapping pays
//! per triangle and light direction, the ray tracer per lumel, direction and ray. Both
//! costs are predicted from the scene with coefficients measured on the 2-core
//! development machine (README, "Quality and speed"); only their ratio matters.

use crate::bake::BakeOptions;
use crate::cpu::adaptive::Grid;
use crate::gpu::DeviceInfo;
use crate::quality::Quality;
use crate::scene::Scene;

/// Which baker `auto` runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Choice {
    /// The ray tracer.
    Cpu,
    /// Texel mapping on the device.
    Vulkan,
}

/// A choice and the reason for it.
#[derive(Debug, Clone, PartialEq)]
pub struct Decision {
    /// What runs.
    pub choice: Choice,
    /// One line saying why.
    pub reason: String,
}

/// Measured on lavapipe, 2 threads: ms per triangle drawn in one light view, and per
/// framebuffer pixel (hills, terraces and forest at 256², `--quality normal`).
const VULKAN_MS_PER_TRIANGLE: f64 = 2.2e-4;
const VULKAN_MS_PER_PIXEL: f64 = 3.5e-5;
/// Start-up of the device and pipelines.
const VULKAN_FIXED_MS: f64 = 80.0;
/// Measured with one thread: ms per adaptive lattice point and direction (a ray and its
/// share of the refinement), terrain only; meshes make rays dearer by about
/// log2(triangles) / 8 (forest: 108 800 triangles, about 2.5×).
const CPU_MS_PER_POINT: f64 = 2.9e-4;

/// Decides between the bakers for `opts` when a device `device` is up (None: no device).
pub fn decide(scene: &Scene, opts: &BakeOptions, device: Option<&DeviceInfo>) -> Decision {
    let Some(dev) = device else {
        return Decision {
            choice: Choice::Cpu,
            reason: "no Vulkan device".into(),
        };
    };
    if opts.quality == Quality::Reference {
        return Decision {
            choice: Choice::Cpu,
            reason: "`reference` is the cpu baker's converged bake".into(),
        };
    }
    if dev.device_type != "cpu" {
        return Decision {
            choice: Choice::Vulkan,
            reason: format!("{} is a hardware GPU", dev.name),
        };
    }
    let threads = rayon::current_num_threads().max(1) as f64;
    let cpu = predict_cpu_ms(scene, opts) / threads;
    let vulkan = predict_vulkan_ms(scene, opts);
    let choice = if vulkan <= cpu {
        Choice::Vulkan
    } else {
        Choice::Cpu
    };
    Decision {
        choice,
        reason: format!(
            "{} is a software device; predicted at quality {}: vulkan {:.0} ms, cpu {:.0} ms",
            dev.name, opts.quality, vulkan, cpu
        ),
    }
}

/// Light directions of the bake: suns above the horizon, and K sky directions.
fn directions(scene: &Scene, opts: &BakeOptions) -> (f64, f64) {
    let suns = scene
        .lights
        .iter()
        .filter(|l| l.toward_light().is_some())
        .count() as f64;
    let sky = if scene
        .lights
        .iter()
        .any(|l| l.kind == crate::lighting::LightKind::Ambient)
    {
        opts.sky_samples as f64
    } else {
        0.0
    };
    (suns, sky)
}

/// Predicted single-thread ms of the cpu baker.
pub fn predict_cpu_ms(scene: &Scene, opts: &BakeOptions) -> f64 {
    let (suns, sky) = directions(scene, opts);
    let lumels = opts.size.0 as f64 * opts.size.1 as f64;
    let tris = scene
        .meshes
        .iter()
        .map(|m| m.mesh.triangles.len() as f64)
        .sum::<f64>();
    let mesh_factor = 1.0 + (1.0 + tris).log2() / 8.0;
    let points = |g: Grid| {
        let c = g.coarse as f64;
        // Lattice points a lumel owns, plus refinement measured at about a fifth of a
        // lattice's worth of fine rays per point.
        c * (c + 1.0) * (1.0 + 0.2 * g.fine as f64)
    };
    let per_lumel = match crate::bake::cpu_sampling(opts, scene) {
        crate::cpu::Sampling::Plain(n) => (n * n) as f64 * (suns + sky) * 0.5,
        crate::cpu::Sampling::Adaptive(a) => suns * points(a.sun) + sky * points(a.sky),
    };
    lumels * per_lumel * CPU_MS_PER_POINT * mesh_factor
}

/// Predicted ms of the Vulkan baker on a software device.
pub fn predict_vulkan_ms(scene: &Scene, opts: &BakeOptions) -> f64 {
    let (suns, sky) = directions(scene, opts);
    let hm = &scene.terrain.heightmap;
    let terrain_tris = 2.0 * (hm.width as f64 - 1.0) * (hm.height as f64 - 1.0);
    let mesh_tris = scene
        .meshes
        .iter()
        .map(|m| m.mesh.triangles.len() as f64)
        .sum::<f64>();
    let lumels = opts.size.0 as f64 * opts.size.1 as f64;
    let Ok(s) = crate::gpu::baker::vulkan_sampling(opts, scene) else {
        return f64::INFINITY;
    };
    let passes = s.passes as f64;
    let pixels = lumels
        * passes
        * (sky * s.sky_pixels_per_lumel.powi(2) + suns * s.sun_pixels_per_lumel.powi(2));
    VULKAN_FIXED_MS
        + (suns + sky) * passes * (terrain_tris + mesh_tris) * VULKAN_MS_PER_TRIANGLE
        + pixels * VULKAN_MS_PER_PIXEL
}
