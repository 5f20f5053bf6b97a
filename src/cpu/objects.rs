//! Object lightmaps by ray tracing (docs/objects.md): each atlas texel's E averaged
//! over the mesh surface its UVs map into it, from stratified points of an n×n grid
//! over the texel (each standing for the world area its triangle gives a texel's
//! n⁻² part), the sky at a coarser m×m grid (it varies slowly across a texel), every
//! light as at a terrain sample: the same sky estimator, suns, lamps.

use super::lamps::lamp_light;
use super::sky::{HorizonSky, Measure, Sky};
use super::{add_scaled, hash_angle, lift, CpuScene};
use crate::geometry::objects::{texels::Piece, AtlasTriangle, ObjectAtlas};
use crate::progress::Progress;
use crate::scene::lighting::{sky_directions, Light, LightSet};
use glam::{Vec2, Vec3};
use rayon::prelude::*;

/// Samples per texel side: `direct` for suns and lamps, `sky` for the sky.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TexelGrid {
    /// n: sun and lamp samples per side.
    pub direct: u32,
    /// m: sky samples per side.
    pub sky: u32,
}

/// The object atlas's texels baked: E per texel (0 where unmapped), and rays traced.
pub fn bake(
    scene: &CpuScene,
    lights: &[Light],
    atlas: &ObjectAtlas,
    sky: Sky,
    grid: TexelGrid,
    seed: Option<u64>,
    progress: &dyn Progress,
) -> (Vec<[f32; 3]>, u64) {
    let light = TexelLight::new(scene, lights, sky, seed);
    let w = atlas.size[0] as usize;
    let mut data = vec![[0.0f32; 3]; atlas.texel_count()];
    let rays = data
        .par_chunks_mut(w.max(1))
        .enumerate()
        .map(|(y, row)| {
            let mut rays = 0u64;
            for (x, out) in row.iter_mut().enumerate() {
                let t = y * w + x;
                let pieces = atlas.texels.of(t);
                if pieces.is_empty() {
                    continue;
                }
                let corner = Vec2::new(x as f32, y as f32);
                let mut e = [0.0f32; 3];
                let sky_part =
                    light.texel_average(&atlas.triangles, pieces, corner, grid.sky, |p, n, k| {
                        light.sky(p, n, t, k, &mut rays)
                    });
                let direct = light.texel_average(
                    &atlas.triangles,
                    pieces,
                    corner,
                    grid.direct,
                    |p, n, _| light.direct(p, n, &mut rays),
                );
                for c in 0..3 {
                    e[c] = sky_part[c] + direct[c];
                }
                *out = e;
            }
            progress.inc(1);
            rays
        })
        .sum();
    (data, rays)
}

/// What lights a point: the scene's lights gathered, the sky prepared.
struct TexelLight<'s> {
    scene: &'s CpuScene,
    set: LightSet,
    sky: Sky,
    fixed: Vec<Vec3>,
    fixed_weight: f32,
    horizon: Option<HorizonSky>,
    seed: Option<u64>,
    eps: f32,
}

impl<'s> TexelLight<'s> {
    fn new(scene: &'s CpuScene, lights: &[Light], sky: Sky, seed: Option<u64>) -> Self {
        let (fixed, horizon) = match sky {
            Sky::Fixed(k) => (sky_directions(k), None),
            Sky::Horizon {
                sectors,
                mesh_directions,
                refine,
            } => (
                Vec::new(),
                Some(HorizonSky::new(
                    sectors,
                    mesh_directions,
                    refine,
                    Measure::Cosine,
                )),
            ),
        };
        TexelLight {
            scene,
            set: LightSet::new(lights),
            fixed_weight: Measure::Cosine.weight(fixed.len() as u32),
            fixed,
            sky,
            horizon,
            seed,
            eps: lift(&scene.terrain),
        }
    }

