//! `lumel export`: the baked scene as one binary glTF 2.0 (docs/objects.md, "Export").
//!
//! glTF is right-handed with y up; lumel's frame is left-handed (docs/lumels.md), so
//! (x, y, z) is written as (x, y, −z) and every triangle's winding turned to keep its
//! front counter-clockwise. The terrain and the meshes with object texels carry
//! `TEXCOORD_1`, their lightmap UVs; their base colour is the lit colour (albedo ×
//! lightmap, sRGB) under `KHR_materials_unlit`, so a viewer shows the bake as baked; the
//! raw linear lightmaps ride along as 16-bit PNGs named in the root's `extras.lumel`.

use crate::geometry::objects::ObjectAtlas;
use crate::geometry::terrain::Terrain;
use crate::geometry::terrain_mesh::terrain_indices;
use crate::lightmap::Lightmap;
use crate::preview::{encode_srgb, sample_lightmap, Texture, MESH_ALBEDO};
use crate::scene::Scene;
use glam::{Vec2, Vec3};
use rayon::prelude::*;
use serde_json::{json, Value};

/// The lit terrain texture's longer side at most (the material's detail under the
/// lightmap's light): 4 texels a lumel up to this.
const LIT_MAX: u32 = 2048;

/// What an export writes: the scene, its lightmap, and the object atlas with its
/// texels when the bake had objects.
pub struct ExportInput<'a> {
    /// The scene (terrain, meshes, material).
    pub scene: &'a Scene,
    /// The terrain's lightmap.
    pub lightmap: &'a Lightmap,
    /// The object atlas and its lightmap.
    pub objects: Option<(&'a ObjectAtlas, &'a Lightmap)>,
}

/// The counts a test or a message reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ExportSummary {
    /// Triangles written, all primitives together.
    pub triangles: usize,
    /// Images embedded.
    pub images: usize,
}

/// The `.glb` bytes of `input`.
pub fn glb(input: &ExportInput) -> crate::Result<(Vec<u8>, ExportSummary)> {
    let mut b = Builder::default();
    let terrain = Terrain::from_spec(&input.scene.terrain);
    let mut nodes = vec![terrain_node(&mut b, input, &terrain)?];
    if let Some((atlas, lm)) = input.objects {
        if !atlas.triangles.is_empty() {
            nodes.push(objects_node(&mut b, input.scene, atlas, lm)?);
        }
    }
    if let Some(n) = occluders_node(&mut b, input) {
        nodes.push(n);
    }
    let mut extras = json!({
        "lightmap": { "image": b.png16(input.lightmap)?, "size": [input.lightmap.width, input.lightmap.height] },
        "encoding": "linear light, 16-bit PNG, clamped to [0, 1]",
    });
    if let Some((atlas, lm)) = input.objects {
        if atlas.texel_count() > 0 {
            extras["objects"] =
                json!({ "image": b.png16(lm)?, "atlas": atlas.size, "texel": atlas.texel });
        }
    }
    let summary = ExportSummary {
        triangles: b.triangles,
        images: b.images.len(),
    };
    Ok((b.finish(nodes, extras), summary))
}

/// The terrain grid as one primitive: positions, TEXCOORD_0 and TEXCOORD_1 (both the
/// lightmap's UV, x/SX and z/SZ), the lit material texture.
fn terrain_node(b: &mut Builder, input: &ExportInput, t: &Terrain) -> crate::Result<usize> {
    let (nx, nz) = (t.nx, t.nz);
    let mut positions = Vec::with_capacity(nx * nz);
    let mut uvs = Vec::with_capacity(nx * nz);
    for j in 0..nz {
        for i in 0..nx {
            let p = t.vertex(i, j);
            positions.push(Vec3::new(p.x, p.y, -p.z));
            uvs.push(Vec2::new(p.x / t.sx, p.z / t.sz));
        }
    }
    // lumel's winding has (b − a) × (c − a) pointing down on the upward terrain; the
    // mirror in z turns it up: counter-clockwise from above, glTF's front.
    let indices = terrain_indices(t);
    let lit = lit_terrain(input)?;
    let texture = b.texture(&lit)?;
    let material = b.material("terrain", texture, 0);
    let uv = b.vec2(&uvs);
    let mesh = b.mesh(
        "terrain",
        &positions,
        &indices,
        [("TEXCOORD_0", uv), ("TEXCOORD_1", uv)],
        material,
    );
    Ok(b.node("terrain", mesh))
}

