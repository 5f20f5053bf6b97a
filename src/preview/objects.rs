//! The meshes as the preview and the export show them when they have object lightmaps
//! (docs/objects.md): each atlas texel's lit colour, the mesh's albedo × the texel's E,
//! and for a ray's hit on a mesh triangle the lit colour at that point.

use super::sample_lightmap;
use crate::geometry::objects::{AtlasTriangle, ObjectAtlas};
use crate::lightmap::Lightmap;
use crate::scene::Scene;
use glam::{Vec2, Vec3};

/// The lit object atlas and the triangles that map into it.
#[derive(Debug, Clone)]
pub struct LitObjects {
    /// Every mapped triangle: world corners and atlas UVs in texels.
    pub triangles: Vec<AtlasTriangle>,
    /// Albedo × E per atlas texel, linear.
    pub lit: Lightmap,
    /// For each of [`Scene::mesh_triangles`], the index of its atlas triangle.
    by_source: Vec<Option<u32>>,
    /// For each of [`Scene::meshes`], whether it has texels.
    with_texels: Vec<bool>,
}

impl LitObjects {
    /// `scene`'s meshes lit by the object atlas `atlas` holding `lightmap` (E).
    pub fn new(scene: &Scene, atlas: &ObjectAtlas, lightmap: &Lightmap) -> LitObjects {
        let sources: usize = scene.meshes.iter().map(|m| m.mesh.triangles.len()).sum();
        let mut by_source = vec![None; sources];
        for (k, t) in atlas.triangles.iter().enumerate() {
            by_source[t.source] = Some(k as u32);
        }
        let mut with_texels = vec![false; scene.meshes.len()];
        for inst in &atlas.instances {
            with_texels[inst.mesh] = true;
        }
        LitObjects {
            triangles: atlas.triangles.clone(),
            lit: lit_atlas(scene, atlas, lightmap),
            by_source,
            with_texels,
        }
    }

    /// Whether `scene.meshes[mesh]` is drawn from the atlas (else as clay).
    pub fn has_texels(&self, mesh: usize) -> bool {
        self.with_texels.get(mesh).copied().unwrap_or(false)
    }

    /// The lit colour at world point `q` on mesh triangle `source` (a
    /// [`Scene::mesh_triangles`] index), bilinear in the atlas; None when that triangle
    /// has no texels.
    pub fn color_at(&self, source: usize, q: Vec3) -> Option<[f32; 3]> {
        let t = &self.triangles[self.by_source.get(source).copied().flatten()? as usize];
        let uv = atlas_point(t, q);
        let size = Vec2::new(self.lit.width as f32, self.lit.height as f32);
        Some(sample_lightmap(&self.lit, uv.x / size.x, uv.y / size.y))
    }
}

/// The atlas coordinates (texels) of world point `q` on `t`, by its barycentric
/// coordinates in the world triangle.
fn atlas_point(t: &AtlasTriangle, q: Vec3) -> Vec2 {
    let [a, b, c] = t.world;
    let (e1, e2, d) = (b - a, c - a, q - a);
    let (d11, d12, d22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
    let (d1, d2) = (d.dot(e1), d.dot(e2));
    let den = d11 * d22 - d12 * d12;
    if den <= 0.0 {
        return (t.uv[0] + t.uv[1] + t.uv[2]) / 3.0;
    }
    let l1 = (d22 * d1 - d12 * d2) / den;
    let l2 = (d11 * d2 - d12 * d1) / den;
    t.uv[0] * (1.0 - l1 - l2) + t.uv[1] * l1 + t.uv[2] * l2
}

/// Albedo × E for every texel of `atlas` whose E `lightmap` holds: each instance's
/// rectangle (its charts, their padding and the dilated texels) takes its `[mesh]`'s
/// albedo, so bilinear sampling at a chart's edge mixes only that mesh's texels.
pub fn lit_atlas(scene: &Scene, atlas: &ObjectAtlas, lightmap: &Lightmap) -> Lightmap {
    let w = lightmap.width as usize;
    let mut data = vec![[0.0f32; 3]; lightmap.data.len()];
    for inst in &atlas.instances {
        let albedo = scene.meshes[inst.mesh].reflectance();
        let [u0, v0, rw, rh] = inst.rect.map(|x| x as usize);
        for v in v0..(v0 + rh).min(lightmap.height as usize) {
            for u in u0..(u0 + rw).min(w) {
                let e = lightmap.data[v * w + u];
                data[v * w + u] = [0, 1, 2].map(|k| albedo[k] * e[k]);
            }
        }
    }
    Lightmap {
        data,
        ..lightmap.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_point_maps_to_its_barycentric_atlas_coordinates() {
        let t = AtlasTriangle {
            world: [
                Vec3::ZERO,
                Vec3::new(2.0, 0.0, 0.0),
                Vec3::new(0.0, 0.0, 4.0),
            ],
            uv: [
                Vec2::new(10.0, 10.0),
                Vec2::new(14.0, 10.0),
                Vec2::new(10.0, 12.0),
            ],
            normal: Vec3::Y,
            density: 1.0,
            source: 0,
        };
        // A quarter along the first edge, half along the second.
        let uv = atlas_point(&t, Vec3::new(0.5, 0.0, 2.0));
        assert!((uv - Vec2::new(11.0, 11.0)).length() < 1e-5, "{uv}");
        assert_eq!(atlas_point(&t, t.world[2]), t.uv[2]);
    }
}
