//! Argument parsing and the subcommands (SPEC §6).

use anyhow::{Context, Result};
use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use lumel::bake::{self, Backend, BakeOptions, BakeOutput, Reduce};
use lumel::generate::{self, Style};
use lumel::output::{self, Format};
use lumel::scene::{parse_size, Scene};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

/// Bakes static lighting (lightmaps) for heightmap terrains.
#[derive(Parser, Debug)]
#[command(name = "lumel", version, about, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Bake a scene's lightmap.
    Bake(BakeArgs),
    /// Generate a deterministic fractal heightmap (and optionally a scene file).
    Generate(GenerateArgs),
}

#[derive(Args, Debug)]
struct BakeArgs {
    /// The scene file (INI).
    scene: PathBuf,
    /// Output file [default: the scene's `lightmap` key].
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Which baker runs.
    #[arg(long, value_enum, default_value_t = Backend::Auto)]
    backend: Backend,
    /// Lightmap size, N or WxH [default: the scene's `lightmapsize`, else 256].
    #[arg(long, value_parser = size_arg)]
    size: Option<(u32, u32)>,
    /// K sky directions (0 = plain ambient) [default: [bake] skysamples, else 32].
    #[arg(long, value_parser = clap::value_parser!(u32).range(0..=4096))]
    sky_samples: Option<u32>,
    /// cpu: N×N samples per lumel [default: [bake] supersample, else 2].
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=64))]
    supersample: Option<u32>,
    /// Gaussian blur σ in lumels, 0 = off [default: [bake] blur, else 0].
    #[arg(long, value_parser = sigma_arg)]
    blur: Option<f32>,
    /// Output format [default: from the extension: .exr → exr, else png8].
    #[arg(long, value_enum)]
    format: Option<Format>,
    /// Write timings and counts as JSON to this file.
    #[arg(long, value_name = "FILE.json")]
    stats: Option<PathBuf>,
    /// No progress bar, no notes on stderr (errors still print).
    #[arg(short, long)]
    quiet: bool,
    /// Print the phase table after the bake.
    #[arg(short, long)]
    verbose: bool,
    /// Worker threads for the cpu baker [default: all cores, or RAYON_NUM_THREADS].
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1024))]
    threads: Option<u32>,
    /// vulkan: count on the device (gpu) or read every frame back (readback).
    #[arg(long, value_enum, default_value_t = Reduce::Gpu)]
    reduce: Reduce,
    /// vulkan: device index or name (see `lumel devices`).
    #[arg(long)]
    device: Option<String>,
    /// vulkan: jittered passes per light direction.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=64))]
    passes: Option<u32>,
    /// vulkan: enable the validation layer (also LUMEL_VALIDATION=1).
    #[arg(long)]
    validate: bool,
}

#[derive(Args, Debug)]
struct GenerateArgs {
    /// The heightmap to write (16-bit grey PNG).
    #[arg(short, long)]
    output: PathBuf,
    /// Heightmap side in pixels.
    #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(2..=8192))]
    size: u32,
    /// Noise seed.
    #[arg(long, default_value_t = 1)]
    seed: u32,
    /// Terrain style.
    #[arg(long, value_enum, default_value_t = Style::Hills)]
    style: Style,
    /// Also write a ready-to-bake scene file here.
    #[arg(long, value_name = "SCENE.ini")]
    scene: Option<PathBuf>,
}

fn size_arg(s: &str) -> Result<(u32, u32), String> {
    parse_size(s).ok_or_else(|| format!("expected N or WxH, whole numbers from 1 to {}", lumel::scene::MAX_LIGHTMAP_SIDE))
}

fn sigma_arg(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(v) if v.is_finite() && v >= 0.0 && v <= 256.0 => Ok(v),
        _ => Err("expected a blur σ from 0 to 256 lumels".into()),
    }
}

/// Runs the command line and maps errors to SPEC §6 exit statuses.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Bake(args) => run_bake(args),
        Command::Generate(args) => run_generate(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            let input = e
                .chain()
                .find_map(|c| c.downcast_ref::<lumel::Error>())
                .is_some_and(|le| le.is_input());
            ExitCode::from(if input { 2 } else { 1 })
        }
    }
}