    /// The area-weighted mean of `f(point, normal, sample index)` over the texel at
    /// `corner`, from an `n`×`n` grid; a piece no grid point falls in is sampled at its
    /// centroid with its own area, so that no sliver of surface is lost.
    fn texel_average(
        &self,
        tris: &[AtlasTriangle],
        pieces: &[Piece],
        corner: Vec2,
        n: u32,
        mut f: impl FnMut(Vec3, Vec3, u64) -> [f32; 3],
    ) -> [f32; 3] {
        let n = n.max(1);
        let cell = 1.0 / (n * n) as f64;
        let mut hit = vec![false; pieces.len()];
        let (mut acc, mut weight) = ([0.0f64; 3], 0.0f64);
        let mut add = |e: [f32; 3], w: f64| {
            weight += w;
            for (a, e) in acc.iter_mut().zip(e) {
                *a += e as f64 * w;
            }
        };
        for b in 0..n {
            for a in 0..n {
                let p =
                    corner + Vec2::new((a as f32 + 0.5) / n as f32, (b as f32 + 0.5) / n as f32);
                let Some(k) = pieces
                    .iter()
                    .position(|pc| tris[pc.triangle as usize].contains(p))
                else {
                    continue;
                };
                hit[k] = true;
                let tri = &tris[pieces[k].triangle as usize];
                let e = f(tri.world_at(p), tri.normal, (b * n + a) as u64);
                add(e, tri.density as f64 * cell);
            }
        }
        for (k, pc) in pieces.iter().enumerate() {
            if !hit[k] {
                let tri = &tris[pc.triangle as usize];
                let e = f(
                    tri.world_at(pc.centroid),
                    tri.normal,
                    (n * n) as u64 + k as u64,
                );
                add(e, pc.area as f64);
            }
        }
        if weight > 0.0 {
            acc.map(|a| (a / weight) as f32)
        } else {
            [0.0; 3]
        }
    }

    /// The ambient term at `p` (normal `n`), sample `k` of texel `t`.
    fn sky(&self, p: Vec3, n: Vec3, t: usize, k: u64, rays: &mut u64) -> [f32; 3] {
        let Some(ambient) = self.set.ambient else {
            return [0.0; 3];
        };
        let origin = p + n * self.eps;
        let a = match (&self.horizon, self.sky) {
            (Some(hs), _) => hs.at(
                self.scene,
                origin,
                n,
                HorizonSky::rotation(t as u64, k),
                rays,
            ),
            (None, Sky::Fixed(0)) => 1.0,
            (None, _) => {
                let turn = self.seed.map(|s| hash_angle(s, t as u64, u64::MAX));
                let mut sum = 0.0f32;
                for d in &self.fixed {
                    let d = match turn {
                        Some(angle) => {
                            let (s, c) = angle.sin_cos();
                            Vec3::new(d.x * c - d.z * s, d.y, d.x * s + d.z * c)
                        }
                        None => *d,
                    };
                    let c = n.dot(d);
                    if c > 0.0 {
                        *rays += 1;
                        if !self.scene.occluded(origin, d) {
                            sum += c;
                        }
                    }
                }
                sum * self.fixed_weight
            }
        };
        ambient.map(|c| c * a)
    }

    /// The suns' and lamps' terms at `p` (normal `n`).
    fn direct(&self, p: Vec3, n: Vec3, rays: &mut u64) -> [f32; 3] {
        let origin = p + n * self.eps;
        let mut e = [0.0f32; 3];
        for sun in &self.set.suns {
            let c = n.dot(sun.toward);
            if c > 0.0 {
                *rays += 1;
                if !self.scene.occluded(origin, sun.toward) {
                    add_scaled(&mut e, sun.color, c);
                }
            }
        }
        for lamp in &self.set.lamps {
            *rays += 1;
            if let Some(l) = lamp_light(self.scene, lamp, p, n, self.eps) {
                add_scaled(&mut e, lamp.color, l);
            }
        }
        e
    }
}
