//! The cpu's horizon estimator under an image sky (SPEC §12, docs/skies.md): per
//! rotation and sector, the map's moments above each elevation, tabulated once a bake.
//!
//! Under a uniform sky a sector's share of A has a closed form in its horizon γ
//! ([`super::horizon::sector`]). Under a map L(φ, θ) it is
//!
//!     (1/π) ∫_sector ∫_lo^hi L · (a cos θ + b sin θ) · cos θ dθ dφ
//!
//! with N·ω = a cos θ + b sin θ taken at the sector's centre azimuth as the closed
//! form takes it (a = N's horizontal part along it, b = N_y): linear in (a, b), so two
//! moments of L per channel, M_a = ∫∫ L cos²θ and M_b = ∫∫ L sin θ cos θ, each summed
//! from θ to the zenith and tabulated at E elevations. A
//! point's sector then costs two lookups per moment, as many operations as the
//! closed form, and a constant map gives the closed form itself. (Taking a's
//! variation across the sector into the moments instead counted the sliver between
//! the tangent plane at the centre and at the sector's edges as negative light: on
//! hills at 128² the bake came out 0.27 % of E low against `reference`.)
//!
//! The radiance is taken along the sector's centre azimuth, where its horizon is
//! walked, times the sector's width: each point turns its sectors by an offset of its
//! own (`HorizonSky`'s rotations), so over the points the sum is a stratified estimate
//! of the azimuth integral of L·V with no bias. Integrating the map over the sector's
//! width instead blurs it by that width against the horizon taken at the centre (45°
//! at `draft`), a bias the offsets do not average out (small where measured:
//! canyon-dusk at 64², `draft`, 0.0110 of E in red against 0.0107). The moments are
//! integrated over elevation
//! cells of half a map row, the radiance at each cell's centre (bilinear, as the SPEC
//! reads a map) and the weights exact over the cell.

use crate::scene::image_sky::ImageSky;
use glam::Vec3;
use rayon::prelude::*;
use std::f64::consts::{FRAC_PI_2, PI, TAU};

/// Two moments (a, b) × three channels, summed from an elevation to the zenith.
type Moments = [[f32; 3]; 2];

/// The tables of every rotation's sectors.
#[derive(Debug, Clone)]
pub struct RadianceTable {
    /// Sectors n.
    n: usize,
    /// Elevation steps E: nodes θ_k = k·(π/2)/E, k = 0..=E.
    e: usize,
    /// Rotation r's sector j's node k at `((r·n + j)·(E + 1) + k)`.
    cum: Vec<Moments>,
}

impl RadianceTable {
    /// The tables for the sectors `sectors` (every rotation's (cos φ, sin φ) of its n
    /// sector centres, rotation after rotation) under `sky`.
    pub fn new(sky: &ImageSky, sectors: &[(f32, f32)], n: usize) -> Self {
        let e = sky.elevation_steps();
        let width = TAU / n as f64;
        let cum: Vec<Moments> = sectors
            .par_iter()
            .flat_map_iter(|&(c, s)| {
                let centre = (s as f64).atan2(c as f64);
                sector_table(sky, centre, width, e)
            })
            .collect();
        RadianceTable { n, e, cum }
    }

    /// E and every node's moments as floats, `((r·n + j)·(E + 1) + k)·6 + m·3 + channel`
    /// (the device's horizon sky reads them so).
    pub fn flat(&self) -> (usize, Vec<f32>) {
        let data = self.cum.iter().flatten().flatten().copied().collect();
        (self.e, data)
    }

    /// The moments of rotation `r`'s sector `j` from elevation θ (radians) to the
    /// zenith, linear between the nodes.
    #[inline]
    fn at(&self, r: usize, j: usize, theta: f64) -> [[f64; 3]; 2] {
        let base = (r * self.n + j) * (self.e + 1);
        let x = (theta / FRAC_PI_2).clamp(0.0, 1.0) * self.e as f64;
        let k = (x as usize).min(self.e - 1);
        let t = x - k as f64;
        let (a, b) = (&self.cum[base + k], &self.cum[base + k + 1]);
        let mut out = [[0.0f64; 3]; 2];
        for m in 0..2 {
            for c in 0..3 {
                out[m][c] = a[m][c] as f64 * (1.0 - t) + b[m][c] as f64 * t;
            }
        }
        out
    }

    /// E_sky for normal `nrm` from the horizons `gammas` of rotation `r`'s sectors
    /// `dirs` (terrain only): per sector, the moments between the lowest elevation the
    /// point sees (its horizon, raised to its tangent plane's) and the highest it
    /// faces, weighted by (a, b).
    pub fn share(&self, nrm: Vec3, gammas: &[f32], dirs: &[(f32, f32)], r: usize) -> [f64; 3] {
        let mut e = [0.0f64; 3];
        for (j, (&g, &(c, s))) in gammas.iter().zip(dirs).enumerate() {
            let Some((lo, hi)) = super::horizon::facing_span(nrm, c, s, g) else {
                continue;
            };
            let w = [(nrm.x * c + nrm.z * s) as f64, nrm.y as f64];
            let (top, bottom) = (self.at(r, j, lo), self.at(r, j, hi));
            for (m, wm) in w.iter().enumerate() {
                for ch in 0..3 {
                    e[ch] += wm * (top[m][ch] - bottom[m][ch]);
                }
            }
        }
        e
    }
}

