//! The sky of a scene with `type = 5` lights, prepared once for the bakers (SPEC §12):
//! every map (turned by its `rotation`, times its colour) and every uniform sky summed
//! into one equirectangular grid, what lights open flat ground, the sun split out of
//! it, and the directions drawn by importance for the bakers that sample directions.
//!
//! **A sun inside the map** (docs/skies.md): a pixel whose luminance is above
//! [`SUN_RATIO`] times the sky's mean luminance (over the upper hemisphere, by solid
//! angle) keeps that much and gives the rest of its radiance to a directional light:
//! the pixels so split are gathered into suns, each the pixels within [`SUN_RADIUS`]
//! of its brightest one, lighting a plane facing it with (1/π)·Σ L·dΩ. A sun disc is a
//! tiny region 10⁴× brighter than the sky around it; as a sun its shadows are sharp
//! and both bakers trace it as they trace a `type = 2` light, and what stays in the
//! map lies within [`SUN_RATIO`]× its mean, which the sectors of the cpu's horizons
//! and the Vulkan baker's directions integrate within the quality bounds.

use super::lighting::Sun;
use super::sky_image::SkyImage;
use glam::Vec3;
use std::f64::consts::{PI, TAU};
use std::sync::Arc;

/// A pixel brighter than this many times the sky's mean luminance gives its excess to
/// a sun.
pub const SUN_RATIO: f64 = 100.0;

/// The angular radius (radians) that gathers split pixels into one sun: 5°.
pub const SUN_RADIUS: f64 = 0.087_266_462_599_716_48;

/// The share of the directions drawn by the sky's light (Σ L/E per solid angle); the
/// rest are drawn evenly over the hemisphere, so no part of the sky goes without.
///
/// Not by L·cos θ: a terrain hides the sky near the horizon, so that is where its
/// visibility varies and where a direction set needs its points. Measured on hills at
/// 128² under `lumel sky --turbidity 3 --pitch 30 --yaw 45`, Vulkan `normal` (K = 384)
/// against the cpu `reference`, mean |Δ|/E in red: 0.0111 by L·cos alone, 0.0047 half
/// by L·cos and half even, 0.0040 all even, 0.0033 by L alone, 0.0033 at 0.9 by L.
pub const IMPORTANCE: f64 = 0.9;

/// The most suns one sky is split into; farther pixels join the nearest.
pub const MAX_SUNS: usize = 8;

/// One `type = 5` light: its map, rotation R (degrees) and colour (tint × intensity).
#[derive(Debug, Clone, PartialEq)]
pub struct MapLight {
    /// The map.
    pub image: Arc<SkyImage>,
    /// R, degrees.
    pub rotation: f64,
    /// What its radiance is multiplied by, per channel.
    pub color: [f32; 3],
}

/// Rec. 709 luminance of linear RGB.
#[inline]
pub fn luminance(c: [f32; 3]) -> f64 {
    0.2126 * c[0] as f64 + 0.7152 * c[1] as f64 + 0.0722 * c[2] as f64
}

/// The sky as the bakers see it: one map in the frame of the first (its size and
/// rotation), holding every map and uniform sky, less the suns split out.
#[derive(Debug, Clone, PartialEq)]
pub struct ImageSky {
    width: usize,
    height: usize,
    /// Rows from the bottom (row 0 is the nadir's), so row j's centre is at
    /// v = (j + ½)/H.
    pixels: Vec<[f32; 3]>,
    /// cos R, sin R of the grid.
    turn: (f64, f64),
    /// E on open flat ground of what stays in the map (the suns apart).
    pub open_flat: [f32; 3],
    /// The suns split out of the map.
    pub suns: Vec<Sun>,
    /// The pixels' share of the directions (see [`ImageSky::directions`]): each row's
    /// share, summed from the bottom (H + 1 entries), and within each row each
    /// pixel's, summed (W + 1 entries a row).
    row_cdf: Vec<f64>,
    col_cdf: Vec<f64>,
}

/// Where direction `d` (unit, lumel's frame) reads a map of rotation (cos R, sin R):
/// (u, v) as SPEC §12 states them.
#[inline]
pub fn map_uv(d: Vec3, (c, s): (f64, f64)) -> (f64, f64) {
    let (x, y, z) = (d.x as f64, d.y as f64, d.z as f64);
    let (xr, zr) = (x * c + z * s, -x * s + z * c);
    let u = 0.5 - zr.atan2(xr) / TAU;
    let v = 0.5 + y.clamp(-1.0, 1.0).asin() / PI;
    (u, v)
}

