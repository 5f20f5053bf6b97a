//! Decoding heightmap images into grey values (SPEC §1).

use crate::error::{Error, Result};
use image::DynamicImage;
use std::path::Path;

/// A decoded heightmap: `width × height` grey values, row 0 first (z = 0).
#[derive(Debug, Clone, PartialEq)]
pub struct Heightmap {
    /// Pixels per row (vertices along x).
    pub width: usize,
    /// Rows (vertices along z).
    pub height: usize,
    /// Grey values v, row-major; 0..1 for integer images, as stored for float images.
    pub values: Vec<f32>,
}

impl Heightmap {
    /// Decodes `path`. Errors name `scene:line` (the `heightmap` key) and the image.
    /// Colour images are converted to luma, and a warning is pushed to `warnings`.
    pub fn load(
        path: &Path,
        scene: &Path,
        line: usize,
        warnings: &mut Vec<String>,
    ) -> Result<Self> {
        let img = image::open(path).map_err(|e| {
            Error::input(
                scene,
                line,
                format!(
                    "cannot read heightmap {}: {e} (expected a grey PNG or TIFF)",
                    path.display()
                ),
            )
        })?;
        let (w, h) = (img.width() as usize, img.height() as usize);
        if w < 2 || h < 2 {
            return Err(Error::input(
                scene,
                line,
                format!(
                    "heightmap {} is {w}x{h}; expected at least 2x2 pixels",
                    path.display()
                ),
            ));
        }
        let mut colour_warning = || {
            warnings.push(format!(
                "{}:{line}: heightmap {} is a colour image; using its luma",
                scene.display(),
                path.display()
            ))
        };
        let values: Vec<f32> = match &img {
            DynamicImage::ImageLuma8(g) => g.pixels().map(|p| p.0[0] as f32 / 255.0).collect(),
            DynamicImage::ImageLuma16(g) => g.pixels().map(|p| p.0[0] as f32 / 65535.0).collect(),
            DynamicImage::ImageLumaA8(_) | DynamicImage::ImageLumaA16(_) => img
                .to_luma16()
                .pixels()
                .map(|p| p.0[0] as f32 / 65535.0)
                .collect(),
            DynamicImage::ImageRgb32F(_) | DynamicImage::ImageRgba32F(_) => {
                let rgb = img.to_rgb32f();
                let grey = rgb.pixels().all(|p| p.0[0] == p.0[1] && p.0[1] == p.0[2]);
                if !grey {
                    colour_warning();
                }
                rgb.pixels()
                    .map(|p| {
                        if grey {
                            p.0[0]
                        } else {
                            0.2126 * p.0[0] + 0.7152 * p.0[1] + 0.0722 * p.0[2]
                        }
                    })
                    .collect()
            }
            _ => {
                colour_warning();
                img.to_luma16()
                    .pixels()
                    .map(|p| p.0[0] as f32 / 65535.0)
                    .collect()
            }
        };
        if let Some(bad) = values.iter().position(|v| !v.is_finite()) {
            return Err(Error::input(
                scene,
                line,
                format!(
                    "heightmap {} has a non-finite value at pixel ({}, {}); expected finite heights",
                    path.display(),
                    bad % w,
                    bad / w
                ),
            ));
        }
        Ok(Heightmap {
            width: w,
            height: h,
            values,
        })
    }
}
