//! SPEC §2's exposed mean (issue 43, item 1): a lumel or texel averages only the part
//! of its patch no mesh covers and the ground does not bury; those with none hold
//! their exposed neighbours' light. Analytic cases in both bakers: a box on flat
//! ground under an overhead sun (every lumel 1, the box's edge lumels too, where the
//! patch mean is ½), parts merged as the whole, and a half-buried box's lit wall.

use crate::common::*;
use glam::Vec3;
use lumel::bake::{Backend, BakeOptions};
use lumel::geometry::mesh::{shapes, write};
use lumel::lightmap::Lightmap;
use lumel::scene::Scene;
use std::path::{Path, PathBuf};

/// A flat terrain 64 units a side at y = 0, 128² lumels of 0.5 units.
const FLAT: &str = "size = 64\nheight = 10\nheightmap = flat.png\nlightmapsize = 128\n";

/// An 8 × `h` × 8 box at (32.25, `y`, 32.25): x and z ∈ [28.25, 36.25], so lumels 57–71
/// lie inside it (225 covered) and lumels 56 and 72 half under it.
fn box_scene(dir: &Path, name: &str, y: f64, h: f64, lights: &str, bake: &str) -> PathBuf {
    write_heightmap(&dir.join("flat.png"), 33, 33, |_, _| 0.0);
    std::fs::write(
        dir.join("box.obj"),
        write::to_obj(&shapes::cuboid(Vec3::ONE)),
    )
    .unwrap();
    let mesh =
        format!("[mesh]\nfile = box.obj\nx = 32.25\ny = {y}\nz = 32.25\nscale = 8, {h}, 8\n");
    write_scene(dir, name, FLAT, &format!("{lights}{mesh}{bake}"))
}

/// Each baker's lightmap and `--stats`.
fn bake_each(scene: &Path) -> Vec<(&'static str, Lightmap, serde_json::Value)> {
    let mut out = Vec::new();
    let cpu = scene.with_extension("cpu.exr");
    let stats = scene.with_extension("cpu.json");
    bake_ok(
        scene,
        &cpu,
        "cpu",
        &["--quiet", "--stats", stats.to_str().unwrap()],
    );
    let s = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    out.push(("cpu", lumel::lightmap::files::read(&cpu).unwrap(), s));
    if have_device() {
        let (lm, s) = bake_vulkan(scene, &scene.with_extension("vk.exr"), &[]);
        out.push(("vulkan", lm, s));
    }
    out
}

#[test]
fn a_box_on_the_ground_leaves_every_lumel_its_exposed_light() {
    let dir = tempfile::tempdir().unwrap();
    let scene = box_scene(dir.path(), "box", 0.0, 6.0, &sun(90.0, 0.0, [255; 3]), "");
    for (name, lm, stats) in bake_each(&scene) {
        assert_eq!(stats["covered_lumels"], 225, "{name}: {stats}");
        let at = |u: u32, v: u32| lm.get(u, v)[0];
        // The edge lumels, half under the box: their exposed half is lit (the patch
        // mean, the old quantity, is ½).
        for v in 58..70 {
            for (u, vv) in [(56, v), (72, v), (v, 56), (v, 72)] {
                let e = at(u, vv);
                assert!(
                    (e - 1.0).abs() < 0.04,
                    "{name}: edge lumel ({u}, {vv}) = {e}"
                );
            }
        }
        // Inside: filled from the lit neighbours; everywhere else lit.
        let (mut worst, mut sum) = (0.0f32, 0.0f64);
        for v in 0..128 {
            for u in 0..128 {
                let d = (at(u, v) - 1.0).abs();
                worst = worst.max(d);
                sum += d as f64;
            }
        }
        let mean = sum / (128.0 * 128.0);
        eprintln!("{name}: mean |E − 1| {mean:.5}, largest {worst:.4}");
        assert!(
            mean < 0.002 && worst < 0.04,
            "{name}: mean {mean}, largest {worst}"
        );
    }
}

