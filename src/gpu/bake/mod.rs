//! The texel-mapping bake (method B), as stages the orchestrator [`bake_on`] runs in
//! order: [`plan`] (directions, views, tiles; no device), then per direction the
//! [`light_pass`] into an R32_UINT index image, the [`reduction`] that counts each
//! lumel's pixels on the device (`--reduce gpu`) or on the host after a readback of
//! every pass (`--reduce readback`, the 2007 method), and the [`accumulation`] that
//! turns counts into light; one read-back of the lightmap at the end.

mod accumulation;
pub mod bundle_host;
pub mod bundles;
pub mod horizon_sky;
mod light_pass;
pub mod params;
pub mod plan;
mod reduction;
mod timer;

use super::commands::OneShot;
use super::mesh_geometry::MeshGeometry;
use super::{unsupported, Context};
use crate::error::Result;
use crate::geometry::terrain::Terrain;
use crate::progress::{ms_since, Progress};
use crate::scene::lighting::Measure;
use crate::scene::Scene;
use accumulation::Accumulation;
use light_pass::LightPass;
use plan::{Plan, TerrainGeometry};
use reduction::{Reduction, Stages, Tally};
use std::time::Instant;
use timer::{DeviceTimes, Timer};

pub use params::{Reduce, VulkanBaked, VulkanParams, VulkanPhases, VulkanSampling, VulkanStats};

/// With an explicit `--pixels-per-lumel P` (the sky's), how many times finer a sun is
/// rasterised. A sun weighs as much as the whole sky set together, and one direction's
/// counting error does not average out over K directions, so it gets the finer grid.
/// Without the flag the quality level sets both (bake/ resolves them).
pub const SUN_RESOLUTION_FACTOR: f64 = 4.0;

/// How many times the ground's own height in pixels a sky direction's view may grow
/// where relief stands up along a low direction (see
/// [`crate::geometry::light_view::LightView::fit`]).
pub const SKY_VIEW_BUDGET: f64 = 2.0;

/// The same for suns, which weigh as much as the whole sky set.
pub const SUN_VIEW_BUDGET: f64 = 4.0;

/// The largest tile side: a tile's index and depth images are 8 bytes a pixel, so
/// 4096² keeps them at 128 MiB.
pub const DEFAULT_TILE_MAX: u32 = 4096;

/// Bakes `scene` with the texel-mapping baker on `ctx`: the lumels (before blur), the
/// atlas's texels and the device's numbers. Waits for the device to go idle before it
/// returns, whatever happened.
pub fn bake(
    ctx: &Context,
    scene: &Scene,
    params: &VulkanParams,
    progress: &dyn Progress,
) -> Result<VulkanBaked> {
    let result = run(ctx, scene, params, progress);
    // SAFETY: idle wait before the context goes (every resource of `run` is dropped,
    // each after the fence of its last submission).
    unsafe {
        let _ = ctx.device.device_wait_idle();
    }
    let mut out = result?;
    out.stats.validation_messages = ctx.validation().then(|| ctx.validation_messages());
    Ok(out)
}

/// Names the stage an error came from.
fn in_stage<T>(stage: &'static str, r: Result<T>) -> Result<T> {
    r.map_err(|e| match e {
        e @ crate::Error::Stage { .. } => e,
        e => crate::Error::Stage {
            stage,
            cause: Box::new(e),
        },
    })
}

/// The test hook for faults: `LUMEL_FAULT=STAGE:lost` (or `:oom`) makes the bake fail
/// at `STAGE` (prepare, light pass, sky, read-back) as a device loss (or an out-of-device-
/// memory error) would, so that what a user sees then can be tested without a broken
/// device.
fn injected_fault(stage: &str) -> Result<()> {
    const STAGES: [&str; 4] = ["prepare", "light pass", "sky", "read-back"];
    let fault = crate::env::parsed(
        "LUMEL_FAULT",
        "STAGE or STAGE:lost, STAGE:oom or STAGE:panic, STAGE one of prepare, light pass, sky, read-back",
        |v| {
            let (at, kind) = v.split_once(':').unwrap_or((v, "lost"));
            let result = match kind {
                "oom" => ash::vk::Result::ERROR_OUT_OF_DEVICE_MEMORY,
                "lost" => ash::vk::Result::ERROR_DEVICE_LOST,
                // Stands for a panic in lumel or a dependency (tests/hardening.rs).
                "panic" => ash::vk::Result::ERROR_UNKNOWN,
                _ => return None,
            };
            STAGES.contains(&at).then(|| (at.to_string(), result))
        },
    )?;
    let Some((at, result)) = fault else {
        return Ok(());
    };
    if at != stage {
        return Ok(());
    }
    if result == ash::vk::Result::ERROR_UNKNOWN {
        panic!("injected by LUMEL_FAULT in the {stage} stage");
    }
    Err(super::GpuError::Vk {
        call: "vkQueueSubmit (injected by LUMEL_FAULT)",
        result,
    }
    .into())
}

