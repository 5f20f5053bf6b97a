//! The Vulkan baker as a bake: resolves the options into [`VulkanParams`] once (the
//! quality's resolution and passes with explicit flags on top, the sky, the tiles, the
//! memory policy, the object atlas), runs `gpu::bake` and turns what it gives back into
//! a [`BakeOutput`]: texels finished, blur, and the statistics built as the cpu's are.

use super::quality::{MeshDetail, Quality};
use super::stats::BounceStats;
use super::stats::Tail;
use super::{bounce, memory, objects, BackendStats, BakeOptions, BakeOutput, Phase, Phases};
use crate::error::{Error, Result};
use crate::gpu::{Context, VulkanParams, VulkanSampling, SUN_RESOLUTION_FACTOR};
use crate::lightmap::Lightmap;
use crate::progress::{ms_since, Progress};
use crate::scene::quantity::Quantity;
use crate::scene::Scene;
use std::time::Instant;

/// Bakes `scene` with the Vulkan baker on a context it starts.
pub fn bake(
    scene: &Scene,
    opts: &BakeOptions,
    load_ms: f64,
    progress: &dyn Progress,
) -> Result<BakeOutput> {
    let start = Instant::now();
    let ctx = Context::new(opts.device.as_deref(), opts.validate)?;
    let init_ms = ms_since(start);
    bake_on(&ctx, scene, opts, progress, [load_ms, init_ms], start)
}

/// Bakes on a context that is already up (`auto` starts one to look at the device;
/// `preview` shares one with its bake); `ms` is [loading the scene, starting the
/// context], `start` when the bake began.
pub fn bake_on(
    ctx: &Context,
    scene: &Scene,
    opts: &BakeOptions,
    progress: &dyn Progress,
    ms: [f64; 2],
    start: Instant,
) -> Result<BakeOutput> {
    let (atlas, hidden) = bounce::atlas(scene, opts)?;
    let sampling = vulkan_sampling(opts, scene)?;
    let device_limit = ctx.device_memory();
    // The estimate checked, kept for `--stats`.
    let estimated = std::cell::Cell::new(memory::Estimate::default());
    let memory_check = |framebuffer: u64| {
        let need = memory::estimate(
            scene,
            opts,
            true,
            framebuffer,
            atlas.as_ref().map(|(a, _)| a),
        );
        estimated.set(need);
        memory::check(need.host, memory::host_limit()?, "host")?;
        memory::check(need.device, memory::device_limit(device_limit)?, "device")
    };
    let params = VulkanParams {
        size: [opts.size.0, opts.size.1],
        sampling,
        sky_directions: opts.sky_directions(scene),
        sky_measure: opts.sky_measure(),
        tile_max: opts.tile_max,
        reduce: opts.reduce,
        region: opts.region,
        atlas: atlas.as_ref().map(|(a, _)| a),
        memory_check: &memory_check,
    };
    let mut baked = crate::gpu::bake(ctx, scene, &params, progress)?;
    if let Some((a, _)) = &atlas {
        // Unmapped texels hold nothing; the flat ambient went to every one.
        for (t, e) in baked.texels.iter_mut().enumerate() {
            if !a.texels.is_mapped(t) {
                *e = [0.0; 3];
            }
        }
    }
    let bounced = match opts.bounces {
        0 => None,
        _ => Some(bounce_on(
            ctx,
            scene,
            opts,
            atlas.as_ref().map(|(a, _)| a),
            hidden,
            &mut baked,
        )?),
    };
    let atlas_ms = atlas.as_ref().map_or(0.0, |(_, ms)| *ms);
    let objects = match atlas {
        Some((a, atlas_ms)) if !hidden && opts.keep_objects => {
            Some(objects::finish(a, baked.texels, atlas_ms))
        }
        _ => None,
    };
    let mut lightmap = Lightmap {
        width: opts.size.0,
        height: opts.size.1,
        data: baked.lumels,
    };
    let t_blur = Instant::now();
    lightmap.blur(opts.blur);
    let mut phases = Phases::default();
    for (phase, ms) in [
        (Phase::Load, ms[0]),
        (Phase::Init, ms[1]),
        (Phase::Atlas, atlas_ms),
        (Phase::Prepare, baked.phases.prepare),
        (Phase::Render, baked.phases.render),
        (Phase::Transfer, baked.phases.transfer),
        (Phase::Evaluate, baked.phases.evaluate),
    ] {
        phases.set(phase, ms);
    }
    if let Some(b) = &bounced {
        for (k, ms) in b.bounce_ms.iter().enumerate() {
            phases.set(Phase::Bounce(k as u8 + 1), *ms);
        }
    }
    phases.set(Phase::Blur, ms_since(t_blur));
    let mut stats = Tail {
        phases,
        objects: objects.as_ref(),
        total_ms: ms[0] + ms_since(start),
        memory: estimated.get(),
    }
    .stats(opts, scene, BackendStats::Vulkan(baked.stats));
    stats.bounce = bounced;
    Ok(BakeOutput {
        lightmap,
        stats,
        objects,
    })
}

