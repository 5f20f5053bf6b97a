//! `lumel sky` (docs/skies.md, SPEC §12): the Preetham clear sky against Blender 3.4's
//! Sky Texture in Preetham mode (Cycles renders both through one panoramic camera) and
//! against the paper's zenith luminance; bad flags refused.

use crate::common::*;
use std::path::Path;

/// The unit direction toward a sun at `pitch`, `yaw` (degrees) in lumel's frame.
fn toward_sun(pitch: f64, yaw: f64) -> [f64; 3] {
    let t = lumel::scene::lighting::travel_from_angles(pitch, yaw);
    [-t.x as f64, -t.y as f64, -t.z as f64]
}

/// Cycles' renders (tests/tools/blender-sky.py) of Blender's Preetham sky for `t` and a
/// sun toward `sun` (lumel's frame) and of `map` as an Environment Texture, through the
/// same panoramic camera: (correlation, mean of the map's render over the sky's) over
/// every channel of the pixels that see only the upper hemisphere.
fn against_blender(dir: &Path, map: &Path, t: f64, sun: [f64; 3]) -> (f64, f64) {
    let out = dir.join(format!(
        "blender-{}",
        map.file_stem().unwrap().to_str().unwrap()
    ));
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/tools/blender-sky.py");
    // lumel's (x, y, z) is Blender's (x, z, y).
    let blender_sun = [sun[0], sun[2], sun[1]].map(|v| v.to_string());
    let o = std::process::Command::new("blender")
        .args(["-b", "--python", script.to_str().unwrap(), "--"])
        .args([map.to_str().unwrap(), out.to_str().unwrap(), &t.to_string()])
        .args(&blender_sun)
        .arg("256")
        .output()
        .expect("blender runs");
    let log = String::from_utf8_lossy(&o.stdout);
    assert!(log.contains("LUMEL rendered mask"), "{log}");
    let read = |tag: &str| read_f32s(&format!("{}-{tag}.f32", out.display()));
    let (sky, lumel, mask) = (read("sky"), read("map"), read("mask"));
    assert_eq!(sky.len(), 256 * 128 * 3);
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for p in 0..256 * 128 {
        if mask[p * 3] >= 0.999 {
            for c in 0..3 {
                a.push(sky[p * 3 + c] as f64);
                b.push(lumel[p * 3 + c] as f64);
            }
        }
    }
    // About half the pixels (less the row the horizon crosses).
    assert!(a.len() > 256 * 60 * 3, "{} sky pixels", a.len() / 3);
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (ma, mb) = (mean(&a), mean(&b));
    let cov: f64 = a.iter().zip(&b).map(|(x, y)| (x - ma) * (y - mb)).sum();
    let var = |v: &[f64], m: f64| v.iter().map(|x| (x - m) * (x - m)).sum::<f64>();
    (cov / (var(&a, ma) * var(&b, mb)).sqrt(), mb / ma)
}

#[test]
fn lumel_sky_is_blenders_preetham_sky() {
    if !tools_present(&["blender"], "apt-get install blender") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for (t, pitch, yaw) in [(3.0, 30.0, 45.0), (6.0, 60.0, -120.0), (2.5, 8.0, 200.0)] {
        let map = lumel_sky(d, &format!("t{t}-p{pitch}"), t, pitch, yaw, 256);
        let (r, ratio) = against_blender(d, &map, t, toward_sun(pitch, yaw));
        eprintln!(
            "T {t}, sun pitch {pitch} yaw {yaw}: correlation {r:.6}, mean {ratio:.5} of Blender's"
        );
        assert!(r >= 0.99, "T {t} pitch {pitch}: correlation {r}");
        assert!(
            (ratio - 1.0).abs() <= 0.02,
            "T {t} pitch {pitch}: mean {ratio}"
        );
    }
    // Controls: turbidity 2 against Blender's 6, and the sun turned 90° in yaw, must
    // fail the correlation.
    let clear = lumel_sky(d, "clear", 2.0, 30.0, 45.0, 256);
    let (r, ratio) = against_blender(d, &clear, 6.0, toward_sun(30.0, 45.0));
    eprintln!("T 2 against Blender's T 6: correlation {r:.4}, mean {ratio:.4}");
    assert!(r < 0.99, "turbidity 2 against 6: correlation {r}");
    let turned = lumel_sky(d, "turned", 3.0, 30.0, 135.0, 256);
    let (r, _) = against_blender(d, &turned, 3.0, toward_sun(30.0, 45.0));
    eprintln!("the sun turned 90°: correlation {r:.4}");
    assert!(r < 0.99, "the sun turned 90°: correlation {r}");
}