/// The unit direction that reads (u, v) of a map of rotation (cos R, sin R): the
/// inverse of [`map_uv`].
pub fn map_direction(u: f64, v: f64, (c, s): (f64, f64)) -> Vec3 {
    let lat = (v - 0.5) * PI;
    let psi = (0.5 - u) * TAU;
    let (xr, y, zr) = (lat.cos() * psi.cos(), lat.sin(), lat.cos() * psi.sin());
    // ω' = R·ω; its inverse turns back.
    Vec3::new((xr * c - zr * s) as f32, y as f32, (xr * s + zr * c) as f32)
}

/// Bilinear between pixel centres, wrapping in u, clamped in v; `pixels` rows from the
/// bottom.
fn bilinear(pixels: &[[f32; 3]], w: usize, h: usize, u: f64, v: f64) -> [f32; 3] {
    let fu = u * w as f64 - 0.5;
    let fv = (v * h as f64 - 0.5).clamp(0.0, (h - 1) as f64);
    let (i0, j0) = (fu.floor(), fv.floor());
    let (tu, tv) = (fu - i0, fv - j0);
    let i0 = (i0 as i64).rem_euclid(w as i64) as usize;
    let i1 = (i0 + 1) % w;
    let j0 = j0 as usize;
    let j1 = (j0 + 1).min(h - 1);
    let at = |i: usize, j: usize| pixels[j * w + i];
    let mut out = [0.0f32; 3];
    for (c, o) in out.iter_mut().enumerate() {
        let top = at(i0, j0)[c] as f64 * (1.0 - tu) + at(i1, j0)[c] as f64 * tu;
        let bottom = at(i0, j1)[c] as f64 * (1.0 - tu) + at(i1, j1)[c] as f64 * tu;
        *o = (top * (1.0 - tv) + bottom * tv) as f32;
    }
    out
}

/// A map's pixels with rows from the bottom.
fn from_bottom(img: &SkyImage) -> Vec<[f32; 3]> {
    (0..img.height)
        .rev()
        .flat_map(|j| {
            img.pixels[j * img.width..(j + 1) * img.width]
                .iter()
                .copied()
        })
        .collect()
}

/// Row j's (from the bottom) sin of its lower and upper latitude, its part above the
/// horizon.
fn row_band(j: usize, h: usize) -> (f64, f64) {
    let lat = |v: f64| ((v - 0.5) * PI).sin();
    (
        lat(j as f64 / h as f64).max(0.0),
        lat((j + 1) as f64 / h as f64).max(0.0),
    )
}

/// The image skies built last, with what they were built from: a bake builds its
/// [`super::lighting::LightSet`] several times (the cost model, the pilots, the memory
/// estimate, each baker), and combining a 4096 × 2048 map, splitting its suns and
/// summing its cumulative tables took about 0.6 s each time (a bake of 8² lumels under
/// it: 4.0 s, against 0.3 s under a 512 × 256 map). The key holds the maps' `Arc`s, so
/// no other map can take a kept one's address.
static BUILT: std::sync::Mutex<Vec<(Key, Arc<ImageSky>)>> = std::sync::Mutex::new(Vec::new());

/// How many built skies [`BUILT`] keeps.
const KEPT: usize = 2;

/// What an image sky is built from: each map (by identity), its rotation and colour
/// bits, and the uniform colour's bits.
#[derive(Debug, Clone)]
struct Key {
    maps: Vec<(Arc<SkyImage>, u64, [u32; 3])>,
    uniform: [u32; 3],
}

impl Key {
    fn of(maps: &[MapLight], uniform: [f32; 3]) -> Key {
        Key {
            maps: maps
                .iter()
                .map(|m| {
                    (
                        m.image.clone(),
                        m.rotation.to_bits(),
                        m.color.map(f32::to_bits),
                    )
                })
                .collect(),
            uniform: uniform.map(f32::to_bits),
        }
    }

    fn same(&self, o: &Key) -> bool {
        self.uniform == o.uniform
            && self.maps.len() == o.maps.len()
            && self
                .maps
                .iter()
                .zip(&o.maps)
                .all(|(a, b)| Arc::ptr_eq(&a.0, &b.0) && a.1 == b.1 && a.2 == b.2)
    }
}

