//! The Vulkan texel-mapping baker on whatever device is there (lavapipe in CI), with
//! the validation layer on: against the cpu baker (docs/quality.md), against analytic answers,
//! gpu reduction against readback, and its failure modes.
//!
//! Outside CI, with no Vulkan device, each test prints why and returns; with `CI=true`
//! a missing device is a failure.

use crate::common::*;
use lumel::tools::compare::{compare, AGREEMENT_MAE, AGREEMENT_P99};
use std::path::{Path, PathBuf};

fn scenes() -> Vec<PathBuf> {
    let v = light_scenes();
    assert!(v.len() >= 3);
    v
}

#[test]
fn gpu_and_readback_reductions_give_identical_lightmaps() {
    if !have_device() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let mut atlases = 0;
    for scene in scenes() {
        let name = scene.file_stem().unwrap().to_string_lossy().to_string();
        let a = dir.path().join(format!("{name}-gpu.exr"));
        let b = dir.path().join(format!("{name}-readback.exr"));
        // At draft: the reductions count the same frames whatever the quality (it sets
        // only their number and size; tests/quality.rs bakes every scene at 256²).
        // Without bounces, so that the bytes read back are the frames' alone (the
        // bounces' readback is tests/bounces.rs's `gpu_and_readback_…_bounces`).
        let flags = |reduce| {
            let f = ["--reduce", reduce, "--size", "64", "--quality", "draft"];
            [&f[..], &["--bounces", "0"]].concat()
        };
        let (_, sa) = bake_vulkan(&scene, &a, &flags("gpu"));
        let (_, sb) = bake_vulkan(&scene, &b, &flags("readback"));
        assert_eq!(
            std::fs::read(&a).unwrap(),
            std::fs::read(&b).unwrap(),
            "{name}: lightmaps differ"
        );
        assert_eq!(sa["pixels"], sb["pixels"], "{name}");
        assert_eq!(sa["reduce"], "gpu");
        assert_eq!(sb["reduce"], "readback");
        // The shipped scenes with objects on: their atlases are identical too.
        let atlas = sa["objects"]["atlas"].as_array().map(|s| {
            let (pa, pb) = (
                lumel::bake::objects::paths(&a).0,
                lumel::bake::objects::paths(&b).0,
            );
            assert_eq!(
                std::fs::read(pa).unwrap(),
                std::fs::read(pb).unwrap(),
                "{name}: atlases differ"
            );
            s[0].as_u64().unwrap() * s[1].as_u64().unwrap()
        });
        // Only the lightmap (and the atlas) comes back with --reduce gpu; every frame
        // with readback.
        atlases += atlas.is_some() as u32;
        let lm_bytes = (64 * 64 + atlas.unwrap_or(0)) * 12;
        assert_eq!(sa["bytes_read_back"], lm_bytes);
        let rb = sb["bytes_read_back"].as_u64().unwrap();
        // (A scene without suns, lamps or meshes draws nothing: its sky is the
        // horizons on the device, canyon-dusk's.)
        let drawn = sb["directions"].as_u64().unwrap() > 0;
        assert!(
            !drawn || rb >= 10 * lm_bytes,
            "{name}: readback moved only {rb} bytes"
        );
        assert_eq!(rb, sb["pixels"].as_u64().unwrap() * 4 + lm_bytes);
        for ph in ["prepare", "render", "transfer", "evaluate"] {
            assert!(sa["phases_ms"][ph].as_f64().unwrap() >= 0.0, "{name}: {ph}");
        }
    }
    assert_eq!(
        atlases, 3,
        "forest, village and village-night have objects on"
    );
}

// docs/quality.md on every shipped scene, with its 3° negative control: tests/quality.rs.

