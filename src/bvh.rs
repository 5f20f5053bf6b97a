//! A bounding volume hierarchy over mesh triangles for the cpu baker's shadow and sky
//! rays: built with the surface area heuristic over binned centroids (Wald 2007), walked
//! depth-first with an any-hit early exit.
//!
//! Why a BVH and not the 2007 program's quadtree: a quadtree over the ground plane
//! cuts space, not objects, so a tree that straddles a cell border lives in several cells
//! and a tall mesh fills cells it only overhangs; rays from low suns cross many cells
//! that each hold the same triangles. A SAH BVH bounds objects tightly in all three
//! axes, holds each triangle once and adapts to clusters (a forest in one valley), so
//! the number of boxes a ray tests grows with log(triangles) wherever they are.
//! Written here rather than taken from a crate because the baker needs only the
//! occlusion query (no closest hit, no normals, no refits): about 250 lines with the
//! any-hit walk, and the layout (32-byte nodes, triangles as v0/e1/e2 in leaf order)
//! stays under our control.

use glam::Vec3;

/// Bins per axis when choosing a split.
const BINS: usize = 16;
/// A node with at most this many triangles is a leaf whatever the heuristic says.
const MIN_SPLIT: usize = 2;
/// A node with more than this many triangles is split even if a leaf looks cheaper.
const MAX_LEAF: usize = 8;
/// Cost of testing one box relative to one triangle.
const TRAVERSAL_COST: f32 = 1.0;

/// One node: its box, and either two children (at `first`, `first + 1`; `count` = 0)
/// or `count` triangles starting at `first`.
#[derive(Debug, Clone, Copy)]
struct Node {
    lo: Vec3,
    first: u32,
    hi: Vec3,
    count: u32,
}

/// A triangle prepared for the Möller–Trumbore test.
#[derive(Debug, Clone, Copy)]
struct Tri {
    v0: Vec3,
    e1: Vec3,
    e2: Vec3,
}

/// The hierarchy. Empty when there are no triangles; then nothing is ever hit.
#[derive(Debug, Clone, Default)]
pub struct Bvh {
    nodes: Vec<Node>,
    tris: Vec<Tri>,
}

#[derive(Clone, Copy)]
struct Aabb {
    lo: Vec3,
    hi: Vec3,
}

impl Aabb {
    const EMPTY: Aabb = Aabb {
        lo: Vec3::splat(f32::INFINITY),
        hi: Vec3::splat(f32::NEG_INFINITY),
    };
    fn grow(&mut self, p: Vec3) {
        self.lo = self.lo.min(p);
        self.hi = self.hi.max(p);
    }
    fn join(&mut self, o: &Aabb) {
        self.lo = self.lo.min(o.lo);
        self.hi = self.hi.max(o.hi);
    }
    fn half_area(&self) -> f32 {
        let d = (self.hi - self.lo).max(Vec3::ZERO);
        d.x * d.y + d.y * d.z + d.z * d.x
    }
}

