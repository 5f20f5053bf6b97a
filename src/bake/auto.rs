//! `--backend auto` (docs/command-line.md): the baker expected to finish first on this machine at
//! the requested quality, and why, in one line.
//!
//! A hardware GPU rasterises a light view in well under a millisecond, so it wins
//! whenever it is there. A software device (lavapipe) rasterises on the same cores the
//! ray tracer would use, and which is faster depends on the scene: texel mapping pays
//! per triangle and light direction, the ray tracer per lumel, direction and ray. Both
//! costs are predicted from the scene: the work is counted here (terrain cells,
//! lumels, mesh triangles, lamps, sun-path samples, sky directions, quality), and what
//! a unit of it costs on this machine is [`super::calibration`]'s, measured at first
//! use and stored (docs/benchmarks.md, "`auto`'s predictions").

use super::calibration::{Calibration, Coefficients, Source};
use crate::bake::quality::{MeshDetail, Quality};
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
    /// Where the coefficients of that prediction came from.
    pub calibration: Option<Source>,
}

impl Decision {
    fn without_prediction(choice: Choice, reason: impl Into<String>) -> Decision {
        Decision {
            choice,
            reason: reason.into(),
            predicted: None,
            calibration: None,
        }
    }

    /// The predicted ms of the baker it picked, where the bakers were compared.
    pub fn picked_prediction(&self) -> Option<f64> {
        let (cpu, vulkan) = self.predicted?;
        Some(match self.choice {
            Choice::Cpu => cpu,
            Choice::Vulkan => vulkan,
        })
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
            calibration: self.calibration.map(Source::name),
        }
    }
}

/// The ray tracer's cost per point grows with the heightmap (a ray crosses more cells,
/// and the max-mip pyramid is deeper): × (cells / 255²)^0.27, times 0.76 at 255² cells.
/// Fitted with the weights below on two runs of `bash benches/auto.sh` (2026-12-21,
/// this VM: every shipped scene at 256², `normal`, and a generated 1024² heightmap;
/// each scene's time the geometric mean of the runs, which differed by up to 1.5×;
/// predicted / measured 0.75–1.26 in that fit).
const CPU_CELLS_EXPONENT: f64 = 0.27;
const CPU_AT_255_CELLS: f64 = 0.76;
/// A lamp's cost a lumel, in lattice points (the fit above: village-night, six lamps;
/// a lamp lights a small part of the terrain, elsewhere its corners are back-facing or
/// beyond its light).
const CPU_LAMP_POINTS: f64 = 4.0;
/// The Vulkan baker's host-side lamp term G (8×8 samples a lumel), ms per lamp and
/// lumel on 2 threads (100 lamps at 256²: 8.0 s).
const VULKAN_MS_PER_LAMP_LUMEL: f64 = 0.6e-3;

/// Decides between the bakers for `opts` when a device `device` is up (None: no
/// device); `calibrate` gives this machine's coefficients, asked for only where both
/// bakers' times are predicted (a software device).
pub fn decide(
    scene: &Scene,
    opts: &BakeOptions,
    device: Option<&DeviceInfo>,
    calibrate: impl FnOnce() -> Calibration,
) -> Decision {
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
    let calibration = calibrate();
    let c = &calibration.coefficients;
    let cpu = predict_cpu_ms(scene, opts, c);
    let vulkan = predict_vulkan_ms(scene, opts, c);
    let choice = if vulkan <= cpu {
        Choice::Vulkan
    } else {
        Choice::Cpu
    };
    let how = match calibration.source {
        Source::Stored => "calibration stored".to_string(),
        Source::Measured => format!(
            "calibrated on this machine now, in {:.0} ms",
            calibration.measured_in_ms
        ),
        Source::Development => match &calibration.failure {
            Some(why) => format!("the development machine's calibration: measuring failed: {why}"),
            None => "the development machine's calibration".to_string(),
        },
    };
    Decision {
        choice,
        reason: format!(
            "{} is a software device; predicted at quality {}: vulkan {:.0} ms, cpu {:.0} ms ({how})",
            dev.name, opts.quality, vulkan, cpu
        ),
        predicted: Some((cpu, vulkan)),
        calibration: Some(calibration.source),
    }
}

