//! Lights (docs/lights.md) and the fixed sky-direction set (docs/lumels.md).

use super::image_sky::{ImageSky, MapLight};
use glam::Vec3;
use std::sync::Arc;

/// What a light is.
#[derive(Debug, Clone, PartialEq)]
pub enum LightKind {
    /// Sky light (`type = 1`): contributes `colour · A(p)`.
    Ambient,
    /// The sun (`type = 2`): light travelling along `travel` (unit length).
    Directional {
        /// Unit travel direction d.
        travel: Vec3,
    },
    /// The sun over a stretch of a day (`type = 4`), averaged: each time sample is a
    /// directional light of colour c/T.
    SunPath(SunPath),
    /// A lamp (`type = 3`) at `position` with `range` r: c·max(0, N·l)·V_seg·r²/(r² + d²).
    Point {
        /// Where the lamp is, q.
        position: Vec3,
        /// r: half strength at this distance.
        range: f32,
    },
    /// A sky from an equirectangular map (`type = 5`, SPEC §12): radiance L(ω) times
    /// the light's colour.
    Image(MapLight),
}

/// A lamp as the bakers use it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lamp {
    /// q.
    pub position: Vec3,
    /// Linear colour c.
    pub color: [f32; 3],
    /// r.
    pub range: f32,
}

impl Lamp {
    /// r²/(r² + d²) for d² = `d2`, as 1/(1 + d²/r²) in f64: the f32 form overflows to
    /// ∞/∞ = NaN once r² passes f32's range (`range = 1e20`), this one cannot.
    #[inline]
    pub fn falloff(&self, d2: f32) -> f32 {
        let r = self.range as f64;
        (1.0 / (1.0 + d2 as f64 / (r * r))) as f32
    }
}

/// A sun path's keys: where, which day, which hours.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SunPath {
    /// Latitude φ in degrees, north positive (−90 < φ < 90).
    pub latitude: f64,
    /// Atmospheric transmittance τ for `output = insolation` (docs/gis.md), in (0, 1].
    pub transmittance: f64,
    /// Insolation's form (`output = insolation`): each sample's colour is its beam
    /// energy I_k·(to − from)/T in Wh/m² instead of c/T.
    pub beam: bool,
    /// Day of the year n, 1–366.
    pub day: f64,
    /// Local solar time of the first sample's interval, hours.
    pub from: f64,
    /// Local solar time the samples end, hours.
    pub to: f64,
    /// Minutes between samples.
    pub step: f64,
    /// `output = radiation` (SPEC §11): the days D1–D2 (inclusive; D2 < D1 wraps through
    /// 31 December), from `days`, else (`day`, `day`) rounded.
    pub days: (u32, u32),
    /// `day_step` S: every S-th day stands for S days (radiation only).
    pub day_step: u32,
    /// The Linke turbidity of each month (`linke`: one value or twelve; radiation only).
    pub linke: [f64; 12],
}

/// The most time samples one sun path may have: a sample every second over a whole day
/// is 86,400, so a finer step is almost surely a typo (`step = 0.000001` asked for 1.4
/// billion suns and 34 GB). Each sample costs both bakers as much as a directional light.
pub const MAX_SUN_SAMPLES: usize = 86_400;

/// The sun's place at one time sample, in degrees.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolarPosition {
    /// Local solar time, hours.
    pub time: f64,
    /// Elevation α above the horizon.
    pub elevation: f64,
    /// Azimuth A from north toward east.
    pub azimuth: f64,
}

impl SunPath {
    /// T = max(1, ⌊(to − from)·60/step⌋) time samples (a float that large saturates;
    /// the scene refuses more than [`MAX_SUN_SAMPLES`]).
    pub fn sample_count(&self) -> usize {
        (((self.to - self.from) * 60.0 / self.step).floor() as i64).max(1) as usize
    }

