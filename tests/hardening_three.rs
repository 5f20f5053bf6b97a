//! Hardening, round three (issue 44): outputs that are inputs, inputs that are not
//! regular files, export's extension, unbounded unwraps and atlases, far meshes, mesh
//! colours, south-up and rotated GeoTIFFs, tampered parts, and the messages. Every case
//! runs the command line as a user would, and each names the mutation that breaks it.

use crate::common::*;
use crate::hardening::{expect, stderr};
use exr::prelude::WritableImage;
use lumel::geometry::mesh::{shapes, write, MeshData};
use std::path::{Path, PathBuf};
use std::process::Output;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The probe scene, small: a 64-unit terrain, 32² lumels, a sky, a sun at pitch
/// 35 yaw 120, the shipped house at (x, 2, 30) scaled 10, 6, 8, objects on, draft.
fn probe(dir: &Path, name: &str, x: f64, extra_mesh: &str) -> PathBuf {
    let hm = dir.join("t.png");
    if !hm.exists() {
        write_heightmap(&hm, 33, 33, |i, j| {
            let (x, z) = (i as f64 / 32.0, j as f64 / 32.0);
            0.5 + 0.2 * (6.0 * x).sin() * (4.0 * z).cos()
        });
        let house = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/house.obj");
        std::fs::copy(house, dir.join("house.obj")).unwrap();
    }
    write_scene(
        dir,
        name,
        "size = 64\nheightmap = t.png\nheight = 12\nlightmapsize = 32",
        &format!(
            "{}{}[mesh]\nfile = house.obj\nx = {x}\ny = 2\nz = 30\nscale = 10, 6, 8\n{extra_mesh}[bake]\nobjects = yes\nquality = draft\n",
            sky([120, 130, 150]),
            sun(35.0, 120.0, [255, 240, 220])
        ),
    )
}

/// A temporary folder holding the probe scene `s.ini` (x = 30) and its cpu bake
/// `lightmap`.
fn baked_probe(lightmap: &str) -> (tempfile::TempDir, PathBuf, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let sc = probe(dir.path(), "s", 30.0, "");
    let lm = dir.path().join(lightmap);
    bake_ok(&sc, &lm, "cpu", &["--quiet"]);
    (dir, sc, lm)
}

/// `name.ini` beside `from`: the scene `from` with each (old, new) of `edits` replaced.
fn variant(from: &Path, name: &str, edits: &[(&str, &str)]) -> PathBuf {
    let text = edits
        .iter()
        .fold(std::fs::read_to_string(from).unwrap(), |t, (a, b)| {
            t.replace(a, b)
        });
    let p = from.with_file_name(format!("{name}.ini"));
    std::fs::write(&p, text).unwrap();
    p
}

/// Asserts that `path` still holds `before`.
fn untouched(path: &Path, before: &[u8]) {
    assert_eq!(
        std::fs::read(path).unwrap(),
        before,
        "{} was changed",
        path.display()
    );
}

/// Mutation: `lightmap::output::not_inputs` returning Ok(()) at once fails every case
/// (each input is overwritten, exit 0); recording no mesh files in `Confinement::input`
/// fails the buffer case.
#[test]
fn no_output_may_be_one_of_the_commands_inputs() {
    let (dir, sc, lm) = baked_probe("lm.png");
    let d = dir.path();
    let hm = d.join("t.png");
    std::os::unix::fs::symlink(&hm, d.join("link.png")).unwrap();
    std::fs::hard_link(&hm, d.join("hard.png")).unwrap();
    let inputs = [&sc, &hm, &lm, &d.join("house.obj")];
    let before: Vec<Vec<u8>> = inputs.iter().map(|p| std::fs::read(p).unwrap()).collect();
    let p = |name: &str| d.join(name).to_str().unwrap().to_string();
    let (sc_, hm_, lm_) = (p("s.ini"), p("t.png"), p("lm.png"));
    // (the command line, the role the refusal names)
    let cases: Vec<(String, &str)> = vec![
        (format!("bake {sc_} -o {hm_}"), "`heightmap`"),
        (format!("bake {sc_} -o {}", p("link.png")), "`heightmap`"),
        (format!("bake {sc_} -o {}", p("hard.png")), "`heightmap`"),
        (
            format!("bake {sc_} -o {} --stats {sc_}", p("x.png")),
            "the scene",
        ),
        (
            format!("bake {sc_} -o {} --format png8", p("house.obj")),
            "`file`",
        ),
        (
            format!("export {sc_} -o {sc_} --lightmap {lm_}"),
            "the scene",
        ),
        (
            format!("export {sc_} -o {0} --lightmap {0}", p("x.glb")),
            "the lightmap",
        ),
        (
            format!("preview {sc_} --lightmap {lm_} -o {lm_}"),
            "the lightmap",
        ),
        (format!("preview {sc_} -o {hm_}"), "`heightmap`"),
        (format!("compare {lm_} {hm_} --diff {lm_}"), "input A"),
        (format!("compare {lm_} {hm_} --diff {hm_}"), "input B"),
        (
            format!("generate --material {hm_} --scene {sc_}"),
            "`heightmap`",
        ),
    ];
    for (line, role) in &cases {
        let a: Vec<&str> = line.split(' ').collect();
        expect(
            &a,
            2,
            &[role, "expected an output that is not one of its inputs"],
        );
        for (p, b) in inputs.iter().zip(&before) {
            untouched(p, b);
        }
    }
    // A glTF's buffer is an input too.
    let (json, bin) = write::to_gltf(&shapes::cuboid(glam::Vec3::ONE), "cube.bin");
    std::fs::write(d.join("cube.gltf"), json).unwrap();
    std::fs::write(d.join("cube.bin"), &bin).unwrap();
    let g = write_scene(
        d,
        "g",
        "size = 64\nheightmap = t.png\nheight = 12\nlightmapsize = 16",
        &format!(
            "{}[mesh]\nfile = cube.gltf\nx = 30\nz = 30\n",
            sky([100, 100, 100])
        ),
    );
    expect(
        &[
            "bake",
            s(&g),
            "-o",
            s(&d.join("cube.bin")),
            "--format",
            "exr",
        ],
        2,
        &["buffer 0 of", "cube.gltf"],
    );
    untouched(&d.join("cube.bin"), &bin);
    // The control: a fresh output bakes.
    bake_ok(&g, &d.join("fine.exr"), "cpu", &["--quiet"]);
}