/// One horizon walk in sky rays (measured on hills at 256²: 1.1 M walks/s against
/// 3.3 M rays/s on one core; `cpu::horizon`; `RAYON_NUM_THREADS=1 lumel bake
/// scenes/hills.ini --backend cpu --stats S.json` gives both counts and the trace time).
const HORIZON_WALK_RAYS: f64 = 3.0;

/// Whether the scene has a sky (an ambient light or an image sky).
fn has_ambient(scene: &Scene) -> bool {
    scene.lights.iter().any(|l| {
        matches!(
            l.kind,
            crate::scene::lighting::LightKind::Ambient
                | crate::scene::lighting::LightKind::Image(_)
        )
    })
}

/// The Vulkan baker's sky directions (its K), 0 without an ambient light or where its
/// sky is taken from horizons on the device ([`super::vulkan::sky_by_horizons`]).
fn vulkan_sky_directions(scene: &Scene, opts: &BakeOptions) -> f64 {
    if has_ambient(scene) && !super::vulkan::sky_by_horizons(scene, opts) {
        opts.sky_directions(scene) as f64
    } else {
        0.0
    }
}

/// The cpu baker's work, per lumel, in lattice points × directions, split by what
/// traces it (see [`cpu_units`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CpuWork {
    /// Sun rays: each sun and sun-path sample on its own grid.
    pub suns: f64,
    /// Lamp rays.
    pub lamps: f64,
    /// The sky's terrain: horizon walks (in rays' worth) or fixed directions.
    pub sky: f64,
    /// The sky's mesh directions (rays tested against the meshes alone).
    pub mesh_directions: f64,
    /// Triangles of the placed meshes.
    pub triangles: f64,
}

/// The cpu baker's work per lumel: lattice points a lumel owns per light direction,
/// each on its own grid (a sun-path sample on the coarser grid
/// [`crate::cpu::adaptive::Adaptive::grid_for_sun`] gives it: counting every sample on
/// the sun grid predicted 29.8 s for village-summer, which bakes in 1.1 s), lamps on
/// the sun grid with the unshadowed term at every stratum.
pub fn cpu_work(scene: &Scene, opts: &BakeOptions) -> CpuWork {
    let set = crate::scene::lighting::LightSet::new(&scene.lights);
    let (terrain_sky, mesh_sky) = cpu_sky_directions(scene, opts);
    let triangles = scene
        .meshes
        .iter()
        .map(|m| m.mesh.triangles.len() as f64)
        .sum::<f64>();
    let points = |g: Grid, stretch: [u32; 2]| {
        let cx = (g.coarse * stretch[0]) as f64;
        let cz = (g.coarse * stretch[1]) as f64;
        // Lattice points a lumel owns, plus refinement measured at about a fifth of a
        // lattice's worth of fine rays per point.
        cx * (cz + 1.0) * (1.0 + 0.2 * g.fine as f64)
    };
    match crate::bake::cpu_sampling(opts, scene) {
        crate::cpu::Sampling::Plain(n) => {
            let strata = (n * n) as f64 * 0.5;
            CpuWork {
                suns: strata * set.suns.len() as f64,
                lamps: strata * set.lamps.len() as f64,
                sky: strata * terrain_sky,
                mesh_directions: strata * mesh_sky,
                triangles,
            }
        }
        crate::cpu::Sampling::Adaptive(a) => CpuWork {
            suns: set
                .suns
                .iter()
                .map(|s| points(a.grid_for_sun(s.of), a.stretch))
                .sum(),
            lamps: set.lamps.len() as f64 * CPU_LAMP_POINTS,
            sky: terrain_sky * points(a.sky, a.stretch),
            mesh_directions: mesh_sky * points(a.sky, a.stretch),
            triangles,
        },
    }
}

