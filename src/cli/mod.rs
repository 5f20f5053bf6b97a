//! The `lumel` command line: one file per subcommand; `options` turns flags into
//! validated [`lumel::bake::BakeOptions`] in one step, for every subcommand that bakes.

/// `println!` that ends the process quietly when stdout is a closed pipe (`lumel
/// compare … | head -2`) instead of panicking; results are written by then.
macro_rules! outln {
    () => {
        $crate::cli::write_out(format_args!("\n"))
    };
    ($($arg:tt)*) => {
        $crate::cli::write_out(format_args!("{}\n", format_args!($($arg)*)))
    };
}

/// `print!` with [`outln!`]'s handling of a closed pipe.
macro_rules! out {
    ($($arg:tt)*) => {
        $crate::cli::write_out(format_args!($($arg)*))
    };
}

mod bake;
mod compare;
mod devices;
mod export;
mod generate;
mod merge;
mod options;
mod preview;
mod profile;
mod radiation;
mod sky;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use lumel::geometry::objects::ObjectAtlas;
use lumel::lightmap::Lightmap;
use std::path::Path;
use std::process::ExitCode;

/// Bakes static lighting (lightmaps) for heightmap terrains.
#[derive(Parser, Debug)]
#[command(name = "lumel", version, about, propagate_version = true)]
struct Cli {
    /// Let a scene (and its mesh files) name files outside the scene's folder: absolute
    /// paths, `..`, links. Off by default, so a scene from elsewhere cannot read (or,
    /// through `lightmap`, overwrite) the baker's own files.
    #[arg(long, global = true)]
    allow_outside: bool,
    #[command(subcommand)]
    command: Command,
}

/// `--allow-outside`, for [`load_scene`].
static ALLOW_OUTSIDE: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

#[derive(Subcommand, Debug)]
enum Command {
    /// Bake a scene's lightmap.
    Bake(bake::BakeArgs),
    /// Generate a deterministic fractal heightmap (and optionally a scene file).
    Generate(generate::GenerateArgs),
    /// List the Vulkan devices.
    Devices(devices::DevicesArgs),
    /// Compare two lightmaps (PNG 8/16-bit or EXR).
    Compare(compare::CompareArgs),
    /// Bake repeatedly with each backend and print the 2007 phase table.
    Profile(profile::ProfileArgs),
    /// Render a picture of the lit terrain (material × lightmap) from a camera.
    Preview(preview::PreviewArgs),
    /// Merge the parts of a bake (`bake --region` or `--tiles`) into the lightmap.
    Merge(merge::MergeArgs),
    /// Write the baked scene as one binary glTF (.glb): terrain and meshes, lit.
    Export(export::ExportArgs),
    /// Write a Preetham clear sky as an equirectangular map (.exr) for `type = 5`.
    Sky(sky::SkyArgs),
}

/// On SIGINT or SIGTERM: remove any half-written output and exit 128 + the signal
/// (130, 143), as shells expect. The bakers write nothing before the end, and outputs go
/// through a temporary file and a rename, so nothing else can be left behind.
fn exit_on_signals() {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM]) else {
        return;
    };
    std::thread::spawn(move || {
        if let Some(sig) = signals.forever().next() {
            lumel::lightmap::files::remove_pending();
            eprintln!("interrupted (signal {sig}): nothing written");
            std::process::exit(128 + sig);
        }
    });
}

/// The last panic's message and place, recorded by the hook [`main`] installs.
static PANIC: std::sync::Mutex<Option<String>> = std::sync::Mutex::new(None);

/// Runs `work`; a panic inside it (lumel's or a dependency's, on any thread) becomes an
/// internal error naming `stage` (exit 1) instead of an abort with status 101.
pub(crate) fn guarded<T>(stage: &str, work: impl FnOnce() -> Result<T>) -> Result<T> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(work)) {
        Ok(r) => r,
        Err(_) => {
            let what = PANIC
                .lock()
                .ok()
                .and_then(|mut p| p.take())
                .unwrap_or_else(|| "a panic".into());
            Err(lumel::Error::Internal(format!(
                "{stage}: {what}; nothing written (please report this with the scene)"
            ))
            .into())
        }
    }
}

fn record_panics() {
    std::panic::set_hook(Box::new(|info| {
        let msg = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "a panic".into());
        let at = info
            .location()
            .map(|l| format!(" at {}:{}", l.file(), l.line()))
            .unwrap_or_default();
        if let Ok(mut p) = PANIC.lock() {
            p.get_or_insert(format!("panicked{at}: {msg}"));
        }
    }));
}

/// Runs the command line and maps errors to docs/command-line.md exit statuses.
pub fn main() -> ExitCode {
    exit_on_signals();
    record_panics();
    let cli = Cli::parse();
    ALLOW_OUTSIDE.store(cli.allow_outside, std::sync::atomic::Ordering::Relaxed);
    let name = command_name(&cli.command);
    let result = guarded(name, || run(cli.command));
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

fn command_name(c: &Command) -> &'static str {
    match c {
        Command::Bake(_) => "bake",
        Command::Generate(_) => "generate",
        Command::Devices(_) => "devices",
        Command::Compare(_) => "compare",
        Command::Profile(_) => "profile",
        Command::Preview(_) => "preview",
        Command::Merge(_) => "merge",
        Command::Export(_) => "export",
        Command::Sky(_) => "sky",
    }
}

