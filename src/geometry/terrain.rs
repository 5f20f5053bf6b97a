//! The terrain surface of docs/lumels.md: a triangle mesh over the heightmap's vertex grid.

use super::triangle::{ray_triangle, TERRAIN_EDGE_SLACK};
use crate::scene::TerrainSpec;
use glam::Vec3;

/// The exact terrain surface: vertex heights on a regular grid, two flat triangles a cell,
/// split along the diagonal from (i, j) to (i+1, j+1).
#[derive(Debug, Clone)]
pub struct Terrain {
    /// Vertices along x (heightmap columns), at least 2.
    pub nx: usize,
    /// Vertices along z (heightmap rows), at least 2.
    pub nz: usize,
    /// Side along x: the terrain covers x ∈ [0, SX].
    pub sx: f32,
    /// Side along z: the terrain covers z ∈ [0, SZ].
    pub sz: f32,
    /// Cell width along x: SX/(nx−1).
    pub dx: f32,
    /// Cell depth along z: SZ/(nz−1).
    pub dz: f32,
    /// 1/dx.
    pub inv_dx: f32,
    /// 1/dz.
    pub inv_dz: f32,
    /// World heights y, row-major (row j = z index).
    pub heights: Vec<f32>,
}

/// Where a point of the surface lies and how it faces.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfacePoint {
    /// The point on the surface.
    pub position: Vec3,
    /// The flat normal of its triangle (unit, y > 0).
    pub normal: Vec3,
}

