//! The Vulkan baker's K for a quality, chosen by a pilot on the scene itself.
//!
//! The Vulkan baker's sky is the fixed set of K raster directions (docs/lumels.md), the same
//! for every lumel, so its error against A(p) is a bias that no pass averages away and
//! that depends on the terrain: mean |Δ| of A at K = 64 is 0.0035 on hills, several
//! times that in canyon's walls. So before a bake the pilot measures it: at a few
//! hundred points of the surface it sets the fixed set's A against the cpu's horizon
//! sky at `reference` (exact in elevation, 64 rotated sectors), and takes the smallest
//! K ≥ the quality's own whose error, scaled by the ambient colour, is within 3/4 of
//! the quality's bound (the rest is left to the raster's counting error; a point's
//! error is larger than a lumel's, whose points' errors partly cancel). Measured on
//! canyon at 256²: half the bound picked K = 1024 at `normal` (58 s on lavapipe, mean
//! |Δ| 0.0017 against the bound's 0.004; `bash benches/sky.sh scenes/canyon.ini`).

use crate::bake::quality::Quality;
use crate::cpu::sky::{HorizonSky, Measure};
use crate::cpu::CpuScene;
use crate::geometry::terrain::Terrain;
use crate::scene::image_sky::ImageSky;
use crate::scene::lighting::{sky_directions, LightSet};
use crate::scene::Scene;
use glam::Vec3;
use rayon::prelude::*;
use std::sync::Arc;

/// The pilot's points: a jittered 24 × 24 grid over the terrain.
const SIDE: usize = 24;
/// The largest K the pilot picks.
pub const MAX_K: u32 = 1024;
/// The largest K the pilot picks under an image sky.
pub const IMAGE_MAX_K: u32 = 2048;

/// The Vulkan baker's K for `quality` on `scene` (the quality's own K without ambient
/// light, or for `reference`, which only the cpu bakes).
pub fn vulkan_sky_directions(scene: &Scene, quality: Quality, measure: Measure) -> u32 {
    let base = quality.vulkan_sky_directions();
    let lights = LightSet::new(&scene.lights);
    let Some(ambient) = lights.ambient else {
        return base;
    };
    // An image sky's bounds are relative to its E (SPEC §12), 1 here: on canyon-dusk
    // at `high` K = 1024 left mean |Δ|/E 0.0022 (bound 0.0015), 2048 at 1024's pixels
    // 0.0013 (docs/skies.md).
    let cap = match lights.image {
        Some(_) => IMAGE_MAX_K,
        None => MAX_K,
    };
    if quality == Quality::Reference {
        return base;
    }
    let scale = ambient.iter().fold(0.0f32, |a, &c| a.max(c)) as f64;
    let cs = CpuScene::with_meshes(Terrain::from_spec(&scene.terrain), &scene.mesh_triangles());
    let points = points(&cs.terrain);
    let truth = HorizonSky::new(64, 256, 0.0, measure);
    let exact: Vec<f64> = points
        .par_iter()
        .enumerate()
        .map(|(i, &(o, n))| {
            let mut rays = 0;
            truth.at(&cs, o, n, HorizonSky::rotation(i as u64, 0), &mut rays)[0] as f64
        })
        .collect();
    let k = smallest_k(base, cap, quality, None, |k| {
        let dirs = sky_directions(k);
        let w = measure.weight(k) as f64;
        points
            .par_iter()
            .zip(&exact)
            .map(|(&(o, n), a)| {
                let est: f64 = dirs
                    .iter()
                    .filter(|d| n.dot(**d) > 0.0 && !cs.occluded(o, **d))
                    .map(|d| measure.facing(n.dot(*d)) as f64 * w)
                    .sum();
                (est - a).abs() * scale
            })
            .collect()
    });
    // Under an image sky the importance set's own error too, from that K on: the
    // larger K of the two measures.
    match lights.image.as_ref().filter(|_| measure == Measure::Cosine) {
        Some(image) => image_k(&cs, &points, image, quality, k, cap),
        None => k,
    }
}

