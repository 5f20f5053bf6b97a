//! Named float bands (`output = radiation`'s five, SPEC §11): one value a band a lumel,
//! written as an EXR of named channels or a float GeoTIFF of as many samples, each
//! band's name in GDAL's band descriptions, with the DEM's georeferencing and nodata.

use crate::error::{Error, Result};
use crate::lightmap::meta::FileMeta;
use crate::lightmap::output::Outputs;
use std::path::Path;
use tiff::encoder::colortype::ColorType;
use tiff::encoder::{Compression, DeflateLevel, TiffEncoder};
use tiff::tags::{PhotometricInterpretation, SampleFormat, Tag};

/// `output = radiation`'s bands, in order (SPEC §11).
pub const RADIATION: &[&str] = &["global", "beam", "diffuse", "reflected", "hours"];

/// W×H lumels of `names.len()` bands, band-interleaved (lumel k's band b at k·B + b).
#[derive(Debug, Clone, PartialEq)]
pub struct Bands {
    /// Lumels along x.
    pub width: u32,
    /// Lumels along z.
    pub height: u32,
    /// Each band's name, in order.
    pub names: &'static [&'static str],
    /// The values.
    pub data: Vec<f32>,
}

impl Bands {
    /// A W×H map of `names` bands, all 0.
    pub fn zeros(width: u32, height: u32, names: &'static [&'static str]) -> Self {
        Bands {
            width,
            height,
            names,
            data: vec![0.0; width as usize * height as usize * names.len()],
        }
    }

    /// A W×H map of `names` bands from one row-major channel a band (the first
    /// `names.len()` of `channels`).
    pub(crate) fn interleaved(
        width: u32,
        height: u32,
        names: &'static [&'static str],
        channels: &[Vec<f32>],
    ) -> Self {
        let mut out = Bands::zeros(width, height, names);
        for (b, ch) in channels.iter().take(names.len()).enumerate() {
            for (k, v) in ch.iter().enumerate() {
                out.data[k * names.len() + b] = *v;
            }
        }
        out
    }

    /// Band `b` of lumel (u, v).
    pub fn get(&self, u: u32, v: u32, b: usize) -> f32 {
        self.data[(v as usize * self.width as usize + u as usize) * self.names.len() + b]
    }

    /// Band `b` of every lumel, row-major.
    pub fn band(&self, b: usize) -> Vec<f32> {
        self.data
            .iter()
            .skip(b)
            .step_by(self.names.len())
            .copied()
            .collect()
    }

    /// Refuses NaN or an infinity (a bug in lumel: exit 1, nothing written).
    pub fn check_finite(&self) -> Result<()> {
        match self.data.iter().position(|v| !v.is_finite()) {
            None => Ok(()),
            Some(i) => {
                let k = i / self.names.len();
                Err(Error::Internal(format!(
                    "band {} holds a non-finite value at u = {}, v = {}; nothing written",
                    self.names[i % self.names.len()],
                    k % self.width.max(1) as usize,
                    k / self.width.max(1) as usize
                )))
            }
        }
    }
}

/// Stages `bands` into `out` as EXR (`exr`) or float TIFF.
pub fn stage(
    out: &mut Outputs,
    bands: &Bands,
    path: &Path,
    exr: bool,
    meta: &FileMeta,
) -> Result<()> {
    bands.check_finite()?;
    out.stage(path, |tmp| match exr {
        true => encode_exr(bands, tmp),
        false => encode_tiff(bands, tmp, meta),
    })
}

fn io_error(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Io {
        context: format!("writing {}", path.display()),
        cause: std::io::Error::other(e.to_string()),
    }
}

/// An EXR of one 32-bit float channel a band, named as the band.
fn encode_exr(bands: &Bands, path: &Path) -> Result<()> {
    use exr::prelude::*;
    let (w, h, n) = (
        bands.width as usize,
        bands.height as usize,
        bands.names.len(),
    );
    let channels: SmallVec<[AnyChannel<FlatSamples>; 4]> = (0..n)
        .map(|b| AnyChannel::new(bands.names[b], FlatSamples::F32(bands.band(b))))
        .collect();
    let layer = Layer::new(
        (w, h),
        LayerAttributes::default(),
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(channels),
    );
    Image::from_layer(layer)
        .write()
        .to_file(path)
        .map_err(|e| io_error(path, e))
}