/// The share of a point's neighbourhood (angle / 2π) that triangle `t` (in the
/// horizontal plane, any winding) covers; 0 when the point lies outside it.
fn angle_share(t: &[[f64; 2]; 3], p: [f64; 2]) -> f64 {
    let eps = 1e-9
        * (t[1][0] - t[0][0])
            .abs()
            .max((t[2][1] - t[0][1]).abs())
            .max(1e-30);
    let cross = |a: [f64; 2], b: [f64; 2], c: [f64; 2]| {
        (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    };
    let orient = cross(t[0], t[1], t[2]).signum();
    let mut zero_edges = 0;
    for k in 0..3 {
        let (a, b) = (t[k], t[(k + 1) % 3]);
        let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        let c = cross(a, b, p) * orient / len;
        if c < -eps {
            return 0.0;
        }
        if c <= eps {
            zero_edges += 1;
        }
    }
    match zero_edges {
        0 => 1.0,
        1 => 0.5,
        _ => {
            // At a vertex: the interior angle there.
            let v = (0..3)
                .min_by(|&a, &b| {
                    let d = |q: [f64; 2]| (q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2);
                    d(t[a]).total_cmp(&d(t[b]))
                })
                .expect("three vertices");
            let (a, b) = (t[(v + 1) % 3], t[(v + 2) % 3]);
            let u = [a[0] - t[v][0], a[1] - t[v][1]];
            let w = [b[0] - t[v][0], b[1] - t[v][1]];
            let ang = (u[0] * w[0] + u[1] * w[1]).atan2((u[0] * w[1] - u[1] * w[0]).abs());
            // atan2(dot, |cross|) is π/2 − angle; convert.
            (std::f64::consts::FRAC_PI_2 - ang) / std::f64::consts::TAU
        }
    }
}

/// The plane of one triangle over a cell: y = base + gx·(x − x0) + gz·(z − z0).
#[derive(Debug, Clone, Copy)]
pub struct TrianglePlane {
    /// Height at the cell's (x0, z0) corner.
    pub base: f32,
    /// Slope along x (world units per world unit).
    pub gx: f32,
    /// Slope along z.
    pub gz: f32,
}

impl TrianglePlane {
    /// The unit normal, pointing up.
    pub fn normal(&self) -> Vec3 {
        Vec3::new(-self.gx, 1.0, -self.gz).normalize()
    }
}

impl Terrain {
    /// Builds the surface from a scene's terrain section (y = v·H).
    pub fn from_spec(spec: &TerrainSpec) -> Self {
        let hm = &spec.heightmap;
        let heights = hm.values.iter().map(|v| v * spec.height).collect();
        Self::from_heights_rect(hm.width, hm.height, spec.size, heights)
    }

    /// Builds the surface from world heights (`nx × nz`, row-major).
    ///
    /// # Panics
    /// If `heights.len() != nx·nz` or the grid is smaller than 2×2; scene loading
    /// rejects such input before it gets here.
    pub fn from_heights(nx: usize, nz: usize, size: f32, heights: Vec<f32>) -> Self {
        Self::from_heights_rect(nx, nz, [size, size], heights)
    }

    /// As [`Terrain::from_heights`] over x ∈ [0, SX], z ∈ [0, SZ] (`size = [SX, SZ]`).
    pub fn from_heights_rect(nx: usize, nz: usize, size: [f32; 2], heights: Vec<f32>) -> Self {
        assert!(nx >= 2 && nz >= 2 && heights.len() == nx * nz);
        let [sx, sz] = size;
        Terrain {
            nx,
            nz,
            sx,
            sz,
            dx: sx / (nx - 1) as f32,
            dz: sz / (nz - 1) as f32,
            inv_dx: (nx - 1) as f32 / sx,
            inv_dz: (nz - 1) as f32 / sz,
            heights,
        }
    }

    /// The longer side, max(SX, SZ).
    pub fn longer_side(&self) -> f32 {
        self.sx.max(self.sz)
    }

    /// Cells along x.
    pub fn cells_x(&self) -> usize {
        self.nx - 1
    }

    /// Cells along z.
    pub fn cells_z(&self) -> usize {
        self.nz - 1
    }

    /// The highest grid vertex of the cells the horizontal bounds [lo, hi] touch (the
    /// surface's highest point over them is one of them); None off the terrain.
    pub fn highest_vertex_under(&self, lo: Vec3, hi: Vec3) -> Option<f32> {
        if hi.x < 0.0 || hi.z < 0.0 || lo.x > self.sx || lo.z > self.sz {
            return None;
        }
        let cell = |v: f32, inv: f32, n: usize| ((v.max(0.0) * inv) as usize).min(n);
        let (nx, nz) = (self.cells_x(), self.cells_z());
        let (i0, i1) = (cell(lo.x, self.inv_dx, nx), cell(hi.x, self.inv_dx, nx) + 1);
        let (j0, j1) = (cell(lo.z, self.inv_dz, nz), cell(hi.z, self.inv_dz, nz) + 1);
        let mut top = f32::NEG_INFINITY;
        for j in j0..=j1.min(nz) {
            for i in i0..=i1.min(nx) {
                top = top.max(self.h(i, j));
            }
        }
        Some(top)
    }

    /// Height of vertex (i, j).
    #[inline]
    pub fn h(&self, i: usize, j: usize) -> f32 {
        self.heights[j * self.nx + i]
    }

    /// The world position of vertex (i, j): (i·dx, h(i, j), j·dz). The one place the
    /// grid's positions are made (bakers, light views, preview camera, skirts).
    pub fn vertex(&self, i: usize, j: usize) -> Vec3 {
        Vec3::new(i as f32 * self.dx, self.h(i, j), j as f32 * self.dz)
    }

    /// The two triangle planes of cell (i, j): `[lower, upper]`, where lower holds the
    /// points with fz ≤ fx (vertices (i,j), (i+1,j), (i+1,j+1)) and upper those with fz > fx.
    #[inline]
    pub fn cell_planes(&self, i: usize, j: usize) -> [TrianglePlane; 2] {
        let h00 = self.h(i, j);
        let h10 = self.h(i + 1, j);
        let h01 = self.h(i, j + 1);
        let h11 = self.h(i + 1, j + 1);
        [
            TrianglePlane {
                base: h00,
                gx: (h10 - h00) * self.inv_dx,
                gz: (h11 - h10) * self.inv_dz,
            },
            TrianglePlane {
                base: h00,
                gx: (h11 - h01) * self.inv_dx,
                gz: (h01 - h00) * self.inv_dz,
            },
        ]
    }

    /// The triangles that share the point above (x, z), each with the share of the
    /// point's neighbourhood it holds: 1 inside a triangle, ½ each on an edge (the
    /// diagonal or a cell border), the corner angle / 2π at a grid vertex. A sample that
    /// falls on an edge so stands for both sides, instead of whichever a tie-break picks.
    pub fn for_each_piece(&self, x: f32, z: f32, mut f: impl FnMut(SurfacePoint, f32)) {
        let x = x.clamp(0.0, self.sx);
        let z = z.clamp(0.0, self.sz);
        let fxg = x * self.inv_dx;
        let fzg = z * self.inv_dz;
        let i = (fxg as usize).min(self.cells_x() - 1);
        let j = (fzg as usize).min(self.cells_z() - 1);
        let fx = fxg - i as f32;
        let fz = fzg - j as f32;
        let on_edge = fx == 0.0 || fz == 0.0 || fx == fz || fx == 1.0 || fz == 1.0;
        if !on_edge {
            let p = if fz < fx {
                self.cell_planes(i, j)[0]
            } else {
                self.cell_planes(i, j)[1]
            };
            let y = p.base + p.gx * (x - i as f32 * self.dx) + p.gz * (z - j as f32 * self.dz);
            f(
                SurfacePoint {
                    position: Vec3::new(x, y, z),
                    normal: p.normal(),
                },
                1.0,
            );
            return;
        }
        // Rare: gather every triangle of the up to four cells around the point and
        // weight each by the angle it subtends there (in the horizontal plane).
        let ci: Vec<usize> = if fx == 0.0 && i > 0 {
            vec![i - 1, i]
        } else {
            vec![i]
        };
        let cj: Vec<usize> = if fz == 0.0 && j > 0 {
            vec![j - 1, j]
        } else {
            vec![j]
        };
        let p2 = [x as f64, z as f64];
        let mut pieces: Vec<(SurfacePoint, f32)> = Vec::with_capacity(6);
        for &jj in &cj {
            for &ii in &ci {
                let (x0, z0) = (ii as f64 * self.dx as f64, jj as f64 * self.dz as f64);
                let (x1, z1) = (x0 + self.dx as f64, z0 + self.dz as f64);
                let tris = [
                    [[x0, z0], [x1, z0], [x1, z1]],
                    [[x0, z0], [x1, z1], [x0, z1]],
                ];
                let planes = self.cell_planes(ii, jj);
                for (k, tri) in tris.iter().enumerate() {
                    let share = angle_share(tri, p2);
                    if share > 0.0 {
                        let pl = planes[k];
                        let y = pl.base + pl.gx * (x - x0 as f32) + pl.gz * (z - z0 as f32);
                        pieces.push((
                            SurfacePoint {
                                position: Vec3::new(x, y, z),
                                normal: pl.normal(),
                            },
                            share as f32,
                        ));
                    }
                }
            }
        }
        // At the terrain's border only part of the neighbourhood is terrain: renormalise.
        let total: f32 = pieces.iter().map(|p| p.1).sum();
        for (p, share) in pieces {
            f(p, share / total);
        }
    }

    /// [`Terrain::for_each_piece`] collected.
    pub fn surface_pieces(&self, x: f32, z: f32) -> Vec<(SurfacePoint, f32)> {
        let mut v = Vec::new();
        self.for_each_piece(x, z, |p, s| v.push((p, s)));
        v
    }

    /// The lowest and highest vertex heights.
    pub fn height_range(&self) -> (f32, f32) {
        self.heights
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &h| {
                (lo.min(h), hi.max(h))
            })
    }

    /// The surface's height above (x, z), clamped to the terrain.
    pub fn height_at(&self, x: f32, z: f32) -> f32 {
        let mut y = 0.0;
        let mut w = 0.0;
        self.for_each_piece(x, z, |p, share| {
            y += p.position.y * share;
            w += share;
        });
        y / w.max(f32::MIN_POSITIVE)
    }

    /// The nearest t ≥ 0 where the ray `origin + t·dir` meets the surface (either side
    /// of a triangle), walking the cells the ray crosses in order (Amanatides–Woo).
    pub fn first_hit(&self, origin: Vec3, dir: Vec3) -> Option<f32> {
        let (lo, hi) = self.height_range();
        let bmin = Vec3::new(0.0, lo - 1e-3, 0.0);
        let bmax = Vec3::new(self.sx, hi + 1e-3, self.sz);
        let inv = dir.map(|c| if c == 0.0 { 1e30 } else { 1.0 / c });
        let t0 = (bmin - origin) * inv;
        let t1 = (bmax - origin) * inv;
        let enter = t0.min(t1).max_element().max(0.0);
        let exit = t0.max(t1).min_element();
        if enter > exit {
            return None;
        }
        let start = origin + dir * enter;
        let (cx, cz) = (self.cells_x() as i64, self.cells_z() as i64);
        let mut i = ((start.x * self.inv_dx) as i64).clamp(0, cx - 1);
        let mut j = ((start.z * self.inv_dz) as i64).clamp(0, cz - 1);
        let step_i: i64 = if dir.x >= 0.0 { 1 } else { -1 };
        let step_j: i64 = if dir.z >= 0.0 { 1 } else { -1 };
        let next = |c: i64, step: i64, d: f32| (c + (step > 0) as i64) as f32 * d;
        let mut t_next_x = (next(i, step_i, self.dx) - origin.x) * inv.x;
        let mut t_next_z = (next(j, step_j, self.dz) - origin.z) * inv.z;
        let (dt_x, dt_z) = ((self.dx * inv.x).abs(), (self.dz * inv.z).abs());
        loop {
            let (ui, uj) = (i as usize, j as usize);
            let corner = |a: usize, b: usize| self.vertex(a, b);
            let (v00, v10, v11, v01) = (
                corner(ui, uj),
                corner(ui + 1, uj),
                corner(ui + 1, uj + 1),
                corner(ui, uj + 1),
            );
            let best = [
                ray_triangle(origin, dir, [v00, v10, v11], TERRAIN_EDGE_SLACK),
                ray_triangle(origin, dir, [v00, v11, v01], TERRAIN_EDGE_SLACK),
            ]
            .into_iter()
            .flatten()
            .fold(None, |m: Option<f32>, t| Some(m.map_or(t, |m| m.min(t))));
            if best.is_some() {
                return best;
            }
            if t_next_x < t_next_z {
                if t_next_x > exit {
                    return None;
                }
                i += step_i;
                t_next_x += dt_x;
            } else {
                if t_next_z > exit {
                    return None;
                }
                j += step_j;
                t_next_z += dt_z;
            }
            if i < 0 || j < 0 || i >= cx || j >= cz {
                return None;
            }
        }
    }
}

