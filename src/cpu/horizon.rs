//! The sky by horizons: docs/lumels.md's A(p) = (1/π)∫ max(0, N·ω)·V(p, ω) dω integrated
//! exactly in elevation, with the azimuth cut into n sectors.
//!
//! Seen from a point on a heightfield, what the terrain hides along one azimuth is
//! everything below one elevation, the horizon γ (a ray that clears the terrain at some
//! elevation clears it at every higher one: the surface below it is lower still). So
//! per azimuth φ the visible sky is the elevations θ ∈ [max(γ, 0), π/2], and the
//! cosine-weighted integral over them has a closed form (see [`sector`]). The fixed
//! set of K directions instead samples both angles at once, and its error falls
//! slowly with K (mean |Δ| against K = 1024 on hills at 256²: 0.0055 at K = 32, 0.0032
//! at 64, 0.0019 at 128, 0.0011 at 256): exact elevations leave only the azimuth's
//! midpoint rule, which converges with n² where the horizon is smooth.
//!
//! The cpu baker's sky estimator without `--sky-samples` ([`super::sky`]): one walk
//! costs about three sky rays (1.1 M walks/s against 3.3 M rays/s on hills, one core),
//! so walks are made once per sky-lattice point and shared by the cells around it.
//!
//! γ is found exactly on the triangle surface: along the azimuth the surface height is
//! linear between the crossings of cell edges and cell diagonals, and (h(t) − y₀)/t is
//! monotone on each such piece, so its maximum lies at a crossing. The maximum mipmap
//! skips every node whose highest point cannot rise above the best slope found so far
//! from where the walk enters it.

use super::maxmip::MaxMip;
use crate::geometry::terrain::Terrain;
use glam::Vec3;

/// The azimuth of sector j of n, radians: sector centres, (j + ½)·2π/n.
#[inline]
pub fn azimuth(j: usize, n: usize) -> f32 {
    (j as f32 + 0.5) * std::f32::consts::TAU / n as f32
}

/// The horizon's elevation (radians, ≥ 0: the ground below the horizontal counts as
/// blocked) from `origin` along the horizontal unit direction (cos φ, sin φ) in x, z.
pub fn horizon(terrain: &Terrain, mip: &MaxMip, origin: Vec3, cos: f32, sin: f32) -> f32 {
    let best = steepest_slope(terrain, mip, origin, cos, sin);
    best.atan()
}

/// max over t > 0 of (h(origin + t·(cos, sin)) − y₀)/t, at least 0.
fn steepest_slope(terrain: &Terrain, mip: &MaxMip, origin: Vec3, cos: f32, sin: f32) -> f32 {
    let ox = origin.x * terrain.inv_dx;
    let oz = origin.z * terrain.inv_dz;
    let rx = cos * terrain.inv_dx;
    let rz = sin * terrain.inv_dz;
    let (cx, cz) = (terrain.cells_x() as i64, terrain.cells_z() as i64);
    if !(ox >= 0.0 && oz >= 0.0 && ox <= cx as f32 && oz <= cz as f32) {
        return 0.0;
    }
    let (inv_x, inv_z) = (1.0 / rx, 1.0 / rz);
    let top = mip.level_count() - 1;
    let rise_max = mip.node_max(top, 0, 0) - origin.y;
    let mut best = 0.0f32;
    let mut i0 = (ox as i64).min(cx - 1);
    let mut j0 = (oz as i64).min(cz - 1);
    let mut t = 0.0f32;
    let mut level = 0usize;
    loop {
        // Nothing farther can rise above the best slope: done.
        if rise_max <= best * t {
            return best;
        }
        let (ni, nj) = (i0 >> level, j0 >> level);
        let x0 = ni << level;
        let x1 = ((ni + 1) << level).min(cx);
        let z0 = nj << level;
        let z1 = ((nj + 1) << level).min(cz);
        let exit = |r: f32, inv: f32, lo: i64, hi: i64, o: f32| {
            if r > 0.0 {
                (hi as f32 - o) * inv
            } else if r < 0.0 {
                (lo as f32 - o) * inv
            } else {
                f32::INFINITY
            }
        };
        let tx = exit(rx, inv_x, x0, x1, ox);
        let tz = exit(rz, inv_z, z0, z1, oz);
        let t_exit = tx.min(tz).max(t);
        let rise = mip.node_max(level, ni as usize, nj as usize) - origin.y;
        if rise > best * t {
            if level > 0 {
                level -= 1;
                continue;
            }
            best = best.max(cell_slope(
                terrain,
                i0,
                j0,
                [ox, oz, rx, rz],
                origin.y,
                t,
                t_exit,
            ));
        }
        if !t_exit.is_finite() {
            return best;
        }
        if tx <= tz {
            i0 = if rx > 0.0 { x1 } else { x0 - 1 };
            j0 = ((oz + rz * t_exit) as i64).clamp(z0, z1 - 1);
        } else {
            j0 = if rz > 0.0 { z1 } else { z0 - 1 };
            i0 = ((ox + rx * t_exit) as i64).clamp(x0, x1 - 1);
        }
        if i0 < 0 || j0 < 0 || i0 >= cx || j0 >= cz {
            return best;
        }
        t = t_exit;
        level = (level + 1).min(top);
    }
}

