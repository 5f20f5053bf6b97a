//! Point lights (`type = 3`) in both bakers against analytic answers.

use crate::common::*;

fn lamp(x: f64, y: f64, z: f64, range: f64, rgb: [u8; 3]) -> String {
    format!(
        "[light]\ntype = 3\nx = {x}\ny = {y}\nz = {z}\nrange = {range}\nred = {}\ngreen = {}\nblue = {}\n",
        rgb[0], rgb[1], rgb[2]
    )
}

/// c·(h/d)·r²/(r² + d²) at (x, 0, z) under a lamp at height h over (qx, qz), averaged
/// over the lumel by 16×16 midpoints (the term is smooth).
fn flat_expect(u: u32, v: u32, side: f64, n: u32, q: [f64; 3], r: f64) -> f64 {
    let l = side / n as f64;
    let m = 16;
    let mut acc = 0.0;
    for a in 0..m {
        for b in 0..m {
            let x = (u as f64 + (a as f64 + 0.5) / m as f64) * l;
            let z = (v as f64 + (b as f64 + 0.5) / m as f64) * l;
            let (dx, dy, dz) = (q[0] - x, q[1], q[2] - z);
            let d2 = dx * dx + dy * dy + dz * dz;
            acc += dy / d2.sqrt() * r * r / (r * r + d2);
        }
    }
    acc / (m * m) as f64
}

#[test]
fn a_lamp_over_flat_ground_matches_the_analytic_term_in_both_bakers() {
    let dir = tempfile::tempdir().unwrap();
    write_heightmap(&dir.path().join("flat.png"), 9, 9, |_, _| 0.0);
    let q = [13.0, 6.0, 22.0];
    let scene = write_scene(
        dir.path(),
        "lamp",
        "size = 40\nheightmap = flat.png\nheight = 10\nlightmapsize = 20",
        &lamp(q[0], q[1], q[2], 8.0, [255, 128, 64]),
    );
    let check = |lm: &lumel::lightmap::Lightmap, who: &str, mae_max: f64, max_max: f64| {
        let (mut sum, mut worst) = (0.0, 0.0f64);
        for v in 0..20 {
            for u in 0..20 {
                let e = flat_expect(u, v, 40.0, 20, q, 8.0);
                for (c, k) in [1.0, 128.0 / 255.0, 64.0 / 255.0].iter().enumerate() {
                    let d = (lm.get(u, v)[c] as f64 - k * e).abs();
                    sum += d;
                    worst = worst.max(d);
                }
            }
        }
        let mae = sum / 1200.0;
        assert!(
            mae < mae_max && worst < max_max,
            "{who}: mae {mae}, max {worst}"
        );
    };
    let cpu = bake_exr(&scene, &["--backend", "cpu"]);
    check(&cpu, "cpu", 2e-4, 2e-3);
    // Plain N×N sampling traces the lamp at every stratum.
    let plain = bake_exr(&scene, &["--backend", "cpu", "--supersample", "8"]);
    check(&plain, "cpu plain 8×8", 2e-4, 2e-3);
    // Negative control: the lamp moved by 2 units fails the same check.
    let moved = write_scene(
        dir.path(),
        "moved",
        "size = 40\nheightmap = flat.png\nheight = 10\nlightmapsize = 20",
        &lamp(q[0] + 2.0, q[1], q[2], 8.0, [255, 128, 64]),
    );
    let m = bake_exr(&moved, &["--backend", "cpu"]);
    let r = std::panic::catch_unwind(|| check(&m, "moved", 2e-4, 2e-3));
    assert!(r.is_err(), "a moved lamp must fail the bound");
    if have_device() {
        for reduce in ["gpu", "readback"] {
            let out = dir.path().join(format!("vk-{reduce}.exr"));
            let (vk, s) = bake_vulkan(&scene, &out, &["--reduce", reduce]);
            check(&vk, &format!("vulkan {reduce}"), 2e-3, 2e-2);
            assert_eq!(s["directions"], 6, "one cube map: six faces");
        }
        let a = lumel::lightmap::files::read(&dir.path().join("vk-gpu.exr")).unwrap();
        let b = lumel::lightmap::files::read(&dir.path().join("vk-readback.exr")).unwrap();
        assert_eq!(a, b, "gpu and readback identical");
    }
}

