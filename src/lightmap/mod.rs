//! The float RGB lightmap both bakers return, and the blur applied after a bake.

pub mod files;

/// W×H linear RGB lumels, row v = z band, column u = x band (SPEC §2).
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

    /// The lumel at column u, row v.
    pub fn get(&self, u: u32, v: u32) -> [f32; 3] {
        self.data[v as usize * self.width as usize + u as usize]
    }

    /// A separable Gaussian blur with standard deviation `sigma` lumels, edges clamped.
    /// `sigma = 0` leaves the lightmap as it is. Sequential sums in a fixed order, so
    /// the result does not depend on threads.
    pub fn blur(&mut self, sigma: f32) {
        if sigma <= 0.0 {
            return;
        }
        let radius = (3.0 * sigma).ceil() as i64;
        let mut kernel: Vec<f32> = (-radius..=radius)
            .map(|k| (-(k * k) as f32 / (2.0 * sigma * sigma)).exp())
            .collect();
        let sum: f32 = kernel.iter().sum();
        kernel.iter_mut().for_each(|w| *w /= sum);
        let (w, h) = (self.width as i64, self.height as i64);
        let pass = |src: &[[f32; 3]], horizontal: bool| -> Vec<[f32; 3]> {
            let mut out = vec![[0.0f32; 3]; src.len()];
            for y in 0..h {
                for x in 0..w {
                    let mut acc = [0.0f32; 3];
                    for (ki, kw) in kernel.iter().enumerate() {
                        let off = ki as i64 - radius;
                        let (sx, sy) = if horizontal {
                            ((x + off).clamp(0, w - 1), y)
                        } else {
                            (x, (y + off).clamp(0, h - 1))
                        };
                        let s = src[(sy * w + sx) as usize];
                        for (a, s) in acc.iter_mut().zip(s) {
                            *a += kw * s;
                        }
                    }
                    out[(y * w + x) as usize] = acc;
                }
            }
            out
        };
        let tmp = pass(&self.data, true);
        self.data = pass(&tmp, false);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
