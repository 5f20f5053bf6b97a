//! `lumel export` (docs/objects.md): the .glb checked by the Khronos glTF validator and
//! opened by Blender's own importer (both installed by `.ci/setup-tests`), and read
//! back here: glTF's frame (z mirrored, fronts counter-clockwise), TEXCOORD_1 on the
//! lit primitives, the images there.

use crate::common::*;
use glam::Vec3;
use lumel::geometry::mesh::{shapes, write};
use std::path::{Path, PathBuf};
use std::process::Command;

/// The flat box scene of tests/objects.rs, baked (cpu, draft) with objects into `dir`.
fn baked_box(dir: &Path) -> (PathBuf, PathBuf) {
    write_heightmap(&dir.join("flat.png"), 17, 17, |i, j| 0.05 * (i + j) as f64);
    std::fs::write(
        dir.join("box.obj"),
        write::to_obj(&shapes::cuboid(Vec3::ONE)),
    )
    .unwrap();
    let scene = write_scene(
        dir,
        "box",
        "size = 16\nheightmap = flat.png\nheight = 1\nlightmapsize = 32\n",
        &format!(
            "{}{}[mesh]\nfile = box.obj\nx = 8\ny = 1\nz = 4\n[mesh]\nfile = box.obj\nx = 3\ny = 1\nz = 3\nlightmap = no\n[bake]\nobjects = yes\n",
            sun(50.0, 30.0, [255, 240, 220]),
            sky([80, 90, 110])
        ),
    );
    let lm = dir.join("box.exr");
    run_ok(&[
        "bake",
        scene.to_str().unwrap(),
        "-o",
        lm.to_str().unwrap(),
        "--backend",
        "cpu",
        "--quality",
        "draft",
        "--quiet",
    ]);
    (scene, lm)
}

/// The JSON chunk of a .glb.
fn glb_json(bytes: &[u8]) -> serde_json::Value {
    assert_eq!(&bytes[0..4], b"glTF");
    let len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    assert_eq!(&bytes[16..20], b"JSON");
    serde_json::from_slice(&bytes[20..20 + len]).unwrap()
}

fn tool(dir: &str) -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("target/test-tools")
        .join(dir);
    if p.exists() {
        return Some(p);
    }
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!(
            "CI=true but {} is missing: .ci/setup-tests installs it",
            p.display()
        );
    }
    eprintln!("skipping: {} missing (run .ci/setup-tests)", p.display());
    None
}

