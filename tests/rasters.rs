//! Elevation rasters (float and signed TIFFs, nodata), rectangular terrains and
//! GeoTIFF lightmaps, through the command line.

use crate::common::*;
use std::path::Path;
use tiff::encoder::{colortype, TiffEncoder};
use tiff::tags::Tag;

/// A 5×3 ramp along z: row j at height 10·j.
fn ramp(j: u32) -> f64 {
    10.0 * j as f64
}

/// Writes a grey TIFF of `C` samples from `f(i, j)`, with GDAL_NODATA if given.
fn write_tiff<C: colortype::ColorType>(
    path: &Path,
    w: u32,
    h: u32,
    f: impl Fn(u32, u32) -> C::Inner,
    nodata: Option<&str>,
) where
    [C::Inner]: tiff::encoder::TiffValue,
{
    let data: Vec<C::Inner> = (0..w * h).map(|k| f(k % w, k / w)).collect();
    let file = std::fs::File::create(path).unwrap();
    let mut enc = TiffEncoder::new(file).unwrap();
    let mut img = enc.new_image::<C>(w, h).unwrap();
    if let Some(v) = nodata {
        img.encoder().write_tag(Tag::GdalNodata, v).unwrap();
    }
    img.write_data(&data).unwrap();
}

/// A rectangular scene (40 × 20) over `hm`: a sun straight down and plain ambient.
fn scene(dir: &Path, name: &str, hm: &str, extra: &str) -> std::path::PathBuf {
    write_scene(
        dir,
        name,
        &format!("size = 40, 20\nheightmap = {hm}\n{extra}"),
        &(sun(90.0, 0.0, [200, 100, 50]) + &sky([20, 40, 80])),
    )
}

#[test]
fn elevation_tiffs_of_every_sample_type_give_the_same_slope() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_tiff::<colortype::Gray32Float>(&d.join("f32.tif"), 5, 3, |_, j| ramp(j) as f32, None);
    write_tiff::<colortype::Gray64Float>(&d.join("f64.tif"), 5, 3, |_, j| ramp(j), None);
    write_tiff::<colortype::GrayI16>(&d.join("i16.tif"), 5, 3, |_, j| ramp(j) as i16, None);
    write_tiff::<colortype::GrayI32>(&d.join("i32.tif"), 5, 3, |_, j| ramp(j) as i32, None);
    // 40 × 20 over 5 × 3 vertices: dx = 10, dz = 10; heights as stored (H = 1) rise 10
    // a row, a 45° slope along z. A sun straight down gives cos 45° · sun + sky (K = 0).
    let want = |c: usize| {
        let (s, a) = ([200.0, 100.0, 50.0][c], [20.0, 40.0, 80.0][c]);
        (s * std::f64::consts::FRAC_1_SQRT_2 + a) / 255.0
    };
    let mut bytes = Vec::new();
    for t in ["f32", "f64", "i16", "i32"] {
        let sc = scene(d, t, &format!("{t}.tif"), "lightmapsize = 8x4");
        let out = d.join(format!("{t}.exr"));
        run_ok(&[
            "bake",
            sc.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--backend",
            "cpu",
            "--sky-samples",
            "0",
            "-q",
        ]);
        let lm = lumel::lightmap::files::read(&out).unwrap();
        assert_eq!((lm.width, lm.height), (8, 4));
        for (c, v) in lm.data.iter().flat_map(|p| p.iter().enumerate()) {
            assert!(
                (*v as f64 - want(c)).abs() < 1e-5,
                "{t}: {v} vs {}",
                want(c)
            );
        }
        bytes.push(std::fs::read(&out).unwrap());
    }
    assert!(
        bytes.windows(2).all(|w| w[0] == w[1]),
        "every sample type, the same bytes"
    );
    // Negative control: with `height = 2` the slope doubles and the light drops.
    let sc = scene(d, "steep", "f32.tif", "lightmapsize = 8x4\nheight = 2");
    let lm = bake_exr(&sc, &["--backend", "cpu", "--sky-samples", "0"]);
    let cos = 1.0 / (1.0f64 + 4.0).sqrt();
    assert!((lm.data[0][0] as f64 - (200.0 * cos + 20.0) / 255.0).abs() < 1e-5);
}

