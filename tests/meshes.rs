//! Meshes in both bakers (issue 4): analytic shadows of a sphere and a box, the same
//! mesh in every file format, a buried mesh, and malformed mesh files.
//!
//! Vulkan runs use lavapipe with the validation layer; outside CI, with no Vulkan
//! device, the Vulkan halves print why and are skipped (with `CI=true` they fail).

use crate::common::*;
use glam::Vec3;
use lumel::geometry::mesh::{shapes, write, MeshData};
use lumel::lightmap::Lightmap;
use std::path::Path;

/// A flat terrain 64 units a side at y = 0, 128² lumels of 0.5 units.
const FLAT: &str = "size = 64\nheight = 10\nheightmap = flat.png\nlightmapsize = 128\n";
const LUMEL: f64 = 0.5;

fn flat_dir() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    write_heightmap(&dir.path().join("flat.png"), 33, 33, |_, _| 0.0);
    dir
}

fn mesh_section(file: &str, pos: [f64; 3], rot: [f64; 3], scale: &str) -> String {
    format!(
        "[mesh]\nfile = {file}\nx = {}\ny = {}\nz = {}\npitch = {}\nyaw = {}\nroll = {}\nscale = {scale}\n",
        pos[0], pos[1], pos[2], rot[0], rot[1], rot[2]
    )
}

/// Bakes with each available baker: cpu (supersample 4) and, with a device, vulkan
/// with validation. Returns (name, lightmap) pairs.
fn bake_both(scene: &Path) -> Vec<(&'static str, Lightmap)> {
    let mut v = vec![(
        "cpu",
        bake_exr(scene, &["--backend", "cpu", "--supersample", "4"]),
    )];
    if have_device() {
        v.push((
            "vulkan",
            bake_vulkan(scene, &scene.with_extension("vk.exr"), &[]).0,
        ));
    }
    v
}

/// Bakes `dir/NAME-BACKEND.ini` (terrain `terrain`, sections `rest`) with `backend`
/// and returns the EXR's bytes.
fn bake_bytes(
    dir: &Path,
    terrain: &str,
    name: &str,
    backend: &str,
    rest: &str,
    extra: &[&str],
) -> Vec<u8> {
    let scene = write_scene(dir, &format!("{name}-{backend}"), terrain, rest);
    let out = dir.join(format!("{name}-{backend}.exr"));
    bake_ok(&scene, &out, backend, &[&["--quiet"], extra].concat());
    std::fs::read(out).unwrap()
}

/// The shadowed fraction of a lumel lit by a sun of elevation e on flat ground.
fn shadow(lm: &Lightmap, u: usize, v: usize, sin_e: f64) -> f64 {
    (1.0 - lm.data[v * lm.width as usize + u][0] as f64 / sin_e).clamp(0.0, 1.0)
}

#[test]
fn a_floating_sphere_casts_an_ellipse_of_area_pi_r2_over_sin_e() {
    let dir = flat_dir();
    std::fs::write(
        dir.path().join("sphere.obj"),
        write::to_obj(&shapes::uv_sphere(1.0, 128, 64)),
    )
    .unwrap();
    let r = 6.0;
    for e in [50.0f64, 30.0] {
        let scene = write_scene(
            dir.path(),
            &format!("sphere{e}"),
            FLAT,
            &format!(
                "{}{}",
                sun(e, 0.0, [255, 255, 255]),
                mesh_section("sphere.obj", [32.0, 14.0, 16.0], [0.0; 3], &r.to_string())
            ),
        );
        let sin_e = e.to_radians().sin();
        let expected = std::f64::consts::PI * r * r / sin_e;
        for (name, lm) in bake_both(&scene) {
            let mut area = 0.0;
            for v in 0..128 {
                for u in 0..128 {
                    area += shadow(&lm, u, v, sin_e) * LUMEL * LUMEL;
                }
            }
            eprintln!("{name} e={e}: shadow area {area:.2}, expected {expected:.2}");
            assert!(
                (area / expected - 1.0).abs() < 0.03,
                "{name} e={e}: shadow area {area} vs π r²/sin e = {expected}"
            );
        }
    }
}

