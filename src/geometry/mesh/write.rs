//! Writing a [`MeshData`] as `.obj`, `.b3d` or glTF, for generated scenes and for
//! tests that need the same mesh in every format. Positions are written as they are
//! (f32 bits preserved), so every format reads back to the same triangles.

use super::MeshData;
use serde_json::json;

/// Wavefront OBJ text: `v` lines, then `f` lines (1-based).
pub fn to_obj(mesh: &MeshData) -> String {
    let mut s = String::new();
    for p in &mesh.positions {
        // `{}` of an f32 prints the shortest text that parses back to the same bits.
        s.push_str(&format!("v {} {} {}\n", p.x, p.y, p.z));
    }
    for t in &mesh.triangles {
        s.push_str(&format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1));
    }
    s
}

fn chunk(tag: &[u8; 4], body: &[u8]) -> Vec<u8> {
    let mut v = Vec::with_capacity(body.len() + 8);
    v.extend_from_slice(tag);
    v.extend_from_slice(&(body.len() as i32).to_le_bytes());
    v.extend_from_slice(body);
    v
}

/// A Blitz3D file: BB3D version 1 holding one identity NODE with one MESH.
pub fn to_b3d(mesh: &MeshData) -> Vec<u8> {
    let mut vrts = Vec::new();
    for v in [0i32, 0, 0] {
        vrts.extend_from_slice(&v.to_le_bytes()); // flags, UV sets, UV set size
    }
    for p in &mesh.positions {
        for c in [p.x, p.y, p.z] {
            vrts.extend_from_slice(&c.to_le_bytes());
        }
    }
    let mut tris = (-1i32).to_le_bytes().to_vec();
    for t in &mesh.triangles {
        for &i in t {
            tris.extend_from_slice(&(i as i32).to_le_bytes());
        }
    }
    let mut body = (-1i32).to_le_bytes().to_vec();
    body.extend(chunk(b"VRTS", &vrts));
    body.extend(chunk(b"TRIS", &tris));
    let mesh_chunk = chunk(b"MESH", &body);
    let mut node = b"mesh\0".to_vec();
    for f in [0.0f32, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0] {
        node.extend_from_slice(&f.to_le_bytes());
    }
    node.extend(mesh_chunk);
    let mut bb3d = 1i32.to_le_bytes().to_vec();
    bb3d.extend(chunk(b"NODE", &node));
    chunk(b"BB3D", &bb3d)
}

/// The binary buffer of a glTF file (positions, then u32 indices) and its JSON, with
/// the buffer referenced by `uri` (None: the GLB's own binary chunk).
fn gltf_parts(mesh: &MeshData, uri: Option<&str>) -> (serde_json::Value, Vec<u8>) {
    let mut bin = Vec::new();
    for p in &mesh.positions {
        for c in [p.x, p.y, p.z] {
            bin.extend_from_slice(&c.to_le_bytes());
        }
    }
    let pos_len = bin.len();
    for t in &mesh.triangles {
        for &i in t {
            bin.extend_from_slice(&i.to_le_bytes());
        }
    }
    let idx_len = bin.len() - pos_len;
    // The file's own lightmap UVs, as TEXCOORD_1 (docs/objects.md).
    let uvs = mesh.lightmap_uvs.as_ref().map(|u| {
        let at = bin.len();
        for p in &u.uvs {
            bin.extend_from_slice(&p.x.to_le_bytes());
            bin.extend_from_slice(&p.y.to_le_bytes());
        }
        (at, bin.len() - at)
    });
    let (lo, hi) = mesh.bounds();
    let mut buffer = json!({ "byteLength": bin.len() });
    if let Some(uri) = uri {
        buffer["uri"] = json!(uri);
    }
    let mut doc = json!({
        "asset": { "version": "2.0", "generator": "lumel" },
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        "nodes": [{ "mesh": 0 }],
        "meshes": [{ "primitives": [{ "attributes": { "POSITION": 0 }, "indices": 1 }] }],
        "buffers": [buffer],
        "bufferViews": [
            { "buffer": 0, "byteOffset": 0, "byteLength": pos_len, "target": 34962 },
            { "buffer": 0, "byteOffset": pos_len, "byteLength": idx_len, "target": 34963 }
        ],
        "accessors": [
            { "bufferView": 0, "componentType": 5126, "count": mesh.positions.len(),
              "type": "VEC3", "min": [lo.x, lo.y, lo.z], "max": [hi.x, hi.y, hi.z] },
            { "bufferView": 1, "componentType": 5125, "count": mesh.triangles.len() * 3,
              "type": "SCALAR" }
        ]
    });
    if let Some((at, len)) = uvs {
        doc["bufferViews"]
            .as_array_mut()
            .expect("an array")
            .push(json!({ "buffer": 0, "byteOffset": at, "byteLength": len, "target": 34962 }));
        doc["accessors"].as_array_mut().expect("an array").push(json!({
            "bufferView": 2, "componentType": 5126, "count": mesh.positions.len(), "type": "VEC2"
        }));
        doc["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_1"] = json!(2);
    }
    (doc, bin)
}

