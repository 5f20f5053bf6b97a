//! Argument parsing and the subcommands (SPEC §6).

use anyhow::{Context, Result};
use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use lumel::bake::{self, Backend, BakeOptions, BakeOutput, Reduce};
use lumel::compare;
use lumel::generate::{self, Style};
use lumel::gpu::GpuError;
use lumel::heatmap;
use lumel::output::{self, Format};
use lumel::profile::{self, Variant, VariantProfile};
use lumel::quality::Quality;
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
    /// List the Vulkan devices.
    Devices(DevicesArgs),
    /// Compare two lightmaps (PNG 8/16-bit or EXR).
    Compare(CompareArgs),
    /// Bake repeatedly with each backend and print the 2007 phase table.
    Profile(ProfileArgs),
    /// Render a picture of the lit terrain (material × lightmap) from a camera.
    Preview(PreviewArgs),
}

#[derive(Args, Debug)]
struct PreviewArgs {
    /// The scene file.
    scene: PathBuf,
    /// The lightmap to show [default: bake the scene first].
    #[arg(long, value_name = "LM.png|LM.exr")]
    lightmap: Option<PathBuf>,
    /// The picture to write (PNG, sRGB).
    #[arg(short, long, value_name = "VIEW.png")]
    output: PathBuf,
    /// Where the camera stands [default: a three-quarter view above the terrain].
    #[arg(long, value_name = "X,Y,Z", value_parser = vec3_arg, allow_hyphen_values = true)]
    camera: Option<glam::Vec3>,
    /// The point the camera looks at [default: the terrain's centre].
    #[arg(long, value_name = "X,Y,Z", value_parser = vec3_arg, allow_hyphen_values = true)]
    look_at: Option<glam::Vec3>,
    /// Vertical field of view, degrees.
    #[arg(long, default_value_t = lumel::camera::DEFAULT_FOV)]
    fov: f32,
    /// Picture width in pixels.
    #[arg(long, default_value_t = 960)]
    width: u32,
    /// Picture height in pixels.
    #[arg(long, default_value_t = 600)]
    height: u32,
    /// Who renders (and bakes, without --lightmap): cpu, vulkan, or vulkan when there is
    /// a device.
    #[arg(long, value_enum, default_value_t = Backend::Auto)]
    backend: Backend,
    /// Vulkan device index or name.
    #[arg(long)]
    device: Option<String>,
    /// Enable the Vulkan validation layer.
    #[arg(long)]
    validate: bool,
    /// No notes on stderr.
    #[arg(long)]
    quiet: bool,
}

fn vec3_arg(s: &str) -> Result<glam::Vec3, String> {
    let v: Vec<f32> = s
        .split(',')
        .map(|x| x.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .map_err(|_| "expected X,Y,Z (three numbers)".to_string())?;
    match v[..] {
        [x, y, z] if v.iter().all(|c| c.is_finite()) => Ok(glam::Vec3::new(x, y, z)),
        _ => Err("expected X,Y,Z (three finite numbers)".into()),
    }
}

#[derive(Args, Debug)]
struct ProfileArgs {
    /// The scene file.
    #[arg(required_unless_present = "replot")]
    scene: Option<PathBuf>,
    /// Timed runs per backend (after one warm-up run).
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..=1000))]
    runs: u32,
    /// Which backends, comma-separated.
    #[arg(long, value_enum, value_delimiter = ',', default_values_t = [Variant::Gpu, Variant::Readback, Variant::Cpu])]
    backends: Vec<Variant>,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
    /// Rerun over a generated terrain size (terrain=64,128,...: N×N heightmaps, no
    /// meshes) or a mesh count (meshes=0,10,...: scattered on the scene's terrain),
    /// writing a CSV and an SVG chart.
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
    /// Draw the chart of an earlier `--sweep` CSV again (to --chart), without baking.
    #[arg(long, value_name = "SWEEP.csv", conflicts_with_all = ["sweep", "scene"], requires = "chart")]
    replot: Option<PathBuf>,
    #[command(flatten)]
    quality: QualityArgs,
}

