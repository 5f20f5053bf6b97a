//! The sun path (`type = 4`) through the command line: one sample is the directional
//! light with that direction, byte for byte; both bakers agree; the stats count samples.

use crate::common::*;
use lumel::scene::lighting::solar_position;

fn hills_with(dir: &std::path::Path, name: &str, light: &str) -> std::path::PathBuf {
    // A copy beside the scene: a scene may only name files in its own folder.
    let hm = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/hills.png");
    if !dir.join("hills.png").exists() {
        std::fs::copy(hm, dir.join("hills.png")).unwrap();
    }
    write_scene(
        dir,
        name,
        "size = 256\nheightmap = hills.png\nheight = 48\nlightmapsize = 64",
        &(sky([40, 50, 60]) + light),
    )
}

#[test]
fn one_sample_is_the_directional_light_with_its_direction_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // 10:00–10:30 solar time, step 30: one sample at 10:15.
    let path = "[light]\ntype = 4\nlatitude = 46.5\nday = 200\nfrom = 10\nto = 10.5\nstep = 30\nred = 250\ngreen = 220\nblue = 180\n";
    let p = solar_position(46.5, 200.0, 10.25);
    let sun = format!(
        "[light]\ntype = 2\npitch = {:?}\nyaw = {:?}\nred = 250\ngreen = 220\nblue = 180\n",
        p.elevation, p.azimuth
    );
    let a = hills_with(d, "path", path);
    let b = hills_with(d, "sun", &sun);
    for backend in ["cpu", "vulkan"] {
        if backend == "vulkan" && !have_device() {
            continue;
        }
        let la = bake_exr(&a, &["--backend", backend, "--sky-samples", "8"]);
        let lb = bake_exr(&b, &["--backend", backend, "--sky-samples", "8"]);
        assert_eq!(la, lb, "{backend}: one sample = that directional light");
    }
    // Negative control: another day moves the sun and changes the lightmap.
    let other = hills_with(d, "other", &path.replace("day = 200", "day = 20"));
    let lc = bake_exr(&other, &["--backend", "cpu", "--sky-samples", "8"]);
    let la = bake_exr(&a, &["--backend", "cpu", "--sky-samples", "8"]);
    let diff: f32 = la
        .data
        .iter()
        .zip(&lc.data)
        .map(|(x, y)| (x[0] - y[0]).abs())
        .sum::<f32>()
        / la.data.len() as f32;
    assert!(diff > 0.01, "day 20 vs day 200: mean |Δ| {diff}");
}

#[test]
fn a_day_of_samples_is_counted_and_both_bakers_agree() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let path = "[light]\ntype = 4\nlatitude = 47.4\nday = 172\nfrom = 4\nto = 20\nstep = 60\nred = 255\ngreen = 240\nblue = 220\n";
    let scene = hills_with(d, "day", path);
    let out = d.join("cpu.exr");
    let stats = d.join("cpu.json");
    run_ok(&[
        "bake",
        scene.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
        "--stats",
        stats.to_str().unwrap(),
        "-q",
    ]);
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    let up = (0..16)
        .filter(|k| solar_position(47.4, 172.0, 4.0 + *k as f64 + 0.5).elevation > 0.0)
        .count();
    assert_eq!(s["sun_samples"], up as u64);
    assert!(up >= 14, "{up}");
    if have_device() {
        let cpu = lumel::lightmap::files::read(&out).unwrap();
        let (vk, vs) = bake_vulkan(&scene, &d.join("vk.exr"), &[]);
        assert_eq!(vs["sun_samples"], up as u64);
        // The sky is the horizons on the device (a bare terrain): no sky raster.
        assert_eq!(vs["sky_directions"], 0, "{vs}");
        assert!(
            vs["sky"].as_str().unwrap().contains("on the device"),
            "{vs}"
        );
        assert_eq!(
            vs["directions"], up as u64,
            "every sample rasterised like a sun"
        );
        let mae = cpu
            .data
            .iter()
            .zip(&vk.data)
            .map(|(a, b)| (0..3).map(|c| (a[c] - b[c]).abs()).sum::<f32>())
            .sum::<f32>()
            / (3 * cpu.data.len()) as f32;
        assert!(mae < 0.004, "cpu and vulkan at normal: mean |Δ| {mae}");
    }
    // A bad key names its line.
    let bad = hills_with(d, "bad", "[light]\ntype = 4\nlatitude = 95\nday = 10\n");
    let r = run(&[
        "bake",
        bad.to_str().unwrap(),
        "-o",
        d.join("x.png").to_str().unwrap(),
    ]);
    assert_eq!(r.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&r.stderr).contains("bad.ini:13:"),
        "{}",
        String::from_utf8_lossy(&r.stderr)
    );
}
