//! `lumel profile`: every backend timed on one scene (the 2007 phase table), sweeps
//! over terrain size, mesh count or quality with their CSV and chart, and replots.

use super::options::{Overrides, QualityArgs};
use super::{check_output, load_scene};
use anyhow::{Context, Result};
use clap::Args;
use lumel::bake::quality::Quality;
use lumel::bake::{self, BakeOptions};
use lumel::lightmap::files;
use lumel::scene::Scene;
use lumel::tools::profile::{self, Variant, VariantProfile};
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct ProfileArgs {
    /// The scene file.
    #[arg(required_unless_present = "replot")]
    scene: Option<PathBuf>,
    /// Timed runs per backend (after one warm-up run).
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..=1000))]
    runs: u32,
    /// Which backends, comma-separated.
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "gpu,readback,cpu"
    )]
    backends: Vec<Variant>,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
    /// Rerun over one parameter, writing a CSV and an SVG chart: terrain=64,128,...
    /// (N×N generated heightmaps, no meshes), meshes=0,10,... (scattered on the scene's
    /// terrain), lamps=1,10,... (lamps spread over it), sun=12,48,... (the scene's sun
    /// path with that many samples), bounces=0,1,2 (time and error against the cpu
    /// `reference` with the same bounces, every backend), quality=draft,normal,high
    /// (error against the cpu `reference` and time, every backend).
    #[arg(long, value_name = "PARAM=V1,V2,...")]
    sweep: Option<profile::Sweep>,
    /// --sweep: the CSV to write [default: lumel-sweep-PARAM.csv].
    #[arg(long, requires = "sweep")]
    csv: Option<PathBuf>,
    /// --sweep: the SVG chart to write [default: lumel-sweep-PARAM.svg]; --replot: the
    /// chart to draw.
    #[arg(long)]
    chart: Option<PathBuf>,
    /// The chart's title [default: the lightmap size, K and the swept parameter].
    #[arg(long)]
    title: Option<String>,
    /// --sweep quality: the converged lightmap to measure against (an EXR of the same
    /// size, e.g. an earlier `--quality reference` bake) instead of baking it.
    #[arg(long)]
    reference: Option<PathBuf>,
    /// Draw the chart of an earlier `--sweep` CSV again (to --chart), without baking.
    #[arg(long, value_name = "SWEEP.csv", conflicts_with_all = ["sweep", "scene"], requires = "chart")]
    replot: Option<PathBuf>,
    #[command(flatten)]
    quality: QualityArgs,
}

/// Profiles, sweeps or replots.
pub fn run(args: ProfileArgs) -> Result<bool> {
    if let (Some(csv), Some(chart)) = (&args.replot, &args.chart) {
        let read = lumel::scene::inputs::Inputs::new().with(&[("--replot", csv)]);
        lumel::lightmap::output::not_inputs(&[("--chart", chart)], &read)?;
        let text = lumel::scene::inputs::read_text(csv, "a sweep CSV")?;
        if text.starts_with("scene,backend,quality,") {
            let points = lumel::tools::quality_sweep::points_from_csv(&text)
                .map_err(|e| lumel::Error::input(csv, 0, e))?;
            check_output(chart)?;
            let title = args.title.clone().unwrap_or_else(|| {
                format!(
                    "error against time ({})",
                    csv.file_name()
                        .map(|f| f.to_string_lossy())
                        .unwrap_or_default()
                )
            });
            lumel::tools::quality_sweep::write_chart(chart, &title, &points)
                .context("writing the chart")?;
            outln!("{}: chart", chart.display());
            return Ok(true);
        }
        let (param, values, series) = lumel::tools::chart::series_from_csv(&text)
            .map_err(|e| lumel::Error::input(csv, 0, e))?;
        check_output(chart)?;
        let label = match param.as_str() {
            "terrain" => profile::SweepParam::Terrain.axis_label(),
            "meshes" => profile::SweepParam::Meshes.axis_label(),
            "lamps" => profile::SweepParam::Lamps.axis_label(),
            "sun" => profile::SweepParam::Sun.axis_label(),
            _ => "value",
        };
        let title = args.title.clone().unwrap_or_else(|| {
            format!(
                "bake time against {param} ({})",
                csv.file_name()
                    .map(|f| f.to_string_lossy())
                    .unwrap_or_default()
            )
        });
        lumel::tools::chart::write_svg(chart, &title, label, &values, &series)
            .context("writing the chart")?;
        outln!("{}: chart", chart.display());
        return Ok(true);
    }
    let scene_path = args.scene.clone().context("no scene")?;
    let scene = load_scene(&scene_path, true)?;
    let opts = Overrides {
        blur: Some(0.0),
        ..args.quality.overrides()
    }
    .options(&scene)?;
    if let Some(sweep) = &args.sweep {
        return run_sweep(&args, sweep, &scene, &opts);
    }
    let results = profile_backends(&scene, &opts, &args.backends, args.runs)?;
    if args.json {
        let v = profile_json(&scene, &opts, args.runs, &results);
        outln!(
            "{}",
            serde_json::to_string_pretty(&v).context("encoding the profile")?
        );
        return Ok(true);
    }
    print_profile(&scene, &opts, args.runs, &results);
    Ok(true)
}