/// Mutation: dropping export's extension check writes GLB bytes under ex.gltf (exit 0).
#[test]
fn export_writes_glb_paths_only() {
    let (dir, sc, lm) = baked_probe("lm.png");
    let d = dir.path();
    for name in ["ex.gltf", "ex.png", "ex"] {
        let out = d.join(name);
        expect(
            &["export", s(&sc), "-o", s(&out), "--lightmap", s(&lm)],
            2,
            &["expected a .glb path"],
        );
        assert!(!out.exists(), "{name} was written");
    }
    run_ok(&[
        "export",
        s(&sc),
        "-o",
        s(&d.join("ex.GLB")),
        "--lightmap",
        s(&lm),
    ]);
}

/// A FIFO where a file is read blocked forever. Mutation: dropping the regular-file
/// check in `Confinement::input` hangs the mesh and heightmap cases (killed at 30 s).
#[test]
fn a_fifo_named_as_any_input_is_refused_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sc = probe(d, "s", 30.0, "");
    let fifo = |name: &str| {
        let p = d.join(name);
        let ok = std::process::Command::new("mkfifo")
            .arg(&p)
            .status()
            .is_ok_and(|st| st.success());
        assert!(ok, "mkfifo");
        p
    };
    let _ = fifo("pipe.obj");
    let _ = fifo("pipe.png");
    let _ = fifo("pipe.bin");
    let (json, _) = write::to_gltf(&shapes::cuboid(glam::Vec3::ONE), "pipe.bin");
    std::fs::write(d.join("piped.gltf"), json).unwrap();
    let scenes = [
        ("mesh", ("file = house.obj", "file = pipe.obj")),
        ("heightmap", ("heightmap = t.png", "heightmap = pipe.png")),
        ("buffer", ("file = house.obj", "file = piped.gltf")),
    ];
    for (what, edit) in scenes {
        let p = variant(&sc, what, &[edit]);
        let child = lumel()
            .args(["bake", s(&p), "-o", s(&d.join("o.png"))])
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let o = wait_or_kill(child, 30);
        assert_eq!(o.status.code(), Some(2), "{what}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("named pipe (FIFO)"),
            "{what}: {}",
            stderr(&o)
        );
    }
    let piped = d.join("pipe.png");
    expect(
        &[
            "export",
            s(&sc),
            "-o",
            s(&d.join("e.glb")),
            "--lightmap",
            s(&piped),
        ],
        2,
        &["FIFO"],
    );
    expect(
        &["merge", s(&piped), "-o", s(&d.join("m.exr"))],
        2,
        &["FIFO"],
    );
}