/// The bake's plan over the points its views must hold: the terrain's, and each lit
/// mesh's corners (refused where the atlas exceeds the device's images).
fn fitted_plan(
    ctx: &Context,
    scene: &Scene,
    params: &VulkanParams,
    terrain: &Terrain,
    geometry: &TerrainGeometry,
) -> Result<Plan> {
    let max_dim = ctx.info.max_image_dimension_2d;
    let atlas = params.atlas;
    if let Some(a) = atlas {
        if a.size[0] > max_dim || a.size[1] > max_dim {
            return Err(unsupported(
                ctx,
                &format!(
                    "a {}x{} object atlas exceeds maxImageDimension2D {max_dim}",
                    a.size[0], a.size[1]
                ),
            ));
        }
    }
    let corners: Vec<glam::Vec3> = scene
        .meshes
        .iter()
        .flat_map(|m| m.world_corners())
        .collect();
    // A lit mesh must be in the views, not only between the light and the ground: its
    // corners join the points the views fit (a tower 45 high over a terrain 6 high lost
    // its top to low sky directions, its roof half its sky, without).
    // Each lit mesh's corners are also a group of their own, so a view of a mesh far
    // from the terrain draws only the two places (LightView::sparse).
    let lit: Vec<[glam::Vec3; 8]> = atlas.map_or(Vec::new(), |a| {
        a.instances
            .iter()
            .map(|i| scene.meshes[i.mesh].world_corners())
            .collect()
    });
    let mut fitted = geometry.points.clone();
    fitted.extend(lit.iter().flatten());
    let groups: Vec<&[glam::Vec3]> = std::iter::once(&geometry.points[..])
        .chain(lit.iter().map(|c| &c[..]))
        .collect();
    Plan::new(scene, params, terrain, &fitted, &corners, &groups, max_dim)
}

fn run(
    ctx: &Context,
    scene: &Scene,
    params: &VulkanParams,
    progress: &dyn Progress,
) -> Result<VulkanBaked> {
    let t_prepare = Instant::now();
    let [w, h] = params.size;
    let max_dim = ctx.info.max_image_dimension_2d;
    if w > max_dim || h > max_dim {
        return Err(unsupported(
            ctx,
            &format!("a {w}x{h} index texture exceeds maxImageDimension2D {max_dim}"),
        ));
    }
    let terrain = Terrain::from_spec(&scene.terrain);
    let geometry = TerrainGeometry::new(&terrain);
    let atlas = params.atlas;
    let plan = fitted_plan(ctx, scene, params, &terrain, &geometry)?;
    // With objects on, the meshes with texels are drawn by the object pipeline; the
    // others stay occluders.
    let in_atlas = |i: usize| atlas.is_some_and(|a| a.instances.iter().any(|inst| inst.mesh == i));
    let meshes = MeshGeometry::of(scene, |i| !in_atlas(i));
    let texels = atlas.map_or(0, |a| a.texel_count());
    (params.memory_check)(plan.framebuffer[0] as u64 * plan.framebuffer[1] as u64)?;

    let shots = OneShot::new(ctx)?;
    in_stage("prepare", injected_fault("prepare"))?;
    let mut accumulation = in_stage(
        "prepare",
        Accumulation::new(
            ctx,
            &shots,
            &terrain,
            plan.size,
            accumulated_rows(params.region, plan.size),
            atlas.cloned(),
            [params.exposed, params.texel_exposed],
        ),
    )?;
    let light = LightPass::new(
        ctx,
        &shots,
        &geometry,
        meshes,
        plan.size,
        plan.framebuffer,
        [1.0 / terrain.sx, 1.0 / terrain.sz],
        &accumulation.all_counts,
        atlas,
    )?;
    let mut reduction = Reduction::new(
        ctx,
        params.reduce,
        plan.framebuffer,
        plan.lumels() + texels,
        &accumulation.counts,
    )?;
    let mut timer = Timer::new(ctx, (plan.passes * plan.max_tiles * 4 + 4).max(8))?;
    let prepare_ms = ms_since(t_prepare);

    let t_bake = Instant::now();
    let mut tally = Tally::default();
    progress.set_total((plan.directions.len() + plan.lamps.len()) as u64);
    let views = plan
        .directions
        .iter()
        .zip(&plan.views)
        .map(|(d, v)| Job::View(d, v));
    for job in views.chain(plan.lamps.iter().map(Job::Lamp)) {
        let t = Instant::now();
        let (frames, weight) = match job {
            Job::View(d, view) => {
                accumulation.write_facing(ctx, -d.travel, d.measure)?;
                // A region draws, of each tile its lumels fall in, only their pixels:
                // each pixel drawn is the whole bake's, so the region's lumels are too.
                let keep = params
                    .region
                    .map(|r| plan::region_pixels(view, &terrain, plan.size, r, 2));
                (
                    plan::view_frames(view, plan.passes, keep),
                    (d.weight, d.measure),
                )
            }
            Job::Lamp(lamp) => {
                accumulation.write_lamp_facing(ctx, &terrain, &lamp.lamp)?;
                (lamp.frames(plan.passes), (lamp.lamp.color, Measure::Cosine))
            }
        };
        tally.host_ms += ms_since(t);
        let mut stages = Stages {
            ctx,
            shots: &shots,
            timer: &mut timer,
            light: &light,
            accumulation: &accumulation,
            lumels: (plan.lumels() + texels) as u32,
        };
        in_stage("light pass", injected_fault("light pass"))?;
        in_stage(
            "light pass",
            reduction.light(&mut stages, &frames, weight, &mut tally),
        )?;
        progress.inc(1);
    }
    let (horizon_walks, sky_ms) = sky_stage(ctx, &shots, &terrain, params, &accumulation)?;
    // The sky from horizons is in the light planes: no flat ambient on top.
    let flat = match horizon_walks {
        Some(_) => [0.0; 3],
        None => plan.flat_ambient,
    };
    in_stage("read-back", injected_fault("read-back"))?;
    let (lumels, texel_data, bytes) = in_stage(
        "read-back",
        accumulation.read_back(ctx, &shots, &mut timer, flat),
    )?;
    tally.bytes_read_back += bytes;
    let bake_wall_ms = ms_since(t_bake);
    let times = device_times(ctx, timer.times, &tally, bake_wall_ms);
    Ok(VulkanBaked {
        lumels,
        texels: texel_data,
        stats: VulkanStats {
            device: ctx.info.name.clone(),
            pixels: tally.pixels,
            passes: plan.passes,
            framebuffer: plan.framebuffer,
            tiles: plan.max_tiles,
            directions: (plan.directions.len() + 6 * plan.lamps.len()) as u32,
            sky_directions: plan.sky_directions,
            horizon_walks,
            bake_wall_ms,
            bytes_read_back: tally.bytes_read_back,
            reduce: params.reduce,
            validation_messages: None,
        },
        phases: VulkanPhases {
            prepare: prepare_ms,
            render: times.render,
            transfer: times.transfer,
            evaluate: times.evaluate,
            sky: sky_ms,
        },
    })
}

