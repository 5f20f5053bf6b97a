//! `lumel generate`: a deterministic fractal heightmap, optionally a scene with meshes.

use super::check_output_dir;
use anyhow::{Context, Result};
use clap::Args;
use lumel::lightmap::files;
use lumel::tools::generate::{self, Style};
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct GenerateArgs {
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

/// Writes the heightmap (and scene).
pub fn run(args: GenerateArgs) -> Result<bool> {
    check_output_dir(&args.output)?;
    if let Some(s) = &args.scene {
        check_output_dir(s)?;
    }
    let n = args.size as usize;
    let values = generate::heights(n, args.seed, args.style);
    generate::write_heightmap(&args.output, n, &values).context("writing the heightmap")?;
    outln!(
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
        files::write_bytes(scene_path, text.as_bytes()).context("writing the scene")?;
        outln!(
            "{}: scene{}",
            scene_path.display(),
            props_phrase(args.trees, args.rocks)
        );
    }
    Ok(true)
}

/// " with 3 trees and 1 rock", " with 2 rocks", or nothing without meshes.
fn props_phrase(trees: u32, rocks: u32) -> String {
    let count = |n: u32, one: &str| match n {
        0 => None,
        1 => Some(format!("1 {one}")),
        n => Some(format!("{n} {one}s")),
    };
    let parts: Vec<String> = [count(trees, "tree"), count(rocks, "rock")]
        .into_iter()
        .flatten()
        .collect();
    if parts.is_empty() {
        String::new()
    } else {
        format!(" with {}", parts.join(" and "))
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_scene_line_counts_only_what_is_there() {
        assert_eq!(super::props_phrase(0, 0), "");
        assert_eq!(super::props_phrase(1, 0), " with 1 tree");
        assert_eq!(super::props_phrase(3, 2), " with 3 trees and 2 rocks");
        assert_eq!(super::props_phrase(0, 1), " with 1 rock");
    }
}
