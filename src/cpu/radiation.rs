//! `output = radiation` on the cpu (SPEC §11, docs/gis.md): r.sun's clear-sky beam,
//! diffuse and reflected, and the sun hours, averaged over each lumel's patch.
//!
//! Two ways to say which samples a point sees:
//! - [`Method::Exact`] (`reference`): a shadow ray per point and sample, through the
//!   max-mip and the meshes' BVH; its cost grows with the period's samples.
//! - [`Method::Horizons`] (every other quality): a point's horizon does not change
//!   with the date, so it is walked once, in n sectors (terrain exactly, meshes by
//!   bisection in elevation), and every sample of the period is looked up against it.
//!   The samples are binned by azimuth (4 bins a sector, the horizon interpolated to each
//!   bin's centre) and sorted by altitude within a bin, with suffix sums of what a
//!   sunlit sample adds, so a point's whole period costs one binary search a bin: a year
//!   costs about what a day does. The beam's dependence on the point's height (the air
//!   mass) is tabulated at heights 250 m apart or less and interpolated linearly.
//!
//! The diffuse of either is r.sun's for the open sky times A(p)/A_open(N), the share of
//! the sky the point sees (A from the same horizons; §4's A_open = (1 + N.y)/2).

use super::horizon::{horizon, sector};
use super::sky::HorizonSky;
use super::{lift, CpuScene};
use crate::geometry::terrain::PatchFacets;
use crate::lightmap::bands::Bands;
use crate::progress::Progress;
use crate::radiation::model::{self, Slope};
use crate::radiation::period::Sample;
use glam::Vec3;
use rayon::prelude::*;
use std::f64::consts::{FRAC_PI_2, TAU};

/// The bands, in the order SPEC §11 gives.
pub const BANDS: &[&str] = crate::lightmap::bands::RADIATION;

/// r.sun's Muneer `N` for a shadowed surface.
const N_SHADOWED: f64 = 0.252271;

/// Azimuth bins a horizon sector.
const BINS_PER_SECTOR: usize = 4;

/// The widest spacing of the heights the beam is tabulated at, metres.
const LEVEL_SPACING: f64 = 250.0;

/// The most heights the beam is tabulated at: past (33 − 1) × 250 m of relief the
/// spacing widens (and the table stays bounded whatever a heightmap's scale).
const MAX_LEVELS: usize = 33;

/// The heights tabulated for relief spanning `span` metres.
fn levels(span: f64) -> usize {
    ((span / LEVEL_SPACING).ceil() as usize + 1).clamp(2, MAX_LEVELS)
}

/// The bytes the horizons' table holds for `samples` samples in `sectors` sectors over
/// relief spanning `span` metres (the memory check counts them before the bake).
pub fn table_bytes(samples: usize, sectors: usize, span: f64) -> u64 {
    let entries = (samples + sectors * BINS_PER_SECTOR) * levels(span);
    (entries * std::mem::size_of::<Share>() + samples * 8) as u64
}

/// Bisection steps of a mesh's horizon in one sector (90°/2⁹ ≈ 0.18°).
const MESH_STEPS: usize = 9;

/// How a point's visible samples are found.
#[derive(Debug, Clone)]
pub enum Method {
    /// A shadow ray a point and sample; the sky's share by this horizon sky.
    Exact(HorizonSky),
    /// Horizons in this many sectors, every sample looked up against them.
    Horizons(usize),
}

/// What a radiation bake needs besides the scene and its samples.
#[derive(Debug, Clone)]
pub struct Params {
    /// Lightmap width W in lumels.
    pub width: u32,
    /// Lightmap height H in lumels.
    pub height: u32,
    /// Only these rows are baked; the others stay 0.
    pub rows: std::ops::Range<u32>,
    /// N: N×N points a lumel, at the centres of an N×N grid.
    pub points: u32,
    /// How visibility is found.
    pub method: Method,
    /// The metres above sea level of height 0.
    pub elevation: f64,
    /// The ground's albedo (reflected radiation).
    pub albedo: f64,
}

/// What the bake counted.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Counts {
    /// Shadow rays (exact) or mesh rays (horizons).
    pub rays: u64,
    /// Horizon walks.
    pub walks: u64,
}

