//! `--quality` (SPEC §6, §7): both bakers keep every quality's bound against the cpu
//! baker at `reference` on every shipped scene; `reference` is converged; the check can
//! fail (lights moved a little); gpu and readback reductions agree at every quality.
//!
//! At 256² lumels, where SPEC §6 states the bounds.

mod common;
use common::*;
use lumel::bake::quality::Quality;
use lumel::cpu::sky::Sky;
use lumel::cpu::{self, CpuParams, CpuScene, Sampling};
use lumel::geometry::terrain::Terrain;
use lumel::lightmap::Lightmap;
use lumel::scene::quantity::Quantity;
use lumel::scene::Scene;
use lumel::tools::compare::compare;
use std::path::{Path, PathBuf};

const SIZE: &str = "256";

fn scenes() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "ini"))
        .collect();
    v.sort();
    assert!(v.len() >= 10, "{v:?}");
    // QUALITY_SCENES=a,b checks only those (while working on them); CI checks all.
    if let Ok(only) = std::env::var("QUALITY_SCENES") {
        let only: Vec<&str> = only.split(',').collect();
        v.retain(|p| only.contains(&p.file_stem().unwrap().to_string_lossy().as_ref()));
    }
    v
}

/// Bakes `scene` at 256², no blur, into `out` with `args`; returns the lightmap.
fn bake(scene: &Path, out: &Path, args: &[&str]) -> Lightmap {
    let mut a = vec![
        "bake",
        scene.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--size",
        SIZE,
        "--blur",
        "0",
        "--quiet",
    ];
    a.extend_from_slice(args);
    run_ok(&a);
    lumel::lightmap::files::read(out).unwrap()
}

/// `scene` with every light moved a little: a sun's pitch raised by 3°, a lamp 3 units
/// along x, a sun path's day 30 days earlier — and, for a sky-view factor, which no
/// light changes, the relief raised by 10 % (`height`); written into `dir` with its
/// file paths made absolute (so nothing is written beside the shipped scene).
fn moved_lights(scene: &Path, dir: &Path) -> PathBuf {
    let base = scene.parent().unwrap();
    let text = std::fs::read_to_string(scene).unwrap();
    let svf = output(scene) == Quantity::Svf;
    let mut section = String::new();
    let mut moved = Vec::new();
    let shifted = |v: &str, by: f64| format!("{}", v.trim().parse::<f64>().unwrap() + by);
    for l in text.lines() {
        if l.trim_start().starts_with('[') {
            section = l.trim().to_string();
        }
        let light = section == "[light]";
        moved.push(match l.split_once('=') {
            Some((k, v)) if light && k.trim() == "pitch" => format!("pitch = {}", shifted(v, 3.0)),
            Some((k, v)) if light && k.trim() == "x" => format!("x = {}", shifted(v, 3.0)),
            Some((k, v)) if light && k.trim() == "day" => format!("day = {}", shifted(v, -30.0)),
            Some((k, v)) if ["heightmap", "material", "file"].contains(&k.trim()) => {
                format!("{} = {}", k.trim(), base.join(v.trim()).display())
            }
            _ if l.trim() == "[terrain]" && svf => "[terrain]\nheight = 1.1".to_string(),
            _ => l.to_string(),
        });
    }
    let p = dir.join(format!(
        "{}-moved.ini",
        scene.file_stem().unwrap().to_string_lossy()
    ));
    std::fs::write(&p, moved.join("\n")).unwrap();
    p
}

/// What a shipped scene's lumels hold.
fn output(scene: &Path) -> Quantity {
    Scene::load(scene)
        .unwrap()
        .bake
        .output
        .map_or(Quantity::Light, |o| o.0)
}

/// SPEC §10: insolation's bounds are relative to the scene's maximum, so its lightmaps
/// are compared divided by the reference's largest lumel; light and the sky-view
/// factor (0 to 1) as they are.
fn scaled(lm: &Lightmap, by: f32) -> Lightmap {
    Lightmap {
        data: lm.data.iter().map(|p| p.map(|c| c / by)).collect(),
        ..lm.clone()
    }
}