/// Waits for `child` at most `secs` seconds, killing it after (then its status is not 2).
fn wait_or_kill(mut child: std::process::Child, secs: u64) -> Output {
    let start = std::time::Instant::now();
    while start.elapsed().as_secs() < secs {
        if child.try_wait().unwrap().is_some() {
            return child.wait_with_output().unwrap();
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let _ = child.kill();
    child.wait_with_output().unwrap()
}

/// A UV sphere of 2·s·(r − 1) triangles as an OBJ beside the scene.
fn sphere_obj(dir: &Path, name: &str, segments: u32, rings: u32) {
    let m = shapes::uv_sphere(1.0, segments, rings);
    std::fs::write(dir.join(name), write::to_obj(&m)).unwrap();
}

/// Mutation: `check_unwrap` returning Ok unwraps the 12 800-triangle sphere (about
/// 10 s and more, then exit 0): the refusal, its line and remedies are not printed.
#[test]
fn unwraps_beyond_the_limit_are_refused_before_the_bake_and_the_atlas_is_a_phase() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sc = probe(d, "s", 30.0, "");
    sphere_obj(d, "ball.obj", 80, 81);
    let p = variant(&sc, "big", &[("file = house.obj", "file = ball.obj")]);
    let big = std::fs::read_to_string(&p).unwrap();
    let line = big.lines().position(|l| l == "[mesh]").unwrap() + 1;
    let out = d.join("o.png");
    expect(
        &["bake", s(&p), "-o", s(&out)],
        2,
        &[
            &format!("big.ini:{line}"),
            "12800 triangles",
            "at most 10000",
            "`lightmap = no`",
            "TEXCOORD_1",
        ],
    );
    assert!(!out.exists());
    // The remedy works: the sphere only casts shadows.
    let p2 = variant(
        &p,
        "big-off",
        &[("scale = 10, 6, 8\n", "scale = 10, 6, 8\nlightmap = no\n")],
    );
    bake_ok(&p2, &out, "cpu", &["--quiet"]);
    // A bake with objects names the atlas's layout among its phases.
    let stats = d.join("s.json");
    let o = bake_ok(&sc, &d.join("h.png"), "cpu", &["-v", "--stats", s(&stats)]);
    assert!(stderr(&o).contains("atlas"), "-v: {}", stderr(&o));
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    assert!(
        j["phases_ms"]["atlas"].as_f64().unwrap() > 0.0,
        "{}",
        j["phases_ms"]
    );
}

/// Mutation: `MAX_ATLAS_TEXELS` back to 16384² lays out the texel = 0.0025 atlas for
/// a minute; the memory pre-check removed, the 40 MiB case is refused only after the
/// layout, saying "lower --size".
#[test]
fn atlases_are_bounded_before_their_layout_naming_texel_and_a_value_that_fits() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sc = probe(d, "s", 30.0, "");
    let dense = |t: &str| {
        variant(
            &sc,
            &format!("t{t}"),
            &[("objects = yes", &format!("objects = yes\ntexel = {t}"))],
        )
    };
    let out = d.join("o.png");
    let o = expect(
        &["bake", s(&dense("0.0025")), "-o", s(&out)],
        2,
        &["texel = 0.0025", "raise `[bake] texel` to"],
    );
    let fit: f64 = stderr(&o)
        .split("raise `[bake] texel` to ")
        .nth(1)
        .and_then(|r| r.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap();
    // The value offered is where the atlas fits (baking it would take minutes: the
    // scene's surface is counted as the check counts it); a tenth less is refused.
    let scene = lumel::scene::Scene::load(&dense("0.0025")).unwrap();
    let most = lumel::geometry::objects::MAX_ATLAS_TEXELS as f64;
    let at = |t: f64| lumel::geometry::objects::surface_texels(&scene, t as f32).0;
    assert!(
        at(fit) <= most && at(fit * 0.99) > most * 0.97,
        "{fit}: {} texels",
        at(fit)
    );
    expect(
        &["bake", s(&dense(&format!("{}", fit * 0.9))), "-o", s(&out)],
        2,
        &["raise `[bake] texel`"],
    );
    // Under a memory limit, the atlas's own share is refused before its layout.
    let o = lumel()
        .args(["bake", s(&dense("0.02")), "-o", s(&out)])
        .env("LUMEL_MEMORY_LIMIT", "40M")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("object atlas alone") && stderr(&o).contains("raise `[bake] texel` to"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());
}

/// The house 5 000 units from a 64-unit terrain: Vulkan with objects hung (a view over
/// the gap); now its tiles cover the two places only, a few times the pixels of the house
/// standing on the terrain. Mutation: `LightView::sparse` returning `self` unchanged
/// draws 4096-pixel tiles across the gap (2.2 G pixels against the house on the
/// terrain's 1.7 M, checked 2026-12-24): the pixel bound fails.
#[test]
fn a_far_mesh_costs_its_own_pixels_on_vulkan_and_keeps_the_cpus_texels() {
    if !have_device() {
        eprintln!("no Vulkan device: skipped (CI installs lavapipe, where it runs)");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let far = probe(d, "far", 5000.0, "");
    let stats = d.join("v.json");
    let child = lumel()
        .args([
            "bake",
            s(&far),
            "-o",
            s(&d.join("v.exr")),
            "--backend",
            "vulkan",
            "--stats",
            s(&stats),
            "--quiet",
        ])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let o = wait_or_kill(child, 120);
    assert!(o.status.success(), "{}", stderr(&o));
    bake_ok(&far, &d.join("c.exr"), "cpu", &["--quiet"]);
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    let fb = &j["vulkan"]["framebuffer"];
    let side = fb[0].as_u64().or(j["framebuffer"][0].as_u64()).unwrap_or(0);
    assert!(
        side > 0 && side <= 4096,
        "framebuffer {fb} {}",
        j["framebuffer"]
    );
    let near = probe(d, "near", 30.0, "");
    let near_stats = d.join("near.json");
    bake_ok(
        &near,
        &d.join("near.exr"),
        "vulkan",
        &["--stats", s(&near_stats), "--quiet"],
    );
    let pixels = |p: &Path| {
        let j: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
        j["pixels"].as_f64().unwrap()
    };
    let (far_px, near_px) = (pixels(&stats), pixels(&near_stats));
    assert!(
        far_px <= 5.0 * near_px,
        "the far house counted {far_px} pixels, the house on the terrain {near_px}"
    );
    let read = |p: &str| lumel::lightmap::files::read(&d.join(p)).unwrap();
    let (v, c) = (read("v-objects.exr"), read("c-objects.exr"));
    let mapped: Vec<usize> = (0..c.data.len()).filter(|&i| c.data[i][0] > 0.0).collect();
    assert!(mapped.len() > 100, "the far house has lit texels");
    let mean: f64 = mapped
        .iter()
        .map(|&i| {
            (0..3)
                .map(|k| (v.data[i][k] - c.data[i][k]).abs() as f64)
                .sum::<f64>()
                / 3.0
        })
        .sum::<f64>()
        / mapped.len() as f64;
    let bound = lumel::bake::quality::Quality::Draft.bound().mae * 2.0;
    assert!(
        mean <= bound,
        "far house texels: Vulkan against cpu mean |Δ| {mean} > {bound}"
    );
    // The terrain is the same with the house far away or absent: nothing shades it.
    let (vl, cl) = (read("v.exr"), read("c.exr"));
    let m: f64 = vl
        .data
        .iter()
        .zip(&cl.data)
        .map(|(a, b)| (a[1] - b[1]).abs() as f64)
        .sum::<f64>()
        / vl.data.len() as f64;
    assert!(
        m <= lumel::bake::quality::Quality::Draft.bound().mae,
        "terrain mean |Δ| {m}"
    );
}

/// A one-triangle glTF with one material of `factor`.
fn coloured_gltf(dir: &Path, name: &str, factor: &str) {
    let tri = MeshData::new(
        vec![glam::Vec3::ZERO, glam::Vec3::X, glam::Vec3::Z],
        vec![[0, 2, 1]],
    );
    let (json, bin) = write::to_gltf(&tri, &format!("{name}.bin"));
    let mut doc: serde_json::Value = serde_json::from_str(&json).unwrap();
    doc["materials"] = serde_json::from_str(&format!(
        "[{{\"pbrMetallicRoughness\": {{\"baseColorFactor\": {factor}}}}}]"
    ))
    .unwrap();
    doc["meshes"][0]["primitives"][0]["material"] = serde_json::json!(0);
    std::fs::write(dir.join(format!("{name}.gltf")), doc.to_string()).unwrap();
    std::fs::write(dir.join(format!("{name}.bin")), bin).unwrap();
}

/// Mutation: `check_albedo` returning Ok bakes the terrain at 1.8e29 with bounces
/// (exit 0), and 3e38 ends as an internal error without the file.
#[test]
fn mesh_file_colours_are_range_checked_naming_file_and_material() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sc = probe(d, "s", 30.0, "");
    let text = std::fs::read_to_string(&sc).unwrap();
    let mesh_line = text.lines().position(|l| l == "[mesh]").unwrap() + 1;
    let file_line = mesh_line + 1;
    let with = |name: &str, file: &str| {
        variant(
            &sc,
            name,
            &[
                ("file = house.obj", &format!("file = {file}")),
                ("quality = draft", "quality = draft\nbounces = 1"),
            ],
        )
    };
    coloured_gltf(d, "hot", "[5, -1, 1e30, 1]");
    coloured_gltf(d, "huge", "[3e38, 0.5, 0.5, 1]");
    coloured_gltf(d, "fine", "[0.8, 0.5, 0.2, 1]");
    for (name, factor) in [
        ("hot", "[5, -1, 1e+30, 1]"),
        ("huge", "[3e38, 0.5, 0.5, 1]"),
    ] {
        let p = with(name, &format!("{name}.gltf"));
        expect(
            &["bake", s(&p), "-o", s(&d.join("o.exr"))],
            2,
            &[
                &format!(":{file_line}"),
                &format!("{name}.gltf"),
                "material 0",
                "`baseColorFactor` is",
                "expected each channel from 0 to 1",
            ],
        );
        let _ = factor;
    }
    for (kd, shown) in [("50 50 50", "[50, 50, 50]"), ("50 -2 nan", "[50, -2, NaN]")] {
        std::fs::write(d.join("k.mtl"), format!("newmtl paint\nKd {kd}\n")).unwrap();
        let obj = format!(
            "mtllib k.mtl\nusemtl paint\n{}",
            write::to_obj(&shapes::cuboid(glam::Vec3::ONE))
        );
        std::fs::write(d.join("k.obj"), obj).unwrap();
        let p = with("k", "k.obj");
        expect(
            &["bake", s(&p), "-o", s(&d.join("o.exr"))],
            2,
            &["k.obj", "material `paint`", &format!("`Kd` is {shown}")],
        );
    }
    // The control: colours inside [0, 1] bake, finite and below the lights' sum.
    let p = with("fine", "fine.gltf");
    let lm = bake_exr(&p, &["--backend", "cpu"]);
    let top = lm.data.iter().flatten().fold(0.0f32, |m, v| m.max(*v));
    assert!(top.is_finite() && top < 2.5, "max {top}");
}

/// Mutation: `merge` without the checksum takes the ±1e36 part and the tampered
/// `lumel.full` (exit 0, a "complete" 32×16 lightmap from a half tile).
#[test]
fn merge_trusts_a_part_only_when_its_checksum_covers_what_it_holds() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sc = probe(d, "s", 30.0, "");
    let off = variant(&sc, "off", &[("objects = yes", "objects = no")]);
    let parts: Vec<PathBuf> = (0..2).map(|k| d.join(format!("p{k}.exr"))).collect();
    for (k, p) in parts.iter().enumerate() {
        run_ok(&[
            "bake",
            s(&off),
            "--backend",
            "cpu",
            "--tiles",
            "2",
            "--tile-index",
            &k.to_string(),
            "-o",
            s(p),
            "--quiet",
        ]);
    }
    let whole = d.join("whole.exr");
    run_ok(&["merge", s(&parts[0]), s(&parts[1]), "-o", s(&whole)]);
    let t = d.join("t.exr");
    let tamper = |edit: &dyn Fn(&mut exr::image::FlatImage)| {
        let mut img = exr::prelude::read_all_flat_layers_from_file(&parts[0]).unwrap();
        edit(&mut img);
        img.write().to_file(&t).unwrap();
    };
    let set = |img: &mut exr::image::FlatImage, k: &str, v: &str| {
        let key = exr::meta::attribute::Text::from(k);
        let val = exr::meta::attribute::AttributeValue::Text(exr::meta::attribute::Text::from(v));
        img.attributes.other.remove(&key);
        img.layer_data[0].attributes.other.insert(key, val);
    };
    let lumel_at = |img: &mut exr::image::FlatImage, v: f32| {
        for ch in img.layer_data[0].channel_data.list.iter_mut() {
            if let exr::image::FlatSamples::F32(s) = &mut ch.sample_data {
                s[5] = v;
            }
        }
    };
    let merge_t = |say: &[&str]| {
        expect(
            &["merge", s(&t), s(&parts[1]), "-o", s(&d.join("m.exr"))],
            2,
            &[&["t.exr"][..], say].concat(),
        )
    };
    tamper(&|i| lumel_at(i, 1e36));
    merge_t(&["changed after the bake"]);
    tamper(&|i| lumel_at(i, -1e36));
    merge_t(&["changed after the bake"]);
    tamper(&|i| lumel_at(i, f32::NAN));
    merge_t(&["expected finite values"]);
    for bad in ["65536,65536", "32,-5", "32,abc", "4294967297,32"] {
        tamper(&|i| set(i, "lumel.full", bad));
        merge_t(&["lumel.full is", bad]);
    }
    tamper(&|i| set(i, "lumel.full", "32,16"));
    expect(
        &["merge", s(&t), "-o", s(&d.join("m.exr"))],
        2,
        &["t.exr", "changed after the bake"],
    );
    assert!(!d.join("m.exr").exists());
    // The control: the untouched copy merges to the same bytes.
    tamper(&|_| {});
    run_ok(&["merge", s(&t), s(&parts[1]), "-o", s(&d.join("m.exr"))]);
    assert_eq!(
        lumel::lightmap::files::read(&d.join("m.exr")).unwrap(),
        lumel::lightmap::files::read(&whole).unwrap()
    );
}

