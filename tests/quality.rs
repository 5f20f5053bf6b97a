//! `--quality` (docs/command-line.md, docs/quality.md): both bakers keep every quality's bound against the cpu
//! baker at `reference` on every shipped scene; `reference` is converged; the check can
//! fail (lights moved a little). (gpu and readback reductions: tests/vulkan.rs.)
//!
//! At 256² lumels, where docs/command-line.md states the bounds.

use crate::common::*;
use lumel::bake::quality::Quality;
use lumel::cpu::sky::Sky;
use lumel::cpu::{self, CpuParams, CpuScene, Sampling};
use lumel::geometry::terrain::Terrain;
use lumel::lightmap::Lightmap;
use lumel::scene::quantity::Quantity;
use lumel::scene::Scene;
use lumel::tools::compare::compare;
use std::path::{Path, PathBuf};

const SIZE: &str = "256";

/// What every bake of this file is baked with: 256², no blur, no bounces (see `bake`),
/// the terrain's lumels alone (forest, village and village-night ship with objects on:
/// their texels are tests/objects.rs's; the Vulkan baker draws forest's sky and sun finer
/// with them, so its terrain here is the coarser of its two rasters).
const MATRIX: [&str; 7] = [
    "--size",
    SIZE,
    "--blur",
    "0",
    "--bounces",
    "0",
    "--no-objects",
];

/// The shipped scenes, each checked by its own test below (cargo runs two at a time).
const SCENES: [&str; 12] = [
    "canyon",
    "canyon-dusk",
    "forest",
    "hills",
    "jacksboro",
    "jacksboro-insolation",
    "jacksboro-svf",
    "terraces",
    "village",
    "village-night",
    "village-sky",
    "village-summer",
];

fn scene_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(format!("{name}.ini"))
}

#[test]
fn every_shipped_scene_has_its_quality_test_and_stored_reference() {
    // Radiation's five bands have their own quality test against the cpu reference
    // (radiation::radiation_keeps_the_quality_bounds_against_the_reference).
    let mut shipped: Vec<String> = light_scenes()
        .iter()
        .map(|p| p.file_stem().unwrap().to_string_lossy().to_string())
        .collect();
    shipped.sort();
    assert_eq!(
        shipped, SCENES,
        "add a test (and a stored reference) for each scene"
    );
    for name in SCENES {
        for q in [Quality::Reference, Quality::High] {
            assert!(stored_path(name, q).exists(), "{name} {q}: {REGENERATE}");
        }
    }
}

const REGENERATE: &str = "regenerate the stored references with `bash tests/references/make.sh` \
     (the cpu `reference` and `high` of every shipped scene at 256² and the convergence pairs, about 50 minutes \
     on two cores; `LUMEL_QUALITIES=high LUMEL_BOUNCE_REFERENCES=0` for the `high` bakes alone, about 5)";

/// Where the cpu bake of a shipped scene at 256² and `q` is stored: `reference` (what
/// every bake is compared with) and `high` (the cpu's most costly bake of these tests:
/// forest 52 s, jacksboro-svf 38 s alone; draft and normal are baked afresh).
fn stored_path(name: &str, q: Quality) -> PathBuf {
    let file = match q {
        Quality::Reference => format!("{name}.exr"),
        _ => format!("{name}-{q}.exr"),
    };
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/references")
        .join(file)
}

/// The cpu `reference` of a shipped scene at 256², stored (`tests/references/`): it is
/// most of the cost of these tests (forest alone 6 minutes here), so it is baked once
/// by `tests/references/make.sh`.
fn stored_reference(name: &str) -> Lightmap {
    stored_bake(name, Quality::Reference)
}

