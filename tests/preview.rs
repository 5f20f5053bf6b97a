//! `lumel preview`: the default camera sees every shipped scene, a flat constant scene
//! renders one colour, a mesh with object texels shows albedo × its texels, the Vulkan
//! and cpu pictures agree, bad cameras exit 2.

use crate::common::*;
use lumel::preview::{decode_srgb, encode_srgb, SKY};
use std::path::Path;

fn backends() -> Vec<&'static str> {
    if have_device() {
        vec!["cpu", "vulkan"]
    } else {
        vec!["cpu"]
    }
}

fn preview(scene: &Path, lm: &Path, out: &Path, backend: &str, extra: &[&str]) -> image::RgbImage {
    let mut args = vec![
        "preview",
        scene.to_str().unwrap(),
        "--lightmap",
        lm.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--backend",
        backend,
        "--quiet",
    ];
    if backend == "vulkan" {
        args.push("--validate");
    }
    args.extend_from_slice(extra);
    run_ok(&args);
    image::open(out).unwrap().to_rgb8()
}

fn is_sky(p: &image::Rgb<u8>) -> bool {
    let sky = SKY.map(encode_srgb);
    (0..3).all(|c| (p[c] as i32 - sky[c] as i32).abs() <= 2)
}

#[test]
fn the_default_camera_sees_the_terrain_of_every_shipped_scene() {
    let dir = tempfile::tempdir().unwrap();
    let scenes = light_scenes();
    assert!(scenes.len() >= 5);
    for scene in scenes {
        let name = scene.file_stem().unwrap().to_string_lossy().to_string();
        let lm = dir.path().join(format!("{name}.exr"));
        run_ok(&[
            "bake",
            scene.to_str().unwrap(),
            "-o",
            lm.to_str().unwrap(),
            "--backend",
            "cpu",
            "--size",
            "32",
            "--sky-samples",
            "0",
            "--supersample",
            "1",
            "--quiet",
        ]);
        for backend in backends() {
            let out = dir.path().join(format!("{name}-{backend}.png"));
            let img = preview(
                &scene,
                &lm,
                &out,
                backend,
                &["--width", "160", "--height", "100"],
            );
            let ground = img.pixels().filter(|p| !is_sky(p)).count();
            let share = ground as f64 / (160.0 * 100.0);
            eprintln!("{name} {backend}: {:.1} % terrain", share * 100.0);
            assert!(
                share > 0.5,
                "{name} {backend}: only {:.1} % of the picture is terrain",
                share * 100.0
            );
        }
    }
}

#[test]
fn a_flat_terrain_with_constant_lightmap_and_material_is_one_colour() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    image::RgbImage::from_pixel(8, 8, image::Rgb([200, 150, 90]))
        .save(d.join("mat.png"))
        .unwrap();
    let want: Vec<u8> = [(200u8, 0.5f32), (150, 0.8), (90, 0.25)]
        .iter()
        .map(|&(m, l)| encode_srgb(decode_srgb(m) * l))
        .collect();
    one_colour(d, "material = mat.png\nmaterialscale = 3", &want);
}

/// The terrain shows the albedo its bounces use (issue 43's trap: grey 0.5 in the
/// preview and the export against 0.3 in the bounce): the `albedo` key when given
/// (over the material), else 0.3 without a material. Mutation: `Texture::terrain`
/// without the key, or with the old 0.5 grey, fails it.
#[test]
fn the_terrain_shows_the_albedo_its_bounces_use() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let lit = |a: [f32; 3]| -> Vec<u8> {
        a.iter()
            .zip([0.5f32, 0.8, 0.25])
            .map(|(a, l)| encode_srgb(a * l))
            .collect()
    };
    one_colour(d, "", &lit([0.3; 3]));
    image::RgbImage::from_pixel(8, 8, image::Rgb([200, 150, 90]))
        .save(d.join("mat.png"))
        .unwrap();
    one_colour(
        d,
        "albedo = 0.2, 0.4, 0.6\nmaterial = mat.png",
        &lit([0.2, 0.4, 0.6]),
    );
}