#[test]
fn a_box_shadow_has_length_h_over_tan_e_and_turns_with_its_yaw() {
    let dir = flat_dir();
    std::fs::write(
        dir.path().join("box.obj"),
        write::to_obj(&shapes::cuboid(Vec3::ONE)),
    )
    .unwrap();
    let (e, h) = (40.0f64, 10.0);
    let length = h / e.to_radians().tan();
    let sin_e = e.to_radians().sin();
    // An 8 (x) × 10 (y) × 4 (z) block at (32, 0, 22); the sun travels +z.
    for (yaw, width, depth) in [(0.0, 8.0, 4.0), (90.0, 4.0, 8.0)] {
        let scene = write_scene(
            dir.path(),
            &format!("box{yaw}"),
            FLAT,
            &format!(
                "{}{}",
                sun(e, 0.0, [255, 255, 255]),
                mesh_section("box.obj", [32.0, 0.0, 22.0], [0.0, yaw, 0.0], "8, 10, 4")
            ),
        );
        for (name, lm) in bake_both(&scene) {
            // Along the column through the box's centre behind the box: the shadow,
            // from z = 22 + depth/2 to that + L (the ground under the box is covered,
            // SPEC §2, and holds its neighbours' light: tests/exposed.rs).
            let behind = ((22.0 + depth / 2.0) / LUMEL) as usize;
            let col: f64 = (behind..128)
                .map(|v| shadow(&lm, 64, v, sin_e) * LUMEL)
                .sum();
            let want = length;
            // Across the row at z = 22 + depth/2 + L/2 (inside the cast shadow).
            let z = 22.0 + depth / 2.0 + length / 2.0;
            let row: f64 = (0..128)
                .map(|u| shadow(&lm, u, (z / LUMEL) as usize, sin_e) * LUMEL)
                .sum();
            eprintln!("{name} yaw {yaw}: length {col:.3} (want {want:.3}), width {row:.3}");
            assert!(
                (col - want).abs() <= LUMEL,
                "{name} yaw {yaw}: shadow length {col} vs {want}"
            );
            assert!(
                (row - width).abs() <= LUMEL,
                "{name} yaw {yaw}: shadow width {row} vs {width}"
            );
        }
    }
}

#[test]
fn the_same_mesh_in_every_format_gives_identical_lightmaps() {
    let dir = flat_dir();
    let rock = shapes::rock(3);
    let d = dir.path();
    std::fs::write(d.join("rock.obj"), write::to_obj(&rock)).unwrap();
    std::fs::write(d.join("rock.b3d"), write::to_b3d(&rock)).unwrap();
    std::fs::write(d.join("rock.glb"), write::to_glb(&rock)).unwrap();
    let (json, bin) = write::to_gltf(&rock, "rock.bin");
    std::fs::write(d.join("rock.gltf"), json).unwrap();
    std::fs::write(d.join("rock.bin"), bin).unwrap();
    let lights = format!("{}{}", sun(35.0, 70.0, [255, 230, 200]), sky([60, 70, 90]));
    let place = |file: &str, yaw: f64| {
        format!(
            "{lights}{}",
            mesh_section(file, [30.0, -0.5, 34.0], [10.0, yaw, 5.0], "12, 9, 10")
        )
    };
    let terrain = FLAT.replace("lightmapsize = 128", "lightmapsize = 64");
    let mut backends = vec!["cpu"];
    if have_device() {
        backends.push("vulkan");
    }
    for backend in backends {
        let bake = |name: &str, rest: &str| {
            bake_bytes(d, &terrain, name, backend, rest, &["--sky-samples", "16"])
        };
        let reference = bake("obj", &place("rock.obj", 30.0));
        for f in ["rock.b3d", "rock.glb", "rock.gltf"] {
            assert!(
                bake(&f.replace('.', "-"), &place(f, 30.0)) == reference,
                "{backend}: {f} differs from rock.obj"
            );
        }
        // Negative controls: the mesh matters, and so does its yaw.
        assert!(
            bake("none", &lights) != reference,
            "{backend}: mesh ignored"
        );
        assert!(
            bake("turned", &place("rock.obj", 75.0)) != reference,
            "{backend}: yaw ignored"
        );
    }
}

