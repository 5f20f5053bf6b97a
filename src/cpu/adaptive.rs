//! Adaptive sampling: rays where a lumel's visibility changes, none where it does not.
//!
//! Plain N×N sampling (docs/lumels.md) spends nearly all its rays on lumels that are wholly lit
//! or wholly in shadow for a direction, where one ray would tell as much. Here each lumel
//! is cut into C×C coarse cells and each coarse cell into F×F fine strata, so the fine
//! strata are exactly those of plain sampling with N = C·F. For every light direction the
//! corners of the coarse cells (a lattice shared by neighbouring cells and lumels) are
//! traced first; a coarse cell whose corners agree takes their visibility for all its fine
//! strata without tracing them, and only a cell whose corners disagree traces its strata.
//! The cosine factor and the area weights are still evaluated at every fine stratum, so a
//! lumel the corners see as wholly lit gets the exact plain-N×N value.
//!
//! Lamps share the lattice: a lattice point's segment to the lamp stands for its
//! neighbours as a sun ray does, and a lit cell takes the unshadowed lamp term (which
//! changes from stratum to stratum, unlike a sun's cosine) at each of its strata.
//!
//! What it can miss is a shadow (or a lit gap) that slips between four corners, that is
//! narrower than a coarse cell; the quality levels choose C for that (see
//! [`crate::bake::quality`]).

use super::cover::{CoverMap, Exposure};
use super::lamps::{lamp_light, lamp_unshadowed};
use super::sky::{HorizonSky, Measure, Sky};
use super::{lift, CpuBake, CpuParams, CpuScene};
use crate::geometry::terrain::Terrain;
use crate::lightmap::Lightmap;
use crate::progress::Progress;
use crate::scene::lighting::{fixed_sky, Lamp, Light, LightSet};
use glam::Vec3;
use rayon::prelude::*;

/// One class of light directions' grid: C×C coarse cells a lumel, F×F strata a cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Grid {
    /// C: coarse cells along a lumel's side, whose corners are always traced.
    pub coarse: u32,
    /// F: fine strata along a coarse cell's side, traced where its corners disagree.
    pub fine: u32,
}

impl Grid {
    /// N = C·F: the plain sampling whose strata these are.
    pub fn samples_per_side(self) -> u32 {
        self.coarse * self.fine
    }
}

/// The grids for suns and for the sky directions. A sun weighs as much as the whole sky
/// set together, so it gets the finer grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Adaptive {
    /// Suns.
    pub sun: Grid,
    /// Sky directions.
    pub sky: Grid,
    /// Coarse cells are multiplied by this along x and along z: the heightmap cells a
    /// lumel spans along each axis (at least 1), so that a long thin lumel (64 cells by
    /// 1/64) is cut 64 × 1 times, not 64 × 64 (see
    /// [`crate::bake::quality::cells_per_lumel_axes`]).
    pub stretch: [u32; 2],
}

impl Adaptive {
    /// The grid for a sun that is one of T samples of its light (1 for a directional
    /// light: the sun grid). A sample weighs 1/T of a sun, and the error a grid leaves on
    /// a shadow edge goes as weight / C, so C / √T (rounded up, never below the sky's C)
    /// keeps each sample's share: a day's path in 15-minute steps gets the sky's grid.
    pub fn grid_for_sun(self, of: u32) -> Grid {
        if of <= 1 {
            return self.sun;
        }
        let c = (self.sun.coarse as f64 / (of as f64).sqrt()).ceil() as u32;
        Grid {
            coarse: c.clamp(self.sky.coarse.min(self.sun.coarse), self.sun.coarse),
            fine: self.sun.fine,
        }
    }

    /// Twice the samples per axis, and a lattice twice as fine: C doubles, F stays.
    pub fn doubled(self) -> Self {
        let d = |g: Grid| Grid {
            coarse: g.coarse * 2,
            fine: g.fine,
        };
        Adaptive {
            sun: d(self.sun),
            sky: d(self.sky),
            stretch: self.stretch,
        }
    }
}