#[derive(Args, Debug)]
struct CompareArgs {
    /// The reference lightmap.
    #[arg(required_unless_present = "scene")]
    a: Option<PathBuf>,
    /// The lightmap compared with it.
    #[arg(required_unless_present = "scene")]
    b: Option<PathBuf>,
    /// Instead of two files: bake this scene with the cpu baker (A) and the vulkan baker
    /// (B) and compare them, by default against the SPEC §7 bounds.
    #[arg(long, conflicts_with_all = ["a", "b"])]
    scene: Option<PathBuf>,
    /// --scene: lightmap size [default: 256, as SPEC §7].
    #[arg(long, value_parser = size_arg, requires = "scene")]
    size: Option<(u32, u32)>,
    /// --scene: K sky directions [default: the scene's, else 32].
    #[arg(long, value_parser = clap::value_parser!(u32).range(0..=4096), requires = "scene")]
    sky_samples: Option<u32>,
    /// --scene: the quality the vulkan bake (B) is held to against the cpu baker at
    /// `reference` (A), with that quality's bounds (SPEC §7) [default: normal].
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

fn bound_arg(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        _ => Err("expected a number ≥ 0".into()),
    }
}

#[derive(Args, Debug)]
struct DevicesArgs {
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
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
    /// vulkan: enable the validation layer (also LUMEL_VALIDATION=1).
    #[arg(long)]
    validate: bool,
    /// vulkan: largest light-view tile side in pixels [default: 4096, capped by the device].
    #[arg(long, value_parser = clap::value_parser!(u32).range(16..=65536))]
    tile_max: Option<u32>,
    /// vulkan: light-camera pixels along the side of a lumel for the sky at K = 32 (scaled by √(32/K)); suns get four times as many [default: 4].
    #[arg(long, value_parser = ppl_arg)]
    pixels_per_lumel: Option<f64>,
    #[command(flatten)]
    quality: QualityArgs,
}

fn ppl_arg(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && (0.25..=64.0).contains(&v) => Ok(v),
        _ => Err("expected a number from 0.25 to 64".into()),
    }
}

/// Flags that set a bake's size and quality, shared by `bake` and `profile`.
#[derive(Args, Debug)]
struct QualityArgs {
    /// Lightmap size, N or WxH [default: the scene's `lightmapsize`, else 256].
    #[arg(long, value_parser = size_arg)]
    size: Option<(u32, u32)>,
    /// K sky directions (0 = plain ambient) [default: [bake] skysamples, else 32].
    #[arg(long, value_parser = clap::value_parser!(u32).range(0..=4096))]
    sky_samples: Option<u32>,
    /// The promised error against the converged lightmap; each baker picks its
    /// samples, resolution and passes for it [default: [bake] quality, else normal].
    #[arg(long, value_enum)]
    quality: Option<Quality>,
    /// cpu: plain N×N samples per lumel instead of the quality's adaptive sampling
    /// [default: [bake] supersample].
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=64))]
    supersample: Option<u32>,
    /// vulkan: jittered passes per light direction [default: the quality's, 1].
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=64))]
    passes: Option<u32>,
    /// vulkan: device index or name (see `lumel devices`).
    #[arg(long)]
    device: Option<String>,
}

impl QualityArgs {
    /// Overrides the scene's settings with the flags given.
    fn apply(&self, opts: &mut BakeOptions) {
        if let Some(s) = self.size {
            opts.size = s;
        }
        if let Some(k) = self.sky_samples {
            opts.sky_samples = k;
        }
        if let Some(q) = self.quality {
            opts.quality = q;
        }
        if let Some(n) = self.supersample {
            opts.supersample = Some(n);
        }
        if let Some(p) = self.passes {
            opts.passes = Some(p);
        }
        if self.device.is_some() {
            opts.device = self.device.clone();
        }
    }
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
    /// With --scene: scatter this many trees (a glTF mesh written beside the scene).
    #[arg(long, default_value_t = 0, requires = "scene", value_parser = clap::value_parser!(u32).range(0..=100_000))]
    trees: u32,
    /// With --scene: scatter this many rocks (a Blitz3D mesh written beside the scene).
    #[arg(long, default_value_t = 0, requires = "scene", value_parser = clap::value_parser!(u32).range(0..=100_000))]
    rocks: u32,
}

fn size_arg(s: &str) -> Result<(u32, u32), String> {
    parse_size(s).ok_or_else(|| {
        format!(
            "expected N or WxH, whole numbers from 1 to {}",
            lumel::scene::MAX_LIGHTMAP_SIDE
        )
    })
}

fn sigma_arg(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(v) if v.is_finite() && (0.0..=256.0).contains(&v) => Ok(v),
        _ => Err("expected a blur σ from 0 to 256 lumels".into()),
    }
}

