//! A `[light] type = 5` sky's file as read (SPEC §12): an equirectangular map of linear
//! radiance, `.exr` (OpenEXR) or `.hdr` (Radiance RGBE), any size. Read once when the
//! scene is parsed, so a bad file is an input error naming the scene's line.

use std::path::{Path, PathBuf};

/// The smallest map side.
pub const MIN_SIDE: usize = 2;
/// The most pixels a map may hold (16384 × 8192: far beyond the 8K maps renderers ship).
pub const MAX_PIXELS: usize = 16384 * 8192;

/// An equirectangular radiance map: row 0 is the top of the picture (the zenith's row),
/// as the file stores it.
#[derive(Clone, PartialEq)]
pub struct SkyImage {
    /// The file it was read from (its bytes go into a part's hash).
    pub path: PathBuf,
    /// W in pixels.
    pub width: usize,
    /// H in pixels.
    pub height: usize,
    /// Linear RGB, row-major from the top row.
    pub pixels: Vec<[f32; 3]>,
}

impl std::fmt::Debug for SkyImage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "SkyImage({}, {}×{})",
            self.path.display(),
            self.width,
            self.height
        )
    }
}

impl SkyImage {
    /// Reads `path`; on failure, what is wrong with it (the caller names the line).
    pub fn load(path: &Path) -> Result<SkyImage, String> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase());
        let format = match ext.as_deref() {
            Some("exr") => image::ImageFormat::OpenExr,
            Some("hdr") => image::ImageFormat::Hdr,
            _ => {
                return Err(format!(
                    "sky map {} is neither .exr nor .hdr; expected an equirectangular OpenEXR or Radiance HDR file",
                    path.display()
                ))
            }
        };
        let bytes = std::fs::read(path)
            .map_err(|e| format!("cannot read sky map {}: {e}", path.display()))?;
        let mut reader = image::ImageReader::with_format(std::io::Cursor::new(bytes), format);
        let mut limits = image::Limits::default();
        limits.max_image_width = Some(16384);
        limits.max_image_height = Some(16384);
        limits.max_alloc = Some((MAX_PIXELS * 16) as u64);
        reader.limits(limits);
        let img = reader.decode().map_err(|e| {
            format!(
                "sky map {} cannot be decoded ({e}); expected an equirectangular {} file",
                path.display(),
                if format == image::ImageFormat::Hdr {
                    "Radiance HDR"
                } else {
                    "OpenEXR"
                }
            )
        })?;
        let rgb = img.into_rgb32f();
        let (w, h) = (rgb.width() as usize, rgb.height() as usize);
        Self::from_pixels(
            path,
            w,
            h,
            rgb.pixels().map(|p| [p.0[0], p.0[1], p.0[2]]).collect(),
        )
    }

    /// A map from its pixels, checked: sides ≥ 2, at most [`MAX_PIXELS`], every value
    /// finite and ≥ 0.
    pub fn from_pixels(
        path: &Path,
        width: usize,
        height: usize,
        pixels: Vec<[f32; 3]>,
    ) -> Result<SkyImage, String> {
        if width < MIN_SIDE || height < MIN_SIDE || width * height > MAX_PIXELS {
            return Err(format!(
                "sky map {} is {width}×{height} pixels; expected at least {MIN_SIDE}×{MIN_SIDE} and at most {MAX_PIXELS} pixels",
                path.display()
            ));
        }
        if let Some(k) = pixels
            .iter()
            .position(|p| p.iter().any(|v| !(v.is_finite() && *v >= 0.0)))
        {
            return Err(format!(
                "sky map {}: pixel ({}, {}) holds {:?}; expected finite linear radiance ≥ 0 in every channel",
                path.display(),
                k % width,
                k / width,
                pixels[k]
            ));
        }
        Ok(SkyImage {
            path: path.to_path_buf(),
            width,
            height,
            pixels,
        })
    }
}