/// Mutation: a zero-area mesh accepted bakes "0 texels mapped" (exit 0); `read_lightmap`
/// without the finite check exports NaN as 0 (exit 0).
#[test]
fn messages_name_what_failed() {
    let (dir, sc, lm) = baked_probe("lm.exr");
    let d = dir.path();
    expect(
        &[
            "export",
            s(&sc),
            "-o",
            s(&d.join("e.glb")),
            "--lightmap",
            s(&lm),
            "--objects",
            s(&d.join("missing.png")),
        ],
        2,
        &["reading the object atlas", "missing.png"],
    );
    let flat = MeshData::new(
        vec![
            glam::Vec3::ZERO,
            glam::Vec3::X,
            glam::Vec3::new(2.0, 0.0, 0.0),
        ],
        vec![[0, 1, 2], [0, 2, 1]],
    );
    std::fs::write(d.join("flat.obj"), write::to_obj(&flat)).unwrap();
    let p = variant(&sc, "flat", &[("file = house.obj", "file = flat.obj")]);
    expect(
        &["bake", s(&p), "-o", s(&d.join("o.png"))],
        2,
        &["flat.obj", "zero area"],
    );
    for (v, shown) in [(f32::NAN, "NaN"), (f32::INFINITY, "inf")] {
        let mut bad = lumel::lightmap::files::read(&lm).unwrap();
        bad.data[33] = [v, 0.5, 0.5];
        let bp = d.join("bad.exr");
        write_raw_exr(&bad, &bp);
        expect(
            &[
                "export",
                s(&sc),
                "-o",
                s(&d.join("e.glb")),
                "--lightmap",
                s(&bp),
            ],
            2,
            &["bad.exr", "(1, 1)", shown],
        );
        expect(
            &[
                "preview",
                s(&sc),
                "--lightmap",
                s(&bp),
                "-o",
                s(&d.join("v.png")),
                "--backend",
                "cpu",
            ],
            2,
            &["bad.exr", shown],
        );
    }
}