/// Runs the command line and maps errors to SPEC §6 exit statuses.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Bake(args) => run_bake(args),
        Command::Generate(args) => run_generate(args),
        Command::Devices(args) => run_devices(args),
        Command::Compare(args) => run_compare(args),
        Command::Profile(args) => run_profile(args),
        Command::Preview(args) => run_preview(args),
    };
    match result {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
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

fn run_bake(args: BakeArgs) -> Result<bool> {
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
    args.quality.apply(&mut opts);
    if let Some(b) = args.blur {
        opts.blur = b;
    }
    opts.backend = args.backend;
    opts.reduce = args.reduce;
    opts.tile_max = args.tile_max;
    opts.pixels_per_lumel = args.pixels_per_lumel;
    opts.validate = args.validate || std::env::var("LUMEL_VALIDATION").is_ok_and(|v| v == "1");
    if !args.quiet {
        for w in inapplicable_flags(&opts, args.tile_max.is_some()) {
            eprintln!("warning: {w}");
        }
    }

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
    let format = match args.format.or_else(|| Format::from_path(&out)) {
        Some(f) => f,
        None => {
            return Err(lumel::Error::Usage(format!(
                "{}: cannot tell the format from the extension; use .png or .exr, or --format png8|png16|exr",
                out.display()
            ))
            .into())
        }
    };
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
            ProgressStyle::with_template("{spinner} {msg} [{bar:40}] {pos}/{len} {eta}")
                .expect("valid template")
                .progress_chars("=> "),
        );
        b.set_message("baking");
        b
    };
    // One device start either way: auto tries Vulkan and falls back to the cpu baker
    // only when there is no loader or no device.
    let note = |msg: String| {
        if !args.quiet {
            bar.suspend(|| eprintln!("note: {msg}"));
        }
    };
    let BakeOutput {
        lightmap,
        mut stats,
    } = bake_with_backend(&scene, &opts, load_ms, &bar, &note)?;
    bar.finish_and_clear();

    let t = Instant::now();
    output::write(&lightmap, &out, format).context("writing the lightmap")?;
    stats.phase("write", bake::ms_since(t));
    stats.total_ms = bake::ms_since(start);
    if let Some(path) = &args.stats {
        let json = serde_json::to_string_pretty(&stats).context("encoding stats")?;
        output::write_bytes(path, json.as_bytes()).context("writing the stats")?;
    }
    if args.verbose {
        if let Some(dev) = &stats.device {
            eprintln!("{:>10} {dev}", "device");
            let reduce = match stats.reduce.unwrap_or(Reduce::Gpu) {
                Reduce::Gpu => "gpu",
                Reduce::Readback => "readback",
            };
            eprintln!("{:>10} {reduce}", "reduce");
            eprintln!(
                "{:>10} {} per direction, {} directions",
                "passes",
                stats.passes.unwrap_or(0),
                stats.directions.unwrap_or(0)
            );
            let fbs = stats.framebuffer.unwrap_or([0, 0]);
            let tiles = stats.tiles.unwrap_or(1);
            eprintln!(
                "{:>10} {}x{} ({tiles} {} at most)",
                "fb",
                fbs[0],
                fbs[1],
                if tiles == 1 { "tile" } else { "tiles" }
            );
            eprintln!("{:>10} {}", "pixels", stats.pixels.unwrap_or(0));
            eprintln!(
                "{:>10} {} bytes",
                "read back",
                stats.bytes_read_back.unwrap_or(0)
            );
        }
        for (name, ms) in &stats.phases_ms {
            eprintln!("{name:>10} {:>10.1} ms", ms.as_f64().unwrap_or(0.0));
        }
        eprintln!("{:>10} {:>10.1} ms", "total", stats.total_ms);
    }
    let extra = match (stats.rays, &stats.device) {
        (Some(r), _) => format!(
            ", {r} rays, {:.2} M rays/s",
            stats.rays_per_s.unwrap_or(0.0) / 1e6
        ),
        (None, Some(dev)) => format!(
            " on {dev}, {} pixels counted, {} bytes read back",
            stats.pixels.unwrap_or(0),
            stats.bytes_read_back.unwrap_or(0)
        ),
        _ => String::new(),
    };
    println!(
        "{}: {}x{} lumels, {} backend, {:.0} ms{extra}",
        out.display(),
        lightmap.width,
        lightmap.height,
        stats.backend,
        stats.total_ms
    );
    Ok(true)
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

