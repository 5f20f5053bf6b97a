//! `lumel generate`: deterministic fractal heightmaps and ready-to-bake scene files.

use crate::error::{Error, Result};
use noise::{Fbm, MultiFractal, NoiseFn, Perlin, RidgedMulti, SuperSimplex};
use std::path::Path;

/// The look of a generated terrain.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Style {
    /// fBm Perlin noise: rolling hills.
    Hills,
    /// Ridged multifractal noise: sharp ridges and deep valleys.
    Ridged,
    /// fBm quantised to flat steps: terraces with vertical risers.
    Terraces,
}

/// Grey values in [0, 1], `n × n`, row-major; the same for the same arguments.
pub fn heights(n: usize, seed: u32, style: Style) -> Vec<f32> {
    // Features per terrain side and octaves, chosen by eye for each style.
    let (features, octaves) = match style {
        Style::Hills => (3.0, 5),
        Style::Ridged => (2.0, 5),
        Style::Terraces => (2.0, 3),
    };
    let freq = features / n as f64;
    let raw: Vec<f64> = match style {
        Style::Hills | Style::Terraces => {
            let f = Fbm::<Perlin>::new(seed)
                .set_octaves(octaves)
                .set_persistence(0.45);
            sample(n, freq, |p| f.get(p))
        }
        Style::Ridged => {
            let f = RidgedMulti::<SuperSimplex>::new(seed).set_octaves(octaves);
            sample(n, freq, |p| f.get(p))
        }
    };
    let (lo, hi) = raw
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let span = (hi - lo).max(1e-12);
    raw.into_iter()
        .map(|v| {
            let t = (v - lo) / span;
            match style {
                Style::Terraces => ((t * 6.0).floor().min(5.0) / 5.0) as f32,
                _ => t as f32,
            }
        })
        .collect()
}

fn sample(n: usize, freq: f64, f: impl Fn([f64; 2]) -> f64) -> Vec<f64> {
    (0..n * n)
        .map(|k| f([(k % n) as f64 * freq, (k / n) as f64 * freq]))
        .collect()
}

/// Writes `values` (`n × n`, 0..1) as a 16-bit grey PNG, whole or not at all.
pub fn write_heightmap(path: &Path, n: usize, values: &[f32]) -> Result<()> {
    let raw: Vec<u16> = values
        .iter()
        .map(|v| (v.clamp(0.0, 1.0) * 65535.0).round() as u16)
        .collect();
    let img = image::ImageBuffer::<image::Luma<u16>, _>::from_raw(n as u32, n as u32, raw)
        .expect("buffer matches size");
    crate::output::write_atomic(path, |tmp| {
        img.save_with_format(tmp, image::ImageFormat::Png)
            .map_err(|source| Error::Encode {
                path: tmp.to_path_buf(),
                source,
            })
    })
}

/// A scene file text for a generated heightmap: size 256, height 64, sky and a 30° sun.
pub fn scene_text(heightmap: &str, lightmap: &str) -> String {
    format!(
        "; made by `lumel generate`\n\
         [terrain]\n\
         size = 256\n\
         height = 64\n\
         heightmap = {heightmap}\n\
         lightmap = {lightmap}\n\
         lightmapsize = 256\n\
         \n\
         [light]\n\
         name = sky\n\
         type = 1\n\
         red = 70\n\
         green = 80\n\
         blue = 100\n\
         \n\
         [light]\n\
         name = sun\n\
         type = 2\n\
         pitch = 30\n\
         yaw = 60\n\
         red = 255\n\
         green = 240\n\
         blue = 215\n"
    )
}
