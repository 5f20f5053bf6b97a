//! Terrain outputs for GIS (docs/gis.md): the sky-view factor and insolation against
//! closed forms in both bakers, `size = auto` from real GeoTIFFs made by GDAL, nodata
//! and georeferencing carried through bakes and merges, and the bad inputs.

use crate::common::*;
use lumel::bake::quality::Quality;
use lumel::lightmap::Lightmap;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Mean and 99th percentile of |lumel − expected(u)| over `lumels`, first channel.
fn errors(lm: &Lightmap, lumels: &[(u32, u32)], expected: impl Fn(u32) -> f64) -> (f64, f64) {
    let mut d: Vec<f64> = lumels
        .iter()
        .map(|&(u, v)| (lm.get(u, v)[0] as f64 - expected(u)).abs())
        .collect();
    d.sort_by(f64::total_cmp);
    let mean = d.iter().sum::<f64>() / d.len() as f64;
    (mean, d[((d.len() as f64 * 0.99) as usize).min(d.len() - 1)])
}

/// `f` averaged over x ∈ [a, b] (64 midpoints).
fn patch_mean(a: f64, b: f64, f: impl Fn(f64) -> f64) -> f64 {
    (0..64)
        .map(|k| f(a + (b - a) * (k as f64 + 0.5) / 64.0))
        .sum::<f64>()
        / 64.0
}

fn backends() -> Vec<&'static str> {
    let mut b = vec!["cpu"];
    if have_device() {
        b.push("vulkan");
    }
    b
}

fn flags<'a>(backend: &'a str, q: Quality, extra: &[&'a str]) -> Vec<&'a str> {
    let mut f = vec!["--backend", backend, "--quality", q.name()];
    if backend == "vulkan" {
        f.push("--validate");
    }
    f.extend_from_slice(extra);
    f
}

/// Valley half width L in cells (a cell is 1 × 1) and length: 64 times as long as
/// wide, so that the azimuths that leave through the valley's ends before they meet a
/// ridge (within atan(2L/512) ≈ 2° of its axis) change the factor by under 1e-4.
const HALF: u32 = 16;
const LENGTH: u32 = 1024;

/// The sky-view factor on a face of a long V valley with side slopes β, at distance s
/// from the floor line.
///
/// docs/gis.md: svf = 1 − (1/2π)∫ sin γ(φ) dφ, γ the horizon's elevation in azimuth φ.
/// Across a long valley the terrain along azimuth φ (measured from the direction across
/// it) rises with the cross-section's slope times |cos φ|: where the cross-section's
/// steepest rise from the point has slope m, γ(φ) = atan(m·|cos φ|), and over the half
/// of the azimuths that face that side ∫ sin atan(m|cos φ|) dφ = 2·atan(m) (substitute
/// u = sin φ: ∫₀¹ du/√(1/sin²θ − u²) = θ with tan θ = m). Up the point's own face
/// m = tan β (its own plane); across the floor the far ridge, L + s away and
/// (L − s)·tan β above, gives m = tan β·(L − s)/(L + s). So
/// svf(s) = 1 − (β + atan(tan β·(L − s)/(L + s)))/π, and on the floor 1 − 2β/π.
fn valley_svf(beta: f64, s: f64) -> f64 {
    let l = HALF as f64;
    let gamma = (beta.tan() * (l - s) / (l + s)).atan();
    1.0 - (beta + gamma) / std::f64::consts::PI
}

/// The middle tenth of the rows, `cols` columns.
fn middle(cols: std::ops::Range<u32>, length: u32) -> Vec<(u32, u32)> {
    (length * 9 / 20..length * 11 / 20)
        .flat_map(|v| cols.clone().map(move |u| (u, v)))
        .collect()
}

/// The window `middle` checks: only it is baked (`--region`: a whole bake's lumels).
fn middle_window(cols: std::ops::Range<u32>, length: u32) -> [u32; 4] {
    let rows = length * 9 / 20..length * 11 / 20;
    [
        cols.start,
        rows.start,
        cols.end - cols.start,
        rows.end - rows.start,
    ]
}

#[test]
fn svf_is_one_on_open_ground_and_analytic_in_a_v_valley_in_both_bakers() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_heightmap(&d.join("flat.png"), 17, 17, |_, _| 0.0);
    let flat = write_scene(d, "flat", "size = 16\nheightmap = flat.png\nheight = 1", "");
    let beta_deg = 30.0f64;
    let beta = beta_deg.to_radians();
    let scene = v_valley(d, HALF, LENGTH, beta_deg, "");
    let lumels = middle(HALF - 6..HALF + 6, LENGTH);
    let window = middle_window(HALF - 6..HALF + 6, LENGTH);
    let expected = |u: u32| {
        patch_mean(u as f64, u as f64 + 1.0, |x| {
            valley_svf(beta, (x - HALF as f64).abs())
        })
    };
    assert!((valley_svf(beta, 0.0) - (1.0 - 2.0 * beta / std::f64::consts::PI)).abs() < 1e-12);
    let b = Quality::Normal.bound();
    // Negative control: A, the cosine-weighted sky an ambient `light` bake holds, is
    // another quantity (cos²β = 0.75 on the floor against svf's 0.667).
    let light = v_valley(d, HALF, LENGTH, beta_deg, &sky([255, 255, 255]));
    let a = bake_window(&light, &["--backend", "cpu", "--quality", "draft"], window);
    let (a_mae, _) = errors(&a, &lumels, expected);
    assert!(a_mae > 10.0 * b.mae, "A against svf: {a_mae}");
    for backend in backends() {
        let lm = bake_exr(
            &flat,
            &flags(backend, Quality::Normal, &["--output", "svf"]),
        );
        let off = lm
            .data
            .iter()
            .map(|p| (p[0] - 1.0).abs())
            .fold(0.0, f32::max);
        assert!(off < 1e-4, "{backend}: open flat ground off 1 by {off}");
        let lm = bake_window(
            &scene,
            &flags(backend, Quality::Normal, &["--output", "svf"]),
            window,
        );
        let (mae, p99) = errors(&lm, &lumels, expected);
        eprintln!("valley β {beta_deg} {backend} normal: mae {mae:.5} p99 {p99:.5}");
        assert!(
            mae <= b.mae && p99 <= b.p99,
            "{backend}: mae {mae} p99 {p99} over {b:?}"
        );
    }
}