/// A sun ray's cost against a sky point-direction's: a sun ray stops at the first
/// cell above it, often within a few cells, while the sky's rays and walks go to the
/// terrain's edge. Fitted as [`CPU_CELLS_EXPONENT`]: jacksboro-insolation (58 sun-path
/// samples, no sky) traces 24 M rays in 2.7 s and hills 1.4 M rays with 1.2 M horizon
/// walks in 2.1 s; counting a sun ray as a sky one predicted 2.6× the time of
/// jacksboro-insolation and 2.9× village-summer's.
const CPU_SUN_RAY: f64 = 0.25;
/// A sky mesh direction's cost against a terrain one: a ray tested against the meshes'
/// tree alone, dearer with more triangles (fitted as [`CPU_CELLS_EXPONENT`]; village,
/// 48 triangles: 15 M rays and 2.1 s against hills' 2.1 s without them; forest,
/// 108 800: 30 M rays in 8.7 s).
fn cpu_mesh_direction(triangles: f64) -> f64 {
    0.06 * (1.0 + triangles).log2()
}

/// The cpu baker's work in units of one lattice point and direction on one thread
/// (what [`Coefficients::cpu_ms_per_point`] prices): [`cpu_work`] weighted by what each
/// part's rays cost, times the lumels and the heightmap's walk factor. Meshes make
/// sun and lamp rays dearer by log2(triangles) / 16 (fitted as [`CPU_CELLS_EXPONENT`]).
pub fn cpu_units(scene: &Scene, opts: &BakeOptions) -> f64 {
    units(scene, opts, false)
}

/// [`cpu_units`] of the terrain's sky alone: its horizon walks (what the Vulkan
/// baker's horizon sky makes on the device, the same lattice and sectors).
pub fn cpu_sky_units(scene: &Scene, opts: &BakeOptions) -> f64 {
    units(scene, opts, true)
}

/// The heightmap's walk factor: a ray or walk crosses more cells on a larger one.
fn walk_factor(scene: &Scene) -> f64 {
    let hm = &scene.terrain.heightmap;
    let cells = (hm.width as f64 - 1.0).max(1.0) * (hm.height as f64 - 1.0).max(1.0);
    CPU_AT_255_CELLS * (cells / (255.0 * 255.0)).powf(CPU_CELLS_EXPONENT)
}

/// [`cpu_units`], or with `sky_only` its terrain sky's share.
fn units(scene: &Scene, opts: &BakeOptions, sky_only: bool) -> f64 {
    let w = cpu_work(scene, opts);
    // Object texels are sampled as lumels are (docs/objects.md), but a small mesh's
    // texel (a tree's) refines nearly everywhere: [`CPU_SMALL_MESH_TEXEL`].
    let texel_cost = match MeshDetail::of(scene, opts.size, opts.objects) {
        MeshDetail::SmallTexels => CPU_SMALL_MESH_TEXEL,
        _ => 1.0,
    };
    let mesh_factor = 1.0 + (1.0 + w.triangles).log2() / 16.0;
    let per_point = |w: &CpuWork| {
        (w.suns * CPU_SUN_RAY + w.lamps) * mesh_factor
            + w.sky
            + w.mesh_directions * cpu_mesh_direction(w.triangles)
    };
    let per_lumel = per_point(&w);
    if sky_only {
        let w = CpuWork {
            suns: 0.0,
            lamps: 0.0,
            mesh_directions: 0.0,
            ..w
        };
        return opts.size.0 as f64 * opts.size.1 as f64 * per_point(&w) * walk_factor(scene);
    }
    // A texel's grid is its quality's alone (`bake::objects::texel_grid`), while a
    // lumel's lattice grows with the heightmap cells it spans: a texel costs what a
    // lumel of one cell does (the forest at 64², cpu: 22.5 s measured, 296 s
    // predicted when texels were priced as its 4 × 4-cell lumels; benches/auto.sh with
    // FLAGS="--size 64").
    let per_texel = per_point(&cpu_work(scene, &one_cell_per_lumel(scene, opts)));
    let lumels = opts.size.0 as f64 * opts.size.1 as f64;
    let texels = texel_cost * cpu_texels(scene, opts);
    let g = super::bounce::gather(scene, opts);
    let gather = (g.points * g.points * g.rays * g.rays) as f64;
    // A gather ray's first hit walks the relief: canyon's cost 2.2× the summer
    // village's (216 and 97 ns, `--stats` bounce rays and phases), whose surfaces are
    // 1.86× and 1.02× their maps; the houses' 48 triangles add nothing seen.
    let bounces = if opts.bounces > 0 {
        let map = opts.size.0 as f64 * opts.size.1 as f64;
        let relief = terrain_surface_lumels(scene, opts.size) / map;
        opts.bounces as f64 * gather * CPU_BOUNCE_RAY * relief
    } else {
        0.0
    };
    (lumels * (per_lumel + bounces) + texels * (per_texel + bounces)) * walk_factor(scene)
}

