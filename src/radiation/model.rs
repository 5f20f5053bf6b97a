//! r.sun's clear-sky model (GRASS 8.2 `raster/r.sun`; Šúri & Hofierka 2004, the ESRA
//! model), written from its manual and `rsunlib.c` (SPEC §11; docs/gis.md): the solar
//! geometry, the beam through the Linke turbidity with Kasten's Rayleigh optical
//! thickness and the refraction-corrected, elevation-corrected air mass, the diffuse on
//! inclined surfaces by Muneer's model and the ground-reflected part.
//!
//! Every function is per point and per time sample; [`super::period`] walks the
//! samples, the bakers say which samples a point sees.

use glam::Vec3;
use std::f64::consts::{PI, TAU};

/// r.sun's solar constant, W/m².
pub const SOLAR_CONSTANT: f64 = 1367.0;

/// The scale height of r.sun's air-mass elevation correction exp(−z/8434.5), metres.
pub const SCALE_HEIGHT: f64 = 8434.5;

/// r.sun's `N` of Muneer's model for a shadowed surface.
const MUNEER_SHADOWED: f64 = 0.252271;

/// The solar altitude (radians) below which r.sun's sunlit diffuse takes its low-sun form.
const LOW_SUN: f64 = 0.1;

/// The declination δ of day `n` (radians), r.sun's: asin(0.3978·sin(d − 1.4 + 0.0355·sin(d −
/// 0.0489))) with d = 2π·n/365.25 (r.sun keeps it negated; this is the true sign).
pub fn declination(day: u32) -> f64 {
    let d = TAU * day as f64 / 365.25;
    (0.3978 * (d - 1.4 + 0.0355 * (d - 0.0489).sin()).sin()).asin()
}

/// The extraterrestrial irradiance normal to the beam on day `n`, W/m²: 1367·(1 +
/// 0.03344·cos(2π·n/365.25 − 0.048869)), r.sun's eccentricity correction.
pub fn extraterrestrial(day: u32) -> f64 {
    SOLAR_CONSTANT * (1.0 + 0.03344 * (TAU * day as f64 / 365.25 - 0.048869).cos())
}

/// The sun at one time sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SunAt {
    /// Solar altitude h0, radians (may be ≤ 0).
    pub altitude: f64,
    /// Compass azimuth, radians from north toward east, in [0, 2π).
    pub azimuth: f64,
}

impl SunAt {
    /// The unit vector toward the sun in lumel's frame (north −z, east +x, up +y).
    pub fn toward(&self) -> Vec3 {
        let (sa, ca) = self.altitude.sin_cos();
        let (sz, cz) = self.azimuth.sin_cos();
        Vec3::new((ca * sz) as f32, sa as f32, (-ca * cz) as f32)
    }
}

/// The sun at latitude φ (degrees) on day `n` at true solar time `t` (hours), as r.sun
/// computes it: hour angle T = (t − 12)·15°, sin h0 = cos φ cos δ cos T + sin φ sin δ, the
/// azimuth from the horizontal components (east −cos δ sin T, north cos φ sin δ − sin φ cos δ
/// cos T).
pub fn sun_at(latitude: f64, day: u32, t: f64) -> SunAt {
    let (sp, cp) = latitude.to_radians().sin_cos();
    let (sd, cd) = declination(day).sin_cos();
    let (st, ct) = ((t - 12.0) * PI / 12.0).sin_cos();
    let sin_h = (cp * cd * ct + sp * sd).clamp(-1.0, 1.0);
    let east = -cd * st;
    let north = cp * sd - sp * cd * ct;
    let azimuth = if east.hypot(north) > 1e-12 {
        east.atan2(north).rem_euclid(TAU)
    } else {
        0.0
    };
    SunAt {
        altitude: sin_h.asin(),
        azimuth,
    }
}

