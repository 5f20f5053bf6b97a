//! SPEC §2's exposed mean: which surface points lie inside a mesh. A point is *covered*
//! when more than half of a fixed cosine-weighted set of directions about its normal
//! first meet the back of a mesh triangle (the ground under a house, a wall's foot in a
//! rock). A lumel's exposed share is the share of its surface's sample points that are
//! not covered; both bakers divide their patch mean by it (covered points get no light:
//! every ray from inside a closed mesh meets it), and a lumel with no exposed point is
//! filled from its exposed neighbours ([`fill_covered`]).

use super::{bounce::frame, lift, CpuScene};
use glam::Vec3;
use rayon::prelude::*;

/// The least exposed share a lumel's own light is kept at: below it the lumel is
/// filled as a covered one. A sliver's exposed mean is its patch mean divided by the
/// share, and so are both bakers' errors: on the village at 256² lumels exposed on 1
/// or 2 of 36 points came out 20–35× apart between the bakers (cpu 0.020 against
/// Vulkan 0.077 at share 0.056), and a covered lumel filled from them carried it on.
pub const MIN_SHARE: f32 = 0.5;

/// Points along each side of a lumel the cover is classified at (the share's steps are
/// 1/G², area-weighted).
pub const GRID: u32 = 6;

/// Directions a point is classified by: rings × azimuths, cosine-weighted strata.
const RINGS: u32 = 4;
const AZIMUTHS: u32 = 8;

/// Whether the point `p` with normal `n` lies inside a mesh (see the module).
pub fn covered(scene: &CpuScene, p: Vec3, n: Vec3) -> bool {
    let m = RINGS * AZIMUTHS;
    let (tx, tz) = frame(n);
    let origin = p + n * lift(&scene.terrain);
    let (mut back, mut other) = (0, 0);
    for k in 0..m {
        let (i, j) = (k % RINGS, k / RINGS);
        let r2 = (i as f32 + 0.5) / RINGS as f32;
        let phi = (j as f32 + 0.5) / AZIMUTHS as f32 * std::f32::consts::TAU;
        let r = r2.sqrt();
        let (s, c) = phi.sin_cos();
        let d = (tx * (r * c) + tz * (r * s) + n * (1.0 - r2).max(0.0).sqrt()).normalize();
        if meets_a_back(scene, origin, d) {
            back += 1;
        } else {
            other += 1;
        }
        // Decided: more than half, or no longer reachable.
        if 2 * back > m {
            return true;
        }
        if 2 * other >= m {
            return false;
        }
    }
    false
}

/// Whether the first surface along the ray is the back of a mesh triangle.
fn meets_a_back(scene: &CpuScene, origin: Vec3, d: Vec3) -> bool {
    let Some((tm, tri)) = scene.meshes.closest(origin, d) else {
        return false;
    };
    let [a, b, c] = scene.meshes.triangle(tri);
    let back = (b - a).cross(c - a).dot(d) > 0.0;
    back && !scene.mip.occluded_within(&scene.terrain, origin, d, tm)
}

/// Each lumel's exposed share of a `w`×`h` lightmap over `rows` (1 outside them and
/// wherever no mesh lies over the lumel), or None when the scene has no meshes.
pub fn exposed_shares(
    scene: &CpuScene,
    w: u32,
    h: u32,
    rows: std::ops::Range<u32>,
) -> Option<Vec<f32>> {
    CoverMap::new(scene, w, h, rows).map(|c| c.shares)
}

/// Points along each side of a lumel in a [`CoverMap`]'s masks: G cells of 4×4.
const MASK: usize = GRID as usize * 4;

/// Which parts of each lumel are exposed: its share, and for a lumel partly covered
/// the open points of a (4G)² grid over it (a cell of the G×G grid that no outline
/// crosses takes its centre's class), which the cpu baker's samples look up.
#[derive(Debug, Clone)]
pub struct CoverMap {
    /// Each lumel's exposed share.
    pub shares: Vec<f32>,
    /// A partly covered lumel's open points, row-major; empty for the others.
    masks: Vec<Vec<bool>>,
    width: usize,
    /// A lumel's sides in world units.
    side: [f32; 2],
}