/// A flat terrain with `keys` under a constant lightmap (0.5, 0.8, 0.25): every pixel
/// whose neighbourhood is terrain is `want`, in both renderers.
fn one_colour(d: &Path, keys: &str, want: &[u8]) {
    write_heightmap(&d.join("flat.png"), 9, 9, |_, _| 0.3);
    let lm = d.join("lm.exr");
    lumel::lightmap::files::write(
        &lumel::lightmap::Lightmap::filled(16, 16, [0.5, 0.8, 0.25]),
        &lm,
        lumel::lightmap::files::Format::Exr,
    )
    .unwrap();
    let scene = write_scene(
        d,
        "flat",
        &format!("size = 40\nheight = 10\nheightmap = flat.png\n{keys}"),
        &sun(60.0, 10.0, [255, 255, 255]),
    );
    for backend in backends() {
        let img = preview(
            &scene,
            &lm,
            &d.join(format!("{backend}.png")),
            backend,
            &["--width", "120", "--height", "80"],
        );
        let (w, h) = img.dimensions();
        let mut interior = 0;
        for y in 1..h - 1 {
            for x in 1..w - 1 {
                // Pixels whose whole neighbourhood is terrain (no edge with the sky).
                let all = (0..9).all(|k| !is_sky(img.get_pixel(x + k % 3 - 1, y + k / 3 - 1)));
                if !all {
                    continue;
                }
                interior += 1;
                let p = img.get_pixel(x, y);
                for c in 0..3 {
                    assert!(
                        (p[c] as i32 - want[c] as i32).abs() <= 1,
                        "{backend} ({keys}): pixel ({x}, {y}) is {p:?}, expected {want:?}"
                    );
                }
            }
        }
        assert!(
            interior > (w * h / 3) as usize,
            "{backend}: {interior} interior pixels"
        );
    }
}

/// docs/objects.md: a box lit by its object texels shows albedo × texel. Under a sun
/// straight overhead (no sky) its top's texels hold 1 and its walls' 0, so the top is
/// the albedo (0.8, 0.4, 0.2) exactly and the walls black; the ground (grey 0.5 × 1) is
/// neither.
#[test]
fn a_mesh_with_object_texels_shows_albedo_times_its_texels() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_heightmap(&d.join("flat.png"), 17, 17, |_, _| 0.0);
    let cube = lumel::geometry::mesh::shapes::cuboid(glam::Vec3::ONE);
    std::fs::write(
        d.join("box.obj"),
        lumel::geometry::mesh::write::to_obj(&cube),
    )
    .unwrap();
    let scene = write_scene(
        d,
        "box",
        "size = 16\nheightmap = flat.png\nlightmapsize = 32\n",
        &format!(
            "{}[mesh]\nfile = box.obj\nx = 8\nz = 8\nscale = 6, 3, 6\nalbedo = 0.8, 0.4, 0.2\n[bake]\nobjects = yes\n",
            sun(90.0, 0.0, [255, 255, 255])
        ),
    );
    let lm = d.join("lm.exr");
    let s = scene.to_str().unwrap();
    run_ok(&[
        "bake",
        s,
        "-o",
        lm.to_str().unwrap(),
        "--backend",
        "cpu",
        "--quiet",
    ]);
    assert!(d.join("lm-objects.exr").exists());
    let top = [0.8f32, 0.4, 0.2].map(encode_srgb);
    let near =
        |p: &image::Rgb<u8>, c: [u8; 3]| (0..3).all(|k| (p[k] as i32 - c[k] as i32).abs() <= 1);
    let size = ["--width", "160", "--height", "100"];
    let mut pictures = Vec::new();
    for backend in backends() {
        let img = preview(
            &scene,
            &lm,
            &d.join(format!("{backend}.png")),
            backend,
            &size,
        );
        let lit = img.pixels().filter(|p| near(p, top)).count();
        let black = img.pixels().filter(|p| near(p, [0, 0, 0])).count();
        eprintln!("{backend}: {lit} top pixels, {black} wall pixels");
        assert!(
            lit > 800 && black > 300,
            "{backend}: {lit} top, {black} walls"
        );
        pictures.push(img);
    }
    // Both renderers sample the atlas at the same points: all but the pixels on the
    // box's edges (where the 4 samples straddle faces) agree.
    if let [c, v] = &pictures[..] {
        let off = c
            .pixels()
            .zip(v.pixels())
            .filter(|(a, b)| !near(a, b.0))
            .count();
        eprintln!("vulkan vs cpu: {off} pixels differ");
        assert!(off < 160, "{off} of 16000 pixels differ");
    }
    // Negative control: the same lightmap without its atlas draws the box as clay
    // (albedo 0.5 × the sun on the top: the ground's grey), nowhere the albedo.
    let alone = d.join("alone.exr");
    std::fs::copy(&lm, &alone).unwrap();
    let img = preview(&scene, &alone, &d.join("clay.png"), "cpu", &size);
    assert_eq!(img.pixels().filter(|p| near(p, top)).count(), 0);
}