/// Walks every lumel of a W×H lightmap (row-major index k) over the cells its patch
/// overlaps: `f(k, i, j, lower, rect)` with the horizontal areas, in cell units, of the
/// lumel rectangle inside cell (i, j) (`rect`) and of its part in the lower triangle.
fn for_each_patch_cell(
    t: &Terrain,
    w: u32,
    h: u32,
    mut f: impl FnMut(usize, usize, usize, f64, f64),
) {
    let (su, sv) = (t.sx as f64 / w as f64, t.sz as f64 / h as f64);
    let (dx, dz) = (t.dx as f64, t.dz as f64);
    for v in 0..h as usize {
        let (z0, z1) = (v as f64 * sv, (v + 1) as f64 * sv);
        let j0 = ((z0 / dz).floor() as usize).min(t.cells_z() - 1);
        let j1 = ((z1 / dz).ceil() as usize).min(t.cells_z());
        for u in 0..w as usize {
            let (x0, x1) = (u as f64 * su, (u + 1) as f64 * su);
            let i0 = ((x0 / dx).floor() as usize).min(t.cells_x() - 1);
            let i1 = ((x1 / dx).ceil() as usize).min(t.cells_x());
            for j in j0..j1 {
                for i in i0..i1 {
                    // The lumel rectangle in this cell's unit square.
                    let a = ((x0 - i as f64 * dx) / dx).clamp(0.0, 1.0);
                    let b = ((x1 - i as f64 * dx) / dx).clamp(0.0, 1.0);
                    let c = ((z0 - j as f64 * dz) / dz).clamp(0.0, 1.0);
                    let d = ((z1 - j as f64 * dz) / dz).clamp(0.0, 1.0);
                    if b <= a || d <= c {
                        continue;
                    }
                    f(
                        v * w as usize + u,
                        i,
                        j,
                        lower_area(a, b, c, d),
                        (b - a) * (d - c),
                    );
                }
            }
        }
    }
}