impl CoverMap {
    /// The map of a `w`×`h` lightmap over `rows`; None without meshes.
    pub fn new(scene: &CpuScene, w: u32, h: u32, rows: std::ops::Range<u32>) -> Option<Self> {
        if scene.meshes.triangle_count() == 0 {
            return None;
        }
        let (w, h) = (w as usize, h as usize);
        let parts = Parts::of(scene);
        let near = near_meshes(scene, &parts, w, h);
        let lumels: Vec<(f32, Vec<bool>)> = (0..w * h)
            .into_par_iter()
            .map(|k| {
                let (u, v) = (k % w, k / w);
                match (&near[k], rows.contains(&(v as u32))) {
                    (Some(n), true) => lumel_share(scene, n.filter(&parts), (u, v), (w, h)),
                    _ => (1.0, Vec::new()),
                }
            })
            .collect();
        let (shares, masks) = lumels.into_iter().unzip();
        let t = &scene.terrain;
        Some(CoverMap {
            shares,
            masks,
            width: w,
            side: [t.sx / w as f32, t.sz / h as f32],
        })
    }

    /// Whether the point (x, z) of lumel `k` is exposed (by its mask; a lumel without
    /// one is wholly exposed or wholly covered as its share says).
    pub fn open_at(&self, k: usize, x: f32, z: f32) -> bool {
        let mask = &self.masks[k];
        if mask.is_empty() {
            return self.shares[k] > 0.0;
        }
        let (u, v) = (k % self.width, k / self.width);
        let cell = |p: f32, o: usize, side: f32| {
            (((p / side - o as f32) * MASK as f32).floor().max(0.0) as usize).min(MASK - 1)
        };
        mask[cell(z, v, self.side[1]) * MASK + cell(x, u, self.side[0])]
    }
}

/// Lumel (u, v)'s exposed share and, when partly covered, its open points (see
/// [`CoverMap`]): surface weights (share / N.y, as the bakers weigh their samples)
/// summed where not covered, over all, at the centres of a G×G grid; where a point's
/// class differs from a neighbour's (the mesh's outline crosses there), its cell is
/// split into 4×4 points. A Vulkan lumel is divided by the share, so its steps are
/// the Vulkan baker's error at a mesh's foot: at G alone a lumel half under a wall
/// could be 0.5 or 0.56.
fn lumel_share(
    scene: &CpuScene,
    maybe: impl Fn(Vec3) -> bool,
    (u, v): (usize, usize),
    (w, h): (usize, usize),
) -> (f32, Vec<bool>) {
    let t = &scene.terrain;
    let (su, sv) = (t.sx / w as f32, t.sz / h as f32);
    let g = GRID as usize;
    // The share of the area around (x, z) that is open, and its weight.
    let at = |fx: f32, fz: f32| {
        let (mut open, mut all) = (0.0f64, 0.0f64);
        t.for_each_piece((u as f32 + fx) * su, (v as f32 + fz) * sv, |sp, share| {
            let wgt = (share / sp.normal.y) as f64;
            all += wgt;
            if !maybe(sp.position) || !covered(scene, sp.position, sp.normal) {
                open += wgt;
            }
        });
        (open, all)
    };
    let cells: Vec<(f64, f64)> = (0..g * g)
        .map(|k| {
            at(
                ((k % g) as f32 + 0.5) / g as f32,
                ((k / g) as f32 + 0.5) / g as f32,
            )
        })
        .collect();
    let open_of = |c: (f64, f64)| c.0 * 2.0 > c.1;
    let mut mask = vec![false; MASK * MASK];
    let (mut open, mut all) = (0.0f64, 0.0f64);
    for k in 0..g * g {
        let (a, b) = (k % g, k / g);
        let edge = [(0i64, 1i64), (1, 0), (0, -1), (-1, 0)]
            .iter()
            .any(|(da, db)| {
                let (na, nb) = (a as i64 + da, b as i64 + db);
                (0..g as i64).contains(&na)
                    && (0..g as i64).contains(&nb)
                    && open_of(cells[nb as usize * g + na as usize]) != open_of(cells[k])
            });
        for s in 0..16 {
            let (i, j) = (a * 4 + s % 4, b * 4 + s / 4);
            if !edge {
                mask[j * MASK + i] = open_of(cells[k]);
                continue;
            }
            // 4×4 points over the cell, each standing for a 16th of it.
            let (o, wt) = at(
                (i as f32 + 0.5) / MASK as f32,
                (j as f32 + 0.5) / MASK as f32,
            );
            mask[j * MASK + i] = open_of((o, wt));
            open += o / 16.0;
            all += wt / 16.0;
        }
        if !edge {
            open += cells[k].0;
            all += cells[k].1;
        }
    }
    let share = (open / all) as f32;
    match share > 0.0 && share < 1.0 {
        true => (share, mask),
        false => (share, Vec::new()),
    }
}