fn run_devices(args: DevicesArgs) -> Result<bool> {
    let devices = lumel::gpu::list_devices().context("listing Vulkan devices")?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&devices).context("encoding devices")?
        );
        return Ok(true);
    }
    if devices.is_empty() {
        println!("no Vulkan devices (install a driver, e.g. mesa-vulkan-drivers for lavapipe)");
    }
    for d in &devices {
        println!("{}", d.line());
    }
    Ok(true)
}

fn run_generate(args: GenerateArgs) -> Result<bool> {
    check_output_dir(&args.output)?;
    if let Some(s) = &args.scene {
        check_output_dir(s)?;
    }
    let n = args.size as usize;
    let values = generate::heights(n, args.seed, args.style);
    generate::write_heightmap(&args.output, n, &values).context("writing the heightmap")?;
    println!(
        "{}: {n}x{n} heightmap, seed {}",
        args.output.display(),
        args.seed
    );
    if let Some(scene_path) = &args.scene {
        let same_dir = args
            .output
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_default()
            == scene_path
                .parent()
                .map(Path::to_path_buf)
                .unwrap_or_default();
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
        let mut text = format!(
            "; lumel generate -o {} --size {n} --seed {} --style {} --scene {} --trees {} --rocks {}\n{}",
            args.output.file_name().map(|f| f.to_string_lossy()).unwrap_or_default(),
            args.seed,
            format!("{:?}", args.style).to_lowercase(),
            scene_path.file_name().map(|f| f.to_string_lossy()).unwrap_or_default(),
            args.trees,
            args.rocks,
            generate::scene_text(&hm, &format!("{stem}-lightmap.png"))
        );
        if args.trees + args.rocks > 0 {
            let dir = scene_path.parent().unwrap_or(Path::new(""));
            generate::write_props(dir, &stem).context("writing the meshes")?;
            let placed = generate::scatter(&values, n, args.trees, args.rocks, args.seed as u64);
            text.push_str(&generate::mesh_sections(&placed, &stem));
        }
        output::write_bytes(scene_path, text.as_bytes()).context("writing the scene")?;
        println!(
            "{}: scene with {} trees and {} rocks",
            scene_path.display(),
            args.trees,
            args.rocks
        );
    }
    Ok(true)
}

fn run_preview(args: PreviewArgs) -> Result<bool> {
    let start = Instant::now();
    let scene = Scene::load(&args.scene).context("loading the scene")?;
    if !args.quiet {
        for w in &scene.warnings {
            eprintln!("warning: {w}");
        }
    }
    if args
        .output
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        != Some("png".into())
    {
        return Err(lumel::Error::Usage(format!(
            "{}: the preview is written as PNG; expected a .png path",
            args.output.display()
        ))
        .into());
    }
    check_output_dir(&args.output)?;
    let validate = args.validate || std::env::var("LUMEL_VALIDATION").is_ok_and(|v| v == "1");
    let terrain = lumel::terrain::Terrain::from_spec(&scene.terrain);
    let mesh_points: Vec<glam::Vec3> = scene
        .meshes
        .iter()
        .flat_map(|m| m.world_corners())
        .collect();
    let mut cam = lumel::camera::Camera::default_for(
        &terrain,
        &mesh_points,
        args.width.max(1),
        args.height.max(1),
        args.fov,
    );
    cam.width = args.width;
    cam.height = args.height;
    if let Some(t) = args.look_at {
        cam.target = t;
    }
    if let Some(e) = args.camera {
        cam.eye = e;
    }
    cam.check(&terrain).map_err(lumel::Error::Usage)?;
    let note = |msg: String| {
        if !args.quiet {
            eprintln!("note: {msg}");
        }
    };
    let lightmap = match &args.lightmap {
        Some(p) => output::read(p).context("reading the lightmap")?,
        None => {
            let mut opts = BakeOptions::from_scene(&scene);
            opts.backend = args.backend;
            opts.device = args.device.clone();
            opts.validate = validate;
            let bar = ProgressBar::hidden();
            let out = bake_with_backend(&scene, &opts, 0.0, &bar, &note)?;
            note(format!(
                "baked the lightmap with the {} baker in {:.0} ms (--lightmap to show a baked one)",
                out.stats.backend, out.stats.total_ms
            ));
            out.lightmap
        }
    };
    let prepared = lumel::preview::PreviewScene::new(&scene, terrain, lightmap)
        .context("preparing the preview")?;
    let cpu = |why: Option<String>| {
        if let Some(w) = why {
            note(format!("rendering on the cpu: {w}"));
        }
        (
            lumel::preview::render_cpu(&prepared, &scene.mesh_triangles(), &cam),
            "cpu".to_string(),
        )
    };
    let (rgb, by) = match args.backend {
        Backend::Cpu => cpu(None),
        Backend::Vulkan => lumel::gpu::preview::render_on_device(
            &scene,
            &prepared,
            &cam,
            args.device.as_deref(),
            validate,
        )
        .context("rendering with vulkan")?,
        Backend::Auto => match lumel::gpu::preview::render_on_device(
            &scene,
            &prepared,
            &cam,
            args.device.as_deref(),
            validate,
        ) {
            Ok(r) => r,
            Err(lumel::Error::Gpu(e @ (GpuError::NoLoader(_) | GpuError::NoDevice))) => {
                cpu(Some(e.to_string()))
            }
            Err(e) => return Err(anyhow::Error::new(e).context("rendering with vulkan")),
        },
    };
    let img =
        image::RgbImage::from_raw(cam.width, cam.height, rgb).context("assembling the picture")?;
    let mut png = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .context("encoding the picture")?;
    output::write_bytes(&args.output, &png).context("writing the picture")?;
    println!(
        "{}: {}x{} preview, rendered by {by}, {:.0} ms",
        args.output.display(),
        cam.width,
        cam.height,
        bake::ms_since(start)
    );
    Ok(true)
}