/// An RGB float EXR of `lm` as is (lumel's writer refuses non-finite lumels).
fn write_raw_exr(lm: &lumel::lightmap::Lightmap, path: &Path) {
    let w = lm.width as usize;
    exr::prelude::write_rgb_file(path, w, lm.height as usize, |x, y| {
        let p = lm.data[y * w + x];
        (p[0], p[1], p[2])
    })
    .unwrap();
}

/// A 9×7 float DEM in UTM 17N with 30 m pixels whose world row j (0 = north) holds
/// `f(i, j)`, stored as `how` says: "north" (pixel scale, tie point at the north-west
/// corner), "south-scale" (a negative ScaleY, rows from the south), "south-matrix" (a
/// ModelTransformationTag whose Y grows with the row), "rotated" (one with a shear).
fn dem(path: &Path, how: &str, f: impl Fn(usize, usize) -> f32) {
    use tiff::encoder::{colortype, TiffEncoder};
    use tiff::tags::Tag;
    let (w, h) = (9usize, 7usize);
    let south = how != "north";
    let data: Vec<f32> = (0..w * h)
        .map(|k| {
            let (i, jj) = (k % w, k / w);
            f(i, if south { h - 1 - jj } else { jj })
        })
        .collect();
    let file = std::fs::File::create(path).unwrap();
    let mut enc = TiffEncoder::new(file).unwrap();
    let mut img = enc
        .new_image::<colortype::Gray32Float>(w as u32, h as u32)
        .unwrap();
    let e = img.encoder();
    let (x0, top) = (500_000.0f64, 4_000_000.0f64);
    let bottom = top - 30.0 * h as f64;
    match how {
        "north" | "south-scale" => {
            let sy = if south { -30.0 } else { 30.0 };
            let y0 = if south { bottom } else { top };
            e.write_tag(Tag::ModelPixelScaleTag, &[30.0f64, sy, 0.0][..])
                .unwrap();
            e.write_tag(Tag::ModelTiepointTag, &[0.0f64, 0.0, 0.0, x0, y0, 0.0][..])
                .unwrap();
        }
        _ => {
            let shear = if how == "rotated" { 5.0 } else { 0.0 };
            let m = [
                30.0f64, shear, 0.0, x0, 0.0, 30.0, 0.0, bottom, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                1.0,
            ];
            e.write_tag(Tag::ModelTransformationTag, &m[..]).unwrap();
        }
    }
    e.write_tag(
        Tag::GeoKeyDirectoryTag,
        &[
            1u16, 1, 0, 4, 1024, 0, 1, 1, 1025, 0, 1, 1, 3072, 0, 1, 32617, 3076, 0, 1, 9001,
        ][..],
    )
    .unwrap();
    img.write_data(&data).unwrap();
}

