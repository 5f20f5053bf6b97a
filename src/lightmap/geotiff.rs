//! Float GeoTIFF lightmaps: 3 samples a pixel, 32-bit float, linear (like EXR), with the
//! heightmap's georeferencing carried over onto the lumel grid, so the lightmap lies on
//! its DEM in a GIS.
//!
//! The DEM's samples are the terrain's *vertices*; lumel (u, v) covers the vertex-space
//! rectangle [u·(n−1)/W, (u+1)·(n−1)/W] × [v·(m−1)/H, (v+1)·(m−1)/H]. In the DEM's
//! raster space vertex (i, j) sits at (i + c, j + c), c = ½ for a PixelIsArea raster
//! (raster coordinates count pixel corners, the sample is the pixel's centre) and 0 for
//! PixelIsPoint. The lightmap is written PixelIsArea, so its raster point (U, V) is the
//! DEM raster point (U·(n−1)/W + c, V·(m−1)/H + c): an affine map composed into the
//! DEM's model transformation (or its pixel scale and tie point).

use crate::error::{Error, Result};
use crate::lightmap::meta::FileMeta;
use crate::lightmap::Lightmap;
use crate::scene::heightmap::GeoReference;
use std::path::Path;
use tiff::encoder::colortype::{Gray32Float, RGB32Float};
use tiff::encoder::{Compression, DeflateLevel, TiffEncoder};
use tiff::tags::Tag;

/// GTRasterTypeGeoKey and RasterPixelIsArea.
const GT_RASTER_TYPE: u16 = 1025;
const RASTER_PIXEL_IS_AREA: u16 = 1;

/// The georeferencing of a `lm`-sized lightmap over a DEM of `dem` pixels georeferenced
/// by `g`; None when `g` has neither a transformation nor a pixel scale with one tie
/// point (several tie points are a warp lumel does not carry over).
pub fn lightmap_georeference(
    g: &GeoReference,
    dem: [usize; 2],
    lm: [u32; 2],
) -> Option<GeoReference> {
    let c = if g.pixel_is_point() { 0.0 } else { 0.5 };
    let ax = (dem[0] - 1) as f64 / lm[0] as f64;
    let ay = (dem[1] - 1) as f64 / lm[1] as f64;
    let mut out = GeoReference {
        geokeys: raster_type_area(&g.geokeys),
        geo_doubles: g.geo_doubles.clone(),
        geo_ascii: g.geo_ascii.clone(),
        ..GeoReference::default()
    };
    if let Some(m) = g.transformation.as_ref().filter(|m| m.len() == 16) {
        // model = M · (I, J, K, 1) with I = ax·U + c, J = ay·V + c.
        let mut t = m.clone();
        for r in 0..4 {
            let row = &m[4 * r..4 * r + 4];
            t[4 * r] = row[0] * ax;
            t[4 * r + 1] = row[1] * ay;
            t[4 * r + 3] = row[0] * c + row[1] * c + row[3];
        }
        out.transformation = Some(t);
        return Some(out);
    }
    match (&g.pixel_scale, &g.tiepoints) {
        (Some(s), Some(tp)) if s.len() >= 2 && tp.len() == 6 => {
            let (i0, j0, k0, x0, y0, z0) = (tp[0], tp[1], tp[2], tp[3], tp[4], tp[5]);
            // X = X0 + (I − I0)·Sx, Y = Y0 − (J − J0)·Sy at the lightmap's (0, 0).
            out.tiepoints = Some(vec![
                0.0,
                0.0,
                k0,
                x0 + (c - i0) * s[0],
                y0 - (c - j0) * s[1],
                z0,
            ]);
            let mut scale = s.clone();
            scale[0] *= ax;
            scale[1] *= ay;
            out.pixel_scale = Some(scale);
            Some(out)
        }
        _ => None,
    }
}

