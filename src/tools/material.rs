//! `lumel generate --material`: a material texture painted from the terrain itself, as
//! terrain tools splat one: grass on gentle ground, scree on moderate slopes up high,
//! rock on steep slopes, snow on the heights of mountains where it can lie, each edge wobbled by
//! large-scale noise and every texel's brightness by fine detail noise. The same
//! terrain and seed give the same bytes (every texel from its own coordinates alone).

use crate::error::{Error, Result};
use crate::geometry::terrain::Terrain;
use noise::{Fbm, MultiFractal, NoiseFn, Perlin};
use rayon::prelude::*;
use std::path::Path;

/// Linear albedos of the layers (chosen by eye against photographs of each ground).
const GRASS_LOW: [f32; 3] = [0.10, 0.20, 0.05];
const GRASS_HIGH: [f32; 3] = [0.22, 0.26, 0.09];
const SCREE: [f32; 3] = [0.30, 0.27, 0.23];
const ROCK: [f32; 3] = [0.20, 0.18, 0.16];
const SNOW: [f32; 3] = [0.80, 0.82, 0.86];

/// Texels a heightmap cell, and the most a texture side gets.
pub const TEXELS_PER_CELL: u32 = 2;
/// See [`TEXELS_PER_CELL`].
pub const MAX_SIDE: u32 = 1024;

/// The layers' weights at one place, each in [0, 1], applied over grass in this order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Splat {
    /// Scree over grass.
    pub scree: f32,
    /// Rock over both.
    pub rock: f32,
    /// Snow over all.
    pub snow: f32,
}

/// The splat for slope `angle` (degrees from level) at relative height `t` (0 the
/// lowest vertex, 1 the highest) on a terrain whose relief is `relief` of its width
/// (height range over the longer side), with `wobble` in about [−1, 1] moving the edges.
pub fn splat(angle: f32, t: f32, relief: f32, wobble: f32) -> Splat {
    let rock = smoothstep(30.0, 42.0, angle + 6.0 * wobble);
    let scree = smoothstep(16.0, 26.0, angle + 4.0 * wobble) * smoothstep(0.35, 0.6, t);
    // Snow lies on the top fifth of mountains (relief over about a tenth of the
    // width), not on the highest hummock of a village or of low hills, and slides off
    // cliffs.
    let snow = smoothstep(0.8, 0.9, t + 0.05 * wobble)
        * (1.0 - smoothstep(35.0, 50.0, angle))
        * smoothstep(0.08, 0.15, relief);
    Splat { scree, rock, snow }
}

/// The linear albedo for `s` at relative height `t`, brightened by `detail` (about
/// [−1, 1]).
pub fn albedo(s: Splat, t: f32, detail: f32) -> [f32; 3] {
    let mut c = mix(GRASS_LOW, GRASS_HIGH, t.clamp(0.0, 1.0));
    c = mix(c, SCREE, s.scree);
    c = mix(c, ROCK, s.rock);
    c = mix(c, SNOW, s.snow);
    c.map(|v| (v * (1.0 + 0.15 * detail)).clamp(0.0, 1.0))
}

/// The texture size for `terrain`: [`TEXELS_PER_CELL`] a cell, at most [`MAX_SIDE`] a
/// side (the longer side; the other in proportion).
pub fn texture_size(terrain: &Terrain) -> [u32; 2] {
    let cells = [terrain.cells_x() as u32, terrain.cells_z() as u32];
    let longest = cells[0].max(cells[1]) * TEXELS_PER_CELL;
    let scale = (MAX_SIDE as f64 / longest as f64).min(1.0);
    cells.map(|c| ((c * TEXELS_PER_CELL) as f64 * scale).round().max(1.0) as u32)
}