    /// The solar position at every time sample t_k = from + (k + ½)·(to − from)/T: the
    /// one place both bakers get them from. Spread evenly over the window, so every
    /// sample lies inside it whatever the step (a step longer than the window gives one
    /// sample at its middle); where the step divides the window, every step minutes.
    pub fn positions(&self) -> Vec<SolarPosition> {
        let t = self.sample_count();
        let dt = (self.to - self.from) / t as f64;
        (0..t)
            .map(|k| solar_position(self.latitude, self.day, self.from + (k as f64 + 0.5) * dt))
            .collect()
    }

    /// The unit directions toward the sun of the samples above the horizon (α > 0).
    pub fn directions(&self) -> Vec<Vec3> {
        self.positions()
            .iter()
            .filter(|p| p.elevation > 0.0)
            .map(|p| toward_sun(p.elevation, p.azimuth))
            .collect()
    }
}

/// The solar constant, W/m².
pub const SOLAR_CONSTANT: f64 = 1361.0;

/// The beam irradiance on a plane facing the sun at elevation α (degrees) through an
/// atmosphere of transmittance τ: I = 1361 W/m² · τ^(1/sin α) (docs/gis.md); 0 at or
/// below the horizon.
pub fn beam_irradiance(transmittance: f64, elevation: f64) -> f64 {
    let s = elevation.to_radians().sin();
    if s <= 0.0 {
        return 0.0;
    }
    SOLAR_CONSTANT * transmittance.powf(1.0 / s)
}

/// The samples above the horizon of every sun path among `lights` (`--stats`
/// `sun_samples`).
pub fn sun_path_samples(lights: &[Light]) -> usize {
    lights
        .iter()
        .map(|l| match &l.kind {
            LightKind::SunPath(p) => p.directions().len(),
            _ => 0,
        })
        .sum()
}

/// Declination δ = −23.44°·cos(360°/365·(n + 10)), hour angle h = 15°·(t − 12),
/// sin α = sin φ sin δ + cos φ cos δ cos h, cos A = (sin δ − sin α sin φ)/(cos α cos φ)
/// (clamped), A = arccos(·) before noon (h ≤ 0), 360° − arccos(·) after. Degrees.
pub fn solar_position(latitude: f64, day: f64, time: f64) -> SolarPosition {
    let (phi, delta) = (
        latitude.to_radians(),
        (-23.44f64).to_radians() * (360f64.to_radians() / 365.0 * (day + 10.0)).cos(),
    );
    let h = (15.0 * (time - 12.0)).to_radians();
    let sin_a = (phi.sin() * delta.sin() + phi.cos() * delta.cos() * h.cos()).clamp(-1.0, 1.0);
    let alpha = sin_a.asin();
    let cos_az = ((delta.sin() - sin_a * phi.sin()) / (alpha.cos() * phi.cos())).clamp(-1.0, 1.0);
    let az = cos_az.acos().to_degrees();
    let az = if alpha.cos() < 1e-12 || !az.is_finite() {
        0.0
    } else if h <= 0.0 {
        az
    } else {
        360.0 - az
    };
    SolarPosition {
        time,
        elevation: alpha.to_degrees(),
        azimuth: az,
    }
}

/// The unit direction toward a sun at elevation α and azimuth A (degrees), north −z,
/// east +x: (cos α sin A, sin α, −cos α cos A). Made as the negated travel direction of
/// a directional light of pitch α and yaw A, so a one-sample sun path and that light
/// are the same light to the last bit.
pub fn toward_sun(elevation: f64, azimuth: f64) -> Vec3 {
    -travel_from_angles(elevation, azimuth)
}

/// One light of a scene.
#[derive(Debug, Clone, PartialEq)]
pub struct Light {
    /// The scene's `name` key (may be empty).
    pub name: String,
    /// Ambient or directional.
    pub kind: LightKind,
    /// Linear colour, `value / 255`.
    pub color: [f32; 3],
}

