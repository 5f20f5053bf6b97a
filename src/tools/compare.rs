//! Differences between two lightmaps (docs/command-line.md `compare`, docs/quality.md bounds).

use crate::error::{Error, Result};
use crate::lightmap::Lightmap;
use serde::Serialize;

/// docs/quality.md: the largest mean |Δ| allowed between the bakers.
pub const AGREEMENT_MAE: f64 = 0.01;
/// docs/quality.md: the largest 99th-percentile |Δ| allowed between the bakers.
pub const AGREEMENT_P99: f64 = 0.08;

/// Difference statistics over a set of values (1.0 = full scale).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Stats {
    /// Mean |Δ|.
    pub mae: f64,
    /// Root mean square of Δ.
    pub rmse: f64,
    /// Peak signal-to-noise ratio in dB against a peak of 1.0 (infinite when equal:
    /// written as null in JSON).
    pub psnr: Option<f64>,
    /// Largest |Δ|.
    pub max: f64,
    /// 99th percentile of |Δ| (nearest rank).
    pub p99: f64,
    /// Share of values with |Δ| > 1/255.
    pub frac_over_1_255: f64,
    /// Share of values with |Δ| > 0.02.
    pub frac_over_0_02: f64,
    /// Values where either side is NaN or infinite: left out of every statistic above,
    /// counted here, and failing every bound.
    pub non_finite: u64,
}

/// Statistics over all channels and per channel.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Metrics {
    /// Over every lumel and channel.
    #[serde(flatten)]
    pub all: Stats,
    /// Red, green, blue.
    pub channels: [Stats; 3],
}

fn stats(all: Vec<f64>) -> Stats {
    let total = all.len();
    let mut d: Vec<f64> = all.into_iter().filter(|x| x.is_finite()).collect();
    let non_finite = (total - d.len()) as u64;
    let n = d.len().max(1) as f64;
    let sum: f64 = d.iter().sum();
    let sq: f64 = d.iter().map(|x| x * x).sum();
    let over = |t: f64| d.iter().filter(|&&x| x > t).count() as f64 / n;
    let (f1, f2) = (over(1.0 / 255.0), over(0.02));
    d.sort_by(|a, b| a.total_cmp(b));
    let rank = ((0.99 * d.len() as f64).ceil() as usize).clamp(1, d.len().max(1));
    let rmse = (sq / n).sqrt();
    Stats {
        mae: sum / n,
        rmse,
        psnr: (rmse > 0.0).then(|| -20.0 * rmse.log10()),
        max: d.last().copied().unwrap_or(0.0),
        p99: d.get(rank - 1).copied().unwrap_or(0.0),
        frac_over_1_255: f1,
        frac_over_0_02: f2,
        non_finite,
    }
}

/// Compares two lightmaps of the same size; `a_name`/`b_name` name them in errors.
pub fn compare(a: &Lightmap, b: &Lightmap, a_name: &str, b_name: &str) -> Result<Metrics> {
    if (a.width, a.height) != (b.width, b.height) {
        return Err(Error::input(
            b_name,
            0,
            format!(
                "is {}x{} but {a_name} is {}x{}; expected lightmaps of the same size",
                b.width, b.height, a.width, a.height
            ),
        ));
    }
    let diffs = |c: Option<usize>| -> Vec<f64> {
        a.data
            .iter()
            .zip(&b.data)
            .flat_map(|(p, q)| {
                (0..3)
                    .filter(move |k| c.is_none_or(|c| c == *k))
                    .map(move |k| match (p[k] as f64, q[k] as f64) {
                        (x, y) if x.is_finite() && y.is_finite() => (x - y).abs(),
                        _ => f64::NAN,
                    })
            })
            .collect()
    };
    Ok(Metrics {
        all: stats(diffs(None)),
        channels: [0, 1, 2].map(|c| stats(diffs(Some(c)))),
    })
}

/// Per lumel, the largest |Δ| over the channels.
pub fn abs_diff_map(a: &Lightmap, b: &Lightmap) -> Vec<f32> {
    a.data
        .iter()
        .zip(&b.data)
        .map(|(p, q)| (0..3).map(|k| (p[k] - q[k]).abs()).fold(0.0, f32::max))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_differences_give_exact_metrics() {
        let a = Lightmap::filled(10, 10, [0.2, 0.4, 0.6]);
        let m = compare(&a, &a, "a", "a").unwrap();
        assert_eq!(m.all.mae, 0.0);
        assert_eq!(m.all.psnr, None);
        let mut b = a.clone();
        b.data[7] = [0.7, 0.4, 0.6];
        let m = compare(&a, &b, "a", "b").unwrap();
        assert!((m.all.mae - 0.5 / 300.0).abs() < 1e-7);
        assert!((m.all.max - 0.5).abs() < 1e-6);
        // One value in 300 (or 100 for red) lies above the nearest-rank 99th percentile.
        assert_eq!(m.all.p99, 0.0);
        assert_eq!(m.channels[0].p99, 0.0);
        assert!((m.channels[0].mae - 0.005).abs() < 1e-7 && m.channels[1].max == 0.0);
        // Two off lumels in red: rank 99 of 100 now holds one of them.
        b.data[8] = [0.7, 0.4, 0.6];
        let m = compare(&a, &b, "a", "b").unwrap();
        assert!((m.channels[0].p99 - 0.5).abs() < 1e-6);
        assert!((m.all.frac_over_0_02 - 2.0 / 300.0).abs() < 1e-12);
        let c = Lightmap::filled(10, 10, [0.21, 0.41, 0.61]);
        let m = compare(&a, &c, "a", "c").unwrap();
        assert!((m.all.mae - 0.01).abs() < 1e-6 && (m.all.p99 - 0.01).abs() < 1e-6);
        assert!((m.all.psnr.unwrap() - 40.0).abs() < 1e-3);
        assert_eq!(m.all.frac_over_0_02, 0.0);
        assert_eq!(m.all.frac_over_1_255, 1.0);
        assert!(compare(&a, &Lightmap::filled(10, 9, [0.0; 3]), "a", "d").is_err());
    }

    #[test]
    fn non_finite_values_are_counted_not_averaged() {
        let a = Lightmap::filled(10, 10, [0.2, 0.4, 0.6]);
        let mut b = a.clone();
        b.data[3] = [f32::NAN, 0.4, f32::INFINITY];
        let m = compare(&a, &b, "a", "b").unwrap();
        assert_eq!(m.all.non_finite, 2);
        assert_eq!(m.channels[0].non_finite, 1);
        assert_eq!(m.channels[1].non_finite, 0);
        assert_eq!(m.all.mae, 0.0);
    }
}