/// The texture for `terrain` at `size`, sRGB-encoded RGB rows, u along +x and v along
/// +z as the preview maps it (with `materialscale = 1`).
pub fn paint(terrain: &Terrain, size: [u32; 2], seed: u32) -> Vec<u8> {
    let (lo, hi) = terrain.height_range();
    let span = (hi - lo).max(f32::MIN_POSITIVE);
    let relief = (hi - lo) / terrain.sx.max(terrain.sz);
    let large = Fbm::<Perlin>::new(seed).set_octaves(4);
    let fine = Fbm::<Perlin>::new(seed.wrapping_add(1)).set_octaves(3);
    let [w, h] = size;
    let mut out = vec![0u8; w as usize * h as usize * 3];
    out.par_chunks_mut(w as usize * 3)
        .enumerate()
        .for_each(|(v, row)| {
            for (u, px) in row.chunks_exact_mut(3).enumerate() {
                let (fu, fv) = ((u as f32 + 0.5) / w as f32, (v as f32 + 0.5) / h as f32);
                let (x, z) = (fu * terrain.sx, fv * terrain.sz);
                let t = (terrain.height_at(x, z) - lo) / span;
                let wobble = large.get([fu as f64 * 6.0, fv as f64 * 6.0]) as f32 * 1.5;
                let detail = fine.get([u as f64 / 6.0, v as f64 / 6.0]) as f32 * 1.5;
                let s = splat(slope_degrees(terrain, x, z), t, relief, wobble);
                let c = albedo(s, t, detail);
                for (o, c) in px.iter_mut().zip(c) {
                    *o = (srgb_encode(c) * 255.0).round() as u8;
                }
            }
        });
    out
}

/// Writes [`paint`] as an 8-bit sRGB PNG, whole or not at all.
pub fn write(path: &Path, terrain: &Terrain, seed: u32) -> Result<[u32; 2]> {
    let size = texture_size(terrain);
    let rgb = paint(terrain, size, seed);
    let img = image::RgbImage::from_raw(size[0], size[1], rgb)
        .ok_or_else(|| Error::input(path, 0, "the material texture does not match its size"))?;
    crate::lightmap::files::write_atomic(path, |tmp| {
        img.save_with_format(tmp, image::ImageFormat::Png)
            .map_err(|cause| Error::Encode {
                path: tmp.to_path_buf(),
                cause,
            })
    })?;
    Ok(size)
}

/// The slope at (x, z) in degrees from level, from central differences one cell wide
/// (smoother than a triangle's own normal, as a painter sees the ground).
fn slope_degrees(t: &Terrain, x: f32, z: f32) -> f32 {
    let gx = (t.height_at(x + t.dx, z) - t.height_at(x - t.dx, z)) / (2.0 * t.dx);
    let gz = (t.height_at(x, z + t.dz) - t.height_at(x, z - t.dz)) / (2.0 * t.dz);
    (gx * gx + gz * gz).sqrt().atan().to_degrees()
}

fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

fn mix(a: [f32; 3], b: [f32; 3], t: f32) -> [f32; 3] {
    [0, 1, 2].map(|k| a[k] + (b[k] - a[k]) * t)
}

/// Linear → sRGB transfer (IEC 61966-2-1).
fn srgb_encode(c: f32) -> f32 {
    if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_layer_goes_where_its_ground_is() {
        // Level low ground: grass only.
        assert_eq!(
            splat(0.0, 0.1, 0.5, 0.0),
            Splat {
                scree: 0.0,
                rock: 0.0,
                snow: 0.0
            }
        );
        // A 60° cliff: rock, no snow, at any height.
        let cliff = splat(60.0, 0.95, 0.5, 0.0);
        assert_eq!((cliff.rock, cliff.snow), (1.0, 0.0));
        // Level summit: snow; a 20° slope halfway up: some scree, no rock.
        assert_eq!(splat(2.0, 0.98, 0.5, 0.0).snow, 1.0);
        // …but not on the top of low relief (a village's 6 units over 128).
        assert_eq!(splat(2.0, 0.98, 0.05, 0.0).snow, 0.0);
        let mid = splat(22.0, 0.7, 0.5, 0.0);
        assert!(mid.scree > 0.3 && mid.rock == 0.0, "{mid:?}");
        // Snow is the brightest layer, rock darker than scree.
        assert!(albedo(splat(0.0, 1.0, 0.5, 0.0), 1.0, 0.0)[0] > 0.7);
        const { assert!(ROCK[0] < SCREE[0] && GRASS_LOW[1] > GRASS_LOW[0]) };
    }

    #[test]
    fn the_transfer_is_the_srgb_curve() {
        assert_eq!(srgb_encode(0.0), 0.0);
        assert!((srgb_encode(1.0) - 1.0).abs() < 1e-6);
        // 18 % grey encodes to about 46 % (118 of 255).
        assert!((srgb_encode(0.18) * 255.0 - 117.6).abs() < 1.0);
    }
}
