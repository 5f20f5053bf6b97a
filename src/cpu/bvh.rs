//! The cpu baker's acceleration structure over mesh triangles, for shadow and sky rays:
//! a compressed wide BVH (CWBVH, eight children a node, SIMD box tests) built and walked
//! by the `obvhs` crate, asked only "does this ray hit anything" (any hit, early exit).
//!
//! Why a BVH and not the 2007 program's quadtree: a quadtree over the ground plane cuts
//! space, not objects, so a tree that straddles a cell border sits in several cells and
//! a tall mesh fills cells it only overhangs; a ray from a low sun crosses many cells
//! that hold the same triangles again and again. A BVH bounds objects tightly in all
//! three axes, holds each triangle once and adapts to clusters (a forest in one valley),
//! so the boxes a ray tests grow with log(triangles) wherever the triangles are.
//!
//! Why obvhs and not our own: a binned-SAH binary BVH written for this baker
//! (`git show 6caea96:src/bvh.rs`; `cargo bench --bench bvh` at that commit compares the
//! two) traced the forest scene's 437 684 occlusion rays at 2.08 M rays/s and built in
//! 108 ms; obvhs's CWBVH traced them at 3.25 M rays/s (1.56× faster) and built in 68 ms,
//! with the same answer for every ray. `cargo bench --bench bvh` now measures this
//! wrapper.

use crate::geometry::triangle::ray_triangle;
use glam::{Vec3, Vec3A};
use obvhs::cwbvh::CwBvh;
use obvhs::ray::Ray;
use obvhs::triangle::Triangle;
use std::time::Duration;

/// The mesh triangles of a scene in world space, ready for occlusion queries. Empty
/// when there are no meshes; then nothing is ever hit.
#[derive(Debug, Clone, Default)]
pub struct Bvh {
    bvh: Option<CwBvh>,
    tris: Vec<Triangle>,
}

impl Bvh {
    /// Builds the hierarchy over world-space triangles.
    pub fn build(triangles: &[[Vec3; 3]]) -> Bvh {
        if triangles.is_empty() {
            return Bvh::default();
        }
        let tris: Vec<Triangle> = triangles
            .iter()
            .map(|t| Triangle {
                v0: Vec3A::from(t[0]),
                v1: Vec3A::from(t[1]),
                v2: Vec3A::from(t[2]),
            })
            .collect();
        let bvh = obvhs::cwbvh::builder::build_cwbvh_from_tris(
            &tris,
            obvhs::BvhBuildParams::medium_build(),
            &mut Duration::default(),
        );
        Bvh {
            bvh: Some(bvh),
            tris,
        }
    }

    /// Triangles held.
    pub fn triangle_count(&self) -> usize {
        self.tris.len()
    }

    /// Triangle `i` of the order given to [`Bvh::build`], its corners as given.
    pub fn triangle(&self, i: usize) -> [Vec3; 3] {
        let t = &self.tris[i];
        [t.v0, t.v1, t.v2].map(Vec3::from)
    }

    /// True when the ray `origin + t·dir`, t ≥ 0, hits any triangle (either side).
    ///
    /// The answer is whether some triangle's own ray test hits, so it does not depend on
    /// how the tree was built (the boxes are conservative): the same for any thread count.
    #[inline]
    pub fn occluded(&self, origin: Vec3, dir: Vec3) -> bool {
        self.occluded_within(origin, dir, f32::INFINITY)
    }

    /// Whether a triangle meets the segment `origin + t·dir`, 0 ≤ t < `t_max`.
    pub fn occluded_within(&self, origin: Vec3, dir: Vec3, t_max: f32) -> bool {
        let Some(bvh) = &self.bvh else {
            return false;
        };
        let mut ray = obvhs_ray(origin, dir);
        ray.tmax = t_max;
        !bvh.ray_traverse_miss(ray, |r, id| {
            self.tris[bvh.primitive_indices[id] as usize].intersect(r)
        })
    }
}