/// The options given that the chosen backend does not use (SPEC §6 lists which are
/// whose), one line each; auto may run either, so nothing is said for it.
fn inapplicable_flags(opts: &BakeOptions, tile_max: bool) -> Vec<String> {
    let mut out = Vec::new();
    match opts.backend {
        Backend::Cpu => {
            let vulkan_only = [
                (opts.passes.is_some(), "--passes"),
                (opts.pixels_per_lumel.is_some(), "--pixels-per-lumel"),
                (opts.reduce == Reduce::Readback, "--reduce readback"),
                (tile_max, "--tile-max"),
                (opts.device.is_some(), "--device"),
            ];
            for (given, flag) in vulkan_only {
                if given {
                    out.push(format!(
                        "{flag} applies to the vulkan baker; ignored with --backend cpu"
                    ));
                }
            }
        }
        Backend::Vulkan => {
            if opts.supersample.is_some() {
                out.push("supersample (flag or [bake]) applies to the cpu baker; ignored with --backend vulkan".into());
            }
            if opts.seed.is_some() {
                out.push(
                    "[bake] seed (the cpu's sky rotation) is ignored with --backend vulkan".into(),
                );
            }
        }
        Backend::Auto => {}
    }
    out
}

/// Bakes with `opts.backend`. Auto starts Vulkan once, looks at the device and the
/// scene (see [`lumel::auto`]) and says on stderr which baker it runs and why.
fn bake_with_backend(
    scene: &Scene,
    opts: &BakeOptions,
    load_ms: f64,
    bar: &ProgressBar,
    note: &dyn Fn(String),
) -> Result<BakeOutput> {
    match opts.backend {
        Backend::Cpu => return bake::bake_cpu(scene, opts, load_ms, bar).context("baking"),
        Backend::Vulkan => {
            return lumel::gpu::bake(scene, opts, load_ms, bar).context("baking with vulkan")
        }
        Backend::Auto => {}
    }
    let start = Instant::now();
    let ctx = if opts.quality == lumel::quality::Quality::Reference {
        None
    } else {
        match lumel::gpu::Context::new(opts.device.as_deref(), opts.validate) {
            Ok(ctx) => Some(ctx),
            Err(e @ (GpuError::NoLoader(_) | GpuError::NoDevice)) => {
                note(format!("using the cpu baker: {e}"));
                return bake::bake_cpu(scene, opts, load_ms, bar).context("baking");
            }
            Err(e) => return Err(anyhow::Error::new(e).context("starting vulkan")),
        }
    };
    let init_ms = bake::ms_since(start);
    let decision = lumel::auto::decide(scene, opts, ctx.as_ref().map(|c| &c.info));
    match (decision.choice, &ctx) {
        (lumel::auto::Choice::Vulkan, Some(ctx)) => {
            note(format!("auto: vulkan baker ({})", decision.reason));
            lumel::gpu::bake_on(ctx, scene, opts, bar, load_ms, init_ms, start)
                .context("baking with vulkan")
        }
        _ => {
            drop(ctx);
            note(format!("auto: cpu baker ({})", decision.reason));
            bake::bake_cpu(scene, opts, load_ms + init_ms, bar).context("baking")
        }
    }
}