/// A stored cpu bake of a shipped scene at 256² and `q`, after checking that it is what
/// today's code bakes on 8 rows across the middle of the map (`--region`: a part's
/// lumels are the whole bake's to the bit on the cpu). A change to the cpu baker that
/// moves any of those lumels fails here, naming the command that regenerates them.
fn stored_bake(name: &str, q: Quality) -> Lightmap {
    let path = stored_path(name, q);
    let stored =
        lumel::lightmap::files::read(&path).unwrap_or_else(|e| panic!("{name}: {e}; {REGENERATE}"));
    let (w, h) = (stored.width, stored.height);
    let band = [0, h / 2 - 4, w, 8];
    let scene = scene_path(name);
    let flags = [&MATRIX[..], &["--backend", "cpu", "--quality", q.name()]].concat();
    let fresh = bake_window(&scene, &flags, band);
    assert_eq!((fresh.width, fresh.height), (w, h), "{name}: {REGENERATE}");
    let bands = if output(&scene) == Quantity::Light {
        3
    } else {
        1
    };
    for v in band[1]..band[1] + band[3] {
        for u in 0..w {
            let (a, b) = (stored.get(u, v), fresh.get(u, v));
            assert!(
                a[..bands] == b[..bands],
                "{name}: the stored {q} bake is stale at lumel ({u}, {v}): {a:?} stored, \
                 {b:?} baked now; {REGENERATE}"
            );
        }
    }
    stored
}

/// Rows `rows` of `lm`, as a lightmap of their own.
fn rows_of(lm: &Lightmap, rows: std::ops::Range<u32>) -> Lightmap {
    let w = lm.width as usize;
    Lightmap {
        width: lm.width,
        height: rows.len() as u32,
        data: lm.data[rows.start as usize * w..rows.end as usize * w].to_vec(),
    }
}

/// Bakes `scene` at 256², no blur, into `out` with `args`; returns the lightmap.
/// Without bounces: the scenes that ship with them (canyon, village-summer) are held to
/// the bounds with bounces at 64² by tests/bounces.rs (a 256² cpu `reference` with two
/// bounces is an hour here); what this file checks is the direct light under them.
fn bake(scene: &Path, out: &Path, args: &[&str]) -> Lightmap {
    let mut a = vec!["bake", scene.to_str().unwrap(), "-o", out.to_str().unwrap()];
    a.extend_from_slice(&MATRIX);
    a.push("--quiet");
    a.extend_from_slice(args);
    let t = std::time::Instant::now();
    run_ok(&a);
    eprintln!(
        "  {} {args:?}: {:.1} s",
        scene.display(),
        t.elapsed().as_secs_f64()
    );
    lumel::lightmap::files::read(out).unwrap()
}

/// `scene` with every light moved a little: a sun's pitch raised by 3°, a lamp 3 units
/// along x, a sun path's day 30 days earlier — and, for a sky-view factor, which no
/// light changes, the relief raised by 10 % (`height`); written into `dir` with its
/// file paths made absolute (so nothing is written beside the shipped scene).
fn moved_lights(scene: &Path, dir: &Path) -> PathBuf {
    let base = scene.parent().unwrap();
    let text = std::fs::read_to_string(scene).unwrap();
    let svf = output(scene) == Quantity::Svf;
    let mut section = String::new();
    let mut moved = Vec::new();
    let shifted = |v: &str, by: f64| format!("{}", v.trim().parse::<f64>().unwrap() + by);
    for l in text.lines() {
        if l.trim_start().starts_with('[') {
            section = l.trim().to_string();
        }
        let light = section == "[light]";
        moved.push(match l.split_once('=') {
            Some((k, v)) if light && k.trim() == "pitch" => format!("pitch = {}", shifted(v, 3.0)),
            Some((k, v)) if light && k.trim() == "x" => format!("x = {}", shifted(v, 3.0)),
            Some((k, v)) if light && k.trim() == "day" => format!("day = {}", shifted(v, -30.0)),
            // An image sky turned by 15°.
            Some((k, v)) if light && k.trim() == "type" && v.trim() == "5" => {
                "type = 5\nrotation = 15".to_string()
            }
            Some((k, v)) if ["heightmap", "material", "file"].contains(&k.trim()) => {
                format!("{} = {}", k.trim(), base.join(v.trim()).display())
            }
            _ if l.trim() == "[terrain]" && svf => "[terrain]\nheight = 1.1".to_string(),
            _ => l.to_string(),
        });
    }
    let p = dir.join(format!(
        "{}-moved.ini",
        scene.file_stem().unwrap().to_string_lossy()
    ));
    std::fs::write(&p, moved.join("\n")).unwrap();
    p
}

/// What a shipped scene's lumels hold.
fn output(scene: &Path) -> Quantity {
    Scene::load(scene)
        .unwrap()
        .bake
        .output
        .map_or(Quantity::Light, |o| o.0)
}

