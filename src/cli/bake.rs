//! `lumel bake`: one scene to one lightmap file (and `--stats`).

use super::options::{ppl_arg, sigma_arg, Overrides, QualityArgs};
use super::{check_output, load_scene};
use anyhow::{Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use lumel::bake::backend::{self, wants_device};
use lumel::bake::region::{part_hash, Region};
use lumel::bake::{ms_since, Backend, BakeOptions, BakeOutput, BakeStats, Phase, Reduce};
use lumel::lightmap::files::{self, Format};
use lumel::lightmap::meta::FileMeta;
use lumel::lightmap::output::Outputs;
use lumel::lightmap::part::{crop, Lumels, Part, PartHeader, PartMeta};
use lumel::scene::quantity::Quantity;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Args, Debug)]
pub struct BakeArgs {
    /// The scene file (INI).
    scene: PathBuf,
    /// Output file [default: the scene's `lightmap` key]. (`--output` names what the
    /// lumels hold; the long form of `-o` is `--out`.)
    #[arg(short = 'o', long = "out", value_name = "OUT")]
    out: Option<PathBuf>,
    /// Which baker runs.
    #[arg(long, value_enum, default_value_t = Backend::Auto)]
    backend: Backend,
    /// Gaussian blur σ in lumels, 0 = off [default: [bake] blur, else 0].
    #[arg(long, value_parser = sigma_arg)]
    blur: Option<f32>,
    /// Output format [default: from the extension: .png → png8, .exr → exr, .tif/.tiff → tiff; others are refused].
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
    /// vulkan: count on the device (gpu) or read every frame back (readback; with bounces,
    /// every direction's pixel lists too, paired on the host).
    #[arg(long, value_enum, default_value_t = Reduce::Gpu)]
    reduce: Reduce,
    /// vulkan: enable the validation layer (also LUMEL_VALIDATION=1).
    #[arg(long)]
    validate: bool,
    /// vulkan: largest light-view tile side in pixels [default: 4096, capped by the device].
    #[arg(long, value_parser = clap::value_parser!(u32).range(16..=65536))]
    tile_max: Option<u32>,
    /// vulkan: light-camera pixels along the side of a lumel for the sky at K = 32 (scaled by √(32/K)); suns get four times as many [default: the quality's: 0.75 draft, 2.6 normal, 8.5 high (sun 3, 4, 8), doubled for scenes of small meshes, with their texels baked the sky's four times and the sun's eight; along the finer of a lumel's and a heightmap cell's side].
    #[arg(long, value_parser = ppl_arg)]
    pixels_per_lumel: Option<f64>,
    /// Bake only this window of the lightmap, U0,V0,W,H, into a part EXR for `merge`.
    #[arg(long, value_name = "U0,V0,W,H", value_parser = region_arg, conflicts_with_all = ["tiles", "tile_index"])]
    region: Option<Region>,
    /// Bake one of N row bands of about equal predicted cost into a part EXR.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=65536))]
    tiles: Option<u32>,
    /// Which band, 0-based [default: JOB_COMPLETION_INDEX, else SLURM_ARRAY_TASK_ID].
    #[arg(long, value_name = "I", requires = "tiles")]
    tile_index: Option<u32>,
    #[command(flatten)]
    quality: QualityArgs,
}

impl BakeArgs {
    fn overrides(&self) -> Overrides {
        Overrides {
            blur: self.blur,
            backend: Some(self.backend),
            reduce: Some(self.reduce),
            tile_max: self.tile_max,
            pixels_per_lumel: self.pixels_per_lumel,
            validate: self.validate,
            ..self.quality.overrides()
        }
    }
}

/// docs/cluster.md "Objects in parts": the part whose window holds lumel (0, 0)
/// writes the object atlas.
fn carries_atlas(r: Region) -> bool {
    r.u0 == 0 && r.v0 == 0
}

/// docs/cluster.md "Bounces in parts": a bounce reads every lumel's light, so a part
/// with bounces bakes E_0 and every bounce but the last over the whole map (and the
/// atlas, which the meshes reflect from, in every part). The cpu's last bounce gathers
/// the part's rows alone (and the texels only in the part that carries them); Vulkan
/// bakes whole and crops.
fn whole_for_bounces(opts: &mut BakeOptions, r: Region) {
    opts.rows = None;
    opts.region = None;
    opts.keep_objects = true;
    opts.last_bounce = Some(lumel::cpu::bounce::Scope {
        rows: [r.v0, r.v0 + r.h],
        texels: opts.objects && carries_atlas(r),
    });
}

