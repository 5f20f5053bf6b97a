//! One bake from a loaded scene to a lightmap, whichever backend, with its statistics.

pub mod auto;
pub mod backend;
pub mod bounce;
pub mod calibration;
pub mod cover;
pub mod memory;
pub mod objects;
pub mod quality;
pub mod region;
pub mod sky_pilot;
pub mod stats;
pub mod vulkan;

use crate::bake::quality::Quality;
use crate::cpu::{self, CpuParams, CpuScene, Sampling};
use crate::error::Result;
use crate::geometry::terrain::Terrain;
pub use crate::gpu::{Reduce, VulkanStats};
use crate::lightmap::Lightmap;
use crate::progress::Progress;
use crate::scene::quantity::Quantity;
use crate::scene::Scene;
use serde::Serialize;
pub use stats::{BackendStats, BakeStats, CpuStats, ObjectStats, Phase, Phases};
use std::time::Instant;

/// Which baker runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// The CPU ray tracer (method A).
    Cpu,
    /// The Vulkan texel-mapping baker (method B).
    Vulkan,
    /// The baker a cost model predicts to finish first at the quality (Vulkan on a
    /// hardware GPU, the cpu for `reference` or without a device); says which on stderr.
    Auto,
}

/// Everything a bake needs besides the scene; flags already merged with `[bake]`.
#[derive(Debug, Clone, PartialEq)]
pub struct BakeOptions {
    /// Lightmap size W×H.
    pub size: (u32, u32),
    /// K sky directions of the fixed set, given explicitly (`--sky-samples`,
    /// `[bake] skysamples`); None: each baker's sky from the quality.
    pub sky_samples: Option<u32>,
    /// The promised error (docs/command-line.md); each baker picks its parameters from it.
    pub quality: Quality,
    /// cpu: plain N×N sampling, given explicitly (flag or `[bake] supersample`).
    pub supersample: Option<u32>,
    /// Blur σ in lumels.
    pub blur: f32,
    /// Sky-set rotation seed (cpu).
    pub seed: Option<u64>,
    /// The requested backend.
    pub backend: Backend,
    /// Vulkan: where to count.
    pub reduce: Reduce,
    /// Vulkan: device index or name.
    pub device: Option<String>,
    /// Vulkan: jittered passes per light direction, given explicitly.
    pub passes: Option<u32>,
    /// Vulkan: enable the validation layer.
    pub validate: bool,
    /// Vulkan: largest light-view tile side in pixels (default 4096, capped by the device).
    pub tile_max: Option<u32>,
    /// Vulkan: light-camera pixels along a lumel's side for the sky, given explicitly
    /// (suns get [`crate::gpu::SUN_RESOLUTION_FACTOR`] times as many).
    pub pixels_per_lumel: Option<f64>,
    /// cpu: only rows `[start, end)` are baked (a region's or band's rows); the Vulkan
    /// baker bakes the whole map. None: every row.
    pub rows: Option<[u32; 2]>,
    /// Vulkan: a region U0,V0,W,H: only the light-view tiles its lumels fall in are
    /// drawn (`--tile-max` sets how fine that cut is). None: every tile.
    pub region: Option<[u32; 4]>,
    /// What the lumels hold: light, the sky-view factor or insolation (docs/gis.md).
    pub output: Quantity,
    /// Object lightmaps (docs/objects.md): the meshes get lumels of their own.
    pub objects: bool,
    /// With objects on, whether this bake keeps the atlas it lights: false for a part
    /// that does not hold it (docs/cluster.md). The cpu then skips the atlas (its
    /// terrain does not depend on it); Vulkan still draws the meshes as the whole bake
    /// does, so the terrain's pixels stay the whole's, and drops their texels.
    pub keep_objects: bool,
    /// The object atlas's texel size in world units (None: the terrain's lumel size).
    pub texel: Option<f32>,
    /// Diffuse bounces (0–8, docs/bounces.md).
    pub bounces: u32,
    /// Vulkan: ray-bundle directions a bounce, given explicitly (None: the quality's).
    pub bounce_directions: Option<u32>,
    /// cpu: the bounces' gather, given explicitly (None: the quality's,
    /// [`bounce::gather`]); the convergence test's doubled gather.
    pub bounce_gather: Option<cpu::bounce::Gather>,
    /// cpu with bounces over a lightmap coarser than its heightmap: bake at a lumel a
    /// cell and average each patch's cells ([`bounce::cell_map`]; None: at `reference`).
    pub cell_map: Option<bool>,
    /// cpu: whether the first bounce takes the suns at each hit point
    /// ([`bounce::suns_at_hits`]; None: at `high` and `reference`).
    pub suns_at_hits: Option<bool>,
    /// cpu, a part with bounces (docs/cluster.md "Bounces in parts"): what the last
    /// bounce gathers. E_0 and every earlier bounce cover the whole map, which the next
    /// bounce reads; None: the last bounce covers it too.
    pub last_bounce: Option<cpu::bounce::Scope>,
}

