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
        let (w, h) = (self.width as usize, self.height as usize);
        let pass = |src: &[[f32; 3]], horizontal: bool| -> Vec<[f32; 3]> {
            let n = if horizontal { w } else { h };
            let k = Kernel::new(sigma, n);
            let mut out = vec![[0.0f32; 3]; src.len()];
            for y in 0..h {
                for x in 0..w {
                    let (at, line) = if horizontal { (x, y) } else { (y, x) };
                    let sample = |i: usize| {
                        if horizontal {
                            src[line * w + i]
                        } else {
                            src[i * w + line]
                        }
                    };
                    out[y * w + x] = k.apply(at, n, sample);
                }
            }
            out
        };
        let tmp = pass(&self.data, true);
        self.data = pass(&tmp, false);
    }
}

/// A normalised Gaussian of radius ceil(3σ), truncated to the taps that can reach a
/// distinct sample of a line of `n` (|k| < n): every tap beyond lands on an edge sample
/// whatever the position, so their weights are summed once into `tail`. The cost of a
/// blur is then at most 2n − 1 taps a lumel, whatever σ (`blur = 1e9` on 256² runs like
/// σ ≈ 85); below n/3 the kernel is the plain one, tap for tap.
struct Kernel {
    radius: i64,
    taps: Vec<f32>,
    /// The normalised weight of all taps beyond ±(n − 1), on each side.
    tail: f32,
}

impl Kernel {
    fn new(sigma: f32, n: usize) -> Self {
        let full = (3.0 * sigma as f64).ceil() as i64;
        let radius = full.min(n as i64 - 1).max(0);
        let weight = |k: i64| (-(k * k) as f32 / (2.0 * sigma * sigma)).exp();
        let mut taps: Vec<f32> = (-radius..=radius).map(weight).collect();
        let tail = if full > radius {
            tail_sum(sigma as f64, radius + 1, full) as f32
        } else {
            0.0
        };
        let sum: f32 = taps.iter().sum::<f32>() + 2.0 * tail;
        taps.iter_mut().for_each(|t| *t /= sum);
        Kernel {
            radius,
            taps,
            tail: tail / sum,
        }
    }

    /// The blurred value at `at` of a line of `n` samples, edges clamped.
    fn apply(&self, at: usize, n: usize, sample: impl Fn(usize) -> [f32; 3]) -> [f32; 3] {
        let mut acc = [0.0f32; 3];
        let last = n as i64 - 1;
        for (ki, kw) in self.taps.iter().enumerate() {
            let i = (at as i64 + ki as i64 - self.radius).clamp(0, last);
            for (a, s) in acc.iter_mut().zip(sample(i as usize)) {
                *a += kw * s;
            }
        }
        if self.tail > 0.0 {
            for (a, (s0, s1)) in acc
                .iter_mut()
                .zip(sample(0).into_iter().zip(sample(last as usize)))
            {
                *a += self.tail * (s0 + s1);
            }
        }
        acc
    }
}

/// Σ_{k = from}^{to} exp(−k²/2σ²): summed directly up to a million terms, else by
/// Euler–Maclaurin (the integral, half the end terms, the first derivative term), which
/// for σ that large is exact to far below f32's precision.
fn tail_sum(sigma: f64, from: i64, to: i64) -> f64 {
    let f = |k: f64| (-(k * k) / (2.0 * sigma * sigma)).exp();
    if to - from < 1_000_000 {
        return (from..=to).map(|k| f(k as f64)).sum();
    }
    let (a, b) = (from as f64, to as f64);
    let erf_part =
        |x: f64| sigma * (std::f64::consts::PI / 2.0).sqrt() * libm_erf(x / (sigma * 2f64.sqrt()));
    let integral = erf_part(b) - erf_part(a);
    let df = |k: f64| -k / (sigma * sigma) * f(k);
    integral + (f(a) + f(b)) / 2.0 + (df(b) - df(a)) / 12.0
}