/// 1/N.y of a triangle plane: surface area over horizontal area.
fn slope_factor(p: &TrianglePlane) -> f64 {
    let (gx, gz) = (p.gx as f64, p.gz as f64);
    (1.0 + gx * gx + gz * gz).sqrt()
}

/// The surface area of each lumel's patch (docs/lumels.md): the terrain whose horizontal
/// projection lies in lumel (u, v), summed exactly over the triangle pieces (horizontal
/// area / N.y). Row-major, W×H.
pub fn patch_areas(t: &Terrain, w: u32, h: u32) -> Vec<f64> {
    let (dx, dz) = (t.dx as f64, t.dz as f64);
    let mut out = vec![0.0; w as usize * h as usize];
    for_each_patch_cell(t, w, h, |k, i, j, lower, rect| {
        let [p0, p1] = t.cell_planes(i, j);
        out[k] += (lower * slope_factor(&p0) + (rect - lower) * slope_factor(&p1)) * dx * dz;
    });
    out
}

/// Each lumel's patch as its triangle pieces: the flat normal of each and the share of
/// the patch's surface area it holds (shares of a lumel sum to 1). The exact
/// max(0, N·s)-weighted area fraction of a lumel for a direction s is then
/// [`PatchFacets::facing`]; the Vulkan baker multiplies it by the lit fraction it counts.
#[derive(Debug, Clone, Default)]
pub struct PatchFacets {
    /// Lumel k's pieces are `offsets[k]..offsets[k + 1]`.
    pub offsets: Vec<u32>,
    /// Each piece's normal.
    pub normals: Vec<Vec3>,
    /// Each piece's area over its lumel's patch area.
    pub shares: Vec<f32>,
}

