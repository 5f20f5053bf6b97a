//! `lumel export`: a baked scene as one binary glTF (docs/objects.md, "Export").

use super::{check_output, load_scene};
use anyhow::{Context, Result};
use clap::Args;
use lumel::lightmap::output::Outputs;
use lumel::tools::export::{glb, ExportInput};
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct ExportArgs {
    /// The scene file.
    scene: PathBuf,
    /// The .glb to write.
    #[arg(short, long, value_name = "SCENE.glb")]
    output: PathBuf,
    /// The terrain's lightmap (PNG, EXR or TIFF) [default: the scene's `lightmap`].
    #[arg(long, value_name = "LM")]
    lightmap: Option<PathBuf>,
    /// The object atlas of the same bake [default: LM-objects.<ext> beside the
    /// lightmap when it is there; without one the meshes are written grey].
    #[arg(long, value_name = "ATLAS")]
    objects: Option<PathBuf>,
    /// No notes on stderr (errors still print).
    #[arg(short, long)]
    quiet: bool,
}

/// Writes the .glb.
pub fn run(args: ExportArgs) -> Result<bool> {
    let scene = load_scene(&args.scene, args.quiet)?;
    check_output(&args.output)?;
    let lm_path = args
        .lightmap
        .clone()
        .or_else(|| scene.terrain.lightmap.clone())
        .ok_or_else(|| {
            lumel::Error::Usage(format!(
                "{}: the scene names no `lightmap`; expected --lightmap LM",
                args.scene.display()
            ))
        })?;
    let atlas_path = super::atlas_beside(args.objects.as_deref(), &lm_path);
    super::refuse_overwriting(&args.output, &scene, &lm_path, atlas_path.as_deref())?;
    let glb_path = args
        .output
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("glb"));
    if !glb_path {
        return Err(lumel::Error::Usage(format!(
            "{}: export writes binary glTF; expected a .glb path",
            args.output.display()
        ))
        .into());
    }
    let lightmap = super::read_lightmap(&lm_path)?;
    let objects = match &atlas_path {
        Some(p) => Some(super::read_atlas(&scene, p, &lightmap)?),
        None => None,
    };
    let input = ExportInput {
        scene: &scene,
        lightmap: &lightmap,
        objects: objects.as_ref().map(|(a, l)| (a, l)),
    };
    let (bytes, summary) = glb(&input).context("building the glTF")?;
    let mut outputs = Outputs::new();
    outputs
        .stage(&args.output, |tmp| {
            lumel::lightmap::output::write_file(tmp, &bytes)
        })
        .context("writing the glTF")?;
    outputs.commit().context("writing the glTF")?;
    outln!(
        "{}: {} triangles, {} images, {} bytes{}",
        args.output.display(),
        summary.triangles,
        summary.images,
        bytes.len(),
        if objects.is_some() {
            ", objects lit"
        } else {
            ""
        }
    );
    Ok(true)
}
