//! glTF 2.0 (`.gltf` with its buffers, or `.glb`) through the `gltf` crate: every mesh
//! primitive of the default scene (or the first scene), moved by its node transforms.

use super::gltf_texture::TextureMeans;
use super::MeshData;
use crate::scene::paths::Confinement;
use glam::{Affine3A, Mat4, Vec2, Vec3};
use gltf::mesh::Mode;
use std::path::Path;

/// Deeper node nesting than this is refused rather than recursed into.
const MAX_DEPTH: usize = 256;

/// Reads the triangles of a glTF file's default scene.
pub fn load(path: &Path, confinement: &Confinement) -> Result<MeshData, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read: {e}"))?;
    precheck(&bytes)?;
    let gltf =
        gltf::Gltf::from_slice(&bytes).map_err(|e| format!("not a readable glTF file: {e}"))?;
    let base = path.parent().unwrap_or(Path::new("."));
    let doc = gltf.document;
    for b in doc.buffers() {
        if let gltf::buffer::Source::Uri(uri) = b.source() {
            if !uri.starts_with("data:") {
                let named = uri_file_name(uri);
                confinement
                    .input(
                        &format!("buffer {} of {}", b.index(), path.display()),
                        &named,
                        &base.join(&named),
                    )
                    .map_err(|m| format!("buffer {}: {m}; expected its binary data", b.index()))?;
            }
        }
    }
    let buffers = gltf::import_buffers(&doc, Some(base), gltf.blob)
        .map_err(|e| format!("cannot load its buffers: {e}"))?;
    let data: Vec<&[u8]> = buffers.iter().map(|b| &b.0[..]).collect();
    let scene = doc
        .default_scene()
        .or_else(|| doc.scenes().next())
        .ok_or("the file has no scene; expected at least one")?;
    let mut out = MeshData::collecting("TEXCOORD_1");
    let mut found = Found {
        colours: Vec::new(),
        textures: TextureMeans::new(base, confinement, &data),
    };
    for node in scene.nodes() {
        visit(&node, Affine3A::IDENTITY, 0, &data, &mut out, &mut found)?;
    }
    let colours = found.colours;
    out.albedo = out.mean_colour(&colours);
    Ok(out)
}

/// The file a buffer's or image's URI names, as the `gltf` crate reads it: a `file:`
/// scheme stripped (`file:///etc/passwd` is the path after it), `%XX` escapes decoded.
pub(super) fn uri_file_name(uri: &str) -> String {
    percent_decoded(
        uri.strip_prefix("file://")
            .or_else(|| uri.strip_prefix("file:"))
            .unwrap_or(uri),
    )
}

