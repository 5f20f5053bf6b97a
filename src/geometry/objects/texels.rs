//! Which triangle pieces each atlas texel holds: every mapped triangle clipped to the
//! texels its UVs cover, with the piece's world area. A texel's value is the
//! area-weighted average of E over its pieces (docs/objects.md).

use super::AtlasTriangle;
use glam::{Vec2, Vec3};
use rayon::prelude::*;

/// A triangle's part inside one texel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Piece {
    /// The triangle (index into the atlas's triangles).
    pub triangle: u32,
    /// World area of the part.
    pub area: f32,
    /// The part's centroid in atlas coordinates.
    pub centroid: Vec2,
}

/// The share of a texel's square that its `pieces` cover: 1 inside a chart, less at
/// its edges (a piece's area is its atlas area times its triangle's density).
pub fn cover(triangles: &[AtlasTriangle], pieces: &[Piece]) -> f32 {
    pieces
        .iter()
        .map(|pc| {
            pc.area
                / triangles[pc.triangle as usize]
                    .density
                    .max(f32::MIN_POSITIVE)
        })
        .sum()
}

/// Every texel's pieces, texel after texel.
#[derive(Debug, Clone, Default)]
pub struct TexelPieces {
    offsets: Vec<u32>,
    pieces: Vec<Piece>,
}

impl TexelPieces {
    /// Clips `triangles` to the texels of a `size` atlas.
    pub fn new(triangles: &[AtlasTriangle], size: [u32; 2]) -> Self {
        let n = size[0] as usize * size[1] as usize;
        let mut all: Vec<(u32, Piece)> = triangles
            .par_iter()
            .enumerate()
            .flat_map_iter(|(t, tri)| clip_to_texels(t as u32, tri, size))
            .collect();
        // Stable: pieces of a texel stay in triangle order, whatever the threads.
        all.sort_by_key(|(texel, p)| (*texel, p.triangle));
        let mut offsets = vec![0u32; n + 1];
        for (texel, _) in &all {
            offsets[*texel as usize + 1] += 1;
        }
        for i in 0..n {
            offsets[i + 1] += offsets[i];
        }
        TexelPieces {
            offsets,
            pieces: all.into_iter().map(|(_, p)| p).collect(),
        }
    }

    /// The pieces of texel `t` (y·W + x).
    pub fn of(&self, t: usize) -> &[Piece] {
        &self.pieces[self.offsets[t] as usize..self.offsets[t + 1] as usize]
    }

    /// Pieces over all texels.
    pub fn piece_count(&self) -> usize {
        self.pieces.len()
    }

    /// Whether some triangle maps to texel `t`.
    pub fn is_mapped(&self, t: usize) -> bool {
        self.offsets[t + 1] > self.offsets[t]
    }

    /// The texel's area-weighted max(0, N·s): the G of the Vulkan estimator for a
    /// direction toward `s` (0 for an unmapped texel).
    pub fn facing(&self, t: usize, triangles: &[AtlasTriangle], s: Vec3) -> f32 {
        self.weighted(t, |p| triangles[p.triangle as usize].normal.dot(s).max(0.0))
    }

    /// The texel's area-weighted average of `f` over its pieces (0 when unmapped).
    pub fn weighted(&self, t: usize, f: impl Fn(&Piece) -> f32) -> f32 {
        let (mut acc, mut area) = (0.0f64, 0.0f64);
        for p in self.of(t) {
            acc += (f(p) * p.area) as f64;
            area += p.area as f64;
        }
        if area > 0.0 {
            (acc / area) as f32
        } else {
            0.0
        }
    }
}

/// Each mapped texel's surface by normal: the distinct normals of its pieces with their
/// share of its area. Most texels lie on one flat face, so a direction's facing term
/// costs one dot product there instead of a walk over the pieces (the Vulkan baker
/// writes it for every texel and direction: forest's 385 directions × 757 000 texels).
#[derive(Debug, Clone, Default)]
pub struct NormalShares {
    /// The mapped texels, ascending.
    pub texels: Vec<u32>,
    offsets: Vec<u32>,
    shares: Vec<(Vec3, f32)>,
}