/// A light as one lattice sees it: a direction (a sun, a sky direction), or a lamp,
/// whose direction and reach change from point to point.
#[derive(Debug, Clone, Copy)]
enum Target {
    /// A sun, or a sky direction of the fixed set, counted by its [`Measure`].
    Toward(Vec3, Measure),
    Lamp(Lamp),
    /// A sky direction of a horizon sky's mesh share: "lit" where a mesh hides it and
    /// the terrain does not (H of the ratio H/O, see `src/cpu/sky.rs`).
    MeshSky(Vec3, Measure),
    /// The same direction, "lit" where the terrain leaves it open (O of the ratio).
    OpenSky(Vec3, Measure),
}

impl Target {
    /// What a lattice point at `origin` (already lifted) with `normal` sees of it.
    fn seen(&self, scene: &CpuScene, origin: Vec3, normal: Vec3) -> Seen {
        let (dir, reach) = match self {
            Target::MeshSky(d, _) => {
                let mut rays = 0;
                return if normal.dot(*d) <= 0.0 {
                    Seen::Back
                } else if HorizonSky::mesh_hides(scene, origin, *d, &mut rays) {
                    Seen::Lit
                } else {
                    Seen::Shadow
                };
            }
            Target::OpenSky(d, _) => {
                return if normal.dot(*d) <= 0.0 {
                    Seen::Back
                } else if scene.mip.occluded(&scene.terrain, origin, *d) {
                    Seen::Shadow
                } else {
                    Seen::Lit
                };
            }
            Target::Toward(s, _) => (*s, f32::INFINITY),
            Target::Lamp(lamp) => {
                let to = lamp.position - origin;
                let d = to.length();
                if d <= 0.0 {
                    return Seen::Back;
                }
                (to / d, d)
            }
        };
        if normal.dot(dir) <= 0.0 {
            Seen::Back
        } else if scene
            .mip
            .occluded_within(&scene.terrain, origin, dir, reach)
            || scene.meshes.occluded_within(origin, dir, reach)
        {
            Seen::Shadow
        } else {
            Seen::Lit
        }
    }
}

/// Lights that share a grid, each with the colour weight of one ray toward it.
struct Class {
    targets: Vec<(Target, [f32; 3])>,
    grid: Grid,
    stretch: [u32; 2],
}

/// What [`classes`] returns: the lattices' classes, the flat ambient term (K = 0), and
/// with a horizon sky its ambient colour and directions, and with meshes the two
/// classes of the meshes' share (the hidden and the open directions, each weighing 2/K_m
/// in channel 0).
struct Classes {
    classes: Vec<Class>,
    flat: [f32; 3],
    horizon: Option<([f32; 3], HorizonSky)>,
    mesh_share: Option<(Class, Class)>,
}

/// The classes of `lights`: suns by [`Adaptive::grid_for_sun`] with the lamps on the
/// sun grid (a lamp weighs like a sun, and its shadow edges are as sharp), then the
/// sky's directions (the fixed set, or a horizon sky's mesh share when there are
/// meshes); the flat ambient term when K = 0; the horizon sky.
fn classes(
    lights: &[Light],
    sky: Sky,
    measure: Measure,
    adaptive: &Adaptive,
    meshes: bool,
) -> Classes {
    let LightSet {
        ambient,
        image,
        suns,
        lamps,
    } = LightSet::new(lights);
    let mut classes: Vec<Class> = Vec::new();
    let mut join = |grid: Grid, target: (Target, [f32; 3])| match classes
        .iter_mut()
        .find(|c| c.grid == grid)
    {
        Some(c) => c.targets.push(target),
        None => classes.push(Class {
            targets: vec![target],
            grid,
            stretch: adaptive.stretch,
        }),
    };
    for sun in suns {
        join(
            adaptive.grid_for_sun(sun.of),
            (Target::Toward(sun.toward, Measure::Cosine), sun.color),
        );
    }
    for lamp in lamps {
        join(adaptive.sun, (Target::Lamp(lamp), lamp.color));
    }
    let mut flat = [0.0f32; 3];
    let mut horizon = None;
    let mut mesh_share = None;
    match (ambient, sky) {
        (None, _) => {}
        (Some(amb), Sky::Fixed(0)) => flat = image.as_ref().map_or(amb, |i| i.open_flat),
        (Some(amb), Sky::Fixed(k)) => {
            for (d, col) in fixed_sky(amb, image.as_deref(), k, measure) {
                join(adaptive.sky, (Target::Toward(d, measure), col));
            }
        }
        (
            Some(amb),
            Sky::Horizon {
                sectors,
                mesh_directions,
                refine,
            },
        ) => {
            let hs =
                HorizonSky::new(sectors, mesh_directions, refine, measure).under(image.as_ref());
            if meshes {
                let class = |t: fn(Vec3, Measure) -> Target| Class {
                    targets: hs
                        .mesh_directions
                        .iter()
                        .zip(hs.mesh_colors())
                        .map(|(d, col)| (t(*d, measure), *col))
                        .collect(),
                    grid: adaptive.sky,
                    stretch: adaptive.stretch,
                };
                mesh_share = Some((class(Target::MeshSky), class(Target::OpenSky)));
            }
            horizon = Some((amb, hs));
        }
    }
    Classes {
        classes,
        flat,
        horizon,
        mesh_share,
    }
}

