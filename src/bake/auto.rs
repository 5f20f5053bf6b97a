//! `--backend auto` (docs/command-line.md): the baker expected to finish first on this machine at
//! the requested quality, and why, in one line.
//!
//! A hardware GPU rasterises a light view in well under a millisecond, so it wins
//! whenever it is there. A software device (lavapipe) rasterises on the same cores the
//! ray tracer would use, and which is faster depends on the scene: texel mapping pays
//! per triangle and light direction, the ray tracer per lumel, direction and ray. Both
//! costs are predicted from the scene with coefficients measured on the 2-core
//! development machine (README, "Quality and speed"); only their ratio matters.

use crate::bake::quality::Quality;
use crate::bake::BakeOptions;
use crate::cpu::adaptive::Grid;
use crate::gpu::DeviceInfo;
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
    /// The predicted ms of the cpu and the Vulkan baker, where they were compared.
    pub predicted: Option<(f64, f64)>,
}

impl Decision {
    fn without_prediction(choice: Choice, reason: impl Into<String>) -> Decision {
        Decision {
            choice,
            reason: reason.into(),
            predicted: None,
        }
    }

    /// The `--stats` record of this decision.
    pub fn stats(&self) -> crate::bake::stats::AutoStats {
        crate::bake::stats::AutoStats {
            picked: match self.choice {
                Choice::Cpu => "cpu",
                Choice::Vulkan => "vulkan",
            },
            predicted_ms: crate::bake::stats::Predicted {
                cpu: self.predicted.map(|p| p.0),
                vulkan: self.predicted.map(|p| p.1),
            },
        }
    }
}

/// Measured on lavapipe, 2 threads: ms per triangle drawn in one light view, and per
/// framebuffer pixel (hills, terraces and forest at 256², `--quality normal`).
const VULKAN_MS_PER_TRIANGLE: f64 = 2.2e-4;
const VULKAN_MS_PER_PIXEL: f64 = 3.5e-5;
/// Start-up of the device and pipelines.
const VULKAN_FIXED_MS: f64 = 80.0;
/// Measured with one thread: ms per adaptive lattice point and direction (a ray and its
/// share of the refinement), terrain only; meshes make rays dearer by about
/// log2(triangles) / 16 (forest: 108 800 triangles, about 2×; /8 predicted forest at
/// 4.4 s and village at 2.4 s for 2.6 s and 0.9 s measured).
const CPU_MS_PER_POINT: f64 = 2.9e-4;
/// The ray tracer's cost per point grows with the heightmap (a ray crosses more cells,
/// and the max-mip pyramid is deeper): × (cells / 255²)^0.27, times 0.76 at 255² cells.
/// Fitted on `bash benches/auto.sh` (2026-12-18, this VM), where without it measured /
/// predicted went 0.51 on terraces (127² cells), 0.72–0.91 on hills and canyon (255²),
/// 0.77 on jacksboro (402×343) and 1.55 on the generated 1024² scene.
const CPU_CELLS_EXPONENT: f64 = 0.27;
const CPU_AT_255_CELLS: f64 = 0.76;
/// A lamp's cost a lumel, in lattice points: measured, village-night (six lamps)
/// against village at 256², `normal`: 0.9 s more, about 4 points a lamp and lumel (a
/// lamp lights a small part of the terrain; elsewhere its corners are back-facing or
/// beyond its light).
const CPU_LAMP_POINTS: f64 = 4.0;
/// The Vulkan baker's host-side lamp term G (8×8 samples a lumel), ms per lamp and
/// lumel on 2 threads (100 lamps at 256²: 8.0 s).
const VULKAN_MS_PER_LAMP_LUMEL: f64 = 0.6e-3;

/// Decides between the bakers for `opts` when a device `device` is up (None: no device).
pub fn decide(scene: &Scene, opts: &BakeOptions, device: Option<&DeviceInfo>) -> Decision {
    if opts.quality == Quality::Reference {
        return Decision::without_prediction(
            Choice::Cpu,
            "`reference` is the cpu baker's converged bake",
        );
    }
    if opts.output == crate::scene::quantity::Quantity::Svf {
        // The cpu's horizons against the Vulkan baker's fixed set of up to 1024
        // rasters: on jacksboro-svf at `normal` 4.8 s against 45 s on lavapipe
        // (benches/gis.sh), and the Vulkan svf does not keep `high`.
        return Decision::without_prediction(
            Choice::Cpu,
            "the sky-view factor: the cpu's exact horizons",
        );
    }
    let Some(dev) = device else {
        return Decision::without_prediction(Choice::Cpu, "no Vulkan device");
    };
    if dev.device_type != "cpu" {
        return Decision::without_prediction(
            Choice::Vulkan,
            format!("{} is a hardware GPU", dev.name),
        );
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
        predicted: Some((cpu, vulkan)),
    }
}