/// The GeoKey directory with GTRasterTypeGeoKey set to PixelIsArea (added if absent).
fn raster_type_area(keys: &[u16]) -> Vec<u16> {
    if keys.len() < 4 {
        return vec![1, 1, 0, 1, GT_RASTER_TYPE, 0, 1, RASTER_PIXEL_IS_AREA];
    }
    let mut k = keys.to_vec();
    let n = k[3] as usize;
    for e in 0..n {
        let at = 4 + 4 * e;
        if k.get(at) == Some(&GT_RASTER_TYPE) && k.len() >= at + 4 {
            k[at + 1] = 0;
            k[at + 3] = RASTER_PIXEL_IS_AREA;
            return k;
        }
    }
    // Keys are sorted by id; insert ours in its place.
    let pos = (0..n)
        .find(|&e| k.get(4 + 4 * e).is_some_and(|&id| id > GT_RASTER_TYPE))
        .unwrap_or(n);
    let at = 4 + 4 * pos;
    k.splice(at..at, [GT_RASTER_TYPE, 0, 1, RASTER_PIXEL_IS_AREA]);
    k[3] += 1;
    k
}

/// Writes `lm` as a deflate-compressed float32 TIFF to `path` (not atomically: see
/// [`super::files::write_atomic`]): RGB, or one grey band with `meta.one_band`; with
/// `meta`'s georeferencing, and its nodata lumels written as the nodata value with
/// GDAL_NODATA set.
pub fn encode(lm: &Lightmap, path: &Path, meta: &FileMeta) -> Result<()> {
    let io = |e: std::io::Error| Error::Io {
        context: format!("writing {}", path.display()),
        cause: e,
    };
    let tiff_err = |e: tiff::TiffError| match e {
        tiff::TiffError::IoError(e) => io(e),
        e => Error::Io {
            context: format!("encoding {}", path.display()),
            cause: std::io::Error::other(e.to_string()),
        },
    };
    let file = std::fs::File::create(path).map_err(io)?;
    let mut enc = TiffEncoder::new(std::io::BufWriter::new(file))
        .map_err(tiff_err)?
        .with_compression(Compression::Deflate(DeflateLevel::Balanced));
    let hole = |k: usize| meta.nodata.as_ref().filter(|n| n.lumels[k]);
    let data: Vec<f32> = if meta.one_band {
        (0..lm.data.len())
            .map(|k| hole(k).map_or(lm.data[k][0], |n| n.written()))
            .collect()
    } else {
        (0..lm.data.len())
            .flat_map(|k| hole(k).map_or(lm.data[k], |n| [n.written(); 3]))
            .collect()
    };
    let tags = |d: &mut tiff::encoder::DirectoryEncoder<'_, _, _>| -> Result<()> {
        if let Some(g) = &meta.geo {
            write_geo_tags(d, g).map_err(tiff_err)?;
        }
        if let Some(n) = &meta.nodata {
            let text = n.value.map_or("nan".to_string(), |v| format!("{v}"));
            d.write_tag(Tag::GdalNodata, text.as_str())
                .map_err(tiff_err)?;
        }
        Ok(())
    };
    if meta.one_band {
        let mut img = enc
            .new_image::<Gray32Float>(lm.width, lm.height)
            .map_err(tiff_err)?;
        tags(img.encoder())?;
        img.write_data(&data).map_err(tiff_err)
    } else {
        let mut img = enc
            .new_image::<RGB32Float>(lm.width, lm.height)
            .map_err(tiff_err)?;
        tags(img.encoder())?;
        img.write_data(&data).map_err(tiff_err)
    }
}

pub(crate) fn write_geo_tags<W: std::io::Write + std::io::Seek, K: tiff::encoder::TiffKind>(
    d: &mut tiff::encoder::DirectoryEncoder<'_, W, K>,
    g: &GeoReference,
) -> tiff::TiffResult<()> {
    if let Some(v) = &g.pixel_scale {
        d.write_tag(Tag::ModelPixelScaleTag, &v[..])?;
    }
    if let Some(v) = &g.tiepoints {
        d.write_tag(Tag::ModelTiepointTag, &v[..])?;
    }
    if let Some(v) = &g.transformation {
        d.write_tag(Tag::ModelTransformationTag, &v[..])?;
    }
    if !g.geokeys.is_empty() {
        d.write_tag(Tag::GeoKeyDirectoryTag, &g.geokeys[..])?;
    }
    if let Some(v) = &g.geo_doubles {
        d.write_tag(Tag::GeoDoubleParamsTag, &v[..])?;
    }
    if let Some(v) = &g.geo_ascii {
        d.write_tag(Tag::GeoAsciiParamsTag, v.as_str())?;
    }
    Ok(())
}