impl PatchFacets {
    /// Splits every lumel's patch of a W×H lightmap into its triangle pieces.
    pub fn new(t: &Terrain, w: u32, h: u32) -> Self {
        let lumels = w as usize * h as usize;
        let mut pieces: Vec<Vec<(Vec3, f64)>> = vec![Vec::new(); lumels];
        for_each_patch_cell(t, w, h, |k, i, j, lower, rect| {
            for (plane, flat) in t.cell_planes(i, j).iter().zip([lower, rect - lower]) {
                if flat > 0.0 {
                    let area = flat * slope_factor(plane) * t.dx as f64 * t.dz as f64;
                    pieces[k].push((plane.normal(), area));
                }
            }
        });
        let mut out = PatchFacets {
            offsets: Vec::with_capacity(lumels + 1),
            ..Default::default()
        };
        out.offsets.push(0);
        for lumel in pieces {
            let total: f64 = lumel.iter().map(|p| p.1).sum();
            for (n, a) in lumel {
                out.normals.push(n);
                out.shares
                    .push(if total > 0.0 { (a / total) as f32 } else { 0.0 });
            }
            out.offsets.push(out.normals.len() as u32);
        }
        out
    }

    /// Lumel k's Σ share · max(0, N·s) (by `m`; by solid angle Σ share · [N·s > 0]):
    /// the fraction of its patch's light that a direction toward `s` brings when
    /// nothing is in the way.
    pub fn facing(&self, k: usize, s: Vec3, m: crate::scene::lighting::Measure) -> f32 {
        let r = self.offsets[k] as usize..self.offsets[k + 1] as usize;
        self.normals[r.clone()]
            .iter()
            .zip(&self.shares[r])
            .map(|(n, a)| a * m.facing(n.dot(s)))
            .sum()
    }
}

/// Area of {(fx, fz) ∈ [a, b]×[c, d] : fz ≤ fx}: ∫ₐᵇ (clamp(x, c, d) − c) dx.
fn lower_area(a: f64, b: f64, c: f64, d: f64) -> f64 {
    let f = |x: f64| {
        if x <= c {
            0.0
        } else if x <= d {
            (x - c) * (x - c) / 2.0
        } else {
            (d - c) * (d - c) / 2.0 + (d - c) * (x - d)
        }
    };
    f(b) - f(a)
}