/// Profiles each backend in turn on one scene.
fn profile_backends(
    scene: &Scene,
    opts: &BakeOptions,
    backends: &[Variant],
    runs: u32,
) -> Result<Vec<VariantProfile>> {
    let mut results: Vec<VariantProfile> = Vec::new();
    for v in backends {
        eprintln!("profiling {} ({runs} runs after a warm-up)...", v.label());
        results.push(
            profile::profile_variant(scene, opts, *v, runs)
                .with_context(|| format!("profiling {}", v.label()))?,
        );
    }
    Ok(results)
}

/// Median total of backend `v` over median total of `w`, when both ran.
fn profile_ratio(results: &[VariantProfile], v: Variant, w: Variant) -> Option<f64> {
    let median = |v: Variant| {
        results
            .iter()
            .find(|r| r.variant == v)
            .map(|r| r.total_ms.median)
    };
    Some(median(v)? / median(w)?)
}

/// The `profile --json` object for one scene.
fn profile_json(
    scene: &Scene,
    opts: &BakeOptions,
    runs: u32,
    results: &[VariantProfile],
) -> serde_json::Value {
    serde_json::json!({
        "scene": scene.path,
        "lightmap": [opts.size.0, opts.size.1],
        "sky_samples": opts.sky_samples,
        "quality": opts.quality,
        "supersample": opts.supersample,
        "passes": opts.passes,
        "runs": runs,
        "meshes": scene.meshes.len(),
        "heightmap": [scene.terrain.heightmap.width, scene.terrain.heightmap.height],
        "backends": results,
        "ratio_readback_over_gpu": profile_ratio(results, Variant::Readback, Variant::Gpu),
        "ratio_cpu_over_gpu": profile_ratio(results, Variant::Cpu, Variant::Gpu),
    })
}

/// A sweep's CSV and chart paths (`--csv`, `--chart`, else lumel-sweep-NAME.csv and
/// .svg), each checked as an output before anything is baked.
fn sweep_outputs(args: &ProfileArgs, name: &str, scene: &Scene) -> Result<(PathBuf, PathBuf)> {
    let csv_path = args
        .csv
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("lumel-sweep-{name}.csv")));
    let chart_path = args
        .chart
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("lumel-sweep-{name}.svg")));
    check_output(&csv_path).context("checking the --csv path")?;
    check_output(&chart_path).context("checking the --chart path")?;
    lumel::lightmap::output::distinct(&[("--csv", &csv_path), ("--chart", &chart_path)])?;
    let read = match &args.reference {
        Some(r) => scene.inputs.with(&[("--reference", r)]),
        None => scene.inputs.clone(),
    };
    lumel::lightmap::output::not_inputs(&[("--csv", &csv_path), ("--chart", &chart_path)], &read)?;
    Ok((csv_path, chart_path))
}