/// The validator's issue counts for `glb`.
fn validate(glb: &Path) -> Option<serde_json::Value> {
    let modules = tool("node_modules/gltf-validator")?.parent()?.to_path_buf();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/tools/validate-gltf.js");
    let o = Command::new("node")
        .arg(script)
        .arg(glb)
        .env("NODE_PATH", modules)
        .output()
        .expect("node runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    Some(serde_json::from_slice(&o.stdout).unwrap())
}

#[test]
fn the_glb_is_valid_gltf_in_gltfs_frame() {
    let dir = tempfile::tempdir().unwrap();
    let (scene, lm) = baked_box(dir.path());
    let glb = dir.path().join("box.glb");
    let o = run_ok(&[
        "export",
        scene.to_str().unwrap(),
        "-o",
        glb.to_str().unwrap(),
        "--lightmap",
        lm.to_str().unwrap(),
    ]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("objects lit"));
    let bytes = std::fs::read(&glb).unwrap();
    let doc = glb_json(&bytes);
    // Terrain 16 × 16 cells × 2, the lit box 12, the grey box 12.
    let tris: u64 = doc["meshes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["primitives"][0]["indices"].as_u64().unwrap())
        .map(|a| doc["accessors"][a as usize]["count"].as_u64().unwrap() / 3)
        .sum();
    assert_eq!(tris, 512 + 12 + 12);
    let names: Vec<&str> = doc["meshes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["terrain", "objects", "meshes"]);
    for lit in 0..2 {
        assert!(doc["meshes"][lit]["primitives"][0]["attributes"]["TEXCOORD_1"].is_u64());
        let mat = doc["meshes"][lit]["primitives"][0]["material"]
            .as_u64()
            .unwrap() as usize;
        assert!(doc["materials"][mat]["extensions"]["KHR_materials_unlit"].is_object());
    }
    // Lit terrain, lit atlas, and the two raw lightmaps named in extras.
    assert_eq!(doc["images"].as_array().unwrap().len(), 4);
    assert_eq!(doc["extras"]["lumel"]["objects"]["image"], 3);
    // z mirrored: the terrain spans z ∈ [−16, 0]; its heights rise toward −z.
    let pos = doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"]
        .as_u64()
        .unwrap() as usize;
    assert_eq!(doc["accessors"][pos]["min"][2], -16.0);
    assert_eq!(doc["accessors"][pos]["max"][2], 0.0);
    if let Some(report) = validate(&glb) {
        assert_eq!(report["numErrors"], 0, "{report}");
        assert_eq!(report["numWarnings"], 0, "{report}");
        // Negative control: a POSITION accessor without its bounds is an error.
        let mut broken = bytes.clone();
        let at = broken.windows(6).position(|w| w == b"\"min\":").unwrap();
        broken[at + 1..at + 4].copy_from_slice(b"mon");
        let bad = dir.path().join("broken.glb");
        std::fs::write(&bad, broken).unwrap();
        assert!(validate(&bad).unwrap()["numErrors"].as_u64().unwrap() > 0);
    }
}

#[test]
fn blender_opens_the_glb_with_its_triangles_and_images() {
    let found = Command::new("blender")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !found {
        if std::env::var("CI").is_ok_and(|v| v == "true") {
            panic!("CI=true but no blender: .ci/setup-tests installs it");
        }
        eprintln!("skipping: no blender (run .ci/setup-tests)");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (scene, lm) = baked_box(dir.path());
    let glb = dir.path().join("box.glb");
    run_ok(&[
        "export",
        scene.to_str().unwrap(),
        "-o",
        glb.to_str().unwrap(),
        "--lightmap",
        lm.to_str().unwrap(),
    ]);
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/tools/blender-import.py");
    let o = Command::new("blender")
        .args(["-b", "--factory-startup", "--python"])
        .arg(&script)
        .arg("--")
        .arg(&glb)
        .output()
        .expect("blender runs");
    let out = String::from_utf8_lossy(&o.stdout);
    let line = out
        .lines()
        .find_map(|l| l.strip_prefix("LUMEL "))
        .unwrap_or_else(|| {
            panic!(
                "no report from blender: {out}\n{}",
                String::from_utf8_lossy(&o.stderr)
            )
        });
    let report: serde_json::Value = serde_json::from_str(line).unwrap();
    assert_eq!(report["triangles"], 512 + 12 + 12, "{report}");
    // The two textures the materials use (Blender loads images a material names).
    assert!(report["images"].as_array().unwrap().len() >= 2, "{report}");
    assert_eq!(
        report["uv_layers"]["terrain"].as_array().unwrap().len(),
        2,
        "{report}"
    );
}

#[test]
fn an_atlas_from_another_bake_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let (scene, lm) = baked_box(dir.path());
    // A 16² lightmap of the same scene lays out another atlas than the 32² one's.
    let small = dir.path().join("small.exr");
    run_ok(&[
        "bake",
        scene.to_str().unwrap(),
        "-o",
        small.to_str().unwrap(),
        "--size",
        "16",
        "--backend",
        "cpu",
        "--quality",
        "draft",
        "--quiet",
    ]);
    let glb = dir.path().join("x.glb");
    let atlas = dir.path().join("box-objects.exr");
    let o = run(&[
        "export",
        scene.to_str().unwrap(),
        "-o",
        glb.to_str().unwrap(),
        "--lightmap",
        small.to_str().unwrap(),
        "--objects",
        atlas.to_str().unwrap(),
    ]);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("lays out"));
    assert!(!glb.exists());
    let _ = lm;
}