impl Bvh {
    /// Builds the hierarchy over world-space triangles.
    pub fn build(triangles: &[[Vec3; 3]]) -> Bvh {
        if triangles.is_empty() {
            return Bvh::default();
        }
        let boxes: Vec<Aabb> = triangles
            .iter()
            .map(|t| {
                let mut b = Aabb::EMPTY;
                t.iter().for_each(|p| b.grow(*p));
                b
            })
            .collect();
        let centroids: Vec<Vec3> = boxes.iter().map(|b| (b.lo + b.hi) * 0.5).collect();
        let mut order: Vec<u32> = (0..triangles.len() as u32).collect();
        let mut nodes = vec![Node {
            lo: Vec3::ZERO,
            first: 0,
            hi: Vec3::ZERO,
            count: 0,
        }];
        // (node index, range in `order`)
        let mut work = vec![(0usize, 0usize, triangles.len())];
        while let Some((ni, start, end)) = work.pop() {
            let mut bounds = Aabb::EMPTY;
            let mut cbounds = Aabb::EMPTY;
            for &t in &order[start..end] {
                bounds.join(&boxes[t as usize]);
                cbounds.grow(centroids[t as usize]);
            }
            nodes[ni].lo = bounds.lo;
            nodes[ni].hi = bounds.hi;
            let n = end - start;
            let split = if n <= MIN_SPLIT {
                None
            } else {
                best_split(&order[start..end], &boxes, &centroids, &cbounds)
                    .filter(|s| s.cost < n as f32 || n > MAX_LEAF)
            };
            let mid = match split {
                Some(s) => {
                    let (lo, ext) = (cbounds.lo[s.axis], cbounds.hi[s.axis] - cbounds.lo[s.axis]);
                    let slice = &mut order[start..end];
                    let mut i = 0;
                    for k in 0..slice.len() {
                        if bin_of(centroids[slice[k] as usize][s.axis], lo, ext) < s.bin {
                            slice.swap(i, k);
                            i += 1;
                        }
                    }
                    start + i
                }
                None => start,
            };
            // A degenerate split (all centroids equal) falls back to halving the range.
            let mid = if split.is_some() && (mid == start || mid == end) {
                start + n / 2
            } else {
                mid
            };
            if split.is_none() {
                nodes[ni].first = start as u32;
                nodes[ni].count = n as u32;
                continue;
            }
            let left = nodes.len();
            nodes[ni].first = left as u32;
            nodes[ni].count = 0;
            let blank = nodes[0];
            nodes.push(blank);
            nodes.push(blank);
            work.push((left, start, mid));
            work.push((left + 1, mid, end));
        }
        let tris = order
            .iter()
            .map(|&t| {
                let [a, b, c] = triangles[t as usize];
                Tri {
                    v0: a,
                    e1: b - a,
                    e2: c - a,
                }
            })
            .collect();
        Bvh { nodes, tris }
    }

    /// Triangles held.
    pub fn triangle_count(&self) -> usize {
        self.tris.len()
    }

    /// Nodes, inner and leaf.
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// True when the ray `origin + t·dir`, t ≥ 0, hits any triangle (either side).
    pub fn occluded(&self, origin: Vec3, dir: Vec3) -> bool {
        if self.nodes.is_empty() {
            return false;
        }
        let inv = dir.recip();
        let mut stack = [0u32; 64];
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let node = &self.nodes[stack[top] as usize];
            if !hits_box(node.lo, node.hi, origin, inv) {
                continue;
            }
            if node.count > 0 {
                let first = node.first as usize;
                for t in &self.tris[first..first + node.count as usize] {
                    if hits_triangle(t, origin, dir) {
                        return true;
                    }
                }
            } else if top + 2 <= stack.len() {
                stack[top] = node.first;
                stack[top + 1] = node.first + 1;
                top += 2;
            } else {
                // Deeper than the stack: test the subtree's triangles directly (never
                // reached for trees the builder makes, whose depth is far below 64).
                if self.subtree_hits(node.first as usize, origin, dir, inv)
                    || self.subtree_hits(node.first as usize + 1, origin, dir, inv)
                {
                    return true;
                }
            }
        }
        false
    }

    fn subtree_hits(&self, ni: usize, origin: Vec3, dir: Vec3, inv: Vec3) -> bool {
        let node = &self.nodes[ni];
        if !hits_box(node.lo, node.hi, origin, inv) {
            return false;
        }
        if node.count > 0 {
            let first = node.first as usize;
            return self.tris[first..first + node.count as usize]
                .iter()
                .any(|t| hits_triangle(t, origin, dir));
        }
        self.subtree_hits(node.first as usize, origin, dir, inv)
            || self.subtree_hits(node.first as usize + 1, origin, dir, inv)
    }
}

