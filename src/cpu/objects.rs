//! Object lightmaps by ray tracing (docs/objects.md): each atlas texel's E averaged
//! over the mesh surface its UVs map into it, from stratified points of an n×n grid
//! over the texel (each standing for the world area its triangle gives a texel's
//! n⁻² part), the sky at a coarser m×m grid (it varies slowly across most texels),
//! every light as at a terrain sample: the same sky estimator, suns, lamps. A texel
//! whose samples disagree (a shadow edge; the sky inside a tree's crown) is sampled
//! again at a finer grid.

use super::lamps::lamp_light;
use super::sky::{HorizonSky, Measure, Sky};
use super::{add_scaled, hash_angle, lift, CpuScene};
use crate::geometry::objects::ground::{buried, exposed};
use crate::geometry::objects::{texels, texels::Piece, AtlasTriangle, ObjectAtlas};
use crate::geometry::terrain::Terrain;
use crate::progress::Progress;
use crate::scene::lighting::{sky_directions, Light, LightSet};
use glam::{Vec2, Vec3};
use rayon::prelude::*;

/// Samples per texel side: `direct` for suns and lamps, `fine` where those differ
/// within the texel (a shadow edge crosses it), `sky` for the sky.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TexelGrid {
    /// n: sun and lamp samples per side.
    pub direct: u32,
    /// The grid a texel whose n×n direct samples differ is traced again with.
    pub fine: u32,
    /// m: sky samples per side.
    pub sky: u32,
    /// The sky grid a texel whose m×m sky samples differ is sampled again with.
    pub sky_fine: u32,
}

impl TexelGrid {
    /// Twice the samples per texel side in every grid (the convergence check of
    /// `reference`, docs/quality.md).
    pub fn doubled(self) -> TexelGrid {
        TexelGrid {
            direct: self.direct * 2,
            fine: self.fine * 2,
            sky: self.sky * 2,
            sky_fine: self.sky_fine * 2,
        }
    }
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
    let light = TexelLight::new(scene, lights, sky, grid, seed);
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
                let exposed = light.exposed(&atlas.triangles, pieces, corner);
                if exposed == 0.0 {
                    continue;
                }
                let mut e = [0.0f32; 3];
                // A texel whose samples disagree (a shadow edge, a lamp's terminator; for
                // the sky a tree's crown, where every point sees another patch of sky
                // between the branches) is sampled again at the fine grid.
                let sky_part = light.refined(
                    &atlas.triangles,
                    pieces,
                    corner,
                    [grid.sky, grid.sky_fine],
                    |p, n, k, fine| light.sky(p, n, t, k, fine, &mut rays),
                );
                // The direct grids put about n² points on a partly covered texel's
                // surface (one ray a light each; the sky's grids, many rays a point,
                // stay as they are).
                let cover = texels::cover(&atlas.triangles, pieces);
                let direct = light.refined(
                    &atlas.triangles,
                    pieces,
                    corner,
                    [grid.direct, grid.fine].map(|n| partial_grid(n, cover)),
                    |p, n, _, _| light.direct(p, n, &mut rays),
                );
                for c in 0..3 {
                    e[c] = (sky_part[c] + direct[c]) * exposed;
                }
                *out = e;
            }
            progress.inc(1);
            rays
        })
        .sum();
    (data, rays)
}

/// The fewest sectors and mesh directions a fine sky sample walks and traces.
const FINE_SECTORS: u32 = 4;
const FINE_MESH_DIRECTIONS: u32 = 8;

/// A texel's direct samples differing by more than this share of the largest are
/// refined: where the sun's N·s alone varies across a curved texel (a rock) they
/// differ by a few percent, where a shadow edge crosses it by all of it.
const REFINE: f32 = 0.1;

/// What lights a point: the scene's lights gathered, the sky prepared.
struct TexelLight<'s> {
    scene: &'s CpuScene,
    set: LightSet,
    sky: Sky,
    fixed: Vec<Vec3>,
    fixed_weight: f32,
    /// Under an image sky, the fixed set drawn by importance with its weights (used
    /// instead of `fixed`).
    fixed_colors: Option<Vec<(Vec3, [f32; 3])>>,
    horizon: Option<HorizonSky>,
    /// The horizon estimator of the fine sky grid: the sectors and mesh directions
    /// shared out over its (fine/coarse)² times more points.
    horizon_fine: Option<HorizonSky>,
    seed: Option<u64>,
    eps: f32,
}

