//! `--quality` (docs/command-line.md): one promise about error, the same for both bakers, and the
//! parameters each baker picks to keep it at the least cost.
//!
//! The parameters were chosen by measurement: `lumel profile --sweep quality=...` on
//! every shipped scene at 256² lumels against `reference` (README, "Quality and speed").

use crate::cpu::adaptive::{Adaptive, Grid};
use crate::cpu::sky::Sky;

pub use crate::gpu::VulkanSampling;
pub use crate::quality::{Bound, Quality};

impl Quality {
    /// The cpu baker's adaptive grids.
    pub fn cpu_sampling(self) -> Adaptive {
        let g = |coarse, fine| Grid { coarse, fine };
        match self {
            Quality::Draft => Adaptive {
                sun: g(2, 4),
                sky: g(1, 2),
                stretch: [1, 1],
            },
            Quality::Normal => Adaptive {
                sun: g(4, 4),
                sky: g(1, 4),
                stretch: [1, 1],
            },
            Quality::High => Adaptive {
                sun: g(8, 4),
                sky: g(2, 4),
                stretch: [1, 1],
            },
            Quality::Reference => Adaptive {
                sun: g(16, 8),
                sky: g(2, 8),
                stretch: [1, 1],
            },
        }
    }

    /// The cpu baker's sky estimator when `--sky-samples` is not given: the terrain's
    /// horizons in n sectors (exact in elevation, so n converges far faster than the
    /// fixed set's K), the meshes' share by K_m directions.
    pub fn cpu_sky(self) -> Sky {
        let (sectors, mesh_directions, refine) = match self {
            Quality::Draft => (8, 32, 0.2),
            Quality::Normal => (16, 96, 0.1),
            Quality::High => (32, 256, 0.04),
            Quality::Reference => (64, 512, 0.02),
        };
        Sky::Horizon {
            sectors,
            mesh_directions,
            refine,
        }
    }

    /// The Vulkan baker's K sky directions (the fixed set) when `--sky-samples` is not
    /// given (`reference`: what a cpu bake's plain sampling would use).
    pub fn vulkan_sky_directions(self) -> u32 {
        match self {
            Quality::Draft => 32,
            Quality::Normal => 96,
            Quality::High => 256,
            Quality::Reference => 256,
        }
    }

    /// The Vulkan baker's resolution and passes; None for `reference`, which only the
    /// cpu baker gives. Small meshes (a tree's crown a few lumels wide) cast the finest
    /// shadow features, so a scene whose meshes are small (see [`small_meshes`]) gets
    /// twice the pixels along a side (forest at 256², normal: mean |Δ| 0.0057 at 1 px,
    /// 0.0021 at 2; the village's houses, 12–48 lumels across, need no more); with their
    /// texels baked ([`MeshDetail::SmallTexels`]) the sky gets twice that again and a sun
    /// four times, since a tree's texel is then a pixel or two wide (the forest's first 40
    /// placements at 256², normal, mean / p99 on their texels: 0.0058 / 0.064 at the
    /// small meshes' pixels, 0.0031 / 0.026 at these, in 1.8× the time; the ignored
    /// `objects::forest_trees_at_256` in tests/objects.rs, docs/objects.md).
    pub fn vulkan_sampling(self, meshes: MeshDetail) -> Option<VulkanSampling> {
        let (sky_k, sun_k) = match meshes {
            MeshDetail::Large => (1.0, 1.0),
            MeshDetail::Small => (2.0, 2.0),
            MeshDetail::SmallTexels => (4.0, 8.0),
        };
        let v = |sky: f64, sun: f64, passes| VulkanSampling {
            sky_pixels_per_lumel: sky * sky_k,
            sun_pixels_per_lumel: sun * sun_k,
            passes,
        };
        match self {
            Quality::Draft => Some(v(0.75, 3.0, 1)),
            Quality::Normal => Some(v(2.6, 4.0, 1)),
            Quality::High => Some(v(8.5, 8.0, 1)),
            Quality::Reference => None,
        }
    }
}