#[test]
fn a_mesh_entirely_below_the_terrain_changes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_heightmap(&d.join("hills.png"), 49, 49, |i, j| {
        0.4 + 0.3 * ((i as f64 * 0.3).sin() * (j as f64 * 0.21).cos())
    });
    std::fs::write(
        d.join("slab.b3d"),
        write::to_b3d(&shapes::cuboid(Vec3::ONE)),
    )
    .unwrap();
    // Ground heights are 0.1·20 = 2 and up; the slab spans y = −30 .. 1.
    let terrain = "size = 48\nheight = 20\nheightmap = hills.png\nlightmapsize = 96\n";
    let lights = format!("{}{}", sun(25.0, 40.0, [255, 240, 220]), sky([70, 80, 100]));
    let slab = |y: f64| mesh_section("slab.b3d", [24.0, y, 24.0], [0.0, 20.0, 0.0], "40, 31, 40");
    let mut backends = vec!["cpu"];
    if have_device() {
        backends.push("vulkan");
    }
    for backend in backends {
        // The same raster with and without the mesh (a scene with meshes gets a finer
        // one by default).
        let ppl = ["--pixels-per-lumel", "2"];
        let bake = |name: &str, rest: &str| bake_bytes(d, terrain, name, backend, rest, &ppl);
        let bare = bake("bare", &lights);
        let buried = bake("buried", &format!("{lights}{}", slab(-30.0)));
        assert!(
            buried == bare,
            "{backend}: a buried mesh changed the lightmap"
        );
        // Control: the same slab raised to poke out of the ground does change it.
        let raised = bake("raised", &format!("{lights}{}", slab(-25.0)));
        assert!(raised != bare, "{backend}: a raised mesh changed nothing");
    }
}

#[test]
fn malformed_mesh_files_exit_2_naming_the_file() {
    let dir = flat_dir();
    let d = dir.path();
    let good_b3d = write::to_b3d(&shapes::cuboid(Vec3::ONE));
    let mut wrong_size = good_b3d.clone();
    // The NODE chunk's length (bytes 12..16) made larger than the BB3D chunk holds.
    wrong_size[16..20].copy_from_slice(&10_000i32.to_le_bytes());
    let mut bad_index = good_b3d.clone();
    let n = bad_index.len();
    bad_index[n - 4..].copy_from_slice(&99i32.to_le_bytes());
    let glb = write::to_glb(&shapes::cuboid(Vec3::ONE));
    let (gltf_json, gltf_bin) = write::to_gltf(&shapes::cuboid(Vec3::ONE), "short.bin");
    std::fs::write(d.join("short.bin"), &gltf_bin[..gltf_bin.len() / 2]).unwrap();
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        (
            "truncated.b3d",
            good_b3d[..good_b3d.len() / 2].to_vec(),
            "claims",
        ),
        ("wrong-size.b3d", wrong_size, "claims 10000 bytes"),
        ("bad-index.b3d", bad_index, "uses vertex 99"),
        ("not.b3d", b"MESH\x00\x00\x00\x00".to_vec(), "expected BB3D"),
        ("empty.obj", Vec::new(), "no triangles"),
        (
            "points.obj",
            b"v 0 0 0\nv 1 0 0\nv 0 1 0\n".to_vec(),
            "no triangles",
        ),
        (
            "bad-index.obj",
            b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n".to_vec(),
            "OBJ",
        ),
        ("truncated.glb", glb[..glb.len() - 20].to_vec(), "glTF"),
        ("short.gltf", gltf_json.into_bytes(), "buffer"),
        (
            "mesh.stl",
            b"solid x\nendsolid x\n".to_vec(),
            "expected .obj, .gltf, .glb or .b3d",
        ),
    ];
    for (file, bytes, what) in cases {
        std::fs::write(d.join(file), bytes).unwrap();
        let out = d.join("out.png");
        let scene = write_scene(
            d,
            "broken",
            FLAT,
            &format!(
                "{}\n{}",
                sun(45.0, 0.0, [255, 255, 255]),
                mesh_section(file, [10.0, 0.0, 10.0], [0.0; 3], "2")
            ),
        );
        let err = bake_refused(&scene, &out, file);
        assert!(
            err.contains(file),
            "{file}: message does not name the file: {err}"
        );
        // The `file =` line of the [mesh] section (terrain 1–5, a blank line, the sun 7–13, a blank line, `[mesh]` 15).
        assert!(
            err.contains("broken.ini:16"),
            "{file}: no scene line: {err}"
        );
        assert!(err.contains(what), "{file}: expected “{what}” in: {err}");
        assert!(!err.contains("panicked"), "{file}: {err}");
        assert!(!out.exists(), "{file}: output written");
    }
    // And a good file in the same place bakes.
    std::fs::write(d.join("good.b3d"), good_b3d).unwrap();
    let scene = write_scene(
        d,
        "good",
        FLAT,
        &mesh_section("good.b3d", [10.0, 0.0, 10.0], [0.0; 3], "2"),
    );
    run_ok(&[
        "bake",
        scene.to_str().unwrap(),
        "-o",
        d.join("ok.png").to_str().unwrap(),
        "--backend",
        "cpu",
        "--quiet",
    ]);
    let _ = MeshData::load(&d.join("good.b3d")).unwrap();
}

