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

use super::meta::FileMeta;
use super::output::Outputs;
pub use super::output::{remove_pending, write_atomic, write_bytes};

/// Encodes `lm` as `format` into `path` atomically (see [`write_atomic`]).
pub fn write(lm: &Lightmap, path: &Path, format: Format) -> Result<()> {
    write_with(lm, path, format, &FileMeta::default())
}

/// [`write`], with `meta`'s bands, georeferencing and nodata.
pub fn write_with(lm: &Lightmap, path: &Path, format: Format, meta: &FileMeta) -> Result<()> {
    let mut out = Outputs::new();
    stage(&mut out, lm, path, format, meta)?;
    out.commit()
}

/// Checks that `lm` is finite ([`Lightmap::check_finite`]) and stages it as `format`
/// into `out`, to be written with the command's other outputs: one band or three,
/// and in a TIFF the georeferencing and the nodata lumels `meta` gives.
pub fn stage(
    out: &mut Outputs,
    lm: &Lightmap,
    path: &Path,
    format: Format,
    meta: &FileMeta,
) -> Result<()> {
    lm.check_finite()?;
    out.stage(path, |tmp| match format {
        Format::Tiff => super::geotiff::encode(lm, tmp, meta),
        Format::Exr if meta.one_band => encode_exr_band(lm, tmp),
        _ => encode(lm, tmp, format, meta.one_band),
    })
}

/// A one-band EXR: channel `Y`, 32-bit float.
fn encode_exr_band(lm: &Lightmap, path: &Path) -> Result<()> {
    use exr::prelude::*;
    let w = lm.width as usize;
    let pixels = SpecificChannels::build()
        .with_channel("Y")
        .with_pixel_fn(|p: Vec2<usize>| (lm.data[p.y() * w + p.x()][0],));
    Image::from_channels((w, lm.height as usize), pixels)
        .write()
        .to_file(path)
        .map_err(|e| crate::Error::Io {
            context: format!("writing {}", path.display()),
            cause: std::io::Error::other(e.to_string()),
        })
}

fn encode(lm: &Lightmap, path: &Path, format: Format, one_band: bool) -> Result<()> {
    let (w, h) = (lm.width, lm.height);
    let fmt = match format {
        Format::Exr => image::ImageFormat::OpenExr,
        _ => image::ImageFormat::Png,
    };
    let grey = |max: f32| -> Vec<f32> { lm.data.iter().map(|p| quantize(p[0], max)).collect() };
    let result = match format {
        Format::Png8 if one_band => {
            let raw: Vec<u8> = grey(255.0).into_iter().map(|v| v as u8).collect();
            image::GrayImage::from_raw(w, h, raw)
                .expect("buffer matches size")
                .save_with_format(path, fmt)
        }
        Format::Png16 if one_band => {
            let raw: Vec<u16> = grey(65535.0).into_iter().map(|v| v as u16).collect();
            ImageBuffer::<image::Luma<u16>, _>::from_raw(w, h, raw)
                .expect("buffer matches size")
                .save_with_format(path, fmt)
        }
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
    if let Some(lm) = read_exr_band(path) {
        return Ok(lm);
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

/// A one-band EXR (channel `Y` and no `R`), as three equal channels; None for any
/// other file.
fn read_exr_band(path: &Path) -> Option<Lightmap> {
    use exr::prelude::*;
    if !path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("exr"))
    {
        return None;
    }
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .specific_channels()
        .required("Y")
        .optional("R", 0.0f32)
        .collect_pixels(
            |res, (_, r)| {
                let n = res.width() * res.height();
                (res.width(), vec![[0.0f32; 3]; n], r.is_none())
            },
            |(w, px, _): &mut (usize, Vec<[f32; 3]>, bool), p, (y, _r): (f32, f32)| {
                px[p.y() * *w + p.x()] = [y; 3];
            },
        )
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .ok()?;
    let (w, px, band) = image.layer_data.channel_data.pixels;
    band.then(|| Lightmap {
        width: w as u32,
        height: (px.len() / w.max(1)) as u32,
        data: px,
    })
}