/// Prints the metrics and checks the bounds; `Ok(false)` when a bound is exceeded.
/// `compare --scene`: both bakers on one scene, SPEC §7 settings by default.
fn bake_both(
    args: &mut CompareArgs,
    scene_path: &Path,
) -> Result<(lumel::lightmap::Lightmap, lumel::lightmap::Lightmap)> {
    let scene = Scene::load(scene_path).context("loading the scene")?;
    for w in &scene.warnings {
        eprintln!("warning: {w}");
    }
    let mut opts = BakeOptions::from_scene(&scene);
    opts.size = args.size.unwrap_or((256, 256));
    if let Some(k) = args.sky_samples {
        opts.sky_samples = k;
    }
    if args.passes.is_some() {
        opts.passes = args.passes;
    }
    opts.device = args.device.clone();
    opts.blur = 0.0;
    let quality = args.quality.unwrap_or(Quality::Normal);
    if quality == Quality::Reference {
        return Err(lumel::Error::Usage(
            "compare --scene --quality reference: A is the cpu baker at reference already; pick draft, normal or high for B".into(),
        )
        .into());
    }
    opts.quality = quality;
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
    let b = lumel::gpu::bake(&scene, &opts, 0.0, &lumel::progress::NoProgress)
        .context("baking with vulkan")?;
    args.max_mae = args.max_mae.or(Some(quality.bound().mae));
    args.max_p99 = args.max_p99.or(Some(quality.bound().p99));
    Ok((a.lightmap, b.lightmap))
}