/// `opts` on a lightmap at least as fine as the heightmap's cells (a lumel spans one
/// cell or less), the rest unchanged.
fn one_cell_per_lumel(scene: &Scene, opts: &BakeOptions) -> BakeOptions {
    let hm = &scene.terrain.heightmap;
    let cells = |n: usize| n.saturating_sub(1).max(1) as u32;
    BakeOptions {
        size: (
            opts.size.0.max(cells(hm.width)),
            opts.size.1.max(cells(hm.height)),
        ),
        ..opts.clone()
    }
}

/// A small mesh's mapped texel against a lumel for the cpu baker: forest at 256²,
/// `normal`, cpu, objects on against off (`lumel bake scenes/forest.ini --backend cpu
/// --objects|--no-objects --stats s.json`, 2026-12-22, this VM): 101.8 s against 7.5 s,
/// 298.7 M rays against 30.0 M, so its 255 932 mapped texels took 94.4 s, 3.8 times
/// what the model priced a lumel at. (The villages' houses, large meshes, cost a lumel's
/// worth: benches/auto.sh.)
const CPU_SMALL_MESH_TEXEL: f64 = 3.8;

/// The texels the cpu bakes: the laid-out atlas's mapped ones where objects are on
/// (laying it out takes milliseconds: the forest's 550 instances 13 ms of xatlas), else
/// the estimate bounces use (the atlas meshes reflect from).
/// (The bake lays it out again: 0.19 s of the forest's 45 s Vulkan bake, `--stats`
/// `objects.atlas_ms`. An atlas that cannot be built is the bake's error to report, so
/// here it falls back to the estimate.)
fn cpu_texels(scene: &Scene, opts: &BakeOptions) -> f64 {
    match super::objects::atlas(scene, opts) {
        Ok(Some((atlas, _))) => atlas.mapped_count() as f64,
        Ok(None) | Err(_) => super::objects::estimated_texels(scene, opts),
    }
}

/// A bounce's gather ray (a first hit and a bilinear look-up) against a unit, on a
/// surface as large as its map (the ray's cost grows with the relief, above). Fitted
/// on the same two bakes on the cpu (`--backend cpu`): 33.6 M and 36.7 M gather rays
/// in 7.3 and 3.6 s; the whole bakes are then predicted at 0.87× and 0.84× (were 0.52×
/// and 0.90× with 0.5 a ray and no relief).
const CPU_BOUNCE_RAY: f64 = 0.58;

/// The cpu sky's directions in rays' worth: (the terrain's — a horizon sky's sectors
/// at [`HORIZON_WALK_RAYS`] each, or the fixed set's K —, the meshes' directions where
/// there are meshes); (0, 0) without an ambient light.
fn cpu_sky_directions(scene: &Scene, opts: &BakeOptions) -> (f64, f64) {
    if !has_ambient(scene) {
        return (0.0, 0.0);
    }
    match opts.cpu_sky_on(scene) {
        crate::cpu::sky::Sky::Fixed(k) => (k as f64, 0.0),
        crate::cpu::sky::Sky::Horizon {
            sectors,
            mesh_directions,
            ..
        } => {
            let meshes = if scene.meshes.is_empty() { 0.0 } else { 1.0 };
            (
                sectors as f64 * HORIZON_WALK_RAYS,
                meshes * mesh_directions as f64,
            )
        }
    }
}