/// A wall (a box mesh) `h` high, 1 thick, along z at x ∈ [X0, X0 + 1], the whole
/// terrain long, on flat ground 40 × 1024.
const X0: f64 = 8.0;
const WALL: f64 = 8.0;

fn wall_scene(dir: &Path) -> PathBuf {
    let (x0, x1, z1, h) = (X0, X0 + 1.0, LENGTH as f64, WALL);
    let v = [
        (x0, 0.0, 0.0),
        (x1, 0.0, 0.0),
        (x1, 0.0, z1),
        (x0, 0.0, z1),
        (x0, h, 0.0),
        (x1, h, 0.0),
        (x1, h, z1),
        (x0, h, z1),
    ];
    let mut obj: String = v
        .iter()
        .map(|(x, y, z)| format!("v {x} {y} {z}\n"))
        .collect();
    for f in [
        [1, 3, 2],
        [1, 4, 3],
        [5, 6, 7],
        [5, 7, 8],
        [1, 2, 6],
        [1, 6, 5],
        [2, 3, 7],
        [2, 7, 6],
        [3, 4, 8],
        [3, 8, 7],
        [4, 1, 5],
        [4, 5, 8],
    ] {
        obj += &format!("f {} {} {}\n", f[0], f[1], f[2]);
    }
    std::fs::write(dir.join("wall.obj"), obj).unwrap();
    write_heightmap(&dir.join("ground.png"), 41, LENGTH + 1, |_, _| 0.0);
    write_scene(
        dir,
        "wall",
        &format!(
            "size = 40, {LENGTH}\nheightmap = ground.png\nheight = 1\nlightmapsize = 40x{LENGTH}"
        ),
        "[mesh]\nfile = wall.obj\n[bake]\noutput = svf\n",
    )
}