#[test]
fn flat_terrain_is_within_001_of_the_analytic_value() {
    if !have_device() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    write_heightmap(&dir.path().join("flat.png"), 33, 33, |_, _| 0.25);
    let (ca, cs) = ([60u8, 90, 120], [250u8, 200, 150]);
    for (pitch, yaw, k) in [(30.0, 10.0, "32"), (70.0, 200.0, "0"), (12.0, -75.0, "8")] {
        let scene = write_scene(
            dir.path(),
            &format!("flat{k}"),
            "size = 64\nheightmap = flat.png\nheight = 20\nlightmapsize = 48x40",
            &(sky(ca) + &sun(pitch, yaw, cs)),
        );
        let out = dir.path().join(format!("flat{k}.exr"));
        let (lm, s) = bake_vulkan(&scene, &out, &["--sky-samples", k]);
        assert_eq!(s["lightmap"], serde_json::json!([48, 40]));
        let e = pitch.to_radians().sin();
        let mut worst = 0.0f64;
        for c in 0..3 {
            let want = (ca[c] as f64 + cs[c] as f64 * e) / 255.0;
            for p in &lm.data {
                worst = worst.max((p[c] as f64 - want).abs());
            }
        }
        assert!(worst <= 0.01, "pitch {pitch} K {k}: worst |Δ| {worst}");
    }
}

#[test]
fn tiled_light_views_match_a_single_tile() {
    if !have_device() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/terraces.ini");
    let (one, s1) = bake_vulkan(
        &scene,
        &dir.path().join("one.exr"),
        &["--size", "64", "--sky-samples", "8"],
    );
    let (tiled, s2) = bake_vulkan(
        &scene,
        &dir.path().join("tiled.exr"),
        &["--size", "64", "--sky-samples", "8", "--tile-max", "100"],
    );
    assert_eq!(s1["tiles"], 1);
    assert!(s2["tiles"].as_u64().unwrap() >= 9, "{s2}");
    let m = compare(&one, &tiled, "one", "tiled").unwrap();
    assert!(m.all.mae < 1e-4 && m.all.max < 0.02, "{m:?}");
}