/// Predicted ms of the cpu baker on this run's threads.
pub fn predict_cpu_ms(scene: &Scene, opts: &BakeOptions, c: &Coefficients) -> f64 {
    let threads = rayon::current_num_threads().max(1) as f64;
    cpu_units(scene, opts) * c.cpu_ms_per_point / threads
}

/// The Vulkan baker's work: what it draws and counts, and its host-side lamp term.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VulkanUnits {
    /// Triangles drawn, summed over every view and pass.
    pub triangles: f64,
    /// Framebuffer pixels counted.
    pub pixels: f64,
    /// Lamps × lumels (each lamp's unshadowed term G on the host).
    pub lamp_lumels: f64,
    /// Views × lumels: each view's facing term on the host, and what else grows with
    /// the lightmap per view (the fit in [`Coefficients::DEVELOPMENT`]).
    pub view_lumels: f64,
    /// The terrain's sky from horizons on the device, in the cpu's units
    /// ([`cpu_sky_units`]; 0 where the sky is drawn by rasters).
    pub horizon_sky: f64,
}

/// The Vulkan baker's units for `opts`; None where it cannot bake them (`reference`).
pub fn vulkan_units(scene: &Scene, opts: &BakeOptions) -> Option<VulkanUnits> {
    use crate::gpu::bake::plan::{sky_pixels, sun_path_pixels};
    let set = crate::scene::lighting::LightSet::new(&scene.lights);
    let sky = vulkan_sky_directions(scene, opts);
    let hm = &scene.terrain.heightmap;
    let terrain_tris = 2.0 * (hm.width as f64 - 1.0) * (hm.height as f64 - 1.0);
    let mesh_tris = scene
        .meshes
        .iter()
        .map(|m| m.mesh.triangles.len() as f64)
        .sum::<f64>();
    let lumels = opts.size.0 as f64 * opts.size.1 as f64;
    let s = super::vulkan::vulkan_sampling(opts, scene).ok()?;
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
        + match sky > 0.0 {
            true => sky * sky_pixels(&s, opts.sky_directions(scene)).powi(2),
            false => 0.0,
        };
    let texels = super::objects::estimated_texels(scene, opts);
    let pixels = (lumels + texels) * (su * sv / (side * side)) * passes * per_lumel;
    // A lamp: six cube faces drawn, and its term G on the host at every lumel.
    let lamps = set.lamps.len() as f64;
    let views = set.suns.len() as f64 + sky + 6.0 * lamps;
    // A bounce: D ray-bundle rasters of everything, at half a lumel a pixel, every
    // pixel's list of surface crossings sorted and paired (docs/bounces.md): the lists
    // hold the surface's area, not the map's (canyon's: 1.86× its lumels).
    let bundles = opts.bounces as f64 * super::bounce::vulkan_directions(opts.quality) as f64;
    let surface = if bundles > 0.0 {
        terrain_surface_lumels(scene, opts.size)
    } else {
        lumels
    };
    Some(VulkanUnits {
        triangles: (views * passes + bundles) * (terrain_tris + mesh_tris),
        pixels: pixels + bundles * 4.0 * (surface + texels) * VULKAN_BUNDLE_PIXEL,
        lamp_lumels: lamps * lumels,
        view_lumels: views * (lumels + texels),
        horizon_sky: match has_ambient(scene) && super::vulkan::sky_by_horizons(scene, opts) {
            true => cpu_sky_units(scene, opts),
            false => 0.0,
        },
    })
}

/// The device's horizon sky on a software device (lavapipe on the same cores) against
/// the cpu baker's own horizon walks, unit for unit: the sky-only hills at 256²
/// (`scenes/hills.ini` without its sun), `normal`, this VM (2 cores), 2026-12-25.
const LAVAPIPE_HORIZON_FACTOR: f64 = 1.4;