impl NormalShares {
    /// The shares of every mapped texel of `pieces` (over `triangles`) that is
    /// `above_ground` (a texel wholly under the terrain gets none, so it faces nothing).
    pub fn new(
        pieces: &TexelPieces,
        triangles: &[AtlasTriangle],
        above_ground: impl Fn(usize) -> bool,
    ) -> Self {
        let mut out = NormalShares {
            offsets: vec![0],
            ..Default::default()
        };
        for t in 0..pieces.offsets.len() - 1 {
            let of = pieces.of(t);
            if of.is_empty() || !above_ground(t) {
                continue;
            }
            let total: f64 = of.iter().map(|p| p.area as f64).sum();
            let start = out.shares.len();
            for p in of {
                let n = triangles[p.triangle as usize].normal;
                let w = (p.area as f64 / total) as f32;
                match out.shares[start..].iter_mut().find(|(m, _)| *m == n) {
                    Some(e) => e.1 += w,
                    None => out.shares.push((n, w)),
                }
            }
            out.texels.push(t as u32);
            out.offsets.push(out.shares.len() as u32);
        }
        out
    }

    /// The area-weighted max(0, N·s) of the k-th mapped texel.
    pub fn facing(&self, k: usize, s: Vec3) -> f32 {
        self.shares[self.offsets[k] as usize..self.offsets[k + 1] as usize]
            .iter()
            .map(|(n, w)| n.dot(s).max(0.0) * w)
            .sum()
    }
}

/// The pieces of one triangle, with their texels' indices.
fn clip_to_texels(t: u32, tri: &AtlasTriangle, size: [u32; 2]) -> Vec<(u32, Piece)> {
    let lo = tri.uv[0].min(tri.uv[1]).min(tri.uv[2]).max(Vec2::ZERO);
    let hi = tri.uv[0].max(tri.uv[1]).max(tri.uv[2]);
    let x1 = (hi.x.ceil() as u32).min(size[0]);
    let y1 = (hi.y.ceil() as u32).min(size[1]);
    let mut out = Vec::new();
    for y in lo.y.floor() as u32..y1 {
        for x in lo.x.floor() as u32..x1 {
            let poly = clip_square(&tri.uv, Vec2::new(x as f32, y as f32));
            let (area, centroid) = area_centroid(&poly);
            if area > 0.0 {
                out.push((
                    y * size[0] + x,
                    Piece {
                        triangle: t,
                        area: area * tri.density,
                        centroid,
                    },
                ));
            }
        }
    }
    out
}

/// The triangle clipped to the unit square at `corner` (Sutherland–Hodgman).
fn clip_square(tri: &[Vec2; 3], corner: Vec2) -> Vec<Vec2> {
    let mut poly = tri.to_vec();
    // Inside when d(p) ≥ 0, for each of the square's four edges.
    let planes: [(Vec2, f32); 4] = [
        (Vec2::X, -corner.x),
        (-Vec2::X, corner.x + 1.0),
        (Vec2::Y, -corner.y),
        (-Vec2::Y, corner.y + 1.0),
    ];
    for (n, c) in planes {
        let d = |p: Vec2| n.dot(p) + c;
        let mut next = Vec::with_capacity(poly.len() + 1);
        for i in 0..poly.len() {
            let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
            let (da, db) = (d(a), d(b));
            if da >= 0.0 {
                next.push(a);
            }
            if (da >= 0.0) != (db >= 0.0) {
                next.push(a + (b - a) * (da / (da - db)));
            }
        }
        poly = next;
        if poly.len() < 3 {
            return Vec::new();
        }
    }
    poly
}

/// A polygon's (unsigned) area and centroid.
fn area_centroid(poly: &[Vec2]) -> (f32, Vec2) {
    if poly.len() < 3 {
        return (0.0, Vec2::ZERO);
    }
    let (mut a2, mut c) = (0.0f32, Vec2::ZERO);
    for i in 0..poly.len() {
        let (p, q) = (poly[i], poly[(i + 1) % poly.len()]);
        let cross = p.perp_dot(q);
        a2 += cross;
        c += (p + q) * cross;
    }
    if a2.abs() < 1e-12 {
        return (0.0, Vec2::ZERO);
    }
    ((a2 * 0.5).abs(), c / (3.0 * a2))
}