#[test]
fn device_selection_and_failures_exit_with_the_spec_status() {
    if !have_device() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/hills.ini");
    let s = scene.to_str().unwrap();
    let out = dir.path().join("x.png");
    let o = out.to_str().unwrap();
    // A device that does not exist: exit 2, the list of devices, no output.
    let r = run(&[
        "bake",
        s,
        "-o",
        o,
        "--backend",
        "vulkan",
        "--device",
        "no-such-gpu",
        "--size",
        "16",
    ]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(
        err.contains("no Vulkan device matches `no-such-gpu`") && err.contains("0: "),
        "{err}"
    );
    assert!(!out.exists());
    let r = run(&[
        "bake",
        s,
        "-o",
        o,
        "--backend",
        "vulkan",
        "--device",
        "99",
        "--size",
        "16",
    ]);
    assert_eq!(r.status.code(), Some(2));
    // By index and by name.
    run_ok(&[
        "bake",
        s,
        "-o",
        o,
        "--backend",
        "vulkan",
        "--device",
        "0",
        "--size",
        "16",
        "-q",
    ]);
    let devs = lumel::gpu::list_devices().unwrap();
    let name = devs[0].name.split_whitespace().next().unwrap();
    run_ok(&[
        "bake",
        s,
        "-o",
        o,
        "--backend",
        "vulkan",
        "--device",
        name,
        "--size",
        "16",
        "-q",
    ]);
    // No driver (the loader finds no ICD): vulkan exits 1 naming the package, auto
    // falls back to cpu with one line saying why.
    std::fs::remove_file(&out).unwrap();
    let nodev = |args: &[&str]| {
        lumel()
            .args(args)
            .env("VK_ICD_FILENAMES", "/nonexistent.json")
            .env("VK_DRIVER_FILES", "/nonexistent.json")
            .output()
            .unwrap()
    };
    let r = nodev(&["bake", s, "-o", o, "--backend", "vulkan", "--size", "16"]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "{err}");
    assert!(err.contains("mesa-vulkan-drivers"), "{err}");
    assert!(!out.exists());
    let r = nodev(&["bake", s, "-o", o, "--size", "16"]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(r.status.success(), "{err}");
    assert!(err.contains("using the cpu baker"), "{err}");
    // With a (software) device, auto predicts both bakers and says which runs.
    let r = run_ok(&["bake", s, "-o", o, "--size", "16"]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        (err.contains("auto: vulkan baker") || err.contains("auto: cpu baker"))
            && err.contains("is a software device; predicted"),
        "{err}"
    );
    // `lumel devices` lists what the library sees.
    let r = run_ok(&["devices"]);
    let text = String::from_utf8_lossy(&r.stdout);
    assert!(
        text.contains(&devs[0].name) && text.contains("maxImageDimension2D"),
        "{text}"
    );
}

#[test]
fn vulkan_output_is_deterministic() {
    if !have_device() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/canyon.ini");
    let a = dir.path().join("a.exr");
    let b = dir.path().join("b.exr");
    // Without canyon's two bounces: their thread counts are tests/bounces.rs's (at
    // draft, both bakers); with them this test was 55 s.
    bake_vulkan(&scene, &a, &["--size", "96", "--bounces", "0"]);
    // A different host thread count and lavapipe thread count: same bytes.
    let o = lumel()
        .args([
            "bake",
            scene.to_str().unwrap(),
            "-o",
            b.to_str().unwrap(),
            "--backend",
            "vulkan",
            "--size",
            "96",
            "--bounces",
            "0",
            "--quiet",
            "--threads",
            "1",
        ])
        .env("LP_NUM_THREADS", "1")
        .output()
        .unwrap();
    assert!(o.status.success());
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
}

#[test]
fn a_4096_lightmap_bakes_in_tiles_without_validation_messages() {
    if !have_device() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/terraces.ini");
    // Coarse settings keep lavapipe's work small: the point is sizes and limits
    // (tiles, 64 MiB storage planes, more than 65 535 workgroups).
    let flags = [
        "--sky-samples",
        "0",
        "--passes",
        "1",
        "--pixels-per-lumel",
        "1",
    ];
    let mut big_flags = vec!["--size", "4096"];
    big_flags.extend_from_slice(&flags);
    let (big, s) = bake_vulkan(&scene, &dir.path().join("big.exr"), &big_flags);
    assert_eq!(s["lightmap"], serde_json::json!([4096, 4096]));
    assert!(s["tiles"].as_u64().unwrap() > 1, "{s}");
    assert_eq!(s["bytes_read_back"], 4096u64 * 4096 * 12);
    let small_path = dir.path().join("small.exr");
    run_ok(&[
        "bake",
        scene.to_str().unwrap(),
        "-o",
        small_path.to_str().unwrap(),
        "--backend",
        "cpu",
        "--size",
        "256",
        "--sky-samples",
        "0",
        "--supersample",
        "4",
        "--quiet",
    ]);
    let small = lumel::lightmap::files::read(&small_path).unwrap();
    // Down to 256², each fine lumel weighted by its patch's surface area (a lumel holds
    // an area-weighted mean, and steep risers hold ten times the area of flat ground):
    // that is the cpu reference at that size.
    let spec = lumel::scene::Scene::load(&scene).unwrap();
    let areas = lumel::geometry::terrain::patch_areas(
        &lumel::geometry::terrain::Terrain::from_spec(&spec.terrain),
        4096,
        4096,
    );
    let mut sums = vec![[0.0f64; 4]; 256 * 256];
    for v in 0..4096u32 {
        for u in 0..4096u32 {
            let (p, a) = (big.get(u, v), areas[(v * 4096 + u) as usize]);
            let d = &mut sums[(v / 16 * 256 + u / 16) as usize];
            for c in 0..3 {
                d[c] += p[c] as f64 * a;
            }
            d[3] += a;
        }
    }
    let down = lumel::lightmap::Lightmap {
        width: 256,
        height: 256,
        data: sums
            .iter()
            .map(|s| [0, 1, 2].map(|c| (s[c] / s[3]) as f32))
            .collect(),
    };
    let m = compare(&small, &down, "cpu 256", "vulkan 4096 downsampled").unwrap();
    assert!(
        m.all.mae <= AGREEMENT_MAE && m.all.p99 <= AGREEMENT_P99,
        "{m:?}"
    );
}

/// docs/command-line.md, `--backend auto`: on a software device auto measures what a
/// unit of work costs the first time it chooses, stores it beside the pipeline cache,
/// and reads it back after; a damaged file is measured again; with the cache off it
/// measures every time and writes nothing.
#[test]
fn auto_calibrates_at_first_use_and_keeps_it_beside_the_pipeline_cache() {
    if !have_device() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/hills.ini");
    let (out, stats) = (dir.path().join("a.exr"), dir.path().join("s.json"));
    let bake = |cache_dir: &Path| {
        let r = lumel()
            .args(["bake", scene.to_str().unwrap(), "-o"])
            .arg(&out)
            .args(["--size", "32", "--stats"])
            .arg(&stats)
            .env("LUMEL_CACHE_DIR", cache_dir)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&r.stderr).to_string();
        assert!(r.status.success(), "{err}");
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
        (s["auto"].clone(), err)
    };
    // The calibration files in the cache folder (the pipeline cache lies beside them).
    let calibrations = || -> Vec<PathBuf> {
        let all: Vec<PathBuf> = std::fs::read_dir(&cache)
            .map(|d| d.map(|e| e.unwrap().path()).collect())
            .unwrap_or_default();
        all.into_iter()
            .filter(|p| {
                p.file_name()
                    .unwrap()
                    .to_string_lossy()
                    .starts_with("auto-")
            })
            .collect()
    };
    let (auto, err) = bake(&cache);
    assert_eq!(auto["calibration"], "measured", "{err}");
    assert!(err.contains("calibrated on this machine now"), "{err}");
    let (cpu, vulkan) = (
        auto["predicted_ms"]["cpu"].as_f64().unwrap(),
        auto["predicted_ms"]["vulkan"].as_f64().unwrap(),
    );
    assert!(cpu > 0.0 && vulkan > 0.0, "{auto}");
    let faster = if vulkan <= cpu { "vulkan" } else { "cpu" };
    assert_eq!(auto["picked"], faster);
    let stored = calibrations();
    assert_eq!(stored.len(), 1, "{stored:?}");
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&stored[0]).unwrap()).unwrap();
    for (k, v) in file["coefficients"].as_object().unwrap() {
        assert!(v.as_f64().unwrap() > 0.0, "{k}: {v}");
    }
    // Read back: the same predictions, nothing measured.
    let (again, err) = bake(&cache);
    assert_eq!(again["calibration"], "stored", "{err}");
    assert_eq!(again["predicted_ms"], auto["predicted_ms"]);
    // A damaged file is measured again and rewritten whole.
    std::fs::write(&stored[0], "{ damaged").unwrap();
    let (fixed, _) = bake(&cache);
    assert_eq!(fixed["calibration"], "measured");
    let text = std::fs::read_to_string(&stored[0]).unwrap();
    assert!(
        serde_json::from_str::<serde_json::Value>(&text).is_ok(),
        "{text}"
    );
    // Cache off: measured each time, nothing written anywhere.
    std::fs::remove_dir_all(&cache).unwrap();
    let (off, _) = bake(Path::new("off"));
    assert_eq!(off["calibration"], "measured");
    assert!(!cache.exists() && !Path::new("off").exists());
    // A calibration that cannot run (a fault injected into every Vulkan bake, the
    // probes' too) falls back to the development VM's coefficients, says why, and
    // stores nothing (the bake itself then runs or fails as its baker does).
    let r = lumel()
        .args(["bake", scene.to_str().unwrap(), "-o"])
        .arg(&out)
        .args(["--size", "32"])
        .env("LUMEL_CACHE_DIR", &cache)
        .env("LUMEL_FAULT", "prepare")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("development machine's calibration: measuring failed"),
        "{err}"
    );
    assert!(calibrations().is_empty(), "{:?}", calibrations());
}