#[cfg(test)]
mod patch_tests {
    use super::*;

    #[test]
    fn patch_areas_sum_to_the_surface_area() {
        let heights: Vec<f32> = (0..9 * 7).map(|k| ((k * 13) % 7) as f32 * 0.8).collect();
        let t = Terrain::from_heights(9, 7, 12.0, heights);
        // Total surface area, triangle by triangle.
        let mut total = 0.0f64;
        for j in 0..t.cells_z() {
            for i in 0..t.cells_x() {
                for p in t.cell_planes(i, j) {
                    total += 0.5 * t.dx as f64 * t.dz as f64 / p.normal().y as f64;
                }
            }
        }
        for (w, h) in [(5, 3), (16, 16), (37, 11)] {
            let a = patch_areas(&t, w, h);
            let sum: f64 = a.iter().sum();
            assert!(
                (sum - total).abs() < 1e-3 * total,
                "{w}x{h}: {sum} vs {total}"
            );
        }
        // Flat ground: each patch is its horizontal area.
        let flat = Terrain::from_heights(4, 4, 6.0, vec![1.0; 16]);
        assert!(patch_areas(&flat, 4, 2)
            .iter()
            .all(|a| (a - 4.5).abs() < 1e-9));
        assert!((lower_area(0.0, 1.0, 0.0, 1.0) - 0.5).abs() < 1e-12);
    }

    /// Brute force over a lumel rectangle: m×m midpoint samples of the surface's area
    /// element √(1 + gx² + gz²) and of max(0, N·s), each sample's gradient taken from its
    /// triangle's three vertex heights (not from `cell_planes`).
    fn brute_patch(t: &Terrain, x: [f64; 2], z: [f64; 2], s: Vec3, m: usize) -> (f64, f64) {
        let (dx, dz) = (t.dx as f64, t.dz as f64);
        let h = |i: usize, j: usize| t.h(i, j) as f64;
        let (mut area, mut lit) = (0.0, 0.0);
        let cell = (x[1] - x[0]) * (z[1] - z[0]) / (m * m) as f64;
        for a in 0..m {
            for b in 0..m {
                let px = x[0] + (a as f64 + 0.5) / m as f64 * (x[1] - x[0]);
                let pz = z[0] + (b as f64 + 0.5) / m as f64 * (z[1] - z[0]);
                let i = ((px / dx) as usize).min(t.cells_x() - 1);
                let j = ((pz / dz) as usize).min(t.cells_z() - 1);
                let (fx, fz) = (px / dx - i as f64, pz / dz - j as f64);
                let (gx, gz) = if fz <= fx {
                    (
                        (h(i + 1, j) - h(i, j)) / dx,
                        (h(i + 1, j + 1) - h(i + 1, j)) / dz,
                    )
                } else {
                    (
                        (h(i + 1, j + 1) - h(i, j + 1)) / dx,
                        (h(i, j + 1) - h(i, j)) / dz,
                    )
                };
                let norm = (1.0 + gx * gx + gz * gz).sqrt();
                area += norm * cell;
                let n_dot_s = (-gx * s.x as f64 + s.y as f64 - gz * s.z as f64) / norm;
                lit += n_dot_s.max(0.0) * norm * cell;
            }
        }
        (area, lit / area)
    }