/// Fills the unmapped texels within `rings` of a chart, ring by ring, from their
/// chart's texels alone (SPEC §8: every padding texel holds its chart's nearest value):
/// a texel of the next ring takes the mean of its 8 neighbours already filled from the
/// chart nearest to it (the lowest-numbered of those touching it, charts being numbered
/// in texel order), so two charts' light is never mixed in a padding texel.
pub fn dilate(data: &mut [[f32; 3]], size: [u32; 2], mapped: &[bool], rings: u32) {
    let (w, h) = (size[0] as usize, size[1] as usize);
    let mut chart = charts(mapped, w, h);
    for _ in 0..rings {
        let before = chart.clone();
        let snapshot = data.to_vec();
        for y in 0..h {
            for x in 0..w {
                let i = y * w + x;
                if before[i] != u32::MAX {
                    continue;
                }
                let near = neighbours(x, y, w, h).map(|j| before[j]).min();
                let Some(c) = near.filter(|&c| c != u32::MAX) else {
                    continue;
                };
                let (mut sum, mut n) = ([0.0f32; 3], 0);
                for j in neighbours(x, y, w, h).filter(|&j| before[j] == c) {
                    for (s, v) in sum.iter_mut().zip(snapshot[j]) {
                        *s += v;
                    }
                    n += 1;
                }
                data[i] = sum.map(|s| s / n as f32);
                chart[i] = c;
            }
        }
    }
}

/// The texel indices of (x, y)'s 8 neighbours inside a w×h grid.
fn neighbours(x: usize, y: usize, w: usize, h: usize) -> impl Iterator<Item = usize> {
    (y.saturating_sub(1)..(y + 2).min(h))
        .flat_map(move |ny| (x.saturating_sub(1)..(x + 2).min(w)).map(move |nx| ny * w + nx))
        .filter(move |&j| j != y * w + x)
}

/// Each mapped texel's chart (its 8-connected set of mapped texels), numbered in texel
/// order; unmapped texels u32::MAX.
pub fn charts(mapped: &[bool], w: usize, h: usize) -> Vec<u32> {
    let mut chart = vec![u32::MAX; mapped.len()];
    let mut next = 0u32;
    let mut stack = Vec::new();
    for start in 0..mapped.len() {
        if !mapped[start] || chart[start] != u32::MAX {
            continue;
        }
        chart[start] = next;
        stack.push(start);
        while let Some(i) = stack.pop() {
            for j in neighbours(i % w, i / w, w, h) {
                if mapped[j] && chart[j] == u32::MAX {
                    chart[j] = next;
                    stack.push(j);
                }
            }
        }
        next += 1;
    }
    chart
}

/// Each atlas texel's chart and instance, for the Vulkan baker's fallback when a texel
/// and its 3×3 neighbours get no pixel in a direction: it takes its chart's lit
/// fraction, else its instance's (docs/objects.md). A chart is a set of mapped texels
/// connected through their 8 neighbours (charts are at least `[bake] padding` ≥ 2
/// texels apart, so two never join); groups are numbered charts first, then instances
/// (`charts + k`), each texel holding [chart, charts + instance] (unmapped: u32::MAX).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TexelGroups {
    /// Per texel: [its chart, charts + its instance].
    pub of: Vec<[u32; 2]>,
    /// Charts found.
    pub charts: u32,
    /// Charts plus instances: the groups' count.
    pub groups: u32,
}