fn run_compare(mut args: CompareArgs) -> Result<bool> {
    let (a, b, a_name, b_name) = match (args.scene.clone(), args.a.clone(), args.b.clone()) {
        (Some(scene), _, _) => {
            let (a, b) = bake_both(&mut args, &scene)?;
            (a, b, "cpu".to_string(), "vulkan".to_string())
        }
        (None, Some(pa), Some(pb)) => (
            output::read(&pa).context("reading A")?,
            output::read(&pb).context("reading B")?,
            pa.display().to_string(),
            pb.display().to_string(),
        ),
        _ => return Err(lumel::Error::Usage("compare needs A and B, or --scene".into()).into()),
    };
    let m = compare::compare(&a, &b, &a_name, &b_name)?;
    let mut scale = None;
    if let Some(path) = &args.diff {
        check_output_dir(path)?;
        let d = compare::abs_diff_map(&a, &b);
        let top = d.iter().copied().fold(0.0f32, f32::max).max(1.0 / 255.0);
        let img = heatmap::render(&d, a.width, a.height, top);
        output::write_atomic(path, |tmp| {
            img.save_with_format(tmp, image::ImageFormat::Png)
                .map_err(|source| lumel::Error::Encode {
                    path: tmp.to_path_buf(),
                    source,
                })
        })
        .context("writing the heatmap")?;
        scale = Some(top);
    }
    let mut failed = Vec::new();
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
        println!(
            "{}",
            serde_json::to_string_pretty(&v).context("encoding metrics")?
        );
    } else {
        println!(
            "{:<8} {:>10} {:>10} {:>8} {:>10} {:>10} {:>9} {:>9}",
            "", "mean|Δ|", "RMSE", "PSNR dB", "max|Δ|", "p99|Δ|", ">1/255", ">0.02"
        );
        let row = |name: &str, s: &compare::Stats| {
            let psnr = s
                .psnr
                .map(|p| format!("{p:.2}"))
                .unwrap_or_else(|| "inf".into());
            println!(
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
        if let (Some(s), Some(p)) = (scale, &args.diff) {
            println!(
                "heatmap {}: black = 0, white = {s:.6} (max |Δ|), colour map inferno",
                p.display()
            );
        }
    }
    for f in &failed {
        eprintln!("bound exceeded: {f}");
    }
    Ok(failed.is_empty())
}

fn run_profile(args: ProfileArgs) -> Result<bool> {
    if let (Some(csv), Some(chart)) = (&args.replot, &args.chart) {
        let text = std::fs::read_to_string(csv)
            .map_err(|e| lumel::Error::input(csv, 0, format!("cannot read: {e}")))?;
        if text.starts_with("scene,backend,quality,") {
            let points = lumel::quality_sweep::points_from_csv(&text)
                .map_err(|e| lumel::Error::input(csv, 0, e))?;
            check_output_dir(chart)?;
            let title = args.title.clone().unwrap_or_else(|| {
                format!(
                    "error against time ({})",
                    csv.file_name()
                        .map(|f| f.to_string_lossy())
                        .unwrap_or_default()
                )
            });
            lumel::quality_sweep::write_chart(chart, &title, &points)
                .context("writing the chart")?;
            println!("{}: chart", chart.display());
            return Ok(true);
        }
        let (param, values, series) =
            lumel::chart::series_from_csv(&text).map_err(|e| lumel::Error::input(csv, 0, e))?;
        check_output_dir(chart)?;
        let label = match param.as_str() {
            "terrain" => profile::SweepParam::Terrain.axis_label(),
            "meshes" => profile::SweepParam::Meshes.axis_label(),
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
        lumel::chart::write_svg(chart, &title, label, &values, &series)
            .context("writing the chart")?;
        println!("{}: chart", chart.display());
        return Ok(true);
    }
    let scene_path = args.scene.clone().context("no scene")?;
    let scene = Scene::load(&scene_path).context("loading the scene")?;
    let mut opts = BakeOptions::from_scene(&scene);
    args.quality.apply(&mut opts);
    opts.blur = 0.0;
    if let Some(sweep) = &args.sweep {
        return run_sweep(&args, sweep, &scene, &opts);
    }
    let results = profile_backends(&scene, &opts, &args.backends, args.runs)?;
    if args.json {
        let v = profile_json(&scene, &opts, args.runs, &results);
        println!(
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
    let name = sweep.param.name();
    let csv_path = args
        .csv
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("lumel-sweep-{name}.csv")));
    let chart_path = args
        .chart
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("lumel-sweep-{name}.svg")));
    check_output_dir(&csv_path).context("checking the --csv path")?;
    check_output_dir(&chart_path).context("checking the --chart path")?;
    let mut csv = profile::csv_header();
    csv.push('\n');
    let mut points = Vec::new();
    let mut series: Vec<lumel::chart::Series> = args
        .backends
        .iter()
        .map(|v| lumel::chart::Series {
            label: v.label().to_string(),
            points: Vec::new(),
        })
        .collect();
    for &value in &sweep.values {
        let scene = profile::sweep_scene(base, sweep.param, value);
        eprintln!("{name} = {value}:");
        let results = profile_backends(&scene, opts, &args.backends, args.runs)?;
        for (r, s) in results.iter().zip(series.iter_mut()) {
            csv.push_str(&profile::csv_row(sweep.param, value, r));
            csv.push('\n');
            s.points.push((value, r.total_ms.median));
        }
        if args.json {
            let mut v = profile_json(&scene, opts, args.runs, &results);
            v["sweep"] = serde_json::json!({ "param": name, "value": value });
            points.push(v);
        } else {
            println!("## {name} = {value}");
            print_profile(&scene, opts, args.runs, &results);
            println!();
        }
    }
    output::write_bytes(&csv_path, csv.as_bytes()).context("writing the CSV")?;
    let title = args.title.clone().unwrap_or_else(|| {
        format!(
            "{}x{} lightmap, K = {}: bake time against {name}",
            opts.size.0, opts.size.1, opts.sky_samples
        )
    });
    lumel::chart::write_svg(
        &chart_path,
        &title,
        sweep.param.axis_label(),
        &sweep.values,
        &series,
    )
    .context("writing the chart")?;
    if args.json {
        println!(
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
        println!("{}: CSV", csv_path.display());
        println!("{}: chart", chart_path.display());
    }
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
    let csv_path = args
        .csv
        .clone()
        .unwrap_or_else(|| PathBuf::from("lumel-sweep-quality.csv"));
    let chart_path = args
        .chart
        .clone()
        .unwrap_or_else(|| PathBuf::from("lumel-sweep-quality.svg"));
    check_output_dir(&csv_path).context("checking the --csv path")?;
    check_output_dir(&chart_path).context("checking the --chart path")?;
    let qualities: Vec<Quality> = sweep
        .values
        .iter()
        .map(|&i| Quality::ALL[i as usize])
        .collect();
    let mut ref_opts = opts.clone();
    ref_opts.quality = Quality::Reference;
    ref_opts.supersample = None;
    eprintln!("baking the cpu reference...");
    let reference = bake::bake_cpu(scene, &ref_opts, 0.0, &lumel::progress::NoProgress)
        .context("baking the reference")?;
    let log = |m: String| eprintln!("{m}");
    let points = lumel::quality_sweep::sweep(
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
    let csv = lumel::quality_sweep::csv(&name, reference.stats.total_ms, &points);
    output::write_bytes(&csv_path, csv.as_bytes()).context("writing the CSV")?;
    let title = args.title.clone().unwrap_or_else(|| {
        format!(
            "{}: error against time, {}x{} lumels, K = {}",
            scene
                .path
                .file_name()
                .map(|f| f.to_string_lossy().into_owned())
                .unwrap_or_default(),
            opts.size.0,
            opts.size.1,
            opts.sky_samples
        )
    });
    lumel::quality_sweep::write_chart(&chart_path, &title, &points).context("writing the chart")?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({
                "scene": scene.path,
                "reference_ms": reference.stats.total_ms,
                "points": points,
            }))
            .context("encoding the profile")?
        );
    } else {
        println!(
            "{name}: {}x{} lumels, cpu reference {:.0} ms; median of {} runs",
            opts.size.0, opts.size.1, reference.stats.total_ms, args.runs
        );
        println!(
            "{:<16} {:<8} {:>10} {:>9} {:>9}  bound",
            "backend", "quality", "ms", "mean|Δ|", "p99|Δ|"
        );
        for p in &points {
            let b = p.quality.bound();
            println!(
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
        println!("{}: CSV", csv_path.display());
        println!("{}: chart", chart_path.display());
    }
    Ok(true)
}

/// The phase table of one scene's profile.
fn print_profile(scene: &Scene, opts: &BakeOptions, runs: u32, results: &[VariantProfile]) {
    let ratio = |a: Variant, b: Variant| profile_ratio(results, a, b);
    let args_runs = runs;
    println!(
        "{}: {}x{} lumels, K = {}, quality {} (cpu {}), vulkan passes {}; median (min–max) ms of {} runs",
        scene.path.display(), opts.size.0, opts.size.1, opts.sky_samples, opts.quality,
        bake::describe(bake::cpu_sampling(opts, scene)),
        opts.passes.map_or("of the quality".to_string(), |p| p.to_string()), args_runs
    );
    print!("{:<10}", "phase");
    for r in results {
        print!(" {:>26}", r.label);
    }
    println!();
    let cell = |s: &profile::Spread| format!("{:.1} ({:.1}–{:.1})", s.median, s.min, s.max);
    for p in profile::PHASES
        .iter()
        .map(|p| p.to_string())
        .chain(["total".to_string()])
    {
        print!("{p:<10}");
        for r in results {
            let s: profile::Spread = if p == "total" {
                r.total_ms
            } else {
                serde_json::from_value(r.phases_ms[&p].clone()).unwrap_or(profile::Spread {
                    median: 0.0,
                    min: 0.0,
                    max: 0.0,
                })
            };
            print!(" {:>26}", cell(&s));
        }
        println!();
    }
    print!("{:<10}", "read back");
    for r in results {
        print!(
            " {:>26}",
            r.bytes_read_back
                .map(|b| format!("{b} B"))
                .unwrap_or_else(|| "-".into())
        );
    }
    println!();
    print!("{:<10}", "work");
    for r in results {
        let w = match (r.pixels, r.rays, r.rays_per_s) {
            (Some(p), _, _) => format!("{p} px"),
            (_, Some(n), Some(rps)) => format!("{n} rays, {:.2} M/s", rps / 1e6),
            _ => "-".into(),
        };
        print!(" {w:>26}");
    }
    println!();
    if let Some(d) = results.iter().find_map(|r| r.device.clone()) {
        println!("device: {d}");
    }
    if let Some(x) = ratio(Variant::Readback, Variant::Gpu) {
        println!("readback / gpu total: {x:.3}x");
    }
    if let Some(x) = ratio(Variant::Cpu, Variant::Gpu) {
        println!("cpu / gpu total: {x:.3}x");
    }
}