#[test]
fn parts_merged_hold_the_whole_bakes_filled_lumels() {
    let dir = tempfile::tempdir().unwrap();
    let lights = format!("{}{}", sun(50.0, 30.0, [255; 3]), sky([80, 90, 110]));
    let scene = box_scene(dir.path(), "parts", 0.0, 6.0, &lights, "");
    let s = scene.to_str().unwrap();
    let whole = dir.path().join("whole.exr");
    run_ok(&[
        "bake",
        s,
        "-o",
        whole.to_str().unwrap(),
        "--backend",
        "cpu",
        "--quiet",
    ]);
    // Two bands split through the box: its covered lumels lie in both.
    let mut parts = Vec::new();
    for i in 0..2 {
        let p = dir.path().join(format!("part-{i}.exr"));
        let idx = i.to_string();
        run_ok(&[
            "bake",
            s,
            "-o",
            p.to_str().unwrap(),
            "--backend",
            "cpu",
            "--quiet",
            "--tiles",
            "2",
            "--tile-index",
            &idx,
        ]);
        parts.push(p.to_str().unwrap().to_string());
    }
    let merged = dir.path().join("merged.exr");
    let mut args = vec!["merge"];
    args.extend(parts.iter().map(String::as_str));
    args.extend(["-o", merged.to_str().unwrap()]);
    run_ok(&args);
    let (a, b) = (
        lumel::lightmap::files::read(&whole).unwrap(),
        lumel::lightmap::files::read(&merged).unwrap(),
    );
    assert_eq!(a.data, b.data, "the merge differs from the whole bake");
    // And the filled lumels are light, not the parts' marks.
    assert!(a.get(64, 64)[0] > 0.1, "{:?}", a.get(64, 64));
}

#[test]
fn a_half_buried_boxs_wall_is_lit_down_to_the_ground_line() {
    // A box 6 high sunk 3 into the ground, objects on; the sun from +x at 45°: its +x
    // wall holds cos 45° on every mapped texel, those the ground line crosses and those
    // wholly buried (filled from the wall above) alike. The patch mean would be
    // cos 45° times each texel's share above the ground, 0 for the buried ones.
    let dir = tempfile::tempdir().unwrap();
    let scene_path = box_scene(
        dir.path(),
        "buried",
        -3.0,
        6.0,
        &sun(45.0, 90.0, [255; 3]),
        "[bake]\nobjects = yes\ntexel = 0.5\n",
    );
    let scene = Scene::load(&scene_path).unwrap();
    let want = 45f32.to_radians().cos();
    for backend in test_backends() {
        let opts = BakeOptions {
            backend,
            ..BakeOptions::from_scene(&scene)
        };
        let out = bake_with_options(&scene, opts);
        let o = out.objects.expect("objects on");
        let covered = out.stats.covered_texels.expect("objects on");
        let (mut n, mut worst) = (0, 0.0f32);
        for t in 0..o.atlas.texel_count() {
            let pieces = o.atlas.texels.of(t);
            let facing_x = !pieces.is_empty()
                && pieces
                    .iter()
                    .all(|p| o.atlas.triangles[p.triangle as usize].normal.x > 0.99);
            if facing_x {
                n += 1;
                worst = worst.max((o.lightmap.data[t][0] - want).abs());
            }
        }
        eprintln!("{backend:?}: {n} texels on the lit wall, largest |E − cos 45°| {worst:.4}, {covered} covered");
        assert!(n >= 100, "{backend:?}: {n} texels on the wall");
        // Half the wall is buried: a quarter of the box's side texels at least.
        assert!(
            covered as usize >= n / 3,
            "{backend:?}: {covered} covered of {n}"
        );
        assert!(worst < 0.03, "{backend:?}: a wall texel off by {worst}");
        if backend == Backend::Cpu {
            assert_eq!(out.stats.covered_lumels, 225);
        }
    }
}

/// The renderer test's scene: a flat 16-unit terrain at 128² lumels, a gable house
/// (scenes/house.obj: walls 0.5 below its floor, so their foot is buried; its roof
/// meets the walls and itself at creases of 58° and 64°) turned 30°, objects on.
fn engine_scene(dir: &Path, name: &str, bake: &str) -> PathBuf {
    write_heightmap(&dir.join("flat.png"), 33, 33, |_, _| 0.0);
    let house = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/house.obj");
    std::fs::copy(house, dir.join("house.obj")).unwrap();
    let lights = format!(
        "{}{}",
        sun(40.0, 140.0, [255, 245, 225]),
        sky([80, 90, 110])
    );
    let mesh = "[mesh]\nname = house\nfile = house.obj\nx = 8\ny = 0\nz = 8\nyaw = 30\nscale = 4, 2.5, 3\n";
    write_scene(
        dir,
        name,
        "size = 16\nheight = 4\nheightmap = flat.png\nlightmapsize = 128\n",
        &format!("{lights}{mesh}[bake]\nobjects = yes\n{bake}"),
    )
}

