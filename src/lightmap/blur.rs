//! The separable Gaussian blur applied after a bake (`--blur`, `[bake] blur`).

use super::Lightmap;

impl Lightmap {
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