/// `profile --sweep`: the profile at every value, a CSV and an SVG chart.
fn run_sweep(
    args: &ProfileArgs,
    sweep: &profile::Sweep,
    base: &Scene,
    opts: &BakeOptions,
) -> Result<bool> {
    if sweep.param == profile::SweepParam::Quality {
        return run_quality_sweep(args, sweep, base, opts);
    }
    if sweep.param == profile::SweepParam::Bounces {
        return run_bounce_sweep(args, sweep, base, opts);
    }
    profile::sweep_applies(base, sweep.param).map_err(lumel::Error::Usage)?;
    let name = sweep.param.name();
    let (csv_path, chart_path) = sweep_outputs(args, name, base)?;
    let mut csv = lumel::tools::csv::Csv::new(&profile::csv_header());
    let mut points = Vec::new();
    let mut series: Vec<lumel::tools::chart::Series> = args
        .backends
        .iter()
        .map(|v| lumel::tools::chart::Series {
            label: v.label().to_string(),
            points: Vec::new(),
        })
        .collect();
    for &value in &sweep.values {
        let scene = profile::sweep_scene(base, sweep.param, value);
        eprintln!("{name} = {value}:");
        let results = profile_backends(&scene, opts, &args.backends, args.runs)?;
        for (r, s) in results.iter().zip(series.iter_mut()) {
            csv.row(&profile::csv_row(sweep.param, value, r));
            s.points.push((value, r.total_ms.median));
        }
        if args.json {
            let mut v = profile_json(&scene, opts, args.runs, &results);
            v["sweep"] = serde_json::json!({ "param": name, "value": value });
            points.push(v);
        } else {
            outln!("## {name} = {value}");
            print_profile(&scene, opts, args.runs, &results);
            outln!();
        }
    }
    files::write_bytes(&csv_path, csv.finish().as_bytes()).context("writing the CSV")?;
    let title = args.title.clone().unwrap_or_else(|| {
        format!(
            "{}x{} lightmap, {}: bake time against {name}",
            opts.size.0,
            opts.size.1,
            opts.sky_label()
        )
    });
    lumel::tools::chart::write_svg(
        &chart_path,
        &title,
        sweep.param.axis_label(),
        &sweep.values,
        &series,
    )
    .context("writing the chart")?;
    if args.json {
        outln!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({
                "sweep": name,
                "values": sweep.values,
                "csv": csv_path,
                "chart": chart_path,
                "points": points,
            }))
            .context("encoding the profile")?
        );
    } else {
        outln!("{}: CSV", csv_path.display());
        outln!("{}: chart", chart_path.display());
    }
    Ok(true)
}

