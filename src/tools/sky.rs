//! `lumel sky`: the Preetham, Shirley & Smits (1999) clear sky ("A Practical Analytic
//! Model for Daylight", SIGGRAPH 99, appendix A.2) as an equirectangular map in the
//! orientation of `[light] type = 5` (SPEC §12), in the scale and colours of Blender
//! 3.4's Sky Texture in Preetham mode: luminance 0.06 × the paper's Y (kcd/m²), the
//! paper's chromaticities x, y through CIE xyY and XYZ to linear sRGB (Rec. 709
//! primaries, D65), negative channels clamped to 0. The sun disc is left out (give it
//! as a `type = 2` light) and the ground (below the horizon) is black.

use glam::DVec3;

/// The turbidities the model is fitted over (the paper's figures run 2 to 10).
pub const TURBIDITY: std::ops::RangeInclusive<f64> = 2.0..=10.0;

/// The Perez distribution's five coefficients A–E of one quantity (Y, x or y) as
/// linear functions of the turbidity T: `[slope, intercept]` each (the paper's
/// appendix A.2).
type Perez = [[f64; 2]; 5];

const PEREZ_Y: Perez = [
    [0.1787, -1.4630],
    [-0.3554, 0.4275],
    [-0.0227, 5.3251],
    [0.1206, -2.5771],
    [-0.0670, 0.3703],
];
const PEREZ_X: Perez = [
    [-0.0193, -0.2592],
    [-0.0665, 0.0008],
    [-0.0004, 0.2125],
    [-0.0641, -0.8989],
    [-0.0033, 0.0452],
];
const PEREZ_SMALL_Y: Perez = [
    [-0.0167, -0.2608],
    [-0.0950, 0.0092],
    [-0.0079, 0.2102],
    [-0.0441, -1.6537],
    [-0.0109, 0.0529],
];

/// The zenith chromaticities' matrices: x_z = [T², T, 1] · M · [θs³, θs², θs, 1]ᵀ.
const ZENITH_X: [[f64; 4]; 3] = [
    [0.00166, -0.00375, 0.00209, 0.0],
    [-0.02903, 0.06377, -0.03202, 0.00394],
    [0.11693, -0.21196, 0.06052, 0.25886],
];
const ZENITH_Y: [[f64; 4]; 3] = [
    [0.00275, -0.00610, 0.00317, 0.0],
    [-0.04214, 0.08970, -0.04153, 0.00516],
    [0.15346, -0.26756, 0.06670, 0.26688],
];

/// Blender's scale: its radiance is 0.06 × the paper's luminance in kcd/m².
pub const BLENDER_SCALE: f64 = 0.06;

/// The zenith luminance Y_z in kcd/m² for turbidity `t` and the sun `theta_s` radians
/// from the zenith: (4.0453 T − 4.9710) tan χ − 0.2155 T + 2.4192, χ = (4/9 − T/120)(π − 2θs).
pub fn zenith_luminance(t: f64, theta_s: f64) -> f64 {
    let chi = (4.0 / 9.0 - t / 120.0) * (std::f64::consts::PI - 2.0 * theta_s);
    (4.0453 * t - 4.9710) * chi.tan() - 0.2155 * t + 2.4192
}

fn zenith_chromaticity(m: &[[f64; 4]; 3], t: f64, theta_s: f64) -> f64 {
    let th = [theta_s.powi(3), theta_s.powi(2), theta_s, 1.0];
    let tt = [t * t, t, 1.0];
    (0..3)
        .map(|r| tt[r] * (0..4).map(|c| m[r][c] * th[c]).sum::<f64>())
        .sum()
}

/// F(θ, γ) = (1 + A e^{B / cos θ}) (1 + C e^{Dγ} + E cos² γ).
fn perez(k: &[f64; 5], cos_theta: f64, gamma: f64) -> f64 {
    let [a, b, c, d, e] = *k;
    (1.0 + a * (b / cos_theta).exp()) * (1.0 + c * (d * gamma).exp() + e * gamma.cos().powi(2))
}

/// One clear sky: the turbidity's Perez coefficients and the zenith values, each
/// already divided by F(0, θs) so that a direction's value is `zenith · F(θ, γ)`.
#[derive(Debug, Clone)]
pub struct Preetham {
    /// Unit direction toward the sun (y up).
    sun: DVec3,
    /// Per quantity (Y, x, y): the coefficients A–E.
    coefficients: [[f64; 5]; 3],
    /// Per quantity: its zenith value over F(0, θs) (Y in Blender's scale).
    zenith: [f64; 3],
}

impl Preetham {
    /// The sky for turbidity `t` (in [`TURBIDITY`]) and a sun toward `sun` (a unit
    /// vector at or above the horizon).
    pub fn new(t: f64, sun: DVec3) -> Self {
        let sun = sun.normalize();
        let theta_s = sun.y.clamp(0.0, 1.0).acos();
        let coefficients = [PEREZ_Y, PEREZ_X, PEREZ_SMALL_Y].map(|p| p.map(|[m, c]| m * t + c));
        let at_zenith = [
            BLENDER_SCALE * zenith_luminance(t, theta_s),
            zenith_chromaticity(&ZENITH_X, t, theta_s),
            zenith_chromaticity(&ZENITH_Y, t, theta_s),
        ];
        let zenith = [0, 1, 2].map(|q| at_zenith[q] / perez(&coefficients[q], 1.0, theta_s));
        Preetham {
            sun,
            coefficients,
            zenith,
        }
    }

