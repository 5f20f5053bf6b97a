//! `--quality` (docs/quality.md): the four levels and the error each promises, the same
//! for both bakers. A leaf: the scene file reads it, the bakers pick their parameters
//! for it (`bake::quality`), nothing here knows a baker.

use serde::Serialize;

/// How close to the converged lightmap a bake must come.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, clap::ValueEnum, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Quality {
    /// mean |Δ| ≤ 0.01, p99 ≤ 0.06.
    Draft,
    /// mean |Δ| ≤ 0.004, p99 ≤ 0.025 (the default).
    Normal,
    /// mean |Δ| ≤ 0.0015, p99 ≤ 0.01.
    High,
    /// The cpu baker converged: within 0.0005 / 0.004 of itself at twice the samples.
    Reference,
}

/// Error bounds over all lumels and channels, 1.0 = full scale.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bound {
    /// Mean absolute difference.
    pub mae: f64,
    /// 99th percentile of the absolute difference.
    pub p99: f64,
}

impl Quality {
    /// Every quality, cheapest first.
    pub const ALL: [Quality; 4] = [
        Quality::Draft,
        Quality::Normal,
        Quality::High,
        Quality::Reference,
    ];

    /// The lowercase name used on the command line, in scene files and in `--stats`.
    pub fn name(self) -> &'static str {
        match self {
            Quality::Draft => "draft",
            Quality::Normal => "normal",
            Quality::High => "high",
            Quality::Reference => "reference",
        }
    }

    /// Parses a name as [`Quality::name`] writes it.
    pub fn parse(s: &str) -> Option<Quality> {
        Quality::ALL.into_iter().find(|q| q.name() == s)
    }

    /// The promise against `reference` (for `reference` itself: against itself at twice
    /// the samples per axis).
    pub fn bound(self) -> Bound {
        let (mae, p99) = match self {
            Quality::Draft => (0.01, 0.06),
            Quality::Normal => (0.004, 0.025),
            Quality::High => (0.0015, 0.01),
            Quality::Reference => (0.0005, 0.004),
        };
        Bound { mae, p99 }
    }
}

impl std::fmt::Display for Quality {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}
