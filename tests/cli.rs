//! The command line: bad input (docs/scene-format.md), shipped scenes, formats, stats.

use crate::common::*;
use std::path::Path;

fn scenes_dir() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes")
}

/// Each bad scene must exit 2, name `file:line` (or the file) and what was expected,
/// and write no output.
#[test]
fn every_bad_input_class_exits_2_naming_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_heightmap(&d.join("ok.png"), 8, 8, |i, j| (i + j) as f64 / 14.0);
    write_heightmap(&d.join("tiny.png"), 1, 1, |_, _| 0.5);
    std::fs::write(d.join("garbage.png"), b"not a png at all").unwrap();
    std::fs::create_dir(d.join("folder.png")).unwrap();
    std::fs::write(d.join("badmat.png"), b"\x89PNG but truncated").unwrap();
    std::fs::copy(scenes_dir().join("house.obj"), d.join("house.obj")).unwrap();
    let good = "size = 10\nheightmap = ok.png";
    let sky = "[light]\ntype = 1\n";
    let cases: &[(&str, String, &str, &str)] = &[
        (
            "syntax",
            format!("[terrain]\n{good}\nthis is not ini\n"),
            ":4:",
            "key = value",
        ),
        (
            "header",
            format!("[terrain\n{good}\n"),
            ":1:",
            "section header",
        ),
        (
            "unknown-section",
            format!("[terrain]\n{good}\n[sun]\ntype = 2\n"),
            ":4:",
            "unknown section [sun]",
        ),
        (
            "bad-number",
            "[terrain]\nsize = ten\nheightmap = ok.png\n".into(),
            ":2:",
            "positive number",
        ),
        (
            "nan-size",
            "[terrain]\nsize = NaN\nheightmap = ok.png\n".into(),
            ":2:",
            "positive number",
        ),
        (
            "negative-size",
            "[terrain]\nsize = -5\nheightmap = ok.png\n".into(),
            ":2:",
            "positive number",
        ),
        (
            "negative-height",
            format!("[terrain]\n{good}\nheight = -1\n"),
            ":4:",
            "≥ 0",
        ),
        (
            "bad-lightmapsize",
            format!("[terrain]\n{good}\nlightmapsize = 0x5\n"),
            ":4:",
            "N or WxH",
        ),
        (
            "missing-heightmap",
            "[terrain]\nsize = 10\nheightmap = nope.png\n".into(),
            ":3:",
            "nope.png",
        ),
        (
            "unreadable-heightmap",
            "[terrain]\nsize = 10\nheightmap = garbage.png\n".into(),
            ":3:",
            "cannot read heightmap",
        ),
        (
            "folder-heightmap",
            "[terrain]\nsize = 10\nheightmap = folder.png\n".into(),
            ":3:",
            "not a file",
        ),
        (
            "tiny-heightmap",
            "[terrain]\nsize = 10\nheightmap = tiny.png\n".into(),
            ":3:",
            "at least 2x2",
        ),
        (
            "missing-material",
            format!("[terrain]\n{good}\nmaterial = gone.png\n"),
            ":4:",
            "gone.png",
        ),
        (
            "second-terrain",
            format!("[terrain]\n{good}\n[terrain]\n{good}\n"),
            ":4:",
            "second [terrain]",
        ),
        (
            "no-terrain",
            "[light]\ntype = 1\n".into(),
            "no-terrain.ini",
            "no [terrain]",
        ),
        (
            "light-type",
            format!("[terrain]\n{good}\n[light]\ntype = 9\n"),
            ":5:",
            "expected 1 (ambient), 2 (directional), 3 (point), 4 (sun path) or 5 (image sky)",
        ),
        (
            "point-light-range",
            format!("[terrain]\n{good}\n[light]\ntype = 3\ny = 5\nrange = -2\n"),
            ":7:",
            "`range = -2`: expected a positive number",
        ),
        (
            "colour",
            format!("[terrain]\n{good}\n[light]\ntype = 1\nred = 300\n"),
            ":6:",
            "0 to 255",
        ),
        (
            "direction",
            format!("[terrain]\n{good}\n[light]\ntype = 2\ndirection = 0, 0, 0\n"),
            ":6:",
            "non-zero",
        ),
        (
            "angle",
            format!("[terrain]\n{good}\n[light]\ntype = 2\npitch = inf\n"),
            ":6:",
            "angle",
        ),
        (
            "key-twice",
            format!("[terrain]\n{good}\nsize = 3\n"),
            ":4:",
            "given twice",
        ),
        (
            "skysamples",
            format!("[terrain]\n{good}\n[bake]\nskysamples = -1\n"),
            ":5:",
            "whole number",
        ),
        (
            "key-outside",
            format!("size = 3\n[terrain]\n{good}\n"),
            ":1:",
            "before any",
        ),
        (
            "mesh-file",
            format!("[terrain]\n{good}\n[mesh]\nfile = tree.obj\n"),
            ":5:",
            "tree.obj",
        ),
        (
            "no-size",
            format!("[terrain]\nheightmap = ok.png\n{sky}"),
            ":1:",
            "no `size`",
        ),
        (
            "no-heightmap",
            format!("[terrain]\nsize = 10\n{sky}"),
            ":1:",
            "no `heightmap`",
        ),
        (
            "light-without-type",
            format!("[terrain]\n{good}\n[light]\nred = 3\n"),
            ":4:",
            "no `type`",
        ),
        (
            "second-bake",
            format!("[terrain]\n{good}\n{sky}[bake]\nblur = 1\n[bake]\nblur = 2\n"),
            ":8:",
            "second [bake]",
        ),
        (
            "undecodable-material",
            format!("[terrain]\n{good}\nmaterial = badmat.png\n{sky}"),
            ":4:",
            "badmat.png: Format error decoding Png: Invalid PNG signature.; expected an image",
        ),
        (
            "mesh-scale-zero",
            format!("[terrain]\n{good}\n{sky}[mesh]\nfile = house.obj\nscale = 0\n"),
            ":8:",
            "positive scale",
        ),
        (
            "mesh-scale-negative",
            format!("[terrain]\n{good}\n{sky}[mesh]\nfile = house.obj\nscale = 1, -1, 1\n"),
            ":8:",
            "positive scale",
        ),
        (
            "mesh-scale-two",
            format!("[terrain]\n{good}\n{sky}[mesh]\nfile = house.obj\nscale = 1, 2\n"),
            ":8:",
            "s or sx, sy, sz",
        ),
        (
            "mesh-without-file",
            format!("[terrain]\n{good}\n{sky}[mesh]\nscale = 1\n"),
            ":6:",
            "no `file`",
        ),
        (
            "direction-two",
            format!("[terrain]\n{good}\n[light]\ntype = 2\ndirection = 1, -1\n"),
            ":6:",
            "three numbers",
        ),
    ];
    for (name, text, locus, expected) in cases {
        let scene = d.join(format!("{name}.ini"));
        std::fs::write(&scene, text).unwrap();
        let out_path = d.join(format!("{name}.png"));
        let err = bake_refused(&scene, &out_path, name);
        assert!(
            err.contains(&format!("{name}.ini")),
            "{name}: no file name in {err}"
        );
        assert!(err.contains(locus), "{name}: no `{locus}` in {err}");
        assert!(err.contains(expected), "{name}: no `{expected}` in {err}");
        assert!(!out_path.exists(), "{name}: output written");
        assert!(!err.contains("panicked"), "{name}: {err}");
    }
}