impl Light {
    /// For a directional light above the horizon, the unit direction s = −d toward it.
    pub fn toward_light(&self) -> Option<Vec3> {
        match self.kind {
            LightKind::Directional { travel } if travel.y < 0.0 => Some(-travel),
            _ => None,
        }
    }
}

/// The scene's lights as a baker uses them: the summed ambient colour (None without a
/// sky light) and each sun above the horizon as (direction toward it, colour), in the
/// scene's order. The one gathering of lights: both bakers and the preview use it.
#[derive(Debug, Clone, PartialEq)]
pub struct LightSet {
    /// Σ of the ambient lights' colours, or None without one. With an image sky,
    /// [1, 1, 1]: the sky's estimators then give its radiance-weighted light
    /// themselves (from [`LightSet::image`]), and this multiplies it by one.
    pub ambient: Option<[f32; 3]>,
    /// The image sky (every `type = 5` light with the uniform skies folded in), or
    /// None without a `type = 5` light. Its split-out suns are among `suns`.
    pub image: Option<Arc<ImageSky>>,
    /// Suns above the horizon, a directional light's and each sun-path sample's.
    pub suns: Vec<Sun>,
    /// Point lights.
    pub lamps: Vec<Lamp>,
}

/// A sun above the horizon as the bakers see it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sun {
    /// The unit direction toward it, s.
    pub toward: Vec3,
    /// Its colour: c for a directional light, c/T for a sample of a T-sample sun path.
    pub color: [f32; 3],
    /// T: the samples of the light it belongs to (1 for a directional light). A sample
    /// weighs 1/T of its light, so the bakers may spend less on each (see
    /// `cpu::adaptive::Adaptive::grid_for_sun` and `gpu::bake::plan`).
    pub of: u32,
}

impl LightSet {
    /// Gathers `lights`.
    pub fn new(lights: &[Light]) -> Self {
        let mut set = LightSet {
            ambient: None,
            image: None,
            suns: Vec::new(),
            lamps: Vec::new(),
        };
        let mut maps = Vec::new();
        for l in lights {
            match &l.kind {
                LightKind::Point { position, range } => set.lamps.push(Lamp {
                    position: *position,
                    color: l.color,
                    range: *range,
                }),
                LightKind::SunPath(path) => {
                    let t = path.sample_count();
                    let hours = (path.to - path.from) / t as f64;
                    let color = l.color.map(|c| c / t as f32);
                    set.suns
                        .extend(
                            path.positions()
                                .iter()
                                .filter(|p| p.elevation > 0.0)
                                .map(|p| Sun {
                                    toward: toward_sun(p.elevation, p.azimuth),
                                    color: match path.beam {
                                        false => color,
                                        true => {
                                            [(beam_irradiance(path.transmittance, p.elevation)
                                                * hours)
                                                as f32;
                                                3]
                                        }
                                    },
                                    of: t as u32,
                                }),
                        );
                }
                LightKind::Ambient => {
                    let a = set.ambient.get_or_insert([0.0; 3]);
                    (0..3).for_each(|c| a[c] += l.color[c]);
                }
                LightKind::Directional { .. } => {
                    if let Some(s) = l.toward_light() {
                        set.suns.push(Sun {
                            toward: s,
                            color: l.color,
                            of: 1,
                        });
                    }
                }
                LightKind::Image(m) => maps.push(m.clone()),
            }
        }
        if let Some(sky) = crate::scene::image_sky::shared(&maps, set.ambient.unwrap_or([0.0; 3])) {
            set.suns.extend(sky.suns.iter().copied());
            set.ambient = Some([1.0; 3]);
            set.image = Some(sky);
        }
        set
    }
}

