//! `lumel compare`: two lightmaps, or both bakers on one scene, against bounds.

use super::options::{bound_arg, size_arg, Overrides};
use super::{check_output, load_scene};
use anyhow::{Context, Result};
use clap::Args;
use lumel::bake::quality::Quality;
use lumel::bake::{self, Backend};
use lumel::lightmap::files;
use lumel::tools::{compare, heatmap};
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct CompareArgs {
    /// The reference lightmap.
    #[arg(required_unless_present = "scene")]
    a: Option<PathBuf>,
    /// The lightmap compared with it.
    #[arg(required_unless_present = "scene")]
    b: Option<PathBuf>,
    /// Instead of two files: bake this scene with the cpu baker (A) and the vulkan baker
    /// (B) and compare them, by default against the docs/quality.md bounds.
    #[arg(long, conflicts_with_all = ["a", "b"])]
    scene: Option<PathBuf>,
    /// --scene: lightmap size [default: 256, as docs/quality.md].
    #[arg(long, value_parser = size_arg, requires = "scene")]
    size: Option<(u32, u32)>,
    /// --scene: K sky directions [default: the scene's, else 32].
    #[arg(long, value_parser = clap::value_parser!(u32).range(0..=4096), requires = "scene")]
    sky_samples: Option<u32>,
    /// --scene: the quality the vulkan bake (B) is held to against the cpu baker at
    /// `reference` (A), with that quality's bounds (docs/quality.md) [default: normal].
    #[arg(long, value_enum, requires = "scene")]
    quality: Option<Quality>,
    /// --scene: the cpu baker's plain N instead of `reference` sampling.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=64), requires = "scene")]
    supersample: Option<u32>,
    /// --scene: vulkan passes per direction.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=64), requires = "scene")]
    passes: Option<u32>,
    /// --scene: vulkan device index or name.
    #[arg(long, requires = "scene")]
    device: Option<String>,
    /// Write a heatmap of |Δ| (largest over channels) to this PNG.
    #[arg(long, value_name = "HEATMAP.png")]
    diff: Option<PathBuf>,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
    /// Exit 1 when mean |Δ| exceeds this.
    #[arg(long, value_parser = bound_arg)]
    max_mae: Option<f64>,
    /// Exit 1 when the 99th percentile of |Δ| exceeds this.
    #[arg(long, value_parser = bound_arg)]
    max_p99: Option<f64>,
}

/// `compare --scene`: both bakers on one scene, docs/quality.md settings by default.
fn bake_both(
    args: &mut CompareArgs,
    scene_path: &Path,
) -> Result<(lumel::lightmap::Lightmap, lumel::lightmap::Lightmap)> {
    let scene = load_scene(scene_path, false)?;
    if let Some(path) = &args.diff {
        lumel::lightmap::output::not_inputs(&[("--diff", path)], &scene.inputs)?;
    }
    let quality = args.quality.unwrap_or(Quality::Normal);
    let mut opts = Overrides {
        size: Some(args.size.unwrap_or((256, 256))),
        sky_samples: args.sky_samples,
        quality: Some(quality),
        passes: args.passes,
        device: args.device.clone(),
        blur: Some(0.0),
        backend: Some(Backend::Vulkan),
        ..Overrides::default()
    }
    .options(&scene)?;
    if quality == Quality::Reference {
        return Err(lumel::Error::Usage(
            "compare --scene --quality reference: A is the cpu baker at reference already; pick draft, normal or high for B".into(),
        )
        .into());
    }
    // Explicit: B is the quality's own vulkan sampling, whatever the scene's [bake] says.
    opts.supersample = None;
    let mut cpu_opts = opts.clone();
    cpu_opts.quality = Quality::Reference;
    cpu_opts.supersample = args.supersample;
    eprintln!(
        "baking {} with cpu ({}) and vulkan ({quality})...",
        scene_path.display(),
        bake::describe(bake::cpu_sampling(&cpu_opts, &scene))
    );
    let a = bake::bake_cpu(&scene, &cpu_opts, 0.0, &lumel::progress::NoProgress)
        .context("baking with cpu")?;
    let b = lumel::bake::vulkan::bake(&scene, &opts, 0.0, &lumel::progress::NoProgress)
        .context("baking with vulkan")?;
    args.max_mae = args.max_mae.or(Some(quality.bound().mae));
    args.max_p99 = args.max_p99.or(Some(quality.bound().p99));
    Ok((a.lightmap, b.lightmap))
}