/// The terrain's surface area in lumels of a `size` map (its horizontal area is
/// `size`'s lumels).
fn terrain_surface_lumels(scene: &Scene, size: (u32, u32)) -> f64 {
    let t = crate::geometry::terrain::Terrain::from_spec(&scene.terrain);
    let lumel = (t.sx as f64 / size.0 as f64) * (t.sz as f64 / size.1 as f64);
    crate::geometry::terrain::patch_areas(&t, size.0, size.1)
        .iter()
        .sum::<f64>()
        / lumel
}

/// A ray-bundle pixel against a light view's: each is a list node sorted, paired and
/// moved both ways, and a bundle holds one a surface crossing, so they are counted
/// from the terrain's surface area, not its map's. Fitted on the bounce phases of
/// `--stats` (`lumel bake scenes/{canyon,village-summer}.ini --backend vulkan --stats
/// s.json`, 256², `normal`, two bounces of 96 bundles, 2026-12-22, this VM, with the
/// calibration measured just before): 106 and 70 ms a bundle; less the triangles'
/// 13.8 and 0.9 ms, 6.0 and 6.5 light-view pixels a list pixel over surfaces of 1.86
/// and 1.02 times their maps (with the map's area they disagreed, 11.1 and 6.6). The
/// 3.6 used before was fitted against a calibration measured while this VM ran
/// slower, and the whole bench's bounce scenes ran at 0.61–0.66× their predictions
/// twice with fresh ones (docs/benchmarks.md).
const VULKAN_BUNDLE_PIXEL: f64 = 6.2;

