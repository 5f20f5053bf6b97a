//! The cpu baker against analytic answers (docs/lumels.md).

use crate::common::*;

#[test]
fn flat_terrain_is_ambient_plus_sun_cosine() {
    let dir = tempfile::tempdir().unwrap();
    write_heightmap(&dir.path().join("flat.png"), 17, 17, |_, _| 0.3);
    let (ca, cs) = ([60u8, 90, 120], [250u8, 200, 150]);
    for (pitch, yaw, k) in [
        (10.0, 0.0, "0"),
        (35.0, 123.0, "7"),
        (80.0, -60.0, "32"),
        (52.5, 200.0, "5"),
    ] {
        let scene = write_scene(
            dir.path(),
            &format!("flat{k}"),
            "size = 100\nheightmap = flat.png\nheight = 40\nlightmapsize = 24x20",
            &(sky(ca) + &sun(pitch, yaw, cs)),
        );
        let lm = bake_exr(&scene, &["--backend", "cpu", "--sky-samples", k]);
        assert_eq!((lm.width, lm.height), (24, 20));
        let e = pitch.to_radians().sin();
        for c in 0..3 {
            let want = (ca[c] as f64 + cs[c] as f64 * e) / 255.0;
            for p in &lm.data {
                assert!(
                    (p[c] as f64 - want).abs() < 1e-4,
                    "pitch {pitch} k {k}: {} vs {want}",
                    p[c]
                );
            }
        }
    }
}

#[test]
fn step_shadow_length_is_height_over_tan_elevation() {
    // Plateau of height h for x ≤ 64, ground for x ≥ 65 (one-unit riser), sun toward +x.
    let dir = tempfile::tempdir().unwrap();
    write_heightmap(&dir.path().join("step.png"), 257, 9, |i, _| {
        if i <= 64 {
            1.0
        } else {
            0.0
        }
    });
    for (h, elev) in [(20.0f64, 30.0f64), (10.0, 15.0), (40.0, 60.0)] {
        let scene = write_scene(
            dir.path(),
            "step",
            &format!("size = 256\nheightmap = step.png\nheight = {h}\nlightmapsize = 256x8"),
            &sun(elev, -90.0, [255, 255, 255]),
        );
        let lm = bake_exr(&scene, &["--backend", "cpu", "--supersample", "4"]);
        let lit = elev.to_radians().sin() as f32;
        // Shadowed length on the ground beyond the riser's foot, in lumels (= world units).
        let row = 4;
        let shadow: f32 = (65..256).map(|u| 1.0 - lm.get(u, row)[0] / lit).sum();
        let want = 64.0 + h / elev.to_radians().tan() - 65.0;
        assert!(
            (shadow as f64 - want).abs() <= 1.0,
            "h {h} elev {elev}: shadow {shadow} want {want}"
        );
        // Negative control: the plateau top is fully lit.
        assert!((lm.get(30, row)[0] - lit).abs() < 1e-4);
    }
}

#[test]
fn open_vertical_wall_sees_half_the_sky() {
    // A 1000-unit riser one unit wide: its normal is horizontal to within 0.06°.
    let dir = tempfile::tempdir().unwrap();
    write_heightmap(&dir.path().join("wall.png"), 257, 9, |i, _| {
        if i <= 64 {
            1.0
        } else {
            0.0
        }
    });
    let scene = write_scene(
        dir.path(),
        "wall",
        "size = 256\nheightmap = wall.png\nheight = 1000\nlightmapsize = 256x8",
        &sky([255, 255, 255]),
    );
    let lm = bake_exr(&scene, &["--backend", "cpu", "--sky-samples", "256"]);
    for v in 1..7 {
        let a = lm.get(64, v)[0];
        assert!((a - 0.5).abs() <= 0.02, "wall lumel row {v}: A = {a}");
        // Ground 1.5 units from the foot: the 2D view factor ½(1 + sin atan(d/h)).
        let ground = lm.get(66, v)[0] as f64;
        let want = 0.5 * (1.0 + (1.5f64 / 1000.0).atan().sin());
        assert!(
            (ground - want).abs() <= 0.02,
            "ground by the wall: {ground} want {want}"
        );
        // Negative control: the plateau top sees the whole sky.
        assert!((lm.get(10, v)[0] - 1.0).abs() < 1e-4);
    }
}

/// Cosine-weighted visibility for a point on the left face of a long V-groove: the
/// 2D view factor ½(sin θ₂ − sin θ₁), θ measured from the normal in the cross-section,
/// with θ₁ = −90° (the face's own plane) and θ₂ the direction to the opposite rim.
fn v_groove_visibility(xp: f64, slope: f64, rim: f64) -> f64 {
    let (s, c) = slope.sin_cos();
    let p = (xp, xp.abs() * slope.tan());
    let q = (rim / slope.tan(), rim);
    let d = (q.0 - p.0, q.1 - p.1);
    let len = (d.0 * d.0 + d.1 * d.1).sqrt();
    let tangent = (c, -s);
    let sin_t2 = (d.0 * tangent.0 + d.1 * tangent.1) / len;
    0.5 * (sin_t2 + 1.0)
}