/// The header of the part of window `r` (merge blurs the whole by `blur`) of a bake of
/// `scene` with `opts` by `backend`.
pub(super) fn part_header(
    scene: &lumel::scene::Scene,
    opts: &BakeOptions,
    backend: &str,
    (r, blur): (Region, f32),
    meta: &FileMeta,
) -> PartHeader {
    PartHeader {
        window: r,
        full: opts.size,
        hash: part_hash(scene, opts, backend),
        blur,
        meta: PartMeta::of(meta, opts.size.0, r),
    }
}

/// Bakes, writes the lightmap (and stats) and prints a one-line summary.
pub fn run(args: BakeArgs) -> Result<bool> {
    let start = Instant::now();
    if let Some(n) = args.threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n as usize)
            .build_global()
            .context("starting the worker threads")?;
    }
    let scene = load_scene(&args.scene, args.quiet)?;
    let load_ms = ms_since(start);
    let mut opts = args.overrides().options(&scene)?;
    let window = part_window(&args, &scene, &opts)?;
    let blur = opts.blur;
    if let Some(r) = window {
        as_part(&mut opts, r);
        // SPEC §2: the rows its covered lumels' fill reaches, cropped when written.
        lumel::bake::cover::widen_part(&scene, &mut opts);
    }
    if !args.quiet {
        for w in inapplicable_flags(&opts, args.tile_max.is_some()) {
            eprintln!("warning: {w}");
        }
        if opts.output != Quantity::Radiation {
            for (key, line) in &scene.radiation_keys {
                eprintln!(
                    "warning: {}:{line}: `{key}` is read by `output = radiation` alone; this bake of {} ignores it",
                    scene.path.display(),
                    opts.output.name()
                );
            }
        }
    }
    let out = output_path(&args, &scene)?;
    let format = output_format(&args, &out)?;
    if opts.output.energy() && matches!(format, Format::Png8 | Format::Png16) {
        return Err(lumel::Error::Usage(format!(
            "{}: {} is in Wh/m², beyond what a PNG holds; expected an .exr or .tif output",
            out.display(),
            opts.output.name()
        ))
        .into());
    }
    let meta = FileMeta::for_bake(&scene, opts.output, opts.size);
    if window.is_some() && format != Format::Exr {
        return Err(lumel::Error::Usage(format!(
            "{}: a part (--region, --tiles) is written as EXR; expected a .exr path",
            out.display()
        ))
        .into());
    }
    if let Some(p) = &args.stats {
        check_output(p).context("checking the stats path")?;
        lumel::lightmap::output::distinct(&[("-o", &out), ("--stats", p)])?;
    }
    refuse_overwriting_inputs(&scene, &out, args.stats.as_deref(), opts.objects)?;
    if opts.output == Quantity::Radiation {
        let job = super::radiation::Job {
            scene: &scene,
            opts: &opts,
            out: &out,
            exr: format == Format::Exr,
            meta: &meta,
            stats: args.stats.as_deref(),
            part: window.map(|r| (r, blur)),
            quiet: args.quiet,
            verbose: args.verbose,
        };
        return job.run(start, load_ms);
    }

    let bar = progress_bar(args.quiet, opts.size.1 as u64);
    let note = |msg: String| {
        if !args.quiet {
            bar.suspend(|| eprintln!("note: {msg}"));
        }
    };
    if opts.objects || opts.bounces > 0 {
        let (triangles, seconds) = lumel::geometry::objects::predicted_unwrap(&scene);
        if seconds >= 1.0 {
            note(format!(
                "laying out the object atlas: unwrapping {triangles} triangles (xatlas, about {seconds:.0} s on a 2-core machine)"
            ));
        }
    }
    let started = backend::start(
        opts.backend,
        opts.device.as_deref(),
        opts.validate,
        wants_device(&opts),
    )
    .context("starting vulkan")?;
    let BakeOutput {
        lightmap,
        mut stats,
        objects,
    } = super::guarded("baking", || {
        backend::bake(&scene, &opts, &started, load_ms, &bar, &note).map_err(Into::into)
    })
    .context("baking")?;
    bar.finish_and_clear();

    let t = Instant::now();
    if let Some(r) = window {
        let baked = BakeOutput {
            lightmap,
            stats,
            objects,
        };
        let part = PartJob {
            scene: &scene,
            opts: &opts,
            out: &out,
            meta: &meta,
            window: (r, blur),
        };
        return part.write(baked, &args, [start, t]);
    }
    let mut outputs = Outputs::new();
    files::stage(&mut outputs, &lightmap, &out, format, &meta).context("writing the lightmap")?;
    if let Some(o) = &objects {
        stage_objects(&mut outputs, o, &out, format, args.quiet)?;
    }
    stats.phases_ms.set(Phase::Write, ms_since(t));
    stats.total_ms = ms_since(start);
    stage_stats(&mut outputs, args.stats.as_deref(), &stats)?;
    outputs.commit().context("writing the lightmap")?;
    if args.verbose {
        print_phases(&stats);
    }
    outln!(
        "{}: {}x{} lumels, {} backend, {:.0} ms{}",
        out.display(),
        lightmap.width,
        lightmap.height,
        stats.backend_name(),
        stats.total_ms,
        summary(&stats)
    );
    Ok(true)
}