/// One sunlit sample's share, linear in what a point brings (N, r_sky, F_g): the beam
/// vector w·G0·kb·s, hours w, the diffuse's F_g, r_sky and vector terms, and the
/// reflected's horizontal beam w·G0·kb·sin h0.
type Share = [f64; 10];

fn share(s: &Sample, z: f64) -> Share {
    let kb = s.kb(z);
    let w = s.hours;
    let b = w * s.sky.g0 * kb;
    let n = 0.00263 - kb * (0.712 + 0.6883 * kb);
    let d = w * s.sky.dh;
    let x = if s.sky.h0 >= 0.1 {
        s.toward.as_dvec3() / s.sky.sin_h0
    } else {
        s.horizontal / (0.1 - 0.008 * s.sky.h0)
    };
    let t = s.toward.as_dvec3();
    [
        b * t.x,
        b * t.y,
        b * t.z,
        w,
        d * (n * (1.0 - kb) - N_SHADOWED),
        -d * kb,
        d * kb * x.x,
        d * kb * x.y,
        d * kb * x.z,
        b * s.sky.sin_h0,
    ]
}

/// The period's samples binned by azimuth and sorted by altitude, with suffix sums of
/// their shares at each tabulated height.
struct SunTable {
    bins: Vec<Bin>,
    /// The lowest tabulated height and the spacing, metres; the count.
    z0: f64,
    dz: f64,
    levels: usize,
}

struct Bin {
    /// The mean azimuth φ (radians from +x toward +z) of its samples, else its centre.
    azimuth: f64,
    /// The samples' altitudes, ascending.
    alts: Vec<f64>,
    /// Level ℓ's suffix sums at ℓ·(len + 1): entry i sums samples i.. .
    suffix: Vec<Share>,
}

impl SunTable {
    fn new(samples: &[Sample], bins: usize, z_range: (f64, f64)) -> Self {
        let span = (z_range.1 - z_range.0).max(0.0);
        let levels = levels(span);
        let dz = (span / (levels - 1) as f64).max(1e-9);
        let mut members: Vec<Vec<&Sample>> = vec![Vec::new(); bins];
        for s in samples {
            members[((s.phi() / TAU * bins as f64) as usize).min(bins - 1)].push(s);
        }
        let count = bins;
        let bins = members
            .into_iter()
            .enumerate()
            .map(|(b, mut m)| {
                m.sort_by(|a, b| a.sky.h0.total_cmp(&b.sky.h0));
                let mut suffix = vec![[0.0; 10]; levels * (m.len() + 1)];
                for l in 0..levels {
                    let z = z_range.0 + l as f64 * dz;
                    let row = &mut suffix[l * (m.len() + 1)..][..m.len() + 1];
                    for i in (0..m.len()).rev() {
                        let s = share(m[i], z);
                        row[i] = std::array::from_fn(|c| row[i + 1][c] + s[c]);
                    }
                }
                // The mean about the bin's centre, so a bin across 0 stays whole.
                let centre = (b as f64 + 0.5) * TAU / count as f64;
                let off = |s: &Sample| (s.phi() - centre + TAU / 2.0).rem_euclid(TAU) - TAU / 2.0;
                let w: f64 = m.iter().map(|s| s.hours).sum();
                let azimuth = match w > 0.0 {
                    true => centre + m.iter().map(|s| s.hours * off(s)).sum::<f64>() / w,
                    false => centre,
                };
                Bin {
                    azimuth,
                    alts: m.iter().map(|s| s.sky.h0).collect(),
                    suffix,
                }
            })
            .collect();
        SunTable {
            bins,
            z0: z_range.0,
            dz,
            levels,
        }
    }

    /// Each bin's azimuth and its (cos, sin).
    fn azimuths(&self) -> Vec<(f64, f32, f32)> {
        self.bins
            .iter()
            .map(|b| (b.azimuth, b.azimuth.cos() as f32, b.azimuth.sin() as f32))
            .collect()
    }