/// [`ImageSky::new`], or the same sky built from the same maps before (see [`BUILT`]).
pub fn shared(maps: &[MapLight], uniform: [f32; 3]) -> Option<Arc<ImageSky>> {
    maps.first()?;
    let key = Key::of(maps, uniform);
    // A panic while the lock was held leaves whole entries: the data is still good.
    let lock = || BUILT.lock().unwrap_or_else(|e| e.into_inner());
    if let Some((_, sky)) = lock().iter().find(|(k, _)| k.same(&key)) {
        return Some(sky.clone());
    }
    let sky = Arc::new(ImageSky::new(maps, uniform)?);
    let mut built = lock();
    if built.len() >= KEPT {
        built.remove(0);
    }
    built.push((key, sky.clone()));
    Some(sky)
}

impl ImageSky {
    /// The sky of `maps` and the uniform colour `uniform` (Σ of the `type = 1` lights),
    /// None without a map.
    pub fn new(maps: &[MapLight], uniform: [f32; 3]) -> Option<ImageSky> {
        let first = maps.first()?;
        let (w, h) = (first.image.width, first.image.height);
        let turn = first.rotation.to_radians();
        let turn = (turn.cos(), turn.sin());
        let mut pixels = vec![uniform; w * h];
        for m in maps {
            let own = from_bottom(&m.image);
            let mt = m.rotation.to_radians();
            let mt = (mt.cos(), mt.sin());
            let same = Arc::ptr_eq(&m.image, &first.image) && m.rotation == first.rotation;
            for j in 0..h {
                for i in 0..w {
                    let l = if same {
                        own[j * w + i]
                    } else {
                        let d = map_direction(
                            (i as f64 + 0.5) / w as f64,
                            (j as f64 + 0.5) / h as f64,
                            turn,
                        );
                        let (u, v) = map_uv(d, mt);
                        bilinear(&own, m.image.width, m.image.height, u, v)
                    };
                    let p = &mut pixels[j * w + i];
                    for c in 0..3 {
                        p[c] += l[c] * m.color[c];
                    }
                }
            }
        }
        let mut sky = ImageSky {
            width: w,
            height: h,
            pixels,
            turn,
            open_flat: [0.0; 3],
            suns: Vec::new(),
            row_cdf: Vec::new(),
            col_cdf: Vec::new(),
        };
        sky.split_suns();
        sky.open_flat = sky.flat_light();
        sky.tabulate_importance();
        Some(sky)
    }

    /// What the quality bounds are relative to (SPEC §12): E on open flat ground under
    /// the whole map, per channel, its split-out suns included.
    pub fn bound_unit(&self) -> [f64; 3] {
        let mut e = self.open_flat.map(f64::from);
        for sun in &self.suns {
            (0..3).for_each(|c| e[c] += (sun.color[c] * sun.toward.y) as f64);
        }
        e
    }

    /// W, H of the grid.
    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// The radiance along unit direction `d` toward the sky (0 below the horizon: the
    /// ground counts as blocked).
    pub fn radiance(&self, d: Vec3) -> [f32; 3] {
        if d.y <= 0.0 {
            return [0.0; 3];
        }
        let (u, v) = map_uv(d, self.turn);
        bilinear(&self.pixels, self.width, self.height, u, v)
    }

    /// Pixel (i, j from the bottom)'s centre direction and solid angle above the
    /// horizon.
    fn cell(&self, i: usize, j: usize) -> (Vec3, f64) {
        let (s0, s1) = row_band(j, self.height);
        let d = map_direction(
            (i as f64 + 0.5) / self.width as f64,
            (j as f64 + 0.5) / self.height as f64,
            self.turn,
        );
        (d, TAU / self.width as f64 * (s1 - s0))
    }

    /// (1/π) ∫ L cos θ dω over the upper hemisphere, each pixel constant over its cell
    /// (∫ cos θ dω over a cell is (2π/W)·(sin²θ₁ − sin²θ₀)/2).
    fn flat_light(&self) -> [f32; 3] {
        let mut e = [0.0f64; 3];
        for j in 0..self.height {
            let (s0, s1) = row_band(j, self.height);
            let k = TAU / self.width as f64 * (s1 * s1 - s0 * s0) / 2.0 / PI;
            if k <= 0.0 {
                continue;
            }
            for p in &self.pixels[j * self.width..(j + 1) * self.width] {
                (0..3).for_each(|c| e[c] += p[c] as f64 * k);
            }
        }
        e.map(|v| v as f32)
    }

