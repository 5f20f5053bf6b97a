//! What the fuzzer (`src/bin/lumel-fuzz.rs`) found stays fixed, and a short campaign
//! over every target finds nothing new.

use std::path::Path;

#[test]
fn gltf_files_with_a_missing_position_accessor_are_errors_not_panics() {
    // Found by lumel-fuzz: gltf-json 1.4's validation indexed the accessor list with a
    // primitive's POSITION index unchecked and panicked.
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/fuzz");
    for k in 1..=3 {
        let p = dir.join(format!("gltf-position-accessor-{k}.glb"));
        let r = std::panic::catch_unwind(|| lumel::geometry::mesh::MeshData::load(&p));
        match r {
            Ok(Err(e)) => assert!(e.contains("accessor"), "{k}: {e}"),
            Ok(Ok(_)) => panic!("{k}: a broken file loaded"),
            Err(_) => panic!("{k}: panicked"),
        }
    }
}

#[test]
fn gltf_indices_of_a_float_type_are_errors_not_panics() {
    // Found by lumel-fuzz: the gltf crate's index reader hits `unreachable!` for index
    // accessors that are not unsigned integers.
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/fuzz");
    for k in 1..=2 {
        let p = dir.join(format!("gltf-index-type-{k}.glb"));
        let r = std::panic::catch_unwind(|| lumel::geometry::mesh::MeshData::load(&p));
        match r {
            Ok(Err(e)) => assert!(e.contains("expected"), "{k}: {e}"),
            Ok(Ok(_)) => panic!("{k}: a broken file loaded"),
            Err(_) => panic!("{k}: panicked"),
        }
    }
}

#[test]
fn a_short_campaign_over_every_target_finds_no_crash_or_hang() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_lumel-fuzz"))
        .args(["--inputs", "800"])
        .output()
        .expect("lumel-fuzz runs");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for target in [
        "scene",
        "keys",
        "obj",
        "gltf",
        "b3d",
        "colours",
        "geotiff",
        "heightmap",
    ] {
        assert!(text.contains(target), "{target} not fuzzed: {text}");
    }
    let total: u64 = text
        .lines()
        .find_map(|l| l.strip_prefix("total: "))
        .and_then(|l| l.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or(0);
    // 800 inputs for each of the 12 targets (the heightmap target once per format, the
    // colours once for glTF and once for OBJ material libraries): a count, not a time,
    // so a loaded machine runs the same campaign.
    assert_eq!(total, 9600, "{text}");
}

#[test]
fn a_material_library_colour_of_two_values_is_an_error_not_a_panic() {
    // Found by lumel-fuzz's `colours` target: tobj 4.0 unwraps `Kd 0 0.2` into three.
    let dir = tempfile::tempdir().unwrap();
    let mtl = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/fuzz/mtl-two-values.mtl");
    std::fs::copy(&mtl, dir.path().join("k.mtl")).unwrap();
    let obj = dir.path().join("k.obj");
    std::fs::write(
        &obj,
        "mtllib k.mtl\nusemtl paint\nv 0 0 0\nv 1 0 0\nv 0 0 1\nf 1 2 3\n",
    )
    .unwrap();
    let r = std::panic::catch_unwind(|| lumel::geometry::mesh::MeshData::load(&obj));
    match r {
        Ok(Err(e)) => assert!(e.contains("`Kd` has fewer than three values"), "{e}"),
        Ok(Ok(_)) => panic!("a broken material library loaded"),
        Err(_) => panic!("panicked"),
    }
}