/// A GeoReference's (X0, Y0, dX, dY): the model position of raster (0, 0) and a step.
fn geotransform(g: &lumel::scene::heightmap::GeoReference) -> [f64; 4] {
    if let Some(m) = &g.transformation {
        return [m[3], m[7], m[0], m[5]];
    }
    let (s, t) = (
        g.pixel_scale.as_ref().unwrap(),
        g.tiepoints.as_ref().unwrap(),
    );
    [t[3] - t[0] * s[0], t[4] + t[1] * s[1], s[0], -s[1]]
}

/// Mutation: `Heightmap::orient` without the row flip bakes the south-up files' slope
/// mirrored (their lumels differ from north-up's, and from each other's georeferencing);
/// without the rotation check the sheared file bakes (exit 0).
#[test]
fn south_up_geotiffs_bake_in_world_orientation_and_rotated_ones_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // A slope rising to the south, with a bump to the east: both flips would show.
    let f = |i: usize, j: usize| 20.0 * j as f32 + if i > 5 { 15.0 } else { 0.0 };
    let light = sun(30.0, 0.0, [255, 255, 255]);
    let mut baked = Vec::new();
    for how in ["north", "south-scale", "south-matrix"] {
        dem(&d.join(format!("{how}.tif")), how, f);
        let sc = write_scene(
            d,
            how,
            &format!("heightmap = {how}.tif\nlightmapsize = 8x6"),
            &light,
        );
        let out = d.join(format!("{how}-lm.tif"));
        bake_ok(&sc, &out, "cpu", &["--quiet"]);
        let (lm, geo) = lumel::lightmap::geotiff::decode(&out).unwrap();
        baked.push((how, lm, geotransform(&geo.expect("georeferenced"))));
    }
    let (_, north, g0) = &baked[0];
    for (how, lm, g) in &baked[1..] {
        assert_eq!(
            lm, north,
            "{how}: the lumels differ from the north-up file's"
        );
        for k in 0..4 {
            assert!(
                (g[k] - g0[k]).abs() < 1e-6,
                "{how}: geotransform {g:?} vs north-up {g0:?}"
            );
        }
    }
    assert!(g0[3] < 0.0, "written north-up: {g0:?}");
    // The control: the mirrored world (the south-up file read as if north-up) is another.
    dem(&d.join("mirror.tif"), "north", |i, j| f(i, 6 - j));
    let sc = write_scene(
        d,
        "mirror",
        "heightmap = mirror.tif\nlightmapsize = 8x6",
        &light,
    );
    let m = bake_exr(&sc, &["--backend", "cpu"]);
    let mean = |l: &lumel::lightmap::Lightmap| {
        l.data.iter().map(|p| p[0] as f64).sum::<f64>() / l.data.len() as f64
    };
    assert!(
        (mean(&m) - mean(north)).abs() > 0.02,
        "the mirrored slope must light differently: {} vs {}",
        mean(&m),
        mean(north)
    );
    dem(&d.join("rotated.tif"), "rotated", f);
    let sc = write_scene(
        d,
        "rotated",
        "heightmap = rotated.tif\nlightmapsize = 8x6",
        &light,
    );
    expect(
        &["bake", s(&sc), "-o", s(&d.join("r.tif"))],
        2,
        &["rotated.ini:2", "rotated.tif", "rotates or shears"],
    );
}