/// What a lattice point sees along one direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Seen {
    /// The point's surface faces away: it says nothing about its neighbours.
    Back,
    Lit,
    Shadow,
}

/// A fine stratum's surface piece: the ray origin, its normal and its area weight.
#[derive(Debug, Clone, Copy)]
struct Piece {
    position: Vec3,
    origin: Vec3,
    normal: Vec3,
    weight: f32,
}

/// Bakes every lumel with [`Adaptive`] sampling; rows in parallel, each row on its own,
/// so the result does not depend on the number of threads.
pub(super) fn bake(
    scene: &CpuScene,
    lights: &[Light],
    params: &CpuParams,
    adaptive: &Adaptive,
    progress: &dyn Progress,
) -> CpuBake {
    let meshes = scene.meshes.triangle_count() > 0;
    let Classes {
        classes,
        flat,
        horizon,
        mesh_share,
    } = classes(lights, params.sky, params.measure, adaptive, meshes);
    let (w, h) = (params.width as usize, params.height as usize);
    // SPEC §2: lumels partly inside a mesh trace every stratum (below).
    let cover =
        super::cover::CoverMap::new(scene, params.width, params.height, params.rows.clone());
    let partial = cover.as_ref();
    let field = horizon
        .as_ref()
        .map(|(_, hs)| HorizonField::new(scene, params, adaptive, hs));
    progress.set_total(h as u64);
    let mut data = vec![[0.0f32; 3]; w * h];
    let (rays, refined): (u64, u64) = data
        .par_chunks_mut(w)
        .enumerate()
        .map(|(v, row)| {
            if !params.rows.contains(&(v as u32)) {
                progress.inc(1);
                return (0, 0);
            }
            let mut acc = vec![[0.0f64; 3]; w];
            let mut rays = 0;
            let mut walks = 0;
            for class in &classes {
                rays += bake_row(scene, params, class, v, &mut acc, None, partial);
            }
            if let (Some((amb, hs)), Some(field)) = (&horizon, &field) {
                let mut share = vec![[0.0f64; 3]; w];
                walks += field.add_row(scene, hs, [1.0; 3], v, &mut share, partial);
                if let Some(ms) = &mesh_share {
                    rays += take_mesh_share(scene, params, ms, v, &mut share, partial);
                }
                for (a, sh) in acc.iter_mut().zip(&share) {
                    for c in 0..3 {
                        a[c] += amb[c] as f64 * sh[c];
                    }
                }
            }
            for (out, a) in row.iter_mut().zip(&acc) {
                *out = [0, 1, 2].map(|c| (a[c] + flat[c] as f64) as f32);
            }
            progress.inc(1);
            (rays, walks)
        })
        .reduce(|| (0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
    CpuBake {
        lightmap: Lightmap {
            width: params.width,
            height: params.height,
            data,
        },
        rays,
        horizon_walks: field.map_or(0, |f| f.walks) + refined,
        exposed: cover.map(|c| c.shares),
    }
}

/// A grid's coarse cells along x and z of a lumel: C times the stretch.
fn coarse_cells(grid: Grid, stretch: [u32; 2]) -> (usize, usize) {
    let c = grid.coarse.max(1) as usize;
    (
        c * stretch[0].max(1) as usize,
        c * stretch[1].max(1) as usize,
    )
}

/// Where a lumel row's coarse cells lie: lumel sides su × sv, C_x × C_z coarse cells a
/// lumel, F × F strata a cell.
#[derive(Debug, Clone, Copy)]
struct Layout {
    su: f32,
    sv: f32,
    cx: usize,
    cz: usize,
    f: usize,
}

impl Layout {
    fn new(t: &Terrain, params: &CpuParams, grid: Grid, stretch: [u32; 2]) -> Self {
        let (cx, cz) = coarse_cells(grid, stretch);
        Layout {
            su: t.sx / params.width as f32,
            sv: t.sz / params.height as f32,
            cx,
            cz,
            f: grid.fine.max(1) as usize,
        }
    }

    /// The strata of coarse cell (ca, cb) of lumel (u, v): their pieces into `pieces`,
    /// and per distinct normal the summed weight into `normals` (both cleared first).
    #[allow(clippy::too_many_arguments)]
    fn strata(
        &self,
        t: &Terrain,
        (u, v): (usize, usize),
        (ca, cb): (usize, usize),
        eps: f32,
        exposure: Exposure,
        pieces: &mut Vec<Piece>,
        normals: &mut Vec<(Vec3, f64)>,
    ) {
        let Layout { su, sv, cx, cz, f } = *self;
        pieces.clear();
        normals.clear();
        for fb in 0..f {
            for fa in 0..f {
                let [jx, jz] = stratum_jitter(
                    ((u * cx + ca) * f + fa) as u64,
                    ((v * cz + cb) * f + fb) as u64,
                );
                let x = (u as f32 + (ca as f32 + (fa as f32 + jx) / f as f32) / cx as f32) * su;
                let z = (v as f32 + (cb as f32 + (fb as f32 + jz) / f as f32) / cz as f32) * sv;
                t.for_each_piece(x, z, |sp, share| {
                    if !exposure.keeps(sp.position) {
                        return;
                    }
                    let wgt = share / sp.normal.y;
                    pieces.push(Piece {
                        position: sp.position,
                        origin: sp.position + sp.normal * eps,
                        normal: sp.normal,
                        weight: wgt,
                    });
                    match normals.iter_mut().find(|(n, _)| *n == sp.normal) {
                        Some((_, s)) => *s += wgt as f64,
                        None => normals.push((sp.normal, wgt as f64)),
                    }
                });
            }
        }
    }
}

/// Every sky-lattice point's horizons over the rows baked, walked once and shared by
/// the coarse cells that meet there; a coarse cell takes its corners' mean horizon per
/// sector and integrates it exactly with each of its strata's normals.
struct HorizonField {
    layout: Layout,
    /// Lattice points along x: W·C_x + 1.
    lw: usize,
    /// The first lattice row held (the first baked lumel row's top edge).
    row0: usize,
    /// Sectors.
    n: usize,
    /// γ of lattice point (row, a), sector j at `((row − row0)·lw + a)·n + j`.
    gammas: Vec<f32>,
    /// Horizon walks made.
    walks: u64,
}

impl HorizonField {
    fn new(scene: &CpuScene, params: &CpuParams, adaptive: &Adaptive, hs: &HorizonSky) -> Self {
        let t = &scene.terrain;
        let layout = Layout::new(t, params, adaptive.sky, adaptive.stretch);
        let lw = params.width as usize * layout.cx + 1;
        let n = hs.n;
        let row0 = params.rows.start as usize * layout.cz;
        let rows = if params.rows.is_empty() {
            0
        } else {
            params.rows.end as usize * layout.cz + 1 - row0
        };
        let eps = lift(t);
        let mut gammas = vec![0.0f32; rows * lw * n];
        gammas
            .par_chunks_mut(lw * n)
            .enumerate()
            .for_each(|(r, chunk)| {
                let z = (row0 + r) as f32 / layout.cz as f32 * layout.sv;
                for a in 0..lw {
                    let x = a as f32 / layout.cx as f32 * layout.su;
                    let (origin, _) = lattice_point(t, x, z, eps);
                    let r = HorizonSky::rotation(a as u64, (row0 + r) as u64);
                    hs.horizons(scene, origin, r, &mut chunk[a * n..(a + 1) * n]);
                }
            });
        HorizonField {
            layout,
            lw,
            row0,
            n,
            gammas,
            walks: (rows * lw * n) as u64,
        }
    }

    /// Adds the terrain's share of the sky of colour `amb` to every lumel of row `v`;
    /// returns the horizon walks its refined cells made.
    fn add_row(
        &self,
        scene: &CpuScene,
        hs: &HorizonSky,
        amb: [f32; 3],
        v: usize,
        acc: &mut [[f64; 3]],
        shares: Option<&CoverMap>,
    ) -> u64 {
        let t = &scene.terrain;
        let Layout { su, sv, cx, cz, .. } = self.layout;
        let (n, lw) = (self.n, self.lw);
        let eps = lift(t);
        let mut pieces = Vec::new();
        let mut normals = Vec::new();
        let mut walks = 0u64;
        let acc_w = acc.len();
        for (u, out) in acc.iter_mut().enumerate() {
            let (mut sum, mut weight) = ([0.0f64; 3], 0.0f64);
            let exposure = Exposure::of(shares, v * acc_w + u);
            for cb in 0..cz {
                let row = v * cz + cb - self.row0;
                for ca in 0..cx {
                    self.layout.strata(
                        t,
                        (u, v),
                        (ca, cb),
                        eps,
                        exposure,
                        &mut pieces,
                        &mut normals,
                    );
                    weight += pieces.iter().map(|p| p.weight as f64).sum::<f64>();
                    let a0 = u * cx + ca;
                    let at = |r: usize, a: usize| {
                        let g = &self.gammas[(r * lw + a) * n..][..n];
                        (g, HorizonSky::rotation(a as u64, (r + self.row0) as u64))
                    };
                    let corners = [
                        at(row, a0),
                        at(row, a0 + 1),
                        at(row + 1, a0),
                        at(row + 1, a0 + 1),
                    ];
                    let g = row + self.row0;
                    let cell = Corners {
                        horizons: corners,
                        index: (a0 as u64, g as u64),
                        origin: [a0 as f32 / cx as f32 * su, g as f32 / cz as f32 * sv],
                        side: [su / cx as f32, sv / cz as f32],
                    };
                    let e = cell_share(scene, hs, &cell, &pieces, &normals, &mut walks);
                    (0..3).for_each(|ch| sum[ch] += e[ch]);
                }
            }
            for ((o, c), s) in out.iter_mut().zip(amb).zip(sum) {
                *o += if weight > 0.0 {
                    c as f64 * s / weight
                } else {
                    0.0
                };
            }
        }
        walks
    }
}

/// A coarse cell of the sky lattice as [`cell_share`] sees it.
struct Corners<'a> {
    /// Each corner's horizons and rotation: (a, b), (a + 1, b), (a, b + 1), (a + 1, b + 1).
    horizons: [(&'a [f32], usize); 4],
    /// The cell's lattice index (a, b), for the rotations of refined strata.
    index: (u64, u64),
    /// Its corner (a, b) in x, z and its sides.
    origin: [f32; 2],
    side: [f32; 2],
}

/// A coarse cell's weighted terrain share of the sky: per distinct normal of its
/// strata, the A its four corners' horizons give, interpolated bilinearly to every
/// stratum; where those differ by more than the sky's `refine` for some normal (a wall
/// or a ridge inside the cell, whose horizons change across it), every stratum walks
/// its own horizons instead (counted into `walks`). Measured on canyon at 128² (walls a
/// few cells high): the corners' mean alone left mean |Δ| 0.0017, p99 0.024 against
/// the fixed set at K = 1024; on terraces at 128² the mean against the bilinear
/// interpolation made `reference` differ from itself on a lattice twice as fine by
/// p99 0.0047 (its bound is 0.004; tests/quality.rs's convergence check, and `bash
/// benches/sky.sh` against the fixed set).
fn cell_share(
    scene: &CpuScene,
    hs: &HorizonSky,
    cell: &Corners,
    pieces: &[Piece],
    normals: &[(Vec3, f64)],
    walks: &mut u64,
) -> [f64; 3] {
    let mut spread = 0.0f64;
    let mut at_corners: Vec<(Vec3, [[f64; 3]; 4])> = Vec::with_capacity(normals.len());
    for (nrm, _) in normals {
        let a = cell.horizons.map(|(g, r)| hs.terrain_light(*nrm, g, r));
        for ch in 0..3 {
            let (lo, hi) = a
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| {
                    (l.min(x[ch]), h.max(x[ch]))
                });
            spread = spread.max((hi - lo) * hs.scale[ch]);
        }
        at_corners.push((*nrm, a));
    }
    let mut sum = [0.0f64; 3];
    if spread <= hs.refine as f64 {
        for p in pieces {
            let fx = ((p.position.x - cell.origin[0]) / cell.side[0]).clamp(0.0, 1.0) as f64;
            let fz = ((p.position.z - cell.origin[1]) / cell.side[1]).clamp(0.0, 1.0) as f64;
            let a = at_corners
                .iter()
                .find(|(n, _)| *n == p.normal)
                .map_or([[0.0; 3]; 4], |e| e.1);
            for (ch, s) in sum.iter_mut().enumerate() {
                let top = a[0][ch] + (a[1][ch] - a[0][ch]) * fx;
                let bottom = a[2][ch] + (a[3][ch] - a[2][ch]) * fx;
                *s += (top + (bottom - top) * fz) * p.weight as f64;
            }
        }
        return sum;
    }
    let (ca, cb) = cell.index;
    let mut g = vec![0.0f32; hs.n];
    for (k, p) in pieces.iter().enumerate() {
        let r = HorizonSky::rotation(ca << 12 | k as u64, cb);
        hs.horizons(scene, p.origin, r, &mut g);
        *walks += g.len() as u64;
        let e = hs.terrain_light(p.normal, &g, r);
        (0..3).for_each(|ch| sum[ch] += e[ch] * p.weight as f64);
    }
    sum
}

/// Takes the meshes' share from each lumel's terrain share T of the sky in row `v`
/// (channel 0 of `share`): H, the lumel's facing-weighted directions a mesh hides
/// where the terrain does not. Where H ≤ T/2, T − H (≥ T/2); above, T · (1 − H/O),
/// O its directions the terrain leaves open over the same lattice and strata, so that
/// H ≤ O and a lumel whose every open direction a mesh hides gets 0 (docs/lumels.md);
/// O is traced for those lumels only. Returns the rays traced.
fn take_mesh_share(
    scene: &CpuScene,
    params: &CpuParams,
    (hidden_class, open_class): &(Class, Class),
    v: usize,
    share: &mut [[f64; 3]],
    partial: Option<&CoverMap>,
) -> u64 {
    let w = share.len();
    let mut hidden = vec![[0.0f64; 3]; w];
    let mut rays = bake_row(scene, params, hidden_class, v, &mut hidden, None, partial);
    // Where the meshes hide at most half the terrain's share, T − H ≥ T/2 is the same
    // estimate (O → T as the directions grow) and costs no open rays; above, the
    // ratio keeps it in [0, T].
    let need: Vec<bool> = hidden
        .iter()
        .zip(share.iter())
        .map(|(h, t)| (0..3).any(|c| h[c] > 0.5 * t[c]))
        .collect();
    let mut open = vec![[0.0f64; 3]; w];
    if need.contains(&true) {
        rays += bake_row(
            scene,
            params,
            open_class,
            v,
            &mut open,
            Some(&need),
            partial,
        );
    }
    for u in 0..w {
        for c in 0..3 {
            share[u][c] = match need[u] {
                true => {
                    let (h, o) = (hidden[u][c], open[u][c].max(hidden[u][c]));
                    share[u][c] * (1.0 - (h / o).min(1.0))
                }
                false => share[u][c] - hidden[u][c],
            };
        }
    }
    rays
}

/// Adds one class's light to every lumel of row `v` (only to those `mask` marks, when
/// given; the others' lattice points are not traced); returns the rays traced. In
/// the lumels `partial` (the cover map, SPEC §2) gives a share under 1, the strata
/// inside a mesh are left out ([`Exposure`]).
fn bake_row(
    scene: &CpuScene,
    params: &CpuParams,
    class: &Class,
    v: usize,
    acc: &mut [[f64; 3]],
    mask: Option<&[bool]>,
    partial: Option<&CoverMap>,
) -> u64 {
    let t = &scene.terrain;
    let w = params.width as usize;
    let layout = Layout::new(t, params, class.grid, class.stretch);
    let Layout { su, sv, cx, cz, .. } = layout;
    let nd = class.targets.len();
    let eps = lift(t);
    let mut rays = 0u64;

    // The lattice: (Cz+1) rows of W·Cx+1 points across the row of lumels.
    let lw = w * cx + 1;
    let mut seen = vec![Seen::Back; (cz + 1) * lw * nd];
    for b in 0..=cz {
        let z = (v as f32 + b as f32 / cz as f32) * sv;
        for a in 0..lw {
            let at = (b * lw + a) * nd;
            // A lattice point serves the lumels on its left and right.
            let wanted = |u: usize| mask.is_none_or(|m| m.get(u).copied().unwrap_or(false));
            if !(wanted(a / cx) || (a > 0 && wanted((a - 1) / cx))) {
                seen[at..at + nd].fill(Seen::Shadow);
                continue;
            }
            let x = a as f32 / cx as f32 * su;
            let (origin, normal) = lattice_point(t, x, z, eps);
            for (i, (target, _)) in class.targets.iter().enumerate() {
                seen[at + i] = target.seen(scene, origin, normal);
                rays += (seen[at + i] != Seen::Back) as u64;
            }
        }
    }

    let mut pieces: Vec<Piece> = Vec::with_capacity(layout.f * layout.f * 2);
    // Per distinct normal of a coarse cell: its summed weight (a cell holds a few
    // triangles, so a lit cell costs a few dot products, not F² of them).
    let mut normals: Vec<(Vec3, f64)> = Vec::with_capacity(8);
    for (u, out) in acc.iter_mut().enumerate() {
        if mask.is_some_and(|m| !m[u]) {
            continue;
        }
        let mut sum = [0.0f64; 3];
        let mut weight = 0.0f64;
        let exposure = Exposure::of(partial, v * w + u);
        for cb in 0..cz {
            for ca in 0..cx {
                layout.strata(
                    t,
                    (u, v),
                    (ca, cb),
                    eps,
                    exposure,
                    &mut pieces,
                    &mut normals,
                );
                weight += pieces.iter().map(|p| p.weight as f64).sum::<f64>();
                let a0 = u * cx + ca;
                let corners = [
                    (cb * lw + a0) * nd,
                    (cb * lw + a0 + 1) * nd,
                    ((cb + 1) * lw + a0) * nd,
                    ((cb + 1) * lw + a0 + 1) * nd,
                ];
                let cell = Cell {
                    pieces: &pieces,
                    normals: &normals,
                    eps,
                };
                for (i, (target, col)) in class.targets.iter().enumerate() {
                    let e = cell.light(scene, target, corners.map(|k| seen[k + i]), &mut rays);
                    for (o, c) in sum.iter_mut().zip(col) {
                        *o += e * *c as f64;
                    }
                }
            }
        }
        // A lumel with no kept stratum (one to be filled) holds 0 until it is.
        for (o, s) in out.iter_mut().zip(sum) {
            *o += if weight > 0.0 { s / weight } else { 0.0 };
        }
    }
    rays
}

/// One coarse cell's strata: their pieces and, per distinct normal, the summed weight.
struct Cell<'a> {
    pieces: &'a [Piece],
    normals: &'a [(Vec3, f64)],
    eps: f32,
}

impl Cell<'_> {
    /// The cell's weighted light from `target` (before its colour), given what its four
    /// corners see: none if they all see shadow, the unshadowed term at every stratum if
    /// they all see light (back-facing corners say nothing), else every stratum traced
    /// (counted into `rays`).
    fn light(&self, scene: &CpuScene, target: &Target, corners: [Seen; 4], rays: &mut u64) -> f64 {
        let lit = corners.contains(&Seen::Lit);
        let shadow = corners.contains(&Seen::Shadow);
        match (lit, shadow, target) {
            (false, true, _) => 0.0,
            (true, false, Target::Toward(s, m) | Target::MeshSky(s, m) | Target::OpenSky(s, m)) => {
                self.normals
                    .iter()
                    .map(|(n, wgt)| m.facing(n.dot(*s)) as f64 * wgt)
                    .sum::<f64>()
            }
            (true, false, Target::Lamp(lamp)) => self
                .pieces
                .iter()
                .map(|p| lamp_unshadowed(lamp, p.position, p.normal) * p.weight as f64)
                .sum::<f64>(),
            (_, _, Target::Toward(s, m)) => {
                let mut e = 0.0f64;
                for p in self.pieces {
                    let cos = p.normal.dot(*s);
                    if cos > 0.0 {
                        *rays += 1;
                        if !scene.occluded(p.origin, *s) {
                            e += m.facing(cos) as f64 * p.weight as f64;
                        }
                    }
                }
                e
            }
            (_, _, Target::MeshSky(d, m)) => {
                let mut e = 0.0f64;
                for p in self.pieces {
                    let cos = p.normal.dot(*d);
                    if cos > 0.0 && HorizonSky::mesh_hides(scene, p.origin, *d, rays) {
                        e += m.facing(cos) as f64 * p.weight as f64;
                    }
                }
                e
            }
            (_, _, Target::OpenSky(d, m)) => {
                let mut e = 0.0f64;
                for p in self.pieces {
                    let cos = p.normal.dot(*d);
                    if cos > 0.0 {
                        *rays += 1;
                        if !scene.mip.occluded(&scene.terrain, p.origin, *d) {
                            e += m.facing(cos) as f64 * p.weight as f64;
                        }
                    }
                }
                e
            }
            (_, _, Target::Lamp(lamp)) => {
                let mut e = 0.0f64;
                for p in self.pieces {
                    *rays += 1;
                    if let Some(l) = lamp_light(scene, lamp, p.position, p.normal, self.eps) {
                        e += l as f64 * p.weight as f64;
                    }
                }
                e
            }
        }
    }
}