/// `opts` for a part of window `r`: no blur (merge blurs the whole), only its rows.
fn as_part(opts: &mut BakeOptions, r: Region) {
    opts.blur = 0.0;
    opts.rows = Some([r.v0, r.v0 + r.h]);
    opts.region = Some([r.u0, r.v0, r.w, r.h]);
    // docs/cluster.md: with objects on, the part holding lumel (0, 0) bakes the whole
    // atlas too — the cpu beside its rows, Vulkan by counting every pixel (a whole
    // bake, cropped) — and the others bake terrain alone.
    if opts.objects {
        opts.keep_objects = carries_atlas(r);
        if opts.keep_objects {
            opts.region = None;
        }
    }
    if opts.bounces > 0 {
        whole_for_bounces(opts, r);
    }
}

/// A light part's bake, to be written as its part file (and the atlas, and stats).
struct PartJob<'a> {
    scene: &'a lumel::scene::Scene,
    opts: &'a BakeOptions,
    out: &'a Path,
    meta: &'a FileMeta,
    /// The part's window and the blur the merge applies.
    window: (Region, f32),
}

impl PartJob<'_> {
    /// Writes the part cropped from `baked`; `[start, t]`: when the command and the
    /// writing began.
    fn write(self, baked: BakeOutput, args: &BakeArgs, [start, t]: [Instant; 2]) -> Result<bool> {
        let BakeOutput {
            lightmap,
            mut stats,
            objects,
        } = baked;
        let (r, blur) = self.window;
        let (out, opts) = (self.out, self.opts);
        let part = Part {
            header: part_header(self.scene, opts, stats.backend_name(), (r, blur), self.meta),
            lumels: Lumels::Light(crop(&lightmap, r)),
        };
        let mut outputs = Outputs::new();
        outputs
            .stage(out, |tmp| lumel::lightmap::part::encode(&part, tmp))
            .context("writing the part")?;
        // With bounces every part lights the atlas; the one holding lumel (0, 0) keeps it.
        let objects = objects.filter(|_| carries_atlas(r));
        if let Some(o) = &objects {
            stage_objects(&mut outputs, o, out, Format::Exr, args.quiet)?;
        }
        stats.phases_ms.set(Phase::Write, ms_since(t));
        stats.total_ms = ms_since(start);
        stage_stats(&mut outputs, args.stats.as_deref(), &stats)?;
        outputs.commit().context("writing the part")?;
        outln!(
            "{}: part {} of a {}x{} lightmap, {} backend, {:.0} ms{}",
            out.display(),
            r.text(),
            opts.size.0,
            opts.size.1,
            stats.backend_name(),
            stats.total_ms,
            if objects.is_some() {
                ", with the object atlas"
            } else {
                ""
            }
        );
        Ok(true)
    }
}