// docs/gis.md: insolation's bounds are relative to the scene's maximum, so its lightmaps
// are compared divided by the reference's largest lumel; light and the sky-view factor
// (0 to 1) as they are, but under an image sky divided per channel by the E of open
// flat ground under its map (SPEC §12): `per_channel` by `image_sky_unit`.

/// Every lumel of `lm` (a bake of `quantity`) is ≥ 0, and ≤ 1 for the sky-view factor;
/// the message names `what` and the first lumel outside.
fn in_range(lm: &Lightmap, quantity: Quantity, what: &str) {
    let top = if quantity == Quantity::Svf {
        1.0 + 1e-6
    } else {
        f32::INFINITY
    };
    if let Some(i) = lm
        .data
        .iter()
        .position(|p| p.iter().any(|&c| !(0.0..=top).contains(&c)))
    {
        panic!(
            "{what}: lumel ({}, {}) is {:?}; expected 0 ≤ E{}",
            i as u32 % lm.width,
            i as u32 / lm.width,
            lm.data[i],
            if top.is_finite() { " ≤ 1" } else { "" }
        );
    }
}

macro_rules! quality_tests {
    ($($test:ident: $name:literal,)*) => {$(
        #[test]
        fn $test() {
            every_quality_keeps_its_bound_and_the_check_can_fail($name);
        }
    )*};
}

quality_tests! {
    canyon_keeps_every_quality_bound: "canyon",
    canyon_dusk_keeps_every_quality_bound: "canyon-dusk",
    forest_keeps_every_quality_bound: "forest",
    hills_keeps_every_quality_bound: "hills",
    jacksboro_keeps_every_quality_bound: "jacksboro",
    jacksboro_insolation_keeps_every_quality_bound: "jacksboro-insolation",
    jacksboro_svf_keeps_every_quality_bound: "jacksboro-svf",
    terraces_keeps_every_quality_bound: "terraces",
    village_keeps_every_quality_bound: "village",
    village_night_keeps_every_quality_bound: "village-night",
    village_sky_keeps_every_quality_bound: "village-sky",
    village_summer_keeps_every_quality_bound: "village-summer",
}

/// docs/quality.md: each baker at draft, normal and high within that quality's bound
/// of the cpu `reference` on the shipped scene `name` at 256², and lights moved a
/// little outside the `normal` bound.
fn every_quality_keeps_its_bound_and_the_check_can_fail(name: &str) {
    let device = have_device();
    let dir = tempfile::tempdir().unwrap();
    {
        let scene = scene_path(name);
        let p = |s: &str| dir.path().join(format!("{name}-{s}.exr"));
        let stored = stored_reference(name);
        let unit = match output(&scene) {
            Quantity::Insolation => [stored.data.iter().fold(0.0f32, |m, p| m.max(p[0])); 3],
            _ => image_sky_unit(&scene),
        };
        let reference = per_channel(&stored, unit);
        for q in [Quality::Draft, Quality::Normal, Quality::High] {
            let b = q.bound();
            let cpu = match q {
                Quality::High => stored_bake(name, q),
                _ => bake(
                    &scene,
                    &p(q.name()),
                    &["--backend", "cpu", "--quality", q.name()],
                ),
            };
            let mut bakes = vec![("cpu", cpu)];
            // (The Vulkan sky-view factor at `high` over a bare terrain is the horizons
            // on the device; beside meshes it is refused: tests/gis.rs.)
            if device {
                let gpu = p(&format!("{}-gpu", q.name()));
                let args = ["--backend", "vulkan", "--quality", q.name(), "--validate"];
                let lm = bake(&scene, &gpu, &[&args[..], &["--reduce", "gpu"]].concat());
                // gpu and readback reductions: identical on every shipped scene at 64²
                // (tests/vulkan.rs; they count the same frames whatever the size).
                bakes.push(("vulkan", lm));
            }
            bakes.push(("the stored reference", stored.clone()));
            for (backend, lm) in bakes {
                // Light is never negative and the sky-view factor lies in [0, 1]
                // (issue 44: the cpu's mesh share took both below 0 under houses).
                in_range(&lm, output(&scene), &format!("{name} {backend} {q}"));
                let m = compare(&reference, &per_channel(&lm, unit), "reference", backend).unwrap();
                eprintln!(
                    "{name} {backend} {q}: mae {:.5} p99 {:.5} (bound {} / {})",
                    m.all.mae, m.all.p99, b.mae, b.p99
                );
                assert!(
                    m.all.mae <= b.mae && m.all.p99 <= b.p99,
                    "{name} {backend} {q}: mae {} p99 {} over {b:?}",
                    m.all.mae,
                    m.all.p99
                );
            }
        }
        // Negative control: lights moved a little (a sun by 3°, a lamp by 3 units, a
        // sun path by 30 days) are outside the `normal` bound. It shows the bound and
        // the comparison can tell them apart, which does not depend on the baker: the
        // cpu's bake of the moved scene (the Vulkan one was 95 s more of the suite, and
        // the Vulkan bakes above are held to the same bound by the same comparison), on
        // the middle quarter of the rows, against the same rows of the reference (the
        // whole map was 18 s of forest's test: a control needs to tell them apart, not
        // the map).
        let moved = moved_lights(&scene, dir.path());
        let b = Quality::Normal.bound();
        let h = reference.height;
        let rows = h * 3 / 8..h * 5 / 8;
        // The moved copy names the shipped files by absolute paths.
        let cpu = ["--backend", "cpu", "--allow-outside"];
        let window = [0, rows.start, reference.width, rows.len() as u32];
        let lm = bake_window(&moved, &[&MATRIX[..], &cpu].concat(), window);
        let m = compare(
            &rows_of(&reference, rows.clone()),
            &per_channel(&rows_of(&lm, rows), unit),
            "reference",
            "moved",
        )
        .unwrap();
        eprintln!(
            "{name} cpu lights moved: mae {:.5} p99 {:.5}",
            m.all.mae, m.all.p99
        );
        assert!(
            m.all.mae > b.mae || m.all.p99 > b.p99,
            "{name}: lights moved pass the normal bound"
        );
    }
}