/// A `.gltf` JSON text and the bytes of the `.bin` file it names as `bin_uri`.
pub fn to_gltf(mesh: &MeshData, bin_uri: &str) -> (String, Vec<u8>) {
    let (doc, bin) = gltf_parts(mesh, Some(bin_uri));
    (doc.to_string(), bin)
}

/// A binary `.glb`: header, JSON chunk, BIN chunk (each padded to 4 bytes).
pub fn to_glb(mesh: &MeshData) -> Vec<u8> {
    let (doc, bin) = gltf_parts(mesh, None);
    glb(&doc, bin)
}

/// A GLB container of `doc` and its binary chunk: header, JSON chunk, BIN chunk, each
/// padded to 4 bytes (also `lumel export`'s).
pub fn glb(doc: &serde_json::Value, mut bin: Vec<u8>) -> Vec<u8> {
    let mut json = doc.to_string().into_bytes();
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend(json);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend(bin);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn tetra() -> MeshData {
        MeshData {
            positions: vec![
                Vec3::new(0.1, 0.0, 0.3),
                Vec3::new(1.7, 0.0, 0.0),
                Vec3::new(0.0, 2.25, 1.0 / 3.0),
                Vec3::new(0.5, -0.5, 1.5),
            ],
            triangles: vec![[0, 1, 2], [0, 2, 3], [1, 3, 2], [0, 3, 1]],
            lightmap_uvs: None,
            albedo: None,
        }
    }

    #[test]
    fn every_format_reads_back_the_same_triangles() {
        let m = tetra();
        let dir = tempfile::tempdir().unwrap();
        let obj = dir.path().join("m.obj");
        std::fs::write(&obj, to_obj(&m)).unwrap();
        let b3d = dir.path().join("m.b3d");
        std::fs::write(&b3d, to_b3d(&m)).unwrap();
        let glb = dir.path().join("m.glb");
        std::fs::write(&glb, to_glb(&m)).unwrap();
        let gltf = dir.path().join("m.gltf");
        let (text, bin) = to_gltf(&m, "m.bin");
        std::fs::write(&gltf, text).unwrap();
        std::fs::write(dir.path().join("m.bin"), bin).unwrap();
        for p in [&b3d, &glb, &gltf] {
            assert_eq!(MeshData::load(p).unwrap(), m, "{}", p.display());
        }
        // tobj de-duplicates nothing here (one index per corner): same positions per corner.
        let o = MeshData::load(&obj).unwrap();
        let corners = |m: &MeshData| -> Vec<Vec3> {
            m.triangles
                .iter()
                .flat_map(|t| t.map(|i| m.positions[i as usize]))
                .collect()
        };
        assert_eq!(corners(&o), corners(&m));
    }

    #[test]
    fn broken_b3d_files_are_errors_not_panics() {
        let good = to_b3d(&tetra());
        // Every truncation is an error.
        for n in 0..good.len() {
            assert!(super::super::b3d::parse(&good[..n]).is_err(), "length {n}");
        }
        // Every single corrupted byte is an error or a checked mesh, never a panic.
        for i in 0..good.len() {
            for v in [0u8, 0x7f, 0xff] {
                let mut b = good.clone();
                b[i] = v;
                if let Ok(m) = super::super::b3d::parse(&b) {
                    let _ = m.check();
                }
            }
        }
    }
}