/// The material × lightmap over the terrain, sRGB, at up to 4 texels a lumel.
fn lit_terrain(input: &ExportInput) -> crate::Result<image::RgbImage> {
    let spec = &input.scene.terrain;
    let material = Texture::terrain(input.scene)?;
    let lm = input.lightmap;
    let scale = (LIT_MAX as f32 / lm.width.max(lm.height) as f32).clamp(1.0, 4.0);
    let (w, h) = (
        (lm.width as f32 * scale) as u32,
        (lm.height as f32 * scale) as u32,
    );
    let mut pixels = vec![0u8; (w * h * 3) as usize];
    pixels
        .par_chunks_mut((w * 3) as usize)
        .enumerate()
        .for_each(|(y, row)| {
            for x in 0..w as usize {
                let (s, t) = ((x as f32 + 0.5) / w as f32, (y as f32 + 0.5) / h as f32);
                let albedo = material.sample(s * spec.material_scale, t * spec.material_scale);
                let light = sample_lightmap(lm, s, t);
                for c in 0..3 {
                    row[x * 3 + c] = encode_srgb(albedo[c] * light[c]);
                }
            }
        });
    Ok(image::RgbImage::from_raw(w, h, pixels).expect("w × h × 3 bytes"))
}

/// Every mesh with object texels as one primitive in world space, TEXCOORD_1 its atlas
/// UVs, the lit atlas (each mesh's albedo × its texels) as its base colour.
fn objects_node(
    b: &mut Builder,
    scene: &Scene,
    atlas: &ObjectAtlas,
    lm: &Lightmap,
) -> crate::Result<usize> {
    let size = Vec2::new(atlas.size[0] as f32, atlas.size[1] as f32);
    let mut positions = Vec::with_capacity(atlas.triangles.len() * 3);
    let mut uvs = Vec::with_capacity(atlas.triangles.len() * 3);
    for t in &atlas.triangles {
        // The mirror turns the winding: a, c, b keeps the front counter-clockwise.
        for k in [0, 2, 1] {
            let p = t.world[k];
            positions.push(Vec3::new(p.x, p.y, -p.z));
            uvs.push(t.uv[k] / size);
        }
    }
    let indices: Vec<u32> = (0..positions.len() as u32).collect();
    let lit: Vec<u8> = crate::preview::objects::lit_atlas(scene, atlas, lm)
        .data
        .iter()
        .flat_map(|e| e.map(encode_srgb))
        .collect();
    let lit = image::RgbImage::from_raw(lm.width, lm.height, lit).expect("w × h × 3 bytes");
    let texture = b.texture(&lit)?;
    // glTF wants texture-coordinate sets numbered from 0: the atlas UVs are both.
    let material = b.material("objects", texture, 0);
    let uv = b.vec2(&uvs);
    let mesh = b.mesh(
        "objects",
        &positions,
        &indices,
        [("TEXCOORD_0", uv), ("TEXCOORD_1", uv)],
        material,
    );
    Ok(b.node("objects", mesh))
}

/// The meshes without texels (objects off, or `lightmap = no`), grey, as one primitive.
fn occluders_node(b: &mut Builder, input: &ExportInput) -> Option<usize> {
    let in_atlas = |i: usize| {
        input
            .objects
            .is_some_and(|(a, _)| a.instances.iter().any(|inst| inst.mesh == i))
    };
    let mut positions = Vec::new();
    for (i, m) in input.scene.meshes.iter().enumerate() {
        if in_atlas(i) {
            continue;
        }
        let mirrored = m.transform.matrix3.determinant() < 0.0;
        for t in &m.mesh.triangles {
            let order = if mirrored { [0, 1, 2] } else { [0, 2, 1] };
            for k in order {
                let p = m
                    .transform
                    .transform_point3(m.mesh.positions[t[k] as usize]);
                positions.push(Vec3::new(p.x, p.y, -p.z));
            }
        }
    }
    if positions.is_empty() {
        return None;
    }
    let indices: Vec<u32> = (0..positions.len() as u32).collect();
    let material = b.plain_material("meshes", MESH_ALBEDO);
    let mesh = b.mesh("meshes", &positions, &indices, [], material);
    Some(b.node("meshes", mesh))
}

/// The glTF document and its binary chunk as they are built.
#[derive(Default)]
struct Builder {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
    images: Vec<Value>,
    textures: Vec<Value>,
    materials: Vec<Value>,
    meshes: Vec<Value>,
    nodes: Vec<Value>,
    triangles: usize,
}