/// The library's cpu bake of a scene with `sampling` and `sky`, at `size`², only `rows`:
/// what the scene's `output` holds (docs/gis.md: the sky-view factor is a sky light
/// counted by solid angle, insolation the sun paths' energy).
fn cpu_bake(
    scene: &Scene,
    sampling: Sampling,
    sky: Sky,
    size: u32,
    rows: std::ops::Range<u32>,
) -> Lightmap {
    let q = scene.bake.output.map_or(Quantity::Light, |o| o.0);
    let scene = &scene.for_quantity(q);
    let cs = CpuScene::with_meshes(Terrain::from_spec(&scene.terrain), &scene.mesh_triangles());
    // As a part does (`lumel::bake::cover::widen_part`): the rows widened over the groups
    // of covered lumels they meet, so their fill reads what the whole map's does.
    let asked = rows.clone();
    let rows = match lumel::cpu::cover::exposed_shares(&cs, size, size, 0..size) {
        Some(shares) => {
            let covered: Vec<bool> = shares
                .iter()
                .map(|s| *s < lumel::cpu::cover::MIN_SHARE)
                .collect();
            let [_, v0, _, v1] =
                lumel::cpu::cover::groups_reach(&covered, size as usize, [0..size, rows]);
            v0..v1
        }
        None => rows,
    };
    let params = CpuParams {
        width: size,
        height: size,
        sky,
        measure: if q == Quantity::Svf {
            lumel::cpu::sky::Measure::SolidAngle
        } else {
            lumel::cpu::sky::Measure::Cosine
        },
        sampling,
        seed: None,
        rows: rows.clone(),
    };
    let baked = cpu::bake(&cs, &scene.lights, &params, &lumel::progress::NoProgress);
    let mut lm = baked.lightmap;
    // SPEC §2: the exposed mean, as every bake gives it (the cpu left its covered
    // samples out; the lumels under half exposed are filled).
    if let Some(shares) = baked.exposed {
        let data = bytemuck::cast_slice_mut(&mut lm.data);
        lumel::cpu::cover::expose(data, 3, &shares, size as usize, rows.clone(), false);
    }
    // Only the rows asked for, as a part's window is cropped.
    for v in (0..size).filter(|v| !asked.contains(v)) {
        for u in 0..size {
            lm.data[(v * size + u) as usize] = [0.0; 3];
        }
    }
    lm
}