/// The relative optical air mass at sea level for solar altitude h0 (radians), corrected
/// for refraction (Kasten & Young's form as r.sun writes it); multiply by exp(−z/8434.5).
pub fn air_mass(h0: f64) -> f64 {
    let refraction =
        0.061359 * (0.1594 + h0 * (1.123 + 0.065656 * h0)) / (1.0 + h0 * (28.9344 + 277.3971 * h0));
    let h = h0 + refraction;
    1.0 / (h.sin() + 0.50572 * (h.to_degrees() + 6.07995).powf(-1.6364))
}

/// Kasten's Rayleigh optical thickness δR at air mass m, r.sun's two branches.
pub fn rayleigh(m: f64) -> f64 {
    if m <= 20.0 {
        1.0 / (6.6296 + m * (1.7513 + m * (-0.1202 + m * (0.0065 - m * 0.00013))))
    } else {
        1.0 / (10.4 + 0.718 * m)
    }
}

/// The beam transmittance exp(−0.8662·T_LK·m·δR(m)) for the sea-level air mass `m0` at
/// a point `z` metres high: B0c = G0 · this (the beam normal to the sun).
pub fn beam_transmittance(linke: f64, m0: f64, z: f64) -> f64 {
    let m = m0 * (-z / SCALE_HEIGHT).exp();
    (-0.8662 * linke * m * rayleigh(m)).exp()
}

/// The diffuse irradiance on a horizontal surface, W/m²: G0·T_n(T_LK)·F_d(h0) with
/// r.sun's transmission function and diffuse angular function (the air mass plays no part).
pub fn diffuse_horizontal(g0: f64, linke: f64, sin_h0: f64) -> f64 {
    let tn = -0.015843 + linke * (0.030543 + 0.0003797 * linke);
    let a1b = 0.26463 + linke * (-0.061581 + 0.0031408 * linke);
    let a1 = if a1b * tn < 0.0022 { 0.0022 / tn } else { a1b };
    let a2 = 2.04020 + linke * (0.018945 - 0.011161 * linke);
    let a3 = -1.3025 + linke * (0.039231 + 0.0085079 * linke);
    g0 * tn * (a1 + a2 * sin_h0 + a3 * sin_h0 * sin_h0)
}

/// A surface's slope as Muneer's model reads it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Slope {
    /// cos γN = N.y.
    pub cos: f64,
    /// sin γN.
    pub sin: f64,
    /// r_sky = (1 + cos γN)/2.
    pub r_sky: f64,
    /// F_g = sin γN − γN·cos γN − π·sin²(γN/2).
    pub fg: f64,
    /// Whether r.sun takes it for a plane (slope 0: diffuse = the horizontal's, nothing
    /// reflected).
    pub plane: bool,
}

impl Slope {
    /// The slope of a surface of unit normal `n` (n.y > 0 for the terrain).
    pub fn of(n: Vec3) -> Slope {
        let cos = (n.y as f64).clamp(-1.0, 1.0);
        let sin = ((n.x as f64).powi(2) + (n.z as f64).powi(2))
            .sqrt()
            .min(1.0);
        let g = sin.atan2(cos);
        Slope {
            cos,
            sin,
            r_sky: (1.0 + cos) / 2.0,
            fg: sin - g * cos - PI * (0.5 * g).sin().powi(2),
            plane: g < 1e-9,
        }
    }
}

/// One time sample's radiation at one point, W/m² (multiply by its hours for Wh/m²).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Irradiance {
    /// Beam on the surface.
    pub beam: f64,
    /// Diffuse on the surface (open sky: before the obstruction factor).
    pub diffuse: f64,
    /// Ground-reflected.
    pub reflected: f64,
}

/// What r.sun's `drad` needs of one sample besides the surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampleSky {
    /// G0, the day's extraterrestrial normal irradiance.
    pub g0: f64,
    /// Solar altitude h0 (radians, > 0).
    pub h0: f64,
    /// sin h0.
    pub sin_h0: f64,
    /// D_hc, the horizontal diffuse.
    pub dh: f64,
}