fn run(command: Command) -> Result<bool> {
    // rayon silently ignores a value it cannot parse; a user who set it meant a number.
    lumel::env::parsed(
        "RAYON_NUM_THREADS",
        "a whole number of threads ≥ 1",
        |v| v.parse::<u32>().ok().filter(|&n| n >= 1),
    )?;
    match command {
        Command::Bake(args) => bake::run(args),
        Command::Generate(args) => generate::run(args),
        Command::Devices(args) => devices::run(args),
        Command::Compare(args) => compare::run(args),
        Command::Profile(args) => profile::run(args),
        Command::Preview(args) => preview::run(args),
        Command::Merge(args) => merge::run(args),
        Command::Export(args) => export::run(args),
        Command::Sky(args) => sky::run(args),
    }
}

/// Writes to stdout; a closed pipe ends the process with status 0 (what was asked for
/// is done; the reader just stopped reading), any other error with status 1.
pub(crate) fn write_out(args: std::fmt::Arguments) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    if let Err(e) = out.write_fmt(args).and_then(|_| out.flush()) {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(0);
        }
        eprintln!("error: writing to stdout: {e}");
        std::process::exit(1);
    }
}

/// An output path that cannot be written (a folder, a missing folder, a socket) is the
/// user's mistake: say so before the work.
fn check_output(path: &Path) -> Result<()> {
    lumel::lightmap::output::check(path)?;
    Ok(())
}

/// Loads the scene and prints its warnings unless `quiet`.
fn load_scene(path: &Path, quiet: bool) -> Result<lumel::scene::Scene> {
    use anyhow::Context as _;
    let allow = ALLOW_OUTSIDE.load(std::sync::atomic::Ordering::Relaxed);
    let scene = lumel::scene::Scene::load_with(path, allow).context("loading the scene")?;
    if !quiet {
        for w in &scene.warnings {
            eprintln!("warning: {w}");
        }
    }
    Ok(scene)
}

/// Refuses `-o OUT` when it is one of what `export` or `preview` reads: the scene's
/// files, the lightmap `lightmap`, the object atlas `atlas`.
fn refuse_overwriting(
    out: &Path,
    scene: &lumel::scene::Scene,
    lightmap: &Path,
    atlas: Option<&Path>,
) -> Result<()> {
    let mut more: Vec<(&str, &Path)> = vec![("the lightmap", lightmap)];
    if let Some(a) = atlas {
        more.push(("the object atlas", a));
    }
    lumel::lightmap::output::not_inputs(&[("-o", out)], &scene.inputs.with(&more))?;
    Ok(())
}

/// A lightmap to show or export, read and held to what a lightmap holds: a NaN or an
/// infinity is bad input naming the file and the first such lumel (it would be drawn
/// as black or white).
fn read_lightmap(path: &Path) -> Result<Lightmap> {
    let lm = lumel::lightmap::files::read(path)
        .with_context(|| format!("reading the lightmap {}", path.display()))?;
    finite_lumels(&lm, path, "lightmap")?;
    Ok(lm)
}

/// Bad input when `lm` (read from `path`, a `what`) holds a non-finite value.
fn finite_lumels(lm: &Lightmap, path: &Path, what: &str) -> Result<()> {
    match lm.first_non_finite() {
        Some((u, v, value)) => Err(lumel::Error::input(
            path,
            0,
            format!("the {what}'s lumel ({u}, {v}) is {value:?}; expected finite values"),
        )
        .into()),
        None => Ok(()),
    }
}

/// The object atlas of `scene` laid out again (docs/objects.md: the same scene, texel and
/// lightmap size give the same layout) and the atlas image at `path`, which must match
/// it; `lightmap` is the terrain's, of the same bake.
pub(crate) fn read_atlas(
    scene: &lumel::scene::Scene,
    path: &Path,
    lightmap: &Lightmap,
) -> Result<(ObjectAtlas, Lightmap)> {
    let image = lumel::lightmap::files::read_as(path, "an object atlas")
        .with_context(|| format!("reading the object atlas {}", path.display()))?;
    finite_lumels(&image, path, "object atlas")?;
    let size = (lightmap.width, lightmap.height);
    let atlas = ObjectAtlas::build(scene, scene.bake.texel, size)?;
    if [image.width, image.height] != atlas.size {
        return Err(lumel::Error::input(
            path,
            0,
            format!(
                "the object atlas is {}x{}; the scene with a {}x{} lightmap lays out {}x{} (bake the lightmap and its objects together, at the scene's `texel`)",
                image.width, image.height, lightmap.width, lightmap.height, atlas.size[0], atlas.size[1]
            ),
        )
        .into());
    }
    Ok((atlas, image))
}

/// The object atlas that goes with the lightmap `lightmap`: `given`, else
/// `LM-objects.<ext>` beside it when it is there.
pub(crate) fn atlas_beside(given: Option<&Path>, lightmap: &Path) -> Option<std::path::PathBuf> {
    given.map(Path::to_path_buf).or_else(|| {
        let (p, _) = lumel::bake::objects::paths(lightmap);
        p.exists().then_some(p)
    })
}

/// Stages an object atlas (None: an empty one, which has its JSON only) and its JSON
/// text beside the lightmap `out`, in `format`, as a bake writes them.
pub(crate) fn stage_atlas(
    outputs: &mut lumel::lightmap::output::Outputs,
    image: Option<&Lightmap>,
    json: &str,
    out: &Path,
    format: lumel::lightmap::files::Format,
) -> Result<()> {
    let (atlas_path, json_path) = lumel::bake::objects::paths(out);
    lumel::lightmap::output::distinct(&[("-o", out), ("the object atlas", &atlas_path)])?;
    if let Some(img) = image {
        let meta = lumel::lightmap::meta::FileMeta::default();
        lumel::lightmap::files::stage(outputs, img, &atlas_path, format, &meta)
            .context("writing the object atlas")?;
    }
    outputs
        .stage(&json_path, |tmp| {
            lumel::lightmap::output::write_file(tmp, json.as_bytes())
        })
        .context("writing the atlas JSON")
}