/// A URI's `%XX` escapes decoded, as the `gltf` crate reads a buffer's file name.
fn percent_decoded(uri: &str) -> String {
    let b = uri.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let hex = |c: u8| (c as char).to_digit(16);
        match (
            b[i],
            b.get(i + 1).and_then(|&c| hex(c)),
            b.get(i + 2).and_then(|&c| hex(c)),
        ) {
            (b'%', Some(h), Some(l)) => {
                out.push((h * 16 + l) as u8);
                i += 3;
            }
            (c, _, _) => {
                out.push(c);
                i += 1;
            }
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// Checks what the `gltf` crate's own validation indexes without checking: a primitive
/// whose POSITION (or any attribute, its indices or a morph target) names an accessor
/// the file does not have made `gltf-json` 1.4 panic (found by `examples/fuzz.rs`).
fn precheck(bytes: &[u8]) -> Result<(), String> {
    let Ok(gltf) = gltf::Gltf::from_slice_without_validation(bytes) else {
        return Ok(()); // `from_slice` reports what is wrong with it
    };
    let json = gltf.document.as_json();
    let n = json.accessors.len();
    for (m, mesh) in json.meshes.iter().enumerate() {
        for (k, prim) in mesh.primitives.iter().enumerate() {
            let targets = prim.targets.iter().flatten().flat_map(|t| {
                [&t.positions, &t.normals, &t.tangents]
                    .into_iter()
                    .flatten()
                    .map(|i| i.value())
            });
            let used = prim
                .attributes
                .values()
                .map(|i| i.value())
                .chain(prim.indices.iter().map(|i| i.value()))
                .chain(targets);
            for a in used {
                if a >= n {
                    return Err(format!(
                        "mesh {m} primitive {k} refers to accessor {a}; the file has {n}"
                    ));
                }
            }
        }
    }
    Ok(())
}

fn visit(
    node: &gltf::Node,
    parent: Affine3A,
    depth: usize,
    data: &[&[u8]],
    out: &mut MeshData,
    found: &mut Found,
) -> Result<(), String> {
    if depth >= MAX_DEPTH {
        return Err(format!(
            "node {} is nested {depth} deep; expected at most {MAX_DEPTH} (or a cycle)",
            node.index()
        ));
    }
    let local = Affine3A::from_mat4(Mat4::from_cols_array_2d(&node.transform().matrix()));
    let world = parent * local;
    if let Some(mesh) = node.mesh() {
        for prim in mesh.primitives() {
            let first = out.triangles.len();
            primitive(&prim, world, data, out)
                .map_err(|e| format!("mesh {} primitive {}: {e}", mesh.index(), prim.index()))?;
            let material = prim.material();
            if let Some(k) = material.index() {
                super::check_albedo(
                    &format!("material {k}"),
                    "baseColorFactor",
                    &material.pbr_metallic_roughness().base_color_factor(),
                )?;
                let colour = base_colour(&material, &mut found.textures).map_err(|e| {
                    format!(
                        "material {}: base colour texture, {e}",
                        material.index().unwrap_or(0)
                    )
                })?;
                found.colours.push((first, out.triangles.len(), colour));
            }
        }
    }
    for child in node.children() {
        visit(&child, world, depth + 1, data, out, found)?;
    }
    Ok(())
}

/// What the node walk gathers besides triangles: each primitive's base colour, and the
/// texture means it needed.
struct Found<'a> {
    colours: Vec<(usize, usize, [f32; 3])>,
    textures: TextureMeans<'a>,
}

/// A material's base colour: the factor (linear RGB already, glTF 2.0 §3.9.2) times the
/// mean of its base colour texture when it has one.
fn base_colour(material: &gltf::Material, textures: &mut TextureMeans) -> Result<[f32; 3], String> {
    let pbr = material.pbr_metallic_roughness();
    let [r, g, b, _] = pbr.base_color_factor();
    let Some(info) = pbr.base_color_texture() else {
        return Ok([r, g, b]);
    };
    let m = textures.mean(&info.texture().source())?;
    Ok([r * m[0], g * m[1], b * m[2]])
}

/// Checks that an accessor's elements lie inside its buffer view and the view inside its
/// buffer, so that reading it cannot go out of bounds.
fn check_accessor(acc: &gltf::Accessor, data: &[&[u8]], what: &str) -> Result<(), String> {
    if acc.sparse().is_some() {
        return Err(format!(
            "the {what} accessor is sparse; expected a plain one"
        ));
    }
    let view = acc
        .view()
        .ok_or_else(|| format!("the {what} accessor has no buffer view"))?;
    let buf_len = data
        .get(view.buffer().index())
        .map(|b| b.len())
        .ok_or_else(|| format!("the {what} accessor's buffer is missing"))?;
    let elem = acc.size();
    let stride = view.stride().unwrap_or(elem);
    let view_end = view.offset().checked_add(view.length());
    let need = (acc.count().max(1) - 1)
        .checked_mul(stride)
        .and_then(|s| s.checked_add(elem))
        .and_then(|s| s.checked_add(acc.offset()));
    match (view_end, need) {
        (Some(ve), Some(n)) if acc.count() > 0 && stride >= elem && ve <= buf_len && n <= view.length() => {
            Ok(())
        }
        _ => Err(format!(
            "the {what} accessor ({} elements of {elem} bytes, stride {stride}, offset {}) does not fit its buffer view ({} bytes at {}) in a buffer of {buf_len} bytes",
            acc.count(),
            acc.offset(),
            view.length(),
            view.offset()
        )),
    }
}

fn primitive(
    prim: &gltf::Primitive,
    world: Affine3A,
    data: &[&[u8]],
    out: &mut MeshData,
) -> Result<(), String> {
    let mode = prim.mode();
    if !matches!(
        mode,
        Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan
    ) {
        // Points and lines cast no shadow.
        return Ok(());
    }
    let pos_acc = prim
        .get(&gltf::Semantic::Positions)
        .ok_or("no POSITION attribute")?;
    check_accessor(&pos_acc, data, "POSITION")?;
    use gltf::accessor::{DataType, Dimensions};
    if (pos_acc.data_type(), pos_acc.dimensions()) != (DataType::F32, Dimensions::Vec3) {
        return Err(format!(
            "POSITION is {:?} {:?}; expected F32 Vec3",
            pos_acc.data_type(),
            pos_acc.dimensions()
        ));
    }
    if let Some(idx) = prim.indices() {
        check_accessor(&idx, data, "index")?;
        // The gltf crate's index reader reaches `unreachable!` on any other type (found
        // by `lumel-fuzz`).
        let t = idx.data_type();
        if !matches!(t, DataType::U8 | DataType::U16 | DataType::U32)
            || idx.dimensions() != Dimensions::Scalar
        {
            return Err(format!(
                "indices are {t:?} {:?}; expected unsigned 8/16/32-bit scalars",
                idx.dimensions()
            ));
        }
    }
    let reader = prim.reader(|b| data.get(b.index()).copied());
    let base = out.positions.len();
    let positions: Vec<Vec3> = reader
        .read_positions()
        .ok_or("cannot read POSITION")?
        .map(|p| world.transform_point3(Vec3::from(p)))
        .collect();
    let n = positions.len() as u32;
    let indices: Vec<u32> = match reader.read_indices() {
        Some(i) => i.into_u32().collect(),
        None => (0..n).collect(),
    };
    if let Some(&bad) = indices.iter().find(|&&i| i >= n) {
        return Err(format!(
            "index {bad} is out of range; the primitive has {n} vertices"
        ));
    }
    lightmap_uvs(prim, &reader, data, positions.len(), out)?;
    out.positions.extend(positions);
    let b = base as u32;
    match mode {
        Mode::Triangles => out.triangles.extend(
            indices
                .chunks_exact(3)
                .map(|t| [b + t[0], b + t[1], b + t[2]]),
        ),
        Mode::TriangleStrip => out.triangles.extend((2..indices.len()).map(|k| {
            let (a, c) = if k % 2 == 0 {
                (k - 2, k - 1)
            } else {
                (k - 1, k - 2)
            };
            [b + indices[a], b + indices[c], b + indices[k]]
        })),
        _ => out.triangles.extend(
            (2..indices.len()).map(|k| [b + indices[0], b + indices[k - 1], b + indices[k]]),
        ),
    }
    Ok(())
}

/// Appends the primitive's `TEXCOORD_1` (the lightmap set, as glTF exporters write it)
/// to the mesh's set, or drops the set when this primitive has none.
fn lightmap_uvs<'a, 's, F>(
    prim: &gltf::Primitive,
    reader: &gltf::mesh::Reader<'a, 's, F>,
    data: &[&[u8]],
    n: usize,
    out: &mut MeshData,
) -> Result<(), String>
where
    F: Clone + Fn(gltf::Buffer<'a>) -> Option<&'s [u8]>,
{
    let Some(acc) = prim.get(&gltf::Semantic::TexCoords(1)) else {
        out.missing_uvs();
        return Ok(());
    };
    check_accessor(&acc, data, "TEXCOORD_1")?;
    let Some(set) = out.lightmap_uvs.as_mut() else {
        return Ok(());
    };
    let uvs: Vec<Vec2> = reader
        .read_tex_coords(1)
        .ok_or("cannot read TEXCOORD_1")?
        .into_f32()
        .map(Vec2::from)
        .collect();
    if uvs.len() != n {
        return Err(format!(
            "TEXCOORD_1 has {} elements; POSITION has {n}",
            uvs.len()
        ));
    }
    set.uvs.extend(uvs);
    Ok(())
}