/// The smallest value of `lm` and its mean |Δ| against `truth` (over mapped lumels:
/// those `truth` holds above 0 when `mapped_only`).
fn low_and_error(lm: &lumel::lightmap::Lightmap, truth: &lumel::lightmap::Lightmap) -> (f32, f64) {
    let low = lm
        .data
        .iter()
        .flatten()
        .fold(f32::INFINITY, |m, v| m.min(*v));
    let err = lm
        .data
        .iter()
        .zip(&truth.data)
        .map(|(a, b)| (0..3).map(|k| (a[k] - b[k]).abs() as f64).sum::<f64>() / 3.0)
        .sum::<f64>()
        / lm.data.len() as f64;
    (low, err)
}

/// The probe: the cpu gave 7 lumels below 0 (min −0.0032) at draft and the
/// sky-view factor beside the house −0.022. Mutation: `take_mesh_share` and
/// `HorizonSky::at_turned` subtracting H everywhere (the old estimator) fail the range
/// at draft; the error against the fixed set at K = 1 024 must stay within draft's bound.
#[test]
fn the_cpus_mesh_share_of_the_sky_never_takes_light_or_svf_below_zero() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sc = probe(d, "s", 30.0, "");
    // The house sunk a little, so terrain lumels lie under it (where it went negative).
    let sc = variant(&sc, "sunk", &[("y = 2\n", "y = -1\n")]);
    for output in ["light", "svf"] {
        let truth = bake_exr(
            &sc,
            &[
                "--backend",
                "cpu",
                "--output",
                output,
                "--no-objects",
                "--sky-samples",
                "1024",
                "--supersample",
                "4",
            ],
        );
        for q in ["draft", "normal", "high"] {
            let dir2 = tempfile::tempdir().unwrap();
            let out = dir2.path().join("o.exr");
            // Objects are lit for light only; the sky-view factor is the terrain's.
            let objects = if output == "light" {
                "--objects"
            } else {
                "--no-objects"
            };
            bake_ok(
                &sc,
                &out,
                "cpu",
                &["--output", output, "--quality", q, objects, "--quiet"],
            );
            let lm = lumel::lightmap::files::read(&out).unwrap();
            let (low, err) = low_and_error(&lm, &truth);
            let texel_low = match output {
                "light" => lumel::lightmap::files::read(&dir2.path().join("o-objects.exr"))
                    .unwrap()
                    .data
                    .iter()
                    .flatten()
                    .fold(f32::INFINITY, |m, v| m.min(*v)),
                _ => 0.0,
            };
            let high = lm.data.iter().flatten().fold(0.0f32, |m, v| m.max(*v));
            eprintln!("{output} {q}: min {low}, texels' min {texel_low}, max {high}, mean |Δ| against K = 1024: {err:.5}");
            assert!(
                low >= 0.0 && texel_low >= 0.0,
                "{output} {q}: min {low}, texels {texel_low}"
            );
            if output == "svf" {
                assert!(high <= 1.0, "svf {q}: max {high}");
            }
            let bound = lumel::bake::quality::Quality::Draft.bound().mae;
            assert!(
                err <= bound,
                "{output} {q}: mean |Δ| {err} against the fixed set over {bound}"
            );
        }
    }
}