#[test]
fn every_quality_keeps_its_bound_on_every_shipped_scene_and_the_check_can_fail() {
    let device = have_device();
    let dir = tempfile::tempdir().unwrap();
    for scene in scenes() {
        let name = scene.file_stem().unwrap().to_string_lossy().to_string();
        let p = |s: &str| dir.path().join(format!("{name}-{s}.exr"));
        let reference = bake(
            &scene,
            &p("ref"),
            &["--backend", "cpu", "--quality", "reference"],
        );
        let unit = match output(&scene) {
            Quantity::Insolation => reference.data.iter().fold(0.0f32, |m, p| m.max(p[0])),
            _ => 1.0,
        };
        let reference = scaled(&reference, unit);
        for q in [Quality::Draft, Quality::Normal, Quality::High] {
            let b = q.bound();
            let mut bakes = vec![(
                "cpu",
                bake(
                    &scene,
                    &p(q.name()),
                    &["--backend", "cpu", "--quality", q.name()],
                ),
            )];
            // The Vulkan sky-view factor refuses `high` (its fixed set does not keep
            // that bound yet: src/gpu/bake/plan.rs, checked in tests/gis.rs).
            let svf_high = output(&scene) == Quantity::Svf && q == Quality::High;
            if device && !svf_high {
                let gpu = p(&format!("{}-gpu", q.name()));
                let readback = p(&format!("{}-readback", q.name()));
                let args = ["--backend", "vulkan", "--quality", q.name(), "--validate"];
                let lm = bake(&scene, &gpu, &[&args[..], &["--reduce", "gpu"]].concat());
                // The reductions count the same frames whatever the quality (the
                // quality sets only their number and size), so their identity is
                // checked at draft, where a bake is cheapest; tests/vulkan.rs checks
                // it on lamps, meshes, tiles and regions too.
                if q == Quality::Draft {
                    bake(
                        &scene,
                        &readback,
                        &[&args[..], &["--reduce", "readback"]].concat(),
                    );
                    assert_eq!(
                        std::fs::read(&gpu).unwrap(),
                        std::fs::read(&readback).unwrap(),
                        "{name} {q}: gpu and readback reductions differ"
                    );
                }
                bakes.push(("vulkan", lm));
            }
            for (backend, lm) in bakes {
                let m = compare(&reference, &scaled(&lm, unit), "reference", backend).unwrap();
                eprintln!(
                    "{name} {backend} {q}: mae {:.5} p99 {:.5} (bound {} / {})",
                    m.all.mae, m.all.p99, b.mae, b.p99
                );
                assert!(
                    m.all.mae <= b.mae && m.all.p99 <= b.p99,
                    "{name} {backend} {q}: mae {} p99 {} over {b:?}",
                    m.all.mae,
                    m.all.p99
                );
            }
        }
        // Negative control: lights moved a little (a sun by 3°, a lamp by 3 units, a
        // sun path by 30 days) are outside the `normal` bound.
        let moved = moved_lights(&scene, dir.path());
        let b = Quality::Normal.bound();
        let mut backends = vec!["cpu"];
        if device {
            backends.push("vulkan");
        }
        for backend in backends {
            // The moved copy names the shipped files by absolute paths.
            let lm = bake(
                &moved,
                &p("moved"),
                &["--backend", backend, "--allow-outside"],
            );
            let m = compare(&reference, &scaled(&lm, unit), "reference", "moved").unwrap();
            eprintln!(
                "{name} {backend} lights moved: mae {:.5} p99 {:.5}",
                m.all.mae, m.all.p99
            );
            assert!(
                m.all.mae > b.mae || m.all.p99 > b.p99,
                "{name} {backend}: lights moved pass the normal bound"
            );
        }
    }
}

/// The library's cpu bake of a scene with `sampling` and `sky`, at `size`².
fn cpu_bake(scene: &Scene, sampling: Sampling, sky: Sky, size: u32) -> Lightmap {
    let cs = CpuScene::with_meshes(Terrain::from_spec(&scene.terrain), &scene.mesh_triangles());
    let params = CpuParams {
        width: size,
        height: size,
        sky,
        measure: Default::default(),
        sampling,
        seed: None,
        rows: 0..size,
    };
    cpu::bake(&cs, &scene.lights, &params, &lumel::progress::NoProgress).lightmap
}

#[test]
fn reference_is_within_its_bound_of_itself_at_twice_the_samples() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let b = Quality::Reference.bound();
    // The sharpest shadow edges (terraces), meshes (village), lamps (village-night)
    // and a sun path (village-summer), all 128² heightmaps, at 128² lumels: a lumel a
    // cell, as at 256² over 256² heightmaps.
    for name in ["terraces", "village", "village-night", "village-summer"] {
        let scene = Scene::load(&dir.join(format!("{name}.ini"))).unwrap();
        // Twice the samples per axis and twice the sky's directions (sectors and the
        // meshes' directions): the sky is converged too, not only the lattice.
        let (a, sky) = (
            Quality::Reference.cpu_sampling(),
            Quality::Reference.cpu_sky(),
        );
        let r1 = cpu_bake(&scene, Sampling::Adaptive(a), sky, 128);
        let r2 = cpu_bake(&scene, Sampling::Adaptive(a.doubled()), sky.doubled(), 128);
        let m = compare(&r2, &r1, "doubled", "reference").unwrap();
        eprintln!(
            "{name}: reference vs doubled mae {:.6} p99 {:.6}",
            m.all.mae, m.all.p99
        );
        assert!(m.all.mae <= b.mae && m.all.p99 <= b.p99, "{name}: {m:?}");
        // Negative control: `draft` is not converged by the same measure.
        let d = cpu_bake(
            &scene,
            Sampling::Adaptive(Quality::Draft.cpu_sampling()),
            Quality::Draft.cpu_sky(),
            128,
        );
        let m = compare(&r2, &d, "doubled", "draft").unwrap();
        assert!(
            m.all.mae > b.mae || m.all.p99 > b.p99,
            "{name}: draft {m:?}"
        );
    }
}