/// The scenes `reference`'s convergence is checked on, and at how many lumels a side:
/// the sharpest shadow edges (terraces), meshes (village; under an image sky,
/// village-sky), lamps (village-night) and a sun path (village-summer), all 128² heightmaps, at 128²: a lumel a cell, as at 256²
/// over 256² heightmaps; and the sky-view factor and insolation of the DEM at 64² (a
/// lumel 5–6 cells, so the lattice is as fine a cell as at 256²; 128² would be 20
/// minutes more of tests/references/make.sh).
const CONVERGED: [(&str, u32); 7] = [
    ("terraces", 128),
    ("village", 128),
    ("village-night", 128),
    ("village-sky", 128),
    ("village-summer", 128),
    ("jacksboro-svf", 64),
    ("jacksboro-insolation", 64),
];

/// `reference` and `reference` with twice the samples per axis and twice the sky's
/// directions (sectors and the meshes' directions: the sky is converged too, not only
/// the lattice), at `size`², `rows` only.
fn reference_and_doubled(scene: &Scene, size: u32, rows: std::ops::Range<u32>) -> [Lightmap; 2] {
    let a = Quality::Reference.cpu_sampling();
    // Under an image sky `reference` walks the sky pilot's sectors (src/bake/sky_pilot.rs).
    let sky = match Quality::Reference.cpu_sky() {
        Sky::Horizon {
            sectors,
            mesh_directions,
            refine,
        } => Sky::Horizon {
            sectors: lumel::bake::sky_pilot::cpu_image_sectors(scene, Quality::Reference, sectors),
            mesh_directions,
            refine,
        },
        fixed => fixed,
    };
    [
        cpu_bake(scene, Sampling::Adaptive(a), sky, size, rows.clone()),
        cpu_bake(
            scene,
            Sampling::Adaptive(a.doubled()),
            sky.doubled(),
            size,
            rows,
        ),
    ]
}

fn doubled_paths(name: &str, size: u32) -> [PathBuf; 2] {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/references");
    [
        dir.join(format!("{name}-{size}.exr")),
        dir.join(format!("{name}-{size}-doubled.exr")),
    ]
}

/// A lightmap divided by its largest lumel (insolation's bounds are relative to the
/// scene's maximum), light under an image sky by the E of open flat ground under its
/// map (SPEC §12); other light and the sky-view factor as they are.
fn relative(scene: &Scene, lm: Lightmap) -> Lightmap {
    if scene.bake.output.map(|o| o.0) == Some(Quantity::Insolation) {
        let max = lm.data.iter().fold(0.0f32, |m, p| m.max(p[0]));
        per_channel(&lm, [max; 3])
    } else {
        per_channel(&lm, image_sky_unit(&scene.path))
    }
}

#[test]
fn reference_is_within_its_bound_of_itself_at_twice_the_samples() {
    let b = Quality::Reference.bound();
    for (name, size) in CONVERGED {
        let scene = Scene::load(&scene_path(name)).unwrap();
        // Both bakes are stored (tests/references/make.sh); 4 rows of each are baked
        // again and must equal the stored ones to the bit.
        let stored = doubled_paths(name, size).map(|p| {
            lumel::lightmap::files::read(&p).unwrap_or_else(|e| panic!("{name}: {e}; {REGENERATE}"))
        });
        let rows = size / 2 - 2..size / 2 + 2;
        let fresh = reference_and_doubled(&scene, size, rows.clone());
        for (s, f) in stored.iter().zip(&fresh) {
            for v in rows.clone() {
                for u in 0..size {
                    assert!(
                        s.get(u, v) == f.get(u, v),
                        "{name}: stored 128² reference stale at ({u}, {v}); {REGENERATE}"
                    );
                }
            }
        }
        let [r1, r2] = stored.map(|lm| relative(&scene, lm));
        let m = compare(&r2, &r1, "doubled", "reference").unwrap();
        eprintln!(
            "{name}: reference vs doubled mae {:.6} p99 {:.6}",
            m.all.mae, m.all.p99
        );
        assert!(m.all.mae <= b.mae && m.all.p99 <= b.p99, "{name}: {m:?}");
        // Negative control: `draft` is not converged by the same measure.
        let d = cpu_bake(
            &scene,
            Sampling::Adaptive(Quality::Draft.cpu_sampling()),
            Quality::Draft.cpu_sky(),
            size,
            0..size,
        );
        let m = compare(&r2, &relative(&scene, d), "doubled", "draft").unwrap();
        assert!(
            m.all.mae > b.mae || m.all.p99 > b.p99,
            "{name}: draft {m:?}"
        );
    }
}