impl BakeOptions {
    /// The Vulkan baker's K sky directions: the explicit K, else the pilot's for the
    /// quality on `scene` ([`sky_pilot`]; worked out once a scene).
    pub fn sky_directions(&self, scene: &Scene) -> u32 {
        self.sky_samples.unwrap_or_else(|| {
            scene.memo.get_or(
                &format!("sky {} {}", self.quality, self.output.name()),
                || sky_pilot::vulkan_sky_directions(scene, self.quality, self.sky_measure()),
            )
        })
    }

    /// The cpu baker's sky estimator: the fixed set of the explicit K, else the
    /// quality's horizons.
    pub fn cpu_sky(&self) -> cpu::sky::Sky {
        match (self.sky_samples, self.quality.cpu_sky()) {
            (Some(k), _) => cpu::sky::Sky::Fixed(k),
            // By solid angle the meshes' share weighs the low directions a wall hides
            // as much as the steep ones, and the fixed set's error is the same for every
            // point at the same distance from a long wall, so it does not average out:
            // four times the directions. Measured beside a wall 8 high (tests/gis.rs):
            // mean |Δ| 0.0072 at K_m = 96, about 0.002 at 512.
            (
                None,
                cpu::sky::Sky::Horizon {
                    sectors,
                    mesh_directions,
                    refine,
                },
            ) if self.output == Quantity::Svf => cpu::sky::Sky::Horizon {
                sectors,
                mesh_directions: mesh_directions * 4,
                refine,
            },
            (None, sky) => sky,
        }
    }

    /// [`Self::cpu_sky`] for `scene`: under an image sky its horizons' sectors are the
    /// sky pilot's ([`sky_pilot::cpu_image_sectors`]; worked out once a scene).
    pub fn cpu_sky_on(&self, scene: &Scene) -> cpu::sky::Sky {
        match self.cpu_sky() {
            cpu::sky::Sky::Horizon {
                sectors,
                mesh_directions,
                refine,
            } if self.sky_measure() == cpu::sky::Measure::Cosine => cpu::sky::Sky::Horizon {
                sectors: scene
                    .memo
                    .get_or(&format!("cpu sectors {}", self.quality), || {
                        sky_pilot::cpu_image_sectors(scene, self.quality, sectors)
                    }),
                mesh_directions,
                refine,
            },
            sky => sky,
        }
    }

    /// The sky in a few words for titles: "K = 32" when given, else "the quality's sky".
    pub fn sky_label(&self) -> String {
        match self.sky_samples {
            Some(k) => format!("K = {k}"),
            None => "the quality's sky".into(),
        }
    }

    /// The scene's own settings, with the vulkan defaults.
    pub fn from_scene(scene: &Scene) -> Self {
        BakeOptions {
            size: scene.terrain.lightmap_size,
            sky_samples: scene.bake.sky_samples,
            quality: scene.bake.quality.unwrap_or(Quality::Normal),
            supersample: scene.bake.supersample,
            blur: scene.bake.blur,
            seed: scene.bake.seed,
            backend: Backend::Auto,
            reduce: Reduce::Gpu,
            device: None,
            passes: None,
            validate: false,
            tile_max: None,
            pixels_per_lumel: None,
            rows: None,
            region: None,
            output: scene.bake.output.map_or(Quantity::Light, |o| o.0),
            objects: scene.bake.objects,
            keep_objects: true,
            texel: scene.bake.texel,
            bounces: scene.bake.bounces,
            bounce_directions: None,
            bounce_gather: None,
            cell_map: None,
            suns_at_hits: None,
            last_bounce: None,
        }
    }

