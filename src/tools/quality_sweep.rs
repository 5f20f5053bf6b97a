//! `lumel profile --sweep quality=draft,normal,high`: per backend and quality, the bake
//! time and the error against the cpu baker at `reference`, as a CSV and a log–log
//! error-against-time chart (one line per backend).

use crate::bake::quality::Quality;
use crate::error::{Error, Result};
use crate::lightmap::Lightmap;
use crate::tools::compare::compare;
use crate::tools::profile::{profile_variant, Spread, Variant};
use plotters::prelude::*;
use std::path::Path;

/// One backend at one quality.
#[derive(Debug, Clone, serde::Serialize)]
pub struct QualityPoint {
    /// Which backend.
    pub backend: &'static str,
    /// Which quality.
    pub quality: Quality,
    /// Total ms over the runs.
    pub total_ms: Spread,
    /// Mean |Δ| against `reference`.
    pub mae: f64,
    /// 99th percentile |Δ| against `reference`.
    pub p99: f64,
    /// Whether both are within the quality's bound.
    pub within_bound: bool,
}

/// Profiles every backend at every quality on `scene` (`opts` as given, its quality
/// replaced), each against the cpu `reference` bake `reference`.
pub fn sweep(
    scene: &crate::scene::Scene,
    opts: &crate::bake::BakeOptions,
    reference: &Lightmap,
    backends: &[Variant],
    qualities: &[Quality],
    runs: u32,
    log: &dyn Fn(String),
) -> Result<Vec<QualityPoint>> {
    let mut points = Vec::new();
    for &q in qualities {
        for &v in backends {
            let mut o = opts.clone();
            o.quality = q;
            log(format!(
                "{} at {q} ({runs} runs after a warm-up)...",
                v.label()
            ));
            let p = profile_variant(scene, &o, v, runs)?;
            let lm = p
                .last
                .as_ref()
                .ok_or_else(|| Error::Usage("no runs".into()))?;
            let m = compare(reference, lm, "reference", v.label())?;
            let b = q.bound();
            points.push(QualityPoint {
                backend: v.label(),
                quality: q,
                total_ms: p.total_ms,
                mae: m.all.mae,
                p99: m.all.p99,
                within_bound: m.all.mae <= b.mae && m.all.p99 <= b.p99,
            });
        }
    }
    Ok(points)
}

/// The CSV of a quality sweep, one row per backend and quality.
pub fn csv(scene: &str, reference_ms: f64, points: &[QualityPoint]) -> String {
    let mut c = super::csv::Csv::new(&[
        "scene",
        "backend",
        "quality",
        "total_median_ms",
        "total_min_ms",
        "total_max_ms",
        "mae",
        "p99",
        "bound_mae",
        "bound_p99",
        "within_bound",
        "reference_ms",
    ]);
    for p in points {
        let b = p.quality.bound();
        c.row(&[
            scene.to_string(),
            p.backend.to_string(),
            p.quality.to_string(),
            format!("{:.1}", p.total_ms.median),
            format!("{:.1}", p.total_ms.min),
            format!("{:.1}", p.total_ms.max),
            format!("{:.6}", p.mae),
            format!("{:.6}", p.p99),
            b.mae.to_string(),
            b.p99.to_string(),
            p.within_bound.to_string(),
            format!("{reference_ms:.1}"),
        ]);
    }
    c.finish()
}

/// Reads the points back from a CSV written by [`csv`] (for `profile --replot`).
pub fn points_from_csv(text: &str) -> std::result::Result<Vec<QualityPoint>, String> {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().ok_or("empty CSV")?.split(',').collect();
    let col = |n: &str| {
        header
            .iter()
            .position(|h| *h == n)
            .ok_or(format!("no `{n}` column"))
    };
    let (b, q, med, lo, hi, mae, p99, ok) = (
        col("backend")?,
        col("quality")?,
        col("total_median_ms")?,
        col("total_min_ms")?,
        col("total_max_ms")?,
        col("mae")?,
        col("p99")?,
        col("within_bound")?,
    );
    let mut out = Vec::new();
    for (k, line) in lines.enumerate() {
        let f: Vec<&str> = line.split(',').collect();
        let bad = || format!("line {}: expected a quality-sweep row", k + 2);
        let num = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).ok_or_else(bad);
        let backend = match f.get(b).copied() {
            Some("cpu") => "cpu",
            Some("vulkan-gpu") => "vulkan-gpu",
            Some("vulkan-readback") => "vulkan-readback",
            _ => return Err(bad()),
        };
        out.push(QualityPoint {
            backend,
            quality: f.get(q).and_then(|v| Quality::parse(v)).ok_or_else(bad)?,
            total_ms: Spread {
                median: num(med)?,
                min: num(lo)?,
                max: num(hi)?,
            },
            mae: num(mae)?,
            p99: num(p99)?,
            within_bound: f.get(ok) == Some(&"true"),
        });
    }
    Ok(out)
}

/// Draws mean |Δ| against median bake time, both logarithmic, one line per backend
/// through its qualities, each point labelled with its quality.
pub fn write_chart(path: &Path, title: &str, points: &[QualityPoint]) -> Result<()> {
    let range = |f: &dyn Fn(&QualityPoint) -> f64| {
        let (lo, hi) = points
            .iter()
            .map(f)
            .fold((f64::INFINITY, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
        if lo.is_finite() && hi > 0.0 {
            ((lo * 0.6).max(1e-6), hi * 1.6)
        } else {
            (1e-4, 1.0)
        }
    };
    let (t0, t1) = range(&|p| p.total_ms.median);
    let (e0, e1) = range(&|p| p.mae);
    super::chart::svg_file(path, |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 20))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(80)
            .build_cartesian_2d((t0..t1).log_scale(), (e0..e1).log_scale())
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc("bake time, median (ms)")
            .y_desc("mean |Δ| against reference")
            .x_label_formatter(&|x| format!("{x:.0}"))
            .y_label_formatter(&|y| format!("{y:.4}"))
            .max_light_lines(1)
            .draw()
            .map_err(|e| e.to_string())?;
        let mut labels: Vec<&str> = Vec::new();
        for p in points {
            if !labels.contains(&p.backend) {
                labels.push(p.backend);
            }
        }
        for label in labels {
            let c = super::chart::backend_colour(label);
            let pts: Vec<(f64, f64, Quality)> = points
                .iter()
                .filter(|p| p.backend == label)
                .map(|p| (p.total_ms.median, p.mae.max(e0), p.quality))
                .collect();
            chart
                .draw_series(LineSeries::new(
                    pts.iter().map(|p| (p.0, p.1)),
                    c.stroke_width(2),
                ))
                .map_err(|e| e.to_string())?
                .label(label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                });
            chart
                .draw_series(pts.iter().map(|p| {
                    EmptyElement::at((p.0, p.1))
                        + Circle::new((0, 0), 4, c.filled())
                        + Text::new(p.2.name(), (6, -14), ("sans-serif", 13))
                }))
                .map_err(|e| e.to_string())?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(|e| e.to_string())
    })
}
