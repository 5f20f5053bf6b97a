//! Writing and reading lightmap files: PNG 8-bit, PNG 16-bit, EXR 32-bit float (SPEC §4).

use crate::error::{Error, Result};
use crate::lightmap::Lightmap;
use image::{ImageBuffer, Rgb};
use std::path::Path;

/// Output file formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Format {
    /// 8-bit RGB PNG: round(clamp(E, 0, 1)·255).
    Png8,
    /// 16-bit RGB PNG: round(clamp(E, 0, 1)·65535).
    Png16,
    /// OpenEXR, 32-bit float RGB, unclamped.
    Exr,
    /// TIFF, 32-bit float RGB, unclamped; a GeoTIFF when the heightmap was one.
    Tiff,
}

impl Format {
    /// The format a path's extension implies: `.exr` → EXR, `.png` → PNG 8-bit; other
    /// extensions imply nothing (the caller asks for `--format`).
    pub fn from_path(path: &Path) -> Option<Format> {
        match path.extension().and_then(|e| e.to_str()) {
            Some(e) if e.eq_ignore_ascii_case("exr") => Some(Format::Exr),
            Some(e) if e.eq_ignore_ascii_case("png") => Some(Format::Png8),
            Some(e) if e.eq_ignore_ascii_case("tif") || e.eq_ignore_ascii_case("tiff") => {
                Some(Format::Tiff)
            }
            _ => None,
        }
    }
}

fn quantize(v: f32, max: f32) -> f32 {
    (v.clamp(0.0, 1.0) * max).round()
}

use super::output::Outputs;
pub use super::output::{remove_pending, write_atomic, write_bytes};

/// Encodes `lm` as `format` into `path` atomically (see [`write_atomic`]).
pub fn write(lm: &Lightmap, path: &Path, format: Format) -> Result<()> {
    write_georeferenced(lm, path, format, None)
}

/// [`write`], with `geo`'s georeferencing when the format is TIFF.
pub fn write_georeferenced(
    lm: &Lightmap,
    path: &Path,
    format: Format,
    geo: Option<&crate::scene::heightmap::GeoReference>,
) -> Result<()> {
    let mut out = Outputs::new();
    stage(&mut out, lm, path, format, geo)?;
    out.commit()
}

/// Checks that `lm` is finite ([`Lightmap::check_finite`]) and stages it as `format`
/// into `out`, to be written with the command's other outputs.
pub fn stage(
    out: &mut Outputs,
    lm: &Lightmap,
    path: &Path,
    format: Format,
    geo: Option<&crate::scene::heightmap::GeoReference>,
) -> Result<()> {
    lm.check_finite()?;
    out.stage(path, |tmp| match format {
        Format::Tiff => super::geotiff::encode(lm, tmp, geo),
        _ => encode(lm, tmp, format),
    })
}

fn encode(lm: &Lightmap, path: &Path, format: Format) -> Result<()> {
    let (w, h) = (lm.width, lm.height);
    let fmt = match format {
        Format::Exr => image::ImageFormat::OpenExr,
        _ => image::ImageFormat::Png,
    };
    let result = match format {
        Format::Png8 => {
            let raw: Vec<u8> = lm
                .data
                .iter()
                .flatten()
                .map(|&v| quantize(v, 255.0) as u8)
                .collect();
            ImageBuffer::<Rgb<u8>, _>::from_raw(w, h, raw)
                .expect("buffer matches size")
                .save_with_format(path, fmt)
        }
        Format::Png16 => {
            let raw: Vec<u16> = lm
                .data
                .iter()
                .flatten()
                .map(|&v| quantize(v, 65535.0) as u16)
                .collect();
            ImageBuffer::<Rgb<u16>, _>::from_raw(w, h, raw)
                .expect("buffer matches size")
                .save_with_format(path, fmt)
        }
        Format::Exr | Format::Tiff => {
            let raw: Vec<f32> = lm.data.iter().flatten().copied().collect();
            ImageBuffer::<Rgb<f32>, _>::from_raw(w, h, raw)
                .expect("buffer matches size")
                .save_with_format(path, fmt)
        }
    };
    result.map_err(|source| match source {
        image::ImageError::IoError(source) => Error::Io {
            context: format!("writing {}", path.display()),
            cause: source,
        },
        source => Error::Encode {
            path: path.to_path_buf(),
            cause: source,
        },
    })
}

/// Reads a lightmap file (PNG 8/16-bit, EXR or float TIFF) as linear floats (PNG:
/// value / max).
pub fn read(path: &Path) -> Result<Lightmap> {
    let mut head = [0u8; 4];
    let is_tiff = std::fs::File::open(path)
        .and_then(|mut f| std::io::Read::read_exact(&mut f, &mut head))
        .is_ok()
        && (head == *b"II*\0" || head == *b"MM\0*");
    if is_tiff {
        return super::geotiff::decode(path).map(|(lm, _)| lm).map_err(|e| {
            Error::input(
                path,
                0,
                format!("cannot read lightmap: {e}; expected a float RGB TIFF"),
            )
        });
    }
    let img = image::open(path).map_err(|e| {
        Error::input(
            path,
            0,
            format!("cannot read lightmap: {e}; expected a PNG, EXR or TIFF file"),
        )
    })?;
    let (w, h) = (img.width(), img.height());
    let data: Vec<[f32; 3]> = match img {
        image::DynamicImage::ImageRgb32F(_) | image::DynamicImage::ImageRgba32F(_) => {
            img.to_rgb32f().pixels().map(|p| p.0).collect()
        }
        image::DynamicImage::ImageRgb8(_)
        | image::DynamicImage::ImageRgba8(_)
        | image::DynamicImage::ImageLuma8(_)
        | image::DynamicImage::ImageLumaA8(_) => img
            .to_rgb8()
            .pixels()
            .map(|p| p.0.map(|c| c as f32 / 255.0))
            .collect(),
        _ => img
            .to_rgb16()
            .pixels()
            .map(|p| p.0.map(|c| c as f32 / 65535.0))
            .collect(),
    };
    Ok(Lightmap {
        width: w,
        height: h,
        data,
    })
}