/// One sector's summed moments at the E + 1 nodes: the radiance along its centre
/// azimuth `centre` (where its horizon is walked) times its `width`, elevation cells
/// between the nodes.
fn sector_table(sky: &ImageSky, centre: f64, width: f64, e: usize) -> Vec<Moments> {
    let mut cells = vec![[[0.0f64; 3]; 2]; e];
    let dtheta = FRAC_PI_2 / e as f64;
    for (k, cell) in cells.iter_mut().enumerate() {
        let (t0, t1) = (k as f64 * dtheta, (k + 1) as f64 * dtheta);
        let tm = (t0 + t1) / 2.0;
        let d = Vec3::new(
            (tm.cos() * centre.cos()) as f32,
            tm.sin() as f32,
            (tm.cos() * centre.sin()) as f32,
        );
        let l = sky.radiance(d);
        // ∫ cos²θ and ∫ sin θ cos θ over the cell's elevations.
        let jc = (t1 - t0) / 2.0 + ((2.0 * t1).sin() - (2.0 * t0).sin()) / 4.0;
        let js = (t1.sin().powi(2) - t0.sin().powi(2)) / 2.0;
        for ch in 0..3 {
            let lv = l[ch] as f64 / PI;
            cell[0][ch] += lv * width * jc;
            cell[1][ch] += lv * width * js;
        }
    }
    let mut out = vec![[[0.0f32; 3]; 2]; e + 1];
    let mut run = [[0.0f64; 3]; 2];
    for k in (0..e).rev() {
        for m in 0..2 {
            for ch in 0..3 {
                run[m][ch] += cells[k][m][ch];
            }
        }
        out[k] = run.map(|r| r.map(|v| v as f32));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cpu::horizon::{sector_directions, sky_visibility};
    use crate::scene::image_sky::{map_direction, MapLight};
    use crate::scene::sky_image::SkyImage;
    use std::path::Path;
    use std::sync::Arc;

    fn sky(w: usize, h: usize, f: impl Fn(Vec3) -> [f32; 3]) -> ImageSky {
        let mut px = Vec::new();
        for jt in 0..h {
            let j = h - 1 - jt;
            for i in 0..w {
                let d = map_direction(
                    (i as f64 + 0.5) / w as f64,
                    (j as f64 + 0.5) / h as f64,
                    (1.0, 0.0),
                );
                px.push(f(d));
            }
        }
        let image = Arc::new(SkyImage::from_pixels(Path::new("t.exr"), w, h, px).unwrap());
        ImageSky::new(
            &[MapLight {
                image,
                rotation: 0.0,
                color: [1.0; 3],
            }],
            [0.0; 3],
        )
        .unwrap()
    }

    #[test]
    fn a_constant_map_gives_the_uniform_skys_share() {
        let s = sky(128, 64, |_| [0.5, 1.0, 2.0]);
        let n = 32;
        let dirs = sector_directions(n);
        let t = RadianceTable::new(&s, &dirs, n);
        for (nrm, gamma) in [
            (Vec3::Y, 0.0f32),
            (Vec3::new(0.5, 0.8, 0.1).normalize(), 0.2),
            (Vec3::new(-0.9, 0.3, 0.0).normalize(), 0.05),
        ] {
            let g = vec![gamma; n];
            let want = sky_visibility(nrm, &g, &dirs);
            let got = t.share(nrm, &g, &dirs, 0);
            for (ch, scale) in [0.5, 1.0, 2.0].iter().enumerate() {
                assert!(
                    (got[ch] - scale * want).abs() < 2e-4 * scale,
                    "{nrm} {ch}: {} vs {}",
                    got[ch],
                    scale * want
                );
            }
        }
    }

    #[test]
    fn a_bright_side_lights_the_face_turned_to_it() {
        // Bright toward +x: a face tilted toward +x takes more than its uniform share,
        // one turned away less, and against direct summation over the map.
        let s = sky(256, 128, |d| [1.0 + 4.0 * d.x.max(0.0).powi(2), 1.0, 1.0]);
        let n = 64;
        let dirs = sector_directions(n);
        let t = RadianceTable::new(&s, &dirs, n);
        for tilt in [-50.0f32, 0.0, 50.0] {
            let nrm = Vec3::new(tilt.to_radians().sin(), tilt.to_radians().cos(), 0.0);
            let mut truth = 0.0f64;
            let (w, h) = (1024usize, 512usize);
            for j in h / 2..h {
                for i in 0..w {
                    let (u, v) = ((i as f64 + 0.5) / w as f64, (j as f64 + 0.5) / h as f64);
                    let d = map_direction(u, v, (1.0, 0.0));
                    let dw = TAU / w as f64 * (PI / h as f64) * ((v - 0.5) * PI).cos();
                    truth += s.radiance(d)[0] as f64 * nrm.dot(d).max(0.0) as f64 * dw / PI;
                }
            }
            let got = t.share(nrm, &vec![0.0; n], &dirs, 0)[0];
            assert!(
                (got - truth).abs() < 0.005 * truth,
                "{tilt}: {got} vs {truth}"
            );
            let uniform = s.open_flat[0] as f64 * (1.0 + tilt.to_radians().cos() as f64) / 2.0;
            if tilt != 0.0 {
                assert!((uniform - truth).abs() > 0.05 * truth, "control {tilt}");
            }
        }
    }
}
