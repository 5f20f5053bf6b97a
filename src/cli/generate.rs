//! `lumel generate`: a deterministic fractal heightmap, optionally a scene with meshes
//! and a material texture; or, with `--material` and an existing `--scene` but no
//! `-o`, a material texture for that scene's terrain.

use super::check_output;
use anyhow::{Context, Result};
use clap::Args;
use lumel::geometry::terrain::Terrain;
use lumel::lightmap::files;
use lumel::tools::generate::{self, Style};
use lumel::tools::material;
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct GenerateArgs {
    /// The heightmap to write (16-bit grey PNG). Without it, `--material` paints the
    /// terrain of the existing `--scene`.
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Heightmap size in pixels, N or WxH.
    #[arg(long, default_value = "256", value_parser = heightmap_size_arg)]
    size: (u32, u32),
    /// Noise seed (also of the material's detail noise).
    #[arg(long, default_value_t = 1)]
    seed: u32,
    /// Terrain style.
    #[arg(long, value_enum, default_value_t = Style::Hills)]
    style: Style,
    /// Also write a ready-to-bake scene file here (with `-o`); without `-o`, the
    /// existing scene whose terrain `--material` paints.
    #[arg(long, value_name = "SCENE.ini")]
    scene: Option<PathBuf>,
    /// Also write a material texture (8-bit sRGB PNG) painted from the terrain by slope
    /// and height: grass, scree, rock, snow.
    #[arg(long, value_name = "OUT.png")]
    material: Option<PathBuf>,
    /// With --scene: scatter this many trees (a glTF mesh written beside the scene).
    #[arg(long, default_value_t = 0, requires = "scene", value_parser = clap::value_parser!(u32).range(0..=100_000))]
    trees: u32,
    /// With --scene: scatter this many rocks (a Blitz3D mesh written beside the scene).
    #[arg(long, default_value_t = 0, requires = "scene", value_parser = clap::value_parser!(u32).range(0..=100_000))]
    rocks: u32,
}

fn heightmap_size_arg(s: &str) -> Result<(u32, u32), String> {
    match lumel::scene::parse_size(s) {
        Some((w, h)) if w.min(h) >= 2 && w.max(h) <= 8192 => Ok((w, h)),
        _ => Err("expected N or WxH, whole numbers from 2 to 8192".into()),
    }
}

/// Writes the heightmap (and scene, and material), or a material for a scene.
pub fn run(args: GenerateArgs) -> Result<bool> {
    let Some(output) = args.output.clone() else {
        return match (&args.material, &args.scene) {
            (Some(m), Some(s)) => paint_scene(m, s, args.seed),
            _ => Err(lumel::Error::Usage(
                "`lumel generate` needs -o HEIGHTMAP.png, or --material OUT.png with an existing --scene SCENE.ini".into(),
            )
            .into()),
        };
    };
    for p in [Some(&output), args.material.as_ref()]
        .into_iter()
        .flatten()
    {
        check_output(p)?;
        png_path(p)?;
    }
    if let Some(p) = &args.scene {
        check_output(p)?;
    }
    let mut named = vec![("-o", output.as_path())];
    named.extend(args.material.as_deref().map(|m| ("--material", m)));
    named.extend(args.scene.as_deref().map(|s| ("--scene", s)));
    lumel::lightmap::output::distinct(&named)?;
    let (w, h) = (args.size.0 as usize, args.size.1 as usize);
    let values = generate::heights(w, h, args.seed, args.style);
    generate::write_heightmap(&output, w, h, &values).context("writing the heightmap")?;
    outln!(
        "{}: {w}x{h} heightmap, seed {}",
        output.display(),
        args.seed
    );
    let dims = [w, h];
    if let Some(m) = &args.material {
        let [sx, sz] = generate::scene_size(dims);
        let heights = values.iter().map(|v| v * generate::SCENE_HEIGHT).collect();
        let terrain = Terrain::from_heights_rect(w, h, [sx, sz], heights);
        write_material(m, &terrain, args.seed)?;
    }
    if let Some(scene_path) = &args.scene {
        write_scene(&args, &output, scene_path, &values, dims)?;
    }
    Ok(true)
}