    /// How the bakers count a sky direction for this output: by solid angle for the
    /// sky-view factor, else by its cosine (A(p)).
    pub fn sky_measure(&self) -> cpu::sky::Measure {
        match self.output {
            Quantity::Svf => cpu::sky::Measure::SolidAngle,
            _ => cpu::sky::Measure::Cosine,
        }
    }
}

/// A finished bake.
#[derive(Debug, Clone)]
pub struct BakeOutput {
    /// The lightmap after blur.
    pub lightmap: Lightmap,
    /// Timings and counts (the `write` phase is added by whoever writes the file).
    pub stats: BakeStats,
    /// With objects on: the object atlas and its texels.
    pub objects: Option<objects::BakedObjects>,
}

pub use crate::progress::ms_since;

/// Bakes with the cpu baker. `load_ms` is the time spent loading the scene.
pub fn bake_cpu(
    scene: &Scene,
    opts: &BakeOptions,
    load_ms: f64,
    progress: &dyn Progress,
) -> Result<BakeOutput> {
    let start = Instant::now();
    // What is baked: `opts`, or the lightmap at a lumel a cell it averages down from
    // (`f` lumels a lumel).
    let at_cells = bounce::cell_map(scene, opts).map(|f| (f, bounce::at_cells(scene, opts, f)));
    let run = at_cells.as_ref().map_or(opts, |(_, o)| o);
    // The atlas first (milliseconds), so that the estimate counts its texels.
    let (atlas, hidden) = match run.keep_objects {
        true => bounce::atlas(scene, run)?,
        false => (None, false),
    };
    let need = memory::estimate(scene, run, false, 0, atlas.as_ref().map(|(a, _)| a));
    memory::check(need.host, memory::host_limit()?, "host")?;
    let mut phases = Phases::default();
    phases.set(Phase::Load, load_ms);
    if let Some((_, ms)) = &atlas {
        phases.set(Phase::Atlas, *ms);
    }
    let t = Instant::now();
    let cpu_scene =
        CpuScene::with_meshes(Terrain::from_spec(&scene.terrain), &scene.mesh_triangles());
    phases.set(Phase::Prepare, ms_since(t));
    let sampling = cpu_sampling(run, scene);
    let params = CpuParams {
        width: run.size.0,
        height: run.size.1,
        sky: run.cpu_sky_on(scene),
        measure: run.sky_measure(),
        sampling,
        seed: run.seed,
        rows: match run.rows {
            Some([a, b]) => a..b,
            None => 0..run.size.1,
        },
    };
    let t = Instant::now();
    let baked = cpu::bake(&cpu_scene, &scene.lights, &params, progress);
    let mut rays = baked.rays;
    let trace_ms = ms_since(t);
    phases.set(Phase::Trace, trace_ms);
    let mut mesh_light = bounce::MeshLight {
        atlas: None,
        hidden,
    };
    let mut atlas_ms = 0.0;
    if let Some((atlas, ms)) = atlas {
        let t = Instant::now();
        let (data, texel_rays) = objects::cpu_texels(&cpu_scene, scene, &atlas, run, progress);
        rays += texel_rays;
        phases.set(Phase::Objects, ms_since(t));
        atlas_ms = ms;
        mesh_light.atlas = Some((atlas, data));
    }
    let mut lightmap = baked.lightmap;
    let mut bounce_stats = None;
    if run.bounces > 0 {
        // The suns' own bake for the first bounce's E_0 at a hit counts as bounce 1's.
        let t = Instant::now();
        let first = run
            .suns_at_hits
            .unwrap_or_else(|| bounce::suns_at_hits(run.quality))
            .then(|| {
                let classify = run.quality == Quality::High;
                bounce::first_light(scene, &cpu_scene, &params, &lightmap, classify)
            })
            .flatten();
        let suns_ms = ms_since(t);
        let mut b = bounce::cpu(
            scene,
            &cpu_scene,
            run,
            &lightmap,
            &mesh_light,
            first.as_ref().map(|(f, _)| f),
            progress,
        )?;
        if let (Some(ms), Some((_, r))) = (b.stats.bounce_ms.first_mut(), &first) {
            *ms += suns_ms;
            rays += r;
        }
        for (k, ms) in b.stats.bounce_ms.iter().enumerate() {
            phases.set(Phase::Bounce(k as u8 + 1), *ms);
        }
        lightmap = b.lightmap;
        if let (Some((_, data)), Some(texels)) = (&mut mesh_light.atlas, b.texels) {
            *data = texels;
        }
        bounce_stats = Some(b.stats);
    }
    if let Some((f, run)) = &at_cells {
        let areas =
            crate::geometry::terrain::patch_areas(&cpu_scene.terrain, run.size.0, run.size.1);
        lightmap = lightmap.area_mean(&areas, *f);
    }
    let objects = match mesh_light.atlas {
        Some((atlas, data)) if !hidden => {
            let shares = objects::texel_shares(&atlas, &cpu_scene.terrain);
            Some(objects::finish(atlas, data, atlas_ms, &shares))
        }
        _ => None,
    };
    let t = Instant::now();
    // The bake's own shares where it baked at the output's size.
    let shares = baked.exposed.filter(|_| at_cells.is_none());
    let covered_lumels = cover::expose_with(&cpu_scene, opts, &mut lightmap, shares);
    phases.add(Phase::Prepare, ms_since(t));
    let t = Instant::now();
    lightmap.blur(opts.blur);
    phases.set(Phase::Blur, ms_since(t));
    let backend = BackendStats::Cpu(CpuStats {
        rays,
        rays_per_s: baked.rays as f64 / (trace_ms / 1e3).max(1e-9),
        sampling: describe(sampling),
        supersample: match sampling {
            Sampling::Plain(n) => Some(n),
            Sampling::Adaptive(_) => None,
        },
        horizon_walks: baked.horizon_walks,
    });
    let mut stats = stats::Tail {
        phases,
        objects: objects.as_ref(),
        total_ms: load_ms + ms_since(start),
        memory: need,
    }
    .stats(opts, scene, backend);
    stats.bounce = bounce_stats;
    stats.covered_lumels = covered_lumels;
    stats.covered_texels = objects.as_ref().map(|o| o.covered);
    Ok(BakeOutput {
        lightmap,
        stats,
        objects,
    })
}