/// Refuses, before the work, any output of the bake — the lightmap, `--stats`, the
/// object atlas and its JSON — that is one of the files the scene reads.
fn refuse_overwriting_inputs(
    scene: &lumel::scene::Scene,
    out: &Path,
    stats: Option<&Path>,
    objects: bool,
) -> Result<()> {
    let (atlas, json) = lumel::bake::objects::paths(out);
    let mut outputs: Vec<(&str, &Path)> = vec![("-o", out)];
    if let Some(p) = stats {
        outputs.push(("--stats", p));
    }
    if objects {
        outputs.push(("the object atlas", &atlas));
        outputs.push(("the object atlas's JSON", &json));
    }
    lumel::lightmap::output::not_inputs(&outputs, &scene.inputs)?;
    Ok(())
}

/// Stages the object atlas and its JSON beside the lightmap `out` (docs/objects.md),
/// saying on stderr what laying it out warned of.
fn stage_objects(
    outputs: &mut Outputs,
    o: &lumel::bake::objects::BakedObjects,
    out: &Path,
    format: Format,
    quiet: bool,
) -> Result<()> {
    if !quiet {
        for w in &o.atlas.warnings {
            eprintln!("warning: {w}");
        }
    }
    let text = serde_json::to_string_pretty(&o.json()).context("encoding the atlas JSON")?;
    // An empty atlas (every mesh opted out) has no image, only its JSON.
    let image = (o.atlas.texel_count() > 0).then_some(&o.lightmap);
    super::stage_atlas(outputs, image, &text, out, format)
}

/// Stages the `--stats` JSON beside the lightmap, so both land together or neither.
pub(super) fn stage_stats(
    outputs: &mut Outputs,
    path: Option<&Path>,
    stats: &BakeStats,
) -> Result<()> {
    let Some(path) = path else { return Ok(()) };
    let json = serde_json::to_string_pretty(stats).context("encoding stats")?;
    outputs
        .stage(path, |tmp| {
            lumel::lightmap::output::write_file(tmp, json.as_bytes())
        })
        .context("writing the stats")
}

/// The part a `--region` or `--tiles` bake makes, checked against the lightmap's size;
/// None for a whole bake.
fn part_window(
    args: &BakeArgs,
    scene: &lumel::scene::Scene,
    opts: &BakeOptions,
) -> Result<Option<Region>> {
    let usage = |m: String| anyhow::Error::new(lumel::Error::Usage(m));
    if let Some(r) = args.region {
        if !r.fits(opts.size) {
            return Err(usage(format!(
                "--region {} lies outside the {}x{} lightmap",
                r.text(),
                opts.size.0,
                opts.size.1
            )));
        }
        return Ok(Some(r));
    }
    let Some(n) = args.tiles else {
        return Ok(None);
    };
    let index = match args.tile_index {
        Some(i) => i,
        None => tile_index_from_env()?.ok_or_else(|| {
            usage("--tiles needs --tile-index, or JOB_COMPLETION_INDEX or SLURM_ARRAY_TASK_ID set to a whole number".into())
        })?,
    };
    if index >= n || n > opts.size.1 {
        return Err(usage(format!(
            "tile {index} of {n}: expected an index below {n} and at most {} bands (the lightmap's rows)",
            opts.size.1
        )));
    }
    let costs = lumel::bake::region::row_costs(scene, opts);
    Ok(Some(lumel::bake::region::band(
        &costs,
        n,
        index,
        opts.size.0,
    )))
}

/// The band index a batch engine gives: Kubernetes Indexed Jobs' JOB_COMPLETION_INDEX,
/// else Slurm arrays' SLURM_ARRAY_TASK_ID.
/// A variable that is set must parse, even when the other would do.
fn tile_index_from_env() -> Result<Option<u32>> {
    let k8s = lumel::env::index("JOB_COMPLETION_INDEX")?;
    let slurm = lumel::env::index("SLURM_ARRAY_TASK_ID")?;
    Ok(k8s.or(slurm))
}

fn region_arg(s: &str) -> std::result::Result<Region, String> {
    Region::parse(s).ok_or_else(|| "expected U0,V0,W,H: four whole numbers, W and H above 0".into())
}