/// The travel direction for `pitch` and `yaw` in degrees:
/// d = (−sin(yaw)·cos(pitch), −sin(pitch), cos(yaw)·cos(pitch)).
pub fn travel_from_angles(pitch_deg: f64, yaw_deg: f64) -> Vec3 {
    let (p, y) = (pitch_deg.to_radians(), yaw_deg.to_radians());
    Vec3::new(
        (-y.sin() * p.cos()) as f32,
        (-p.sin()) as f32,
        (y.cos() * p.cos()) as f32,
    )
}

/// The K sky directions of docs/lumels.md, uniform in solid angle over the upper hemisphere.
/// Computed in f64 so both bakers see the same f32 vectors.
pub fn sky_directions(k: u32) -> Vec<Vec3> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..k)
        .map(|i| {
            let y = 1.0 - (i as f64 + 0.5) / k as f64;
            let r = (1.0 - y * y).sqrt();
            let phi = i as f64 * golden;
            Vec3::new((r * phi.cos()) as f32, y as f32, (r * phi.sin()) as f32)
        })
        .collect()
}

/// The fixed set of K sky directions with each one's colour weight: under a uniform
/// sky of colour `ambient` docs/lumels.md's set, each `ambient` × 2/K (1/K by solid
/// angle); under an image sky its directions drawn by importance with their weights
/// ([`ImageSky::directions`]).
pub fn fixed_sky(
    ambient: [f32; 3],
    image: Option<&ImageSky>,
    k: u32,
    measure: Measure,
) -> Vec<(Vec3, [f32; 3])> {
    match image {
        Some(sky) if measure == Measure::Cosine => sky.directions(k),
        _ => {
            let w = measure.weight(k);
            sky_directions(k)
                .into_iter()
                .map(|d| (d, ambient.map(|c| c * w)))
                .collect()
        }
    }
}

/// How a sky direction counts: by its cosine with the normal (A(p), docs/lumels.md) or by
/// solid angle alone (the sky-view factor, docs/gis.md). Either way a direction behind the
/// surface's tangent plane is blocked, as the horizon of a point on a facet is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Measure {
    /// max(0, N·ω), directions weighted 2/K: A(p).
    #[default]
    Cosine,
    /// [N·ω > 0], directions weighted 1/K: the fraction of the hemisphere's solid
    /// angle seen.
    SolidAngle,
}

impl Measure {
    /// A direction at cosine `cos` with the normal, before its weight.
    #[inline]
    pub fn facing(self, cos: f32) -> f32 {
        match self {
            Measure::Cosine => cos.max(0.0),
            Measure::SolidAngle => (cos > 0.0) as u8 as f32,
        }
    }

    /// One of K fixed directions' weight: 2/K for A, 1/K for the solid angle.
    pub fn weight(self, k: u32) -> f32 {
        match self {
            Measure::Cosine => sky_weight(k),
            Measure::SolidAngle if k == 0 => 0.0,
            Measure::SolidAngle => 1.0 / k as f32,
        }
    }
}