    /// Σ of the shares of bin `b`'s samples above altitude `floor`, at height `z`.
    #[inline]
    fn above(&self, b: usize, floor: f64, z: f64, acc: &mut Share) {
        let bin = &self.bins[b];
        let i = bin.alts.partition_point(|&h| h <= floor);
        if i == bin.alts.len() {
            return;
        }
        let x = ((z - self.z0) / self.dz).clamp(0.0, (self.levels - 1) as f64);
        let l = (x as usize).min(self.levels - 2);
        let t = x - l as f64;
        let len = bin.alts.len() + 1;
        let (lo, hi) = (&bin.suffix[l * len + i], &bin.suffix[(l + 1) * len + i]);
        for c in 0..10 {
            acc[c] += lo[c] + t * (hi[c] - lo[c]);
        }
    }
}

/// The highest elevation (radians) at which the meshes hide azimuth (c, s) from
/// `origin`, above `from`: bisection, taking what the meshes hide in one azimuth to
/// reach down to `from` (buildings and solid trees standing on the ground; an overhang
/// open below is taken as closed).
fn mesh_horizon(
    scene: &CpuScene,
    origin: Vec3,
    (c, s): (f32, f32),
    from: f64,
    rays: &mut u64,
) -> f64 {
    let dir = |e: f64| {
        let (se, ce) = e.sin_cos();
        Vec3::new((ce * c as f64) as f32, se as f32, (ce * s as f64) as f32)
    };
    let start = from + 1e-4;
    *rays += 1;
    if !scene.meshes.occluded(origin, dir(start)) {
        return from;
    }
    let (mut lo, mut hi) = (start, FRAC_PI_2);
    for _ in 0..MESH_STEPS {
        let mid = 0.5 * (lo + hi);
        *rays += 1;
        if scene.meshes.occluded(origin, dir(mid)) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    hi
}

/// What a bake prepares once: the sectors' directions and, for horizons, the table.
struct Prepared<'a> {
    samples: &'a [Sample],
    sectors: Vec<(f32, f32)>,
    /// Each azimuth bin's φ (its samples' mean azimuth) and (cos φ, sin φ).
    bins: Vec<(f64, f32, f32)>,
    table: Option<SunTable>,
    /// Σ w·D_hc over every sample: the diffuse every point gets in shadow.
    dh_total: f64,
}