/// `profile --sweep bounces=...`: at every N, the cpu `reference` with N bounces, then
/// every backend at the quality with N bounces, timed and measured against it; a table,
/// a CSV and a chart of time against N.
fn run_bounce_sweep(
    args: &ProfileArgs,
    sweep: &profile::Sweep,
    scene: &Scene,
    opts: &BakeOptions,
) -> Result<bool> {
    let (csv_path, chart_path) = sweep_outputs(args, "bounces", scene)?;
    let mut csv = lumel::tools::csv::Csv::new(&[
        "bounces",
        "backend",
        "quality",
        "total_median_ms",
        "reference_ms",
        "mae",
        "p99",
        "within_bound",
    ]);
    let mut series: Vec<lumel::tools::chart::Series> = args
        .backends
        .iter()
        .map(|v| lumel::tools::chart::Series {
            label: v.label().to_string(),
            points: Vec::new(),
        })
        .collect();
    let log = |m: String| eprintln!("{m}");
    outln!(
        "{}: {}x{} lumels at {}, median of {} runs; error against the cpu reference with the same bounces",
        scene.path.display(),
        opts.size.0,
        opts.size.1,
        opts.quality,
        args.runs
    );
    outln!(
        "{:>7} {:<16} {:>10} {:>9} {:>9}",
        "bounces",
        "backend",
        "median ms",
        "mean |Δ|",
        "p99 |Δ|"
    );
    for &n in &sweep.values {
        let mut o = opts.clone();
        o.bounces = n;
        let mut ref_opts = o.clone();
        ref_opts.quality = Quality::Reference;
        ref_opts.supersample = None;
        ref_opts.sky_samples = None;
        eprintln!("bounces = {n}: baking the cpu reference...");
        let reference = bake::bake_cpu(scene, &ref_opts, 0.0, &lumel::progress::NoProgress)
            .context("baking the reference")?;
        let points = lumel::tools::quality_sweep::sweep(
            scene,
            &o,
            &reference.lightmap,
            &args.backends,
            &[o.quality],
            args.runs,
            &log,
        )
        .context("profiling")?;
        for (p, s) in points.iter().zip(series.iter_mut()) {
            csv.row(&[
                n.to_string(),
                p.backend.to_string(),
                p.quality.to_string(),
                format!("{:.1}", p.total_ms.median),
                format!("{:.1}", reference.stats.total_ms),
                format!("{:.6}", p.mae),
                format!("{:.6}", p.p99),
                p.within_bound.to_string(),
            ]);
            s.points.push((n, p.total_ms.median));
            outln!(
                "{n:>7} {:<16} {:>10.0} {:>9.5} {:>9.5}",
                p.backend,
                p.total_ms.median,
                p.mae,
                p.p99
            );
        }
    }
    files::write_bytes(&csv_path, csv.finish().as_bytes()).context("writing the CSV")?;
    let title = args.title.clone().unwrap_or_else(|| {
        format!(
            "{}x{} lightmap at {}: bake time against bounces",
            opts.size.0, opts.size.1, opts.quality
        )
    });
    lumel::tools::chart::write_svg(
        &chart_path,
        &title,
        sweep.param.axis_label(),
        &sweep.values,
        &series,
    )
    .context("writing the chart")?;
    outln!("{}: CSV", csv_path.display());
    outln!("{}: chart", chart_path.display());
    Ok(true)
}

/// `profile --sweep quality=...`: the cpu `reference` once, then every backend at every
/// quality; a table, a CSV and a log–log error-against-time chart.
fn run_quality_sweep(
    args: &ProfileArgs,
    sweep: &profile::Sweep,
    scene: &Scene,
    opts: &BakeOptions,
) -> Result<bool> {
    let (csv_path, chart_path) = sweep_outputs(args, "quality", scene)?;
    let qualities: Vec<Quality> = sweep
        .values
        .iter()
        .map(|&i| Quality::ALL[i as usize])
        .collect();
    // The reference is converged in every integral: the quality's own sky, whatever
    // `--sky-samples` the swept bakes use.
    let mut ref_opts = opts.clone();
    ref_opts.quality = Quality::Reference;
    ref_opts.supersample = None;
    ref_opts.sky_samples = None;
    let reference = match &args.reference {
        Some(path) => {
            let lm = lumel::lightmap::files::read(path)
                .with_context(|| format!("reading the reference {}", path.display()))?;
            if (lm.width, lm.height) != opts.size {
                anyhow::bail!(
                    "{}: {}x{} lumels, the sweep bakes {}x{}",
                    path.display(),
                    lm.width,
                    lm.height,
                    opts.size.0,
                    opts.size.1
                );
            }
            bake::BakeOutput {
                stats: bake::BakeStats::new(
                    &ref_opts,
                    bake::BackendStats::Cpu(bake::CpuStats {
                        rays: 0,
                        rays_per_s: 0.0,
                        sampling: "read from a file".into(),
                        supersample: None,
                        horizon_walks: 0,
                    }),
                ),
                lightmap: lm,
                objects: None,
            }
        }
        None => {
            eprintln!("baking the cpu reference...");
            bake::bake_cpu(scene, &ref_opts, 0.0, &lumel::progress::NoProgress)
                .context("baking the reference")?
        }
    };
    let log = |m: String| eprintln!("{m}");
    let points = lumel::tools::quality_sweep::sweep(
        scene,
        opts,
        &reference.lightmap,
        &args.backends,
        &qualities,
        args.runs,
        &log,
    )
    .context("profiling")?;
    let name = scene.path.display().to_string();
    let csv = lumel::tools::quality_sweep::csv(&name, reference.stats.total_ms, &points);
    files::write_bytes(&csv_path, csv.as_bytes()).context("writing the CSV")?;
    let title = args.title.clone().unwrap_or_else(|| {
        format!(
            "{}: error against time, {}x{} lumels, {}",
            scene
                .path
                .file_name()
                .map(|f| f.to_string_lossy().into_owned())
                .unwrap_or_default(),
            opts.size.0,
            opts.size.1,
            opts.sky_label()
        )
    });
    lumel::tools::quality_sweep::write_chart(&chart_path, &title, &points)
        .context("writing the chart")?;
    if args.json {
        outln!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({
                "scene": scene.path,
                "reference_ms": reference.stats.total_ms,
                "points": points,
            }))
            .context("encoding the profile")?
        );
    } else {
        outln!(
            "{name}: {}x{} lumels, cpu reference {:.0} ms; median of {} runs",
            opts.size.0,
            opts.size.1,
            reference.stats.total_ms,
            args.runs
        );
        outln!(
            "{:<16} {:<8} {:>10} {:>9} {:>9}  bound",
            "backend",
            "quality",
            "ms",
            "mean|Δ|",
            "p99|Δ|"
        );
        for p in &points {
            let b = p.quality.bound();
            outln!(
                "{:<16} {:<8} {:>10.0} {:>9.5} {:>9.5}  {} / {} {}",
                p.backend,
                p.quality.name(),
                p.total_ms.median,
                p.mae,
                p.p99,
                b.mae,
                b.p99,
                if p.within_bound { "ok" } else { "EXCEEDED" }
            );
        }
        outln!("{}: CSV", csv_path.display());
        outln!("{}: chart", chart_path.display());
    }
    Ok(true)
}