/// Which of a lumel's sample points the cpu baker keeps (SPEC §2): all of a lumel no
/// mesh reaches, none of one that will be filled (share under [`MIN_SHARE`]), and of
/// the others those its [`CoverMap`] mask marks open. The cpu's lumel is then the mean
/// over its kept samples, the exposed mean itself; dividing its patch mean by the
/// share instead put the samples' own exposed fraction against the share's points (a
/// lumel whose 4×4 samples were 12 of 16 open and whose share was ½ came out at 1.5×
/// its light: the sky-view factor of a sunk house's edge at 1.21). Classifying every
/// sample by [`covered`] itself made the forest's `reference` 2.5× slower.
#[derive(Clone, Copy)]
pub enum Exposure<'a> {
    /// Every point is kept.
    Open,
    /// No point is kept.
    Filled,
    /// Each point is looked up in lumel `.1`'s mask.
    Partly(&'a CoverMap, usize),
}

impl<'a> Exposure<'a> {
    /// Lumel `k`'s (None: no meshes).
    pub fn of(cover: Option<&'a CoverMap>, k: usize) -> Self {
        match cover.map(|c| c.shares[k]) {
            None => Exposure::Open,
            Some(f) if f >= 1.0 => Exposure::Open,
            Some(f) if f < MIN_SHARE => Exposure::Filled,
            Some(_) => Exposure::Partly(cover.expect("a share"), k),
        }
    }

    /// Whether the point `p` is kept.
    pub fn keeps(self, p: Vec3) -> bool {
        match self {
            Exposure::Open => true,
            Exposure::Filled => false,
            Exposure::Partly(c, k) => c.open_at(k, p.x, p.z),
        }
    }
}

/// What may cover a lumel's points: the lumels no mesh triangle's horizontal bounds
/// overlap (one lumel of margin) have None, and no point of theirs can be covered.
#[derive(Debug, Clone, Default)]
struct Near {
    /// An open part's triangle reaches it: every point is classified.
    open: bool,
    /// The closed parts whose bounds reach it.
    closed: Vec<u32>,
}

impl Near {
    /// Whether a point at `p` may be covered: beside an open part, or inside a closed
    /// part's bounds (with the rays' lift of margin). A ray from outside every closed
    /// part first meets a front face, so the vote ([`covered`]) of a point outside all
    /// their bounds is "open": skipping it changes no share (the same bytes on the
    /// village and the forest). On the forest at 256² it took the cover map from 11.3 s
    /// to 9.7 s only: its trees are sunk 0.9 units, so the hillsides reach into their
    /// crowns' bounds.
    fn filter<'a>(&'a self, parts: &'a Parts) -> impl Fn(Vec3) -> bool + 'a {
        move |p| {
            self.open
                || self.closed.iter().any(|&c| {
                    let (lo, hi) = parts.bounds[c as usize];
                    p.cmpge(lo - parts.margin).all() && p.cmple(hi + parts.margin).all()
                })
        }
    }
}

/// The meshes' parts: triangles joined by shared corners (equal positions).
struct Parts {
    /// Each triangle's part.
    of: Vec<u32>,
    /// Each part's bounds.
    bounds: Vec<(Vec3, Vec3)>,
    /// Whether each part is closed: every edge shared by exactly two of its triangles.
    closed: Vec<bool>,
    /// The rays' lift ([`lift`]) along each axis.
    margin: Vec3,
}

impl Parts {
    fn of(scene: &CpuScene) -> Parts {
        let n = scene.meshes.triangle_count();
        let key = |p: Vec3| p.to_array().map(f32::to_bits);
        let edge = |p: [u32; 3], q: [u32; 3]| (p.min(q), p.max(q));
        let mut parent: Vec<usize> = (0..n).collect();
        let mut first = std::collections::HashMap::new();
        let mut edges = std::collections::HashMap::<_, u32>::new();
        for k in 0..n {
            let tri = scene.meshes.triangle(k).map(key);
            for (i, p) in tri.iter().enumerate() {
                let j = *first.entry(*p).or_insert(k);
                let (a, b) = (root(&mut parent, j), root(&mut parent, k));
                parent[a.max(b)] = a.min(b);
                *edges.entry(edge(*p, tri[(i + 1) % 3])).or_default() += 1;
            }
        }
        let mut ids = std::collections::HashMap::new();
        let of: Vec<u32> = (0..n)
            .map(|k| {
                let r = root(&mut parent, k);
                let next = ids.len() as u32;
                *ids.entry(r).or_insert(next)
            })
            .collect();
        let mut bounds = vec![(Vec3::INFINITY, Vec3::NEG_INFINITY); ids.len()];
        for (k, &c) in of.iter().enumerate() {
            for p in scene.meshes.triangle(k) {
                let b = &mut bounds[c as usize];
                *b = (b.0.min(p), b.1.max(p));
            }
        }
        let mut closed = vec![true; ids.len()];
        for (k, &c) in of.iter().enumerate() {
            let tri = scene.meshes.triangle(k).map(key);
            for i in 0..3 {
                if edges.get(&edge(tri[i], tri[(i + 1) % 3])) != Some(&2) {
                    closed[c as usize] = false;
                }
            }
        }
        Parts {
            of,
            bounds,
            closed,
            margin: Vec3::splat(2.0 * lift(&scene.terrain)),
        }
    }
}

