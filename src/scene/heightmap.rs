//! Decoding heightmaps: grey images (8/16-bit PNG, TIFF, BMP, PGM, …: v ∈ [0, 1]) and
//! elevation rasters (TIFF/GeoTIFF with 32/64-bit float or signed 16/32-bit samples: v
//! as stored), nodata holes (NaN, ±inf, the GDAL_NODATA tag) and a GeoTIFF's
//! georeferencing, which a GeoTIFF lightmap carries over.
//!
//! TIFFs are read with the `tiff` crate itself (the decoder the `image` crate uses):
//! `image` maps samples to its pixel types and refuses float and signed grey, which are
//! what DEM sources ship; `tiff` returns every sample type and the GeoTIFF tags.

use crate::error::{Error, Result};
use image::DynamicImage;
use std::path::Path;
use tiff::decoder::{Decoder, DecodingResult};
use tiff::tags::Tag;

/// What the samples of a heightmap mean (docs/scene-format.md: H's default depends on it).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SampleKind {
    /// An 8/16-bit unsigned grey image: v ∈ [0, 1].
    Grey,
    /// An elevation raster (float or signed integer samples): v as stored.
    Elevation,
}

/// What a heightmap with nodata holes does (`[terrain] nodata`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Nodata {
    /// Holes are bad input.
    #[default]
    Error,
    /// Holes take the lowest valid height, with a warning.
    Fill,
}

/// A GeoTIFF's georeferencing, as stored (GeoTIFF 1.1 tags).
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct GeoReference {
    /// ModelPixelScaleTag (33550): (ScaleX, ScaleY, ScaleZ).
    pub pixel_scale: Option<Vec<f64>>,
    /// ModelTiepointTag (33922): (I, J, K, X, Y, Z) per tie point.
    pub tiepoints: Option<Vec<f64>>,
    /// ModelTransformationTag (34264): a 4×4 row-major raster → model matrix.
    pub transformation: Option<Vec<f64>>,
    /// GeoKeyDirectoryTag (34735).
    pub geokeys: Vec<u16>,
    /// GeoDoubleParamsTag (34736).
    pub geo_doubles: Option<Vec<f64>>,
    /// GeoAsciiParamsTag (34737).
    pub geo_ascii: Option<String>,
}

/// GTRasterTypeGeoKey and its PixelIsPoint value.
const GT_RASTER_TYPE: u16 = 1025;
const RASTER_PIXEL_IS_POINT: u16 = 2;

impl GeoReference {
    /// Whether raster coordinates name pixel centres (PixelIsPoint) rather than corners
    /// (PixelIsArea, the default).
    pub fn pixel_is_point(&self) -> bool {
        self.geokey(GT_RASTER_TYPE) == Some(RASTER_PIXEL_IS_POINT)
    }

    /// A short-valued GeoKey (TIFFTagLocation 0).
    pub fn geokey(&self, id: u16) -> Option<u16> {
        let k = &self.geokeys;
        let n = *k.get(3)? as usize;
        (0..n).find_map(|e| {
            let at = 4 + 4 * e;
            let entry = k.get(at..at + 4)?;
            (entry[0] == id && entry[1] == 0).then_some(entry[3])
        })
    }
}

/// A decoded heightmap: `width × height` values, row 0 first (z = 0).
#[derive(Debug, Clone, PartialEq)]
pub struct Heightmap {
    /// Pixels per row (vertices along x).
    pub width: usize,
    /// Rows (vertices along z).
    pub height: usize,
    /// Values v, row-major: 0..1 for grey images, as stored for elevation rasters.
    pub values: Vec<f32>,
    /// What the values mean.
    pub kind: SampleKind,
    /// The GeoTIFF georeferencing, if the file had any.
    pub geo: Option<GeoReference>,
    /// The GDAL_NODATA value, if the file had one.
    pub nodata_value: Option<f64>,
    /// Whether each pixel was a hole (`nodata = fill` filled it); empty without holes.
    pub holes: Vec<bool>,
}