impl<'s> TexelLight<'s> {
    fn new(
        scene: &'s CpuScene,
        lights: &[Light],
        sky: Sky,
        grid: TexelGrid,
        seed: Option<u64>,
    ) -> Self {
        let set = LightSet::new(lights);
        let image = set.image.clone();
        let (fixed, horizon, horizon_fine) = match sky {
            Sky::Fixed(k) => (sky_directions(k), None, None),
            Sky::Horizon {
                sectors,
                mesh_directions,
                refine,
            } => {
                let share = |n: u32, least: u32| {
                    let points = (grid.sky_fine.max(1) as f64 / grid.sky.max(1) as f64).powi(2);
                    ((n as f64 / points).ceil() as u32).max(least).min(n)
                };
                (
                    Vec::new(),
                    Some(
                        HorizonSky::new(sectors, mesh_directions, refine, Measure::Cosine)
                            .under(image.as_ref()),
                    ),
                    Some(
                        HorizonSky::new(
                            share(sectors, FINE_SECTORS),
                            share(mesh_directions, FINE_MESH_DIRECTIONS),
                            refine,
                            Measure::Cosine,
                        )
                        .under(image.as_ref()),
                    ),
                )
            }
        };
        let k = fixed.len() as u32;
        TexelLight {
            scene,
            fixed_colors: image.as_ref().map(|i| i.directions(k)),
            set,
            fixed_weight: Measure::Cosine.weight(k),
            fixed,
            sky,
            horizon,
            horizon_fine,
            seed,
            eps: lift(&scene.terrain),
        }
    }

    fn texel_average(
        &self,
        tris: &[AtlasTriangle],
        pieces: &[Piece],
        corner: Vec2,
        n: u32,
        f: impl FnMut(Vec3, Vec3, u64) -> [f32; 3],
    ) -> [f32; 3] {
        texel_average(&self.scene.terrain, tris, pieces, corner, n, f)
    }

    /// The texel's mean of `f(point, normal, sample, fine)` from the `grids[0]` grid,
    /// again from the finer `grids[1]` where those samples differ by more than
    /// [`REFINE`] of the largest.
    fn refined(
        &self,
        tris: &[AtlasTriangle],
        pieces: &[Piece],
        corner: Vec2,
        grids: [u32; 2],
        mut f: impl FnMut(Vec3, Vec3, u64, bool) -> [f32; 3],
    ) -> [f32; 3] {
        let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
        let coarse = self.texel_average(tris, pieces, corner, grids[0], |p, n, k| {
            let e = f(p, n, k, false);
            let sum = e[0] + e[1] + e[2];
            (lo, hi) = (lo.min(sum), hi.max(sum));
            e
        });
        if hi - lo > REFINE * hi.max(1e-6) && grids[1] > grids[0] {
            self.texel_average(tris, pieces, corner, grids[1], |p, n, k| f(p, n, k, true))
        } else {
            coarse
        }
    }

    fn exposed(&self, tris: &[AtlasTriangle], pieces: &[Piece], corner: Vec2) -> f32 {
        exposed(&self.scene.terrain, tris, pieces, corner)
    }

    /// The ambient term at `p` (normal `n`), sample `k` of texel `t`; `fine`: a sample
    /// of the fine sky grid.
    fn sky(&self, p: Vec3, n: Vec3, t: usize, k: u64, fine: bool, rays: &mut u64) -> [f32; 3] {
        let Some(ambient) = self.set.ambient else {
            return [0.0; 3];
        };
        let origin = p + n * self.eps;
        let a = match (&self.horizon, &self.horizon_fine, self.sky) {
            (_, Some(hs), _) if fine => hs.at_turned(
                self.scene,
                origin,
                n,
                HorizonSky::rotation(t as u64, k),
                hash_angle(0x5c1e_5f1e, t as u64, k),
                rays,
            ),
            (Some(hs), _, _) => hs.at(
                self.scene,
                origin,
                n,
                HorizonSky::rotation(t as u64, k),
                rays,
            ),
            (None, _, Sky::Fixed(0)) => self.set.image.as_ref().map_or([1.0; 3], |i| i.open_flat),
            (None, _, _) => self.fixed_sky(origin, n, t, rays),
        };
        [0, 1, 2].map(|c| ambient[c] * a[c])
    }