#[test]
fn svf_beside_a_long_wall_mesh_is_analytic_in_both_bakers() {
    // Flat ground at distance x from the foot of a long vertical wall of height h:
    // toward the wall, azimuth φ from its normal, the wall's top is x/|cos φ| away and
    // h above, so γ = atan(h·|cos φ|/x); over that half of the azimuths
    // ∫ sin γ dφ = 2·atan(h/x) (as for the valley), the other half is open:
    // svf = 1 − atan(h/x)/π.
    let dir = tempfile::tempdir().unwrap();
    let scene = wall_scene(dir.path());
    let svf = |x: f64| 1.0 - (WALL / x).atan() / std::f64::consts::PI;
    let first = X0 as u32 + 2;
    let lumels = middle(first..first + 16, LENGTH);
    let window = middle_window(first..first + 16, LENGTH);
    let expected = |u: u32| patch_mean(u as f64, u as f64 + 1.0, |x| svf(x - X0 - 1.0));
    let b = Quality::Normal.bound();
    // Negative control: without the mesh's share (open ground, 1) the lumels near the
    // wall are far off.
    let open = Lightmap::filled(40, LENGTH, [1.0; 3]);
    assert!(errors(&open, &lumels, expected).0 > 10.0 * b.mae);
    for backend in backends() {
        let lm = bake_window(&scene, &flags(backend, Quality::Normal, &[]), window);
        let (mae, p99) = errors(&lm, &lumels, expected);
        eprintln!("wall {backend} normal: mae {mae:.5} p99 {p99:.5}");
        assert!(
            mae <= b.mae && p99 <= b.p99,
            "{backend}: mae {mae} p99 {p99} over {b:?}"
        );
    }
}

/// Beam insolation on a horizontal open plane, by hand: the solar position (docs/lights.md) at
/// every sample, I = 1361·τ^(1/sin α), times sin α (the plane's N·s) and the step.
fn flat_insolation(latitude: f64, day: f64, step_min: f64, tau: f64) -> f64 {
    let t = (24.0 * 60.0 / step_min).floor();
    let hours = 24.0 / t;
    let delta =
        (-23.44f64).to_radians() * (2.0 * std::f64::consts::PI / 365.0 * (day + 10.0)).cos();
    let phi = latitude.to_radians();
    (0..t as usize)
        .map(|k| {
            let time = (k as f64 + 0.5) * hours;
            let h = (15.0 * (time - 12.0)).to_radians();
            let sin_a = phi.sin() * delta.sin() + phi.cos() * delta.cos() * h.cos();
            if sin_a <= 0.0 {
                0.0
            } else {
                1361.0 * tau.powf(1.0 / sin_a) * sin_a * hours
            }
        })
        .sum()
}

fn sun_path(latitude: f64, day: f64, extra: &str) -> String {
    format!("[light]\ntype = 4\nlatitude = {latitude}\nday = {day}\nstep = 20\n{extra}[bake]\noutput = insolation\n")
}

/// A plane 16 × 16 rising toward row 0 (north) by `rise` over its length.
fn plane(dir: &Path, name: &str, rise: f64, light: &str) -> PathBuf {
    write_heightmap(&dir.join(format!("{name}.png")), 17, 17, |_, j| {
        if rise >= 0.0 {
            1.0 - j as f64 / 16.0
        } else {
            j as f64 / 16.0
        }
    });
    write_scene(
        dir,
        name,
        &format!("size = 16\nheightmap = {name}.png\nheight = {}", rise.abs()),
        light,
    )
}

fn mean(lm: &Lightmap) -> f64 {
    lm.data.iter().map(|p| p[0] as f64).sum::<f64>() / lm.data.len() as f64
}