impl Heightmap {
    /// Decodes `path`. Errors name `scene:line` (the `heightmap` key) and the file;
    /// colour images are converted to luma with a warning, holes handled per `nodata`.
    pub fn load(
        path: &Path,
        scene: &Path,
        line: usize,
        nodata: Nodata,
        warnings: &mut Vec<String>,
    ) -> Result<Self> {
        let err = |what: String| Error::input(scene, line, what);
        let mut hm = match read_tiff(path) {
            Some(r) => r.map_err(|e| {
                err(format!(
                    "cannot read heightmap {}: {e}; expected a grey or elevation TIFF",
                    path.display()
                ))
            })?,
            None => read_image(path, scene, line, warnings)?,
        };
        if let Some(g) = hm.geo.take() {
            hm.geo = Some(
                hm.orient(g)
                    .map_err(|e| err(format!("heightmap {}: {e}", path.display())))?,
            );
        }
        if hm.width < 2 || hm.height < 2 {
            return Err(err(format!(
                "heightmap {} is {}x{}; expected at least 2x2 pixels",
                path.display(),
                hm.width,
                hm.height
            )));
        }
        hm.fill_holes(path, scene, line, nodata, warnings)?;
        Ok(hm)
    }

    /// Puts a georeferenced raster in world orientation (docs/gis.md): rows from north
    /// to south, columns from west to east. A south-up raster (its raster → model
    /// transform's Y growing with the row) has its rows flipped, an east-left one its
    /// columns, and `g` is rewritten for the flipped raster, so that what is baked and
    /// written lies on the DEM. A rotated or sheared transform is refused.
    fn orient(&mut self, mut g: GeoReference) -> std::result::Result<GeoReference, String> {
        // Raster coordinates of the far edge: pixel corners (PixelIsArea) or centres.
        let edge = |n: usize| {
            if g.pixel_is_point() {
                n as f64 - 1.0
            } else {
                n as f64
            }
        };
        let (cols, rows) = (edge(self.width), edge(self.height));
        let (mut flip_x, mut flip_y) = (false, false);
        if let Some(m) = g.transformation.as_mut().filter(|m| m.len() == 16) {
            if m[1] != 0.0 || m[4] != 0.0 {
                return Err(format!(
                    "its ModelTransformationTag rotates or shears the raster (X += {} per row, Y += {} per column); expected a north-up or south-up raster (warp it first, e.g. gdalwarp)",
                    m[1], m[4]
                ));
            }
            if m[0] < 0.0 {
                flip_x = true;
                for r in 0..4 {
                    m[4 * r + 3] += m[4 * r] * cols;
                    m[4 * r] = -m[4 * r];
                }
            }
            if m[5] > 0.0 {
                flip_y = true;
                for r in 0..4 {
                    m[4 * r + 3] += m[4 * r + 1] * rows;
                    m[4 * r + 1] = -m[4 * r + 1];
                }
            }
        } else if let (Some(sc), Some(tp)) = (g.pixel_scale.as_mut(), g.tiepoints.as_mut()) {
            if sc.len() >= 2 && tp.len() == 6 {
                // X = X0 + (I − I0)·Sx, Y = Y0 − (J − J0)·Sy: the flipped raster's tie
                // point is the old far edge.
                if sc[0] < 0.0 {
                    flip_x = true;
                    tp[3] += (cols - tp[0]) * sc[0];
                    tp[0] = 0.0;
                    sc[0] = -sc[0];
                }
                if sc[1] < 0.0 {
                    flip_y = true;
                    tp[4] -= (rows - tp[1]) * sc[1];
                    tp[1] = 0.0;
                    sc[1] = -sc[1];
                }
            }
        }
        let (w, h) = (self.width, self.height);
        if flip_y {
            for j in 0..h / 2 {
                for i in 0..w {
                    self.values.swap(j * w + i, (h - 1 - j) * w + i);
                }
            }
        }
        if flip_x {
            for row in self.values.chunks_mut(w.max(1)) {
                row.reverse();
            }
        }
        Ok(g)
    }