#[test]
fn adaptive_sampling_equals_plain_sampling_where_nothing_casts_a_shadow() {
    // A tilted plane under a sun and a sky: every lattice corner agrees and every
    // stratum has the same normal, so adaptive sampling (jittered strata) with C·F = N
    // must give plain N×N's value to rounding.
    let dir = tempfile::tempdir().unwrap();
    write_heightmap(&dir.path().join("tilt.png"), 9, 9, |i, j| {
        i as f64 * 0.08 + j as f64 * 0.03
    });
    let scene = write_scene(
        dir.path(),
        "tilt",
        "size = 32\nheightmap = tilt.png\nheight = 4",
        &(sky([80, 90, 100]) + &sun(50.0, 30.0, [250, 240, 200])),
    );
    let scene = Scene::load(&scene).unwrap();
    let g = |coarse, fine| lumel::cpu::adaptive::Grid { coarse, fine };
    let adaptive = lumel::cpu::adaptive::Adaptive {
        sun: g(2, 4),
        sky: g(2, 4),
        stretch: [1, 1],
    };
    let a = cpu_bake(&scene, Sampling::Adaptive(adaptive), Sky::Fixed(32), 16);
    let p = cpu_bake(&scene, Sampling::Plain(8), Sky::Fixed(32), 16);
    let m = compare(&p, &a, "plain", "adaptive").unwrap();
    // f32 per-sample sums against f64 per-triangle sums: rounding only.
    assert!(m.all.max < 1e-4, "{m:?}");
}

#[test]
fn quality_is_read_from_flags_and_the_scene_and_refused_where_it_cannot_apply() {
    let dir = tempfile::tempdir().unwrap();
    write_heightmap(&dir.path().join("h.png"), 9, 9, |i, _| i as f64 / 8.0);
    let body = sky([80, 90, 100]) + &sun(40.0, 0.0, [250, 240, 200]);
    let scene = write_scene(dir.path(), "q", "size = 16\nheightmap = h.png", &body);
    let out = dir.path().join("o.exr");
    let stats = dir.path().join("s.json");
    let (o, s) = (out.to_str().unwrap(), stats.to_str().unwrap());
    let sc = scene.to_str().unwrap();
    let read = || -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap()
    };
    run_ok(&["bake", sc, "-o", o, "--backend", "cpu", "--stats", s, "-q"]);
    assert_eq!(read()["quality"], "normal");
    assert_eq!(read()["sampling"], "adaptive sun 4x4, sky 1x4");
    run_ok(&[
        "bake",
        sc,
        "-o",
        o,
        "--backend",
        "cpu",
        "--stats",
        s,
        "-q",
        "--quality",
        "draft",
    ]);
    assert_eq!(read()["quality"], "draft");
    run_ok(&[
        "bake",
        sc,
        "-o",
        o,
        "--backend",
        "cpu",
        "--stats",
        s,
        "-q",
        "--supersample",
        "3",
    ]);
    assert_eq!(read()["sampling"], "plain 3x3");

    let with_bake = |extra: &str| {
        write_scene(
            dir.path(),
            "qb",
            "size = 16\nheightmap = h.png",
            &format!("{body}[bake]\n{extra}\n"),
        )
    };
    let qb = with_bake("quality = high");
    run_ok(&[
        "bake",
        qb.to_str().unwrap(),
        "-o",
        o,
        "--backend",
        "cpu",
        "--stats",
        s,
        "-q",
    ]);
    assert_eq!(read()["quality"], "high");
    // Flags win over [bake].
    run_ok(&[
        "bake",
        qb.to_str().unwrap(),
        "-o",
        o,
        "--backend",
        "cpu",
        "--stats",
        s,
        "-q",
        "--quality",
        "draft",
    ]);
    assert_eq!(read()["quality"], "draft");

    // auto takes the cpu for `reference`, and says so.
    let r = run(&["bake", sc, "-o", o, "--stats", s, "--quality", "reference"]);
    assert!(r.status.success());
    assert_eq!(read()["backend"], "cpu");
    assert!(
        String::from_utf8_lossy(&r.stderr).contains("auto: cpu baker"),
        "{}",
        String::from_utf8_lossy(&r.stderr)
    );

    std::fs::remove_file(&out).unwrap();
    let bad = with_bake("quality = best");
    let r = run(&["bake", bad.to_str().unwrap(), "-o", o, "-q"]);
    assert_eq!(r.status.code(), Some(2));
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("qb.ini:") && err.contains("draft, normal, high or reference"),
        "{err}"
    );
    assert!(!out.exists());
    if have_device() {
        let r = run(&[
            "bake",
            sc,
            "-o",
            o,
            "--backend",
            "vulkan",
            "--quality",
            "reference",
        ]);
        assert_eq!(r.status.code(), Some(2));
        assert!(!out.exists());
    }
}