/// Reads a float TIFF lightmap (RGB, or one band as three equal channels) and its
/// georeferencing.
pub fn decode(path: &Path) -> std::result::Result<(Lightmap, Option<GeoReference>), String> {
    let file = std::fs::File::open(path).map_err(|e| e.to_string())?;
    let mut d =
        tiff::decoder::Decoder::new(std::io::BufReader::new(file)).map_err(|e| e.to_string())?;
    let (w, h) = d.dimensions().map_err(|e| e.to_string())?;
    let geo = crate::scene::heightmap::geo_reference(&mut d);
    let n = w as usize * h as usize;
    let data = match d.read_image().map_err(|e| e.to_string())? {
        tiff::decoder::DecodingResult::F32(v) if v.len() == n * 3 => {
            v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()
        }
        tiff::decoder::DecodingResult::F32(v) if v.len() == n => {
            v.iter().map(|&c| [c; 3]).collect()
        }
        _ => return Err("expected 1 or 3 float32 samples a pixel".into()),
    };
    Ok((
        Lightmap {
            width: w,
            height: h,
            data,
        },
        geo,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn area(keys: &[u16]) -> GeoReference {
        GeoReference {
            pixel_scale: Some(vec![30.0, 30.0, 0.0]),
            tiepoints: Some(vec![0.0, 0.0, 0.0, 500_000.0, 4_000_000.0, 0.0]),
            geokeys: keys.to_vec(),
            ..GeoReference::default()
        }
    }

    #[test]
    fn a_pixel_is_area_dem_maps_its_first_vertex_half_a_pixel_in() {
        // 101×51 DEM pixels of 30 m: vertices span 100×50 pixels = 3000 m × 1500 m,
        // starting half a pixel (15 m) in from the corner; 200×100 lumels of 15 m.
        let g = lightmap_georeference(&area(&[]), [101, 51], [200, 100]).unwrap();
        assert_eq!(g.pixel_scale, Some(vec![15.0, 15.0, 0.0]));
        assert_eq!(
            g.tiepoints,
            Some(vec![0.0, 0.0, 0.0, 500_015.0, 3_999_985.0, 0.0])
        );
        assert_eq!(g.geokeys, vec![1, 1, 0, 1, 1025, 0, 1, 1]);
    }

    #[test]
    fn a_pixel_is_point_dem_starts_at_its_tie_point_and_the_key_becomes_area() {
        let keys = [1, 1, 0, 2, 1024, 0, 1, 2, 1025, 0, 1, 2];
        let g = lightmap_georeference(&area(&keys), [101, 51], [100, 50]).unwrap();
        assert_eq!(g.pixel_scale, Some(vec![30.0, 30.0, 0.0]));
        assert_eq!(
            g.tiepoints,
            Some(vec![0.0, 0.0, 0.0, 500_000.0, 4_000_000.0, 0.0])
        );
        assert_eq!(g.geokeys, vec![1, 1, 0, 2, 1024, 0, 1, 2, 1025, 0, 1, 1]);
    }

    #[test]
    fn a_transformation_composes_with_the_lumel_grid() {
        // A rotated-free transformation equal to the scale/tie point above.
        let m = vec![
            30.0,
            0.0,
            0.0,
            500_000.0,
            0.0,
            -30.0,
            0.0,
            4_000_000.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            1.0,
        ];
        let g = GeoReference {
            transformation: Some(m),
            ..GeoReference::default()
        };
        let t = lightmap_georeference(&g, [101, 51], [200, 100])
            .unwrap()
            .transformation
            .unwrap();
        // Lightmap raster (0, 0) → model (500 015, 3 999 985); (200, 100) → the last vertex.
        let at = |u: f64, v: f64| (t[0] * u + t[1] * v + t[3], t[4] * u + t[5] * v + t[7]);
        assert_eq!(at(0.0, 0.0), (500_015.0, 3_999_985.0));
        assert_eq!(at(200.0, 100.0), (500_015.0 + 3000.0, 3_999_985.0 - 1500.0));
        // Several tie points without a transformation: not carried over.
        let warp = GeoReference {
            tiepoints: Some(vec![0.0; 12]),
            pixel_scale: Some(vec![1.0, 1.0, 0.0]),
            ..GeoReference::default()
        };
        assert!(lightmap_georeference(&warp, [3, 3], [2, 2]).is_none());
    }
}
