//! `lumel merge`: parts of one bake (`--region`, `--tiles`) into the whole lightmap.

use super::check_output;
use anyhow::{Context, Result};
use clap::Args;
use lumel::bake::objects;
use lumel::lightmap::files::{self, Format};
use lumel::lightmap::output::Outputs;
use lumel::lightmap::part;
use lumel::lightmap::Lightmap;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct MergeArgs {
    /// The parts (EXR files written by `lumel bake --region` or `--tiles`); the object
    /// atlas beside a part (PART-objects.exr) may be among them and is that part's.
    #[arg(required = true, value_name = "PART.exr")]
    parts: Vec<PathBuf>,
    /// The lightmap to write.
    #[arg(short, long)]
    output: PathBuf,
    /// Output format [default: from the extension: .png → png8, .exr → exr, .tif/.tiff → tiff; others are refused].
    #[arg(long, value_enum)]
    format: Option<Format>,
    /// Accepted as `bake` accepts it: merge shows no progress and prints no notes; the
    /// one-line result still goes to stdout.
    #[arg(short, long)]
    quiet: bool,
}

/// Checks, assembles, blurs (the parts' σ) and writes.
pub fn run(args: MergeArgs) -> Result<bool> {
    check_output(&args.output)?;
    let format = args
        .format
        .or_else(|| Format::from_path(&args.output))
        .ok_or_else(|| {
            lumel::Error::Usage(format!(
                "{}: cannot tell the format from the extension; use .png, .exr or .tif, or --format",
                args.output.display()
            ))
        })?;
    // A glob of the parts (`part-*.exr`) also names the atlas beside part 0: that file
    // is the part's, not a part.
    let atlases: Vec<PathBuf> = args.parts.iter().map(|p| objects::paths(p).0).collect();
    let given: Vec<PathBuf> = args
        .parts
        .iter()
        .filter(|p| !atlases.contains(p))
        .cloned()
        .collect();
    refuse_overwriting_parts(&args.output, &given)?;
    let mut parts = Vec::with_capacity(given.len());
    for p in &given {
        parts.push((p.clone(), part::read(p).context("reading a part")?));
    }
    let (lumels, blur, meta) = part::assemble(&parts).context("merging")?;
    let atlas = carried_atlas(&given)?;
    let mut outputs = Outputs::new();
    let (width, height) = lumels.size();
    match lumels {
        part::Lumels::Light(mut lm) => {
            lm.blur(blur);
            files::stage(&mut outputs, &lm, &args.output, format, &meta)
                .context("writing the lightmap")?;
        }
        part::Lumels::Bands(b) => {
            let exr = match format {
                Format::Exr => true,
                Format::Tiff => false,
                _ => {
                    return Err(lumel::Error::Usage(format!(
                        "{}: the parts hold radiation in Wh/m², beyond what a PNG holds; expected an .exr or .tif output",
                        args.output.display()
                    ))
                    .into())
                }
            };
            lumel::lightmap::bands::stage(&mut outputs, &b, &args.output, exr, &meta)
                .context("writing the radiation")?;
        }
    }
    if let Some((image, json)) = &atlas {
        super::stage_atlas(&mut outputs, image.as_ref(), json, &args.output, format)?;
    }
    outputs.commit().context("writing the lightmap")?;
    outln!(
        "{}: {}x{} lumels from {} parts{}",
        args.output.display(),
        width,
        height,
        parts.len(),
        if atlas.is_some() {
            ", with the object atlas"
        } else {
            ""
        }
    );
    Ok(true)
}

/// Refuses an output of the merge (the lightmap, the object atlas and its JSON beside
/// it) that is one of the parts or what a part carries beside it.
fn refuse_overwriting_parts(out: &std::path::Path, parts: &[PathBuf]) -> Result<()> {
    let read = lumel::scene::inputs::Inputs::new();
    for p in parts {
        let (atlas, json) = objects::paths(p);
        for (role, path) in [
            ("a part", p.as_path()),
            ("a part's object atlas", &atlas),
            ("a part's object atlas JSON", &json),
        ] {
            read.add(role, path);
        }
    }
    let (atlas, json) = objects::paths(out);
    lumel::lightmap::output::not_inputs(
        &[
            ("-o", out),
            ("the object atlas", &atlas),
            ("the object atlas's JSON", &json),
        ],
        &read,
    )?;
    Ok(())
}

/// The object atlas one part carries beside it (docs/cluster.md: the part holding
/// lumel (0, 0) bakes it whole): its image (None for an empty atlas) and its JSON.
/// Two parts carrying one is bad input.
fn carried_atlas(parts: &[PathBuf]) -> Result<Option<(Option<Lightmap>, String)>> {
    let carriers: Vec<&PathBuf> = parts
        .iter()
        .filter(|p| objects::paths(p).1.exists())
        .collect();
    let part = match carriers[..] {
        [] => return Ok(None),
        [p] => p,
        [a, b, ..] => {
            return Err(lumel::Error::Usage(format!(
                "{} and {} both carry an object atlas; expected one, beside the part that holds lumel (0, 0)",
                a.display(),
                b.display()
            ))
            .into())
        }
    };
    let (image, json) = objects::paths(part);
    let text = lumel::scene::inputs::read_text(&json, "the object atlas's JSON")?;
    let image = match image.exists() {
        true => Some(files::read(&image).context("reading the part's object atlas")?),
        false => None,
    };
    Ok(Some((image, text)))
}