/// Writes every stored reference (`bash tests/references/make.sh` runs it): the cpu
/// `reference` and `high` of each shipped scene at 256² by the command line, as the
/// quality tests bake them, and the 128² pair of the convergence test; EXR with ZIP compression
/// (lossless). Ignored unless asked for, and only with LUMEL_WRITE_REFERENCES=1: tests
/// never write into the tree otherwise.
#[test]
#[ignore]
fn write_references() {
    assert_eq!(
        std::env::var("LUMEL_WRITE_REFERENCES").as_deref(),
        Ok("1"),
        "run through tests/references/make.sh"
    );
    // LUMEL_REFERENCES=a,b: only those scenes; LUMEL_PAIRS=c: also c's convergence pair.
    let only = std::env::var("LUMEL_REFERENCES").unwrap_or_default();
    let wanted = |n: &str| only.is_empty() || only.split(',').any(|o| o == n);
    // LUMEL_QUALITIES=high: only the `high` bakes (both by default).
    let qualities = std::env::var("LUMEL_QUALITIES").unwrap_or_default();
    let wanted_quality =
        |q: Quality| qualities.is_empty() || qualities.split(',').any(|o| o == q.name());
    let tmp = tempfile::tempdir().unwrap();
    for name in SCENES.into_iter().filter(|n| wanted(n)) {
        for q in [Quality::Reference, Quality::High]
            .into_iter()
            .filter(|&q| wanted_quality(q))
        {
            let t = std::time::Instant::now();
            let lm = bake(
                &scene_path(name),
                &tmp.path().join(format!("{name}-{q}.exr")),
                &["--backend", "cpu", "--quality", q.name()],
            );
            write_exr(&lm, &stored_path(name, q));
            eprintln!("{name}: 256² {q} in {:.0} s", t.elapsed().as_secs_f64());
        }
    }
    let pairs = std::env::var("LUMEL_PAIRS").unwrap_or_default();
    for (name, size) in CONVERGED.into_iter().filter(|(n, _)| {
        (wanted(n) && wanted_quality(Quality::Reference)) || pairs.split(',').any(|p| p == *n)
    }) {
        let t = std::time::Instant::now();
        let scene = Scene::load(&scene_path(name)).unwrap();
        let pair = reference_and_doubled(&scene, size, 0..size);
        for (lm, p) in pair.iter().zip(doubled_paths(name, size)) {
            write_exr(lm, &p);
        }
        eprintln!("{name}: {size}² pair in {:.0} s", t.elapsed().as_secs_f64());
    }
}

pub(crate) fn write_exr(lm: &Lightmap, path: &Path) {
    use exr::prelude::*;
    let w = lm.width as usize;
    let pixels = SpecificChannels::rgb(|p: Vec2<usize>| {
        let [r, g, b] = lm.data[p.y() * w + p.x()];
        (r, g, b)
    });
    let layer = Layer::new(
        (w, lm.height as usize),
        LayerAttributes::default(),
        Encoding {
            compression: Compression::ZIP16,
            ..Encoding::default()
        },
        pixels,
    );
    Image::from_layer(layer).write().to_file(path).unwrap();
}

