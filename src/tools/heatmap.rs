//! A perceptual colour map for difference images.

use image::{ImageBuffer, Rgb};

/// Control points of matplotlib's "inferno" map (perceptually uniform, dark to light),
/// sampled at 9 evenly spaced positions and interpolated linearly.
const INFERNO: [[f32; 3]; 9] = [
    [0.001, 0.000, 0.014],
    [0.107, 0.047, 0.278],
    [0.316, 0.071, 0.485],
    [0.512, 0.128, 0.482],
    [0.709, 0.212, 0.378],
    [0.878, 0.337, 0.231],
    [0.976, 0.540, 0.039],
    [0.973, 0.770, 0.190],
    [0.988, 0.998, 0.645],
];

/// The colour for t in [0, 1].
pub fn inferno(t: f32) -> [u8; 3] {
    let x = t.clamp(0.0, 1.0) * (INFERNO.len() - 1) as f32;
    let i = (x.floor() as usize).min(INFERNO.len() - 2);
    let f = x - i as f32;
    let c = |k: usize| ((INFERNO[i][k] * (1.0 - f) + INFERNO[i + 1][k] * f) * 255.0).round() as u8;
    [c(0), c(1), c(2)]
}

/// Renders `values` (W×H, row-major) with 0 → the darkest colour and `top` → the lightest.
pub fn render(values: &[f32], width: u32, height: u32, top: f32) -> ImageBuffer<Rgb<u8>, Vec<u8>> {
    let raw: Vec<u8> = values.iter().flat_map(|v| inferno(v / top)).collect();
    ImageBuffer::from_raw(width, height, raw).expect("buffer matches size")
}
