//! The Vulkan baker as a bake: resolves the options into [`VulkanParams`] once (the
//! quality's resolution and passes with explicit flags on top, the sky, the tiles, the
//! memory policy, the object atlas), runs `gpu::bake` and turns what it gives back into
//! a [`BakeOutput`]: texels finished, blur, and the statistics built as the cpu's are.

use super::quality::{MeshDetail, Quality};
use super::stats::BounceStats;
use super::stats::Tail;
use super::{bounce, memory, objects, BackendStats, BakeOptions, BakeOutput, Phase, Phases};
use crate::cpu::sky::{HorizonSky, Sky};
use crate::error::{Error, Result};
use crate::gpu::bake::horizon_sky::SkyByHorizons;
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
    let lit = atlas.as_ref().map(|(a, _)| a);
    // The estimate checked, kept for `--stats`.
    let estimated = std::cell::Cell::new(memory::Estimate::default());
    let memory_check = |framebuffer: u64| {
        estimated.set(check_memory(ctx, scene, opts, framebuffer, lit)?);
        Ok(())
    };
    let horizons = device_sky(scene, opts);
    // SPEC §2's exposed shares, from the geometry on the host: the device's lumels
    // borrow only wholly exposed neighbours' counts, and the rest are filled after.
    let t_cover = Instant::now();
    let terrain = crate::geometry::terrain::Terrain::from_spec(&scene.terrain);
    let shares = match scene.meshes.is_empty() {
        true => None,
        false => {
            let cpu_scene =
                crate::cpu::CpuScene::with_meshes(terrain.clone(), &scene.mesh_triangles());
            super::cover::lumel_shares(&cpu_scene, opts)
        }
    };
    // And the texels': those partly under the ground lend nothing either.
    let texel_shares = lit.map(|a| objects::texel_shares(a, &terrain));
    let shares_ms = ms_since(t_cover);
    let params = VulkanParams {
        sky_directions: match horizons {
            Some(_) => 0,
            None => opts.sky_directions(scene),
        },
        region: opts.region,
        atlas: lit,
        horizon_sky: horizons.as_ref(),
        exposed: shares.as_deref(),
        texel_exposed: texel_shares.as_deref(),
        ..vulkan_params(scene, opts, &memory_check)?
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
    let mut lightmap = Lightmap {
        width: opts.size.0,
        height: opts.size.1,
        data: baked.lumels,
    };
    let t_cover = Instant::now();
    let covered_lumels = shares
        .as_ref()
        .map_or(0, |s| super::cover::expose_by(opts, &mut lightmap, s, true));
    let objects = match (atlas, texel_shares) {
        (Some((a, atlas_ms)), Some(shares)) if !hidden && opts.keep_objects => {
            Some(objects::finish(a, baked.texels, atlas_ms, &shares))
        }
        _ => None,
    };
    let cover_ms = shares_ms + ms_since(t_cover);
    let t_blur = Instant::now();
    lightmap.blur(opts.blur);
    let mut phases = Phases::default();
    for (phase, ms) in [
        (Phase::Load, ms[0]),
        (Phase::Init, ms[1]),
        (Phase::Atlas, atlas_ms),
        (Phase::Prepare, baked.phases.prepare + cover_ms),
        (Phase::Render, baked.phases.render),
        (Phase::Transfer, baked.phases.transfer),
        (Phase::Evaluate, baked.phases.evaluate),
    ] {
        phases.set(phase, ms);
    }
    if horizons.is_some() {
        phases.set(Phase::Sky, baked.phases.sky);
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
    if let Some(h) = &horizons {
        stats.sky = format!(
            "horizons in {} sectors on the device (refined over {})",
            h.sky.n, h.sky.refine
        );
    }
    stats.bounce = bounced;
    stats.covered_lumels = covered_lumels;
    stats.covered_texels = objects.as_ref().map(|o| o.covered);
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
    let mut input =
        bounce::vulkan_input(scene, opts, &terrain, atlas, &baked.lumels, &baked.texels)?;
    let (sun_map, sun_ms) = match sun_map(ctx, scene, opts, &baked.lumels)? {
        Some((m, ms)) => (Some(m), ms),
        None => (None, 0.0),
    };
    let sun_factor = sun_map.as_ref().map(|m| m.factor);
    input.sun_map = sun_map;
    let mut out = crate::gpu::bounce(ctx, &input)?;
    // The suns' bakes are the first bounce's (the cpu counts its suns' bake there too).
    if let Some(first) = out.bounce_ms.first_mut() {
        *first += sun_ms;
    }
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
        sun_map: sun_factor,
        sun_map_ms: sun_factor.map(|_| sun_ms),
    })
}