/// The smallest K among `from`, 2·`from`, 4·`from` … below `cap` whose points' errors
/// (`errors(K)`) keep their mean and p99 within [`SHARE`] of `quality`'s bound, else
/// `cap`. With `trace` (and `LUMEL_SKY_PILOT` set) each K's errors go to standard
/// error under that name.
fn smallest_k(
    from: u32,
    cap: u32,
    quality: Quality,
    trace: Option<&str>,
    mut errors: impl FnMut(u32) -> Vec<f64>,
) -> u32 {
    let bound = quality.bound();
    let mut k = from;
    while k < cap {
        let (mae, p99) = mae_p99(errors(k));
        if let Some(name) = trace.filter(|_| std::env::var_os("LUMEL_SKY_PILOT").is_some()) {
            eprintln!("{name}, {quality}: mean / p99 |Δ|/E {mae:.5} / {p99:.4} at K = {k}");
        }
        if mae <= bound.mae * SHARE && p99 <= bound.p99 * SHARE {
            break;
        }
        k *= 2;
    }
    k.min(cap)
}

/// The Vulkan pilot under an image sky: the importance-drawn set of K directions with
/// its weights ([`ImageSky::directions`]), per channel, against the cpu's horizon sky
/// under the same map (128 sectors, the mean of two rotations; the meshes by its
/// directions), relative to open flat ground's E per channel (SPEC §12), the largest
/// channel a point. The set's directions crowd where the map is bright, so its error
/// depends on the map as well as the terrain, and the uniform set's error (what the
/// pilot measured alone before) does not tell it: on village-sky at 256², `high`, that
/// picked K = 256, which left mean |Δ|/E 0.0033 against the bound's 0.0015 (512:
/// 0.0016, 1024: 0.0011); this picks 1024 there, and on canyon-dusk the same K as
/// the uniform measure (512, 1536, 2048). The pilot takes the larger of the two.
fn image_k(
    cs: &CpuScene,
    points: &[(Vec3, Vec3)],
    image: &Arc<ImageSky>,
    quality: Quality,
    from: u32,
    cap: u32,
) -> u32 {
    let truth = HorizonSky::new(TRUTH_SECTORS, 256, 0.0, Measure::Cosine).with_image(image);
    let half = crate::cpu::sky::ROTATIONS / 2;
    let exact: Vec<[f64; 3]> = points
        .par_iter()
        .enumerate()
        .map(|(i, &(o, n))| {
            let mut rays = 0;
            let r = HorizonSky::rotation(i as u64, 0);
            let a = truth.at(cs, o, n, r, &mut rays);
            let b = truth.at(cs, o, n, (r + half) % crate::cpu::sky::ROTATIONS, &mut rays);
            [0, 1, 2].map(|c| (a[c] as f64 + b[c] as f64) / 2.0)
        })
        .collect();
    smallest_k(from, cap, quality, Some("vulkan sky pilot"), |k| {
        let dirs = image.directions(k);
        let est: Vec<[f64; 3]> = points
            .par_iter()
            .map(|&(o, n)| {
                let mut e = [0.0f64; 3];
                let seen = dirs
                    .iter()
                    .filter(|(d, _)| n.dot(*d) > 0.0 && !cs.occluded(o, *d));
                for (d, col) in seen {
                    let f = n.dot(*d) as f64;
                    (0..3).for_each(|c| e[c] += f * col[c] as f64);
                }
                e
            })
            .collect();
        relative_errors(&est, &exact, image)
    })
}

/// Surface points (lifted ray origins) and their normals on a jittered grid.
fn points(t: &Terrain) -> Vec<(Vec3, Vec3)> {
    let eps = crate::cpu::lift(t);
    let mut out = Vec::with_capacity(SIDE * SIDE);
    for j in 0..SIDE {
        for i in 0..SIDE {
            let a = crate::cpu::hash_angle(7, i as u64, j as u64) / std::f32::consts::TAU;
            let b = crate::cpu::hash_angle(11, i as u64, j as u64) / std::f32::consts::TAU;
            let x = (i as f32 + a) / SIDE as f32 * t.sx;
            let z = (j as f32 + b) / SIDE as f32 * t.sz;
            let mut first = None;
            t.for_each_piece(x, z, |sp, _| {
                first.get_or_insert((sp.position + sp.normal * eps, sp.normal));
            });
            out.extend(first);
        }
    }
    out
}

