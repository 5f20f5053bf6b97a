//! A radiation bake's time samples (SPEC §11): every `type = 4` light's days, each day's
//! samples t_k = from + (k + ½)·Δ, the sun where r.sun puts it, each sample above the
//! geometric horizon weighted Δ hours times the days it stands for.

use super::model::{self, SampleSky, SunAt};
use crate::scene::lighting::{Light, LightKind, SunPath};
use glam::{DVec3, Vec3};

/// The days of the non-leap months, for a monthly `linke`.
const MONTH_DAYS: [u32; 12] = [31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31];

/// The month (0–11) of day `n` of a non-leap year (366 counts as December).
pub fn month_of(day: u32) -> usize {
    let mut end = 0;
    for (m, d) in MONTH_DAYS.iter().enumerate() {
        end += d;
        if day <= end {
            return m;
        }
    }
    11
}

/// One time sample of the period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Where the sun is.
    pub sun: SunAt,
    /// The unit vector toward it.
    pub toward: Vec3,
    /// The unit horizontal vector toward it (its azimuth in lumel's frame).
    pub horizontal: DVec3,
    /// Hours it weighs: Δ times the days it stands for.
    pub hours: f64,
    /// What the diffuse needs (G0, h0, D_hc).
    pub sky: SampleSky,
    /// The sea-level air mass m0 (times exp(−z/8434.5) at height z).
    pub air_mass: f64,
    /// The Linke turbidity of its day.
    pub linke: f64,
}

impl Sample {
    /// Its azimuth φ in the x, z plane (radians from +x toward +z, in [0, 2π)), the
    /// angle the horizon sectors use.
    pub fn phi(&self) -> f64 {
        self.horizontal
            .z
            .atan2(self.horizontal.x)
            .rem_euclid(std::f64::consts::TAU)
    }

    /// The beam transmittance at height `z` metres.
    #[inline]
    pub fn kb(&self, z: f64) -> f64 {
        model::beam_transmittance(self.linke, self.air_mass, z)
    }
}

/// The days a sun path stands for, each with its weight in days: D1…D2 (wrapping through
/// 31 December when D2 < D1), every S-th day standing for S days, the last for what
/// remains.
pub fn days(path: &SunPath) -> Vec<(u32, f64)> {
    let (first, last) = path.days;
    let count = if last >= first {
        last - first + 1
    } else {
        365 - first + 1 + last
    };
    let step = path.day_step.max(1);
    (0..count)
        .step_by(step as usize)
        .map(|i| {
            let day = (first - 1 + i) % 365 + 1;
            (day, step.min(count - i) as f64)
        })
        .collect()
}

/// Every sample of every sun path among `lights` with the sun above the horizon.
pub fn samples(lights: &[Light]) -> Vec<Sample> {
    let mut out = Vec::new();
    for l in lights {
        let LightKind::SunPath(path) = &l.kind else {
            continue;
        };
        let dt = path.step / 60.0;
        let k = ((path.to - path.from) / dt + 1e-9).floor() as usize;
        for (day, weight) in days(path) {
            let g0 = model::extraterrestrial(day);
            let linke = path.linke[month_of(day)];
            for i in 0..k {
                let sun = model::sun_at(path.latitude, day, path.from + (i as f64 + 0.5) * dt);
                if sun.altitude <= 0.0 {
                    continue;
                }
                let sin_h0 = sun.altitude.sin();
                let (se, ce) = sun.azimuth.sin_cos();
                out.push(Sample {
                    sun,
                    toward: sun.toward(),
                    horizontal: DVec3::new(se, 0.0, -ce),
                    hours: dt * weight,
                    sky: SampleSky {
                        g0,
                        h0: sun.altitude,
                        sin_h0,
                        dh: model::diffuse_horizontal(g0, linke, sin_h0),
                    },
                    air_mass: model::air_mass(sun.altitude),
                    linke,
                });
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn path(days: (u32, u32), day_step: u32) -> SunPath {
        SunPath {
            latitude: 40.0,
            transmittance: 0.7,
            beam: false,
            day: days.0 as f64,
            from: 0.0,
            to: 24.0,
            step: 15.0,
            days,
            day_step,
            linke: [3.0; 12],
        }
    }

    #[test]
    fn days_wrap_and_steps_stand_for_what_remains() {
        let d = days(&path((360, 5), 1));
        assert_eq!(d.len(), 11);
        assert_eq!(d[5], (365, 1.0));
        assert_eq!(d[6], (1, 1.0));
        let d = days(&path((1, 365), 30));
        assert_eq!(d.len(), 13);
        assert_eq!(d[12], (361, 5.0));
        assert_eq!(d.iter().map(|x| x.1).sum::<f64>(), 365.0);
        assert_eq!(month_of(31), 0);
        assert_eq!(month_of(32), 1);
        assert_eq!(month_of(365), 11);
    }

    #[test]
    fn a_day_of_samples_sits_mid_step() {
        let s = samples(&[Light {
            name: String::new(),
            kind: LightKind::SunPath(path((172, 172), 1)),
            color: [1.0; 3],
        }]);
        // 40° N in June: about 14.9 hours of sun, 15-minute samples.
        let hours: f64 = s.iter().map(|x| x.hours).sum();
        assert!((14.5..15.3).contains(&hours), "{hours}");
        assert!(s.iter().all(|x| x.sun.altitude > 0.0));
    }
}