/// Preetham, Shirley & Smits (1999), appendix A.2: the zenith luminance in kcd/m².
fn papers_zenith(t: f64, theta_s: f64) -> f64 {
    let chi = (4.0 / 9.0 - t / 120.0) * (std::f64::consts::PI - 2.0 * theta_s);
    (4.0453 * t - 4.9710) * chi.tan() - 0.2155 * t + 2.4192
}

#[test]
fn the_zenith_is_the_papers_at_two_turbidities() {
    // The map's top row (elevation 89.3° at 256 × 128) against 0.06 × Y_z, the scale
    // of Blender's Sky Texture, its luminance from linear sRGB (Rec. 709's Y row).
    let dir = tempfile::tempdir().unwrap();
    let mut zeniths = Vec::new();
    for t in [2.0, 6.0] {
        let pitch = 40.0f64;
        let map = lumel_sky(dir.path(), &format!("z{t}"), t, pitch, 10.0, 256);
        let lm = lumel::lightmap::files::read(&map).unwrap();
        assert_eq!((lm.width, lm.height), (256, 128));
        let top: f64 = lm.data[..256]
            .iter()
            .map(|p| 0.2126729 * p[0] as f64 + 0.7151522 * p[1] as f64 + 0.0721750 * p[2] as f64)
            .sum::<f64>()
            / 256.0;
        let want = 0.06 * papers_zenith(t, (90.0 - pitch).to_radians());
        eprintln!("T {t}: the map's zenith {top:.5}, 0.06 Y_z {want:.5}");
        assert!(
            (top / want - 1.0).abs() <= 0.01,
            "T {t}: {top} against {want}"
        );
        // The bottom row (the ground) is black.
        assert!(lm.data[256 * 127..].iter().all(|p| *p == [0.0; 3]));
        zeniths.push(top);
    }
    // Not vacuous: the two turbidities' zeniths differ by far more than the tolerance.
    assert!(zeniths[1] > 1.3 * zeniths[0], "{zeniths:?}");
}

#[test]
fn bad_sky_flags_are_refused_and_nothing_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sky.exr");
    let o = out.to_str().unwrap();
    let png = dir.path().join("sky.png");
    let base = ["--turbidity", "3", "--pitch", "30", "--yaw", "0"];
    for (flags, says) in [
        (vec!["--turbidity", "1.5"], "--turbidity 1.5"),
        (vec!["--turbidity", "11"], "--turbidity 11"),
        (vec!["--turbidity", "NaN"], "--turbidity NaN"),
        (vec!["--pitch", "95"], "--pitch 95"),
        (vec!["--pitch", "-1"], "--pitch -1"),
        (vec!["--yaw", "inf"], "--yaw inf"),
        (vec!["--size", "7"], "--size 7"),
        (vec!["--size", "9000"], "--size 9000"),
        (vec!["--preview", o], "--preview"),
    ] {
        let mut args = vec!["sky", "-o", o];
        // The three flags every run needs, each replaced where `flags` sets it.
        for pair in base.chunks(2) {
            if !flags.contains(&pair[0]) {
                args.extend(pair);
            }
        }
        args.extend(flags.iter().copied());
        let r = run(&args);
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{flags:?}: {err}");
        assert!(err.contains(says), "{flags:?}: {err}");
        assert!(!out.exists(), "{flags:?} wrote the map");
    }
    // A map that is not EXR.
    let r = run(&[&["sky", "-o", png.to_str().unwrap()][..], &base].concat());
    assert_eq!(r.status.code(), Some(2));
    assert!(!png.exists());
}
