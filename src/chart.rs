//! The chart `profile --sweep` draws: median bake time per backend against the swept
//! value, as SVG (like the 2007 study's Abbildungen 6 and 7), with plotters.

use crate::error::{Error, Result};
use plotters::prelude::*;
use std::path::Path;

/// One backend's line: its label and (value, median ms) points in sweep order.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// (swept value, median ms).
    pub points: Vec<(u32, f64)>,
}

/// Writes an SVG line chart: the x axis places the swept values evenly (they are
/// usually powers of two or ten, and 0 has no place on a log axis) and labels them;
/// the y axis is logarithmic milliseconds.
pub fn write_svg(
    path: &Path,
    title: &str,
    x_label: &str,
    values: &[u32],
    series: &[Series],
) -> Result<()> {
    let err = |e: String| Error::Io {
        context: format!("drawing {}", path.display()),
        source: std::io::Error::other(e),
    };
    let (lo, hi) = series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.1))
        .fold((f64::INFINITY, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
    let (lo, hi) = if lo.is_finite() && hi > 0.0 {
        ((lo * 0.7).max(1e-3), hi * 1.5)
    } else {
        (1.0, 10.0)
    };
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (800, 500)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let n = values.len().max(1);
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d(-0.3f64..(n as f64 - 0.7), (lo..hi).log_scale())
            .map_err(|e| err(e.to_string()))?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc("bake time, median (ms)")
            .x_labels(n)
            .x_label_formatter(&|x| {
                let k = x.round();
                if (x - k).abs() < 1e-6 && k >= 0.0 && (k as usize) < values.len() {
                    values[k as usize].to_string()
                } else {
                    String::new()
                }
            })
            .y_label_formatter(&|y| format!("{y:.0}"))
            .draw()
            .map_err(|e| err(e.to_string()))?;
        let colors = [
            RGBColor(200, 60, 40),
            RGBColor(40, 90, 200),
            RGBColor(30, 150, 70),
            RGBColor(150, 80, 170),
        ];
        for (k, s) in series.iter().enumerate() {
            let c = colors[k % colors.len()];
            let pts: Vec<(f64, f64)> = s
                .points
                .iter()
                .filter_map(|(v, ms)| {
                    values
                        .iter()
                        .position(|x| x == v)
                        .map(|i| (i as f64, ms.max(lo)))
                })
                .collect();
            chart
                .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))
                .map_err(|e| err(e.to_string()))?
                .label(s.label.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                });
            chart
                .draw_series(pts.iter().map(|p| Circle::new(*p, 4, c.filled())))
                .map_err(|e| err(e.to_string()))?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
            .map_err(|e| err(e.to_string()))?;
        root.present().map_err(|e| err(e.to_string()))?;
    }
    crate::output::write_bytes(path, svg.as_bytes())
}
