//! Solar radiation (`output = radiation`, SPEC §11; docs/gis.md): r.sun's clear-sky model
//! ([`model`]) over every sun path's period ([`period`]), baked by the cpu
//! ([`crate::cpu::radiation`]) into five bands.

pub mod model;
pub mod period;

use crate::bake::memory;
use crate::bake::quality::Quality;
use crate::bake::stats::{BackendStats, BakeStats, CpuStats, Phase, Phases, Tail};
use crate::bake::BakeOptions;
use crate::cpu::radiation::{self, Method, Params};
use crate::cpu::sky::{HorizonSky, Measure};
use crate::cpu::CpuScene;
use crate::geometry::terrain::Terrain;
use crate::lightmap::bands::Bands;
use crate::progress::Progress;
use crate::scene::Scene;
use std::time::Instant;

/// The ground albedo of the reflected band without `[terrain] albedo`: r.sun's 0.2.
pub const DEFAULT_ALBEDO: f64 = 0.2;

/// A finished radiation bake.
#[derive(Debug, Clone)]
pub struct RadiationOutput {
    /// The five bands.
    pub bands: Bands,
    /// Timings and counts.
    pub stats: BakeStats,
}

/// Points a lumel (N of N×N) and horizon sectors at `q` (`reference`: exact rays).
pub fn sampling(q: Quality) -> (u32, Option<usize>) {
    match q {
        Quality::Draft => (2, Some(16)),
        Quality::Normal => (5, Some(16)),
        Quality::High => (10, Some(32)),
        Quality::Reference => (12, None),
    }
}

/// The ground albedo: the mean of `[terrain] albedo`'s channels, else r.sun's 0.2.
pub fn albedo(scene: &Scene) -> f64 {
    scene.terrain.albedo.map_or(DEFAULT_ALBEDO, |a| {
        a.iter().map(|&c| c as f64).sum::<f64>() / 3.0
    })
}

/// The host memory a radiation bake holds: five bands and the patch pieces a lumel, the
/// terrain and its max-mip, the meshes' BVH, the samples and (horizons) their table.
pub fn estimate(
    scene: &Scene,
    opts: &BakeOptions,
    samples: usize,
    sectors: Option<usize>,
) -> memory::Estimate {
    let memory::Sizes {
        lumels,
        vertices,
        triangles,
    } = memory::Sizes::of(scene, opts);
    let (lo, hi) = scene
        .terrain
        .heightmap
        .values
        .iter()
        .fold((f32::MAX, f32::MIN), |(a, b), &v| (a.min(v), b.max(v)));
    let span = ((hi - lo).max(0.0) * scene.terrain.height) as f64;
    let table = sectors.map_or(0, |k| crate::cpu::radiation::table_bytes(samples, k, span));
    memory::Estimate {
        host: lumels * (5 * 4 + 8 * 20)
            + vertices * 4 * 6
            + triangles * 100
            + samples as u64 * 128
            + table,
        device: 0,
    }
}

/// Bakes `scene`'s radiation with `opts` on the cpu.
pub fn bake(
    scene: &Scene,
    opts: &BakeOptions,
    load_ms: f64,
    progress: &dyn Progress,
) -> crate::Result<RadiationOutput> {
    let start = Instant::now();
    let t = Instant::now();
    let samples = period::samples(&scene.lights);
    let (points, sectors) = sampling(opts.quality);
    let need = estimate(scene, opts, samples.len(), sectors);
    memory::check(need.host, memory::host_limit()?, "host")?;
    let mut phases = Phases::default();
    phases.set(Phase::Load, load_ms);
    let cpu_scene =
        CpuScene::with_meshes(Terrain::from_spec(&scene.terrain), &scene.mesh_triangles());
    phases.set(Phase::Prepare, crate::bake::ms_since(t));
    let points = opts.supersample.unwrap_or(points);
    let method = match sectors {
        Some(k) => Method::Horizons(k),
        None => {
            let (s, m, refine) = match Quality::Reference.cpu_sky() {
                crate::cpu::sky::Sky::Horizon {
                    sectors,
                    mesh_directions,
                    refine,
                } => (sectors, mesh_directions, refine),
                crate::cpu::sky::Sky::Fixed(_) => (64, 512, 0.02),
            };
            Method::Exact(HorizonSky::new(s, m, refine, Measure::Cosine))
        }
    };
    let params = Params {
        width: opts.size.0,
        height: opts.size.1,
        rows: match opts.rows {
            Some([a, b]) => a..b,
            None => 0..opts.size.1,
        },
        points,
        method,
        elevation: scene.terrain.elevation,
        albedo: albedo(scene),
    };
    let t = Instant::now();
    let (bands, counts) = radiation::bake(&cpu_scene, &samples, &params, progress);
    let mut bands = bands;
    let size = [bands.width, bands.height];
    let covered_lumels = crate::bake::cover::expose_bands(
        &cpu_scene,
        opts,
        &mut bands.data,
        bands.names.len(),
        size,
    );
    let trace_ms = crate::bake::ms_since(t);
    phases.set(Phase::Trace, trace_ms);
    let backend = BackendStats::Cpu(CpuStats {
        rays: counts.rays,
        rays_per_s: counts.rays as f64 / (trace_ms / 1e3).max(1e-9),
        sampling: match sectors {
            Some(k) => format!("plain {points}x{points}, horizons in {k} sectors"),
            None => format!("plain {points}x{points}, a shadow ray a sample"),
        },
        supersample: Some(points),
        horizon_walks: counts.walks,
    });
    let mut stats = Tail {
        phases,
        objects: None,
        total_ms: load_ms + crate::bake::ms_since(start),
        memory: need,
    }
    .stats(opts, scene, backend);
    stats.sun_samples = samples.len();
    stats.covered_lumels = covered_lumels;
    stats.sky = match sectors {
        Some(k) => format!("r.sun's diffuse times A(p)/A_open from horizons in {k} sectors"),
        None => "r.sun's diffuse times A(p)/A_open from the reference's horizon sky".into(),
    };
    Ok(RadiationOutput { bands, stats })
}