/// Where in its stratum a fine sample lies, in [0, 1)², from the stratum's place in
/// the whole lightmap's fine grid (SplitMix64 finaliser): jittered strata. A shadow edge
/// that runs along the grid — terraces, the cells' own edges — puts a regular grid's
/// samples all on one side of it in a row, an error of up to half a row that no finer F
/// averages away; jittered, the rows' errors are independent and cancel (measured on
/// terraces at 128², `reference` then sun 8×16, sky 4×8, against itself at twice the
/// samples: p99 |Δ| 0.0052 with centred strata, 0.0042 jittered; on hills at 256²,
/// `normal` sun 4×4, sky 1×4 against `reference`: mean |Δ| 0.00224 → 0.00121, p99
/// 0.0106 → 0.0062; `bash benches/quality.sh scenes/hills.ini`).
fn stratum_jitter(x: u64, z: u64) -> [f32; 2] {
    let mut h = x.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ z.wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
    h = (h ^ (h >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    h = (h ^ (h >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    h ^= h >> 31;
    let unit = |bits: u64| (bits & 0xFF_FFFF) as f32 / (1u64 << 24) as f32;
    [unit(h), unit(h >> 32)]
}

/// A lattice point's ray origin and the normal it faces with: the share-weighted mean
/// of the normals of the triangles that meet there.
pub(crate) fn lattice_point(t: &Terrain, x: f32, z: f32, eps: f32) -> (Vec3, Vec3) {
    let mut position = Vec3::ZERO;
    let mut normal = Vec3::ZERO;
    t.for_each_piece(x, z, |sp, share| {
        position = sp.position;
        normal += sp.normal * share;
    });
    let normal = normal.normalize_or(Vec3::Y);
    (position + normal * eps, normal)
}