    /// The sky's CIE (Y, x, y) toward unit direction `d` above the horizon.
    pub fn yxy(&self, d: DVec3) -> [f64; 3] {
        let cos_theta = d.y.max(1e-6);
        let gamma = d.dot(self.sun).clamp(-1.0, 1.0).acos();
        [0, 1, 2].map(|q| self.zenith[q] * perez(&self.coefficients[q], cos_theta, gamma))
    }

    /// Linear sRGB radiance toward unit direction `d`: 0 below the horizon.
    pub fn radiance(&self, d: DVec3) -> [f32; 3] {
        if d.y <= 0.0 {
            return [0.0; 3];
        }
        let [big_y, x, y] = self.yxy(d);
        xyy_to_linear_srgb(x, y, big_y)
    }

    /// The sky as a `width` × `width`/2 equirectangular map, rows from the top (the
    /// zenith's row first), in `[light] type = 5`'s orientation (SPEC §12): pixel (i, j)
    /// looks at azimuth atan2(z, x) = 2π(0.5 − u) and elevation π(v − 0.5), u = (i + ½)/W
    /// from the left, v = 1 − (j + ½)/H from the top.
    pub fn map(&self, width: u32) -> Vec<[f32; 3]> {
        let height = (width / 2).max(1);
        let mut out = Vec::with_capacity((width * height) as usize);
        for j in 0..height {
            for i in 0..width {
                out.push(self.radiance(direction(i, j, width, height)));
            }
        }
        out
    }
}

/// The unit direction pixel (i, j) of a W×H map looks along ([`Preetham::map`]).
pub fn direction(i: u32, j: u32, width: u32, height: u32) -> DVec3 {
    let u = (i as f64 + 0.5) / width as f64;
    let v = 1.0 - (j as f64 + 0.5) / height as f64;
    let azimuth = std::f64::consts::TAU * (0.5 - u);
    let elevation = std::f64::consts::PI * (v - 0.5);
    DVec3::new(
        elevation.cos() * azimuth.cos(),
        elevation.sin(),
        elevation.cos() * azimuth.sin(),
    )
}

/// CIE xyY → XYZ → linear sRGB (IEC 61966-2-1's matrix), negatives clamped to 0.
pub fn xyy_to_linear_srgb(x: f64, y: f64, big_y: f64) -> [f32; 3] {
    if y <= 0.0 {
        return [0.0; 3];
    }
    let (cx, cy, cz) = (x * big_y / y, big_y, (1.0 - x - y) * big_y / y);
    let r = 3.2404542 * cx - 1.5371385 * cy - 0.4985314 * cz;
    let g = -0.9692660 * cx + 1.8760108 * cy + 0.0415560 * cz;
    let b = 0.0556434 * cx - 0.2040259 * cy + 1.0572252 * cz;
    [r, g, b].map(|c| c.max(0.0) as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_zenith_is_the_papers_and_the_sun_side_is_brighter() {
        let sun = DVec3::new(0.0, 30f64.to_radians().sin(), 30f64.to_radians().cos());
        let sky = Preetham::new(3.0, sun);
        let [y, _, _] = sky.yxy(DVec3::Y);
        let want = BLENDER_SCALE * zenith_luminance(3.0, 60f64.to_radians());
        assert!((y - want).abs() < 1e-12 * want, "{y} {want}");
        // Toward the sun at 10° elevation against away from it.
        let toward = sky.yxy(DVec3::new(0.0, 0.17, 0.98).normalize())[0];
        let away = sky.yxy(DVec3::new(0.0, 0.17, -0.98).normalize())[0];
        assert!(toward > 2.0 * away, "{toward} {away}");
    }

    #[test]
    fn the_white_point_is_white() {
        // D65 (x 0.3127, y 0.3290) at Y = 1 is (1, 1, 1) in linear sRGB.
        let rgb = xyy_to_linear_srgb(0.3127, 0.3290, 1.0);
        for c in rgb {
            assert!((c - 1.0).abs() < 2e-3, "{rgb:?}");
        }
    }

    #[test]
    fn map_pixels_look_where_the_spec_says() {
        // The centre column looks along +x, a quarter from the left along +z, the top
        // row up.
        let (w, h) = (400, 200);
        let d = direction(w / 2, h / 2, w, h);
        assert!(d.x > 0.99, "{d}");
        let d = direction(w / 4, h / 2, w, h);
        assert!(d.z > 0.99, "{d}");
        assert!(direction(0, 0, w, h).y > 0.99);
        assert!(direction(0, h - 1, w, h).y < -0.99);
    }
}