    /// Holes are non-finite values (NaN and GDAL_NODATA are stored as NaN by the
    /// readers): an error, or filled with the lowest valid height.
    fn fill_holes(
        &mut self,
        path: &Path,
        scene: &Path,
        line: usize,
        nodata: Nodata,
        warnings: &mut Vec<String>,
    ) -> Result<()> {
        let holes = self.values.iter().filter(|v| !v.is_finite()).count();
        if holes == 0 {
            return Ok(());
        }
        let first = self.values.iter().position(|v| !v.is_finite()).unwrap_or(0);
        let (i, j) = (first % self.width, first / self.width);
        let lowest = self
            .values
            .iter()
            .copied()
            .filter(|v| v.is_finite())
            .reduce(f32::min);
        let where_ = format!(
            "heightmap {} has {holes} nodata pixel{} (NaN, ±inf or its GDAL_NODATA value), the first at pixel ({i}, {j})",
            path.display(),
            if holes == 1 { "" } else { "s" }
        );
        match (nodata, lowest) {
            (Nodata::Error, _) => Err(Error::input(
                scene,
                line,
                format!("{where_}; expected none, or `nodata = fill` in [terrain]"),
            )),
            (Nodata::Fill, None) => Err(Error::input(
                scene,
                line,
                format!("{where_} and no valid pixel; expected at least one height"),
            )),
            (Nodata::Fill, Some(low)) => {
                self.holes = self.values.iter().map(|v| !v.is_finite()).collect();
                self.values
                    .iter_mut()
                    .filter(|v| !v.is_finite())
                    .for_each(|v| *v = low);
                warnings.push(format!(
                    "{}:{line}: {where_}; filled with the lowest valid height {low}",
                    scene.display()
                ));
                Ok(())
            }
        }
    }
}

/// A TIFF (by its magic bytes) through the `tiff` crate; None for other files.
fn read_tiff(path: &Path) -> Option<std::result::Result<Heightmap, String>> {
    let mut head = [0u8; 4];
    let mut f = std::fs::File::open(path).ok()?;
    std::io::Read::read_exact(&mut f, &mut head).ok()?;
    if head != *b"II*\0" && head != *b"MM\0*" && head != *b"II+\0" && head != *b"MM\0+" {
        return None;
    }
    let file = std::fs::File::open(path).map_err(|e| e.to_string());
    Some(file.and_then(|f| decode_tiff(std::io::BufReader::new(f))))
}

fn decode_tiff<R: std::io::Read + std::io::Seek>(r: R) -> std::result::Result<Heightmap, String> {
    let mut d = Decoder::new(r).map_err(|e| e.to_string())?;
    let (w, h) = d.dimensions().map_err(|e| e.to_string())?;
    match d.colortype().map_err(|e| e.to_string())? {
        tiff::ColorType::Gray(_) => {}
        other => {
            return Err(format!(
                "{other:?} samples; expected one grey sample a pixel"
            ))
        }
    }
    let nodata: Option<f64> = d
        .get_tag_ascii_string(Tag::GdalNodata)
        .ok()
        .and_then(|s| s.trim().trim_end_matches('\0').parse().ok());
    let geo = geo_reference(&mut d);
    let image = d.read_image().map_err(|e| e.to_string())?;
    // Every sample to f32; GDAL_NODATA and values beyond f32 become NaN (holes).
    let hole = |v: f64| nodata == Some(v) || v.is_nan() || v.abs() > f32::MAX as f64;
    let elevation = |v: Vec<f64>| -> Vec<f32> {
        v.into_iter()
            .map(|v| if hole(v) { f32::NAN } else { v as f32 })
            .collect()
    };
    let grey = |v: &mut dyn Iterator<Item = (f64, f32)>| -> Vec<f32> {
        v.map(|(raw, g)| if nodata == Some(raw) { f32::NAN } else { g })
            .collect()
    };
    let (kind, values) = match image {
        // Grey samples are holes where they hold GDAL_NODATA, like every other type.
        DecodingResult::U8(v) => (
            SampleKind::Grey,
            grey(&mut v.iter().map(|&x| (x as f64, x as f32 / 255.0))),
        ),
        DecodingResult::U16(v) => (
            SampleKind::Grey,
            grey(&mut v.iter().map(|&x| (x as f64, x as f32 / 65535.0))),
        ),
        DecodingResult::I8(v) => (
            SampleKind::Elevation,
            elevation(v.iter().map(|&x| x as f64).collect()),
        ),
        DecodingResult::I16(v) => (
            SampleKind::Elevation,
            elevation(v.iter().map(|&x| x as f64).collect()),
        ),
        DecodingResult::I32(v) => (
            SampleKind::Elevation,
            elevation(v.iter().map(|&x| x as f64).collect()),
        ),
        DecodingResult::U32(v) => (
            SampleKind::Elevation,
            elevation(v.iter().map(|&x| x as f64).collect()),
        ),
        DecodingResult::F32(v) => (
            SampleKind::Elevation,
            elevation(v.iter().map(|&x| x as f64).collect()),
        ),
        DecodingResult::F64(v) => (SampleKind::Elevation, elevation(v)),
        DecodingResult::F16(v) => (
            SampleKind::Elevation,
            elevation(v.iter().map(|&x| x.to_f64()).collect()),
        ),
        _ => return Err("an unsupported sample format".into()),
    };
    let (w, h) = (w as usize, h as usize);
    if values.len() != w * h {
        return Err(format!("{} samples for {w}x{h} pixels", values.len()));
    }
    Ok(Heightmap {
        width: w,
        height: h,
        values,
        kind,
        geo,
        nodata_value: nodata,
        holes: Vec::new(),
    })
}