/// One region of tests/tools/engine-view.py's report: its relative mean absolute error
/// and its mean's relative offset, engine against truth.
#[derive(Debug, Clone, Copy)]
struct Region {
    rel: f64,
    offset: f64,
}

/// Bakes `scene` with `backend` (and `env`), exports it and renders the engine view
/// and the truth with the sun at `pitch` (the bake's is 40°).
fn engine_view(scene: &Path, backend: &str, env: &[(&str, &str)], pitch: f64) -> [Region; 5] {
    let lm = scene.with_extension(format!("{backend}.exr"));
    let glb = scene.with_extension(format!("{backend}.glb"));
    let (s, l, g) = (
        scene.to_str().unwrap(),
        lm.to_str().unwrap(),
        glb.to_str().unwrap(),
    );
    let mut bake = lumel();
    bake.args(["bake", s, "-o", l, "--backend", backend, "--quiet"]);
    bake.envs(env.iter().copied());
    assert!(
        bake.output().unwrap().status.success(),
        "{backend}: the bake failed"
    );
    run_ok(&["export", s, "--lightmap", l, "-o", g, "--quiet"]);
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/tools/engine-view.py");
    let out = scene.with_extension(format!("{backend}-render"));
    let view = [
        "200",
        "150",
        "256",
        &pitch.to_string(),
        "140",
        "255",
        "245",
        "225",
        "80",
        "90",
        "110",
        // The export's albedos: the terrain's default and the meshes' (SPEC §9).
        "0.3",
        "0.5",
        "15",
        "4",
        "14",
        "8",
        "1",
        "8",
    ];
    let o = std::process::Command::new("blender")
        .args(["-b", "--python", script.to_str().unwrap(), "--", g])
        .arg(&out)
        .args(view)
        .output()
        .expect("blender runs");
    let log = String::from_utf8_lossy(&o.stdout);
    let line = log
        .lines()
        .find_map(|l| l.strip_prefix("LUMEL "))
        .unwrap_or_else(|| panic!("no report from blender: {log}"));
    let r: serde_json::Value = serde_json::from_str(line).unwrap();
    ["all", "crease", "interior", "rim", "foot"].map(|k| {
        let v = &r[k];
        let truth = v["truth"].as_f64().unwrap();
        assert!(v["pixels"].as_u64().unwrap() >= 200, "{k}: {v}");
        Region {
            rel: v["abs"].as_f64().unwrap() / truth,
            offset: v["engine"].as_f64().unwrap() / truth - 1.0,
        }
    })
}

/// Issue 43's bounds: creases no worse than twice the mesh interior, the ground and
/// the wall's foot within 5 % in mean, the whole picture within 2 %.
fn holds(what: &str, [all, crease, interior, rim, foot]: [Region; 5]) -> bool {
    eprintln!(
        "{what}: all {:.4}, crease {:.4} / interior {:.4} = {:.2}, rim {:+.4}, foot {:+.4}",
        all.rel,
        crease.rel,
        interior.rel,
        crease.rel / interior.rel,
        rim.offset,
        foot.offset
    );
    all.rel <= 0.02
        && crease.rel <= 2.0 * interior.rel
        && rim.offset.abs() <= 0.05
        && foot.offset.abs() <= 0.05
}

#[test]
fn the_engine_view_matches_a_path_traced_truth() {
    // Bake, `lumel export`, and Blender: the .glb's unlit materials rendered as an
    // engine shows them (bilinear filtering) beside Cycles' direct light on diffuse
    // surfaces of the same albedos, sun and sky (tests/tools/engine-view.py).
    if !tools_present(&["blender"], "apt-get install blender python3-numpy") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let scene = engine_scene(dir.path(), "house", "");
    let mut backends = vec!["cpu"];
    if have_device() {
        backends.push("vulkan");
    }
    for b in backends {
        let r = engine_view(&scene, b, &[], 40.0);
        assert!(holds(b, r), "{b}: {r:?}");
    }
    // Controls that must fail: the sun moved 5° after the bake; the old behaviour,
    // charts across creases and covered points counted.
    let moved = engine_view(&scene, "cpu", &[], 45.0);
    assert!(!holds("sun moved 5°", moved), "{moved:?}");
    let old = engine_scene(dir.path(), "old", "crease = 180\n");
    let r = engine_view(&old, "cpu", &[("LUMEL_PATCH_MEAN", "1")], 40.0);
    assert!(!holds("patch mean, crease 180", r), "{r:?}");
}