#[test]
fn a_rectangular_terrain_gets_a_proportional_lightmap_in_both_bakers() {
    // A ridge along z over a 40 × 20 terrain: x = 5i, h = 20 − |x − 20| (slopes ±1),
    // sun from +x at 60°, no sky. Lumels left of x = 20 (u < 128 of the default 256)
    // see cos = (−½ + √3/2)/√2, the others (½ + √3/2)/√2; a baker that maps lumels with
    // the wrong side (SZ for SX) puts the ridge elsewhere.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let ridge = |i: u32, _| 20.0 - (5.0 * i as f32 - 20.0).abs();
    write_tiff::<colortype::Gray32Float>(&d.join("r.tif"), 9, 3, ridge, None);
    let sc = write_scene(
        d,
        "rect",
        "size = 40, 20\nheightmap = r.tif",
        &sun(60.0, 90.0, [255, 128, 64]),
    );
    let s3 = 3f64.sqrt() / 2.0;
    let cos = |u: u32| (if u < 128 { s3 - 0.5 } else { s3 + 0.5 }) / 2f64.sqrt();
    let check = |lm: &lumel::lightmap::Lightmap, tol: f64, who: &str| {
        assert_eq!(
            (lm.width, lm.height),
            (256, 128),
            "{who}: 256 along the longer side"
        );
        for v in 0..128 {
            for u in 0..256 {
                for (c, k) in [255.0, 128.0, 64.0].iter().enumerate() {
                    let (got, want) = (lm.get(u, v)[c] as f64, k / 255.0 * cos(u));
                    assert!(
                        (got - want).abs() < tol,
                        "{who} ({u}, {v}) {c}: {got} vs {want}"
                    );
                }
            }
        }
    };
    let cpu = bake_exr(
        &sc,
        &[
            "--backend",
            "cpu",
            "--sky-samples",
            "0",
            "--quality",
            "draft",
        ],
    );
    check(&cpu, 1e-4, "cpu");
    if have_device() {
        let out = d.join("vk.exr");
        let (vk, _) = bake_vulkan(&sc, &out, &["--sky-samples", "0", "--quality", "draft"]);
        check(&vk, 1e-3, "vulkan");
    }
    // The preview frames a rectangular terrain too.
    let view = d.join("view.png");
    run_ok(&[
        "preview",
        sc.to_str().unwrap(),
        "-o",
        view.to_str().unwrap(),
        "--width",
        "64",
        "--height",
        "40",
        "-q",
    ]);
    assert!(view.exists());
}

#[test]
fn nodata_holes_are_errors_or_filled_and_overflow_is_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let holes = |i: u32, j: u32| {
        if (i, j) == (3, 1) || (i, j) == (4, 2) {
            f32::NAN
        } else {
            ramp(j) as f32
        }
    };
    write_tiff::<colortype::Gray32Float>(&d.join("nan.tif"), 5, 3, holes, None);
    write_tiff::<colortype::GrayI16>(
        &d.join("nd.tif"),
        5,
        3,
        |i, j| if i == 0 { -9999 } else { ramp(j) as i16 },
        Some("-9999"),
    );
    for (name, hm, n, first) in [
        ("nan", "nan.tif", 2, "(3, 1)"),
        ("nd", "nd.tif", 3, "(0, 0)"),
    ] {
        let sc = scene(d, name, hm, "lightmapsize = 8x4");
        let out = d.join(format!("{name}.png"));
        let r = run(&[
            "bake",
            sc.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--backend",
            "cpu",
        ]);
        assert_eq!(r.status.code(), Some(2), "{name}");
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(
            err.contains(&format!("{name}.ini:3:"))
                && err.contains(&format!("{n} nodata pixels"))
                && err.contains(first)
                && err.contains("nodata = fill"),
            "{err}"
        );
        assert!(!out.exists());
        let sc = scene(
            d,
            &format!("{name}-fill"),
            hm,
            "lightmapsize = 8x4\nnodata = fill",
        );
        let r = run_ok(&[
            "bake",
            sc.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--backend",
            "cpu",
        ]);
        assert!(
            String::from_utf8_lossy(&r.stderr).contains("filled with the lowest valid height 0")
        );
        assert!(out.exists());
    }
    // f32 overflow: a size or a height beyond 1e30 is refused with its line.
    for (name, terrain, line) in [
        (
            "big-size",
            "size = 1e39\nheightmap = nan.tif\nnodata = fill",
            ":2:",
        ),
        (
            "big-height",
            "size = 40\nheightmap = nan.tif\nnodata = fill\nheight = 1e29",
            ":5:",
        ),
        (
            "bad-nodata",
            "size = 40\nheightmap = nan.tif\nnodata = zero",
            ":4:",
        ),
    ] {
        let sc = write_scene(d, name, terrain, &sky([10, 10, 10]));
        let r = run(&[
            "bake",
            sc.to_str().unwrap(),
            "-o",
            d.join("x.png").to_str().unwrap(),
        ]);
        assert_eq!(r.status.code(), Some(2), "{name}");
        assert!(
            String::from_utf8_lossy(&r.stderr).contains(line),
            "{name}: {}",
            String::from_utf8_lossy(&r.stderr)
        );
    }
}

#[test]
fn bmp_and_pgm_heightmaps_read_like_png() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let f = |i: u32, j: u32| ((i * 37 + j * 11) % 256) as u8;
    let img = image::GrayImage::from_fn(9, 7, |i, j| image::Luma([f(i, j)]));
    let mut bytes = Vec::new();
    for ext in ["png", "bmp", "pgm"] {
        img.save(d.join(format!("h.{ext}"))).unwrap();
        let sc = write_scene(
            d,
            ext,
            &format!("size = 30\nheight = 5\nheightmap = h.{ext}\nlightmapsize = 6"),
            &(sky([90, 90, 90]) + &sun(40.0, 20.0, [200, 200, 200])),
        );
        let out = d.join(format!("{ext}.exr"));
        run_ok(&[
            "bake",
            sc.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--backend",
            "cpu",
            "-q",
        ]);
        bytes.push(std::fs::read(&out).unwrap());
    }
    assert!(bytes.windows(2).all(|w| w[0] == w[1]));
}