/// The root of `k`'s set in a union-find forest, halving the path.
fn root(parent: &mut [usize], mut k: usize) -> usize {
    while parent[k] != k {
        parent[k] = parent[parent[k]];
        k = parent[k];
    }
    k
}

/// Each lumel's [`Near`]: what some mesh triangle's horizontal bounds reach (one lumel
/// of margin).
fn near_meshes(scene: &CpuScene, parts: &Parts, w: usize, h: usize) -> Vec<Option<Near>> {
    let t = &scene.terrain;
    let mut near: Vec<Option<Near>> = vec![None; w * h];
    let to_u = |x: f32| (x / t.sx * w as f32).floor() as i64;
    let to_v = |z: f32| (z / t.sz * h as f32).floor() as i64;
    for k in 0..scene.meshes.triangle_count() {
        let tri = scene.meshes.triangle(k);
        let (lo, hi) = (
            tri[0].min(tri[1]).min(tri[2]),
            tri[0].max(tri[1]).max(tri[2]),
        );
        let c = parts.of[k];
        let (u0, u1) = ((to_u(lo.x) - 1).max(0), (to_u(hi.x) + 1).min(w as i64 - 1));
        let (v0, v1) = ((to_v(lo.z) - 1).max(0), (to_v(hi.z) + 1).min(h as i64 - 1));
        for v in v0..=v1 {
            for u in u0..=u1 {
                let n = near[v as usize * w + u as usize].get_or_insert_with(Near::default);
                match parts.closed[c as usize] {
                    false => n.open = true,
                    true if !n.closed.contains(&c) => n.closed.push(c),
                    true => {}
                }
            }
        }
    }
    near
}

/// A map's patch means turned into exposed means: `data` holds `bands` values a lumel
/// (`w` lumels a row); each lumel of `rows` is divided by its exposed share (with
/// `divide`; without, the baker left its covered samples out itself, [`Exposure`]);
/// those under [`MIN_SHARE`] are filled ([`fill_covered`]). Returns how many were
/// filled.
pub fn expose(
    data: &mut [f32],
    bands: usize,
    shares: &[f32],
    w: usize,
    rows: std::ops::Range<u32>,
    divide: bool,
) -> u64 {
    let mut covered = 0;
    for (k, (e, s)) in data.chunks_exact_mut(bands).zip(shares).enumerate() {
        if !rows.contains(&((k / w) as u32)) {
            continue;
        }
        if *s < MIN_SHARE {
            e.fill(f32::NAN);
            covered += 1;
        } else if divide && *s < 1.0 {
            e.iter_mut().for_each(|v| *v /= *s);
        }
    }
    if covered > 0 {
        // From the wholly exposed lumels first: a partly exposed one's light is its
        // baker's least certain (Vulkan's divided by its share: on the village at 256²
        // the covered lumels filled from them were 0.014 from the reference in mean
        // against 0.002 elsewhere, and held the `normal` p99 at 0.0254 over its bound).
        let sources: Vec<bool> = data
            .chunks_exact(bands)
            .zip(shares)
            .map(|(e, s)| *s >= 1.0 || e[0].is_nan())
            .collect();
        fill_covered(data, bands, w, Some(&sources));
        fill_covered(data, bands, w, None);
    }
    covered
}