/// The cpu's horizon sectors under an image sky for `quality` on `scene` (the
/// quality's own without one, or with `--sky-samples`): the quality's n when the
/// pilot's error allows it, else twice n (docs/skies.md).
///
/// A map's light varies with azimuth, and where it lies low so does what a horizon
/// hides of it, so an image sky's sector sums vary more from point to point than a
/// uniform sky's: on canyon-dusk at 128² `normal` left mean |Δ|/E 0.0052 at n = 16
/// (bound 0.004), 0.0026 at 32; on hills under a Preetham sky n = 16 kept it. So the
/// pilot measures it: at the pilot's points it sets the terrain's share at n sectors,
/// averaged over [`LUMEL_ROTATIONS`] rotations as a lumel averages its corners,
/// against [`TRUTH_SECTORS`] sectors averaged over as many rotations, relative to
/// open flat ground's E per channel (SPEC §12), and takes n when mean and p99 are
/// within [`SHARE`] of the quality's bound. `reference` always takes 2n.
pub fn cpu_image_sectors(scene: &Scene, quality: Quality, n: u32) -> u32 {
    let lights = LightSet::new(&scene.lights);
    let Some(image) = lights.image.as_ref() else {
        return n;
    };
    if quality == Quality::Reference {
        return 2 * n;
    }
    let cs = CpuScene::with_meshes(Terrain::from_spec(&scene.terrain), &[]);
    let points = points(&cs.terrain);
    let truth = share_estimates(&cs, &points, TRUTH_SECTORS, image);
    let errors = |n| {
        mae_p99(relative_errors(
            &share_estimates(&cs, &points, n, image),
            &truth,
            image,
        ))
    };
    let err = errors(n);
    let bound = quality.bound();
    if std::env::var_os("LUMEL_SKY_PILOT").is_some() {
        // The figures of docs/skies.md: both candidates' errors, on standard error.
        let e2 = errors(2 * n);
        eprintln!(
            "cpu sky pilot, {quality}: mean / p99 |Δ|/E {:.5} / {:.4} at {n} sectors, {:.5} / {:.4} at {}",
            err.0, err.1, e2.0, e2.1, 2 * n
        );
    }
    match err.0 <= bound.mae * SHARE && err.1 <= bound.p99 * SHARE {
        true => n,
        false => 2 * n,
    }
}

/// The sectors of the pilot's truth.
const TRUTH_SECTORS: u32 = 128;
/// How many rotations a pilot point averages (a lumel's four corners at `normal`).
const LUMEL_ROTATIONS: usize = 4;
/// The share of the quality's bound the pilot's error may take.
const SHARE: f64 = 0.75;

/// At each point, the terrain's share of the image sky's light at `n` sectors, the
/// mean over [`LUMEL_ROTATIONS`] rotations starting at the point's own.
fn share_estimates(
    cs: &CpuScene,
    points: &[(Vec3, Vec3)],
    n: u32,
    image: &Arc<ImageSky>,
) -> Vec<[f64; 3]> {
    let hs = HorizonSky::new(n, 0, 0.0, Measure::Cosine).with_image(image);
    points
        .par_iter()
        .enumerate()
        .map(|(i, &(o, nrm))| {
            let mut gammas = vec![0.0f32; n as usize];
            let mut sum = [0.0f64; 3];
            let r0 = HorizonSky::rotation(i as u64, 0);
            for k in 0..LUMEL_ROTATIONS {
                let r = (r0 + k) % crate::cpu::sky::ROTATIONS;
                hs.horizons(cs, o, r, &mut gammas);
                let l = hs.terrain_light(nrm, &gammas, r);
                (0..3).for_each(|c| sum[c] += l[c] / LUMEL_ROTATIONS as f64);
            }
            sum
        })
        .collect()
}

/// Each point's |est − truth|/E in its largest channel (E of open flat ground under
/// what stays in the map).
fn relative_errors(est: &[[f64; 3]], truth: &[[f64; 3]], image: &ImageSky) -> Vec<f64> {
    est.iter()
        .zip(truth)
        .map(|(a, b)| {
            (0..3)
                .map(|c| (a[c] - b[c]).abs() / (image.open_flat[c] as f64).max(1e-12))
                .fold(0.0, f64::max)
        })
        .collect()
}

/// The mean and p99 of the points' errors.
fn mae_p99(mut err: Vec<f64>) -> (f64, f64) {
    err.sort_by(f64::total_cmp);
    let mae = err.iter().sum::<f64>() / err.len().max(1) as f64;
    let p99 = err
        .get((err.len() as f64 * 0.99) as usize)
        .copied()
        .unwrap_or(0.0);
    (mae, p99)
}
