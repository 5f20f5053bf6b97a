//! `lumel compare`: exact metrics on synthetic lightmaps, bounds and exit statuses.

use crate::common::*;
use lumel::lightmap::files::{write, Format};
use lumel::lightmap::Lightmap;

fn json(args: &[&str]) -> (Option<i32>, serde_json::Value) {
    let o = run(args);
    let v = serde_json::from_slice(&o.stdout).unwrap_or(serde_json::Value::Null);
    (o.status.code(), v)
}

#[test]
fn identical_inputs_give_zero_and_exit_0() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a.exr");
    write(&Lightmap::filled(16, 8, [0.3, 0.6, 0.9]), &a, Format::Exr).unwrap();
    let s = a.to_str().unwrap();
    let (code, v) = json(&[
        "compare",
        s,
        s,
        "--json",
        "--max-mae",
        "0",
        "--max-p99",
        "0",
    ]);
    assert_eq!(code, Some(0));
    for k in [
        "mae",
        "rmse",
        "max",
        "p99",
        "frac_over_1_255",
        "frac_over_0_02",
    ] {
        assert_eq!(v[k], 0.0, "{k}");
    }
    assert_eq!(v["psnr"], serde_json::Value::Null);
    assert_eq!(v["channels"].as_array().unwrap().len(), 3);
}

#[test]
fn known_differences_give_the_exact_metrics_and_bounds_exit_1() {
    let dir = tempfile::tempdir().unwrap();
    let base = Lightmap::filled(20, 10, [0.25, 0.5, 0.75]);
    let a = dir.path().join("a.exr");
    write(&base, &a, Format::Exr).unwrap();
    // One lumel off by 0.5 in every channel: 600 values, 3 of them 0.5.
    let mut one = base.clone();
    one.data[42] = [0.75, 1.0, 1.25];
    let b = dir.path().join("b.exr");
    write(&one, &b, Format::Exr).unwrap();
    let (code, v) = json(&[
        "compare",
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(code, Some(0));
    assert!((v["mae"].as_f64().unwrap() - 0.5 / 200.0).abs() < 1e-9);
    assert!((v["rmse"].as_f64().unwrap() - (0.25f64 / 200.0).sqrt()).abs() < 1e-9);
    assert!((v["max"].as_f64().unwrap() - 0.5).abs() < 1e-9);
    assert_eq!(v["p99"], 0.0);
    assert!((v["frac_over_0_02"].as_f64().unwrap() - 1.0 / 200.0).abs() < 1e-12);
    assert!((v["channels"][2]["max"].as_f64().unwrap() - 0.5).abs() < 1e-9);
    // A uniform offset of 0.01.
    let off = Lightmap {
        data: base.data.iter().map(|p| p.map(|c| c + 0.01)).collect(),
        ..base.clone()
    };
    let c = dir.path().join("c.exr");
    write(&off, &c, Format::Exr).unwrap();
    let (code, v) = json(&[
        "compare",
        a.to_str().unwrap(),
        c.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(code, Some(0));
    for k in ["mae", "rmse", "max", "p99"] {
        assert!(
            (v[k].as_f64().unwrap() - 0.01).abs() < 1e-6,
            "{k}: {}",
            v[k]
        );
    }
    assert!((v["psnr"].as_f64().unwrap() - 40.0).abs() < 1e-3);
    assert_eq!(v["frac_over_1_255"], 1.0);
    assert_eq!(v["frac_over_0_02"], 0.0);
    // Bounds: exceeded → exit 1 with the reason; met → 0.
    let o = run(&[
        "compare",
        a.to_str().unwrap(),
        c.to_str().unwrap(),
        "--max-mae",
        "0.005",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("bound exceeded"));
    let o = run(&[
        "compare",
        a.to_str().unwrap(),
        c.to_str().unwrap(),
        "--max-mae",
        "0.02",
        "--max-p99",
        "0.02",
    ]);
    assert_eq!(o.status.code(), Some(0));
    let o = run(&[
        "compare",
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        "--max-p99",
        "0.001",
        "--max-mae",
        "0.1",
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "p99 is 0 with one lumel in 200 off"
    );
    // The heatmap: a PNG of the same size, brightest at the off lumel.
    let heat = dir.path().join("heat.png");
    let o = run_ok(&[
        "compare",
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        "--diff",
        heat.to_str().unwrap(),
    ]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("pale yellow = 0.5"));
    let img = image::open(&heat).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (20, 10));
    let lum = |x: u32, y: u32| img.get_pixel(x, y).0.iter().map(|&c| c as u32).sum::<u32>();
    assert!(lum(2, 2) > 600 && lum(0, 0) < 30);
}

#[test]
fn mixed_formats_and_size_mismatch() {
    let dir = tempfile::tempdir().unwrap();
    let lm = Lightmap::filled(8, 8, [0.2, 0.4, 0.6]);
    let (a, b, c) = (
        dir.path().join("a.exr"),
        dir.path().join("b.png"),
        dir.path().join("c.png"),
    );
    write(&lm, &a, Format::Exr).unwrap();
    write(&lm, &b, Format::Png16).unwrap();
    write(&Lightmap::filled(8, 7, [0.0; 3]), &c, Format::Png8).unwrap();
    let (code, v) = json(&[
        "compare",
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(code, Some(0));
    assert!(v["max"].as_f64().unwrap() <= 0.5 / 65535.0 + 1e-7);
    let o = run(&["compare", a.to_str().unwrap(), c.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("same size"));
    let o = run(&[
        "compare",
        a.to_str().unwrap(),
        dir.path().join("none.exr").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn compare_scene_bakes_both_and_applies_the_spec_bounds() {
    if !have_device() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    write_heightmap(&dir.path().join("h.png"), 33, 33, |i, j| {
        0.5 + 0.3 * ((i as f64) * 0.3).sin() * ((j as f64) * 0.2).cos()
    });
    let scene = write_scene(
        dir.path(),
        "s",
        "size = 64\nheightmap = h.png\nheight = 12",
        &(sky([80, 90, 100]) + &sun(35.0, 30.0, [255, 240, 220])),
    );
    let (code, v) = json(&[
        "compare",
        "--scene",
        scene.to_str().unwrap(),
        "--size",
        "64",
        "--json",
    ]);
    assert_eq!(code, Some(0), "{v}");
    assert!(v["mae"].as_f64().unwrap() <= 0.01 && v["mae"].as_f64().unwrap() > 0.0);
    // A bound that the bakers cannot meet exactly makes it fail.
    let (code, _) = json(&[
        "compare",
        "--scene",
        scene.to_str().unwrap(),
        "--size",
        "64",
        "--json",
        "--max-mae",
        "0",
    ]);
    assert_eq!(code, Some(1));
}