    #[test]
    fn patch_areas_and_facets_match_brute_force_on_unaligned_lumels() {
        // 5×3 cells (6×4 vertices, non-square cells), slopes from flat to 3:1, under
        // 7×11 lumels whose borders cross the cells and their diagonals anywhere.
        let heights = vec![
            0.0, 0.5, 6.0, 6.2, 1.0, 0.0, //
            0.3, 2.5, 9.0, 3.0, 1.0, 4.0, //
            0.0, 0.0, 7.5, 0.5, 8.0, 2.0, //
            5.0, 0.2, 0.0, 6.0, 2.0, 9.5,
        ];
        let t = Terrain::from_heights(6, 4, 10.0, heights);
        let (w, hgt) = (7u32, 11u32);
        let areas = patch_areas(&t, w, hgt);
        let facets = PatchFacets::new(&t, w, hgt);
        let s = Vec3::new(0.45, 0.6, -0.66).normalize();
        let (su, sv) = (10.0 / w as f64, 10.0 / hgt as f64);
        for v in 0..hgt as usize {
            for u in 0..w as usize {
                let k = v * w as usize + u;
                let x = [u as f64 * su, (u + 1) as f64 * su];
                let z = [v as f64 * sv, (v + 1) as f64 * sv];
                let (area, facing) = brute_patch(&t, x, z, s, 300);
                let rel = (areas[k] - area).abs() / area;
                assert!(rel < 2e-3, "lumel ({u}, {v}): area {} vs {area}", areas[k]);
                let f = facets.facing(k, s, crate::scene::lighting::Measure::Cosine) as f64;
                assert!(
                    (f - facing).abs() < 3e-3,
                    "lumel ({u}, {v}): facing {f} vs {facing}"
                );
                let shares: f32 = facets.shares
                    [facets.offsets[k] as usize..facets.offsets[k + 1] as usize]
                    .iter()
                    .sum();
                assert!(
                    (shares - 1.0).abs() < 1e-5,
                    "lumel ({u}, {v}): shares {shares}"
                );
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pieces_share_edges_and_vertices() {
        let t = Terrain::from_heights(3, 3, 2.0, vec![0.0, 1.0, 0.0, 2.0, 0.5, 1.0, 0.0, 3.0, 1.0]);
        let shares = |x: f32, z: f32| -> Vec<f32> {
            t.surface_pieces(x, z)
                .as_slice()
                .iter()
                .map(|p| p.1)
                .collect()
        };
        assert_eq!(shares(0.7, 0.2), vec![1.0]);
        assert_eq!(shares(0.5, 0.5), vec![0.5, 0.5]); // the diagonal
        assert_eq!(shares(1.0, 0.3).len(), 2); // a cell border
                                               // The centre vertex: 6 triangles, corner angles 90, 45, 45, 90, 45, 45 degrees.
        let mut v = shares(1.0, 1.0);
        v.sort_by(f32::total_cmp);
        let want = [0.125, 0.125, 0.125, 0.125, 0.25, 0.25];
        assert_eq!(v.len(), 6);
        assert!(
            v.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-6),
            "{v:?}"
        );
        // A border vertex: renormalised over the triangles that exist.
        let s: f32 = shares(1.0, 0.0).iter().sum();
        assert!((s - 1.0).abs() < 1e-6);
        // Every piece lies on its plane at the same point.
        for p in t.surface_pieces(1.0, 1.0) {
            assert!((p.0.position.y - 0.5).abs() < 1e-6);
        }
    }

    #[test]
    fn triangles_interpolate_their_vertices_and_face_up() {
        let t = Terrain::from_heights(2, 2, 2.0, vec![0.0, 1.0, 3.0, 7.0]);
        for (x, z, y) in [
            (0.0, 0.0, 0.0),
            (2.0, 0.0, 1.0),
            (0.0, 2.0, 3.0),
            (2.0, 2.0, 7.0),
        ] {
            let s = t.surface_pieces(x, z)[0].0;
            assert!((s.position.y - y).abs() < 1e-5, "{x},{z}: {}", s.position.y);
        }
        // Midpoint of the diagonal lies on both planes.
        let lower = t.surface_pieces(1.0, 0.999)[0].0;
        let upper = t.surface_pieces(0.999, 1.0)[0].0;
        assert!((lower.position.y - 3.5).abs() < 0.01 && (upper.position.y - 3.5).abs() < 0.01);
        assert!(lower.normal.y > 0.0 && upper.normal.y > 0.0);
        // The lower triangle's normal is perpendicular to its edges.
        let e1 = Vec3::new(2.0, 1.0, 0.0);
        let e2 = Vec3::new(0.0, 6.0, 2.0);
        assert!(lower.normal.dot(e1).abs() < 1e-5 && lower.normal.dot(e2).abs() < 1e-5);
    }
}