/// The same check through GDAL, as a GIS user makes a south-up raster: `gdal_translate
/// -a_ullr` with the lower edge above the upper. A south-facing 53° slope at 36° N on
/// 21 December: the south-up file bakes the north-up file's insolation and is written
/// with its georeferencing; the slope mirrored (north-facing) gets far less (control).
#[test]
fn a_south_up_dem_made_by_gdal_bakes_like_the_north_up_one() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // ENVI rasters of 9 × 9 floats, rising 40 m a 30 m pixel to the north.
    let rows = |south_first: bool| -> Vec<u8> {
        (0..81)
            .flat_map(|k| {
                let j = k / 9;
                let north = if south_first { 8 - j } else { j };
                ((8 - north) as f32 * 40.0).to_le_bytes()
            })
            .collect()
    };
    let hdr = "ENVI\nsamples = 9\nlines = 9\nbands = 1\nheader offset = 0\nfile type = ENVI Standard\ndata type = 4\ninterleave = bsq\nbyte order = 0\n";
    let mut made = Vec::new();
    for (name, south_first, ullr) in [
        ("north", false, ["500000", "4000270", "500270", "4000000"]),
        ("south", true, ["500000", "4000000", "500270", "4000270"]),
        ("mirror", true, ["500000", "4000270", "500270", "4000000"]),
    ] {
        std::fs::write(d.join(format!("{name}.raw")), rows(south_first)).unwrap();
        std::fs::write(d.join(format!("{name}.hdr")), hdr).unwrap();
        let mut args = vec!["-q", "-of", "GTiff", "-a_srs", "EPSG:32617", "-a_ullr"];
        args.extend(ullr);
        let (raw, tif) = (d.join(format!("{name}.raw")), d.join(format!("{name}.tif")));
        args.extend([s(&raw), s(&tif)]);
        let ok = std::process::Command::new("gdal_translate")
            .args(&args)
            .status()
            .is_ok_and(|st| st.success());
        if !ok {
            assert!(
                std::env::var("CI").is_err(),
                "gdal_translate (gdal-bin) is missing in CI"
            );
            eprintln!("gdal_translate not found: skipped (.ci/setup-tests installs gdal-bin)");
            return;
        }
        let sc = write_scene(
            d,
            name,
            &format!("heightmap = {name}.tif\nlightmapsize = 8"),
            "[light]\ntype = 4\nlatitude = 36\nday = 355\nstep = 15\n[bake]\noutput = insolation\n",
        );
        let out = d.join(format!("{name}-lm.tif"));
        bake_ok(&sc, &out, "cpu", &["--quiet"]);
        let (lm, geo) = lumel::lightmap::geotiff::decode(&out).unwrap();
        let mean = lm.data.iter().map(|p| p[0] as f64).sum::<f64>() / lm.data.len() as f64;
        made.push((name, mean, geotransform(&geo.unwrap())));
    }
    let (north, south, mirror) = (&made[0], &made[1], &made[2]);
    assert!(
        (south.1 - north.1).abs() <= 1e-3 * north.1,
        "south-up {} Wh/m² vs north-up {}",
        south.1,
        north.1
    );
    for k in 0..4 {
        assert!(
            (south.2[k] - north.2[k]).abs() < 1e-6,
            "{:?} vs {:?}",
            south.2,
            north.2
        );
    }
    assert!(
        mirror.1 < 0.5 * north.1,
        "the north-facing slope {} vs {}",
        mirror.1,
        north.1
    );
}
