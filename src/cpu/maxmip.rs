//! A maximum mipmap over the terrain's cells and the any-hit ray walk through it
//! (Tevs, Ihrke, Seidel 2008, "Maximum Mipmaps for Fast, Accurate, and Scalable
//! Dynamic Height Field Rendering").

use crate::geometry::terrain::Terrain;
use glam::Vec3;

/// Level 0 holds each cell's highest vertex; each further level halves both sides
/// (rounding up) and holds the maximum of its up to four children, down to one node.
#[derive(Debug, Clone)]
pub struct MaxMip {
    /// Every level's maxima, row-major, level 0 first.
    maxima: Vec<f32>,
    /// Where each level starts in `maxima`.
    offsets: Vec<usize>,
    /// Nodes along x per level.
    widths: Vec<usize>,
}

/// A slack, in cell units, that keeps a ray through a shared edge or corner from
/// slipping between neighbouring cells and triangles.
const EDGE_SLACK: f32 = 1e-4;

impl MaxMip {
    /// Builds the pyramid for `terrain`.
    pub fn build(terrain: &Terrain) -> Self {
        let (cx, cz) = (terrain.cells_x(), terrain.cells_z());
        let mut maxima = Vec::with_capacity(cx * cz * 4 / 3 + 8);
        for j in 0..cz {
            for i in 0..cx {
                maxima.push(
                    terrain
                        .h(i, j)
                        .max(terrain.h(i + 1, j))
                        .max(terrain.h(i, j + 1))
                        .max(terrain.h(i + 1, j + 1)),
                );
            }
        }
        let (mut offsets, mut widths) = (vec![0], vec![cx]);
        let (mut w, mut h) = (cx, cz);
        while w > 1 || h > 1 {
            let (nw, nh) = (w.div_ceil(2), h.div_ceil(2));
            let prev = *offsets.last().expect("level 0 exists");
            let start = maxima.len();
            maxima.resize(start + nw * nh, f32::NEG_INFINITY);
            for j in 0..h {
                for i in 0..w {
                    let v = maxima[prev + j * w + i];
                    let n = &mut maxima[start + (j / 2) * nw + i / 2];
                    *n = n.max(v);
                }
            }
            offsets.push(start);
            widths.push(nw);
            (w, h) = (nw, nh);
        }
        MaxMip {
            maxima,
            offsets,
            widths,
        }
    }

    /// Every level's maxima (level 0 first) and each level's (offset into them, nodes
    /// along x): the pyramid as the device's horizon walk reads it.
    pub fn levels(&self) -> (&[f32], Vec<[u32; 2]>) {
        let levels = self
            .offsets
            .iter()
            .zip(&self.widths)
            .map(|(&o, &w)| [o as u32, w as u32])
            .collect();
        (&self.maxima, levels)
    }

    /// Number of levels (level 0 = cells; the last has one node).
    pub fn level_count(&self) -> usize {
        self.offsets.len()
    }

    /// The maximum stored for node (i, j) of `level`.
    #[inline]
    pub fn node_max(&self, level: usize, i: usize, j: usize) -> f32 {
        self.maxima[self.offsets[level] + j * self.widths[level] + i]
    }

    /// True when the ray `origin + t·dir`, t > 0, hits the terrain surface.
    ///
    /// The walk of Tevs et al.: the ray steps through the nodes it crosses, at the
    /// coarsest level whose node it stays above; where it dips below a node's maximum
    /// it descends, and at level 0 it is intersected exactly with the cell's two
    /// triangles. After each node it passes it climbs one level again (climbing only
    /// where the step crossed a parent's boundary measured no faster here: `lumel
    /// profile scenes/hills.ini --backends cpu --runs 5`).
    pub fn occluded(&self, terrain: &Terrain, origin: Vec3, dir: Vec3) -> bool {
        self.occluded_within(terrain, origin, dir, f32::INFINITY)
    }

    /// As [`MaxMip::occluded`] for the segment t ∈ (0, `t_max`] (a lamp's shadow ray,
    /// `dir` unit length, `t_max` the distance to the lamp): nothing beyond counts.
    pub fn occluded_within(&self, terrain: &Terrain, origin: Vec3, dir: Vec3, t_max: f32) -> bool {
        self.first_hit_within(terrain, origin, dir, t_max).is_some()
    }

