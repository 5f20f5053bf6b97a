//! Writing and reading lightmap files: PNG 8/16-bit (linear, gAMA 1.0), EXR and TIFF
//! 32-bit float (docs/lumels.md, docs/engines.md).

use crate::error::{Error, Result};
use crate::lightmap::Lightmap;
use image::{ImageBuffer, Rgb};
use std::path::Path;

/// Output file formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Format {
    /// 8-bit PNG (RGB; grey for one band): round(clamp(E, 0, 1)·255), linear (gAMA 1.0).
    Png8,
    /// 16-bit PNG (RGB; grey for one band): round(clamp(E, 0, 1)·65535), linear (gAMA 1.0).
    Png16,
    /// OpenEXR, 32-bit float RGB (`Y` for one band), unclamped.
    Exr,
    /// TIFF, 32-bit float RGB (one sample for one band), unclamped, deflate; a GeoTIFF
    /// when the heightmap was one.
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
        Format::Exr => encode_exr_rgb(lm, tmp),
        Format::Png8 | Format::Png16 => encode_png(lm, tmp, format, meta.one_band),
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

/// A three-channel EXR, 32-bit float RGB, through `image`.
fn encode_exr_rgb(lm: &Lightmap, path: &Path) -> Result<()> {
    let raw: Vec<f32> = lm.data.iter().flatten().copied().collect();
    let result = ImageBuffer::<Rgb<f32>, _>::from_raw(lm.width, lm.height, raw)
        .expect("buffer matches size")
        .save_with_format(path, image::ImageFormat::OpenExr);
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

/// PNG 8/16-bit, grey (one band) or RGB, with a gAMA chunk of 1.0: the values are
/// linear light, and a reader that honours gAMA (browsers, Blender, GIMP) shows them
/// as such instead of taking them for sRGB (docs/engines.md).
fn encode_png(lm: &Lightmap, path: &Path, format: Format, one_band: bool) -> Result<()> {
    let sixteen = format == Format::Png16;
    let max = if sixteen { 65535.0 } else { 255.0 };
    let channels = if one_band { 1 } else { 3 };
    let mut bytes = Vec::with_capacity(lm.data.len() * channels * (1 + sixteen as usize));
    for p in &lm.data {
        for &v in &p[..channels] {
            let q = quantize(v, max);
            if sixteen {
                bytes.extend_from_slice(&(q as u16).to_be_bytes());
            } else {
                bytes.push(q as u8);
            }
        }
    }
    let io = |cause: std::io::Error| Error::Io {
        context: format!("writing {}", path.display()),
        cause,
    };
    let file = std::fs::File::create(path).map_err(io)?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), lm.width, lm.height);
    enc.set_color(if one_band {
        png::ColorType::Grayscale
    } else {
        png::ColorType::Rgb
    });
    enc.set_depth(if sixteen {
        png::BitDepth::Sixteen
    } else {
        png::BitDepth::Eight
    });
    enc.set_source_gamma(png::ScaledFloat::new(1.0));
    let png_err = |e: png::EncodingError| match e {
        png::EncodingError::IoError(cause) => io(cause),
        e => io(std::io::Error::other(e.to_string())),
    };
    let mut writer = enc.write_header().map_err(png_err)?;
    writer.write_image_data(&bytes).map_err(png_err)?;
    writer.finish().map_err(png_err)
}

/// Reads a lightmap file (PNG 8/16-bit, EXR or float TIFF) as linear floats (PNG:
/// value / max).
pub fn read(path: &Path) -> Result<Lightmap> {
    read_as(path, "a lightmap")
}

/// [`read`], the errors calling the file `what` ("an object atlas"); it must be a
/// regular file (a FIFO would block the read forever).
pub fn read_as(path: &Path, what: &str) -> Result<Lightmap> {
    crate::scene::inputs::regular(path)
        .map_err(|m| Error::input(path, 0, format!("{m}; expected {what}")))?;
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
                format!("cannot read it as {what}: {e}; expected a float RGB TIFF"),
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
            format!("cannot read it as {what}: {e}; expected a PNG, EXR or TIFF file"),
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The PNG's gAMA chunk: 4 bytes of gamma × 100 000 after the chunk type.
    fn gama(path: &Path) -> Option<u32> {
        let d = std::fs::read(path).unwrap();
        let i = d.windows(4).position(|w| w == b"gAMA")?;
        Some(u32::from_be_bytes(d[i + 4..i + 8].try_into().unwrap()))
    }

    #[test]
    fn pngs_say_they_are_linear_and_read_back_to_the_lumels() {
        let dir = tempfile::tempdir().unwrap();
        let mut lm = Lightmap::filled(3, 2, [0.0; 3]);
        lm.data = (0..6).map(|i| [i as f32 / 5.0, 0.5, 1.0]).collect();
        for (format, one_band, step) in [
            (Format::Png8, false, 1.0 / 255.0),
            (Format::Png16, false, 1.0 / 65535.0),
            (Format::Png8, true, 1.0 / 255.0),
        ] {
            let p = dir.path().join(format!("{format:?}-{one_band}.png"));
            encode_png(&lm, &p, format, one_band).unwrap();
            assert_eq!(gama(&p), Some(100_000), "{format:?}: gAMA 1.0");
            let back = read(&p).unwrap();
            assert_eq!((back.width, back.height), (3, 2));
            for (a, b) in lm.data.iter().zip(&back.data) {
                let channels = if one_band { 1 } else { 3 };
                for c in 0..channels {
                    assert!((a[c] - b[c]).abs() <= step / 2.0 + 1e-6, "{a:?} {b:?}");
                }
            }
        }
    }
}