/// How much finer than the lightmap the first bounce's sun map is: two of its lumels
/// along a heightmap cell, at most 4 (None below 2: the lightmap is that fine itself).
pub fn sun_map_factor(scene: &Scene, size: (u32, u32)) -> Option<u32> {
    let hm = &scene.terrain.heightmap;
    let x = (hm.width as f64 - 1.0) / size.0 as f64;
    let z = (hm.height as f64 - 1.0) / size.1 as f64;
    let f = (2.0 * x.max(z)).ceil().clamp(1.0, 4.0) as u32;
    (f >= 2).then_some(f)
}

/// The first bounce's sun map (docs/bounces.md, "E_0 at the hit") where `opts` takes
/// the suns at the hit ([`bounce::suns_at_hits`]), the scene has a sun and the
/// lightmap is coarser than half a heightmap cell: the suns baked alone by texel
/// mapping at the lightmap's size (taken out of `lumels`, E_0) and at F times it, and
/// the milliseconds both took.
fn sun_map(
    ctx: &Context,
    scene: &Scene,
    opts: &BakeOptions,
    lumels: &[[f32; 3]],
) -> Result<Option<(crate::gpu::SunMap, f64)>> {
    let on = opts
        .suns_at_hits
        .unwrap_or_else(|| bounce::suns_at_hits(opts.quality));
    let factor = sun_map_factor(scene, opts.size);
    let Some(factor) = factor.filter(|_| on) else {
        return Ok(None);
    };
    let mut suns = scene.clone();
    // An image sky's suns (split out of its map) are suns too.
    let split = crate::scene::lighting::LightSet::new(&scene.lights)
        .image
        .map(|sky| sky.suns.clone())
        .unwrap_or_default();
    suns.lights.retain(|l| l.toward_light().is_some());
    suns.lights
        .extend(split.into_iter().map(|s| crate::scene::lighting::Light {
            name: String::new(),
            kind: crate::scene::lighting::LightKind::Directional { travel: -s.toward },
            color: s.color,
        }));
    if suns.lights.is_empty() {
        return Ok(None);
    }
    let t = Instant::now();
    let own = suns_alone(ctx, &suns, opts, opts.size)?;
    let fine_size = (opts.size.0 * factor, opts.size.1 * factor);
    let fine = suns_alone(ctx, &suns, opts, fine_size)?;
    let rest = lumels
        .iter()
        .zip(&own)
        .map(|(e, s)| [e[0] - s[0], e[1] - s[1], e[2] - s[2]])
        .collect();
    let map = crate::gpu::SunMap { rest, fine, factor };
    Ok(Some((map, ms_since(t))))
}

/// `suns` (a scene whose lights are its suns) baked by texel mapping over the terrain
/// at `size` with `opts`' sampling, every mesh an occluder: the lumels before blur.
fn suns_alone(
    ctx: &Context,
    suns: &Scene,
    opts: &BakeOptions,
    size: (u32, u32),
) -> Result<Vec<[f32; 3]>> {
    let opts = BakeOptions {
        size,
        objects: false,
        region: None,
        ..opts.clone()
    };
    let memory_check =
        |framebuffer: u64| check_memory(ctx, suns, &opts, framebuffer, None).map(|_| ());
    // No sky: the sky's directions are not drawn.
    let params = vulkan_params(suns, &opts, &memory_check)?;
    let baked = crate::gpu::bake(ctx, suns, &params, &crate::progress::NoProgress)?;
    Ok(baked.lumels)
}

