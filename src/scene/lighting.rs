//! Lights (SPEC §3) and the fixed sky-direction set (SPEC §4).

use glam::Vec3;

/// What a light is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LightKind {
    /// Sky light (`type = 1`): contributes `colour · A(p)`.
    Ambient,
    /// The sun (`type = 2`): light travelling along `travel` (unit length).
    Directional {
        /// Unit travel direction d.
        travel: Vec3,
    },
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
    /// Σ of the ambient lights' colours, or None without one.
    pub ambient: Option<[f32; 3]>,
    /// Suns above the horizon: (unit direction toward the sun, colour).
    pub suns: Vec<(Vec3, [f32; 3])>,
}

impl LightSet {
    /// Gathers `lights`.
    pub fn new(lights: &[Light]) -> Self {
        let mut set = LightSet {
            ambient: None,
            suns: Vec::new(),
        };
        for l in lights {
            match l.kind {
                LightKind::Ambient => {
                    let a = set.ambient.get_or_insert([0.0; 3]);
                    (0..3).for_each(|c| a[c] += l.color[c]);
                }
                LightKind::Directional { .. } => {
                    if let Some(s) = l.toward_light() {
                        set.suns.push((s, l.color));
                    }
                }
            }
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

/// The K sky directions of SPEC §4, uniform in solid angle over the upper hemisphere.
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
}