/// Predicted ms of the Vulkan baker on a software device (without starting Vulkan,
/// which `auto` has done before it asks).
pub fn predict_vulkan_ms(scene: &Scene, opts: &BakeOptions, c: &Coefficients) -> f64 {
    let Some(u) = vulkan_units(scene, opts) else {
        return f64::INFINITY;
    };
    c.vulkan_fixed_ms
        + u.triangles * c.vulkan_ms_per_triangle
        + u.pixels * c.vulkan_ms_per_pixel
        + u.view_lumels * c.vulkan_ms_per_view_lumel
        + u.lamp_lumels * VULKAN_MS_PER_LAMP_LUMEL * c.host_scale()
        + u.horizon_sky * c.cpu_ms_per_point * LAVAPIPE_HORIZON_FACTOR
            / rayon::current_num_threads().max(1) as f64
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

    fn development() -> Calibration {
        Calibration::development(None)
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
        assert_eq!(
            decide(&scene, &opts, Some(&gpu), development).choice,
            Choice::Vulkan
        );
        assert_eq!(decide(&scene, &opts, None, development).choice, Choice::Cpu);
        opts.quality = Quality::Reference;
        let d = decide(&scene, &opts, Some(&gpu), development);
        assert_eq!(d.choice, Choice::Cpu);
        assert!(d.reason.contains("reference"), "{}", d.reason);
    }

    #[test]
    fn on_a_software_device_the_cheaper_prediction_wins() {
        let (scene, mut opts) = hills();
        let sw = device("cpu");
        let dev = Coefficients::DEVELOPMENT;
        let d = decide(&scene, &opts, Some(&sw), development);
        assert!(d.reason.contains("predicted"), "{}", d.reason);
        let (c, v) = (
            predict_cpu_ms(&scene, &opts, &dev),
            predict_vulkan_ms(&scene, &opts, &dev),
        );
        assert!(c > 0.0 && v > 0.0);
        // Work grows with lumels for the ray tracer much faster than for texel mapping,
        // whose per-triangle cost does not depend on the lightmap: a tiny lightmap is the
        // cpu's, a huge one the rasteriser's.
        opts.size = (16, 16);
        assert_eq!(
            decide(&scene, &opts, Some(&sw), development).choice,
            Choice::Cpu
        );
        // hills at 1024², `draft`: since its sky is the horizons on the device, the
        // Vulkan baker's sky costs about the cpu's walks again, and on lavapipe (the
        // same two cores) the cpu wins: Vulkan 11.0 s, cpu 7.4 s (2026-12-25, this VM,
        // `lumel bake scenes/hills.ini --size 1024 --quality draft --stats`; it was
        // Vulkan 7.0 s, the cpu's trace 8.6 s with the sky by rasters). The prediction
        // picks the cpu and sees Vulkan about that much slower.
        opts.size = (1024, 1024);
        opts.quality = Quality::Draft;
        let d = decide(&scene, &opts, Some(&sw), development);
        assert_eq!(d.choice, Choice::Cpu, "{}", d.reason);
        let ratio = predict_vulkan_ms(&scene, &opts, &dev) / predict_cpu_ms(&scene, &opts, &dev);
        assert!(
            (1.0..2.2).contains(&ratio),
            "predicted Vulkan / cpu {ratio}"
        );
        opts.quality = Quality::Normal;
        // More sky directions cost both more.
        opts.size = (256, 256);
        let k = |k| BakeOptions {
            sky_samples: Some(k),
            ..opts.clone()
        };
        let (few, more) = (k(32), k(128));
        assert!(predict_cpu_ms(&scene, &more, &dev) > 2.0 * predict_cpu_ms(&scene, &few, &dev));
        assert!(
            predict_vulkan_ms(&scene, &more, &dev) > 2.0 * predict_vulkan_ms(&scene, &few, &dev)
        );
    }
    #[test]
    fn a_texel_costs_the_cpu_the_same_on_any_lightmap() {
        // A texel's samples are its quality's grid whatever the lumels around it; a
        // lumel's lattice grows with the cells it spans (4 × 4 at 64² on the forest).
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/forest.ini");
        let scene = Scene::load(&dir).expect("shipped scene");
        let per_texel = |n: u32| {
            let mut opts = BakeOptions::from_scene(&scene);
            opts.size = (n, n);
            opts.objects = true;
            let with = cpu_units(&scene, &opts);
            let texels = cpu_texels(&scene, &opts);
            opts.objects = false;
            (with - cpu_units(&scene, &opts)) / texels
        };
        let (coarse, shipped) = (per_texel(64), per_texel(256));
        assert!(
            (coarse / shipped - 1.0).abs() < 0.02,
            "a texel's units at 64²: {coarse:.1}, at 256²: {shipped:.1}"
        );
    }
}

#[cfg(test)]
mod fit {
    //! `cargo test --release --lib bake::auto::fit -- --ignored --nocapture`: the
    //! model's parts per shipped scene, for fitting its weights against measured times.
    use super::*;

    #[test]
    #[ignore]
    fn print_parts() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
        let mut names: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "ini"))
            .collect();
        names.sort();
        // And any others named (benches/auto.sh's generated 1024² scene).
        if let Ok(more) = std::env::var("LUMEL_FIT_SCENES") {
            names.extend(more.split(':').map(std::path::PathBuf::from));
        }
        for p in names {
            let scene = Scene::load(&p).unwrap();
            let mut opts = BakeOptions::from_scene(&scene);
            // LUMEL_FIT_SIZE=N: the scenes at N² (a lightmap coarser than the heightmap).
            if let Some(n) = std::env::var("LUMEL_FIT_SIZE")
                .ok()
                .and_then(|v| v.parse().ok())
            {
                opts.size = (n, n);
            }
            let w = cpu_work(&scene, &opts);
            let v = vulkan_units(&scene, &opts);
            let lumels = opts.size.0 as f64 * opts.size.1 as f64;
            println!(
                "{:24} cpu {:?} units {:.3e} | vulkan {:?} | surface / map {:.3}",
                p.file_stem().unwrap().to_string_lossy(),
                w,
                cpu_units(&scene, &opts),
                v,
                terrain_surface_lumels(&scene, opts.size) / lumels
            );
        }
    }
}