/// The steepest slope (h − y₀)/t over the walk's stretch [t_in, t_out] through cell
/// (i, j): at its ends and where it crosses the cell's diagonal.
fn cell_slope(
    terrain: &Terrain,
    i: i64,
    j: i64,
    [ox, oz, rx, rz]: [f32; 4],
    y0: f32,
    t_in: f32,
    t_out: f32,
) -> f32 {
    let (i, j) = (i as usize, j as usize);
    let (h00, h10, h01, h11) = (
        terrain.h(i, j),
        terrain.h(i + 1, j),
        terrain.h(i, j + 1),
        terrain.h(i + 1, j + 1),
    );
    let height = |t: f32| {
        let fx = (ox + rx * t - i as f32).clamp(0.0, 1.0);
        let fz = (oz + rz * t - j as f32).clamp(0.0, 1.0);
        // The split runs from (i, j) to (i+1, j+1) (docs/lumels.md).
        if fx >= fz {
            h00 + fx * (h10 - h00) + fz * (h11 - h10)
        } else {
            h00 + fz * (h01 - h00) + fx * (h11 - h01)
        }
    };
    let slope = |t: f32| {
        if t > 1e-6 * (terrain.dx + terrain.dz) {
            (height(t) - y0) / t
        } else {
            f32::NEG_INFINITY
        }
    };
    let mut best = slope(t_in).max(slope(t_out));
    // fx − fz = 0 on the diagonal.
    let d0 = (ox - i as f32) - (oz - j as f32);
    let dr = rx - rz;
    if dr != 0.0 {
        let td = -d0 / dr;
        if td > t_in && td < t_out {
            best = best.max(slope(td));
        }
    }
    best
}

/// (1/π)·(2π/n)·∫ from θ_lo to π/2 of max(0, N·ω)·cos θ dθ for the sector at
/// azimuth (cos φ, sin φ) above elevation `gamma`: the sector's share of A.
/// With N·ω = a·cos θ + b·sin θ (a = N's horizontal part along φ, b = N.y > 0), the
/// integrand is a·cos²θ + b·sin θ·cos θ, whose antiderivative is
/// a·(θ/2 + sin 2θ/4) + b·sin²θ/2; where a < 0 the surface turns away below
/// θ₀ = atan(−a/b), so the integral starts at max(γ, θ₀).
#[inline]
pub fn sector(n: Vec3, cos: f32, sin: f32, gamma: f32, sectors: usize) -> f64 {
    let (a, b) = ((n.x * cos + n.z * sin) as f64, n.y as f64);
    let Some((lo, hi)) = facing_span(n, cos, sin, gamma) else {
        return 0.0;
    };
    let f = |t: f64| a * (t / 2.0 + (2.0 * t).sin() / 4.0) + b * t.sin().powi(2) / 2.0;
    (f(hi) - f(lo)) * 2.0 / sectors as f64
}

/// The elevations [lo, hi] of azimuth (cos φ, sin φ) that a surface of normal `n`
/// under horizon `gamma` sees and faces: from max(γ, 0, its tangent plane) to the
/// zenith, or for a face turned downward (an overhang, a mesh's underside; never the
/// terrain) to the elevation where N·ω = 0. None where that is empty.
#[inline]
pub fn facing_span(n: Vec3, cos: f32, sin: f32, gamma: f32) -> Option<(f64, f64)> {
    let (a, b) = ((n.x * cos + n.z * sin) as f64, n.y as f64);
    let lo = tangent_floor(n, cos, sin, gamma);
    let hi = if b < 0.0 {
        if a <= 0.0 {
            return None;
        }
        a.atan2(-b)
    } else {
        std::f64::consts::FRAC_PI_2
    };
    (lo < hi).then_some((lo, hi))
}

/// A(p) for normal `n` from the horizon elevations `gammas` of n sectors (terrain only).
pub fn sky_visibility(n: Vec3, gammas: &[f32], dirs: &[(f32, f32)]) -> f64 {
    gammas
        .iter()
        .zip(dirs)
        .map(|(&g, &(c, s))| sector(n, c, s, g, gammas.len()))
        .sum()
}

/// The sky-view factor (docs/gis.md) for normal `n` from the horizon elevations `gammas`
/// of n sectors (terrain only): Σ (1 − sin γ_j)/n, each γ_j raised to the tangent
/// plane's elevation in that azimuth (the facet itself hides what lies behind it; a
/// horizon walked from a point on the facet already finds it).
pub fn sky_view(n: Vec3, gammas: &[f32], dirs: &[(f32, f32)]) -> f64 {
    let k = gammas.len() as f64;
    gammas
        .iter()
        .zip(dirs)
        .map(|(&g, &(c, s))| {
            let lo = tangent_floor(n, c, s, g);
            (1.0 - lo.sin().min(1.0)) / k
        })
        .sum()
}