/// `-o`, else the scene's `lightmap` key; its folder must exist.
fn output_path(args: &BakeArgs, scene: &lumel::scene::Scene) -> Result<PathBuf> {
    let out = args
        .out
        .clone()
        .or_else(|| scene.terrain.lightmap.clone())
        .ok_or_else(|| {
            lumel::Error::Usage(format!(
                "{}: no output: give -o OUT or a `lightmap` key in [terrain]",
                scene.path.display()
            ))
        })?;
    check_output(&out).context("checking the output path")?;
    Ok(out)
}

/// `--format`, else the extension's.
fn output_format(args: &BakeArgs, out: &Path) -> Result<Format> {
    args.format.or_else(|| Format::from_path(out)).ok_or_else(|| {
        lumel::Error::Usage(format!(
            "{}: cannot tell the format from the extension; use .png, .exr or .tif, or --format png8|png16|exr|tiff",
            out.display()
        ))
        .into()
    })
}

/// A bar over `rows` on a terminal; hidden with `quiet` or when stderr is not one.
pub(super) fn progress_bar(quiet: bool, rows: u64) -> ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let b = ProgressBar::with_draw_target(Some(rows), ProgressDrawTarget::stderr());
    b.set_style(
        ProgressStyle::with_template("{spinner} {msg} [{bar:40}] {pos}/{len} {eta}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    b.set_message("baking");
    b
}

/// `-v`: the Vulkan bake's shape, then every phase.
pub(super) fn print_phases(stats: &BakeStats) {
    if let Some(v) = stats.vulkan() {
        eprintln!("{:>10} {}", "device", v.device);
        let reduce = match v.reduce {
            Reduce::Gpu => "gpu",
            Reduce::Readback => "readback",
        };
        eprintln!("{:>10} {reduce}", "reduce");
        eprintln!(
            "{:>10} {} per direction, {} directions",
            "passes", v.passes, v.directions
        );
        eprintln!(
            "{:>10} {}x{} ({} {} at most)",
            "fb",
            v.framebuffer[0],
            v.framebuffer[1],
            v.tiles,
            if v.tiles == 1 { "tile" } else { "tiles" }
        );
        eprintln!("{:>10} {}", "pixels", v.pixels);
        eprintln!("{:>10} {} bytes", "read back", v.bytes_read_back);
    }
    for (phase, ms) in stats.phases_ms.iter() {
        eprintln!("{:>10} {ms:>10.1} ms", phase.name());
    }
    eprintln!("{:>10} {:>10.1} ms", "total", stats.total_ms);
}

/// The end of the summary line: the backend's work.
fn summary(stats: &BakeStats) -> String {
    let objects = stats.objects.as_ref().map_or(String::new(), |o| {
        format!(
            "; objects: {}x{} atlas, {} texels mapped",
            o.atlas[0], o.atlas[1], o.mapped_texels
        )
    });
    backend_summary(stats) + &objects
}

fn backend_summary(stats: &BakeStats) -> String {
    match (stats.cpu(), stats.vulkan()) {
        (Some(c), _) => {
            // A sky-view factor traces no rays on open terrain (horizons are walked, not
            // sampled): say what was done rather than "0 rays, 0.00 M rays/s".
            let mut s = format!(", {} rays", c.rays);
            if c.rays > 0 {
                s += &format!(", {:.2} M rays/s", c.rays_per_s / 1e6);
            }
            if c.horizon_walks > 0 {
                s += &format!(", {} horizon walks", c.horizon_walks);
            }
            s
        }
        (_, Some(v)) => format!(
            " on {}, {} pixels counted, {} bytes read back",
            v.device, v.pixels, v.bytes_read_back
        ),
        _ => String::new(),
    }
}

/// The options given that the chosen backend does not use (docs/command-line.md lists which are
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
    if opts.output == Quantity::Radiation {
        let unused = [
            (opts.blur > 0.0, "blur (flag or [bake])"),
            (opts.sky_samples.is_some(), "sky samples (flag or [bake])"),
            (opts.seed.is_some(), "[bake] seed"),
        ];
        for (_, what) in unused.iter().filter(|(given, _)| *given) {
            out.push(format!("{what} does not apply to radiation (its bands are r.sun's model at the quality's points); ignored"));
        }
    }
    out
}