/// What a point sees of the sky and the sun.
enum Sight<'a> {
    /// Everything above its tangent plane (the open value the control variate uses).
    Open,
    /// Each azimuth bin's horizon (radians) and A(p).
    Horizons(&'a [f64], f64),
    /// A shadow ray a sample from `origin`, and A(p).
    Rays(&'a CpuScene, Vec3, f64),
}

/// The [beam, diffuse, reflected, hours] (Wh/m², hours) of a point of normal `n` at
/// `z` metres that sees `sight`: by the table (horizons) or sample by sample (rays).
fn evaluate(
    prep: &Prepared,
    p: &Params,
    n: Vec3,
    z: f64,
    sight: Sight,
    rays: &mut u64,
) -> [f64; 4] {
    let a_open = (1.0 + n.y as f64) / 2.0;
    let a = match sight {
        Sight::Horizons(_, a) | Sight::Rays(_, _, a) => a,
        Sight::Open => a_open,
    };
    let mut e = match &prep.table {
        Some(table) => by_table(prep, table, p, n, z, &sight),
        None => by_samples(prep, p, n, z, &sight, rays),
    };
    e[1] *= (a / a_open).min(1.0);
    e
}

/// [`evaluate`] from the table: each bin's samples above max(its horizon, the tangent
/// plane), their shares summed and dotted with what the point brings.
fn by_table(
    prep: &Prepared,
    table: &SunTable,
    p: &Params,
    n: Vec3,
    z: f64,
    sight: &Sight,
) -> [f64; 4] {
    let mut acc: Share = [0.0; 10];
    for (b, &(_, c, s)) in prep.bins.iter().enumerate() {
        let gamma = match sight {
            Sight::Horizons(g, _) => g[b],
            _ => 0.0,
        };
        let along = (n.x * c + n.z * s) as f64;
        let tangent = if along < 0.0 {
            (-along).atan2(n.y as f64)
        } else {
            0.0
        };
        table.above(b, gamma.max(tangent).max(0.0), z, &mut acc);
    }
    let slope = Slope::of(n);
    let nd = n.as_dvec3();
    let beam = (nd.x * acc[0] + nd.y * acc[1] + nd.z * acc[2]).max(0.0);
    let (diffuse, reflected) = if slope.plane {
        (prep.dh_total, 0.0)
    } else {
        let d = prep.dh_total * (slope.r_sky + slope.fg * N_SHADOWED)
            + slope.fg * acc[4]
            + slope.r_sky * acc[5]
            + nd.x * acc[6]
            + nd.y * acc[7]
            + nd.z * acc[8];
        let r = p.albedo * (prep.dh_total + acc[9]) * (1.0 - slope.cos) / 2.0;
        (d.max(0.0), r)
    };
    [beam, diffuse, reflected, acc[3]]
}

/// [`evaluate`] sample by sample, r.sun's `brad`/`drad` for each (a shadow ray each when
/// `sight` is rays).
fn by_samples(
    prep: &Prepared,
    p: &Params,
    n: Vec3,
    z: f64,
    sight: &Sight,
    rays: &mut u64,
) -> [f64; 4] {
    let slope = Slope::of(n);
    let mut acc = [0.0; 4];
    for s in prep.samples {
        let cos = n.dot(s.toward) as f64;
        let lit = cos > 0.0
            && match sight {
                Sight::Rays(scene, origin, _) => {
                    *rays += 1;
                    !scene.occluded(*origin, s.toward)
                }
                _ => true,
            };
        let along = n.as_dvec3().dot(s.horizontal);
        let r = model::irradiance(&s.sky, &slope, lit, cos, s.kb(z), along, p.albedo);
        acc[0] += s.hours * r.beam;
        acc[1] += s.hours * r.diffuse;
        acc[2] += s.hours * r.reflected;
        acc[3] += if lit { s.hours } else { 0.0 };
    }
    acc
}

/// The point's value as seen (horizons or rays) minus its open value: what the
/// obstructions take, which the points of a lumel sample; the open value itself is
/// integrated exactly over the patch's facets.
#[allow(clippy::too_many_arguments)]
fn obstructed(
    scene: &CpuScene,
    prep: &Prepared,
    p: &Params,
    origin: Vec3,
    n: Vec3,
    z: f64,
    rotation: usize,
    counts: &mut Counts,
) -> [f64; 4] {
    let seen = match &p.method {
        Method::Exact(sky) => {
            let a = sky.at(scene, origin, n, rotation, &mut counts.rays)[0] as f64;
            evaluate(
                prep,
                p,
                n,
                z,
                Sight::Rays(scene, origin, a),
                &mut counts.rays,
            )
        }
        Method::Horizons(_) => {
            let k = prep.sectors.len();
            let meshes = scene.meshes.triangle_count() > 0;
            let mut terrain = vec![0.0f64; k];
            let mut a = 0.0;
            for (g, &(c, s)) in terrain.iter_mut().zip(&prep.sectors) {
                counts.walks += 1;
                *g = horizon(&scene.terrain, &scene.mip, origin, c, s) as f64;
                let mut all = *g;
                if meshes {
                    all = all.max(mesh_horizon(scene, origin, (c, s), all, &mut counts.rays));
                }
                a += sector(n, c, s, all as f32, k);
            }
            // Each bin's horizon where its samples lie (their mean azimuth: a day's
            // samples each have a bin of their own): the terrain's interpolated
            // between the sectors, raised to the meshes' found there (they change
            // faster with the azimuth than a terrain does).
            let mut gammas = vec![0.0f64; prep.bins.len()];
            for (g, &(phi, c, s)) in gammas.iter_mut().zip(&prep.bins) {
                let x = phi / TAU * k as f64 - 0.5;
                let j = x.floor();
                let t = x - j;
                let j0 = (j as i64).rem_euclid(k as i64) as usize;
                *g = (1.0 - t) * terrain[j0] + t * terrain[(j0 + 1) % k];
                if meshes {
                    *g = g.max(mesh_horizon(scene, origin, (c, s), *g, &mut counts.rays));
                }
            }
            evaluate(prep, p, n, z, Sight::Horizons(&gammas, a), &mut counts.rays)
        }
    };
    let open = evaluate(prep, p, n, z, Sight::Open, &mut counts.rays);
    std::array::from_fn(|c| seen[c] - open[c])
}

/// Bakes the five bands over the lumels of `p.rows`.
pub fn bake(
    scene: &CpuScene,
    samples: &[Sample],
    p: &Params,
    progress: &dyn Progress,
) -> (Bands, Counts) {
    let t = &scene.terrain;
    let (lo, hi) = t.height_range();
    let z_range = (p.elevation + lo as f64, p.elevation + hi as f64);
    let (sectors, table) = match &p.method {
        Method::Exact(_) => (Vec::new(), None),
        Method::Horizons(k) => {
            let k = (*k).max(4);
            let dirs = (0..k)
                .map(|j| {
                    let a = (j as f64 + 0.5) * TAU / k as f64;
                    (a.cos() as f32, a.sin() as f32)
                })
                .collect();
            (
                dirs,
                Some(SunTable::new(samples, k * BINS_PER_SECTOR, z_range)),
            )
        }
    };
    let bins = table.as_ref().map_or_else(Vec::new, |t| t.azimuths());
    let prep = Prepared {
        samples,
        sectors,
        bins,
        table,
        dh_total: samples.iter().map(|s| s.hours * s.sky.dh).sum(),
    };
    let (w, h) = (p.width as usize, p.height as usize);
    let n = p.points.max(1);
    let eps = lift(t);
    let (su, sv) = (t.sx / w as f32, t.sz / h as f32);
    progress.set_total(h as u64);
    let facets = PatchFacets::new(t, p.width, p.height);
    let mut out = Bands::zeros(p.width, p.height, BANDS);
    let counts: Vec<Counts> = out
        .data
        .par_chunks_mut(w * BANDS.len())
        .enumerate()
        .map(|(v, row)| {
            let mut counts = Counts::default();
            if p.rows.contains(&(v as u32)) {
                for (u, lumel) in row.chunks_mut(BANDS.len()).enumerate() {
                    let mut acc = [0.0f64; 4];
                    let (mut weight, mut height) = (0.0, 0.0);
                    for b in 0..n {
                        for a in 0..n {
                            let x = (u as f32 + (a as f32 + 0.5) / n as f32) * su;
                            let z = (v as f32 + (b as f32 + 0.5) / n as f32) * sv;
                            let r = HorizonSky::rotation(
                                u as u64 * n as u64 + a as u64,
                                v as u64 * n as u64 + b as u64,
                            );
                            t.for_each_piece(x, z, |sp, share| {
                                let origin = sp.position + sp.normal * eps;
                                let metres = p.elevation + sp.position.y as f64;
                                let e = obstructed(
                                    scene,
                                    &prep,
                                    p,
                                    origin,
                                    sp.normal,
                                    metres,
                                    r,
                                    &mut counts,
                                );
                                // The sample stands for a surface area ∝ share / N.y.
                                let wgt = share as f64 / sp.normal.y as f64;
                                for c in 0..4 {
                                    acc[c] += wgt * e[c];
                                }
                                weight += wgt;
                                height += wgt * metres;
                            });
                        }
                    }
                    let weight = weight.max(1e-30);
                    let (z_mean, k) = (height / weight, v * w + u);
                    let range = facets.offsets[k] as usize..facets.offsets[k + 1] as usize;
                    let mut m = acc.map(|x| x / weight);
                    for (nrm, share) in facets.normals[range.clone()]
                        .iter()
                        .zip(&facets.shares[range])
                    {
                        let open = evaluate(&prep, p, *nrm, z_mean, Sight::Open, &mut counts.rays);
                        for c in 0..4 {
                            m[c] += *share as f64 * open[c];
                        }
                    }
                    let m = m.map(|x| x.max(0.0));
                    lumel.copy_from_slice(&[
                        (m[0] + m[1] + m[2]) as f32,
                        m[0] as f32,
                        m[1] as f32,
                        m[2] as f32,
                        m[3] as f32,
                    ]);
                }
            }
            progress.inc(1);
            counts
        })
        .collect();
    let total = counts.iter().fold(Counts::default(), |a, c| Counts {
        rays: a.rays + c.rays,
        walks: a.walks + c.walks,
    });
    (out, total)
}