    /// Splits the pixels brighter than [`SUN_RATIO`]× the mean luminance into suns.
    fn split_suns(&mut self) {
        let (w, h) = (self.width, self.height);
        let (mut sum, mut area) = (0.0f64, 0.0f64);
        for j in 0..h {
            for i in 0..w {
                let (_, dw) = self.cell(i, j);
                sum += luminance(self.pixels[j * w + i]) * dw;
                area += dw;
            }
        }
        if area <= 0.0 || sum <= 0.0 {
            return;
        }
        let cap = SUN_RATIO * sum / area;
        let mut bright: Vec<(f64, usize)> = (0..w * h)
            .filter(|&k| self.cell(k % w, k / w).1 > 0.0)
            .map(|k| (luminance(self.pixels[k]), k))
            .filter(|&(y, _)| y > cap)
            .collect();
        bright.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        // (seed direction, Σ excess luminance·dΩ·direction, Σ excess colour·dΩ).
        let mut groups: Vec<(Vec3, [f64; 3], [f64; 3])> = Vec::new();
        for (y, k) in bright {
            let (d, dw) = self.cell(k % w, k / w);
            let keep = (cap / y) as f32;
            let p = &mut self.pixels[k];
            let excess = p.map(|c| (c - c * keep) as f64 * dw);
            *p = p.map(|c| c * keep);
            let near = groups
                .iter()
                .position(|g| (g.0.dot(d) as f64).acos() <= SUN_RADIUS);
            let g = match near {
                Some(g) => g,
                None if groups.len() < MAX_SUNS => {
                    groups.push((d, [0.0; 3], [0.0; 3]));
                    groups.len() - 1
                }
                None => (0..groups.len())
                    .max_by(|&a, &b| groups[a].0.dot(d).total_cmp(&groups[b].0.dot(d)))
                    .unwrap_or(0),
            };
            let lum = luminance(excess.map(|v| v as f32)).max(1e-30);
            for c in 0..3 {
                groups[g].1[c] += lum * [d.x, d.y, d.z][c] as f64;
                groups[g].2[c] += excess[c];
            }
        }
        self.suns = groups
            .into_iter()
            .filter_map(|(_, dir, col)| {
                let toward = Vec3::new(dir[0] as f32, dir[1] as f32, dir[2] as f32).normalize();
                (toward.is_finite() && toward.y > 0.0).then(|| Sun {
                    toward,
                    color: col.map(|c| (c / PI) as f32),
                    of: 1,
                })
            })
            .collect();
    }

    /// Each pixel's share of the directions: [`IMPORTANCE`] × its [`Self::balance`] ×
    /// its solid angle (normalised), the rest by its solid angle.
    fn tabulate_importance(&mut self) {
        let (w, h) = (self.width, self.height);
        let mut total = 0.0f64;
        for j in 0..h {
            let (s0, s1) = row_band(j, h);
            let dw = TAU / w as f64 * (s1 - s0);
            for i in 0..w {
                total += self.balance(self.pixels[j * w + i]) * dw;
            }
        }
        let mut row_cdf = vec![0.0; h + 1];
        let mut col_cdf = vec![0.0; h * (w + 1)];
        for j in 0..h {
            let row = &mut col_cdf[j * (w + 1)..(j + 1) * (w + 1)];
            let (s0, s1) = row_band(j, h);
            let dw = TAU / w as f64 * (s1 - s0);
            for i in 0..w {
                let lit = match total > 0.0 {
                    true => self.balance(self.pixels[j * w + i]) * dw / total,
                    false => 0.0,
                };
                let even = dw / TAU;
                row[i + 1] = row[i] + IMPORTANCE * lit + (1.0 - IMPORTANCE) * even;
            }
            row_cdf[j + 1] = row_cdf[j] + row[w];
        }
        (self.row_cdf, self.col_cdf) = (row_cdf, col_cdf);
    }

