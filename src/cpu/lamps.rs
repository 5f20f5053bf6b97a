//! Point lights (`type = 3`) in the cpu baker: c · max(0, N·l) · V_seg(p, q) ·
//! r²/(r² + d²), with V_seg a shadow *segment* to the lamp through the max-mip walk and
//! the BVH (nothing beyond the lamp counts). With `--supersample N` (plain sampling)
//! [`add`] adds them to a finished bake with N×N stratified samples a lumel, weighted by
//! the surface area each stands for, as SPEC §2 samples a lumel; the quality levels put
//! lamps on the adaptive sampler's lattice instead (`adaptive.rs`): a lattice point's
//! segment to the lamp tells its neighbours as much as a sun's ray does.

use super::{lift, CpuScene};
use crate::lightmap::Lightmap;
use crate::scene::lighting::Lamp;
use rayon::prelude::*;

/// The lamp term at one surface point `p` with normal `n` (origin lifted off it).
#[inline]
pub(crate) fn lamp_light(
    scene: &CpuScene,
    lamp: &Lamp,
    p: glam::Vec3,
    n: glam::Vec3,
    eps: f32,
) -> Option<f32> {
    let to = lamp.position - p;
    let d = to.length();
    if d <= 0.0 {
        return None;
    }
    let l = to / d;
    let c = n.dot(l);
    if c <= 0.0 {
        return None;
    }
    let origin = p + n * eps;
    let reach = (lamp.position - origin).length();
    let blocked = scene.mip.occluded_within(&scene.terrain, origin, l, reach)
        || scene.meshes.occluded_within(origin, l, reach);
    let r2 = lamp.range * lamp.range;
    (!blocked).then_some(c * r2 / (r2 + d * d))
}

/// The lamp term at `p` with normal `n` as if nothing were in the way:
/// max(0, N·l) · r²/(r² + d²). Where a cell's lattice corners all see the lamp, the
/// adaptive sampler takes this at each of the cell's strata instead of tracing them.
#[inline]
pub(crate) fn lamp_unshadowed(lamp: &Lamp, p: glam::Vec3, n: glam::Vec3) -> f64 {
    let to = lamp.position - p;
    let d = to.length();
    if d <= 0.0 {
        return 0.0;
    }
    let c = n.dot(to / d);
    if c <= 0.0 {
        return 0.0;
    }
    let r2 = lamp.range * lamp.range;
    (c * r2 / (r2 + d * d)) as f64
}

/// Adds every lamp's light to `lm`, N×N samples a lumel; returns the shadow segments
/// traced. Rows in parallel, each lumel by one thread in a fixed order.
pub fn add(
    scene: &CpuScene,
    lamps: &[Lamp],
    n: u32,
    rows: &std::ops::Range<u32>,
    lm: &mut Lightmap,
) -> u64 {
    if lamps.is_empty() {
        return 0;
    }
    let (w, h) = (lm.width as usize, lm.height as usize);
    let n = n.max(1);
    let t = &scene.terrain;
    let eps = lift(t);
    let (su, sv) = (t.sx / w as f32, t.sz / h as f32);
    lm.data
        .par_chunks_mut(w)
        .enumerate()
        .map(|(v, row)| {
            let mut rays = 0u64;
            if !rows.contains(&(v as u32)) {
                return 0;
            }
            for (u, out) in row.iter_mut().enumerate() {
                let mut acc = [0.0f64; 3];
                let mut weight = 0.0f64;
                for b in 0..n {
                    for a in 0..n {
                        let x = (u as f32 + (a as f32 + 0.5) / n as f32) * su;
                        let z = (v as f32 + (b as f32 + 0.5) / n as f32) * sv;
                        t.for_each_piece(x, z, |sp, share| {
                            let wgt = share as f64 / sp.normal.y as f64;
                            weight += wgt;
                            for lamp in lamps {
                                rays += 1;
                                if let Some(e) =
                                    lamp_light(scene, lamp, sp.position, sp.normal, eps)
                                {
                                    for (a, c) in acc.iter_mut().zip(lamp.color) {
                                        *a += (c * e) as f64 * wgt;
                                    }
                                }
                            }
                        });
                    }
                }
                for (o, a) in out.iter_mut().zip(acc) {
                    *o += (a / weight) as f32;
                }
            }
            rays
        })
        .sum()
}