    /// The nearest t in (0, ∞) where the ray meets the terrain (a bounce's gather ray):
    /// the walk visits cells in the ray's order, so the first cell with a hit holds
    /// the nearest one.
    pub fn first_hit(&self, terrain: &Terrain, origin: Vec3, dir: Vec3) -> Option<f32> {
        self.first_hit_within(terrain, origin, dir, f32::INFINITY)
    }

    /// The walk itself, for t in (0, `t_max`]: the first hit's t.
    fn first_hit_within(
        &self,
        terrain: &Terrain,
        origin: Vec3,
        dir: Vec3,
        t_max: f32,
    ) -> Option<f32> {
        // Cell units along x and z, so node bounds are integers.
        let ox = origin.x * terrain.inv_dx;
        let oz = origin.z * terrain.inv_dz;
        let rx = dir.x * terrain.inv_dx;
        let rz = dir.z * terrain.inv_dz;
        let inv_x = 1.0 / rx;
        let inv_z = 1.0 / rz;
        let (cx, cz) = (terrain.cells_x() as i64, terrain.cells_z() as i64);
        let top = self.level_count() - 1;
        let global_max = self.node_max(top, 0, 0);
        if !(ox >= 0.0 && oz >= 0.0 && ox <= cx as f32 && oz <= cz as f32) {
            return None;
        }
        let mut i0 = (ox as i64).min(cx - 1);
        let mut j0 = (oz as i64).min(cz - 1);
        let mut t = 0.0f32;
        let mut level = 0usize;
        loop {
            let (ni, nj) = (i0 >> level, j0 >> level);
            let x0 = ni << level;
            let x1 = ((ni + 1) << level).min(cx);
            let z0 = nj << level;
            let z1 = ((nj + 1) << level).min(cz);
            let tx = if rx > 0.0 {
                (x1 as f32 - ox) * inv_x
            } else if rx < 0.0 {
                (x0 as f32 - ox) * inv_x
            } else {
                f32::INFINITY
            };
            let tz = if rz > 0.0 {
                (z1 as f32 - oz) * inv_z
            } else if rz < 0.0 {
                (z0 as f32 - oz) * inv_z
            } else {
                f32::INFINITY
            };
            let t_exit = tx.min(tz).max(t);
            let y_low = origin.y + dir.y * if dir.y >= 0.0 { t } else { t_exit };
            if y_low <= self.node_max(level, ni as usize, nj as usize) {
                if level > 0 {
                    level -= 1;
                    continue;
                }
                let t_out = t_exit.min(t_max);
                if let Some(hit) = hits_cell(
                    terrain,
                    i0 as usize,
                    j0 as usize,
                    origin,
                    dir,
                    t,
                    t_out,
                    t_max,
                ) {
                    return Some(hit);
                }
            }
            if !t_exit.is_finite() || t_exit >= t_max {
                return None;
            }
            // Step into the neighbour across the face the ray leaves by; the other
            // index comes from the exit point, clamped into this node (truncation is
            // floor here: a negative value is clamped to z0 ≥ 0 anyway).
            if tx <= tz {
                i0 = if rx > 0.0 { x1 } else { x0 - 1 };
                j0 = ((oz + rz * t_exit) as i64).clamp(z0, z1 - 1);
            } else {
                j0 = if rz > 0.0 { z1 } else { z0 - 1 };
                i0 = ((ox + rx * t_exit) as i64).clamp(x0, x1 - 1);
            }
            if i0 < 0 || j0 < 0 || i0 >= cx || j0 >= cz {
                return None;
            }
            t = t_exit;
            if dir.y > 0.0 && origin.y + dir.y * t > global_max {
                return None;
            }
            level = (level + 1).min(top);
        }
    }
}