#[test]
fn a_wall_casts_the_shadow_similar_triangles_give_and_a_buried_lamp_adds_nothing() {
    let dir = tempfile::tempdir().unwrap();
    // 41×41 vertices over 40 units: a 4-unit wall along z at x = 20 (one cell thick).
    write_heightmap(&dir.path().join("wall.png"), 41, 41, |i, _| {
        if i == 20 {
            1.0
        } else {
            0.0
        }
    });
    // Lamp at x = 14, height 8; the wall top (x = 20, h = 4) shadows x from 20 + 1 (the
    // wall's far foot) to 14 + 6·8/(8 − 4) = 26: lit again beyond x = 26.
    let scene = write_scene(
        dir.path(),
        "wall",
        "size = 40\nheightmap = wall.png\nheight = 4\nlightmapsize = 80x4",
        &lamp(14.0, 8.0, 20.0, 20.0, [255, 255, 255]),
    );
    let cpu = bake_exr(&scene, &["--backend", "cpu", "--quality", "high"]);
    let mut bakes = vec![("cpu", cpu, 1e-4)];
    if have_device() {
        let out = dir.path().join("wall-vk.exr");
        bakes.push((
            "vulkan",
            bake_vulkan(&scene, &out, &["--quality", "high"]).0,
            2e-3,
        ));
    }
    for (who, lm, dark) in &bakes {
        let at = |x: f64| lm.get((x * 2.0) as u32, 2)[0];
        for x in [21.6, 23.0, 25.2] {
            assert!(at(x) < *dark, "{who}: x = {x} is in the shadow: {}", at(x));
        }
        for x in [26.8, 30.0, 10.0] {
            assert!(at(x) > 0.02, "{who}: x = {x} is lit: {}", at(x));
        }
    }
    // The same lamp below the ground (y = −1) and inside the wall: nothing.
    for (name, y, x) in [("below", -1.0, 14.0), ("inside", 2.0, 20.0)] {
        let s = write_scene(
            dir.path(),
            name,
            "size = 40\nheightmap = wall.png\nheight = 4\nlightmapsize = 80x4",
            &lamp(x, y, 20.0, 20.0, [255, 255, 255]),
        );
        let lm = bake_exr(&s, &["--backend", "cpu"]);
        let max = lm.data.iter().map(|p| p[0]).fold(0.0, f32::max);
        assert!(max < 1e-6, "{name}: {max}");
        if have_device() {
            let out = dir.path().join(format!("{name}.exr"));
            let (vk, _) = bake_vulkan(&s, &out, &[]);
            let max = vk.data.iter().map(|p| p[0]).fold(0.0, f32::max);
            assert!(max < 1e-3, "vulkan {name}: {max}");
        }
    }
}

/// docs/scene-format.md: `intensity` multiplies a light's colour — `red = 100,
/// intensity = 2` is `red = 200` to the byte in both bakers, a sun of 255 at intensity
/// 4 gives 4·sin(pitch) on flat ground, a lamp's light grows by its intensity, and a
/// negative or non-finite intensity is refused with the line.
#[test]
fn intensity_multiplies_a_lights_colour() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_heightmap(&d.join("flat.png"), 9, 9, |_, _| 0.5);
    let terrain = "size = 32\nheightmap = flat.png\nheight = 2\nlightmapsize = 8";
    let lights = |sun_extra: &str, lamp_extra: &str| {
        sun(40.0, 10.0, [100, 50, 20])
            + sun_extra
            + &lamp(16.0, 3.0, 16.0, 8.0, [60, 60, 60])
            + lamp_extra
    };
    let doubled = write_scene(
        d,
        "doubled",
        terrain,
        &lights("intensity = 2\n", "intensity = 2\n"),
    );
    let plain = write_scene(
        d,
        "plain",
        terrain,
        &(sun(40.0, 10.0, [200, 100, 40]) + &lamp(16.0, 3.0, 16.0, 8.0, [120, 120, 120])),
    );
    let once = write_scene(d, "once", terrain, &lights("", ""));
    let mut backends = vec!["cpu"];
    if have_device() {
        backends.push("vulkan");
    }
    for backend in backends {
        let flags = ["--backend", backend, "--format", "exr"];
        let (a, b) = (bake_exr(&doubled, &flags), bake_exr(&plain, &flags));
        assert_eq!(
            a.data, b.data,
            "{backend}: intensity 2 is the colour doubled"
        );
        // Negative control: without intensity the light is half as strong.
        let c = bake_exr(&once, &flags);
        for (p, q) in a.data.iter().zip(&c.data) {
            assert!(
                (p[0] - 2.0 * q[0]).abs() < 1e-5 * p[0].max(1.0),
                "{backend}: {p:?} {q:?}"
            );
        }
        // Brighter than 255: a white sun at intensity 4.
        let bright = write_scene(
            d,
            "bright",
            terrain,
            &(sun(40.0, 10.0, [255, 255, 255]) + "intensity = 4\n"),
        );
        let lm = bake_exr(&bright, &flags);
        let want = 4.0 * 40f32.to_radians().sin();
        let tol = if backend == "cpu" { 1e-4 } else { 0.04 };
        assert!(
            lm.data.iter().all(|p| (p[1] - want).abs() < tol),
            "{backend}: {:?}, expected {want}",
            &lm.data[..3]
        );
    }
    for bad in ["-1", "nan", "inf", "x"] {
        let s = write_scene(
            d,
            "bad",
            terrain,
            &(sun(40.0, 10.0, [255; 3]) + &format!("intensity = {bad}\n")),
        );
        let r = run(&[
            "bake",
            s.to_str().unwrap(),
            "-o",
            d.join("o.png").to_str().unwrap(),
            "-q",
        ]);
        assert_eq!(r.status.code(), Some(2), "intensity = {bad}");
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(
            err.contains("bad.ini:13") && err.contains("intensity"),
            "{err}"
        );
        assert!(!d.join("o.png").exists());
    }
}