#[test]
fn vulkan_and_cpu_previews_agree() {
    if !have_device() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/village.ini");
    let lm = d.join("lm.exr");
    run_ok(&[
        "bake",
        scene.to_str().unwrap(),
        "-o",
        lm.to_str().unwrap(),
        "--backend",
        "cpu",
        "--size",
        "64",
        "--sky-samples",
        "8",
        "--quiet",
    ]);
    let size = ["--width", "200", "--height", "140"];
    let c = preview(&scene, &lm, &d.join("cpu.png"), "cpu", &size);
    let v = preview(&scene, &lm, &d.join("vk.png"), "vulkan", &size);
    let n = (200 * 140 * 3) as f64;
    let mae: f64 = c
        .as_raw()
        .iter()
        .zip(v.as_raw())
        .map(|(a, b)| (*a as f64 - *b as f64).abs())
        .sum::<f64>()
        / n
        / 255.0;
    eprintln!("vulkan vs cpu preview: mean |Δ| = {mae:.5}");
    assert!(mae < 0.01, "mean |Δ| {mae}");
    // Negative control: another camera gives a clearly different picture.
    let moved = preview(
        &scene,
        &lm,
        &d.join("moved.png"),
        "cpu",
        &[
            "--width",
            "200",
            "--height",
            "140",
            "--camera",
            "-40,60,-40",
        ],
    );
    let diff: f64 = c
        .as_raw()
        .iter()
        .zip(moved.as_raw())
        .map(|(a, b)| (*a as f64 - *b as f64).abs())
        .sum::<f64>()
        / n
        / 255.0;
    assert!(diff > 0.03, "moving the camera changed only {diff}");
}

#[test]
fn bad_camera_arguments_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_heightmap(&d.join("h.png"), 9, 9, |i, _| i as f64 / 8.0);
    let scene = write_scene(
        d,
        "s",
        "size = 40\nheight = 10\nheightmap = h.png",
        &sun(45.0, 0.0, [255, 255, 255]),
    );
    let lm = d.join("lm.exr");
    lumel::lightmap::files::write(
        &lumel::lightmap::Lightmap::filled(4, 4, [1.0; 3]),
        &lm,
        lumel::lightmap::files::Format::Exr,
    )
    .unwrap();
    let out = d.join("v.png");
    for (extra, what) in [
        (vec!["--width", "0"], "width"),
        (vec!["--fov", "nan"], "field of view"),
        (vec!["--fov", "0"], "field of view"),
        (vec!["--camera", "20,1,20"], "inside the terrain"),
        (
            vec!["--camera", "20,30,20", "--look-at", "20,30,20"],
            "looks at",
        ),
        (vec!["--camera", "1,2"], "X,Y,Z"),
        (vec!["--camera", "nan,1,1"], "X,Y,Z"),
    ] {
        let mut args = vec![
            "preview",
            scene.to_str().unwrap(),
            "--lightmap",
            lm.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--backend",
            "cpu",
        ];
        args.extend_from_slice(&extra);
        let o = run(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {err}");
        assert!(err.contains(what), "{extra:?}: expected “{what}” in {err}");
        assert!(!out.exists(), "{extra:?}: wrote a picture");
    }
    let o = run(&[
        "preview",
        scene.to_str().unwrap(),
        "--lightmap",
        lm.to_str().unwrap(),
        "-o",
        d.join("v.jpg").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
}
