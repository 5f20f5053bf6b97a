//! Method A: the CPU ray-tracing baker, the reference for every other baker.

use crate::bvh::Bvh;
use crate::lighting::{sky_directions, sky_weight, Light, LightKind};
use crate::lightmap::Lightmap;
use crate::maxmip::MaxMip;
use crate::progress::Progress;
use crate::terrain::Terrain;
use glam::Vec3;
use rayon::prelude::*;

/// What a cpu bake needs besides the scene's geometry and lights.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CpuParams {
    /// Lightmap width W in lumels.
    pub width: u32,
    /// Lightmap height H in lumels.
    pub height: u32,
    /// K sky directions (0 = plain ambient, A = 1).
    pub sky_samples: u32,
    /// N: N×N stratified samples per lumel.
    pub supersample: u32,
    /// With a seed, each lumel's sky set is turned about y by a pseudo-random angle.
    pub seed: Option<u64>,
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
}

/// The distance a ray's origin is lifted off the surface along its normal, so it cannot
/// hit its own triangle: a thousandth of a cell.
fn lift(terrain: &Terrain) -> f32 {
    1e-3 * terrain.dx.max(terrain.dz)
}

/// Bakes SPEC §4's E averaged over each lumel's patch. `progress` is told of each
/// finished row. The result does not depend on the number of threads.
pub fn bake(
    scene: &CpuScene,
    lights: &[Light],
    params: &CpuParams,
    progress: &dyn Progress,
) -> CpuBake {
    let (w, h) = (params.width as usize, params.height as usize);
    let n = params.supersample.max(1);
    let sky = sky_directions(params.sky_samples);
    let sky_w = sky_weight(params.sky_samples);
    let mut ambient = [0.0f32; 3];
    let mut has_ambient = false;
    let mut suns: Vec<(Vec3, [f32; 3])> = Vec::new();
    for l in lights {
        match l.kind {
            LightKind::Ambient => {
                has_ambient = true;
                add_scaled(&mut ambient, l.color, 1.0);
            }
            LightKind::Directional { .. } => {
                if let Some(s) = l.toward_light() {
                    suns.push((s, l.color));
                }
            }
        }
    }
    progress.set_total(h as u64);
    let t = &scene.terrain;
    let eps = lift(t);
    let (su, sv) = (t.size / w as f32, t.size / h as f32);
    let mut data = vec![[0.0f32; 3]; w * h];
    let rays: u64 = data
        .par_chunks_mut(w)
        .enumerate()
        .map(|(v, row)| {
            let mut rays = 0u64;
            let mut dirs = sky.clone();
            for (u, out) in row.iter_mut().enumerate() {
                if let Some(seed) = params.seed {
                    let angle = hash_angle(seed, u as u64, v as u64);
                    let (s, c) = angle.sin_cos();
                    for (d, o) in dirs.iter_mut().zip(&sky) {
                        *d = Vec3::new(o.x * c - o.z * s, o.y, o.x * s + o.z * c);
                    }
                }
                let mut acc = [0.0f64; 3];
                let mut weight = 0.0f64;
                for b in 0..n {
                    for a in 0..n {
                        let x = (u as f32 + (a as f32 + 0.5) / n as f32) * su;
                        let z = (v as f32 + (b as f32 + 0.5) / n as f32) * sv;
                        t.for_each_piece(x, z, |sp, share| {
                            let nrm = sp.normal;
                            let origin = sp.position + nrm * eps;
                            let mut e = [0.0f32; 3];
                            if has_ambient {
                                let a_vis = if params.sky_samples == 0 {
                                    1.0
                                } else {
                                    let mut sum = 0.0f32;
                                    for d in &dirs {
                                        let c = nrm.dot(*d);
                                        if c > 0.0 {
                                            rays += 1;
                                            if !scene.occluded(origin, *d) {
                                                sum += c;
                                            }
                                        }
                                    }
                                    sum * sky_w
                                };
                                add_scaled(&mut e, ambient, a_vis);
                            }
                            for (s, col) in &suns {
                                let c = nrm.dot(*s);
                                if c > 0.0 {
                                    rays += 1;
                                    if !scene.occluded(origin, *s) {
                                        add_scaled(&mut e, *col, c);
                                    }
                                }
                            }
                            // The sample stands for a surface area ∝ share / N.y.
                            let wgt = share as f64 / nrm.y as f64;
                            weight += wgt;
                            for (a, e) in acc.iter_mut().zip(e) {
                                *a += e as f64 * wgt;
                            }
                        });
                    }
                }
                *out = acc.map(|a| (a / weight) as f32);
            }
            progress.inc(1);
            rays
        })
        .sum();
    CpuBake {
        lightmap: Lightmap {
            width: params.width,
            height: params.height,
            data,
        },
        rays,
    }
}

/// `acc += c · s`, per channel.
#[inline]
fn add_scaled(acc: &mut [f32; 3], c: [f32; 3], s: f32) {
    for (a, c) in acc.iter_mut().zip(c) {
        *a += c * s;
    }
}

/// A pseudo-random angle in [0, 2π) from (seed, u, v) (SplitMix64 finaliser).
fn hash_angle(seed: u64, u: u64, v: u64) -> f32 {
    let mut z =
        seed ^ u.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ v.wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 40) as f32 / (1u64 << 24) as f32 * std::f32::consts::TAU
}