#[test]
fn v_valley_sky_visibility_matches_the_view_factor() {
    // y = min(rim, |x − 128|·tan α) along x, constant along z: planar faces, exact
    // on the grid, long (256) against its width (2·rim/tan α).
    let dir = tempfile::tempdir().unwrap();
    for (deg, rim) in [(45.0f64, 8.0f64), (60.0, 12.0)] {
        let slope = deg.to_radians();
        let hmax = 64.0;
        write_heightmap(&dir.path().join("v.png"), 257, 257, |i, _| {
            ((i as f64 - 128.0).abs() * slope.tan()).min(rim) / hmax
        });
        let scene = write_scene(
            dir.path(),
            "v",
            &format!("size = 256\nheightmap = v.png\nheight = {hmax}\nlightmapsize = 256x16"),
            &sky([255, 255, 255]),
        );
        let lm = bake_exr(&scene, &["--backend", "cpu", "--sky-samples", "256"]);
        let width = (rim / slope.tan()).floor() as u32;
        let mut checked = 0;
        for u in (128 - width + 1)..128 {
            // Average of the view factor over the lumel's 2×2 sample columns.
            let want: f64 = [0.25, 0.75]
                .iter()
                .map(|f| v_groove_visibility(u as f64 + f - 128.0, slope, rim))
                .sum::<f64>()
                / 2.0;
            let got = lm.get(u, 8)[0] as f64;
            assert!(
                (got - want).abs() <= 0.02,
                "α {deg} u {u}: A = {got}, want {want}"
            );
            // Mirror lumel on the right face.
            let mirror = lm.get(255 - u, 8)[0] as f64;
            assert!(
                (mirror - want).abs() <= 0.02,
                "α {deg} mirror of u {u}: {mirror}"
            );
            checked += 1;
        }
        assert!(checked >= 5);
        // Negative control: the groove is darker than open ground by a clear margin.
        assert!(lm.get(127, 8)[0] < 0.8 && (lm.get(20, 8)[0] - 1.0).abs() < 1e-3);
    }
}

#[test]
fn turning_the_sun_by_90_degrees_turns_a_symmetric_lightmap() {
    // h = a(x) + a(z) with a symmetric about the centre: every cell is planar, so the
    // diagonal split does not matter, and the surface is invariant under 90° turns.
    let dir = tempfile::tempdir().unwrap();
    let n = 129u32;
    let a = |i: u32| {
        let x = i as f64 / (n - 1) as f64;
        0.25 * (3.0 * std::f64::consts::PI * x).sin().powi(2) + 0.25 * (1.0 - 2.0 * (x - 0.5).abs())
    };
    write_heightmap(&dir.path().join("sym.png"), n, n, |i, j| a(i) + a(j));
    let bake = |yaw: f64| {
        let scene = write_scene(
            dir.path(),
            &format!("sym{}", yaw as i32),
            "size = 128\nheightmap = sym.png\nheight = 40\nlightmapsize = 64",
            &(sky([80, 80, 80]) + &sun(25.0, yaw, [255, 255, 255])),
        );
        // K = 0: the fixed sky set is not symmetric under 90° turns, the sun is. Plain
        // N×N strata map onto themselves under the turn; the adaptive sampler's
        // jittered strata do not (checked against its quality bound below).
        (
            bake_exr(
                &scene,
                &[
                    "--backend",
                    "cpu",
                    "--sky-samples",
                    "0",
                    "--supersample",
                    "4",
                ],
            ),
            bake_exr(&scene, &["--backend", "cpu", "--sky-samples", "0"]),
        )
    };
    let ((l0, a0), (l90, a90)) = (bake(30.0), bake(120.0));
    let mut adaptive = 0.0f64;
    for v in 0..64 {
        for u in 0..64 {
            adaptive += (a0.get(u, v)[0] - a90.get(63 - v, u)[0]).abs() as f64;
        }
    }
    let adaptive = adaptive / (64.0 * 64.0);
    assert!(adaptive < 0.004, "adaptive: mean |Δ| {adaptive}");
    // yaw + 90 turns +z toward −x: world (x, z) → (S − z, x), lumel (u, v) → (W−1−v, u).
    let (mut diff_sum, mut big, mut control) = (0.0f64, 0, 0.0f64);
    for v in 0..64 {
        for u in 0..64 {
            let d = (l0.get(u, v)[0] - l90.get(63 - v, u)[0]).abs() as f64;
            diff_sum += d;
            if d > 1e-3 {
                big += 1;
            }
            control += (l0.get(u, v)[0] - l90.get(u, v)[0]).abs() as f64;
        }
    }
    let n2 = 64.0 * 64.0;
    assert!(diff_sum / n2 < 1e-4, "mean |Δ| {}", diff_sum / n2);
    assert!(big <= 20, "{big} lumels differ by more than 1e-3");
    // Negative control: without the turn the maps differ clearly.
    assert!(control / n2 > 0.02, "control mean |Δ| {}", control / n2);
}