/// One horizon walk in sky rays (measured on hills at 256²: 1.1 M walks/s against
/// 3.3 M rays/s on one core; `cpu::horizon`).
const HORIZON_WALK_RAYS: f64 = 3.0;

/// Light directions of the bake: suns above the horizon, and the sky's directions in
/// rays' worth (the Vulkan baker's K; the cpu's K, or a horizon sky's sectors at
/// [`HORIZON_WALK_RAYS`] each and its mesh directions where there are meshes).
fn directions(scene: &Scene, opts: &BakeOptions, cpu: bool) -> (f64, f64) {
    let suns = crate::scene::lighting::LightSet::new(&scene.lights)
        .suns
        .len() as f64;
    let sky = if scene
        .lights
        .iter()
        .any(|l| l.kind == crate::scene::lighting::LightKind::Ambient)
    {
        match (cpu, opts.cpu_sky()) {
            (false, _) => opts.sky_directions(scene) as f64,
            (true, crate::cpu::sky::Sky::Fixed(k)) => k as f64,
            (
                true,
                crate::cpu::sky::Sky::Horizon {
                    sectors,
                    mesh_directions,
                    ..
                },
            ) => {
                let meshes = if scene.meshes.is_empty() { 0.0 } else { 1.0 };
                sectors as f64 * HORIZON_WALK_RAYS + meshes * mesh_directions as f64
            }
        }
    } else {
        0.0
    };
    (suns, sky)
}

/// Predicted single-thread ms of the cpu baker: lattice points a lumel owns per light
/// direction, each on its own grid (a sun-path sample on the coarser grid
/// [`crate::cpu::adaptive::Adaptive::grid_for_sun`] gives it: counting every sample on
/// the sun grid predicted 29.8 s for village-summer, which bakes in 1.1 s), lamps on
/// the sun grid with the unshadowed term at every stratum.
pub fn predict_cpu_ms(scene: &Scene, opts: &BakeOptions) -> f64 {
    let set = crate::scene::lighting::LightSet::new(&scene.lights);
    let (_, sky) = directions(scene, opts, true);
    let lumels = opts.size.0 as f64 * opts.size.1 as f64;
    let tris = scene
        .meshes
        .iter()
        .map(|m| m.mesh.triangles.len() as f64)
        .sum::<f64>();
    let mesh_factor = 1.0 + (1.0 + tris).log2() / 16.0;
    let points = |g: Grid, stretch: [u32; 2]| {
        let cx = (g.coarse * stretch[0]) as f64;
        let cz = (g.coarse * stretch[1]) as f64;
        // Lattice points a lumel owns, plus refinement measured at about a fifth of a
        // lattice's worth of fine rays per point.
        cx * (cz + 1.0) * (1.0 + 0.2 * g.fine as f64)
    };
    let per_lumel = match crate::bake::cpu_sampling(opts, scene) {
        crate::cpu::Sampling::Plain(n) => {
            let dirs = set.suns.len() + set.lamps.len();
            (n * n) as f64 * (dirs as f64 + sky) * 0.5
        }
        crate::cpu::Sampling::Adaptive(a) => {
            let suns: f64 = set
                .suns
                .iter()
                .map(|s| points(a.grid_for_sun(s.of), a.stretch))
                .sum();
            let lamps = set.lamps.len() as f64 * CPU_LAMP_POINTS;
            suns + lamps + sky * points(a.sky, a.stretch)
        }
    };
    let hm = &scene.terrain.heightmap;
    let cells = (hm.width as f64 - 1.0).max(1.0) * (hm.height as f64 - 1.0).max(1.0);
    let walk = CPU_AT_255_CELLS * (cells / (255.0 * 255.0)).powf(CPU_CELLS_EXPONENT);
    lumels * per_lumel * CPU_MS_PER_POINT * mesh_factor * walk
}