/// The phase table of one scene's profile.
fn print_profile(scene: &Scene, opts: &BakeOptions, runs: u32, results: &[VariantProfile]) {
    let ratio = |a: Variant, b: Variant| profile_ratio(results, a, b);
    let args_runs = runs;
    outln!(
        "{}: {}x{} lumels, {}, quality {} (cpu {}), vulkan passes {}; median (min–max) ms of {} runs",
        scene.path.display(), opts.size.0, opts.size.1, opts.sky_label(), opts.quality,
        bake::describe(bake::cpu_sampling(opts, scene)),
        opts.passes.map_or("of the quality".to_string(), |p| p.to_string()), args_runs
    );
    out!("{:<10}", "phase");
    for r in results {
        out!(" {:>26}", r.label);
    }
    outln!();
    let cell = |s: &profile::Spread| format!("{:.1} ({:.1}–{:.1})", s.median, s.min, s.max);
    let rows = profile::PHASES
        .iter()
        .map(|&p| (p.name(), Some(p)))
        .chain([("total", None)]);
    for (name, phase) in rows {
        out!("{name:<10}");
        for r in results {
            let s = match phase {
                Some(p) => r.phases_ms.get(p),
                None => r.total_ms,
            };
            out!(" {:>26}", cell(&s));
        }
        outln!();
    }
    out!("{:<10}", "read back");
    for r in results {
        out!(
            " {:>26}",
            r.bytes_read_back
                .map(|b| format!("{b} B"))
                .unwrap_or_else(|| "-".into())
        );
    }
    outln!();
    out!("{:<10}", "work");
    for r in results {
        let w = match (r.pixels, r.rays, r.rays_per_s) {
            (Some(p), _, _) => format!("{p} px"),
            (_, Some(n), Some(rps)) => format!("{n} rays, {:.2} M/s", rps / 1e6),
            _ => "-".into(),
        };
        out!(" {w:>26}");
    }
    outln!();
    if let Some(d) = results.iter().find_map(|r| r.device.clone()) {
        outln!("device: {d}");
    }
    if let Some(x) = ratio(Variant::Readback, Variant::Gpu) {
        outln!("readback / gpu total: {x:.3}x");
    }
    if let Some(x) = ratio(Variant::Cpu, Variant::Gpu) {
        outln!("cpu / gpu total: {x:.3}x");
    }
}
