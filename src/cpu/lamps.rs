//! Point lights (`type = 3`) in the cpu baker: c · max(0, N·l) · V_seg(p, q) ·
//! r²/(r² + d²), with V_seg a shadow *segment* to the lamp through the max-mip walk and
//! the BVH (nothing beyond the lamp counts). Plain N×N sampling (`--supersample N`,
//! `plain.rs`) traces it at every stratum with the suns and the sky; the quality levels
//! put lamps on the adaptive sampler's lattice (`adaptive.rs`): a lattice point's
//! segment to the lamp tells its neighbours as much as a sun's ray does.

use super::CpuScene;
use crate::scene::lighting::Lamp;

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
    (!blocked).then_some(c * lamp.falloff(d * d))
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
    (c * lamp.falloff(d * d)) as f64
}