#[test]
fn a_scene_without_lights_bakes_black_with_a_warning() {
    let dir = tempfile::tempdir().unwrap();
    write_heightmap(&dir.path().join("h.png"), 8, 8, |i, j| {
        (i * j) as f64 / 49.0
    });
    let scene = write_scene(dir.path(), "dark", "size = 10\nheightmap = h.png", "");
    let out = dir.path().join("dark.exr");
    let o = run_ok(&[
        "bake",
        scene.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
        "--size",
        "8",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("dark.ini: no [light] section"), "{err}");
    let lm = lumel::lightmap::files::read(&out).unwrap();
    assert!(lm.data.iter().flatten().all(|&v| v == 0.0));
}

#[test]
fn unknown_key_is_a_warning_with_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    write_heightmap(&dir.path().join("ok.png"), 4, 4, |_, _| 0.0);
    let scene = write_scene(
        dir.path(),
        "warn",
        "size = 10\nheightmap = ok.png\nshinyness = 3",
        &sky([255; 3]),
    );
    let out = dir.path().join("warn.png");
    let o = run_ok(&[
        "bake",
        scene.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--size",
        "4",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("warn.ini:4: unknown key `shinyness`"), "{err}");
    assert!(out.exists());
}

#[test]
fn usage_errors_exit_2_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    write_heightmap(&dir.path().join("ok.png"), 4, 4, |_, _| 0.0);
    let scene = write_scene(dir.path(), "s", "size = 10\nheightmap = ok.png", "");
    let s = scene.to_str().unwrap();
    // No -o and no `lightmap` key.
    assert_eq!(run(&["bake", s]).status.code(), Some(2));
    // A missing output folder.
    let o = run(&[
        "bake",
        s,
        "-o",
        dir.path().join("no/such/dir/x.png").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    // Bad flag values.
    for bad in [
        ["--size", "0"],
        ["--size", "12x"],
        ["--blur", "-1"],
        ["--format", "jpg"],
        ["--sky-samples", "x"],
    ] {
        let out = dir.path().join("x.png");
        let o = run(&["bake", s, "-o", out.to_str().unwrap(), bad[0], bad[1]]);
        assert_eq!(o.status.code(), Some(2), "{bad:?}");
        assert!(!out.exists());
    }
    // An output extension that names no format, without --format.
    let jpg = dir.path().join("x.jpg");
    let o = run(&["bake", s, "-o", jpg.to_str().unwrap(), "--size", "4"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--format"));
    assert!(!jpg.exists());
    run_ok(&[
        "bake",
        s,
        "-o",
        jpg.to_str().unwrap(),
        "--size",
        "4",
        "--format",
        "png8",
        "-q",
    ]);
    assert!(jpg.exists());
    // A scene file that does not exist.
    let o = run(&[
        "bake",
        dir.path().join("none.ini").to_str().unwrap(),
        "-o",
        dir.path().join("x.png").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("none.ini"));
}

#[test]
fn every_shipped_scene_bakes_with_stats() {
    let dir = tempfile::tempdir().unwrap();
    let mut n = 0;
    for p in light_scenes() {
        let name = p.file_stem().unwrap().to_string_lossy().to_string();
        // GIS outputs (svf, insolation in Wh/m²) as float TIFFs, the rest as PNG.
        let gis = lumel::scene::Scene::load(&p).unwrap().bake.output.is_some();
        let out = dir
            .path()
            .join(format!("{name}.{}", if gis { "tif" } else { "png" }));
        let stats = dir.path().join(format!("{name}.json"));
        run_ok(&[
            "bake",
            p.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--backend",
            "cpu",
            // The default size with the cheapest quality: what is checked here is
            // the size, the output and the stats; the bounds are tests/quality.rs's.
            "--quality",
            "draft",
            "--stats",
            stats.to_str().unwrap(),
            "--quiet",
        ]);
        let lm = lumel::lightmap::files::read(&out).unwrap();
        // 256 along the longer side, the other in proportion (jacksboro: 242 × 256).
        assert_eq!(lm.width.max(lm.height), 256, "{name}");
        // Shadows and light: not a constant image.
        let (lo, hi) = lm
            .data
            .iter()
            .fold((f32::MAX, 0.0f32), |(a, b), p| (a.min(p[0]), b.max(p[0])));
        // Relative to the largest lumel (insolation is in Wh/m²: jacksboro's June
        // day spans 5400..7100); an svf of real relief spans 0.7..0.99.
        assert!((hi - lo) / hi.max(1.0) > 0.2, "{name}: range {lo}..{hi}");
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
        assert_eq!(s["backend"], "cpu");
        assert_eq!(s["device"], serde_json::Value::Null);
        assert_eq!(s["lightmap"], serde_json::json!([lm.width, lm.height]));
        // Rays, or for a sky alone (the svf) horizon walks.
        let work = s["rays"].as_u64().unwrap() + s["horizon_walks"].as_u64().unwrap_or(0);
        assert!(work > 256 * 256, "{name}: {work}");
        let phases = s["phases_ms"].as_object().unwrap();
        for ph in ["load", "prepare", "trace", "blur", "write"] {
            assert!(phases[ph].as_f64().unwrap() >= 0.0, "{name}: {ph}");
        }
        let sum: f64 = phases.values().map(|v| v.as_f64().unwrap()).sum();
        assert!(sum <= s["total_ms"].as_f64().unwrap() + 1e-6);
        n += 1;
    }
    assert!(n >= 3, "only {n} scenes");
}

#[test]
fn exr_and_png16_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let scene = scenes_dir().join("hills.ini");
    let s = scene.to_str().unwrap();
    let exr = dir.path().join("a.exr");
    let p16 = dir.path().join("a.png");
    let p8 = dir.path().join("b.png");
    for (out, fmt) in [(&exr, "exr"), (&p16, "png16"), (&p8, "png8")] {
        run_ok(&[
            "bake",
            s,
            "-o",
            out.to_str().unwrap(),
            "--format",
            fmt,
            "--size",
            "64",
            "--backend",
            "cpu",
            "--quality",
            "draft",
            "-q",
        ]);
    }
    let (e, a, b) = (
        lumel::lightmap::files::read(&exr).unwrap(),
        lumel::lightmap::files::read(&p16).unwrap(),
        lumel::lightmap::files::read(&p8).unwrap(),
    );
    let mut over_one = 0;
    for ((x, y), z) in e.data.iter().zip(&a.data).zip(&b.data) {
        for c in 0..3 {
            let clamped = x[c].clamp(0.0, 1.0);
            assert!(
                (clamped - y[c]).abs() <= 0.5 / 65535.0 + 1e-7,
                "png16 {} vs exr {}",
                y[c],
                x[c]
            );
            assert!(
                (clamped - z[c]).abs() <= 0.5 / 255.0 + 1e-7,
                "png8 {} vs exr {}",
                z[c],
                x[c]
            );
            over_one += (x[c] > 1.0) as u32;
        }
    }
    // EXR keeps values above 1 (sky + sun exceed full scale on lit slopes).
    assert!(over_one > 0, "no unclamped values in the EXR");
}

#[test]
fn blur_flag_smooths_and_keeps_the_mean() {
    let scene = scenes_dir().join("terraces.ini");
    let sharp = bake_exr(&scene, &["--backend", "cpu", "--size", "64"]);
    let soft = bake_exr(&scene, &["--backend", "cpu", "--size", "64", "--blur", "2"]);
    let tv = |l: &lumel::lightmap::Lightmap| -> f32 {
        (1..64)
            .flat_map(|v| (1..64).map(move |u| (u, v)))
            .map(|(u, v)| (l.get(u, v)[0] - l.get(u - 1, v)[0]).abs())
            .sum()
    };
    assert!(tv(&soft) < 0.5 * tv(&sharp));
    let mean = |l: &lumel::lightmap::Lightmap| {
        l.data.iter().map(|p| p[0] as f64).sum::<f64>() / l.data.len() as f64
    };
    assert!((mean(&soft) - mean(&sharp)).abs() < 0.01);
}

#[test]
fn generate_is_deterministic_and_its_scene_bakes() {
    let dir = tempfile::tempdir().unwrap();
    let h1 = dir.path().join("g1.png");
    let h2 = dir.path().join("g2.png");
    let scene = dir.path().join("g.ini");
    run_ok(&[
        "generate",
        "-o",
        h1.to_str().unwrap(),
        "--size",
        "64",
        "--seed",
        "5",
        "--scene",
        scene.to_str().unwrap(),
    ]);
    run_ok(&[
        "generate",
        "-o",
        h2.to_str().unwrap(),
        "--size",
        "64",
        "--seed",
        "5",
    ]);
    assert_eq!(std::fs::read(&h1).unwrap(), std::fs::read(&h2).unwrap());
    let img = image::open(&h1).unwrap();
    assert!(matches!(img, image::DynamicImage::ImageLuma16(_)));
    assert_eq!((img.width(), img.height()), (64, 64));
    let lm = bake_exr(&scene, &["--backend", "cpu", "--size", "32"]);
    assert_eq!(lm.width, 32);
    let h3 = dir.path().join("g3.png");
    run_ok(&[
        "generate",
        "-o",
        h3.to_str().unwrap(),
        "--size",
        "64",
        "--seed",
        "6",
    ]);
    assert_ne!(std::fs::read(&h1).unwrap(), std::fs::read(&h3).unwrap());
}

#[test]
fn flags_the_chosen_backend_does_not_use_are_warned_about() {
    let dir = tempfile::tempdir().unwrap();
    write_heightmap(&dir.path().join("h.png"), 9, 9, |i, _| i as f64 / 8.0);
    let scene = write_scene(
        dir.path(),
        "w",
        "size = 16\nheightmap = h.png\nlightmapsize = 16",
        &(sky([80, 90, 100]) + &sun(40.0, 0.0, [250, 240, 200])),
    );
    let out = dir.path().join("o.exr");
    let (sc, o) = (scene.to_str().unwrap(), out.to_str().unwrap());
    let r = run_ok(&["bake", sc, "-o", o, "--backend", "cpu", "--passes", "2"]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("--passes applies to the vulkan baker"),
        "{err}"
    );
    // Negative control: the cpu's own flag draws no warning.
    let r = run_ok(&[
        "bake",
        sc,
        "-o",
        o,
        "--backend",
        "cpu",
        "--supersample",
        "2",
    ]);
    assert!(!String::from_utf8_lossy(&r.stderr).contains("warning"));
    if have_device() {
        let r = run_ok(&[
            "bake",
            sc,
            "-o",
            o,
            "--backend",
            "vulkan",
            "--supersample",
            "2",
        ]);
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(err.contains("applies to the cpu baker"), "{err}");
    }
}

/// Bakes `scene` with the cpu and `extra` flags; returns the stats and the EXR's bytes.
fn bake_with_stats(scene: &Path, extra: &[&str]) -> (serde_json::Value, Vec<u8>) {
    let dir = tempfile::tempdir().unwrap();
    let (out, stats) = (dir.path().join("l.exr"), dir.path().join("s.json"));
    let mut args = vec![
        "bake",
        scene.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--stats",
        stats.to_str().unwrap(),
        "--backend",
        "cpu",
        "-q",
    ];
    args.extend_from_slice(extra);
    run_ok(&args);
    let s = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    (s, std::fs::read(&out).unwrap())
}

#[test]
fn bake_section_sets_the_defaults_and_flags_win() {
    let dir = tempfile::tempdir().unwrap();
    write_heightmap(&dir.path().join("h.png"), 17, 17, |i, j| {
        ((i as f64 * 0.7).sin() * (j as f64 * 0.5).cos() + 1.0) / 2.0
    });
    let terrain = "size = 50\nheightmap = h.png\nheight = 10\nlightmapsize = 12";
    let lights = sky([80, 90, 100]) + &sun(40.0, 30.0, [200, 150, 100]);
    let section = "[bake]\nskysamples = 8\nsupersample = 2\nquality = draft\nblur = 1.5\n";
    let with = write_scene(dir.path(), "with", terrain, &(lights.clone() + section));
    let (s, bytes) = bake_with_stats(&with, &[]);
    assert_eq!(s["sky_samples"], 8);
    assert_eq!(s["supersample"], 2);
    assert_eq!(s["quality"], "draft");
    // The same settings given as flags on a scene without [bake]: the same bytes.
    let without = write_scene(dir.path(), "without", terrain, &lights);
    let flags = [
        "--sky-samples",
        "8",
        "--supersample",
        "2",
        "--quality",
        "draft",
        "--blur",
        "1.5",
    ];
    let (_, same) = bake_with_stats(&without, &flags);
    assert_eq!(bytes, same, "[bake] keys and flags must mean the same");
    // Flags win over [bake].
    let over = [
        "--sky-samples",
        "4",
        "--supersample",
        "3",
        "--quality",
        "high",
        "--blur",
        "0",
    ];
    let (s, won) = bake_with_stats(&with, &over);
    assert_eq!(s["sky_samples"], 4);
    assert_eq!(s["supersample"], 3);
    assert_eq!(s["quality"], "high");
    let (_, plain) = bake_with_stats(&without, &over);
    assert_eq!(won, plain);
    assert_ne!(
        won, bytes,
        "negative control: other settings change the lightmap"
    );
}

#[test]
fn seed_repeats_exactly_changes_relief_and_leaves_flat_ground_exact() {
    let dir = tempfile::tempdir().unwrap();
    let hills = scenes_dir().join("hills.ini");
    let text = std::fs::read_to_string(&hills).unwrap();
    let hm = scenes_dir().join("hills.png");
    let seeded = |name: &str, seed: u64| {
        let t = text
            .lines()
            .map(|l| match l.split_once('=') {
                Some((k, _)) if k.trim() == "heightmap" => format!("heightmap = {}", hm.display()),
                Some((k, v)) if k.trim() == "material" => {
                    format!("material = {}", scenes_dir().join(v.trim()).display())
                }
                _ => l.to_string(),
            })
            .collect::<Vec<_>>()
            .join("\n");
        let p = dir.path().join(format!("{name}.ini"));
        std::fs::write(&p, format!("{t}\n[bake]\nseed = {seed}\n")).unwrap();
        p
    };
    // The copies name the shipped heightmap by its absolute path.
    // `--supersample 4`: a fixed sky set otherwise takes plain sampling at the cells a
    // lumel spans (96×96 here, 14 s a bake); the seed turns the set either way.
    let size = [
        "--size",
        "48",
        "--sky-samples",
        "8",
        "--supersample",
        "4",
        "--allow-outside",
    ];
    let (_, a) = bake_with_stats(&seeded("a", 1), &size);
    let (_, b) = bake_with_stats(&seeded("b", 1), &size);
    let (_, c) = bake_with_stats(&seeded("c", 2), &size);
    assert_eq!(a, b, "same seed, same bytes");
    assert_ne!(a, c, "another seed turns the sky set over the hills");
    // On flat ground every rotation of the sky set sees the whole sky: exact.
    write_heightmap(&dir.path().join("flat.png"), 9, 9, |_, _| 0.5);
    let lights = sky([60, 90, 120]) + &sun(35.0, 10.0, [250, 200, 150]);
    let flat = write_scene(
        dir.path(),
        "flat",
        "size = 40\nheightmap = flat.png\nheight = 5\nlightmapsize = 10",
        &(lights + "[bake]\nseed = 7\n"),
    );
    let lm = bake_exr(&flat, &["--backend", "cpu", "--sky-samples", "8"]);
    let e = 35f64.to_radians().sin();
    for (c, (a, s)) in [(60.0, 250.0), (90.0, 200.0), (120.0, 150.0)]
        .iter()
        .enumerate()
    {
        let want = (a + s * e) / 255.0;
        assert!(lm.data.iter().all(|p| (p[c] as f64 - want).abs() < 1e-4));
    }
}

#[test]
fn sigint_and_sigterm_leave_nothing_and_exit_128_plus_the_signal() {
    let dir = tempfile::tempdir().unwrap();
    let scene = scenes_dir().join("forest.ini");
    for (sig, code) in [("INT", 130), ("TERM", 143)] {
        let out = dir.path().join(format!("{sig}.exr"));
        let mut child = lumel()
            .args(["bake", scene.to_str().unwrap(), "-o", out.to_str().unwrap()])
            .args([
                "--backend",
                "cpu",
                "--quality",
                "high",
                "--size",
                "512",
                "-q",
            ])
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(std::time::Duration::from_millis(1500));
        let killed = std::process::Command::new("kill")
            .args([format!("-{sig}"), child.id().to_string()])
            .status()
            .unwrap();
        assert!(killed.success());
        let status = child.wait().unwrap();
        assert_eq!(status.code(), Some(code), "SIG{sig}");
        let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert!(left.is_empty(), "SIG{sig} left {left:?}");
    }
}

#[test]
fn a_full_disk_exits_1_and_leaves_nothing() {
    // A 64 KiB tmpfs (needs root; skipped with a note elsewhere) and a 768 KiB EXR.
    let dir = tempfile::tempdir().unwrap();
    let mnt = dir.path().join("small");
    std::fs::create_dir(&mnt).unwrap();
    let mounted = std::process::Command::new("mount")
        .args([
            "-t",
            "tmpfs",
            "-o",
            "size=64k",
            "tmpfs",
            mnt.to_str().unwrap(),
        ])
        .stderr(std::process::Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !mounted {
        eprintln!("skipping: cannot mount a small tmpfs here (needs root)");
        return;
    }
    let out = mnt.join("full.exr");
    let scene = scenes_dir().join("hills.ini");
    let r = run(&[
        "bake",
        scene.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
        "--quality",
        "draft",
        "--size",
        "256",
        "-q",
    ]);
    let left: Vec<_> = std::fs::read_dir(&mnt).unwrap().collect();
    let _ = std::process::Command::new("umount").arg(&mnt).status();
    assert_eq!(
        r.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&r.stderr)
    );
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(err.contains("No space left on device"), "{err}");
    assert_eq!(err.matches("No space left").count(), 1, "said once: {err}");
    assert!(left.is_empty(), "left {left:?}");
}

#[test]
fn a_bake_that_cannot_fit_is_refused_before_it_starts() {
    let dir = tempfile::tempdir().unwrap();
    let scene = scenes_dir().join("hills.ini");
    let out = dir.path().join("big.exr");
    let mut backends = vec![("cpu", "LUMEL_MEMORY_LIMIT", "host")];
    if have_device() {
        backends.push(("vulkan", "LUMEL_DEVICE_MEMORY_LIMIT", "device"));
    }
    for (backend, var, what) in backends {
        let r = lumel()
            .args(["bake", scene.to_str().unwrap(), "-o", out.to_str().unwrap()])
            .args(["--backend", backend, "--size", "2048", "-q"])
            .env(var, "16M")
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{backend}: {err}");
        assert!(
            err.contains(&format!("MiB of {what} memory and 16 MiB is available"))
                && err.contains("lower --size"),
            "{backend}: {err}"
        );
        assert!(!out.exists());
    }
    // Negative control: the same bake under a limit it fits.
    let r = lumel()
        .args(["bake", scene.to_str().unwrap(), "-o", out.to_str().unwrap()])
        .args([
            "--backend",
            "cpu",
            "--size",
            "16",
            "--quality",
            "draft",
            "-q",
        ])
        .env("LUMEL_MEMORY_LIMIT", "16M")
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
}

/// docs/faults.md, "Memory": the estimate a bake is checked against counts the object
/// atlas (here most of the bake: the village's houses at a texel of 0.15, about 280 000
/// atlas texels, over a 32² lightmap). Its share must be within 0.5–3× of what the
/// atlas adds to the process's peak, and a limit between the bake's estimates with and
/// without objects refuses the one and lets the other run.
#[test]
fn the_memory_estimate_counts_the_object_atlas() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("village.ini");
    let text = std::fs::read_to_string(scenes_dir().join("village.ini")).unwrap();
    std::fs::write(
        &scene,
        text.replace("objects = yes", "objects = yes\ntexel = 0.15"),
    )
    .unwrap();
    for f in ["village.png", "village-material.png", "house.obj"] {
        std::fs::copy(scenes_dir().join(f), dir.path().join(f)).unwrap();
    }
    let out = dir.path().join("v.exr");
    let base = [
        "--backend",
        "cpu",
        "--size",
        "32",
        "--quality",
        "draft",
        "-q",
    ];
    let stats = |objects: &str| {
        let s = dir.path().join(format!("{objects}.json"));
        let mut a = vec!["bake", scene.to_str().unwrap(), "-o", out.to_str().unwrap()];
        a.extend_from_slice(&base);
        a.extend_from_slice(&[objects, "--stats", s.to_str().unwrap()]);
        run_ok(&a);
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&s).unwrap()).unwrap();
        let m = &v["memory"];
        let n = |k: &str| m[k].as_u64().unwrap_or_else(|| panic!("{k}: {m}")) as f64;
        (n("estimated_host_bytes"), n("peak_host_bytes"), v)
    };
    let (est_on, peak_on, on) = stats("--objects");
    let (est_off, peak_off, _) = stats("--no-objects");
    let atlas = &on["objects"]["atlas"];
    let texels = atlas[0].as_f64().unwrap() * atlas[1].as_f64().unwrap();
    let (est, peak) = (est_on - est_off, peak_on - peak_off);
    eprintln!("atlas {texels} texels: estimated {est:.0} bytes more, peak {peak:.0} more");
    assert!(texels > 2.5e5, "the atlas is not most of the bake: {atlas}");
    assert!(
        est >= 0.5 * peak && est <= 3.0 * peak,
        "the atlas's estimate {est:.0} against its {peak:.0} bytes of peak"
    );
    // Refused between the two estimates (exit 2, nothing written); the terrain alone
    // runs under the same limit.
    let limit = format!("{}", ((est_on + est_off) / 2.0) as u64);
    let _ = std::fs::remove_file(&out);
    let mut a = vec!["bake", scene.to_str().unwrap(), "-o", out.to_str().unwrap()];
    a.extend_from_slice(&base);
    let r = lumel()
        .args(&a)
        .env("LUMEL_MEMORY_LIMIT", &limit)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(err.contains("of host memory"), "{err}");
    assert!(!out.exists());
    let r = lumel()
        .args(&a)
        .arg("--no-objects")
        .env("LUMEL_MEMORY_LIMIT", &limit)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
}

#[test]
fn a_vulkan_fault_mid_bake_exits_1_naming_the_stage_and_writes_nothing() {
    if !have_device() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let scene = scenes_dir().join("terraces.ini");
    for (fault, stage, says) in [
        ("prepare:oom", "prepare", "out of memory"),
        ("light pass:lost", "light pass", "device lost"),
        ("sky:oom", "sky", "out of memory"),
        ("read-back:lost", "read-back", "device lost"),
    ] {
        let out = dir.path().join("x.exr");
        let r = lumel()
            .args(["bake", scene.to_str().unwrap(), "-o", out.to_str().unwrap()])
            .args(["--backend", "vulkan", "--size", "32", "-q"])
            .env("LUMEL_FAULT", fault)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(1), "{fault}: {err}");
        assert!(
            err.contains(&format!("baking: {stage}: ")) && err.contains(says),
            "{fault}: {err}"
        );
        assert_eq!(err.matches("injected").count(), 1, "said once: {err}");
        let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert!(left.is_empty(), "{fault} left {left:?}");
    }
}