/// max(γ, 0, the elevation of the tangent plane of normal `n` in azimuth (c, s)).
fn tangent_floor(n: Vec3, c: f32, s: f32, gamma: f32) -> f64 {
    let (a, b) = ((n.x * c + n.z * s) as f64, n.y as f64);
    let lo = gamma.max(0.0) as f64;
    if a < 0.0 {
        lo.max((-a).atan2(b))
    } else {
        lo
    }
}

/// The sectors' (cos φ, sin φ).
pub fn sector_directions(n: usize) -> Vec<(f32, f32)> {
    (0..n)
        .map(|j| {
            let a = azimuth(j, n);
            (a.cos(), a.sin())
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn valley(beta_deg: f32) -> Terrain {
        // A long V valley along z: height = |x − c|·tan β.
        let (nx, nz) = (65, 1025);
        let size = [64.0, 1024.0];
        let tb = beta_deg.to_radians().tan();
        let heights = (0..nz)
            .flat_map(|_| (0..nx).map(move |i| (i as f32 - 32.0).abs() * tb))
            .collect();
        Terrain::from_heights_rect(nx, nz, size, heights)
    }

    #[test]
    fn open_flat_ground_sees_the_whole_sky() {
        let dirs = sector_directions(16);
        let a = sky_visibility(Vec3::Y, &[0.0; 16], &dirs);
        assert!((a - 1.0).abs() < 1e-9, "{a}");
    }

    #[test]
    fn a_tilted_face_under_an_open_sky_sees_its_view_factor() {
        // A face tilted Σ from facing up sees (1 + cos Σ)/2 of the sky when the ground
        // counts as blocked: 1 up, 0.5 a wall, 0 facing down; past Σ = 90° (a mesh's
        // overhang) N·ω turns negative at high elevations and must not count.
        let dirs = sector_directions(64);
        for tilt in [0.0f32, 60.0, 90.0, 120.0, 135.0, 180.0] {
            let t = tilt.to_radians();
            let n = Vec3::new(t.sin(), t.cos(), 0.0);
            let a = sky_visibility(n, &[0.0; 64], &dirs);
            let want = (1.0 + t.cos() as f64) / 2.0;
            assert!((a - want).abs() < 1e-3, "tilt {tilt}: {a} vs {want}");
        }
    }

    #[test]
    fn a_slope_in_a_v_valley_sees_cos_squared_beta() {
        // From a face of slope β the other face rises at β too: the visible wedge has
        // opening π − 2β. In the valley's cross-section (the valley is infinitely long,
        // so the view factor is the 2D one), the cosine-weighted share of the sky
        // between the directions at angles ψ₁ < ψ₂ from the normal is
        // (sin ψ₂ − sin ψ₁)/2; here ψ₁ = −π/2 (along the face itself, up the slope)
        // and ψ₂ = π/2 − 2β (along the far face): A = (1 + cos 2β)/2 = cos²β.
        for beta in [20.0f32, 35.0] {
            let t = valley(beta);
            let mip = MaxMip::build(&t);
            let b = beta.to_radians();
            // The face x < 32 descends toward the floor, so it faces +x.
            let n = Vec3::new(b.sin(), b.cos(), 0.0);
            // Near the floor line (x = 32): the far face's truncation at x = 64 costs
            // its horizon a factor (32 − s)/(32 + s) in slope at s cells from the floor.
            let x = 31.9;
            let p = Vec3::new(x, (32.0 - x) * b.tan(), 512.0) + n * 1e-4;
            let m = 256;
            let dirs = sector_directions(m);
            let g: Vec<f32> = dirs
                .iter()
                .map(|&(c, s)| horizon(&t, &mip, p, c, s))
                .collect();
            let a = sky_visibility(n, &g, &dirs);
            let want = (b.cos() as f64).powi(2);
            assert!((a - want).abs() < 2e-3, "β {beta}: {a} vs {want}");
            // Negative control: without horizons (open sky) the slope alone gives
            // (1 + cos β)/2, far from cos²β.
            let open = sky_visibility(n, &vec![0.0; m], &dirs);
            assert!((open - (1.0 + b.cos() as f64) / 2.0).abs() < 1e-3, "{open}");
            assert!((open - want).abs() > 0.05);
        }
    }

    #[test]
    fn the_walk_finds_the_same_horizon_as_a_dense_march() {
        let t = valley(30.0);
        let mip = MaxMip::build(&t);
        let p = Vec3::new(10.3, 22.0 * 30f32.to_radians().tan() + 0.01, 300.7);
        for j in 0..24 {
            let (c, s) = (azimuth(j, 24).cos(), azimuth(j, 24).sin());
            let fast = horizon(&t, &mip, p, c, s);
            let mut best = 0.0f32;
            let mut d = 0.01f32;
            while d < 1100.0 {
                let (x, z) = (p.x + c * d, p.z + s * d);
                if x < 0.0 || z < 0.0 || x > t.sx || z > t.sz {
                    break;
                }
                best = best.max((t.height_at(x, z) - p.y) / d);
                d += 0.01;
            }
            assert!(
                (fast - best.atan()).abs() < 2e-3,
                "sector {j}: {fast} vs {}",
                best.atan()
            );
        }
    }
}
