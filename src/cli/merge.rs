//! `lumel merge`: parts of one bake (`--region`, `--tiles`) into the whole lightmap.

use super::check_output;
use anyhow::{Context, Result};
use clap::Args;
use lumel::lightmap::files::{self, Format};
use lumel::lightmap::part;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct MergeArgs {
    /// The parts (EXR files written by `lumel bake --region` or `--tiles`).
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
    let mut parts = Vec::with_capacity(args.parts.len());
    for p in &args.parts {
        parts.push((p.clone(), part::read(p).context("reading a part")?));
    }
    let (mut lm, blur, meta) = part::assemble(&parts).context("merging")?;
    lm.blur(blur);
    files::write_with(&lm, &args.output, format, &meta).context("writing the lightmap")?;
    outln!(
        "{}: {}x{} lumels from {} parts",
        args.output.display(),
        lm.width,
        lm.height,
        parts.len()
    );
    Ok(true)
}