/// Checks the memory a bake of `scene` with `opts` needs for a `framebuffer`-pixel
/// raster (and `atlas`) against the host's and the device's limits; the estimate.
fn check_memory(
    ctx: &Context,
    scene: &Scene,
    opts: &BakeOptions,
    framebuffer: u64,
    atlas: Option<&crate::geometry::objects::ObjectAtlas>,
) -> Result<memory::Estimate> {
    let need = memory::estimate(scene, opts, true, framebuffer, atlas);
    memory::check(need.host, memory::host_limit()?, "host")?;
    memory::check(
        need.device,
        memory::device_limit(ctx.device_memory())?,
        "device",
    )?;
    Ok(need)
}

/// `opts`' device parameters for the terrain alone over the whole lightmap, no sky
/// directions (a bake sets its sky, region and atlas on top).
fn vulkan_params<'a>(
    scene: &Scene,
    opts: &BakeOptions,
    memory_check: &'a dyn Fn(u64) -> Result<()>,
) -> Result<VulkanParams<'a>> {
    Ok(VulkanParams {
        size: [opts.size.0, opts.size.1],
        sampling: vulkan_sampling(opts, scene)?,
        sky_directions: 0,
        sky_measure: opts.sky_measure(),
        tile_max: opts.tile_max,
        reduce: opts.reduce,
        region: None,
        atlas: None,
        horizon_sky: None,
        exposed: None,
        texel_exposed: None,
        memory_check,
    })
}

/// Whether the Vulkan baker takes `scene`'s sky from horizons on the device
/// ([`crate::gpu::bake::horizon_sky`]): a sky without `--sky-samples` (which keeps the
/// study's fixed set by rasters) over a terrain without meshes (their share of the sky
/// is still taken by the rasters of the fixed set).
pub fn sky_by_horizons(scene: &Scene, opts: &BakeOptions) -> bool {
    takes_horizons(
        scene,
        opts,
        &crate::scene::lighting::LightSet::new(&scene.lights),
    )
}

/// [`sky_by_horizons`] with the scene's `lights` already gathered.
fn takes_horizons(
    scene: &Scene,
    opts: &BakeOptions,
    lights: &crate::scene::lighting::LightSet,
) -> bool {
    opts.sky_samples.is_none()
        && !scene.meshes.iter().any(|m| above_ground(scene, m))
        && lights.ambient.is_some()
        && lattice_fits(sky_lattice(scene, opts))
}

/// Whether placed mesh `m` can hide sky from the terrain: the top of its bounds at or
/// above the lowest heightmap vertex under them (where they reach beyond the terrain,
/// its lowest vertex of all: below it a mesh is under every point's horizontal). A
/// mesh wholly below the ground hides no sky, so it leaves the sky to the horizons (it
/// still occludes the suns' rasters, where it changes nothing either).
fn above_ground(scene: &Scene, m: &crate::scene::MeshSpec) -> bool {
    let (lo, hi) = m.world_corners().iter().fold(
        (
            glam::Vec3::splat(f32::INFINITY),
            glam::Vec3::splat(f32::NEG_INFINITY),
        ),
        |(lo, hi), c| (lo.min(*c), hi.max(*c)),
    );
    let t = &scene.terrain;
    let hm = &t.heightmap;
    let (w, h) = (hm.width.max(2), hm.height.max(2));
    let beyond = lo.x < 0.0 || lo.z < 0.0 || hi.x > t.size[0] || hi.z > t.size[1];
    let index =
        |v: f32, side: f32, n: usize| ((v / side * (n - 1) as f32).max(0.0) as usize).min(n - 1);
    let (i0, i1, j0, j1) = match beyond {
        true => (0, w - 1, 0, h - 1),
        false => (
            index(lo.x, t.size[0], w),
            (index(hi.x, t.size[0], w) + 1).min(w - 1),
            index(lo.z, t.size[1], h),
            (index(hi.z, t.size[1], h) + 1).min(h - 1),
        ),
    };
    let lowest = (j0..=j1)
        .flat_map(|j| (i0..=i1).map(move |i| hm.values[j * hm.width + i]))
        .fold(f32::INFINITY, f32::min)
        * t.height;
    hi.y >= lowest
}