/// The point's irradiance from one sample as r.sun's `brad`/`drad` give it: `lit` when
/// the point sees the sun (r.sun's `!isShadow`), `cos_i` = N·s (its `sh`), `kb` the beam
/// transmittance at the point's height, `along` = the normal's horizontal part along the
/// sun's azimuth (sin γN·cos(A − aspect)), `albedo` the ground's.
pub fn irradiance(
    s: &SampleSky,
    slope: &Slope,
    lit: bool,
    cos_i: f64,
    kb: f64,
    along: f64,
    albedo: f64,
) -> Irradiance {
    let sunlit = lit && cos_i > 0.0;
    let bh = if sunlit { s.g0 * kb * s.sin_h0 } else { 0.0 };
    if slope.plane {
        return Irradiance {
            beam: bh,
            diffuse: s.dh,
            reflected: 0.0,
        };
    }
    let fx = if !sunlit {
        slope.r_sky + slope.fg * MUNEER_SHADOWED
    } else {
        let n = 0.00263 - kb * (0.712 + 0.6883 * kb);
        let base = (n * slope.fg + slope.r_sky) * (1.0 - kb);
        if s.h0 >= LOW_SUN {
            base + kb * cos_i / s.sin_h0
        } else {
            base + kb * along / (0.1 - 0.008 * s.h0)
        }
    };
    Irradiance {
        beam: if sunlit { s.g0 * kb * cos_i } else { 0.0 },
        diffuse: s.dh * fx,
        reflected: albedo * (bh + s.dh) * (1.0 - slope.cos) / 2.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn declination_and_sun_follow_r_sun() {
        // Solstices and equinoxes: δ near ±23.4° and 0.
        assert!((declination(172).to_degrees() - 23.44).abs() < 0.1);
        assert!((declination(355).to_degrees() + 23.44).abs() < 0.1);
        assert!(declination(80).to_degrees().abs() < 0.6);
        // Noon: h0 = 90° − |φ − δ|, due south north of the sun.
        let noon = sun_at(47.0, 172, 12.0);
        let d = declination(172).to_degrees();
        assert!((noon.altitude.to_degrees() - (90.0 - (47.0 - d).abs())).abs() < 1e-9);
        assert!((noon.azimuth.to_degrees() - 180.0).abs() < 1e-6);
        // Morning in the east, afternoon in the west; toward() agrees with the frame.
        let am = sun_at(47.0, 172, 8.0);
        assert!(am.azimuth < PI && am.toward().x > 0.0);
        let pm = sun_at(47.0, 172, 16.0);
        assert!(pm.azimuth > PI && pm.toward().x < 0.0);
        assert!(noon.toward().z > 0.0, "the noon sun lies south, +z");
        // Perihelion in January: G0 largest then.
        assert!(extraterrestrial(3) > 1410.0 && extraterrestrial(185) < 1325.0);
    }

    #[test]
    fn a_plane_and_its_limit_agree() {
        let s = SampleSky {
            g0: 1360.0,
            h0: 0.8,
            sin_h0: 0.8f64.sin(),
            dh: 100.0,
        };
        let kb = beam_transmittance(3.0, air_mass(0.8), 0.0);
        let flat = irradiance(&s, &Slope::of(Vec3::Y), true, s.sin_h0, kb, 0.0, 0.2);
        let n = Vec3::new(1e-4, 1.0, 0.0).normalize();
        let tilt = irradiance(&s, &Slope::of(n), true, s.sin_h0, kb, 0.0, 0.2);
        assert!(
            (flat.diffuse - tilt.diffuse).abs() < 1e-2,
            "{flat:?} {tilt:?}"
        );
        assert!((flat.beam - tilt.beam).abs() < 1e-6);
        // Higher ground sees more beam.
        assert!(beam_transmittance(3.0, 2.0, 1000.0) > beam_transmittance(3.0, 2.0, 0.0));
    }
}