/// The GeoTIFF tags, when the file has a model (pixel scale and tie point, or a
/// transformation).
pub(crate) fn geo_reference<R: std::io::Read + std::io::Seek>(
    d: &mut Decoder<R>,
) -> Option<GeoReference> {
    let g = GeoReference {
        pixel_scale: d.get_tag_f64_vec(Tag::ModelPixelScaleTag).ok(),
        tiepoints: d.get_tag_f64_vec(Tag::ModelTiepointTag).ok(),
        transformation: d.get_tag_f64_vec(Tag::ModelTransformationTag).ok(),
        geokeys: d
            .get_tag_u16_vec(Tag::GeoKeyDirectoryTag)
            .unwrap_or_default(),
        geo_doubles: d.get_tag_f64_vec(Tag::GeoDoubleParamsTag).ok(),
        geo_ascii: d.get_tag_ascii_string(Tag::GeoAsciiParamsTag).ok(),
    };
    let model = (g.pixel_scale.is_some() && g.tiepoints.is_some()) || g.transformation.is_some();
    model.then_some(g)
}

/// Any other image through the `image` crate: grey, or colour converted to luma.
fn read_image(
    path: &Path,
    scene: &Path,
    line: usize,
    warnings: &mut Vec<String>,
) -> Result<Heightmap> {
    let img = image::open(path).map_err(|e| {
        Error::input(
            scene,
            line,
            format!(
                "cannot read heightmap {}: {e} (expected a grey PNG, TIFF, BMP or PGM, or an elevation TIFF)",
                path.display()
            ),
        )
    })?;
    let (w, h) = (img.width() as usize, img.height() as usize);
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
    // A float EXR keeps its values unscaled but, as before elevation rasters were read,
    // H still defaults to the terrain's size (only TIFF elevation rasters default to 1).
    Ok(Heightmap {
        width: w,
        height: h,
        values,
        kind: SampleKind::Grey,
        geo: None,
        nodata_value: None,
        holes: Vec::new(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn geokeys_are_looked_up_by_id() {
        let g = GeoReference {
            // Header (version 1, revision 1.0, 2 keys), then (id, location, count, value).
            geokeys: vec![1, 1, 0, 2, 1024, 0, 1, 2, 1025, 0, 1, 2],
            ..GeoReference::default()
        };
        assert_eq!(g.geokey(1024), Some(2));
        assert!(g.pixel_is_point());
        assert_eq!(g.geokey(3072), None);
        assert!(!GeoReference::default().pixel_is_point());
    }
}