#[test]
fn adaptive_sampling_equals_plain_sampling_where_nothing_casts_a_shadow() {
    // A tilted plane under a sun and a sky: every lattice corner agrees and every
    // stratum has the same normal, so adaptive sampling (jittered strata) with C·F = N
    // must give plain N×N's value to rounding.
    let dir = tempfile::tempdir().unwrap();
    write_heightmap(&dir.path().join("tilt.png"), 9, 9, |i, j| {
        i as f64 * 0.08 + j as f64 * 0.03
    });
    let scene = write_scene(
        dir.path(),
        "tilt",
        "size = 32\nheightmap = tilt.png\nheight = 4",
        &(sky([80, 90, 100]) + &sun(50.0, 30.0, [250, 240, 200])),
    );
    let scene = Scene::load(&scene).unwrap();
    let g = |coarse, fine| lumel::cpu::adaptive::Grid { coarse, fine };
    let adaptive = lumel::cpu::adaptive::Adaptive {
        sun: g(2, 4),
        sky: g(2, 4),
        stretch: [1, 1],
    };
    let a = cpu_bake(
        &scene,
        Sampling::Adaptive(adaptive),
        Sky::Fixed(32),
        16,
        0..16,
    );
    let p = cpu_bake(&scene, Sampling::Plain(8), Sky::Fixed(32), 16, 0..16);
    let m = compare(&p, &a, "plain", "adaptive").unwrap();
    // f32 per-sample sums against f64 per-triangle sums: rounding only.
    assert!(m.all.max < 1e-4, "{m:?}");
}

#[test]
fn quality_is_read_from_flags_and_the_scene_and_refused_where_it_cannot_apply() {
    let dir = tempfile::tempdir().unwrap();
    write_heightmap(&dir.path().join("h.png"), 9, 9, |i, _| i as f64 / 8.0);
    let body = sky([80, 90, 100]) + &sun(40.0, 0.0, [250, 240, 200]);
    let scene = write_scene(
        dir.path(),
        "q",
        "size = 16\nheightmap = h.png\nlightmapsize = 16",
        &body,
    );
    let out = dir.path().join("o.exr");
    let stats = dir.path().join("s.json");
    let (o, s) = (out.to_str().unwrap(), stats.to_str().unwrap());
    let sc = scene.to_str().unwrap();
    let read = || -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap()
    };
    run_ok(&["bake", sc, "-o", o, "--backend", "cpu", "--stats", s, "-q"]);
    assert_eq!(read()["quality"], "normal");
    assert_eq!(read()["sampling"], "adaptive sun 4x4, sky 1x4");
    run_ok(&[
        "bake",
        sc,
        "-o",
        o,
        "--backend",
        "cpu",
        "--stats",
        s,
        "-q",
        "--quality",
        "draft",
    ]);
    assert_eq!(read()["quality"], "draft");
    run_ok(&[
        "bake",
        sc,
        "-o",
        o,
        "--backend",
        "cpu",
        "--stats",
        s,
        "-q",
        "--supersample",
        "3",
    ]);
    assert_eq!(read()["sampling"], "plain 3x3");

    let with_bake = |extra: &str| {
        write_scene(
            dir.path(),
            "qb",
            "size = 16\nheightmap = h.png\nlightmapsize = 16",
            &format!("{body}[bake]\n{extra}\n"),
        )
    };
    let qb = with_bake("quality = high");
    run_ok(&[
        "bake",
        qb.to_str().unwrap(),
        "-o",
        o,
        "--backend",
        "cpu",
        "--stats",
        s,
        "-q",
    ]);
    assert_eq!(read()["quality"], "high");
    // Flags win over [bake].
    run_ok(&[
        "bake",
        qb.to_str().unwrap(),
        "-o",
        o,
        "--backend",
        "cpu",
        "--stats",
        s,
        "-q",
        "--quality",
        "draft",
    ]);
    assert_eq!(read()["quality"], "draft");

    // auto takes the cpu for `reference`, and says so.
    let r = run(&["bake", sc, "-o", o, "--stats", s, "--quality", "reference"]);
    assert!(r.status.success());
    assert_eq!(read()["backend"], "cpu");
    assert!(
        String::from_utf8_lossy(&r.stderr).contains("auto: cpu baker"),
        "{}",
        String::from_utf8_lossy(&r.stderr)
    );

    std::fs::remove_file(&out).unwrap();
    let bad = with_bake("quality = best");
    let r = run(&["bake", bad.to_str().unwrap(), "-o", o, "-q"]);
    assert_eq!(r.status.code(), Some(2));
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("qb.ini:") && err.contains("draft, normal, high or reference"),
        "{err}"
    );
    assert!(!out.exists());
    if have_device() {
        let r = run(&[
            "bake",
            sc,
            "-o",
            o,
            "--backend",
            "vulkan",
            "--quality",
            "reference",
        ]);
        assert_eq!(r.status.code(), Some(2));
        assert!(!out.exists());
    }
}
