//! A glTF material's base colour texture, reduced to the one number a bounce needs: its
//! mean linear colour (docs/bounces.md "Albedo": a mesh's albedo is glTF's base colour,
//! factor × texture mean). The texture is PNG or JPEG (glTF 2.0 §5.18), sRGB-encoded
//! (§3.9.2), held in a buffer view, a `data:` URI or a file beside the glTF.

use crate::colour::decode_srgb;
use crate::scene::paths::Confinement;
use std::collections::HashMap;
use std::path::Path;

/// Mean texture colours by image index, so primitives sharing an image decode it once.
pub struct TextureMeans<'a> {
    base: &'a Path,
    confinement: &'a Confinement,
    data: &'a [&'a [u8]],
    means: HashMap<usize, [f32; 3]>,
}

impl<'a> TextureMeans<'a> {
    /// Textures read relative to `base`, files held to `confinement`, buffer views out
    /// of `data` (the file's buffers).
    pub fn new(base: &'a Path, confinement: &'a Confinement, data: &'a [&'a [u8]]) -> Self {
        TextureMeans {
            base,
            confinement,
            data,
            means: HashMap::new(),
        }
    }

    /// The mean linear RGB of `image`, decoded once.
    pub fn mean(&mut self, image: &gltf::Image) -> Result<[f32; 3], String> {
        if let Some(m) = self.means.get(&image.index()) {
            return Ok(*m);
        }
        let bytes = self
            .encoded(image)
            .map_err(|e| format!("image {}: {e}", image.index()))?;
        let decoded = image::load_from_memory(&bytes)
            .map_err(|e| format!("image {}: not a readable PNG or JPEG: {e}", image.index()))?;
        let m = mean_linear(&decoded.to_rgb8());
        self.means.insert(image.index(), m);
        Ok(m)
    }

    /// The image's encoded bytes, wherever the file keeps them.
    fn encoded(&self, image: &gltf::Image) -> Result<Vec<u8>, String> {
        match image.source() {
            gltf::image::Source::View { view, .. } => {
                let buffer = self
                    .data
                    .get(view.buffer().index())
                    .ok_or("its buffer view names a buffer the file lacks")?;
                let end = view.offset().checked_add(view.length());
                end.and_then(|end| buffer.get(view.offset()..end))
                    .map(<[u8]>::to_vec)
                    .ok_or_else(|| {
                        format!(
                            "its buffer view ({} bytes at {}) runs past its buffer of {} bytes",
                            view.length(),
                            view.offset(),
                            buffer.len()
                        )
                    })
            }
            gltf::image::Source::Uri { uri, .. } => self.read_uri(uri),
        }
    }

    fn read_uri(&self, uri: &str) -> Result<Vec<u8>, String> {
        if let Some(rest) = uri.strip_prefix("data:") {
            let (_, payload) = rest
                .split_once(";base64,")
                .ok_or("a data: URI without `;base64,`; expected base64 data")?;
            return base64::decode(payload).map_err(|e| format!("its data: URI: {e}"));
        }
        let named = super::gltf_file::uri_file_name(uri);
        let path = self.base.join(&named);
        self.confinement
            .input("a texture of a glTF mesh", &named, &path)
            .map_err(|m| format!("{m}; expected an image"))?;
        std::fs::read(&path).map_err(|e| format!("cannot read {}: {e}", path.display()))
    }
}

/// The mean over an image's pixels of their sRGB-decoded colour.
fn mean_linear(rgb: &image::RgbImage) -> [f32; 3] {
    let table: Vec<f64> = (0..=255u8).map(|c| decode_srgb(c) as f64).collect();
    let mut sum = [0.0f64; 3];
    for p in rgb.pixels() {
        for k in 0..3 {
            sum[k] += table[p.0[k] as usize];
        }
    }
    let n = (rgb.width() as f64 * rgb.height() as f64).max(1.0);
    sum.map(|s| (s / n) as f32)
}
