//! The chart `profile --sweep` draws: median bake time per backend against the swept
//! value, as SVG (like the 2007 study's Abbildungen 6 and 7), with plotters.

use crate::error::{Error, Result};
use plotters::prelude::*;
use std::path::Path;

/// Reads a `profile --sweep` CSV back into its parameter name, values and one series
/// per backend (the median totals), so a chart can be drawn again without rebaking.
pub fn series_from_csv(text: &str) -> std::result::Result<(String, Vec<u32>, Vec<Series>), String> {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().ok_or("empty CSV")?.split(',').collect();
    let col = |name: &str| {
        header.iter().position(|h| *h == name).ok_or(format!(
            "no `{name}` column; expected a `lumel profile --sweep` CSV"
        ))
    };
    let (cp, cv, cb, ct) = (
        col("param")?,
        col("value")?,
        col("backend")?,
        col("total_median_ms")?,
    );
    let mut param = String::new();
    let mut values: Vec<u32> = Vec::new();
    let mut series: Vec<Series> = Vec::new();
    for (n, line) in lines.enumerate() {
        // The quoted device column may hold commas: drop it before splitting.
        let cells: Vec<String> = split_csv(line);
        let get = |c: usize| {
            cells
                .get(c)
                .map(String::as_str)
                .ok_or(format!("line {}: too few columns", n + 2))
        };
        param = get(cp)?.to_string();
        let v: u32 = get(cv)?
            .parse()
            .map_err(|_| format!("line {}: bad value", n + 2))?;
        let ms: f64 = get(ct)?
            .parse()
            .map_err(|_| format!("line {}: bad total", n + 2))?;
        if !values.contains(&v) {
            values.push(v);
        }
        let label = get(cb)?.to_string();
        match series.iter_mut().find(|s| s.label == label) {
            Some(s) => s.points.push((v, ms)),
            None => series.push(Series {
                label,
                points: vec![(v, ms)],
            }),
        }
    }
    if series.is_empty() {
        return Err("the CSV has no rows".into());
    }
    Ok((param, values, series))
}

/// Splits one CSV line, keeping double-quoted cells (with their commas) whole.
fn split_csv(line: &str) -> Vec<String> {
    super::csv::split(line)
}

/// One backend's line: its label and (value, median ms) points in sweep order.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// (swept value, median ms).
    pub points: Vec<(u32, f64)>,
}

/// One colour per backend, the same in every chart lumel draws.
pub fn backend_colour(label: &str) -> RGBColor {
    match label {
        "vulkan-gpu" => RGBColor(200, 60, 40),
        "vulkan-readback" => RGBColor(40, 90, 200),
        "cpu" => RGBColor(30, 150, 70),
        _ => RGBColor(150, 80, 170),
    }
}

/// Draws an 800×500 SVG with `draw` and writes it to `path` whole: the one SVG writer
/// of both charts (`profile --sweep` and `--sweep quality`); plotters' errors become
/// an I/O error naming the file.
pub fn svg_file(
    path: &Path,
    draw: impl FnOnce(
        &DrawingArea<SVGBackend, plotters::coord::Shift>,
    ) -> std::result::Result<(), String>,
) -> Result<()> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (800, 500)).into_drawing_area();
        let drawn = root
            .fill(&WHITE)
            .map_err(|e| e.to_string())
            .and_then(|()| draw(&root))
            .and_then(|()| root.present().map_err(|e| e.to_string()));
        drawn.map_err(|e| Error::Io {
            context: format!("drawing {}", path.display()),
            cause: std::io::Error::other(e),
        })?;
    }
    crate::lightmap::files::write_bytes(path, svg.as_bytes())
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
    let (lo, hi) = series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.1))
        .fold((f64::INFINITY, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
    let (lo, hi) = if lo.is_finite() && hi > 0.0 {
        ((lo * 0.7).max(1e-3), hi * 1.5)
    } else {
        (1.0, 10.0)
    };
    svg_file(path, |root| {
        let n = values.len().max(1);
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 20))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d(-0.3f64..(n as f64 - 0.7), (lo..hi).log_scale())
            .map_err(|e| e.to_string())?;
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
            .y_labels(8)
            .max_light_lines(1)
            .y_label_formatter(&|y| format!("{y:.0}"))
            .draw()
            .map_err(|e| e.to_string())?;
        for s in series {
            let c = backend_colour(&s.label);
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
                .map_err(|e| e.to_string())?
                .label(s.label.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                });
            chart
                .draw_series(pts.iter().map(|p| Circle::new(*p, 4, c.filled())))
                .map_err(|e| e.to_string())?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
            .map_err(|e| e.to_string())
    })
}