/// erf(x) (std has none): the Maclaurin series for |x| < 3, erfc's asymptotic expansion
/// beyond.
fn libm_erf(x: f64) -> f64 {
    if x < 0.0 {
        return -libm_erf(-x);
    }
    if x < 3.0 {
        // erf x = 2/√π Σ (−1)^n x^(2n+1) / (n! (2n+1))
        let (mut term, mut sum, mut n) = (x, x, 0.0);
        while term.abs() > 1e-17 * sum.abs() {
            n += 1.0;
            term *= -x * x / n;
            sum += term / (2.0 * n + 1.0);
        }
        sum * 2.0 / std::f64::consts::PI.sqrt()
    } else {
        // erfc x ≈ e^(−x²)/(x√π) (1 − 1/(2x²) + 3/(4x⁴) − 15/(8x⁶))
        let x2 = x * x;
        let s = 1.0 - 1.0 / (2.0 * x2) + 3.0 / (4.0 * x2 * x2) - 15.0 / (8.0 * x2 * x2 * x2);
        1.0 - (-x2).exp() / (x * std::f64::consts::PI.sqrt()) * s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn erf_matches_known_values() {
        for (x, want) in [
            (0.0, 0.0),
            (0.5, 0.520_499_877_8),
            (1.0, 0.842_700_792_9),
            (2.0, 0.995_322_265),
            (3.5, 0.999_999_256_9),
        ] {
            assert!(
                (libm_erf(x) - want).abs() < 1e-9,
                "erf({x}) = {}",
                libm_erf(x)
            );
        }
    }

    #[test]
    fn tail_sums_agree_between_direct_and_euler_maclaurin() {
        let sigma = 4.0e5;
        let direct: f64 = (10..=1_500_000i64)
            .map(|k| (-((k * k) as f64) / (2.0 * sigma * sigma)).exp())
            .sum();
        let em = {
            // Force the Euler–Maclaurin branch on the same range.
            let f = |k: f64| (-(k * k) / (2.0 * sigma * sigma)).exp();
            let e = |x: f64| {
                sigma * (std::f64::consts::PI / 2.0).sqrt() * libm_erf(x / (sigma * 2f64.sqrt()))
            };
            let df = |k: f64| -k / (sigma * sigma) * f(k);
            e(1.5e6) - e(10.0) + (f(10.0) + f(1.5e6)) / 2.0 + (df(1.5e6) - df(10.0)) / 12.0
        };
        assert!((direct - em).abs() / direct < 1e-9, "{direct} vs {em}");
        assert_eq!(tail_sum(sigma, 10, 1_500_000), em);
    }

    #[test]
    fn a_huge_sigma_is_fast_and_flattens_to_the_mean() {
        let data: Vec<[f32; 3]> = (0..64 * 48)
            .map(|k| [k as f32, 0.5, (k % 7) as f32])
            .collect();
        let mut lm = Lightmap {
            width: 64,
            height: 48,
            data,
        };
        let t = std::time::Instant::now();
        lm.blur(1e9);
        assert!(t.elapsed().as_secs_f64() < 5.0);
        // With σ far beyond the map every tap but the edges' tails is equal: all lumels
        // become (nearly) the same value, and a constant channel stays constant.
        let (lo, hi) = lm
            .data
            .iter()
            .fold((f32::MAX, f32::MIN), |(l, h), p| (l.min(p[0]), h.max(p[0])));
        assert!(hi - lo < 1e-3 * hi, "{lo}..{hi}");
        assert!(lm.data.iter().all(|p| (p[1] - 0.5).abs() < 1e-5));
    }

    #[test]
    fn a_small_sigma_is_the_plain_kernel() {
        // σ = 1 on a 16-wide line: radius 3 < 15, no tail; the centre weight is the
        // normalised exp(0).
        let k = Kernel::new(1.0, 16);
        assert_eq!(k.radius, 3);
        assert_eq!(k.tail, 0.0);
        let s: f32 = (-3..=3).map(|k: i32| (-(k * k) as f32 / 2.0).exp()).sum();
        assert!((k.taps[3] - 1.0 / s).abs() < 1e-7);
    }
}