#[derive(Clone, Copy)]
struct Split {
    axis: usize,
    bin: usize,
    cost: f32,
}

fn bin_of(c: f32, lo: f32, ext: f32) -> usize {
    if ext <= 0.0 {
        return 0;
    }
    (((c - lo) / ext * BINS as f32) as usize).min(BINS - 1)
}

/// The cheapest binned split of `items` over the three axes, in units of one triangle
/// test per parent-box hit.
fn best_split(items: &[u32], boxes: &[Aabb], centroids: &[Vec3], cb: &Aabb) -> Option<Split> {
    let mut parent = Aabb::EMPTY;
    items.iter().for_each(|&t| parent.join(&boxes[t as usize]));
    let pa = parent.half_area().max(f32::MIN_POSITIVE);
    let mut best: Option<Split> = None;
    #[allow(clippy::needless_range_loop)] // `axis` indexes vectors, not a slice
    for axis in 0..3 {
        let (lo, ext) = (cb.lo[axis], cb.hi[axis] - cb.lo[axis]);
        if ext <= 0.0 {
            continue;
        }
        let mut bins = [(Aabb::EMPTY, 0usize); BINS];
        for &t in items {
            let b = bin_of(centroids[t as usize][axis], lo, ext);
            bins[b].0.join(&boxes[t as usize]);
            bins[b].1 += 1;
        }
        // Sweep from the right to get the right-hand areas and counts per split.
        let mut right = [(0.0f32, 0usize); BINS];
        let mut acc = Aabb::EMPTY;
        let mut cnt = 0;
        for b in (1..BINS).rev() {
            acc.join(&bins[b].0);
            cnt += bins[b].1;
            right[b] = (acc.half_area(), cnt);
        }
        let mut acc = Aabb::EMPTY;
        let mut cnt = 0;
        for b in 1..BINS {
            acc.join(&bins[b - 1].0);
            cnt += bins[b - 1].1;
            let (ra, rc) = right[b];
            if cnt == 0 || rc == 0 {
                continue;
            }
            let cost = TRAVERSAL_COST + (acc.half_area() * cnt as f32 + ra * rc as f32) / pa;
            if best.is_none_or(|s| cost < s.cost) {
                best = Some(Split { axis, bin: b, cost });
            }
        }
    }
    best
}

/// Slab test of the ray (t ≥ 0) against a box.
#[inline]
fn hits_box(lo: Vec3, hi: Vec3, origin: Vec3, inv: Vec3) -> bool {
    let t0 = (lo - origin) * inv;
    let t1 = (hi - origin) * inv;
    // min/max ignore the NaN of 0·∞ (a ray in a slab's plane), keeping the other bound.
    let tmin = t0.min(t1).max_element().max(0.0);
    let tmax = t0.max(t1).min_element();
    tmin <= tmax
}

/// Möller–Trumbore, two-sided, any t ≥ 0.
#[inline]
fn hits_triangle(t: &Tri, origin: Vec3, dir: Vec3) -> bool {
    let p = dir.cross(t.e2);
    let det = t.e1.dot(p);
    if det.abs() < 1e-12 {
        return false;
    }
    let inv = 1.0 / det;
    let s = origin - t.v0;
    let u = s.dot(p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return false;
    }
    let q = s.cross(t.e1);
    let v = dir.dot(q) * inv;
    if v < 0.0 || u + v > 1.0 {
        return false;
    }
    t.e2.dot(q) * inv >= 0.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::shapes::Rng;

    fn brute(tris: &[[Vec3; 3]], o: Vec3, d: Vec3) -> bool {
        tris.iter().any(|t| {
            hits_triangle(
                &Tri {
                    v0: t[0],
                    e1: t[1] - t[0],
                    e2: t[2] - t[0],
                },
                o,
                d,
            )
        })
    }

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
            let want = brute(&tris, o, d);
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
                assert_eq!(bvh.occluded(o, d), brute(&tris, o, d));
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