#[test]
fn insolation_on_open_planes_matches_the_hand_sum_and_follows_slope_and_latitude() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // The equator at the equinox, τ = 0.6.
    let flat = plane(d, "eq", 0.0, &sun_path(0.0, 81.0, "transmittance = 0.6\n"));
    let want = flat_insolation(0.0, 81.0, 20.0, 0.6);
    assert!(want > 5000.0 && want < 9000.0, "{want} Wh/m²");
    for backend in backends() {
        let lm = bake_exr(&flat, &flags(backend, Quality::Normal, &[]));
        let off = lm
            .data
            .iter()
            .map(|p| (p[0] as f64 - want).abs() / want)
            .fold(0.0, f64::max);
        eprintln!(
            "equator {backend}: {} Wh/m² (hand {want:.1})",
            lm.data[0][0]
        );
        assert!(off < 1e-4, "{backend}: off the hand sum by {off}");
    }
    // 45° N at the winter solstice: a south face (rising northward, 20°) gets more
    // than flat ground, a north face less.
    let winter = sun_path(45.0, 355.0, "");
    let rise = 16.0 * 20f64.to_radians().tan();
    let south = plane(d, "south", rise, &winter);
    let north = plane(d, "north", -rise, &winter);
    let level = plane(d, "level", 0.0, &winter);
    let q = ["--backend", "cpu", "--quality", "normal"];
    let (s, n, f) = (
        mean(&bake_exr(&south, &q)),
        mean(&bake_exr(&north, &q)),
        mean(&bake_exr(&level, &q)),
    );
    eprintln!("45 N, 21 Dec: south {s:.0}, flat {f:.0}, north {n:.0} Wh/m²");
    assert!((f - flat_insolation(45.0, 355.0, 20.0, 0.7)).abs() / f < 1e-4);
    assert!(s > 1.3 * f && f > 1.3 * n, "{s} {f} {n}");
    // Moving the latitude 5° moves the result beyond the normal bound (relative to the
    // scene's maximum).
    let moved = plane(d, "moved", rise, &sun_path(50.0, 355.0, ""));
    let m = mean(&bake_exr(&moved, &q));
    assert!(
        (m - s).abs() / s > Quality::Normal.bound().mae * 10.0,
        "{m} {s}"
    );
}