/// The cpu baker's sampling for `opts`: plain N×N when N was given, else the quality's
/// adaptive grids. A sky-rotation seed works per lumel, which the adaptive lattice
/// (shared by neighbouring lumels) cannot follow, so a seed selects plain sampling at
/// the sun grid's N.
pub fn cpu_sampling(opts: &BakeOptions, scene: &Scene) -> Sampling {
    let mut adaptive = opts.quality.cpu_sampling();
    let [x, z] = crate::bake::quality::cells_per_lumel_axes(scene, opts.size);
    adaptive.stretch = [x.ceil() as u32, z.ceil() as u32];
    match (opts.supersample, opts.seed) {
        (Some(n), _) => Sampling::Plain(n),
        (None, Some(_)) => Sampling::Plain(
            adaptive.sun.samples_per_side() * adaptive.stretch[0].max(adaptive.stretch[1]),
        ),
        (None, None) => Sampling::Adaptive(adaptive),
    }
}

/// A sampling in a few words, for `--stats` and messages.
pub fn describe(s: Sampling) -> String {
    match s {
        Sampling::Plain(n) => format!("plain {n}x{n}"),
        Sampling::Adaptive(a) if a.stretch[0] == a.stretch[1] => format!(
            "adaptive sun {}x{}, sky {}x{}",
            a.sun.coarse * a.stretch[0],
            a.sun.fine,
            a.sky.coarse * a.stretch[0],
            a.sky.fine
        ),
        Sampling::Adaptive(a) => format!(
            "adaptive sun {}x{}, sky {}x{} (coarse cells times {} along x, {} along z)",
            a.sun.coarse, a.sun.fine, a.sky.coarse, a.sky.fine, a.stretch[0], a.stretch[1]
        ),
    }
}