#[test]
fn output_is_the_same_bytes_for_one_and_two_threads() {
    let dir = tempfile::tempdir().unwrap();
    let scene = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/canyon.ini");
    let mut bytes = Vec::new();
    for threads in ["1", "2"] {
        for fmt in ["exr", "png16"] {
            let out = dir.path().join(format!("t{threads}.{fmt}"));
            run_ok(&[
                "bake",
                scene.to_str().unwrap(),
                "-o",
                out.to_str().unwrap(),
                "--format",
                fmt,
                "--backend",
                "cpu",
                "--threads",
                threads,
                "--size",
                "96",
                // canyon ships with two bounces; their thread counts are
                // tests/bounces.rs's.
                "--bounces",
                "0",
                "--quiet",
            ]);
            bytes.push(std::fs::read(&out).unwrap());
        }
    }
    assert!(bytes[0] == bytes[2], "exr differs between 1 and 2 threads");
    assert!(
        bytes[1] == bytes[3],
        "png16 differs between 1 and 2 threads"
    );
}

/// A ridge along z: two planar facets of slope ±1 meeting at x = S/2, convex, so
/// nothing shadows anything. Every lumel lies on one facet (the ridge is a lumel
/// border) and holds exactly sun · max(0, N·s) + sky · (2/K) Σ max(0, N·ω) over the
/// upward sky directions. Non-square heightmap (9×5) and lightmap (8×6); a different
/// colour per channel, so a swapped or shared channel weight shows.
#[test]
fn faceted_ridge_is_exact_per_lumel_in_both_bakers() {
    use lumel::scene::lighting::{sky_directions, sky_weight};
    let dir = tempfile::tempdir().unwrap();
    write_heightmap(&dir.path().join("ridge.png"), 9, 5, |i, _| {
        1.0 - (i as f64 - 4.0).abs() / 4.0
    });
    let (cs, ca) = ([250u8, 150, 50], [40u8, 80, 160]);
    let scene = write_scene(
        dir.path(),
        "ridge",
        "size = 40\nheightmap = ridge.png\nheight = 20\nlightmapsize = 8x6",
        &(sun(60.0, 90.0, cs) + &sky(ca)),
    );
    let k = 16u32;
    let s = glam::Vec3::new(0.5, 3f32.sqrt() / 2.0, 0.0); // toward the sun (pitch 60, yaw 90)
    let expect = |u: u32, c: usize| -> f64 {
        let gx = if u < 4 { 1.0f32 } else { -1.0 };
        let n = glam::Vec3::new(-gx, 1.0, 0.0).normalize();
        let a: f32 = sky_directions(k)
            .iter()
            .map(|w| n.dot(*w).max(0.0))
            .sum::<f32>()
            * sky_weight(k);
        (cs[c] as f64 * n.dot(s).max(0.0) as f64 + ca[c] as f64 * a as f64) / 255.0
    };
    // Negative control: the facets differ, and so do the channels.
    assert!((expect(0, 0) - expect(7, 0)).abs() > 0.3);
    assert!((expect(0, 0) - expect(0, 2)).abs() > 0.05);
    let check = |lm: &lumel::lightmap::Lightmap, tol: f64, who: &str| {
        assert_eq!((lm.width, lm.height), (8, 6));
        for v in 0..6 {
            for u in 0..8 {
                for c in 0..3 {
                    let (got, want) = (lm.get(u, v)[c] as f64, expect(u, c));
                    assert!(
                        (got - want).abs() < tol,
                        "{who} lumel ({u}, {v}) channel {c}: {got} vs {want}"
                    );
                }
            }
        }
    };
    let ks = k.to_string();
    for q in ["draft", "high"] {
        let flags = ["--backend", "cpu", "--sky-samples", &ks, "--quality", q];
        check(&bake_exr(&scene, &flags), 2e-4, &format!("cpu {q}"));
    }
    if have_device() {
        // With nothing in the way every counted fragment is visible (visible / all = 1)
        // and G is exact, so the bake is exact wherever a direction puts a pixel centre
        // in a lumel's 3×3 neighbourhood. At draft (about 1 px a lumel side for the sky)
        // the grazing sky direction (N·ω ≈ 0.02) puts none there and its light, up to
        // 0.0019 here, is dropped: the bound says so. From 2 px a side on: exact.
        for (q, reduce, tol) in [
            ("draft", "gpu", 2.5e-3),
            ("high", "gpu", 1e-4),
            ("high", "readback", 1e-4),
        ] {
            let out = dir.path().join(format!("ridge-{q}-{reduce}.exr"));
            let flags = ["--sky-samples", &ks, "--quality", q, "--reduce", reduce];
            let (lm, _) = bake_vulkan(&scene, &out, &flags);
            check(&lm, tol, &format!("vulkan {q} {reduce}"));
        }
    }
}