impl Bvh {
    /// The nearest hit of the ray `origin + t·dir`, t ≥ 0: its t and the index of the
    /// triangle in the order given to [`Bvh::build`].
    pub fn closest(&self, origin: Vec3, dir: Vec3) -> Option<(f32, usize)> {
        let bvh = self.bvh.as_ref()?;
        let ray = obvhs_ray(origin, dir);
        let mut hit = obvhs::ray::RayHit::none();
        if bvh.ray_traverse(ray, &mut hit, |r, id| {
            self.tris[bvh.primitive_indices[id] as usize].intersect(r)
        }) {
            Some((
                hit.t,
                bvh.primitive_indices[hit.primitive_id as usize] as usize,
            ))
        } else {
            None
        }
    }
}

/// The obvhs ray for `origin + t·dir`, t ≥ 0. obvhs's box test divides by the
/// direction; a zero component (a sun at yaw 0, sky direction k = 0) gives 0·∞ = NaN on
/// a box face through the origin and a missed hit. A component of 1e-30 instead changes
/// no triangle test that matters and keeps the box test finite.
fn obvhs_ray(origin: Vec3, dir: Vec3) -> Ray {
    let dir = dir.map(|c| if c == 0.0 { 1e-30 } else { c });
    Ray::new_inf(Vec3A::from(origin), Vec3A::from(dir))
}

/// The reference the BVH is checked against: every triangle tested (two-sided
/// Möller–Trumbore, t ≥ 0). Linear in the triangles; for tests and benchmarks.
pub fn any_triangle_hit(tris: &[[Vec3; 3]], o: Vec3, d: Vec3) -> bool {
    tris.iter()
        .any(|tri| ray_triangle(o, d, *tri, 0.0).is_some())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::mesh::shapes::Rng;

    #[test]
    fn agrees_with_testing_every_triangle() {
        let mut rng = Rng::new(7);
        let mut tris = Vec::new();
        for _ in 0..2000 {
            let c = Vec3::new(
                rng.range(0.0, 100.0),
                rng.range(0.0, 20.0),
                rng.range(0.0, 100.0),
            );
            let mut corner = || {
                c + Vec3::new(
                    rng.range(-2.0, 2.0),
                    rng.range(-2.0, 2.0),
                    rng.range(-2.0, 2.0),
                )
            };
            tris.push([corner(), corner(), corner()]);
        }
        let bvh = Bvh::build(&tris);
        assert_eq!(bvh.triangle_count(), tris.len());
        let (mut hits, mut misses) = (0, 0);
        for _ in 0..5000 {
            let o = Vec3::new(
                rng.range(0.0, 100.0),
                rng.range(-1.0, 5.0),
                rng.range(0.0, 100.0),
            );
            let d = Vec3::new(
                rng.range(-1.0, 1.0),
                rng.range(0.05, 1.0),
                rng.range(-1.0, 1.0),
            )
            .normalize();
            let want = any_triangle_hit(&tris, o, d);
            assert_eq!(bvh.occluded(o, d), want, "{o} {d}");
            if want {
                hits += 1
            } else {
                misses += 1
            }
        }
        // Both outcomes occur, so the agreement is not vacuous.
        assert!(hits > 500 && misses > 500, "{hits} {misses}");
        // Axis-parallel rays (zero direction components) too.
        for d in [Vec3::Y, Vec3::X, -Vec3::Z] {
            for k in 0..200 {
                let o = Vec3::new(k as f32 * 0.5, 1.0, 50.0);
                assert_eq!(bvh.occluded(o, d), any_triangle_hit(&tris, o, d));
            }
        }
    }

    #[test]
    fn hits_lie_ahead_only() {
        let tri = [[
            Vec3::new(-1.0, 2.0, -1.0),
            Vec3::new(1.0, 2.0, -1.0),
            Vec3::new(0.0, 2.0, 1.0),
        ]];
        let bvh = Bvh::build(&tri);
        assert!(bvh.occluded(Vec3::ZERO, Vec3::Y));
        assert!(!bvh.occluded(Vec3::ZERO, -Vec3::Y));
        assert!(!bvh.occluded(Vec3::new(0.0, 3.0, 0.0), Vec3::Y));
        assert!(!Bvh::build(&[]).occluded(Vec3::ZERO, Vec3::Y));
    }
}