/// The weight of one sky direction in A(p): 2/K.
pub fn sky_weight(k: u32) -> f32 {
    if k == 0 {
        0.0
    } else {
        2.0 / k as f32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn angles_follow_the_spec() {
        let d = travel_from_angles(90.0, 0.0);
        assert!((d - Vec3::new(0.0, -1.0, 0.0)).length() < 1e-6);
        let d = travel_from_angles(0.0, 0.0);
        assert!((d - Vec3::Z).length() < 1e-6);
        let d = travel_from_angles(0.0, 90.0);
        assert!((d - Vec3::new(-1.0, 0.0, 0.0)).length() < 1e-6);
    }

    #[test]
    fn sky_set_gives_unit_visibility_on_flat_ground() {
        for k in [1, 7, 32, 256] {
            let dirs = sky_directions(k);
            let a: f32 = dirs.iter().map(|d| d.y.max(0.0)).sum::<f32>() * sky_weight(k);
            assert!((a - 1.0).abs() < 1e-5, "k={k} a={a}");
            assert!(dirs
                .iter()
                .all(|d| d.y > 0.0 && (d.length() - 1.0).abs() < 1e-5));
        }
    }

    fn declination(day: f64) -> f64 {
        -23.44 * (360f64.to_radians() / 365.0 * (day + 10.0)).cos()
    }

    #[test]
    fn solar_noon_and_sunrise_match_the_textbook_formulas() {
        for (lat, day) in [
            (0.0, 80.0),
            (47.4, 172.0),
            (-33.9, 172.0),
            (60.2, 355.0),
            (35.0, 1.0),
            (-70.0, 20.0),
        ] {
            let delta = declination(day);
            // Solar noon: α = 90° − |φ − δ|, due south (A = 180°) north of the sun.
            let noon = solar_position(lat, day, 12.0);
            assert!(
                (noon.elevation - (90.0 - (lat - delta).abs())).abs() < 1e-9,
                "{lat} {day}: {noon:?}"
            );
            if lat > delta {
                assert!((noon.azimuth - 180.0).abs() < 1e-3, "{noon:?}");
            }
            // Sunrise and sunset at hour angle ±arccos(−tan φ tan δ): α = 0 there.
            let x = -lat.to_radians().tan() * delta.to_radians().tan();
            if x.abs() < 1.0 {
                let h0 = x.acos().to_degrees();
                for t in [12.0 - h0 / 15.0, 12.0 + h0 / 15.0] {
                    let p = solar_position(lat, day, t);
                    assert!(p.elevation.abs() < 1e-6, "{lat} {day} t={t}: {p:?}");
                }
                // Morning sun in the east half, afternoon in the west half.
                assert!(solar_position(lat, day, 12.0 - h0 / 30.0).azimuth < 180.0);
                assert!(solar_position(lat, day, 12.0 + h0 / 30.0).azimuth > 180.0);
            }
        }
        // North of the tropic at the June solstice the sun rises north of east.
        let morning = solar_position(47.4, 172.0, 5.5);
        assert!(
            morning.elevation > 0.0 && morning.azimuth < 90.0,
            "{morning:?}"
        );
    }

    #[test]
    fn sun_path_samples_sit_mid_step_and_only_count_above_the_horizon() {
        let path = SunPath {
            latitude: 47.4,
            transmittance: 0.7,
            beam: false,
            day: 172.0,
            from: 0.0,
            to: 24.0,
            step: 60.0,
            days: (172, 172),
            day_step: 1,
            linke: [3.0; 12],
        };
        assert_eq!(path.sample_count(), 24);
        let pos = path.positions();
        assert_eq!(pos[0].time, 0.5);
        assert_eq!(pos[23].time, 23.5);
        let up = pos.iter().filter(|p| p.elevation > 0.0).count();
        assert_eq!(path.directions().len(), up);
        assert!(
            (14..=18).contains(&up),
            "{up} daylight hours at 47° N in June"
        );
        // North is −z and east +x: the noon sun (south, high) has s.z > 0 and s.x ≈ 0.
        let noon = toward_sun(solar_position(47.4, 172.0, 12.0).elevation, 180.0);
        assert!(noon.z > 0.0 && noon.x.abs() < 1e-6 && noon.y > 0.9);
        let east = toward_sun(10.0, 90.0);
        assert!(east.x > 0.9);
        // T = max(1, ⌊(to − from)·60/step⌋).
        let short = SunPath {
            from: 12.0,
            to: 12.1,
            ..path
        };
        assert_eq!(short.sample_count(), 1);
        // Each sample a sun of colour c/T in the light set.
        let light = Light {
            name: String::new(),
            kind: LightKind::SunPath(path),
            color: [0.48, 0.24, 0.0],
        };
        let set = LightSet::new(&[light]);
        assert_eq!(set.suns.len(), up);
        assert!(set
            .suns
            .iter()
            .all(|s| s.color == [0.02, 0.01, 0.0] && s.of == 24));
    }
}