/// Adds the bounces to `baked`'s lumels and texels by ray bundles on `ctx`.
fn bounce_on(
    ctx: &Context,
    scene: &Scene,
    opts: &BakeOptions,
    atlas: Option<&crate::geometry::objects::ObjectAtlas>,
    hidden: bool,
    baked: &mut crate::gpu::VulkanBaked,
) -> Result<BounceStats> {
    let terrain = crate::geometry::terrain::Terrain::from_spec(&scene.terrain);
    let input = bounce::vulkan_input(scene, opts, &terrain, atlas, &baked.lumels, &baked.texels)?;
    let out = crate::gpu::bounce(ctx, &input)?;
    // `--reduce readback`: the lists each direction read back count with the rest.
    baked.stats.bytes_read_back += out.bytes_read_back;
    let mut light = out.light;
    let texels = light.split_off(baked.lumels.len());
    baked.lumels = light;
    if atlas.is_some() {
        baked.texels = texels;
    }
    Ok(BounceStats {
        rays: 0,
        points: 0,
        directions: input.directions,
        bounce_ms: out.bounce_ms,
        hidden_texels: match (atlas, hidden) {
            (Some(a), true) => a.mapped_count() as u64,
            _ => 0,
        },
        framebuffer: Some(out.framebuffer),
        long_lists: Some(out.long_lists),
        pairs: Some(out.pairs),
    })
}

/// The resolution and passes for `opts` on `scene`: the quality's, with explicit flags
/// on top. Pixels per lumel count along the finer of a lumel's side and a heightmap
/// cell's (see `Plan::new`), so a lumel spanning k cells gets k times as many. `reference` is a usage error: only
/// the cpu gives it.
pub fn vulkan_sampling(opts: &BakeOptions, scene: &Scene) -> Result<VulkanSampling> {
    let mut s = opts
        .quality
        .vulkan_sampling(MeshDetail::of(scene, opts.size, opts.objects))
        .ok_or_else(|| {
            Error::Usage(
                "--quality reference is the cpu baker's converged bake; use --backend cpu (or auto)"
                    .into(),
            )
        })?;
    if opts.output == Quantity::Svf && opts.quality == Quality::High && opts.sky_samples.is_none() {
        // Measured on jacksboro-svf at 242×256 (benches/gis.sh): K = 1024 and 6 px a
        // lumel side left mean |Δ| 0.0021 against high's 0.0015, in 302 s. Refused
        // rather than baked outside the promise.
        return Err(Error::Usage(
            "--output svf at --quality high: the Vulkan baker's fixed sky set does not yet keep high's bound for the sky-view factor (mean 0.0021 against 0.0015 on jacksboro-svf); use --backend cpu (or auto), or --quality normal".into(),
        ));
    }
    if let Some(p) = opts.pixels_per_lumel {
        s.sky_pixels_per_lumel = p;
        s.sun_pixels_per_lumel = p * SUN_RESOLUTION_FACTOR;
    }
    if let Some(p) = opts.passes {
        s.passes = p;
    }
    Ok(s)
}