/// Exact ray test against the two triangles of cell (i, j) for t in (0, ∞) and near
/// the cell's interval [t_in, t_out]: the nearer hit's t.
#[inline]
#[allow(clippy::too_many_arguments)]
fn hits_cell(
    terrain: &Terrain,
    i: usize,
    j: usize,
    origin: Vec3,
    dir: Vec3,
    t_in: f32,
    t_out: f32,
    t_max: f32,
) -> Option<f32> {
    let x0 = i as f32 * terrain.dx;
    let z0 = j as f32 * terrain.dz;
    let lx = origin.x - x0;
    let lz = origin.z - z0;
    let mut best = None;
    for (k, p) in terrain.cell_planes(i, j).iter().enumerate() {
        let denom = dir.y - p.gx * dir.x - p.gz * dir.z;
        if denom == 0.0 {
            continue;
        }
        let t = (p.base + p.gx * lx + p.gz * lz - origin.y) / denom;
        if t.is_nan() || t <= 0.0 || t < t_in - 1e-3 || t > t_out + 1e-3 || t >= t_max {
            continue;
        }
        let fx = (lx + dir.x * t) * terrain.inv_dx;
        let fz = (lz + dir.z * t) * terrain.inv_dz;
        let inside_cell = (-EDGE_SLACK..=1.0 + EDGE_SLACK).contains(&fx)
            && (-EDGE_SLACK..=1.0 + EDGE_SLACK).contains(&fz);
        let inside_half = if k == 0 {
            fz <= fx + EDGE_SLACK
        } else {
            fz + EDGE_SLACK >= fx
        };
        if inside_cell && inside_half {
            best = Some(best.map_or(t, |b: f32| b.min(t)));
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Brute force: every triangle of every cell.
    fn brute(t: &Terrain, o: Vec3, d: Vec3) -> bool {
        (0..t.cells_z()).any(|j| {
            (0..t.cells_x())
                .any(|i| hits_cell(t, i, j, o, d, f32::MIN, f32::MAX, f32::INFINITY).is_some())
        })
    }

    #[test]
    fn pyramid_reaches_one_node_and_holds_maxima() {
        let heights: Vec<f32> = (0..7 * 5).map(|k| ((k * 37) % 11) as f32).collect();
        let t = Terrain::from_heights(7, 5, 10.0, heights.clone());
        let m = MaxMip::build(&t);
        let top = m.level_count() - 1;
        assert_eq!(m.maxima.len() - m.offsets[top], 1);
        let global = heights.iter().cloned().fold(f32::MIN, f32::max);
        assert_eq!(m.node_max(top, 0, 0), global);
    }

    #[test]
    fn walk_agrees_with_brute_force() {
        let n = 23;
        let heights: Vec<f32> = (0..n * n)
            .map(|k| {
                let (i, j) = ((k % n) as f32, (k / n) as f32);
                3.0 * (i * 0.7).sin() * (j * 0.45).cos() + 0.2 * ((k * 7919) % 13) as f32
            })
            .collect();
        let t = Terrain::from_heights(n, n, 44.0, heights);
        let m = MaxMip::build(&t);
        let mut disagreements = 0;
        let mut hits = 0;
        for k in 0..4000u32 {
            let f = |s: u32| {
                ((k.wrapping_mul(2654435761).wrapping_add(s * 40503)) % 10007) as f32 / 10007.0
            };
            let o = Vec3::new(f(1) * 44.0, 2.0 + f(2) * 4.0, f(3) * 44.0);
            let d = Vec3::new(f(4) - 0.5, f(5) * 0.6 - 0.2, f(6) - 0.5).normalize();
            let a = m.occluded(&t, o, d);
            hits += a as u32;
            if a != brute(&t, o, d) {
                disagreements += 1;
            }
        }
        assert!(hits > 200 && hits < 3800, "hits {hits}");
        assert_eq!(disagreements, 0);
    }

    /// The walk's first hit against the terrain's own cell-by-cell walk (a different
    /// traversal and triangle test): the same t wherever both hit.
    #[test]
    fn first_hit_is_the_nearest() {
        let n = 31;
        let heights: Vec<f32> = (0..n * n)
            .map(|k| {
                let (i, j) = ((k % n) as f32, (k / n) as f32);
                4.0 * (i * 0.5).sin() * (j * 0.35).cos() + 0.3 * ((k * 7919) % 13) as f32
            })
            .collect();
        let t = Terrain::from_heights(n, n, 60.0, heights);
        let m = MaxMip::build(&t);
        let (mut both, mut far) = (0, 0);
        for k in 0..3000u32 {
            let f = |s: u32| {
                ((k.wrapping_mul(2654435761).wrapping_add(s * 40503)) % 10007) as f32 / 10007.0
            };
            let o = Vec3::new(f(1) * 60.0, 3.0 + f(2) * 4.0, f(3) * 60.0);
            let d = Vec3::new(f(4) - 0.5, f(5) * 0.5 - 0.35, f(6) - 0.5).normalize();
            match (m.first_hit(&t, o, d), t.first_hit(o, d)) {
                (Some(a), Some(b)) => {
                    both += 1;
                    assert!(
                        (a - b).abs() < 1e-3 * b.max(1.0),
                        "{a} vs {b} from {o} along {d}"
                    );
                    // A ray that crosses a ridge first must not report a later valley.
                    far += (b > 20.0) as u32;
                }
                (None, None) => {}
                (a, b) => panic!("walk {a:?}, cell walk {b:?} from {o} along {d}"),
            }
        }
        assert!(both > 1000 && far > 50, "{both} hits, {far} far");
    }

    /// An oracle that shares nothing with the walk: every terrain triangle, built from
    /// the vertices, through the one ray–triangle test; `slack` widens (or, negative,
    /// shrinks) each triangle.
    fn oracle(t: &Terrain, o: Vec3, d: Vec3, slack: f32) -> bool {
        (0..t.cells_z()).any(|j| {
            (0..t.cells_x()).any(|i| {
                let v = |a, b| t.vertex(a, b);
                let lower = [v(i, j), v(i + 1, j), v(i + 1, j + 1)];
                let upper = [v(i, j), v(i + 1, j + 1), v(i, j + 1)];
                [lower, upper].into_iter().any(|tri| {
                    crate::geometry::triangle::ray_triangle(o, d, tri, slack)
                        .is_some_and(|t| t > 1e-4)
                })
            })
        })
    }

    #[test]
    fn walk_agrees_with_an_independent_triangle_oracle_on_hard_rays() {
        // Non-square cells, steep and flat parts.
        let (nx, nz) = (19, 13);
        let heights: Vec<f32> = (0..nx * nz)
            .map(|k| {
                let (i, j) = ((k % nx) as f32, (k / nx) as f32);
                4.0 * (i * 0.6).sin() * (j * 0.8).cos() + if i > 12.0 { 3.0 } else { 0.0 }
            })
            .collect();
        let t = Terrain::from_heights(nx, nz, 30.0, heights);
        let m = MaxMip::build(&t);
        let mut rays: Vec<(Vec3, Vec3)> = Vec::new();
        let mut seed = 12345u32;
        let mut rnd = || {
            seed = seed.wrapping_mul(1664525).wrapping_add(1013904223);
            (seed >> 8) as f32 / (1 << 24) as f32
        };
        for k in 0..3000 {
            let (x, z) = (rnd() * 30.0, rnd() * 30.0);
            let o = Vec3::new(x, t.height_at(x, z) + 0.05 + rnd() * 3.0, z);
            let d = match k % 6 {
                // Axis-parallel, horizontal: zero x or z components.
                0 => [Vec3::X, -Vec3::X, Vec3::Z, -Vec3::Z][k / 6 % 4],
                // Grazing: a thousandth up or down.
                1 => Vec3::new(rnd() - 0.5, (rnd() - 0.5) * 2e-3, rnd() - 0.5).normalize(),
                // In an axis plane.
                2 => Vec3::new(0.0, rnd() - 0.3, rnd() - 0.5).normalize(),
                3 => Vec3::new(rnd() - 0.5, rnd() - 0.3, 0.0).normalize(),
                // Straight up and down.
                4 => [Vec3::Y, -Vec3::Y][k / 6 % 2],
                _ => Vec3::new(rnd() - 0.5, rnd() - 0.4, rnd() - 0.5).normalize(),
            };
            rays.push((o, d));
        }
        let (mut hits, mut checked) = (0, 0);
        for (o, d) in rays {
            let (wide, narrow) = (oracle(&t, o, d, 1e-4), oracle(&t, o, d, -1e-4));
            if wide != narrow {
                continue; // through an edge within rounding: either answer is right
            }
            checked += 1;
            hits += wide as u32;
            assert_eq!(m.occluded(&t, o, d), wide, "ray {o} → {d}");
        }
        assert!(checked > 2900, "{checked} rays decided");
        assert!(
            hits > 300 && hits < checked - 300,
            "hits {hits} of {checked}"
        );
        // Straight down always hits, straight up never does.
        let o = Vec3::new(7.3, 20.0, 4.1);
        assert!(m.occluded(&t, o, -Vec3::Y) && !m.occluded(&t, o, Vec3::Y));
    }
}
