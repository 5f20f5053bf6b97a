//! The float RGB lightmap both bakers return; `blur` is the Gaussian applied after a
//! bake, [`files`] reads and writes it.

pub mod bands;
mod blur;
pub mod files;
pub mod geotiff;
pub mod meta;
pub mod output;
pub mod part;
pub mod region;

/// W×H linear RGB lumels, row v = z band, column u = x band (docs/lumels.md).
#[derive(Debug, Clone, PartialEq)]
pub struct Lightmap {
    /// Lumels along x.
    pub width: u32,
    /// Lumels along z.
    pub height: u32,
    /// Row-major linear RGB values.
    pub data: Vec<[f32; 3]>,
}

impl Lightmap {
    /// A lightmap filled with `value`.
    pub fn filled(width: u32, height: u32, value: [f32; 3]) -> Self {
        Lightmap {
            width,
            height,
            data: vec![value; width as usize * height as usize],
        }
    }

    /// Refuses a lightmap holding NaN or an infinity: no input may put one there, so
    /// one is a bug in lumel (exit 1), and nothing is written.
    pub fn check_finite(&self) -> crate::Result<()> {
        let bad = self
            .data
            .iter()
            .filter(|p| !p.iter().all(|c| c.is_finite()))
            .count();
        match self.first_non_finite() {
            None => Ok(()),
            Some((u, v, _)) => Err(crate::Error::Internal(format!(
                "the lightmap holds {bad} non-finite lumels (the first at u = {u}, v = {v}); nothing written"
            ))),
        }
    }

    /// The first lumel holding a NaN or an infinity, as (u, v, its value).
    pub fn first_non_finite(&self) -> Option<(u32, u32, [f32; 3])> {
        let i = self
            .data
            .iter()
            .position(|p| !p.iter().all(|c| c.is_finite()))?;
        let w = self.width.max(1) as usize;
        Some(((i % w) as u32, (i / w) as u32, self.data[i]))
    }

    /// The lumel at column u, row v.
    pub fn get(&self, u: u32, v: u32) -> [f32; 3] {
        self.data[v as usize * self.width as usize + u as usize]
    }

    /// Each `f[0]`×`f[1]` block of lumels as one, weighted by `areas` (one per lumel,
    /// row-major): a lumel's mean over its patch from the means over its parts.
    pub fn area_mean(&self, areas: &[f64], f: [u32; 2]) -> Lightmap {
        let (w, h) = (self.width / f[0], self.height / f[1]);
        let mut data = Vec::with_capacity(w as usize * h as usize);
        for v in 0..h {
            for u in 0..w {
                let (mut sum, mut area) = ([0.0f64; 3], 0.0f64);
                for j in v * f[1]..(v + 1) * f[1] {
                    for i in u * f[0]..(u + 1) * f[0] {
                        let k = j as usize * self.width as usize + i as usize;
                        area += areas[k];
                        for (s, e) in sum.iter_mut().zip(self.data[k]) {
                            *s += e as f64 * areas[k];
                        }
                    }
                }
                data.push(sum.map(|s| (s / area.max(f64::MIN_POSITIVE)) as f32));
            }
        }
        Lightmap {
            width: w,
            height: h,
            data,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn area_mean_weights_each_part_by_its_area() {
        let lm = Lightmap {
            width: 4,
            height: 2,
            data: (0..8).map(|k| [k as f32, 1.0, 0.0]).collect(),
        };
        let areas = [1.0, 3.0, 1.0, 1.0, 0.0, 4.0, 2.0, 2.0];
        let m = lm.area_mean(&areas, [2, 2]);
        assert_eq!((m.width, m.height), (2, 1));
        // (0·1 + 1·3 + 4·0 + 5·4) / 8 and (2·1 + 3·1 + 6·2 + 7·2) / 6.
        assert_eq!(m.data[0], [23.0 / 8.0, 1.0, 0.0]);
        assert!((m.data[1][0] - 31.0 / 6.0).abs() < 1e-6 && m.data[1][1] == 1.0);
    }

    #[test]
    fn blur_keeps_constants_and_mass() {
        let mut c = Lightmap::filled(9, 7, [0.3, 0.5, 0.7]);
        c.blur(1.5);
        assert!(c
            .data
            .iter()
            .all(|p| (p[0] - 0.3).abs() < 1e-5 && (p[2] - 0.7).abs() < 1e-5));
        let mut d = Lightmap::filled(31, 31, [0.0; 3]);
        d.data[15 * 31 + 15] = [1.0; 3];
        d.blur(2.0);
        let total: f32 = d.data.iter().map(|p| p[0]).sum();
        assert!((total - 1.0).abs() < 1e-4);
        // The centre of a σ = 2 Gaussian: 1/(2πσ²).
        assert!((d.get(15, 15)[0] - 1.0 / (8.0 * std::f32::consts::PI)).abs() < 2e-3);
    }
}