/// The cpu's sky lattice for `opts` on `scene`: coarse cells along a lumel's x and z
/// sides (the quality's C times the heightmap cells a lumel spans), strata along a
/// coarse cell's side (its F).
fn sky_lattice(scene: &Scene, opts: &BakeOptions) -> ([u32; 2], u32) {
    let grid = opts.quality.cpu_sampling().sky;
    let [x, z] = crate::bake::quality::cells_per_lumel_axes(scene, opts.size);
    let coarse = [x, z].map(|c| grid.coarse * c.ceil() as u32);
    (coarse, grid.fine)
}

/// Whether a lumel's coarse cells and strata stay within what one invocation of
/// `glsl/horizon_lumels.comp` sums: lavapipe ends an invocation's loops after 65 535
/// iterations in all (gallivm's loop limiter, `LP_MAX_TGSI_LOOP_ITERATIONS`), so a
/// lightmap far coarser than its heightmap (a lumel over 32×32 cells at `normal`)
/// keeps the sky's fixed set by rasters.
fn lattice_fits(([cx, cz], f): ([u32; 2], u32)) -> bool {
    cx as u64 * cz as u64 * (f * f) as u64 <= 16384 && f <= 4
}

/// The cpu's horizon sky for `scene` under `opts` (its sectors as the cpu's sky pilot
/// chose them, the image sky's moments) on the cpu's sky lattice; None where the sky
/// is not taken from horizons ([`sky_by_horizons`]).
fn device_sky(scene: &Scene, opts: &BakeOptions) -> Option<SkyByHorizons> {
    let lights = crate::scene::lighting::LightSet::new(&scene.lights);
    if !takes_horizons(scene, opts, &lights) {
        return None;
    }
    let Sky::Horizon {
        sectors,
        mesh_directions,
        refine,
    } = opts.cpu_sky_on(scene)
    else {
        return None;
    };
    let measure = opts.sky_measure();
    let sky =
        HorizonSky::new(sectors, mesh_directions, refine, measure).under(lights.image.as_ref());
    let (coarse, fine) = sky_lattice(scene, opts);
    Some(SkyByHorizons {
        sky,
        coarse,
        fine,
        ambient: lights.ambient?,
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
    let lights = crate::scene::lighting::LightSet::new(&scene.lights);
    let horizons = takes_horizons(scene, opts, &lights);
    if opts.output == Quantity::Svf
        && opts.quality == Quality::High
        && opts.sky_samples.is_none()
        && !horizons
    {
        // Measured on jacksboro-svf at 242×256 (benches/gis.sh): K = 1024 and 6 px a
        // lumel side left mean |Δ| 0.0021 against high's 0.0015, in 302 s. Refused
        // rather than baked outside the promise.
        return Err(Error::Usage(
            "--output svf at --quality high: the Vulkan baker's fixed sky set does not yet keep high's bound for the sky-view factor (mean 0.0021 against 0.0015 on jacksboro-svf); use --backend cpu (or auto), or --quality normal".into(),
        ));
    }
    s.sun_pixels_per_lumel *= crate::bake::quality::image_sun_scale(scene);
    // Under an image sky whose sky is the horizons on the device only the suns and
    // lamps are drawn, and their shadow edges weigh against the map's E (SPEC §12): a
    // second jittered pass keeps an edge that runs along the raster's rows from
    // rounding the same way all along it. Measured on the valley under a Preetham map
    // with its sun split out (tests/image_sky.rs's `valley-sun`, 16², `normal`, against
    // the cpu `reference`, red): one pass mean / p99 |Δ| 0.0108 / 0.0507 (the floor's
    // lumel 0.05 dark), two 0.0080 / 0.0304, the cpu's own 0.0079 / 0.0304.
    if lights.image.is_some() && horizons {
        s.passes = s.passes.max(2);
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