/// Adds the terrain's sky from horizons on the device to the accumulated rows'
/// lumels where `params` takes it so ([`horizon_sky`]): the lattice's horizon walks
/// (None without) and the stage's wall time, ms (lavapipe stamps a compute dispatch's
/// end before it has run: terraces' horizons at 8² lumels 333 ms stamped, 1 240 ms
/// wall).
fn sky_stage(
    ctx: &Context,
    shots: &OneShot,
    terrain: &Terrain,
    params: &VulkanParams,
    accumulation: &Accumulation,
) -> Result<(Option<u64>, f64)> {
    let Some(sky) = params.horizon_sky else {
        return Ok((None, 0.0));
    };
    let t = Instant::now();
    in_stage("sky", injected_fault("sky"))?;
    let rows = accumulated_rows(params.region, params.size);
    let walks = in_stage(
        "sky",
        horizon_sky::HorizonStage::new(
            ctx,
            shots,
            terrain,
            sky,
            params.size,
            rows,
            &accumulation.light,
        )
        .and_then(|stage| stage.run(ctx, shots)),
    )?;
    Ok((Some(walks), ms_since(t)))
}

/// The device's phases with the host's counting added to evaluate. Without timestamps
/// the device's share cannot be split: the wall time of the submissions counts as
/// render, host counting as evaluate.
fn device_times(ctx: &Context, mut t: DeviceTimes, tally: &Tally, wall_ms: f64) -> DeviceTimes {
    if ctx.info.timestamps {
        t.evaluate += tally.host_ms;
        t
    } else {
        DeviceTimes {
            render: wall_ms - tally.host_ms,
            transfer: 0.0,
            evaluate: tally.host_ms,
        }
    }
}

/// One light the bake draws: a direction with its orthographic view, or a lamp's cube
/// map. Both write their facing term, then go through the same light pass.
#[derive(Clone, Copy)]
enum Job<'p> {
    View(
        &'p plan::Direction,
        &'p crate::geometry::light_view::LightView,
    ),
    Lamp(&'p plan::LampPlan),
}

/// The rows a bake accumulates light for: a region's (what the part holds; the
/// shader still reads the counts of their neighbours, which the drawn tiles' margin
/// fills as in the whole bake), else all.
fn accumulated_rows(region: Option<[u32; 4]>, size: [u32; 2]) -> std::ops::Range<u32> {
    match region {
        Some([_, v0, _, h]) => v0.min(size[1])..(v0 + h).min(size[1]),
        None => 0..size[1],
    }
}
