//! `lumel generate`: rectangular heightmaps (`--size WxH`) and material textures
//! (`--material`), painted by slope and height, deterministic.

use crate::common::*;
use std::path::Path;

/// The mean sRGB colour of the material texels over world x ∈ [x0, x1] (whole depth),
/// as fractions of the terrain side.
fn mean_colour(img: &image::RgbImage, x0: f64, x1: f64) -> [f64; 3] {
    let (w, h) = img.dimensions();
    let (a, b) = ((x0 * w as f64) as u32, (x1 * w as f64) as u32);
    let mut sum = [0.0; 3];
    let mut n = 0.0;
    for y in 0..h {
        for x in a..b {
            let p = img.get_pixel(x, y);
            (0..3).for_each(|k| sum[k] += p[k] as f64 / 255.0);
            n += 1.0;
        }
    }
    sum.map(|s| s / n)
}

/// A 65×17 terrain of side 64 × 16, height 32: level low ground (x < 20), a 61° rise
/// (20..38), a level top (x > 38) 32 units up (relief half the width: a mountain).
fn stepped(dir: &Path) -> std::path::PathBuf {
    write_heightmap(&dir.join("h.png"), 65, 17, |i, _| {
        let x = i as f64;
        ((x - 20.0) / 18.0).clamp(0.0, 1.0)
    });
    write_scene(
        dir,
        "s",
        "size = 64, 16\nheight = 32\nheightmap = h.png\nmaterial = m.png",
        &sky([80, 80, 80]),
    )
}

fn paint(scene: &Path, out: &Path, seed: &str) -> image::RgbImage {
    run_ok(&[
        "generate",
        "--material",
        out.to_str().unwrap(),
        "--scene",
        scene.to_str().unwrap(),
        "--seed",
        seed,
    ]);
    image::open(out).unwrap().to_rgb8()
}

#[test]
fn the_material_is_grass_below_rock_on_the_rise_and_snow_on_top() {
    let dir = tempfile::tempdir().unwrap();
    // The scene names m.png, which does not exist yet: generate paints it anyway.
    let scene = stepped(dir.path());
    let m = dir.path().join("m.png");
    let img = paint(&scene, &m, "3");
    // 2 texels a cell: 128 × 32.
    assert_eq!(img.dimensions(), (128, 32));
    let low = mean_colour(&img, 0.02, 0.25);
    let rise = mean_colour(&img, 0.36, 0.56);
    let top = mean_colour(&img, 0.7, 0.98);
    eprintln!("low {low:?} rise {rise:?} top {top:?}");
    // Grass: green over red and blue.
    assert!(low[1] > low[0] + 0.1 && low[1] > low[2] + 0.15, "{low:?}");
    // Rock (rise 1.78 : 1, 61°): grey, channels within 0.08, darker than snow.
    let spread =
        |c: [f64; 3]| c.iter().cloned().fold(0.0, f64::max) - c.iter().cloned().fold(1.0, f64::min);
    assert!(spread(rise) < 0.08 && rise[0] > 0.3, "{rise:?}");
    // Snow on the level top: bright and neutral.
    assert!(
        top.iter().all(|&c| c > 0.85) && spread(top) < 0.06,
        "{top:?}"
    );
    // The same shape 3 units high over 64 (relief 5 % of the width, a village's): no
    // snow on top, grass.
    let low = write_scene(
        dir.path(),
        "low",
        "size = 64, 16\nheight = 3\nheightmap = h.png",
        &sky([80, 80, 80]),
    );
    let top_low = mean_colour(&paint(&low, &dir.path().join("low.png"), "3"), 0.7, 0.98);
    assert!(
        top_low[1] > top_low[2] + 0.15 && top_low[1] < 0.6,
        "{top_low:?}"
    );
    // The bake ignores the material and the scene now loads with it.
    let lm = bake_exr(&scene, &["--backend", "cpu", "--size", "16x4"]);
    assert_eq!((lm.width, lm.height), (16, 4));
}

#[test]
fn the_material_is_the_same_for_the_same_seed_and_not_for_another() {
    let dir = tempfile::tempdir().unwrap();
    let scene = stepped(dir.path());
    let (a, b, c) = (
        dir.path().join("a.png"),
        dir.path().join("b.png"),
        dir.path().join("c.png"),
    );
    paint(&scene, &a, "3");
    paint(&scene, &b, "3");
    paint(&scene, &c, "4");
    let bytes = |p: &Path| std::fs::read(p).unwrap();
    assert_eq!(bytes(&a), bytes(&b));
    assert_ne!(bytes(&a), bytes(&c));
}

#[test]
fn a_rectangular_generated_scene_keeps_square_cells_and_bakes_in_proportion() {
    let dir = tempfile::tempdir().unwrap();
    let h = dir.path().join("r.png");
    let scene = dir.path().join("r.ini");
    let m = dir.path().join("r-m.png");
    run_ok(&[
        "generate",
        "-o",
        h.to_str().unwrap(),
        "--size",
        "97x49",
        "--seed",
        "2",
        "--scene",
        scene.to_str().unwrap(),
        "--material",
        m.to_str().unwrap(),
    ]);
    let img = image::open(&h).unwrap();
    assert_eq!((img.width(), img.height()), (97, 49));
    let text = std::fs::read_to_string(&scene).unwrap();
    // 96 × 48 cells, the longer side 256: 256 × 128, square cells.
    assert!(text.contains("size = 256, 128\n"), "{text}");
    assert!(text.contains("material = r-m.png\n"), "{text}");
    assert!(!text.contains("lightmapsize"), "{text}");
    let mat = image::open(&m).unwrap();
    assert_eq!((mat.width(), mat.height()), (192, 96));
    // The proportional default lightmap: 256 × 128.
    let lm = bake_exr(&scene, &["--backend", "cpu", "--quality", "draft"]);
    assert_eq!((lm.width, lm.height), (256, 128));
    // A rectangle is a window of the square of its longer side, not a stretched square.
    let sq = dir.path().join("sq.png");
    run_ok(&[
        "generate",
        "-o",
        sq.to_str().unwrap(),
        "--size",
        "97",
        "--seed",
        "2",
    ]);
    let (r, s) = (img.to_luma16(), image::open(&sq).unwrap().to_luma16());
    let rel = |im: &image::ImageBuffer<image::Luma<u16>, Vec<u16>>, x, y, x2, y2| {
        im.get_pixel(x, y)[0] as i64 - im.get_pixel(x2, y2)[0] as i64
    };
    // Normalisation differs (each map spans 0..1), the shape does not: differences
    // keep their sign along the top row.
    let agree = (1..96)
        .filter(|&x| rel(&r, x, 0, x - 1, 0).signum() == rel(&s, x, 0, x - 1, 0).signum())
        .count();
    assert!(agree > 90, "{agree}");
}

#[test]
fn generate_without_an_output_or_a_scene_is_a_usage_error() {
    let out = run(&["generate", "--material", "/tmp/never-written.png"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("needs -o"));
    let out = run(&["generate", "-o", "x.png", "--size", "1x9"]);
    assert_eq!(out.status.code(), Some(2));
}
