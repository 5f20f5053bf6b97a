//! The sky against its integral (docs/lumels.md, docs/command-line.md): without `--sky-samples` each baker's sky
//! estimator keeps its quality's bound against A(p) itself, checked on a terrain whose
//! A is known in closed form.

use crate::common::*;
use lumel::bake::quality::Quality;
use lumel::lightmap::Lightmap;

/// The valley's half width L in cells (and units: a cell is 1 × 1) and its length.
const HALF: u32 = 32;
const LENGTH: u32 = 1280;

/// A on a face at distance s from the floor line (in cells), the valley infinitely long.
///
/// In an infinitely long valley the cosine-weighted sky of a point is the 2D view
/// factor of its cross-section: the share of the sky between the directions at angles
/// ψ₁ < ψ₂ from the normal is (sin ψ₂ − sin ψ₁)/2. On the face x < L (normal tilted by
/// β toward +x) the terrain hides everything below its own plane up the slope, so
/// ψ₁ = −π/2; across the floor the far face's ridge, L + s away horizontally and
/// (L − s)·tan β above the point, is the horizon, at elevation
/// γ = atan(tan β·(L − s)/(L + s)), i.e. ψ₂ = π/2 − γ − β. So
/// A(s) = (1 + cos(γ + β))/2, which for faces much wider than s (γ → β) is
/// (1 + cos 2β)/2 = cos²β: the wedge of opening π − 2β.
fn analytic(beta: f64, s: f64) -> f64 {
    let l = HALF as f64;
    let gamma = (beta.tan() * (l - s) / (l + s)).atan();
    (1.0 + (gamma + beta).cos()) / 2.0
}

/// The lumels checked: columns HALF − 8 .. HALF + 8 (up to 8 cells from the floor on
/// either face), rows of the middle tenth (600 cells and more from the valley's ends).
/// Only this window is baked (`--region`: the same lumels a whole bake gives).
const WINDOW: [u32; 4] = [
    HALF - 8,
    LENGTH * 9 / 20,
    16,
    LENGTH * 11 / 20 - LENGTH * 9 / 20,
];

fn checked() -> impl Iterator<Item = (u32, u32)> {
    let [u0, v0, w, h] = WINDOW;
    (v0..v0 + h).flat_map(move |v| (u0..u0 + w).map(move |u| (u, v)))
}

/// Lumel u's A: the analytic A averaged over its patch (x ∈ [u, u + 1]; the faces are
/// planes, so every point of the patch weighs the same).
fn expected(beta: f64, u: u32) -> f64 {
    let n = 64;
    (0..n)
        .map(|k| {
            let x = u as f64 + (k as f64 + 0.5) / n as f64;
            analytic(beta, (x - HALF as f64).abs())
        })
        .sum::<f64>()
        / n as f64
}

/// Mean and 99th percentile of |lumel − expected| over the checked lumels' channels.
fn errors(lm: &Lightmap, value: impl Fn(u32) -> f64) -> (f64, f64) {
    let mut d: Vec<f64> = checked()
        .flat_map(|(u, v)| {
            let e = value(u);
            lm.data[(v * lm.width + u) as usize].map(|c| (c as f64 - e).abs())
        })
        .collect();
    d.sort_by(f64::total_cmp);
    let mean = d.iter().sum::<f64>() / d.len() as f64;
    (mean, d[(d.len() as f64 * 0.99) as usize])
}

