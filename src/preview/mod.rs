//! `lumel preview`: a picture of the lit terrain — material × lightmap, meshes
//! flat-shaded — from a perspective camera, rendered headless by Vulkan
//! ([`crate::gpu::preview`]) or by the cpu ray caster here; both follow the same rules,
//! so the pictures agree within a small tolerance.
//!
//! Rules: colour = material (sRGB texture, bilinear, repeated `materialscale` times
//! across the terrain) × lightmap (linear, bilinear, clamped at the edges); without a
//! material a neutral grey of 0.5. A mesh with object texels ([`objects`]) shows its
//! lit colour, its albedo × its atlas texels (bilinear); a mesh without (objects off,
//! or `lightmap = no`) is clay, flat-shaded with albedo 0.5 under the ambient lights
//! and the first sun, unshadowed. Four samples a
//! pixel (the standard 4× MSAA positions), averaged in linear light, then encoded as
//! sRGB; the background is a flat sky colour.

pub mod camera;
pub mod objects;

pub use crate::colour::{decode_srgb, encode_srgb};
use crate::cpu::bvh::Bvh;
use crate::geometry::terrain::Terrain;
use crate::lightmap::Lightmap;
use crate::preview::camera::Camera;
use crate::scene::lighting::LightSet;
use crate::scene::Scene;
use glam::Vec3;
use rayon::prelude::*;

/// The background, linear RGB.
pub const SKY: [f32; 3] = [0.45, 0.55, 0.70];
/// The meshes' albedo.
pub const MESH_ALBEDO: f32 = 0.5;
/// Vulkan's standard sample positions for 4× MSAA, in a pixel.
pub const SAMPLES: [[f32; 2]; 4] = [
    [0.375, 0.125],
    [0.875, 0.375],
    [0.125, 0.625],
    [0.625, 0.875],
];

/// An RGBA8 sRGB texture in memory (the material).
#[derive(Debug, Clone)]
pub struct Texture {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// sRGB-encoded RGBA, row-major.
    pub rgba: Vec<u8>,
}

impl Texture {
    /// Decodes an image file into sRGB RGBA8.
    pub fn load(path: &std::path::Path) -> crate::Result<Texture> {
        let img = image::open(path)
            .map_err(|e| crate::Error::input(path, 0, format!("cannot read the material: {e}")))?
            .to_rgba8();
        Ok(Texture {
            width: img.width(),
            height: img.height(),
            rgba: img.into_raw(),
        })
    }

    /// The terrain's colour as its light reflects it (docs/bounces.md): `[terrain]
    /// albedo` when given, else the material texture, else the grey of
    /// [`crate::scene::DEFAULT_TERRAIN_ALBEDO`] — so that what a preview or an export
    /// shows is the albedo the bounces use (it was 0.5 grey without a material against
    /// 0.3 in the bounce, issue 43).
    pub fn terrain(scene: &Scene) -> crate::Result<Texture> {
        let spec = &scene.terrain;
        Ok(match (spec.albedo, &spec.material) {
            (Some(a), _) => Texture::colour(a),
            (None, Some(p)) => Texture::load(p)?,
            (None, None) => Texture::grey(crate::scene::DEFAULT_TERRAIN_ALBEDO),
        })
    }

    /// A 1×1 texture of one linear colour.
    pub fn colour(c: [f32; 3]) -> Texture {
        let [r, g, b] = c.map(encode_srgb);
        Texture {
            width: 1,
            height: 1,
            rgba: vec![r, g, b, 255],
        }
    }

    /// A 1×1 texture of one linear grey value.
    pub fn grey(v: f32) -> Texture {
        let g = encode_srgb(v);
        Texture {
            width: 1,
            height: 1,
            rgba: vec![g, g, g, 255],
        }
    }

    /// Bilinear, repeating, in linear light, at texture coordinates (s, t) (1 = one
    /// repetition), as a GPU samples an sRGB texture with a LINEAR, REPEAT sampler.
    pub fn sample(&self, s: f32, t: f32) -> [f32; 3] {
        let (w, h) = (self.width as i64, self.height as i64);
        let x = s * w as f32 - 0.5;
        let y = t * h as f32 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let texel = |i: i64, j: i64| -> [f32; 3] {
            let (i, j) = (i.rem_euclid(w) as usize, j.rem_euclid(h) as usize);
            let k = (j * self.width as usize + i) * 4;
            [0, 1, 2].map(|c| decode_srgb(self.rgba[k + c]))
        };
        let (i0, j0) = (x0 as i64, y0 as i64);
        bilerp(
            texel(i0, j0),
            texel(i0 + 1, j0),
            texel(i0, j0 + 1),
            texel(i0 + 1, j0 + 1),
            fx,
            fy,
        )
    }
}

fn bilerp(a: [f32; 3], b: [f32; 3], c: [f32; 3], d: [f32; 3], fx: f32, fy: f32) -> [f32; 3] {
    [0, 1, 2].map(|k| {
        let top = a[k] + (b[k] - a[k]) * fx;
        let bottom = c[k] + (d[k] - c[k]) * fx;
        top + (bottom - top) * fy
    })
}