/// The window [u0, v0, u1, v1) (ends exclusive) holding the window `[cols, rows]` of a
/// `w`-wide map, every 8-connected group of `covered` lumels it meets, and one lumel
/// round each such group (clipped to the map).
pub fn groups_reach(
    covered: &[bool],
    w: usize,
    [cols, rows]: [std::ops::Range<u32>; 2],
) -> [u32; 4] {
    let h = covered.len() / w.max(1);
    let mut out = [cols.start, rows.start, cols.end, rows.end];
    let mut seen = vec![false; covered.len()];
    for v in rows.clone() {
        for u in cols.clone() {
            let k = v as usize * w + u as usize;
            if !covered[k] || seen[k] {
                continue;
            }
            // The group's bounds, by a flood fill.
            let mut stack = vec![k];
            seen[k] = true;
            while let Some(i) = stack.pop() {
                let (x, y) = (i % w, i / w);
                out[0] = out[0].min(x.saturating_sub(1) as u32);
                out[1] = out[1].min(y.saturating_sub(1) as u32);
                out[2] = out[2].max((x + 2).min(w) as u32);
                out[3] = out[3].max((y + 2).min(h) as u32);
                for ny in y.saturating_sub(1)..(y + 2).min(h) {
                    for nx in x.saturating_sub(1)..(x + 2).min(w) {
                        let j = ny * w + nx;
                        if covered[j] && !seen[j] {
                            seen[j] = true;
                            stack.push(j);
                        }
                    }
                }
            }
        }
    }
    out
}