#[test]
fn a_geotiff_lightmap_carries_the_dem_georeferencing_onto_the_lumel_grid() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // A 5×3 PixelIsArea DEM of 10 m pixels, UTM-like tie point.
    let data: Vec<f32> = (0..15).map(|k| ramp(k / 5) as f32).collect();
    {
        let file = std::fs::File::create(d.join("dem.tif")).unwrap();
        let mut enc = TiffEncoder::new(file).unwrap();
        let mut img = enc.new_image::<colortype::Gray32Float>(5, 3).unwrap();
        let e = img.encoder();
        e.write_tag(Tag::ModelPixelScaleTag, &[10.0f64, 10.0, 0.0][..])
            .unwrap();
        e.write_tag(
            Tag::ModelTiepointTag,
            &[0.0f64, 0.0, 0.0, 600_000.0, 5_000_000.0, 0.0][..],
        )
        .unwrap();
        // Model type projected, raster PixelIsArea, EPSG:32632.
        e.write_tag(
            Tag::GeoKeyDirectoryTag,
            &[
                1u16, 1, 0, 3, 1024, 0, 1, 1, 1025, 0, 1, 1, 3072, 0, 1, 32632,
            ][..],
        )
        .unwrap();
        img.write_data(&data).unwrap();
    }
    let sc = scene(d, "geo", "dem.tif", "lightmapsize = 8x4");
    let out = d.join("lm.tif");
    run_ok(&[
        "bake",
        sc.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
        "--sky-samples",
        "0",
        "-q",
    ]);
    let (lm, geo) = lumel::lightmap::geotiff::decode(&out).unwrap();
    assert_eq!((lm.width, lm.height), (8, 4));
    let exr = d.join("lm.exr");
    run_ok(&[
        "bake",
        sc.to_str().unwrap(),
        "-o",
        exr.to_str().unwrap(),
        "--backend",
        "cpu",
        "--sky-samples",
        "0",
        "-q",
    ]);
    assert_eq!(
        lm,
        lumel::lightmap::files::read(&exr).unwrap(),
        "the same values as EXR"
    );
    let geo = geo.expect("georeferenced");
    // Vertices span 4×2 DEM pixels (40 m × 20 m) from the first pixel's centre
    // (600 005, 4 999 995); 8×4 lumels of 5 m.
    assert_eq!(geo.pixel_scale, Some(vec![5.0, 5.0, 0.0]));
    assert_eq!(
        geo.tiepoints,
        Some(vec![0.0, 0.0, 0.0, 600_005.0, 4_999_995.0, 0.0])
    );
    assert_eq!(geo.geokey(3072), Some(32632));
    assert!(!geo.pixel_is_point());
    // With GDAL there, gdalinfo must agree on the corner and the pixel size.
    match std::process::Command::new("gdalinfo").arg(&out).output() {
        Ok(o) if o.status.success() => {
            let info = String::from_utf8_lossy(&o.stdout);
            assert!(info.contains("Size is 8, 4"), "{info}");
            assert!(
                info.contains("Origin = (600005.000000000000000,4999995.000000000000000)"),
                "{info}"
            );
            assert!(
                info.contains("Pixel Size = (5.000000000000000,-5.000000000000000)"),
                "{info}"
            );
            assert!(info.contains("Type=Float32"), "{info}");
        }
        _ => eprintln!(
            "skipping the gdalinfo check: gdalinfo is not installed (apt-get install gdal-bin)"
        ),
    }
}

#[test]
fn lightmapsize_n_means_n_along_the_longer_side() {
    // As the default 256 does: a 40 × 20 terrain with `lightmapsize = 64` is 64 × 32;
    // WxH stays as written, and a square terrain gets N×N.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_heightmap(&d.join("h.png"), 9, 5, |i, _| i as f64 / 8.0);
    let size = |terrain: &str| {
        let p = write_scene(
            d,
            "s",
            &format!("heightmap = h.png\n{terrain}"),
            &sky([1; 3]),
        );
        lumel::scene::Scene::load(&p).unwrap().terrain.lightmap_size
    };
    assert_eq!(size("size = 40, 20\nlightmapsize = 64"), (64, 32));
    assert_eq!(size("size = 20, 40\nlightmapsize = 64"), (32, 64));
    assert_eq!(size("size = 40, 20\nlightmapsize = 64x64"), (64, 64));
    assert_eq!(size("size = 40, 20"), (256, 128));
    assert_eq!(size("size = 40\nlightmapsize = 64"), (64, 64));
}