/// Predicted ms of the Vulkan baker on a software device.
pub fn predict_vulkan_ms(scene: &Scene, opts: &BakeOptions) -> f64 {
    use crate::gpu::bake::plan::{sky_pixels, sun_path_pixels};
    let set = crate::scene::lighting::LightSet::new(&scene.lights);
    let (_, sky) = directions(scene, opts, false);
    let hm = &scene.terrain.heightmap;
    let terrain_tris = 2.0 * (hm.width as f64 - 1.0) * (hm.height as f64 - 1.0);
    let mesh_tris = scene
        .meshes
        .iter()
        .map(|m| m.mesh.triangles.len() as f64)
        .sum::<f64>();
    let lumels = opts.size.0 as f64 * opts.size.1 as f64;
    let Ok(s) = super::vulkan::vulkan_sampling(opts, scene) else {
        return f64::INFINITY;
    };
    let passes = s.passes as f64;
    // Pixels count along the finest of a lumel's and a cell's sides (gpu::bake::plan);
    // a sun-path sample gets the sun's resolution / √T, sky directions √(32/K).
    let [sx, sz] = scene.terrain.size.map(|v| v as f64);
    let (su, sv) = (sx / opts.size.0 as f64, sz / opts.size.1 as f64);
    let (dx, dz) = (sx / (hm.width as f64 - 1.0), sz / (hm.height as f64 - 1.0));
    let side = su.min(sv).min(dx).min(dz);
    let per_lumel: f64 = set
        .suns
        .iter()
        .map(|sun| sun_path_pixels(&s, sun.of).powi(2))
        .sum::<f64>()
        + sky * sky_pixels(&s, opts.sky_directions(scene)).powi(2);
    let pixels = lumels * (su * sv / (side * side)) * passes * per_lumel;
    // A lamp: six cube faces drawn, and its term G on the host at every lumel.
    let lamps = set.lamps.len() as f64;
    let views = set.suns.len() as f64 + sky + 6.0 * lamps;
    VULKAN_FIXED_MS
        + views * passes * (terrain_tris + mesh_tris) * VULKAN_MS_PER_TRIANGLE
        + pixels * VULKAN_MS_PER_PIXEL
        + lamps * lumels * VULKAN_MS_PER_LAMP_LUMEL
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn device(device_type: &'static str) -> DeviceInfo {
        DeviceInfo {
            index: 0,
            name: "test device".into(),
            device_type,
            driver: String::new(),
            api_version: "1.3.0".into(),
            max_image_dimension_2d: 16384,
            max_storage_buffer_range: 1 << 27,
            max_push_constants_size: 128,
            timestamps: true,
            timestamp_period: 1.0,
            timestamp_valid_bits: 64,
            queue_family: Some(0),
            pipeline_cache_uuid: [0; 16],
        }
    }

    fn hills() -> (Scene, BakeOptions) {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/hills.ini");
        let scene = Scene::load(&dir).expect("shipped scene");
        let opts = BakeOptions::from_scene(&scene);
        (scene, opts)
    }

    #[test]
    fn hardware_wins_reference_and_no_device_take_the_cpu() {
        let (scene, mut opts) = hills();
        let gpu = device("discrete");
        assert_eq!(decide(&scene, &opts, Some(&gpu)).choice, Choice::Vulkan);
        assert_eq!(decide(&scene, &opts, None).choice, Choice::Cpu);
        opts.quality = Quality::Reference;
        let d = decide(&scene, &opts, Some(&gpu));
        assert_eq!(d.choice, Choice::Cpu);
        assert!(d.reason.contains("reference"), "{}", d.reason);
    }

    #[test]
    fn on_a_software_device_the_cheaper_prediction_wins() {
        let (scene, mut opts) = hills();
        let sw = device("cpu");
        let d = decide(&scene, &opts, Some(&sw));
        assert!(d.reason.contains("predicted"), "{}", d.reason);
        let (c, v) = (
            predict_cpu_ms(&scene, &opts),
            predict_vulkan_ms(&scene, &opts),
        );
        assert!(c > 0.0 && v > 0.0);
        // Work grows with lumels for the ray tracer much faster than for texel mapping,
        // whose per-triangle cost does not depend on the lightmap: a tiny lightmap is the
        // cpu's, a huge one the rasteriser's.
        opts.size = (16, 16);
        assert_eq!(decide(&scene, &opts, Some(&sw)).choice, Choice::Cpu);
        opts.size = (2048, 2048);
        assert_eq!(decide(&scene, &opts, Some(&sw)).choice, Choice::Vulkan);
        // More sky directions cost both more.
        opts.size = (256, 256);
        let k = |k| BakeOptions {
            sky_samples: Some(k),
            ..opts.clone()
        };
        let (few, more) = (k(32), k(128));
        assert!(predict_cpu_ms(&scene, &more) > 2.0 * predict_cpu_ms(&scene, &few));
        assert!(predict_vulkan_ms(&scene, &more) > 2.0 * predict_vulkan_ms(&scene, &few));
    }
}
