//! The sRGB transfer function, both ways: the PNGs a bake reads (materials, glTF base
//! colour textures) and the previews it writes are sRGB-encoded; lumels are linear.

/// sRGB transfer function: linear [0, 1] → 8-bit code.
pub fn encode_srgb(v: f32) -> u8 {
    let v = v.clamp(0.0, 1.0);
    let e = if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    };
    (e * 255.0).round() as u8
}

/// sRGB 8-bit code → linear.
pub fn decode_srgb(c: u8) -> f32 {
    let e = c as f32 / 255.0;
    if e <= 0.040_45 {
        e / 12.92
    } else {
        ((e + 0.055) / 1.055).powf(2.4)
    }
}