/// A glTF document of one triangle, its material's base colour `factor` and, when
/// `image` is given, a base colour texture from that image object (its bytes may sit in
/// buffer view 2, which this appends after the triangle when `view_png` is given).
fn textured_triangle(
    factor: [f32; 4],
    image: Option<serde_json::Value>,
    view_png: Option<&[u8]>,
) -> (serde_json::Value, Vec<u8>) {
    let mut bin = Vec::new();
    for p in [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]] {
        for c in p {
            bin.extend_from_slice(&c.to_le_bytes());
        }
    }
    for i in [0u32, 2, 1] {
        bin.extend_from_slice(&i.to_le_bytes());
    }
    let mut views = vec![
        serde_json::json!({ "buffer": 0, "byteOffset": 0, "byteLength": 36 }),
        serde_json::json!({ "buffer": 0, "byteOffset": 36, "byteLength": 12 }),
    ];
    if let Some(png) = view_png {
        views.push(serde_json::json!({ "buffer": 0, "byteOffset": 48, "byteLength": png.len() }));
        bin.extend_from_slice(png);
    }
    let mut doc = serde_json::json!({
        "asset": { "version": "2.0" },
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        "nodes": [{ "mesh": 0 }],
        "meshes": [{ "primitives": [{ "attributes": { "POSITION": 0 }, "indices": 1, "material": 0 }] }],
        "materials": [{ "pbrMetallicRoughness": { "baseColorFactor": factor } }],
        "buffers": [{ "byteLength": bin.len() }],
        "bufferViews": views,
        "accessors": [
            { "bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
              "min": [0.0, 0.0, 0.0], "max": [1.0, 0.0, 1.0] },
            { "bufferView": 1, "componentType": 5125, "count": 3, "type": "SCALAR" }
        ]
    });
    if let Some(image) = image {
        doc["images"] = serde_json::json!([image]);
        doc["textures"] = serde_json::json!([{ "source": 0 }]);
        doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] =
            serde_json::json!({ "index": 0 });
    }
    (doc, bin)
}

/// sRGB code → linear, written out here rather than taken from lumel.
fn srgb_linear(c: u8) -> f32 {
    let e = c as f64 / 255.0;
    (if e <= 0.04045 {
        e / 12.92
    } else {
        ((e + 0.055) / 1.055).powf(2.4)
    }) as f32
}