/// `generate` writes PNG (16-bit heightmaps, 8-bit materials): a path that says
/// otherwise (`g.exr`, `g.txt`) is refused rather than filled with PNG bytes.
fn png_path(p: &Path) -> Result<()> {
    match p.extension().and_then(|e| e.to_str()) {
        Some(e) if e.eq_ignore_ascii_case("png") => Ok(()),
        _ => Err(lumel::Error::Usage(format!(
            "{}: generate writes PNG images; expected a .png path",
            p.display()
        ))
        .into()),
    }
}

/// `--material M --scene S` without `-o`: paints the terrain of the scene at `scene`.
fn paint_scene(out: &Path, scene: &Path, seed: u32) -> Result<bool> {
    check_output(out)?;
    png_path(out)?;
    let text = lumel::scene::inputs::read_text(scene, "a scene file")?;
    // The material it paints may be the one the scene names and not there yet: its
    // `material` lines are blanked (line numbers kept) before the scene is checked.
    let is_material = |l: &str| {
        l.split_once('=')
            .is_some_and(|(k, _)| k.trim() == "material")
    };
    let names_one = text.lines().any(is_material);
    let text: Vec<&str> = text
        .lines()
        .map(|l| if is_material(l) { "" } else { l })
        .collect();
    let allow = super::ALLOW_OUTSIDE.load(std::sync::atomic::Ordering::Relaxed);
    let s = lumel::scene::Scene::parse_with(scene, &text.join("\n"), allow)?;
    lumel::lightmap::output::not_inputs(
        &[("--material", out)],
        &s.inputs.with(&[("the scene", scene)]),
    )?;
    write_material(out, &Terrain::from_spec(&s.terrain), seed)?;
    if !names_one {
        outln!(
            "add `material = {}` to [terrain] of {} to use it",
            out.display(),
            scene.display()
        );
    }
    Ok(true)
}

fn write_material(out: &Path, terrain: &Terrain, seed: u32) -> Result<()> {
    let [tw, th] = material::write(out, terrain, seed).context("writing the material")?;
    outln!("{}: {tw}x{th} material, seed {seed}", out.display());
    Ok(())
}

/// The path of `file` as a scene at `scene_path` names it: its file name when both
/// are in one folder, else its absolute path.
fn named_from(scene_path: &Path, file: &Path) -> Result<String> {
    let dir = |p: &Path| p.parent().map(Path::to_path_buf).unwrap_or_default();
    if dir(file) == dir(scene_path) {
        return Ok(file
            .file_name()
            .map(|f| f.to_string_lossy().into_owned())
            .unwrap_or_default());
    }
    Ok(std::fs::canonicalize(file)
        .with_context(|| format!("resolving {}", file.display()))?
        .display()
        .to_string())
}

/// Writes the scene for the generated heightmap (and its meshes).
fn write_scene(
    args: &GenerateArgs,
    output: &Path,
    scene_path: &Path,
    values: &[f32],
    dims: [usize; 2],
) -> Result<()> {
    let hm = named_from(scene_path, output)?;
    let material = args
        .material
        .as_deref()
        .map(|m| named_from(scene_path, m))
        .transpose()?;
    let stem = scene_path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "scene".into());
    let name = |p: &Path| {
        p.file_name()
            .map(|f| f.to_string_lossy().into_owned())
            .unwrap_or_default()
    };
    let size = if dims[0] == dims[1] {
        format!("{}", dims[0])
    } else {
        format!("{}x{}", dims[0], dims[1])
    };
    let material_flag = args
        .material
        .as_deref()
        .map(|m| format!(" --material {}", name(m)))
        .unwrap_or_default();
    let mut text = format!(
        "; lumel generate -o {} --size {size} --seed {} --style {} --scene {} --trees {} --rocks {}{material_flag}\n{}",
        name(output),
        args.seed,
        format!("{:?}", args.style).to_lowercase(),
        name(scene_path),
        args.trees,
        args.rocks,
        generate::scene_text(&hm, dims, &format!("{stem}-lightmap.png"), material.as_deref())
    );
    if args.trees + args.rocks > 0 {
        let dir = scene_path.parent().unwrap_or(Path::new(""));
        generate::write_props(dir, &stem).context("writing the meshes")?;
        let placed = generate::scatter(values, dims, args.trees, args.rocks, args.seed as u64);
        text.push_str(&generate::mesh_sections(&placed, &stem));
    }
    files::write_bytes(scene_path, text.as_bytes()).context("writing the scene")?;
    outln!(
        "{}: scene{}",
        scene_path.display(),
        props_phrase(args.trees, args.rocks)
    );
    Ok(())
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
