//! Method A: the CPU ray-tracing baker, the reference for every other baker.

pub mod adaptive;
pub mod bounce;
pub mod bvh;
pub mod cover;
pub mod horizon;
pub(crate) mod lamps;
pub mod maxmip;
pub mod objects;
mod plain;
pub mod radiation;
pub mod sky;
pub mod sky_table;

use crate::cpu::bvh::Bvh;
use crate::cpu::maxmip::MaxMip;
use crate::geometry::terrain::Terrain;
use crate::lightmap::Lightmap;
use crate::progress::Progress;
use crate::scene::lighting::Light;
use glam::Vec3;

/// What a cpu bake needs besides the scene's geometry and lights.
#[derive(Debug, Clone, PartialEq)]
pub struct CpuParams {
    /// Lightmap width W in lumels.
    pub width: u32,
    /// Lightmap height H in lumels.
    pub height: u32,
    /// How A(p) is estimated: the fixed set of K directions, or horizons.
    pub sky: sky::Sky,
    /// What a sky direction counts: A(p) (cosine) or the sky-view factor.
    pub measure: sky::Measure,
    /// Where the samples go.
    pub sampling: Sampling,
    /// With a seed, each lumel's sky set is turned about y by a pseudo-random angle.
    pub seed: Option<u64>,
    /// Only these rows are baked (`--region`, `--tiles`); the others stay 0. Every row
    /// is computed from its own index alone, so a row's bits do not depend on which
    /// other rows are baked.
    pub rows: std::ops::Range<u32>,
}

/// The prepared geometry: the surface and its max-mip pyramid, the meshes' BVH.
#[derive(Debug, Clone)]
pub struct CpuScene {
    /// The terrain surface.
    pub terrain: Terrain,
    /// Its maximum mipmap.
    pub mip: MaxMip,
    /// Every mesh triangle in world space (empty without meshes).
    pub meshes: Bvh,
}

impl CpuScene {
    /// Builds the terrain's acceleration structure; no meshes.
    pub fn new(terrain: Terrain) -> Self {
        Self::with_meshes(terrain, &[])
    }

    /// Builds both acceleration structures: terrain and world-space mesh triangles.
    pub fn with_meshes(terrain: Terrain, triangles: &[[Vec3; 3]]) -> Self {
        let mip = MaxMip::build(&terrain);
        CpuScene {
            terrain,
            mip,
            meshes: Bvh::build(triangles),
        }
    }

    /// V(p, ω) = 0: does the ray from `origin` along `dir` hit the terrain or a mesh?
    #[inline]
    pub fn occluded(&self, origin: Vec3, dir: Vec3) -> bool {
        self.mip.occluded(&self.terrain, origin, dir) || self.meshes.occluded(origin, dir)
    }
}

/// The result of a cpu bake.
#[derive(Debug, Clone)]
pub struct CpuBake {
    /// The lightmap before blur.
    pub lightmap: Lightmap,
    /// Shadow and sky rays traced.
    pub rays: u64,
    /// Horizon walks (a horizon sky: one per lattice point and sector).
    pub horizon_walks: u64,
    /// Each lumel's exposed share (SPEC §2) when the baker classified them (the
    /// adaptive baker over meshes), for the exposed mean to reuse.
    pub exposed: Option<Vec<f32>>,
}

/// The distance a ray's origin is lifted off the surface along its normal, so it cannot
/// hit its own triangle: a thousandth of a cell.
pub(crate) fn lift(terrain: &Terrain) -> f32 {
    1e-3 * terrain.dx.max(terrain.dz)
}

/// How a cpu bake places its samples in a lumel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sampling {
    /// docs/lumels.md's N×N stratified samples for every light direction (`--supersample N`).
    Plain(u32),
    /// Sampling that spends rays where a lumel's visibility changes (see [`adaptive`]).
    Adaptive(adaptive::Adaptive),
}

/// Bakes docs/lumels.md's E averaged over each lumel's patch. `progress` is told of each
/// finished row. The result does not depend on the number of threads.
pub fn bake(
    scene: &CpuScene,
    lights: &[Light],
    params: &CpuParams,
    progress: &dyn Progress,
) -> CpuBake {
    match params.sampling {
        Sampling::Plain(n) => plain::bake(scene, lights, params, n, progress),
        Sampling::Adaptive(a) => adaptive::bake(scene, lights, params, &a, progress),
    }
}

/// `acc += c · s`, per channel.
#[inline]
pub(crate) fn add_scaled(acc: &mut [f32; 3], c: [f32; 3], s: f32) {
    for (a, c) in acc.iter_mut().zip(c) {
        *a += c * s;
    }
}

/// A pseudo-random angle in [0, 2π) from (seed, u, v) (SplitMix64 finaliser).
pub(crate) fn hash_angle(seed: u64, u: u64, v: u64) -> f32 {
    let mut z =
        seed ^ u.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ v.wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 40) as f32 / (1u64 << 24) as f32 * std::f32::consts::TAU
}