/// Five float samples a pixel (what [`encode_tiff`] writes for radiation).
struct Float5;

impl ColorType for Float5 {
    type Inner = f32;
    const TIFF_VALUE: PhotometricInterpretation = PhotometricInterpretation::BlackIsZero;
    const BITS_PER_SAMPLE: &'static [u16] = &[32; 5];
    const SAMPLE_FORMAT: &'static [SampleFormat] = &[SampleFormat::IEEEFP; 5];
    fn horizontal_predict(_: &[f32], _: &mut Vec<f32>) {
        unreachable!("no predictor is asked for")
    }
}

/// GDAL's band descriptions (the GDAL_METADATA tag's DESCRIPTION items).
fn gdal_metadata(names: &[&str]) -> String {
    let items: String = names
        .iter()
        .enumerate()
        .map(|(i, n)| {
            format!("<Item name=\"DESCRIPTION\" sample=\"{i}\" role=\"description\">{n}</Item>")
        })
        .collect();
    format!("<GDALMetadata>{items}</GDALMetadata>")
}

/// A deflate float TIFF of five samples a pixel, the first the photometric grey and the
/// rest extra samples, with band descriptions, `meta`'s georeferencing and nodata.
fn encode_tiff(bands: &Bands, path: &Path, meta: &FileMeta) -> Result<()> {
    if bands.names.len() != 5 {
        return Err(Error::Internal(format!(
            "a TIFF of {} bands; lumel writes five",
            bands.names.len()
        )));
    }
    let err = |e: tiff::TiffError| io_error(path, e);
    let file = std::fs::File::create(path).map_err(|e| io_error(path, e))?;
    let mut enc = TiffEncoder::new(std::io::BufWriter::new(file))
        .map_err(err)?
        .with_compression(Compression::Deflate(DeflateLevel::Balanced));
    let n = bands.names.len();
    let mut data = bands.data.clone();
    if let Some(nd) = &meta.nodata {
        for (k, _) in nd.lumels.iter().enumerate().filter(|(_, h)| **h) {
            data[k * n..(k + 1) * n].fill(nd.written());
        }
    }
    let mut img = enc
        .new_image::<Float5>(bands.width, bands.height)
        .map_err(err)?;
    let d = img.encoder();
    d.write_tag(Tag::ExtraSamples, &[0u16; 4][..])
        .map_err(err)?;
    d.write_tag(Tag::Unknown(42112), gdal_metadata(bands.names).as_str())
        .map_err(err)?;
    if let Some(g) = &meta.geo {
        super::geotiff::write_geo_tags(d, g).map_err(err)?;
    }
    if let Some(nd) = &meta.nodata {
        let text = nd.value.map_or("nan".to_string(), |v| format!("{v}"));
        d.write_tag(Tag::GdalNodata, text.as_str()).map_err(err)?;
    }
    img.write_data(&data).map_err(err)
}

/// Reads an EXR of named float channels as the bands `names` (each must be there).
pub fn read_exr(path: &Path, names: &'static [&'static str]) -> Result<Bands> {
    let (w, h, channels) = read_channels(path, names).map_err(|why| Error::Io {
        context: format!("reading {}", path.display()),
        cause: std::io::Error::other(why),
    })?;
    Ok(Bands::interleaved(w as u32, h as u32, names, &channels))
}

/// The channels `names` of an EXR's first layer, each row-major: its width, height and
/// each channel's values (a missing channel is an error naming it).
pub(crate) fn read_channels(
    path: &Path,
    names: &[&str],
) -> std::result::Result<(usize, usize, Vec<Vec<f32>>), String> {
    let image = exr::prelude::read_all_flat_layers_from_file(path).map_err(|e| e.to_string())?;
    let layer = image.layer_data.first().ok_or("no layer")?;
    let (w, h) = (layer.size.width(), layer.size.height());
    let channels = names
        .iter()
        .map(|name| {
            let ch = layer
                .channel_data
                .list
                .iter()
                .find(|c| c.name.to_string() == *name)
                .ok_or_else(|| format!("no channel `{name}`"))?;
            Ok((0..w * h)
                .map(|k| ch.sample_data.value_by_flat_index(k).to_f32())
                .collect())
        })
        .collect::<std::result::Result<Vec<Vec<f32>>, String>>()?;
    Ok((w, h, channels))
}