#[test]
fn a_v_valley_sees_the_analytic_sky_at_normal_and_high_in_both_bakers() {
    let dir = tempfile::tempdir().unwrap();
    let device = have_device();
    for beta_deg in [20.0f64, 35.0] {
        let beta = beta_deg.to_radians();
        // A V valley 20 times longer than wide (common::v_valley), ambient light only,
        // of colour 1, so every lumel holds A.
        let scene = v_valley(dir.path(), HALF, LENGTH, beta_deg, &sky([255, 255, 255]));
        // The analytic values near the floor are cos²β's.
        assert!((analytic(beta, 0.0) - beta.cos().powi(2)).abs() < 1e-12);
        // Negative control: a face without horizons (the open slope, (1 + cos β)/2)
        // is far outside every bound, so a baker that lost its horizons fails.
        let (open_mae, _) = {
            let open = (1.0 + beta.cos()) / 2.0;
            let lm = Lightmap {
                width: 2 * HALF,
                height: LENGTH,
                data: vec![[open as f32; 3]; (2 * HALF * LENGTH) as usize],
            };
            errors(&lm, |u| expected(beta, u))
        };
        assert!(open_mae > 0.05, "{open_mae}");
        let mut backends = vec!["cpu"];
        if device {
            backends.push("vulkan");
        }
        for backend in backends {
            for q in [Quality::Normal, Quality::High] {
                let mut flags = vec!["--backend", backend, "--quality", q.name()];
                if backend == "vulkan" {
                    flags.push("--validate");
                }
                let lm = bake_window(&scene, &flags, WINDOW);
                let (mae, p99) = errors(&lm, |u| expected(beta, u));
                let b = q.bound();
                eprintln!("β {beta_deg} {backend} {q}: mae {mae:.5} p99 {p99:.5}");
                assert!(
                    mae <= b.mae && p99 <= b.p99,
                    "β {beta_deg} {backend} {q}: mae {mae} p99 {p99} over {b:?}"
                );
            }
        }
    }
}

/// Mean and largest |a − b| over the checked lumels' channels.
fn agreement(a: &Lightmap, b: &Lightmap) -> (f64, f64) {
    let d: Vec<f64> = checked()
        .flat_map(|(u, v)| {
            let i = (v * a.width + u) as usize;
            (0..3).map(move |c| (a.data[i][c] as f64 - b.data[i][c] as f64).abs())
        })
        .collect();
    let mean = d.iter().sum::<f64>() / d.len() as f64;
    (mean, d.iter().copied().fold(0.0, f64::max))
}

/// The Vulkan baker's sky is the cpu's horizon estimator run on the device
/// (src/gpu/bake/horizon_sky.rs, docs/lumels.md "The sky on the device"): the same
/// lattice, sectors, rotations and refinement, so on the V valley both bakers' lumels
/// agree to float rounding — under the uniform sky at `normal` and `high` (its
/// corners' spread refines the cells along the floor), under an image sky (the
/// sectors' moments) and for the sky-view factor (solid angle). A mutation of the
/// shader's sector integral (a term dropped, a sign flipped), of its lattice or of its
/// refinement moves lumels by far more (the control: the fixed set of K directions by
/// rasters, what the Vulkan baker drew before, is 0.001–0.003 away in the mean).
#[test]
fn the_device_sky_is_the_cpus_horizon_sky() {
    if !have_device() {
        return;
    }
    let plain = tempfile::tempdir().unwrap();
    let mapped = tempfile::tempdir().unwrap();
    let uniform = v_valley(plain.path(), HALF, LENGTH, 35.0, &sky([255, 255, 255]));
    lumel_sky(mapped.path(), "clear", 3.0, 30.0, 60.0, 256);
    let image = v_valley(
        mapped.path(),
        HALF,
        LENGTH,
        35.0,
        "[light]\ntype = 5\nfile = clear.exr\n",
    );
    let cases: [(&std::path::Path, &[&str]); 4] = [
        (&uniform, &["--quality", "normal"]),
        (&uniform, &["--quality", "high"]),
        (&image, &["--quality", "normal"]),
        (&uniform, &["--quality", "normal", "--output", "svf"]),
    ];
    for (scene, flags) in cases {
        let cpu = bake_window(scene, &[&["--backend", "cpu"], flags].concat(), WINDOW);
        let vk = bake_window(
            scene,
            &[&["--backend", "vulkan", "--validate"], flags].concat(),
            WINDOW,
        );
        let (mean, max) = agreement(&cpu, &vk);
        eprintln!("{flags:?}: mean |Δ| {mean:.2e}, max {max:.2e}");
        assert!(
            mean <= 1e-5 && max <= 2e-3,
            "{flags:?}: mean {mean}, max {max}"
        );
    }
    // The control: the fixed set by rasters at the quality's K is far from it.
    let cpu = bake_window(&uniform, &["--backend", "cpu"], WINDOW);
    let fixed = bake_window(
        &uniform,
        &["--backend", "vulkan", "--sky-samples", "96"],
        WINDOW,
    );
    let (mean, _) = agreement(&cpu, &fixed);
    assert!(mean > 2e-4, "the fixed set is {mean} from the horizons");
}