fn run_bake(args: BakeArgs) -> Result<()> {
    let start = Instant::now();
    if let Some(n) = args.threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n as usize)
            .build_global()
            .context("starting the worker threads")?;
    }
    let scene = Scene::load(&args.scene).context("loading the scene")?;
    if !args.quiet {
        for w in &scene.warnings {
            eprintln!("warning: {w}");
        }
    }
    let load_ms = bake::ms_since(start);
    let mut opts = BakeOptions::from_scene(&scene);
    if let Some(s) = args.size {
        opts.size = s;
    }
    if let Some(k) = args.sky_samples {
        opts.sky_samples = k;
    }
    if let Some(n) = args.supersample {
        opts.supersample = n;
    }
    if let Some(b) = args.blur {
        opts.blur = b;
    }
    if let Some(p) = args.passes {
        opts.passes = p;
    }
    opts.backend = args.backend;
    opts.reduce = args.reduce;
    opts.device = args.device.clone();
    opts.validate = args.validate || std::env::var("LUMEL_VALIDATION").is_ok_and(|v| v == "1");

    let out = args
        .output
        .clone()
        .or_else(|| scene.terrain.lightmap.clone())
        .ok_or_else(|| {
            lumel::Error::Usage(format!(
                "{}: no output: give -o OUT or a `lightmap` key in [terrain]",
                scene.path.display()
            ))
        })?;
    check_output_dir(&out)?;
    let format = args.format.unwrap_or_else(|| Format::from_path(&out));
    for (path, what) in [(Some(&out), "output"), (args.stats.as_ref(), "stats")] {
        if let Some(p) = path {
            check_output_dir(p).with_context(|| format!("checking the {what} path"))?;
        }
    }

    let rows = opts.size.1 as u64;
    let bar = if args.quiet || !std::io::stderr().is_terminal() {
        ProgressBar::hidden()
    } else {
        let b = ProgressBar::with_draw_target(Some(rows), ProgressDrawTarget::stderr());
        b.set_style(
            ProgressStyle::with_template("{spinner} {msg} [{bar:40}] {pos}/{len} rows, {eta}")
                .expect("valid template")
                .progress_chars("=> "),
        );
        b.set_message("baking");
        b
    };
    let progress = |n: u64| bar.inc(n);
    let backend = match opts.backend {
        Backend::Auto | Backend::Cpu => {
            if opts.backend == Backend::Auto && !args.quiet {
                eprintln!("note: using the cpu baker: the Vulkan baker is not built yet");
            }
            Backend::Cpu
        }
        Backend::Vulkan => {
            return Err(lumel::Error::Usage(
                "--backend vulkan: the Vulkan baker is not built yet; use --backend cpu".into(),
            )
            .into())
        }
    };
    let BakeOutput {
        lightmap,
        mut stats,
    } = match backend {
        _ => bake::bake_cpu(&scene, &opts, load_ms, &progress).context("baking")?,
    };
    bar.finish_and_clear();

    let t = Instant::now();
    output::write(&lightmap, &out, format).context("writing the lightmap")?;
    stats.phase("write", bake::ms_since(t));
    stats.total_ms = bake::ms_since(start);
    if let Some(path) = &args.stats {
        let json = serde_json::to_string_pretty(&stats).context("encoding stats")?;
        write_atomic(path, json.as_bytes()).context("writing the stats")?;
    }
    if args.verbose {
        for (name, ms) in &stats.phases_ms {
            eprintln!("{name:>10} {:>10.1} ms", ms.as_f64().unwrap_or(0.0));
        }
        eprintln!("{:>10} {:>10.1} ms", "total", stats.total_ms);
    }
    let extra = match stats.rays {
        Some(r) => format!(", {r} rays, {:.2} M rays/s", stats.rays_per_s.unwrap_or(0.0) / 1e6),
        None => String::new(),
    };
    println!(
        "{}: {}x{} lumels, {} backend, {:.0} ms{extra}",
        out.display(),
        lightmap.width,
        lightmap.height,
        stats.backend,
        stats.total_ms
    );
    Ok(())
}

/// A missing output folder is the user's mistake: say so before baking.
fn check_output_dir(path: &Path) -> Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        return Err(lumel::Error::Usage(format!(
            "{}: folder {} does not exist",
            path.display(),
            dir.display()
        ))
        .into());
    }
    Ok(())
}

/// Writes bytes through a temporary file and a rename.
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = path.with_extension(format!("{}.tmp", std::process::id()));
    std::fs::write(&tmp, bytes).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("renaming to {}", path.display()))
}

fn run_generate(args: GenerateArgs) -> Result<()> {
    check_output_dir(&args.output)?;
    if let Some(s) = &args.scene {
        check_output_dir(s)?;
    }
    let n = args.size as usize;
    let values = generate::heights(n, args.seed, args.style);
    generate::write_heightmap(&args.output, n, &values).context("writing the heightmap")?;
    println!("{}: {n}x{n} heightmap, seed {}", args.output.display(), args.seed);
    if let Some(scene_path) = &args.scene {
        let same_dir = args.output.parent().map(Path::to_path_buf).unwrap_or_default()
            == scene_path.parent().map(Path::to_path_buf).unwrap_or_default();
        let hm = if same_dir {
            args.output
                .file_name()
                .map(|f| f.to_string_lossy().into_owned())
                .unwrap_or_default()
        } else {
            std::fs::canonicalize(&args.output)
                .context("resolving the heightmap path")?
                .display()
                .to_string()
        };
        let stem = scene_path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "scene".into());
        let text = generate::scene_text(&hm, &format!("{stem}-lightmap.png"));
        write_atomic(scene_path, text.as_bytes()).context("writing the scene")?;
        println!("{}: scene", scene_path.display());
    }
    Ok(())
}