    /// The fixed set's sky at `origin` (normal `n`) of texel `t`, turned by the seed.
    fn fixed_sky(&self, origin: Vec3, n: Vec3, t: usize, rays: &mut u64) -> [f32; 3] {
        let turn = self.seed.map(|s| hash_angle(s, t as u64, u64::MAX));
        let turned = |d: Vec3| match turn {
            Some(angle) => {
                let (s, c) = angle.sin_cos();
                Vec3::new(d.x * c - d.z * s, d.y, d.x * s + d.z * c)
            }
            None => d,
        };
        let mut seen = |d: Vec3| {
            let c = n.dot(d);
            if c > 0.0 {
                *rays += 1;
                if !self.scene.occluded(origin, d) {
                    return c;
                }
            }
            0.0
        };
        match &self.fixed_colors {
            Some(set) => {
                let mut e = [0.0f32; 3];
                for (d, w) in set {
                    add_scaled(&mut e, *w, seen(turned(*d)));
                }
                e
            }
            None => {
                let mut sum = 0.0f32;
                for d in &self.fixed {
                    sum += seen(turned(*d));
                }
                [sum * self.fixed_weight; 3]
            }
        }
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

/// The area-weighted mean of `f(point, normal, sample index)` over the exposed part
/// of the texel at `corner` (see [`exposed`]), from an `n`×`n` grid. Each piece (a
/// triangle's part of the texel) weighs its exact area, times the share of its grid
/// points above the ground, and holds the mean of its points; a piece no grid point
/// falls in is sampled at its centroid, so that no sliver of surface is lost. (Weighing
/// each point by its triangle's area per grid cell instead weighed a texel's facets by
/// how many points each caught: the forest's trees at 256², the sun alone at n = 12,
/// were 0.00033 / 0.00091 from the doubled bake (mean / p99), 0.00031 / 0.00046 per
/// piece; see [`partial_grid`] for the mean.)
pub(crate) fn texel_average(
    terrain: &Terrain,
    tris: &[AtlasTriangle],
    pieces: &[Piece],
    corner: Vec2,
    n: u32,
    mut f: impl FnMut(Vec3, Vec3, u64) -> [f32; 3],
) -> [f32; 3] {
    let n = n.max(1);
    // Per piece: the sum of its points above the ground, how many, and how many in all.
    let mut per = vec![([0.0f64; 3], 0u32, 0u32); pieces.len()];
    for b in 0..n {
        for a in 0..n {
            let p = corner + Vec2::new((a as f32 + 0.5) / n as f32, (b as f32 + 0.5) / n as f32);
            let Some(k) = pieces
                .iter()
                .position(|pc| tris[pc.triangle as usize].contains(p))
            else {
                continue;
            };
            let tri = &tris[pieces[k].triangle as usize];
            let p = tri.world_at(p);
            let (sum, up, all) = &mut per[k];
            *all += 1;
            if !buried(terrain, p) {
                *up += 1;
                add_to(sum, f(p, tri.normal, (b * n + a) as u64));
            }
        }
    }
    let (mut acc, mut weight) = ([0.0f64; 3], 0.0f64);
    for (k, (pc, (sum, up, all))) in pieces.iter().zip(per).enumerate() {
        let (mean, w) = if all > 0 {
            (sum.map(|s| s / up.max(1) as f64), up as f64 / all as f64)
        } else {
            let tri = &tris[pc.triangle as usize];
            let at = tri.world_at(pc.centroid);
            if buried(terrain, at) {
                continue;
            }
            let e = f(at, tri.normal, (n * n) as u64 + k as u64);
            (e.map(|c| c as f64), 1.0)
        };
        let w = w * pc.area as f64;
        weight += w;
        for (a, m) in acc.iter_mut().zip(mean) {
            *a += m * w;
        }
    }
    if weight > 0.0 {
        acc.map(|a| (a / weight) as f32)
    } else {
        [0.0; 3]
    }
}

/// The grid side that puts about `n`² points on the part `cover` of a texel that its
/// triangles cover, up to 4n (a sliver of 1/16 or less). With n points a side over
/// the square alone, a chart edge's texel got the few points that fell on its sliver,
/// or only its centroid: on the forest's trees at 256² the sun alone was 0.00033 from
/// the doubled bake's mean, most of it a dozen slivers lit at their centroid and shadowed
/// at the doubled grid's one point; 0.00002 with this grid (the ignored
/// `objects::texel_reference_grids_against_the_doubled_bake`, tests/objects.rs).
fn partial_grid(n: u32, cover: f32) -> u32 {
    let scale = (1.0 / cover.clamp(1.0 / 16.0, 1.0)).sqrt();
    (n as f32 * scale).ceil() as u32
}

fn add_to(sum: &mut [f64; 3], e: [f32; 3]) {
    for (s, e) in sum.iter_mut().zip(e) {
        *s += e as f64;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::objects::texels::TexelPieces;

    /// A triangle over atlas texel (0, 0) standing for `density` world units² a texel²,
    /// facing `normal`, its world corners far above the test terrain.
    fn tri(uv: [Vec2; 3], density: f32, normal: Vec3) -> AtlasTriangle {
        AtlasTriangle {
            world: uv.map(|p| Vec3::new(p.x, 5.0, p.y)),
            uv,
            normal,
            density,
            source: 0,
        }
    }

    /// The mean of `f(normal)` over texel (0, 0) at an n×n grid, and how many points
    /// it took.
    fn average(tris: &[AtlasTriangle], n: u32, f: impl Fn(Vec3) -> f32) -> (f32, u32) {
        let ground = Terrain::from_heights(2, 2, 1.0, vec![0.0; 4]);
        let pieces = TexelPieces::new(tris, [1, 1]);
        let mut points = 0;
        let e = texel_average(&ground, tris, pieces.of(0), Vec2::ZERO, n, |_, nrm, _| {
            points += 1;
            [f(nrm); 3]
        });
        (e[0], points)
    }

    #[test]
    fn each_piece_weighs_its_own_area_whatever_points_it_caught() {
        // The texel cut along its diagonal: at n = 3 the three diagonal points belong to
        // the first triangle, which so catches 6 of the 9; its world area is a quarter.
        let (a, b) = (Vec2::ZERO, Vec2::ONE);
        let tris = [
            tri([a, Vec2::X, b], 1.0, Vec3::Y),
            tri([a, b, Vec2::Y], 3.0, Vec3::X),
        ];
        for n in [3, 4, 7] {
            let (mean, _) = average(&tris, n, |nrm| nrm.y);
            assert!((mean - 0.25).abs() < 1e-6, "n = {n}: {mean}, not 0.25");
        }
    }

    #[test]
    fn a_partly_covered_texel_gets_about_n_squared_direct_points() {
        let n = 8;
        for (corner, cover) in [(1.0, 0.5), (0.5, 0.125), (0.3, 0.045)] {
            let t = [tri(
                [Vec2::ZERO, Vec2::new(corner, 0.0), Vec2::new(0.0, corner)],
                1.0,
                Vec3::Y,
            )];
            let pieces = TexelPieces::new(&t, [1, 1]);
            let c = texels::cover(&t, pieces.of(0));
            assert!((c - cover).abs() < 1e-4, "cover {c}, not {cover}");
            // n² points on it, or 16 × cover × n² below a cover of 1/16; the plain grid
            // about cover × n² (the control).
            let want = (n * n) as f32 * (16.0 * c).min(1.0);
            let (_, plain) = average(&t, n, |_| 1.0);
            let (_, partial) = average(&t, partial_grid(n, c), |_| 1.0);
            assert!((plain as f32) < 0.7 * want, "cover {c}: plain {plain}");
            assert!(
                (0.75 * want..=1.35 * want).contains(&(partial as f32)),
                "cover {c}: {partial} points, about {want} wanted (plain {plain})"
            );
        }
    }
}
