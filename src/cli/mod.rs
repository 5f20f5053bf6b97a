//! The `lumel` command line: one file per subcommand; `options` turns flags into
//! validated [`lumel::bake::BakeOptions`] in one step, for every subcommand that bakes.

mod bake;
mod compare;
mod devices;
mod generate;
mod options;
mod preview;
mod profile;

use anyhow::Result;
use clap::{Parser, Subcommand};
use std::path::Path;
use std::process::ExitCode;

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
}

/// Runs the command line and maps errors to SPEC §6 exit statuses.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Bake(args) => bake::run(args),
        Command::Generate(args) => generate::run(args),
        Command::Devices(args) => devices::run(args),
        Command::Compare(args) => compare::run(args),
        Command::Profile(args) => profile::run(args),
        Command::Preview(args) => preview::run(args),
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

/// Loads the scene and prints its warnings unless `quiet`.
fn load_scene(path: &Path, quiet: bool) -> Result<lumel::scene::Scene> {
    use anyhow::Context as _;
    let scene = lumel::scene::Scene::load(path).context("loading the scene")?;
    if !quiet {
        for w in &scene.warnings {
            eprintln!("warning: {w}");
        }
    }
    Ok(scene)
}