/// Prints the metrics and checks the bounds; `Ok(false)` when a bound is exceeded.
pub fn run(mut args: CompareArgs) -> Result<bool> {
    if let Some(path) = &args.diff {
        check_output(path)?;
        let given: Vec<(&str, &Path)> = [("input A", &args.a), ("input B", &args.b)]
            .into_iter()
            .filter_map(|(role, p)| Some((role, p.as_deref()?)))
            .collect();
        let read = lumel::scene::inputs::Inputs::new().with(&given);
        lumel::lightmap::output::not_inputs(&[("--diff", path)], &read)?;
    }
    let (a, b, a_name, b_name) = match (args.scene.clone(), args.a.clone(), args.b.clone()) {
        (Some(scene), _, _) => {
            let (a, b) = bake_both(&mut args, &scene)?;
            (a, b, "cpu".to_string(), "vulkan".to_string())
        }
        (None, Some(pa), Some(pb)) => (
            files::read(&pa).context("reading A")?,
            files::read(&pb).context("reading B")?,
            pa.display().to_string(),
            pb.display().to_string(),
        ),
        _ => return Err(lumel::Error::Usage("compare needs A and B, or --scene".into()).into()),
    };
    let m = compare::compare(&a, &b, &a_name, &b_name)?;
    let mut scale = None;
    if let Some(path) = &args.diff {
        let d = compare::abs_diff_map(&a, &b);
        let top = d.iter().copied().fold(0.0f32, f32::max).max(1.0 / 255.0);
        let img = heatmap::render(&d, a.width, a.height, top);
        files::write_atomic(path, |tmp| {
            img.save_with_format(tmp, image::ImageFormat::Png)
                .map_err(|source| lumel::Error::Encode {
                    path: tmp.to_path_buf(),
                    cause: source,
                })
        })
        .context("writing the heatmap")?;
        scale = Some(top);
    }
    let mut failed = Vec::new();
    let bounded = args.max_mae.is_some() || args.max_p99.is_some();
    if bounded && m.all.non_finite > 0 {
        failed.push(format!(
            "{} values are NaN or infinite (no bound holds for them)",
            m.all.non_finite
        ));
    }
    if let Some(x) = args.max_mae {
        if m.all.mae > x {
            failed.push(format!("mean |Δ| {:.6} > {x}", m.all.mae));
        }
    }
    if let Some(x) = args.max_p99 {
        if m.all.p99 > x {
            failed.push(format!("p99 |Δ| {:.6} > {x}", m.all.p99));
        }
    }
    if args.json {
        let mut v = serde_json::to_value(&m).context("encoding metrics")?;
        v["pass"] = serde_json::json!(failed.is_empty());
        if let Some(s) = scale {
            v["diff_scale_max"] = serde_json::json!(s);
        }
        outln!(
            "{}",
            serde_json::to_string_pretty(&v).context("encoding metrics")?
        );
    } else {
        outln!(
            "{:<8} {:>10} {:>10} {:>8} {:>10} {:>10} {:>9} {:>9}",
            "",
            "mean|Δ|",
            "RMSE",
            "PSNR dB",
            "max|Δ|",
            "p99|Δ|",
            ">1/255",
            ">0.02"
        );
        let row = |name: &str, s: &compare::Stats| {
            let psnr = s
                .psnr
                .map(|p| format!("{p:.2}"))
                .unwrap_or_else(|| "inf".into());
            outln!(
                "{name:<8} {:>10.6} {:>10.6} {psnr:>8} {:>10.6} {:>10.6} {:>8.3}% {:>8.3}%",
                s.mae,
                s.rmse,
                s.max,
                s.p99,
                100.0 * s.frac_over_1_255,
                100.0 * s.frac_over_0_02
            );
        };
        row("all", &m.all);
        for (name, s) in ["red", "green", "blue"].iter().zip(&m.channels) {
            row(name, s);
        }
        if m.all.non_finite > 0 {
            outln!(
                "non-finite: {} values (NaN or infinite) left out of the statistics above",
                m.all.non_finite
            );
        }
        if let (Some(s), Some(p)) = (scale, &args.diff) {
            outln!(
                "heatmap {}: colour map inferno, black = 0, pale yellow = {s:.6} (max |Δ|)",
                p.display()
            );
        }
    }
    for f in &failed {
        eprintln!("bound exceeded: {f}");
    }
    Ok(failed.is_empty())
}