#[test]
fn a_gltf_meshs_albedo_is_its_base_colour_factor_times_its_texture_mean() {
    // docs/bounces.md "Albedo": without `[mesh] albedo`, glTF's base colour, factor ×
    // texture mean (the texture sRGB-decoded, glTF 2.0 §3.9.2).
    let dir = tempfile::tempdir().unwrap();
    let pixels: [[u8; 3]; 4] = [[255, 0, 0], [0, 255, 0], [0, 0, 255], [188, 188, 188]];
    let img = image::RgbImage::from_fn(2, 2, |x, y| image::Rgb(pixels[(y * 2 + x) as usize]));
    let mut png = std::io::Cursor::new(Vec::new());
    img.write_to(&mut png, image::ImageFormat::Png).unwrap();
    let png = png.into_inner();
    let factor = [0.5f32, 1.0, 0.8, 1.0];
    let grey = srgb_linear(188);
    let want = [0, 1, 2].map(|k| factor[k] * (1.0 + grey) / 4.0);

    let in_view = serde_json::json!({ "bufferView": 2, "mimeType": "image/png" });
    let (doc, bin) = textured_triangle(factor, Some(in_view), Some(&png));
    std::fs::write(dir.path().join("view.glb"), write::glb(&doc, bin)).unwrap();
    let data_uri = format!("data:image/png;base64,{}", base64::encode(&png));
    let (doc, bin) = textured_triangle(factor, Some(serde_json::json!({ "uri": data_uri })), None);
    std::fs::write(dir.path().join("data-uri.glb"), write::glb(&doc, bin)).unwrap();
    std::fs::write(dir.path().join("tex.png"), &png).unwrap();
    let (doc, bin) = textured_triangle(factor, Some(serde_json::json!({ "uri": "tex.png" })), None);
    std::fs::write(dir.path().join("file.glb"), write::glb(&doc, bin)).unwrap();
    for name in ["view.glb", "data-uri.glb", "file.glb"] {
        let mesh = MeshData::load(&dir.path().join(name)).unwrap();
        let got = mesh.albedo.expect("a material gives an albedo");
        for k in 0..3 {
            assert!(
                (got[k] - want[k]).abs() < 1e-5,
                "{name}: {got:?}, expected {want:?}"
            );
        }
    }
    // Control: the same material without its texture is the factor alone.
    let (doc, bin) = textured_triangle(factor, None, None);
    std::fs::write(dir.path().join("plain.glb"), write::glb(&doc, bin)).unwrap();
    let plain = MeshData::load(&dir.path().join("plain.glb"))
        .unwrap()
        .albedo;
    assert_eq!(plain, Some([0.5, 1.0, 0.8]));
    // A texture that is not there is an error naming the image, not a silent factor.
    std::fs::remove_file(dir.path().join("tex.png")).unwrap();
    let e = MeshData::load(&dir.path().join("file.glb")).unwrap_err();
    assert!(
        e.contains("material 0") && e.contains("image 0") && e.contains("tex.png"),
        "{e}"
    );
}

#[test]
fn an_obj_meshs_albedo_is_its_kd_weighted_by_area() {
    // Two triangles, areas 1/2 and 2, materials Kd 0.2, 0.4, 0.6 and 1, 0, 0.
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("m.mtl"),
        "newmtl a\nKd 0.2 0.4 0.6\nnewmtl b\nKd 1 0 0\n",
    )
    .unwrap();
    let obj = "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 0 1\nv 0 1 0\nv 2 1 0\nv 0 1 2\n\
               usemtl a\nf 1 3 2\nusemtl b\nf 4 6 5\n";
    std::fs::write(dir.path().join("m.obj"), obj).unwrap();
    let got = MeshData::load(&dir.path().join("m.obj"))
        .unwrap()
        .albedo
        .unwrap();
    let want = [0, 1, 2].map(|k| ([0.2f32, 0.4, 0.6][k] * 0.5 + [1.0f32, 0.0, 0.0][k] * 2.0) / 2.5);
    for k in 0..3 {
        assert!(
            (got[k] - want[k]).abs() < 1e-6,
            "{got:?}, expected {want:?}"
        );
    }
}