impl TexelGroups {
    /// The groups of a `size` atlas whose texels `mapped` says are mapped, with its
    /// instances' rectangles `[u0, v0, w, h]`.
    pub fn new(size: [u32; 2], mapped: impl Fn(usize) -> bool, rects: &[[u32; 4]]) -> Self {
        let (w, h) = (size[0] as usize, size[1] as usize);
        let mapped: Vec<bool> = (0..w * h).map(mapped).collect();
        let chart = charts(&mapped, w, h);
        let charts = chart
            .iter()
            .filter(|&&c| c != u32::MAX)
            .max()
            .map_or(0, |c| c + 1);
        let mut of: Vec<[u32; 2]> = chart.iter().map(|&c| [c, u32::MAX]).collect();
        for (k, &[u0, v0, rw, rh]) in rects.iter().enumerate() {
            for y in v0..(v0 + rh).min(size[1]) {
                for x in u0..(u0 + rw).min(size[0]) {
                    let t = y as usize * w + x as usize;
                    if of[t][0] != u32::MAX {
                        of[t][1] = charts + k as u32;
                    }
                }
            }
        }
        TexelGroups {
            of,
            charts,
            groups: charts + rects.len() as u32,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tri(uv: [Vec2; 3], density: f32) -> AtlasTriangle {
        AtlasTriangle {
            world: [Vec3::ZERO, Vec3::X, Vec3::Z],
            uv,
            normal: Vec3::Y,
            density,
            source: 0,
        }
    }

    #[test]
    fn pieces_add_up_to_the_triangle() {
        let t = tri(
            [
                Vec2::new(0.3, 0.2),
                Vec2::new(5.7, 1.1),
                Vec2::new(2.2, 4.9),
            ],
            2.5,
        );
        let p = TexelPieces::new(&[t], [8, 8]);
        let total: f32 = (0..64).flat_map(|k| p.of(k)).map(|p| p.area).sum();
        let uv_area = super::super::unwrap::uv_area(t.uv);
        assert!(
            (total - uv_area * 2.5).abs() < 1e-4,
            "{total} vs {}",
            uv_area * 2.5
        );
        // A texel wholly inside holds one whole texel's area.
        assert!((p.of(2 * 8 + 2)[0].area - 2.5).abs() < 1e-5);
        assert!(!p.is_mapped(7 * 8 + 7));
    }

    #[test]
    fn normal_shares_give_the_pieces_facing() {
        let a = tri(
            [
                Vec2::new(0.2, 0.2),
                Vec2::new(3.8, 0.2),
                Vec2::new(0.2, 3.8),
            ],
            1.5,
        );
        let mut b = tri(
            [
                Vec2::new(3.8, 3.8),
                Vec2::new(0.3, 3.8),
                Vec2::new(3.8, 0.3),
            ],
            0.5,
        );
        b.normal = Vec3::new(0.6, 0.8, 0.0);
        let tris = [a, b];
        let p = TexelPieces::new(&tris, [4, 4]);
        let shares = NormalShares::new(&p, &tris, |_| true);
        let s = Vec3::new(0.3, 0.5, -0.81).normalize();
        for (k, &t) in shares.texels.iter().enumerate() {
            let want = p.facing(t as usize, &tris, s);
            assert!((shares.facing(k, s) - want).abs() < 1e-6, "texel {t}");
        }
        assert_eq!(
            shares.texels.len(),
            (0..16).filter(|&t| p.is_mapped(t)).count()
        );
    }

    #[test]
    fn dilation_fills_from_neighbours_only() {
        let mut data = vec![[0.0; 3]; 9];
        data[4] = [1.0, 2.0, 3.0];
        let mut mapped = vec![false; 9];
        mapped[4] = true;
        dilate(&mut data, [3, 3], &mapped, 1);
        assert!(data.iter().all(|d| *d == [1.0, 2.0, 3.0]));
        let mut far = vec![[0.0; 3]; 5];
        far[0] = [1.0; 3];
        let m: Vec<bool> = (0..5).map(|i| i == 0).collect();
        dilate(&mut far, [5, 1], &m, 2);
        assert_eq!(far[2], [1.0; 3]);
        assert_eq!(far[3], [0.0; 3]);
        // Two charts a texel apart: the texel between them takes one chart's value (the
        // lower-numbered), never the mean of both (0.5).
        let (w, h) = (5usize, 3usize);
        let mut two = vec![[0.0f32; 3]; w * h];
        let mut m = vec![false; w * h];
        for y in 0..h {
            for (x, v) in [(0usize, 0.0f32), (1, 0.0), (3, 1.0), (4, 1.0)] {
                two[y * w + x] = [v; 3];
                m[y * w + x] = true;
            }
        }
        dilate(&mut two, [w as u32, h as u32], &m, 4);
        for y in 0..h {
            let row: Vec<f32> = (0..w).map(|x| two[y * w + x][0]).collect();
            assert_eq!(row, [0.0, 0.0, 0.0, 1.0, 1.0], "row {y}");
        }
    }

    #[test]
    fn groups_are_charts_then_instances() {
        // Two charts in one instance's rectangle (a gap of one texel between them),
        // one chart in a second; a diagonal step joins a chart.
        let (w, h) = (8usize, 3usize);
        let mapped_at = [(0, 0), (1, 0), (2, 1), (4, 0), (4, 1), (7, 2)];
        let mapped = |t: usize| mapped_at.contains(&(t % w, t / w));
        let g = TexelGroups::new([w as u32, h as u32], mapped, &[[0, 0, 6, 3], [6, 0, 2, 3]]);
        assert_eq!((g.charts, g.groups), (3, 5));
        let at = |x: usize, y: usize| g.of[y * w + x];
        assert_eq!(at(0, 0), [0, 3]);
        assert_eq!(at(2, 1), [0, 3]);
        assert_eq!(at(4, 0), [1, 3]);
        assert_eq!(at(4, 1), [1, 3]);
        assert_eq!(at(7, 2), [2, 4]);
        assert_eq!(at(3, 0), [u32::MAX; 2]);
    }
}
