//! The sky against a GIS tool's: SAGA GIS's Sky View Factor (`saga_cmd ta_lighting 3`,
//! an independent implementation of the cosine-weighted sky visibility A(p) on a DEM)
//! of the shipped Jacksboro DEM warped to UTM with GDAL, against lumel's ambient-only
//! bake at `high`.
//!
//! Where the two differ by definition: SAGA evaluates A at each DEM cell centre from the
//! cell's own slope (a 3×3 fit) and horizons over 64 sectors out to a 10 km radius;
//! lumel averages A over each lumel's patch of the triangulated surface between four
//! DEM samples, with horizons out to the terrain's edge. So a lumel is compared with
//! the mean of SAGA's four cells at its corners, away from the raster's edge.
//!
//! Needs `saga_cmd`, `gdalwarp` and `gdal_translate` (`.ci/setup-tests` installs them);
//! outside CI it says so and skips when they are missing, in CI it fails.

use crate::common::*;
use std::path::Path;
use std::process::Command;

/// DEM cells kept from the raster's edge on every side.
const MARGIN: usize = 20;

fn tools_present() -> bool {
    crate::common::tools_present(
        &["saga_cmd", "gdalwarp", "gdal_translate"],
        "apt install saga gdal-bin",
    )
}

pub(crate) fn sh(cmd: &mut Command) {
    let o = cmd.output().unwrap();
    assert!(
        o.status.success(),
        "{cmd:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// An ESRI ASCII grid: (columns, rows, values row-major from the north, nodata → NaN).
pub(crate) fn read_ascii_grid(path: &Path) -> (usize, usize, Vec<f64>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut header = std::collections::HashMap::new();
    let mut values = Vec::new();
    for line in text.lines() {
        let mut it = line.split_whitespace();
        let Some(first) = it.next() else { continue };
        if first
            .chars()
            .next()
            .is_some_and(|c| c.is_ascii_alphabetic())
        {
            header.insert(first.to_ascii_lowercase(), it.next().unwrap().to_string());
        } else {
            values.extend(line.split_whitespace().map(|v| v.parse::<f64>().unwrap()));
        }
    }
    let num = |k: &str| header[k].parse::<f64>().unwrap();
    let nodata = header
        .get("nodata_value")
        .map(|v| v.parse::<f64>().unwrap());
    for v in values.iter_mut() {
        if Some(*v) == nodata {
            *v = f64::NAN;
        }
    }
    (num("ncols") as usize, num("nrows") as usize, values)
}

/// Mean |Δ| and Pearson's correlation of lumels against the mean of SAGA's four cells
/// at their corners, over the interior where all four are valid.
fn against_saga(
    lm: &lumel::lightmap::Lightmap,
    svf: &[f64],
    cols: usize,
    rows: usize,
) -> (f64, f64, usize) {
    let mut pairs = Vec::new();
    for v in MARGIN..rows - 1 - MARGIN {
        for u in MARGIN..cols - 1 - MARGIN {
            let s = [(u, v), (u + 1, v), (u, v + 1), (u + 1, v + 1)]
                .map(|(i, j)| svf[j * cols + i])
                .iter()
                .sum::<f64>()
                / 4.0;
            if s.is_finite() {
                pairs.push((lm.data[v * lm.width as usize + u][0] as f64, s));
            }
        }
    }
    let n = pairs.len() as f64;
    let mae = pairs.iter().map(|(a, b)| (a - b).abs()).sum::<f64>() / n;
    let (ma, mb) = (
        pairs.iter().map(|p| p.0).sum::<f64>() / n,
        pairs.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let cov: f64 = pairs.iter().map(|(a, b)| (a - ma) * (b - mb)).sum();
    let va: f64 = pairs.iter().map(|(a, _)| (a - ma).powi(2)).sum();
    let vb: f64 = pairs.iter().map(|(_, b)| (b - mb).powi(2)).sum();
    (mae, cov / (va * vb).sqrt(), pairs.len())
}

#[test]
fn ambient_only_bake_of_the_utm_dem_matches_sagas_sky_view_factor() {
    if !tools_present() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let d = |f: &str| dir.path().join(f);
    let dem = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/jacksboro.tif");
    // UTM zone 16 N (the DEM lies at 84.1–84.4° W), 80 m cells.
    sh(Command::new("gdalwarp")
        .args(["-q", "-t_srs", "EPSG:32616", "-tr", "80", "80"])
        .args([
            "-r",
            "bilinear",
            "-dstnodata",
            "-9999",
            dem.to_str().unwrap(),
            d("utm.tif").to_str().unwrap(),
        ]));
    sh(Command::new("saga_cmd").args([
        "ta_lighting",
        "3",
        "-DEM",
        d("utm.tif").to_str().unwrap(),
        "-SVF",
        d("svf.sdat").to_str().unwrap(),
        "-NDIRS",
        "64",
        "-RADIUS",
        "10000",
    ]));
    sh(Command::new("gdal_translate").args([
        "-q",
        "-of",
        "AAIGrid",
        d("svf.sdat").to_str().unwrap(),
        d("svf.asc").to_str().unwrap(),
    ]));
    let (cols, rows, svf) = read_ascii_grid(&d("svf.asc"));
    // The DEM's samples are the terrain's vertices: (cols − 1) × (rows − 1) cells of
    // 80 m, one lumel a cell.
    let (w, h) = (cols - 1, rows - 1);
    let scene = write_scene(
        dir.path(),
        "utm",
        &format!(
            "size = {}, {}\nheightmap = utm.tif\nnodata = fill\nlightmapsize = {w}x{h}",
            w * 80,
            h * 80
        ),
        &sky([255, 255, 255]),
    );
    // At the default quality: SAGA's 64 sectors, not lumel's quality, set the difference
    // (high measured mean |Δ| 0.00317, r 0.9852 in 28 s of test; normal 0.00309, 0.9857
    // in 15 s).
    let lm = bake_exr(&scene, &["--backend", "cpu", "--quality", "normal"]);
    let (mae, r, n) = against_saga(&lm, &svf, cols, rows);
    eprintln!("lumel normal against SAGA 64 sectors: mean |Δ| {mae:.5}, r {r:.4} over {n} lumels");
    assert!(n > 100_000, "{n}");
    assert!(mae <= 0.004 && r >= 0.98, "mae {mae} r {r}");
    // Negative control: one cell of misregistration (SAGA's cells one to the east) is
    // outside the bound, so the comparison can fail.
    let shifted: Vec<f64> = (0..rows * cols)
        .map(|k| {
            if k % cols + 1 < cols {
                svf[k + 1]
            } else {
                f64::NAN
            }
        })
        .collect();
    let (mae_s, r_s, _) = against_saga(&lm, &shifted, cols, rows);
    eprintln!("shifted one cell: mean |Δ| {mae_s:.5}, r {r_s:.4}");
    assert!(mae_s > 0.004 || r_s < 0.98, "shifted: mae {mae_s} r {r_s}");
}