/// A B3D chunk: tag, little-endian length, body.
fn b3d_chunk(tag: &[u8; 4], body: &[u8]) -> Vec<u8> {
    [tag.as_slice(), &(body.len() as i32).to_le_bytes(), body].concat()
}

/// A B3D file of the two triangles of `an_obj_meshs_albedo_is_its_kd_weighted_by_area`
/// (areas 1/2 and 2): brushes 0.2, 0.4, 0.6 and 1, 0, 0; the first TRIS takes brush
/// `first` (−1: the MESH's), the second brush −1, the MESH brush `mesh`.
fn b3d_with_brushes(first: i32, mesh: i32) -> Vec<u8> {
    let le = |fs: &[f32]| fs.iter().flat_map(|f| f.to_le_bytes()).collect::<Vec<u8>>();
    let ints = |is: &[i32]| is.iter().flat_map(|i| i.to_le_bytes()).collect::<Vec<u8>>();
    let mut brus = ints(&[0]);
    for (name, rgb) in [("a", [0.2f32, 0.4, 0.6]), ("b", [1.0, 0.0, 0.0])] {
        brus.extend(format!("{name}\0").bytes());
        brus.extend(le(&[rgb[0], rgb[1], rgb[2], 1.0, 0.0]));
        brus.extend(ints(&[1, 0]));
    }
    let mut vrts = ints(&[0, 0, 0]);
    vrts.extend(le(&[
        0., 0., 0., 1., 0., 0., 0., 0., 1., 0., 1., 0., 2., 1., 0., 0., 1., 2.,
    ]));
    let tris = |brush: i32, t: [i32; 3]| b3d_chunk(b"TRIS", &ints(&[brush, t[0], t[1], t[2]]));
    let mut body = ints(&[mesh]);
    body.extend(b3d_chunk(b"VRTS", &vrts));
    body.extend(tris(first, [0, 2, 1]));
    body.extend(tris(-1, [3, 5, 4]));
    let mut node = b"mesh\0".to_vec();
    node.extend(le(&[0., 0., 0., 1., 1., 1., 1., 0., 0., 0.]));
    node.extend(b3d_chunk(b"MESH", &body));
    let mut bb3d = ints(&[1]);
    bb3d.extend(b3d_chunk(b"BRUS", &brus));
    bb3d.extend(b3d_chunk(b"NODE", &node));
    b3d_chunk(b"BB3D", &bb3d)
}

#[test]
fn a_b3d_meshs_albedo_is_its_brush_colours_weighted_by_area() {
    let dir = tempfile::tempdir().unwrap();
    let load = |bytes: Vec<u8>| {
        let p = dir.path().join("m.b3d");
        std::fs::write(&p, bytes).unwrap();
        MeshData::load(&p)
    };
    // The first TRIS its own brush 0, the second the MESH's brush 1: as the OBJ's Kd.
    let got = load(b3d_with_brushes(0, 1)).unwrap().albedo.unwrap();
    let want = [0, 1, 2].map(|k| ([0.2f32, 0.4, 0.6][k] * 0.5 + [1.0f32, 0.0, 0.0][k] * 2.0) / 2.5);
    for k in 0..3 {
        assert!(
            (got[k] - want[k]).abs() < 1e-6,
            "{got:?}, expected {want:?}"
        );
    }
    // Both TRIS on the MESH's brush 0: its colour alone.
    assert_eq!(
        load(b3d_with_brushes(-1, 0)).unwrap().albedo,
        Some([0.2, 0.4, 0.6])
    );
    // No brush anywhere: no albedo of the file's (the default then holds).
    assert_eq!(load(b3d_with_brushes(-1, -1)).unwrap().albedo, None);
    // The writer's files (no BRUS) have none either.
    let plain = load(write::to_b3d(&shapes::cuboid(Vec3::ONE))).unwrap();
    assert_eq!(plain.albedo, None);
    // A brush the file does not hold is an error naming it and the chunk's byte.
    let e = load(b3d_with_brushes(5, 1)).unwrap_err();
    assert!(
        e.contains("brush 5") && e.contains("TRIS at byte") && e.contains("hold 2"),
        "{e}"
    );
}