/// `gdalinfo -json` of `path`.
fn gdalinfo(path: &Path) -> serde_json::Value {
    let o = Command::new("gdalinfo")
        .arg("-json")
        .arg(path)
        .output()
        .expect("gdalinfo runs (apt-get install gdal-bin; .ci/setup-tests installs it)");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

fn gdalwarp(src: &Path, dst: &Path, args: &[&str]) {
    let o = Command::new("gdalwarp")
        .args(["-q", "-overwrite", "-r", "bilinear"])
        .args(args)
        .arg(src)
        .arg(dst)
        .output()
        .expect("gdalwarp runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

fn shipped_dem() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/jacksboro.tif")
}

/// Checks that the lightmap `lm` (W×H) lies on the DEM `dem`: its corners are the
/// DEM's first and last vertices (pixel centres), within half a lumel.
fn lies_on(lm: &Path, dem: &Path) {
    let (l, g) = (gdalinfo(lm), gdalinfo(dem));
    let lt = l["geoTransform"].as_array().unwrap();
    let gt = g["geoTransform"].as_array().unwrap();
    let f = |v: &serde_json::Value| v.as_f64().unwrap();
    let (n, m) = (f(&g["size"][0]), f(&g["size"][1]));
    let (w, h) = (f(&l["size"][0]), f(&l["size"][1]));
    // First vertex: the DEM's corner plus half a pixel; last: n − ½ pixels on.
    let dem_first = (f(&gt[0]) + 0.5 * f(&gt[1]), f(&gt[3]) + 0.5 * f(&gt[5]));
    let dem_last = (
        f(&gt[0]) + (n - 0.5) * f(&gt[1]),
        f(&gt[3]) + (m - 0.5) * f(&gt[5]),
    );
    let lm_first = (f(&lt[0]), f(&lt[3]));
    let lm_last = (f(&lt[0]) + w * f(&lt[1]), f(&lt[3]) + h * f(&lt[5]));
    let half = (f(&lt[1]).abs() / 2.0, f(&lt[5]).abs() / 2.0);
    for (a, b) in [(lm_first, dem_first), (lm_last, dem_last)] {
        assert!(
            (a.0 - b.0).abs() <= half.0 && (a.1 - b.1).abs() <= half.1,
            "corner {a:?} vs the DEM's {b:?} (half a lumel {half:?})"
        );
    }
    assert_eq!(
        l["coordinateSystem"]["wkt"], g["coordinateSystem"]["wkt"],
        "the lightmap's CRS is the DEM's"
    );
}

#[test]
fn utm_and_geographic_geotiffs_bake_without_size_and_lie_on_their_dem() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let utm = d.join("utm.tif");
    gdalwarp(
        &shipped_dem(),
        &utm,
        &["-t_srs", "EPSG:32617", "-tr", "300", "300"],
    );
    let geo = d.join("geo.tif");
    std::fs::copy(shipped_dem(), &geo).unwrap();
    for (name, dem, lat) in [("utm", &utm, "latitude = 36.6\n"), ("geo", &geo, "")] {
        let scene = write_scene(
            d,
            name,
            &format!("heightmap = {name}.tif\nnodata = fill"),
            &format!("[light]\ntype = 4\nday = 172\nstep = 60\n{lat}[bake]\noutput = insolation\n"),
        );
        let out = d.join(format!("{name}-ins.tif"));
        let stats = d.join(format!("{name}.json"));
        let r = run_ok(&[
            "bake",
            scene.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--backend",
            "cpu",
            "--quality",
            "draft",
            "--stats",
            stats.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(!err.contains("differs"), "{err}");
        lies_on(&out, dem);
        let info = gdalinfo(&out);
        assert_eq!(info["bands"].as_array().unwrap().len(), 1, "one band");
        assert_eq!(
            info["metadata"]["IMAGE_STRUCTURE"]["COMPRESSION"],
            "DEFLATE"
        );
        // 21 June around 36.6° N: a day's beam energy of a few kWh/m².
        let lm = lumel::lightmap::files::read(&out).unwrap();
        let m = mean(&lm);
        assert!((3000.0..12000.0).contains(&m), "{name}: mean {m} Wh/m²");
    }
    // A size that contradicts the raster is a warning naming both.
    let scene = write_scene(
        d,
        "wrong",
        "heightmap = geo.tif\nsize = 20000",
        &sky([255; 3]),
    );
    let out = d.join("wrong.png");
    let r = run_ok(&[
        "bake",
        scene.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
        "--quality",
        "draft",
        "--size",
        "16",
    ]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("wrong.ini:3") && err.contains("differs") && err.contains("EPSG:4326"),
        "{err}"
    );
}

/// A 9×7 float DEM, PixelIsArea, UTM 17N, 30 m pixels, GDAL_NODATA −9999 at pixel
/// (4, 3).
fn dem_with_hole(path: &Path) {
    use tiff::encoder::{colortype, TiffEncoder};
    use tiff::tags::Tag;
    let data: Vec<f32> = (0..63)
        .map(|k| {
            if k == 3 * 9 + 4 {
                -9999.0
            } else {
                ((k % 9) * 7 + (k / 9) * 3) as f32
            }
        })
        .collect();
    let file = std::fs::File::create(path).unwrap();
    let mut enc = TiffEncoder::new(file).unwrap();
    let mut img = enc.new_image::<colortype::Gray32Float>(9, 7).unwrap();
    let e = img.encoder();
    e.write_tag(Tag::ModelPixelScaleTag, &[30.0f64, 30.0, 0.0][..])
        .unwrap();
    e.write_tag(
        Tag::ModelTiepointTag,
        &[0.0f64, 0.0, 0.0, 500_000.0, 4_000_000.0, 0.0][..],
    )
    .unwrap();
    e.write_tag(
        Tag::GeoKeyDirectoryTag,
        &[
            1u16, 1, 0, 4, 1024, 0, 1, 1, 1025, 0, 1, 1, 3072, 0, 1, 32617, 3076, 0, 1, 9001,
        ][..],
    )
    .unwrap();
    e.write_tag(Tag::GdalNodata, "-9999").unwrap();
    img.write_data(&data).unwrap();
}

#[test]
fn nodata_and_georeferencing_survive_a_bake_and_a_merge_of_its_parts() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    dem_with_hole(&d.join("dem.tif"));
    let scene = write_scene(
        d,
        "holes",
        "heightmap = dem.tif\nnodata = fill\nlightmapsize = 16x12",
        &(sky([200, 200, 200]) + &sun(40.0, 30.0, [255, 255, 255])),
    );
    let sc = scene.to_str().unwrap();
    let whole = d.join("whole.tif");
    let base = ["--backend", "cpu", "--quality", "draft", "-q"];
    run_ok(&[&["bake", sc, "-o", whole.to_str().unwrap()][..], &base].concat());
    let info = gdalinfo(&whole);
    assert_eq!(info["bands"][0]["noDataValue"], -9999.0);
    let lm = lumel::lightmap::files::read(&whole).unwrap();
    // The hole is vertex (4, 3) of 8×6 cells; 16×12 lumels of half a cell: the lumels
    // whose patch uses it are columns 6..=9, rows 4..=7.
    for v in 0..12 {
        for u in 0..16 {
            let hole = (6..=9).contains(&u) && (4..=7).contains(&v);
            assert_eq!(lm.get(u, v)[0] == -9999.0, hole, "lumel ({u}, {v})");
        }
    }
    // Parts and their merge: the same file, georeferencing and nodata included.
    let mut parts = Vec::new();
    for i in 0..3 {
        let p = d.join(format!("part{i}.exr"));
        let i = i.to_string();
        run_ok(
            &[
                &[
                    "bake",
                    sc,
                    "-o",
                    p.to_str().unwrap(),
                    "--tiles",
                    "3",
                    "--tile-index",
                    &i,
                ][..],
                &base,
            ]
            .concat(),
        );
        parts.push(p);
    }
    let merged = d.join("merged.tif");
    let mut args = vec!["merge"];
    args.extend(parts.iter().map(|p| p.to_str().unwrap()));
    args.extend(["-o", merged.to_str().unwrap()]);
    run_ok(&args);
    assert_eq!(
        std::fs::read(&merged).unwrap(),
        std::fs::read(&whole).unwrap()
    );
    let m = gdalinfo(&merged);
    for key in ["geoTransform", "coordinateSystem", "cornerCoordinates"] {
        assert_eq!(m[key], info[key], "{key}");
    }
    assert_eq!(m["bands"][0]["noDataValue"], -9999.0);
}

/// Runs a bake expected to be refused: exit 2, stderr holding every one of `say`,
/// nothing written.
fn refused(args: &[&str], out: &Path, say: &[&str]) {
    let r = run(args);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{args:?}: {err}");
    for s in say {
        assert!(err.contains(s), "{args:?}: expected {s:?} in {err}");
    }
    assert!(!out.exists(), "{args:?} wrote {}", out.display());
}

#[test]
fn bad_gis_input_is_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    if have_device() {
        // Beside meshes the Vulkan svf takes the fixed set by rasters, which does not
        // keep `high`: refused, not baked outside it (over a bare terrain its sky is
        // the horizons on the device, which keep it: tests/quality.rs).
        let s = wall_scene(d);
        let out = d.join("svf.tif");
        refused(
            &[
                "bake",
                s.to_str().unwrap(),
                "-o",
                out.to_str().unwrap(),
                "--backend",
                "vulkan",
                "--quality",
                "high",
            ],
            &out,
            &["svf", "high", "--backend cpu"],
        );
    }
    write_heightmap(&d.join("h.png"), 9, 9, |i, _| i as f64 / 8.0);
    let out = d.join("o.tif");
    let o = out.to_str().unwrap();
    let png = |name: &str, terrain: &str, rest: &str| {
        write_scene(d, name, &format!("heightmap = h.png\n{terrain}"), rest)
    };
    let s = png("foo", "size = 8", "[bake]\noutput = foo\n");
    refused(
        &["bake", s.to_str().unwrap(), "-o", o],
        &out,
        &["foo.ini:5", "light, svf or insolation"],
    );
    let s = png(
        "nopath",
        "size = 8",
        &(sky([255; 3]) + "[bake]\noutput = insolation\n"),
    );
    refused(
        &["bake", s.to_str().unwrap(), "-o", o],
        &out,
        &["nopath.ini:10", "type = 4"],
    );
    let s = png("flag", "size = 8", &sky([255; 3]));
    refused(
        &[
            "bake",
            s.to_str().unwrap(),
            "-o",
            o,
            "--output",
            "insolation",
        ],
        &out,
        &["type = 4"],
    );
    refused(
        &["bake", s.to_str().unwrap(), "-o", o, "--output", "sunshine"],
        &out,
        &["sunshine"],
    );
    let s = png("topng", "size = 8", &sun_path(40.0, 100.0, ""));
    let png_out = d.join("o.png");
    refused(
        &["bake", s.to_str().unwrap(), "-o", png_out.to_str().unwrap()],
        &png_out,
        &["Wh/m²", "PNG"],
    );
    for t in ["0", "1.5", "-0.2", "nan"] {
        let s = png(
            "tau",
            "size = 8",
            &sun_path(40.0, 100.0, &format!("transmittance = {t}\n")),
        );
        refused(
            &["bake", s.to_str().unwrap(), "-o", o],
            &out,
            &["tau.ini:", "transmittance"],
        );
    }
    let s = png("autopng", "size = auto", &sky([255; 3]));
    refused(
        &["bake", s.to_str().unwrap(), "-o", o],
        &out,
        &["autopng.ini:3", "no georeferencing"],
    );
    // A sun path without latitude on a projected (or no) CRS.
    let s = png("nolat", "size = 8", "[light]\ntype = 4\nday = 100\n");
    refused(
        &["bake", s.to_str().unwrap(), "-o", o],
        &out,
        &["nolat.ini:4", "latitude"],
    );
    // A CRS lumel cannot size: North Carolina state plane, US survey feet.
    let feet = d.join("feet.tif");
    gdalwarp(
        &shipped_dem(),
        &feet,
        &["-t_srs", "EPSG:2264", "-tr", "1000", "1000"],
    );
    let s = write_scene(
        d,
        "feet",
        "heightmap = feet.tif\nnodata = fill",
        &sky([255; 3]),
    );
    refused(
        &["bake", s.to_str().unwrap(), "-o", o],
        &out,
        &["feet.ini:2", "EPSG:2264", "foot"],
    );
    // A GeoTIFF without georeferencing and `size = auto`.
    let plain = d.join("plain.tif");
    let t = Command::new("gdal_translate")
        .args(["-q", "-co", "PROFILE=BASELINE"])
        .arg(shipped_dem())
        .arg(&plain)
        .output()
        .unwrap();
    assert!(t.status.success());
    let s = write_scene(
        d,
        "plain",
        "heightmap = plain.tif\nsize = auto\nnodata = fill",
        &sky([255; 3]),
    );
    refused(
        &["bake", s.to_str().unwrap(), "-o", o],
        &out,
        &["plain.ini:3", "no georeferencing"],
    );
}

#[test]
fn an_svf_bake_says_it_walked_horizons_not_that_it_traced_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o.exr");
    // The summary line (stdout) of a 16² cpu bake of a shipped scene.
    let summary = |name: &str| {
        let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("scenes/{name}.ini"));
        let (s, o) = (scene.to_str().unwrap(), out.to_str().unwrap());
        let r = run_ok(&["bake", s, "-o", o, "--backend", "cpu", "--size", "16"]);
        String::from_utf8_lossy(&r.stdout).to_string()
    };
    let svf = summary("jacksboro-svf");
    assert!(
        svf.contains("horizon walks") && !svf.contains("M rays/s"),
        "{svf}"
    );
    // Negative control: a light bake traces rays and says at what rate.
    let light = summary("hills");
    assert!(light.contains("M rays/s"), "{light}");
}
