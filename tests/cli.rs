//! The command line: bad input (SPEC §5), shipped scenes, formats, stats.

mod common;
use common::*;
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
    let good = "size = 10\nheightmap = ok.png";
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
            "expected 1 (ambient) or 2",
        ),
        (
            "point-light",
            format!("[terrain]\n{good}\n[light]\ntype = 3\n"),
            ":5:",
            "reserved",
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
    ];
    for (name, text, locus, expected) in cases {
        let scene = d.join(format!("{name}.ini"));
        std::fs::write(&scene, text).unwrap();
        let out_path = d.join(format!("{name}.png"));
        let out = run(&[
            "bake",
            scene.to_str().unwrap(),
            "-o",
            out_path.to_str().unwrap(),
            "--backend",
            "cpu",
        ]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {err}");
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
    for entry in std::fs::read_dir(scenes_dir()).unwrap() {
        let p = entry.unwrap().path();
        if p.extension().is_some_and(|e| e == "ini") {
            let name = p.file_stem().unwrap().to_string_lossy().to_string();
            let out = dir.path().join(format!("{name}.png"));
            let stats = dir.path().join(format!("{name}.json"));
            run_ok(&[
                "bake",
                p.to_str().unwrap(),
                "-o",
                out.to_str().unwrap(),
                "--backend",
                "cpu",
                "--stats",
                stats.to_str().unwrap(),
                "--quiet",
            ]);
            let lm = lumel::lightmap::files::read(&out).unwrap();
            assert_eq!((lm.width, lm.height), (256, 256), "{name}");
            // Shadows and light: not a constant image.
            let (lo, hi) = lm
                .data
                .iter()
                .fold((1.0f32, 0.0f32), |(a, b), p| (a.min(p[0]), b.max(p[0])));
            assert!(hi - lo > 0.3, "{name}: range {lo}..{hi}");
            let s: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
            assert_eq!(s["backend"], "cpu");
            assert_eq!(s["device"], serde_json::Value::Null);
            assert_eq!(s["lightmap"], serde_json::json!([256, 256]));
            assert!(s["rays"].as_u64().unwrap() > 256 * 256);
            let phases = s["phases_ms"].as_object().unwrap();
            for ph in ["load", "prepare", "trace", "blur", "write"] {
                assert!(phases[ph].as_f64().unwrap() >= 0.0, "{name}: {ph}");
            }
            let sum: f64 = phases.values().map(|v| v.as_f64().unwrap()).sum();
            assert!(sum <= s["total_ms"].as_f64().unwrap() + 1e-6);
            n += 1;
        }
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
        "size = 16\nheightmap = h.png",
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
