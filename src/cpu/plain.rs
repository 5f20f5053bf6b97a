//! docs/lumels.md's plain N×N stratified sampling: every sample traces every light direction
//! and a shadow segment to every lamp.

use super::cover::Exposure;
use super::lamps::lamp_light;
use super::sky::{HorizonSky, Measure, Sky};
use super::{add_scaled, hash_angle, lift, CpuBake, CpuParams, CpuScene};
use crate::lightmap::Lightmap;
use crate::progress::Progress;
use crate::scene::image_sky::ImageSky;
use crate::scene::lighting::LightSet;
use crate::scene::lighting::{sky_directions, Light};
use glam::Vec3;
use rayon::prelude::*;

/// Bakes with N×N samples at the centres of an N×N grid over each lumel.
pub(super) fn bake(
    scene: &CpuScene,
    lights: &[Light],
    params: &CpuParams,
    n: u32,
    progress: &dyn Progress,
) -> CpuBake {
    let (w, h) = (params.width as usize, params.height as usize);
    let n = n.max(1);
    let k = match params.sky {
        Sky::Fixed(k) => k,
        Sky::Horizon { .. } => 0,
    };
    let sky = sky_directions(k);
    let sky_w = params.measure.weight(k);
    let horizon_sky = match params.sky {
        Sky::Horizon {
            sectors,
            mesh_directions,
            refine,
        } => Some(HorizonSky::new(
            sectors,
            mesh_directions,
            refine,
            params.measure,
        )),
        Sky::Fixed(_) => None,
    };
    let LightSet {
        ambient,
        image,
        suns,
        lamps,
    } = LightSet::new(lights);
    let horizon_sky = horizon_sky.map(|hs| hs.under(image.as_ref()));
    let image_set = image.as_ref().map(|i| i.directions(k));
    let open_sky = OpenSky {
        horizon: horizon_sky.as_ref(),
        image: image.as_deref(),
        image_set: image_set.as_deref(),
        k,
        measure: params.measure,
        weight: sky_w,
    };
    let has_ambient = ambient.is_some();
    let ambient = ambient.unwrap_or([0.0; 3]);
    progress.set_total(h as u64);
    let t = &scene.terrain;
    let eps = lift(t);
    let (su, sv) = (t.sx / w as f32, t.sz / h as f32);
    // SPEC §2: samples inside a mesh are left out (cover::Exposure).
    let cover =
        super::cover::CoverMap::new(scene, params.width, params.height, params.rows.clone());
    let mut data = vec![[0.0f32; 3]; w * h];
    let rays: u64 = data
        .par_chunks_mut(w)
        .enumerate()
        .map(|(v, row)| {
            if !params.rows.contains(&(v as u32)) {
                progress.inc(1);
                return 0;
            }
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
                let exposure = Exposure::of(cover.as_ref(), v * w + u);
                for b in 0..n {
                    for a in 0..n {
                        let x = (u as f32 + (a as f32 + 0.5) / n as f32) * su;
                        let z = (v as f32 + (b as f32 + 0.5) / n as f32) * sv;
                        t.for_each_piece(x, z, |sp, share| {
                            if !exposure.keeps(sp.position) {
                                return;
                            }
                            let nrm = sp.normal;
                            let origin = sp.position + nrm * eps;
                            let mut e = [0.0f32; 3];
                            if has_ambient {
                                let rotation = HorizonSky::rotation(
                                    (u as u64) * n as u64 + a as u64,
                                    (v as u64) * n as u64 + b as u64,
                                );
                                let a_vis =
                                    open_sky.at(scene, origin, nrm, &dirs, rotation, &mut rays);
                                for c in 0..3 {
                                    e[c] += ambient[c] * a_vis[c];
                                }
                            }
                            for sun in &suns {
                                let c = nrm.dot(sun.toward);
                                if c > 0.0 {
                                    rays += 1;
                                    if !scene.occluded(origin, sun.toward) {
                                        add_scaled(&mut e, sun.color, c);
                                    }
                                }
                            }
                            for lamp in &lamps {
                                rays += 1;
                                if let Some(l) = lamp_light(scene, lamp, sp.position, nrm, eps) {
                                    add_scaled(&mut e, lamp.color, l);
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
                // A lumel with no kept sample (one to be filled) holds 0 until it is.
                *out = acc.map(|a| {
                    if weight > 0.0 {
                        (a / weight) as f32
                    } else {
                        0.0
                    }
                });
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
        horizon_walks: 0,
        exposed: cover.map(|c| c.shares),
    }
}

/// A sample's open sky: the horizon estimator's, an image sky's by its K directions or
/// flat, or the uniform sky's K directions (`dirs`, the lumel's rotation of them).
struct OpenSky<'a> {
    horizon: Option<&'a HorizonSky>,
    image: Option<&'a ImageSky>,
    image_set: Option<&'a [(Vec3, [f32; 3])]>,
    k: u32,
    measure: Measure,
    /// A uniform sky direction's weight.
    weight: f32,
}

impl OpenSky<'_> {
    /// The open sky at `origin` with normal `nrm`, counting the rays traced.
    fn at(
        &self,
        scene: &CpuScene,
        origin: Vec3,
        nrm: Vec3,
        dirs: &[Vec3],
        rotation: usize,
        rays: &mut u64,
    ) -> [f32; 3] {
        if let Some(hs) = self.horizon {
            return hs.at(scene, origin, nrm, rotation, rays);
        }
        if self.k == 0 {
            return self.image.map_or([1.0; 3], |i| i.open_flat);
        }
        if let Some(set) = self.image_set {
            let mut sum = [0.0f32; 3];
            for (d, w) in set {
                let c = nrm.dot(*d);
                if c > 0.0 {
                    *rays += 1;
                    if !scene.occluded(origin, *d) {
                        add_scaled(&mut sum, *w, c);
                    }
                }
            }
            return sum;
        }
        let mut sum = 0.0f32;
        for d in dirs {
            let c = nrm.dot(*d);
            if c > 0.0 {
                *rays += 1;
                if !scene.occluded(origin, *d) {
                    sum += self.measure.facing(c);
                }
            }
        }
        [sum * self.weight; 3]
    }
}