impl Builder {
    /// A buffer view of `bytes` (4-byte aligned in the binary chunk).
    fn view(&mut self, bytes: &[u8], target: Option<u32>) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let mut v = json!({ "buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len() });
        if let Some(t) = target {
            v["target"] = json!(t);
        }
        self.bin.extend_from_slice(bytes);
        self.views.push(v);
        self.views.len() - 1
    }

    fn accessor(&mut self, a: Value) -> usize {
        self.accessors.push(a);
        self.accessors.len() - 1
    }

    fn vec2(&mut self, v: &[Vec2]) -> usize {
        let view = self.view(bytemuck::cast_slice(v), Some(34962));
        self.accessor(
            json!({ "bufferView": view, "componentType": 5126, "count": v.len(), "type": "VEC2" }),
        )
    }

    /// A mesh of one primitive: positions (with the bounds glTF asks for), u32
    /// indices, the given extra attributes.
    fn mesh<const N: usize>(
        &mut self,
        name: &str,
        positions: &[Vec3],
        indices: &[u32],
        attributes: [(&str, usize); N],
        material: usize,
    ) -> usize {
        let (lo, hi) = positions.iter().fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(*p), hi.max(*p)),
        );
        let pos_view = self.view(bytemuck::cast_slice(positions), Some(34962));
        let pos = self.accessor(json!({
            "bufferView": pos_view, "componentType": 5126, "count": positions.len(), "type": "VEC3",
            "min": lo.to_array(), "max": hi.to_array()
        }));
        let idx_view = self.view(bytemuck::cast_slice(indices), Some(34963));
        let idx = self.accessor(json!({ "bufferView": idx_view, "componentType": 5125, "count": indices.len(), "type": "SCALAR" }));
        let mut attrs = json!({ "POSITION": pos });
        for (k, a) in attributes {
            attrs[k] = json!(a);
        }
        self.triangles += indices.len() / 3;
        self.meshes.push(json!({
            "name": name,
            "primitives": [{ "attributes": attrs, "indices": idx, "material": material }]
        }));
        self.meshes.len() - 1
    }

    fn node(&mut self, name: &str, mesh: usize) -> usize {
        self.nodes.push(json!({ "name": name, "mesh": mesh }));
        self.nodes.len() - 1
    }

    fn png(&mut self, bytes: Vec<u8>) -> usize {
        let view = self.view(&bytes, None);
        self.images
            .push(json!({ "bufferView": view, "mimeType": "image/png" }));
        self.images.len() - 1
    }

    /// An sRGB PNG texture (sampler 0: linear, clamped).
    fn texture(&mut self, img: &image::RgbImage) -> crate::Result<usize> {
        let image = self.png(encode(image::DynamicImage::ImageRgb8(img.clone()))?);
        self.textures.push(json!({ "source": image, "sampler": 0 }));
        Ok(self.textures.len() - 1)
    }

    /// A lightmap's linear values as a 16-bit RGB PNG image (for `extras`).
    fn png16(&mut self, lm: &Lightmap) -> crate::Result<usize> {
        let raw: Vec<u16> = lm
            .data
            .iter()
            .flat_map(|e| e.map(|c| (c.clamp(0.0, 1.0) * 65535.0).round() as u16))
            .collect();
        let img = image::ImageBuffer::<image::Rgb<u16>, _>::from_raw(lm.width, lm.height, raw)
            .expect("w × h × 3 values");
        Ok(self.png(encode(image::DynamicImage::ImageRgb16(img))?))
    }

    /// An unlit material showing `texture` through texture coordinate set `uv`.
    fn material(&mut self, name: &str, texture: usize, uv: u32) -> usize {
        self.materials.push(json!({
            "name": name,
            "pbrMetallicRoughness": {
                "baseColorTexture": { "index": texture, "texCoord": uv },
                "metallicFactor": 0.0,
                "roughnessFactor": 1.0
            },
            "extensions": { "KHR_materials_unlit": {} }
        }));
        self.materials.len() - 1
    }

    fn plain_material(&mut self, name: &str, grey: f32) -> usize {
        self.materials.push(json!({
            "name": name,
            "pbrMetallicRoughness": {
                "baseColorFactor": [grey, grey, grey, 1.0],
                "metallicFactor": 0.0,
                "roughnessFactor": 1.0
            }
        }));
        self.materials.len() - 1
    }

    /// The GLB: header, JSON chunk, BIN chunk, each padded to 4 bytes.
    fn finish(self, nodes: Vec<usize>, extras: Value) -> Vec<u8> {
        let doc = json!({
            "asset": { "version": "2.0", "generator": concat!("lumel ", env!("CARGO_PKG_VERSION")) },
            "extensionsUsed": ["KHR_materials_unlit"],
            "scene": 0,
            "scenes": [{ "nodes": nodes }],
            "nodes": self.nodes,
            "meshes": self.meshes,
            "materials": self.materials,
            "textures": self.textures,
            "samplers": [{ "magFilter": 9729, "minFilter": 9729, "wrapS": 33071, "wrapT": 33071 }],
            "images": self.images,
            "accessors": self.accessors,
            "bufferViews": self.views,
            "buffers": [{ "byteLength": self.bin.len() }],
            "extras": { "lumel": extras }
        });
        crate::geometry::mesh::write::glb(&doc, self.bin)
    }
}

/// PNG bytes of an image in memory.
fn encode(img: image::DynamicImage) -> crate::Result<Vec<u8>> {
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png)
        .map_err(|e| crate::Error::Internal(format!("encoding a PNG for the export: {e}")))?;
    Ok(out.into_inner())
}