/// How fine a scene's placed meshes are for the Vulkan baker's raster
/// ([`Quality::vulkan_sampling`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MeshDetail {
    /// No meshes, or meshes 8 lumels across or more at the median.
    Large,
    /// Meshes under 8 lumels across at the median ([`small_meshes`]).
    Small,
    /// Small meshes whose own texels are baked (`objects = yes`).
    SmallTexels,
}

impl MeshDetail {
    /// The detail of `scene`'s meshes on a `size` lightmap, `objects` saying whether
    /// their texels are baked.
    pub fn of(scene: &crate::scene::Scene, size: (u32, u32), objects: bool) -> Self {
        match (small_meshes(scene, size), objects) {
            (false, _) => MeshDetail::Large,
            (true, false) => MeshDetail::Small,
            (true, true) => MeshDetail::SmallTexels,
        }
    }
}

/// How many times the quality's sun pixels along a lumel's side the Vulkan baker gives
/// the suns under an image sky: the bounds are then relative to the map's E per channel
/// (SPEC §12; its split-out suns included), so a sun brighter than that E weighs more
/// against them than under a uniform sky's absolute bound, and so does its raster's
/// edge error, which goes as 1/(pixels per side). The largest sun's brightness against
/// E in any channel (a sun path's whole colour), 1 to 4; 1 without an image sky.
/// Measured on the village under a Preetham map (the sun 1.0 against E = 0.36 in red:
/// 2.75) at 256² against the cpu `reference`, p99 of |Δ|/E: `normal` 0.041 at 1×, 0.021
/// at 2.75×; `draft` 0.068, 0.038 (docs/skies.md).
pub fn image_sun_scale(scene: &crate::scene::Scene) -> f64 {
    let lights = crate::scene::lighting::LightSet::new(&scene.lights);
    let Some(sky) = lights.image.as_ref() else {
        return 1.0;
    };
    let unit = sky.bound_unit();
    let brightest = lights
        .suns
        .iter()
        .flat_map(|sun| {
            (0..3).map(move |c| sun.color[c] as f64 * sun.of.max(1) as f64 / unit[c].max(1e-12))
        })
        .fold(1.0, f64::max);
    brightest.min(4.0)
}

/// Heightmap cells along a lumel's x side and z side, each at least 1.
pub fn cells_per_lumel_axes(scene: &crate::scene::Scene, size: (u32, u32)) -> [f64; 2] {
    let hm = &scene.terrain.heightmap;
    let x = (hm.width as f64 - 1.0) / size.0 as f64;
    let z = (hm.height as f64 - 1.0) / size.1 as f64;
    [x.max(1.0), z.max(1.0)]
}

/// Heightmap cells along a lumel's side (the larger of x and z), at least 1. Shadow
/// edges are as fine as the terrain's cells whatever the lightmap's size, so both bakers
/// scale their sampling by this: at 128² lumels over a 256² heightmap a lumel gets
/// twice the samples along a side that it gets at 256², and the same promise holds.
pub fn cells_per_lumel(scene: &crate::scene::Scene, size: (u32, u32)) -> f64 {
    let hm = &scene.terrain.heightmap;
    let x = (hm.width as f64 - 1.0) / size.0 as f64;
    let z = (hm.height as f64 - 1.0) / size.1 as f64;
    x.max(z).max(1.0)
}

/// True when the scene's placed meshes are, at the median, less than 8 lumels across
/// (the smaller horizontal side of a placement's bounds) on a `size` lightmap.
pub fn small_meshes(scene: &crate::scene::Scene, size: (u32, u32)) -> bool {
    if scene.meshes.is_empty() {
        return false;
    }
    let [sx, sz] = scene.terrain.size;
    let lumel = (sx / size.0 as f32).max(sz / size.1 as f32);
    let mut widths: Vec<f32> = scene
        .meshes
        .iter()
        .map(|m| {
            let c = m.world_corners();
            let span = |f: fn(&glam::Vec3) -> f32| {
                let (lo, hi) = c
                    .iter()
                    .map(f)
                    .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), v| {
                        (a.min(v), b.max(v))
                    });
                hi - lo
            };
            span(|p| p.x).min(span(|p| p.z)) / lumel
        })
        .collect();
    widths.sort_by(f32::total_cmp);
    widths[widths.len() / 2] < 8.0
}