/// The lightmap bilinear at (u, v) ∈ [0, 1]² over the terrain, clamped at the edges,
/// lumel centres at (k + ½)/W.
pub fn sample_lightmap(lm: &Lightmap, u: f32, v: f32) -> [f32; 3] {
    let (w, h) = (lm.width as i64, lm.height as i64);
    let x = u * w as f32 - 0.5;
    let y = v * h as f32 - 0.5;
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0, y - y0);
    let at = |i: i64, j: i64| lm.data[(j.clamp(0, h - 1) * w + i.clamp(0, w - 1)) as usize];
    let (i0, j0) = (x0 as i64, y0 as i64);
    bilerp(
        at(i0, j0),
        at(i0 + 1, j0),
        at(i0, j0 + 1),
        at(i0 + 1, j0 + 1),
        fx,
        fy,
    )
}

/// What a preview draws, prepared once for either renderer.
#[derive(Debug, Clone)]
pub struct PreviewScene {
    /// The terrain surface.
    pub terrain: Terrain,
    /// The baked (or given) lightmap.
    pub lightmap: Lightmap,
    /// The material, or the neutral grey.
    pub material: Texture,
    /// Repetitions of the material across the terrain.
    pub material_scale: f32,
    /// Sum of the ambient lights' colours, linear.
    pub ambient: [f32; 3],
    /// The first sun: direction toward it and colour, if there is one above the horizon.
    pub sun: Option<(Vec3, [f32; 3])>,
    /// The meshes' object lightmaps, when the bake made them (or `--objects` names them).
    pub objects: Option<objects::LitObjects>,
}

impl PreviewScene {
    /// Gathers what the preview needs from `scene` (whose surface is `terrain`), with
    /// `lightmap` and the meshes' lit atlas `objects`.
    pub fn new(
        scene: &Scene,
        terrain: Terrain,
        lightmap: Lightmap,
        objects: Option<objects::LitObjects>,
    ) -> crate::Result<PreviewScene> {
        let material = Texture::terrain(scene)?;
        let lights = LightSet::new(&scene.lights);
        let (ambient, sun) = (
            match &lights.image {
                Some(sky) => sky.open_flat,
                None => lights.ambient.unwrap_or([0.0; 3]),
            },
            lights.suns.first().map(|s| (s.toward, s.color)),
        );
        Ok(PreviewScene {
            terrain,
            lightmap,
            material,
            material_scale: scene.terrain.material_scale,
            ambient,
            sun,
            objects,
        })
    }

    /// The terrain's colour at (x, z), linear.
    pub fn terrain_color(&self, x: f32, z: f32) -> [f32; 3] {
        let (u, v) = (x / self.terrain.sx, z / self.terrain.sz);
        let m = self
            .material
            .sample(u * self.material_scale, v * self.material_scale);
        let l = sample_lightmap(&self.lightmap, u, v);
        [0, 1, 2].map(|c| m[c] * l[c])
    }

    /// A mesh face's colour with unit normal `n` (facing the camera), linear.
    pub fn mesh_color(&self, n: Vec3) -> [f32; 3] {
        let (s, c) = self.sun.unwrap_or((Vec3::Y, [0.0; 3]));
        let lambert = n.dot(s).max(0.0);
        [0, 1, 2].map(|k| MESH_ALBEDO * (self.ambient[k] + c[k] * lambert))
    }
}

/// The cpu preview: for each of the 4 samples of each pixel, the nearest of the terrain
/// (exact triangles, cell walk) and the meshes (BVH over `mesh_triangles`, the scene's
/// [`Scene::mesh_triangles`]; closest hit), shaded by the rules above. Returns sRGB RGB8
/// rows.
pub fn render_cpu(p: &PreviewScene, mesh_triangles: &[[Vec3; 3]], cam: &Camera) -> Vec<u8> {
    let bvh = Bvh::build(mesh_triangles);
    let (w, h) = (cam.width as usize, cam.height as usize);
    let mut out = vec![0u8; w * h * 3];
    out.par_chunks_mut(w * 3).enumerate().for_each(|(y, row)| {
        for x in 0..w {
            let mut acc = [0.0f32; 3];
            for [sx, sy] in SAMPLES {
                let d = cam.ray(x as f32 + sx, y as f32 + sy);
                let terrain = p.terrain.first_hit(cam.eye, d);
                let mesh = bvh.closest(cam.eye, d);
                let c = match (terrain, mesh) {
                    (Some(tt), Some((tm, _))) if tm < tt => {
                        mesh_shade(p, mesh_triangles, mesh, cam.eye, d)
                    }
                    (Some(tt), _) => {
                        let q = cam.eye + d * tt;
                        p.terrain_color(q.x, q.z)
                    }
                    (None, Some(_)) => mesh_shade(p, mesh_triangles, mesh, cam.eye, d),
                    (None, None) => SKY,
                };
                (0..3).for_each(|k| acc[k] += c[k] / 4.0);
            }
            for k in 0..3 {
                row[x * 3 + k] = encode_srgb(acc[k]);
            }
        }
    });
    out
}

fn mesh_shade(
    p: &PreviewScene,
    tris: &[[Vec3; 3]],
    hit: Option<(f32, usize)>,
    eye: Vec3,
    d: Vec3,
) -> [f32; 3] {
    let Some((t, id)) = hit else { return SKY };
    if let Some(lit) = p.objects.as_ref().and_then(|o| o.color_at(id, eye + d * t)) {
        return lit;
    }
    let [a, b, c] = tris[id];
    let mut n = (b - a).cross(c - a).normalize_or_zero();
    if n.dot(d) > 0.0 {
        n = -n;
    }
    p.mesh_color(n)
}