/// Fills the NaN lumels of a `w`-wide map of `bands` values a lumel, ring by ring,
/// with the mean of their 8 neighbours that held a value before the ring (those
/// `within` marks, when given: an atlas's mapped texels, the lumels a fill starts from;
/// what no ring reaches then stays NaN), else what no ring reaches gets 0.
pub fn fill_covered(data: &mut [f32], bands: usize, w: usize, within: Option<&[bool]>) {
    let h = data.len() / (w * bands).max(1);
    let mut sum = vec![0.0f32; bands];
    loop {
        let before = data.to_vec();
        let (mut open, mut changed) = (false, false);
        for y in 0..h {
            for x in 0..w {
                let i = y * w + x;
                if !before[i * bands].is_nan() {
                    continue;
                }
                sum.fill(0.0);
                let mut n = 0;
                for ny in y.saturating_sub(1)..(y + 2).min(h) {
                    for nx in x.saturating_sub(1)..(x + 2).min(w) {
                        let j = ny * w + nx;
                        let e = &before[j * bands..(j + 1) * bands];
                        if within.is_none_or(|m| m[j]) && !e[0].is_nan() {
                            sum.iter_mut().zip(e).for_each(|(s, v)| *s += v);
                            n += 1;
                        }
                    }
                }
                if n > 0 {
                    let out = &mut data[i * bands..(i + 1) * bands];
                    out.iter_mut()
                        .zip(&sum)
                        .for_each(|(o, s)| *o = s / n as f32);
                    changed = true;
                } else {
                    open = true;
                }
            }
        }
        if !open {
            return;
        }
        if !changed {
            // What no ring reaches: 0 where nothing else can fill it.
            if within.is_none() {
                data.iter_mut()
                    .filter(|v| v.is_nan())
                    .for_each(|v| *v = 0.0);
            }
            return;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::mesh::shapes::cuboid;
    use crate::geometry::terrain::Terrain;

    /// A flat 16×16 terrain at y = 0 with a 4×2×4 box standing at (8, 0, 8), its
    /// triangles as the file gives them or each turned inside out.
    fn boxed(inside_out: bool) -> CpuScene {
        let m = cuboid(Vec3::new(4.0, 2.0, 4.0));
        let at = Vec3::new(8.0, 0.0, 8.0);
        let tris: Vec<[Vec3; 3]> = m
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| m.positions[i as usize] + at);
                if inside_out {
                    [a, c, b]
                } else {
                    [a, b, c]
                }
            })
            .collect();
        CpuScene::with_meshes(
            Terrain::from_heights(17, 17, 16.0, vec![0.0; 17 * 17]),
            &tris,
        )
    }

    #[test]
    fn ground_inside_a_box_is_covered_and_beside_it_is_not() {
        let s = boxed(false);
        let up = Vec3::Y;
        assert!(covered(&s, Vec3::new(8.0, 0.0, 8.0), up));
        assert!(covered(&s, Vec3::new(6.2, 0.0, 9.7), up));
        assert!(!covered(&s, Vec3::new(5.8, 0.0, 8.0), up));
        assert!(!covered(&s, Vec3::new(1.0, 0.0, 1.0), up));
        // Turned inside out, the box shows its fronts to the inside: nothing covered
        // (the back-face rule, not "any mesh above").
        let flipped = boxed(true);
        assert!(!covered(&flipped, Vec3::new(8.0, 0.0, 8.0), up));
    }

    #[test]
    fn a_lumels_share_is_the_part_of_it_outside_the_box() {
        // 8×8 lumels of 2 units: the box spans x, z ∈ [6, 10], lumels 3 and 4 whole,
        // lumels 2 and 5 not at all (their edges at 4–6 and 10–12).
        let s = boxed(false);
        let shares = exposed_shares(&s, 8, 8, 0..8).unwrap();
        assert_eq!(shares[3 * 8 + 3], 0.0);
        assert_eq!(shares[4 * 8 + 4], 0.0);
        assert_eq!(shares[3 * 8 + 2], 1.0);
        assert_eq!(shares[0], 1.0);
        // 16×16 lumels of 1 unit: lumel 6 is inside (6–7), lumel 5 outside.
        let fine = exposed_shares(&s, 16, 16, 0..16).unwrap();
        assert_eq!(fine[7 * 16 + 6], 0.0);
        assert_eq!(fine[7 * 16 + 5], 1.0);
        // No meshes: no shares.
        let bare = CpuScene::new(Terrain::from_heights(3, 3, 2.0, vec![0.0; 9]));
        assert!(exposed_shares(&bare, 2, 2, 0..2).is_none());
    }

    #[test]
    fn exposing_divides_by_the_share_and_fills_the_covered_from_neighbours() {
        // A 3×1 map: a whole lumel, a half-exposed one, a covered one.
        let mut data = vec![0.8, 0.8, 0.0];
        let covered = expose(&mut data, 1, &[1.0, 0.5, 0.0], 3, 0..1, false);
        assert_eq!(covered, 1);
        assert_eq!(data, vec![0.8, 0.8, 0.8]);
        // A dividing baker's half-exposed patch mean is divided by its share.
        let mut data = vec![0.8, 0.4, 0.0];
        let covered = expose(&mut data, 1, &[1.0, 0.5, 0.0], 3, 0..1, true);
        assert_eq!(covered, 1);
        assert_eq!(data, vec![0.8, 0.8, 0.8]);
        let mut data = vec![0.8, 0.3, 0.0];
        expose(&mut data, 1, &[1.0, 0.75, 0.0], 3, 0..1, true);
        // No wholly exposed lumel beside the covered one: it takes the divided one's.
        assert!(
            (data[1] - 0.4).abs() < 1e-6 && (data[2] - 0.4).abs() < 1e-6,
            "{data:?}"
        );
        // A sliver under MIN_SHARE is filled, not divided.
        let mut data = vec![0.8, 0.04, 0.6];
        expose(&mut data, 1, &[1.0, 0.05, 1.0], 3, 0..1, false);
        assert!((data[1] - 0.7).abs() < 1e-6, "{data:?}");
    }

    #[test]
    fn a_parts_window_reaches_round_the_covered_groups_it_meets() {
        // 6×4: a group at (1..3, 1) and a lone one at (5, 3).
        let mut c = vec![false; 24];
        c[6 + 1] = true;
        c[6 + 2] = true;
        c[3 * 6 + 5] = true;
        // Row 1 alone meets the first group: rows 0..3, columns 0..4.
        assert_eq!(groups_reach(&c, 6, [0..6, 1..2]), [0, 0, 6, 3]);
        assert_eq!(groups_reach(&c, 6, [2..3, 1..2]), [0, 0, 4, 3]);
        // Row 0 meets none: unchanged.
        assert_eq!(groups_reach(&c, 6, [0..6, 0..1]), [0, 0, 6, 1]);
        // Row 3 meets the lone one: from row 2.
        assert_eq!(groups_reach(&c, 6, [0..6, 3..4]), [0, 2, 6, 4]);
    }

    #[test]
    fn filling_goes_ring_by_ring_and_stays_within_the_mask() {
        // 5×1: a value at each end, three NaN between: the ends' neighbours first.
        let n = f32::NAN;
        let mut data = vec![1.0, n, n, n, 3.0];
        fill_covered(&mut data, 1, 5, None);
        assert_eq!(data, vec![1.0, 1.0, 2.0, 3.0, 3.0]);
        // Only marked sources count: the unmarked 9.0 is not read.
        let mut data = vec![9.0, n, 2.0];
        fill_covered(&mut data, 1, 3, Some(&[false, true, true]));
        assert_eq!(data, vec![9.0, 2.0, 2.0]);
    }
}