    /// What a pixel's radiance counts for in importance: Σ over channels of L/E, E the
    /// channel's light on open flat ground, so that each channel's share of the sky is
    /// drawn alike (the bounds are relative to E per channel, SPEC §12).
    fn balance(&self, l: [f32; 3]) -> f64 {
        (0..3)
            .filter(|&c| self.open_flat[c] > 0.0)
            .map(|c| l[c] as f64 / self.open_flat[c] as f64)
            .sum()
    }

    /// The density per solid angle (over the upper hemisphere) with which
    /// [`Self::importance_direction`] draws `d`; 0 without importance.
    fn importance_pdf(&self, d: Vec3) -> f64 {
        let total = self.row_cdf[self.height];
        if total <= 0.0 || d.y <= 0.0 {
            return 0.0;
        }
        let (u, v) = map_uv(d, self.turn);
        let w = self.width;
        let i = ((u.rem_euclid(1.0) * w as f64) as usize).min(w - 1);
        let j = ((v * self.height as f64) as usize).min(self.height - 1);
        let row = &self.col_cdf[j * (w + 1)..];
        let (s0, s1) = row_band(j, self.height);
        let dw = TAU / w as f64 * (s1 - s0);
        if dw <= 0.0 {
            return 0.0;
        }
        (row[i + 1] - row[i]) / total / dw
    }

    /// The direction drawn by the pair (a, b) in [0, 1)²: a row by a, a pixel in it by
    /// b, and the point in the pixel by what is left of each (uniform in solid angle).
    fn importance_direction(&self, a: f64, b: f64) -> Vec3 {
        let (w, h) = (self.width, self.height);
        let pick = |cdf: &[f64], x: f64| -> (usize, f64) {
            let n = cdf.len() - 1;
            let target = x * cdf[n];
            // The first entry above the target: rows and pixels of no weight (equal
            // sums) are stepped past.
            let k = cdf.partition_point(|&c| c <= target).clamp(1, n) - 1;
            let span = cdf[k + 1] - cdf[k];
            let rest = if span > 0.0 {
                ((target - cdf[k]) / span).clamp(0.0, 1.0)
            } else {
                0.5
            };
            (k, rest)
        };
        let (j, ra) = pick(&self.row_cdf, a);
        let (i, rb) = pick(&self.col_cdf[j * (w + 1)..(j + 1) * (w + 1)], b);
        let (s0, s1) = row_band(j, h);
        let y = s0 + (s1 - s0) * ra;
        let v = 0.5 + y.clamp(-1.0, 1.0).asin() / PI;
        let u = (i as f64 + rb) / w as f64;
        map_direction(u, v, self.turn)
    }

    /// K directions toward the sky with each one's colour weight: Σ weight ·
    /// max(0, N·ω) · V(ω) estimates E_sky (without the suns split out). They are drawn
    /// from the density p = [`IMPORTANCE`] × (Σ L/E, normalised) + the rest × 1/2π, one Fibonacci lattice (i + ½)/K, {i·φ} through the pixels' cumulative sums
    /// (rows, then pixels in the row, then the point in the pixel, uniform in solid
    /// angle), so the set stays stratified; each weighs L(ω)/(π·K·p(ω)). Deterministic.
    pub fn directions(&self, k: u32) -> Vec<(Vec3, [f32; 3])> {
        if k == 0 {
            return Vec::new();
        }
        let golden = 0.618_033_988_749_894_9f64;
        (0..k)
            .map(|i| {
                let a = (i as f64 + 0.5) / k as f64;
                let b = (0.5 + i as f64 * golden).fract();
                let d = self.importance_direction(a, b);
                let p = k as f64 * self.importance_pdf(d);
                let l = self.radiance(d);
                let w = if p > 0.0 { 1.0 / (PI * p) } else { 0.0 };
                (d, l.map(|c| (c as f64 * w) as f32))
            })
            .collect()
    }

    /// The elevations a cpu table is cut into: two a map row above the horizon.
    pub fn elevation_steps(&self) -> usize {
        self.height.clamp(64, 512)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn map(w: usize, h: usize, f: impl Fn(Vec3) -> [f32; 3]) -> Arc<SkyImage> {
        // Rows from the top, each pixel the function at its centre direction.
        let mut px = Vec::with_capacity(w * h);
        for jt in 0..h {
            let j = h - 1 - jt;
            for i in 0..w {
                let d = map_direction(
                    (i as f64 + 0.5) / w as f64,
                    (j as f64 + 0.5) / h as f64,
                    (1.0, 0.0),
                );
                px.push(f(d));
            }
        }
        Arc::new(SkyImage::from_pixels(Path::new("t.exr"), w, h, px).unwrap())
    }

    fn light(image: Arc<SkyImage>, rotation: f64) -> MapLight {
        MapLight {
            image,
            rotation,
            color: [1.0; 3],
        }
    }

    #[test]
    fn the_same_maps_share_one_built_sky_and_others_get_their_own() {
        let a = map(16, 8, |d| [1.0 + d.x.max(0.0), 1.0, 1.0]);
        let b = map(16, 8, |d| [1.0 + d.x.max(0.0), 1.0, 1.0]);
        let first = shared(&[light(a.clone(), 0.0)], [0.0; 3]).unwrap();
        let again = shared(&[light(a.clone(), 0.0)], [0.0; 3]).unwrap();
        assert!(Arc::ptr_eq(&first, &again), "built twice");
        // Any change of what it is built from is another sky: the map (the same pixels
        // in another file), its rotation, its colour, the uniform colour.
        let others = [
            shared(&[light(b, 0.0)], [0.0; 3]),
            shared(&[light(a.clone(), 90.0)], [0.0; 3]),
            shared(
                &[MapLight {
                    color: [2.0, 1.0, 1.0],
                    ..light(a.clone(), 0.0)
                }],
                [0.0; 3],
            ),
            shared(&[light(a.clone(), 0.0)], [0.5; 3]),
        ];
        for (i, o) in others.iter().enumerate() {
            assert!(!Arc::ptr_eq(&first, o.as_ref().unwrap()), "case {i}");
        }
        let turned = others[1].as_ref().unwrap();
        let east = Vec3::new(1.0, 0.3, 0.0).normalize();
        assert_ne!(turned.radiance(east), first.radiance(east));
        let bright = others[2].as_ref().unwrap();
        assert!((bright.open_flat[0] - 2.0 * first.open_flat[0]).abs() < 1e-4);
        assert!(shared(&[], [1.0; 3]).is_none());
    }

    #[test]
    fn the_orientation_is_the_specs() {
        // +x at the centre, +z a quarter from the left, −x at the seam, the zenith at
        // the top.
        let (c0, s0) = (1.0, 0.0);
        let (u, v) = map_uv(Vec3::X, (c0, s0));
        assert!((u - 0.5).abs() < 1e-9 && (v - 0.5).abs() < 1e-9);
        let (u, _) = map_uv(Vec3::Z, (c0, s0));
        assert!((u - 0.25).abs() < 1e-9, "{u}");
        let (u, _) = map_uv(-Vec3::X, (c0, s0));
        assert!(u.abs() < 1e-9 || (u - 1.0).abs() < 1e-9, "{u}");
        let (_, v) = map_uv(Vec3::Y, (c0, s0));
        assert!((v - 1.0).abs() < 1e-9);
        // rotation = 90 brings what lay toward +x to +z.
        let r = 90f64.to_radians();
        let (u, v) = map_uv(Vec3::Z, (r.cos(), r.sin()));
        assert!((u - 0.5).abs() < 1e-6 && (v - 0.5).abs() < 1e-6, "{u} {v}");
        // map_direction inverts map_uv.
        for d in [Vec3::new(0.3, 0.5, -0.8), Vec3::new(-0.9, 0.1, 0.2)] {
            let d = d.normalize();
            let t = (0.3f64.cos(), 0.3f64.sin());
            let (u, v) = map_uv(d, t);
            assert!((map_direction(u, v, t) - d).length() < 1e-5);
        }
    }

    #[test]
    fn a_constant_map_lights_flat_ground_with_its_value() {
        let sky =
            ImageSky::new(&[light(map(64, 32, |_| [0.5, 1.0, 2.0]), 30.0)], [0.0; 3]).unwrap();
        for (e, want) in sky.open_flat.iter().zip([0.5, 1.0, 2.0]) {
            assert!((e - want).abs() < 1e-5, "{e} vs {want}");
        }
        assert!(sky.suns.is_empty());
        // Its directions light flat ground with that value (a constant map draws them
        // evenly in solid angle, stratified in height: Σ w·cos θ is exact).
        for k in [64, 512] {
            let e: f64 = sky
                .directions(k)
                .iter()
                .map(|(d, w)| w[1] as f64 * d.y.max(0.0) as f64)
                .sum();
            assert!((e - 1.0).abs() < 1e-4, "K = {k}: {e}");
        }
        // The uniform sky adds to it.
        let both = ImageSky::new(&[light(map(64, 32, |_| [0.5; 3]), 0.0)], [0.25; 3]).unwrap();
        assert!((both.open_flat[0] - 0.75).abs() < 1e-5);
        // The importance directions give E on flat ground and on a tilted plane.
        let g = ImageSky::new(
            &[light(
                map(128, 64, |d| [1.0 + 3.0 * d.x.max(0.0), 1.0, 0.2]),
                0.0,
            )],
            [0.0; 3],
        )
        .unwrap();
        let set = g.directions(512);
        let e = |n: Vec3| -> [f64; 3] {
            let mut e = [0.0; 3];
            for (d, w) in &set {
                let c = n.dot(*d).max(0.0) as f64;
                (0..3).for_each(|k| e[k] += w[k] as f64 * c);
            }
            e
        };
        let flat = e(Vec3::Y);
        for (c, got) in flat.iter().enumerate() {
            let want = g.open_flat[c] as f64;
            assert!((got - want).abs() < 0.01 * want, "{c}: {got} vs {want}");
        }
        // A plane tilted 60° toward +x against the pixels summed directly.
        let n = Vec3::new(60f32.to_radians().sin(), 60f32.to_radians().cos(), 0.0);
        let mut truth = 0.0f64;
        let (w, h) = (2048, 1024);
        for j in h / 2..h {
            for i in 0..w {
                let (u, v) = ((i as f64 + 0.5) / w as f64, (j as f64 + 0.5) / h as f64);
                let d = map_direction(u, v, (1.0, 0.0));
                let dw = TAU / w as f64 * (PI / h as f64) * ((v - 0.5) * PI).cos();
                truth += g.radiance(d)[0] as f64 * n.dot(d).max(0.0) as f64 * dw / PI;
            }
        }
        let got = e(n)[0];
        assert!((got - truth).abs() < 0.01 * truth, "{got} vs {truth}");
        // Negative control: a uniform sky of the same E on flat ground misses it.
        let uniform = g.open_flat[0] as f64 * (1.0 + 0.5) / 2.0;
        assert!(
            (uniform - truth).abs() > 0.05 * truth,
            "{uniform} vs {truth}"
        );
    }

    #[test]
    fn a_sun_in_the_map_is_split_out_with_its_energy() {
        // A 1.0 sky with a 2×2-pixel sun 10⁴× brighter toward elevation ≈ 40°, +z.
        let (w, h) = (256, 128);
        let sun_dir = Vec3::new(0.0, 40f32.to_radians().sin(), 40f32.to_radians().cos());
        let (su, sv) = map_uv(sun_dir, (1.0, 0.0));
        let (si, sj) = ((su * w as f64) as i64, (sv * h as f64) as i64);
        let img = map(w, h, |d| {
            let (u, v) = map_uv(d, (1.0, 0.0));
            let (i, j) = ((u * w as f64) as i64, (v * h as f64) as i64);
            if (i - si).abs() <= 0 && (j - sj).abs() <= 0 {
                [1e4, 9e3, 8e3]
            } else {
                [1.0; 3]
            }
        });
        let whole = ImageSky::new(&[light(img, 0.0)], [0.0; 3]).unwrap();
        assert_eq!(whole.suns.len(), 1, "{:?}", whole.suns);
        let sun = whole.suns[0];
        assert!(sun.toward.angle_between(sun_dir) < 0.02, "{:?}", sun.toward);
        // Its light on a plane facing it plus the map's on flat ground: what the
        // whole map gave flat ground, by the cells' sums.
        let (u, v) = map_uv(sun_dir, (1.0, 0.0));
        let (i, j) = ((u * w as f64) as usize, (v * h as f64) as usize);
        let dw = whole.cell(i, j).1;
        let want = (1e4 - SUN_RATIO) * dw / PI;
        assert!(
            (sun.color[0] as f64 - want).abs() < 0.05 * want,
            "{} vs {want}",
            sun.color[0]
        );
        assert!(whole.open_flat[0] < 1.0 + 1.5 * SUN_RATIO as f32 * dw as f32);
    }
}
