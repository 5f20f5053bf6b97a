//! Bounced light (docs/bounces.md) against analytic answers: a long wall's first bounce
//! onto black ground, open flat ground (no bounce at all), black surfaces (nothing
//! changes), the Neumann series' growth and bound, and bad input refused.

use crate::common::*;
use glam::Vec3;
use lumel::bake::quality::Quality;
use lumel::bake::{Backend, BakeOptions, BakeOutput};
use lumel::cpu::bounce::{Gather, Scope};
use lumel::geometry::mesh::{shapes, write};
use lumel::scene::Scene;
use std::path::{Path, PathBuf};

/// Flat black ground 32 × 4 (32 × 4 lumels) under a sun at pitch 45 coming from −x,
/// and a wall 4 high, 0.5 thick, along z 80 past both edges, its lit face at x = 7.75
/// (texels 2 wide: its faces' E_0 is uniform).
fn wall_scene(dir: &Path, name: &str, wall_albedo: f32) -> PathBuf {
    write_heightmap(&dir.join("flat.png"), 33, 5, |_, _| 0.0);
    let cube = shapes::cuboid(Vec3::ONE);
    std::fs::write(dir.join("box.obj"), write::to_obj(&cube)).unwrap();
    write_scene(
        dir,
        name,
        "size = 32, 4\nheightmap = flat.png\nlightmapsize = 32x4\nalbedo = 0\n",
        &format!(
            "{}\n[mesh]\nname = wall\nfile = box.obj\nx = 8\nz = 2\nscale = 0.5, {WALL_H}, 160\nalbedo = {wall_albedo}\n[bake]\ntexel = 2\n",
            // yaw −90: travelling toward +x, onto the wall's −x face.
            sun(45.0, -90.0, [255, 255, 255])
        ),
    )
}

const WALL_H: f32 = 4.0;
const FACE_X: f32 = 7.75;

fn bake(scene: &Path, bounces: u32, quality: Quality) -> BakeOutput {
    bake_with(Backend::Cpu, scene, bounces, quality)
}

/// A bake by `backend` (Vulkan with the validation layer, which must stay silent).
fn bake_with(backend: Backend, scene: &Path, bounces: u32, quality: Quality) -> BakeOutput {
    bake_directions(backend, scene, bounces, quality, None)
}

fn bake_directions(
    backend: Backend,
    scene: &Path,
    bounces: u32,
    quality: Quality,
    directions: Option<u32>,
) -> BakeOutput {
    let scene = Scene::load(scene).unwrap();
    let mut opts = BakeOptions::from_scene(&scene);
    opts.bounce_directions = directions;
    opts.quality = quality;
    opts.backend = backend;
    opts.bounces = bounces;
    bake_with_options(&scene, opts)
}

fn backends() -> Vec<Backend> {
    test_backends()
}

/// E_1 at distance x from the foot of an infinitely long wall of height h whose face
/// holds e (albedo 1): e·(1 − x/√(x² + h²))/2, averaged over [x0, x1].
fn wall_bounce(e: f32, x0: f32, x1: f32) -> f32 {
    let n = 256;
    (0..n)
        .map(|k| {
            let x = x0 + (x1 - x0) * (k as f32 + 0.5) / n as f32;
            e * (1.0 - x / (x * x + WALL_H * WALL_H).sqrt()) / 2.0
        })
        .sum::<f32>()
        / n as f32
}

#[test]
fn a_walls_first_bounce_is_the_analytic_one() {
    let dir = tempfile::tempdir().unwrap();
    let lit = wall_scene(dir.path(), "wall", 1.0);
    let half = wall_scene(dir.path(), "half", 0.5);
    for backend in backends() {
        // The cpu at its converged gather; the Vulkan baker at high with four times
        // its directions.
        let (q, d) = match backend {
            Backend::Vulkan => (Quality::High, Some(4096)),
            _ => (Quality::Reference, None),
        };
        let e0 = bake_directions(backend, &lit, 0, q, d).lightmap;
        let e1 = bake_directions(backend, &lit, 1, q, d);
        let h1 = bake_directions(backend, &half, 1, q, d).lightmap;
        check_wall(backend, &e0, &e1, &h1);
    }
}

fn check_wall(
    backend: Backend,
    e0: &lumel::lightmap::Lightmap,
    e1: &BakeOutput,
    h1: &lumel::lightmap::Lightmap,
) {
    let s = e1.stats.bounce.as_ref().expect("bounce stats");
    assert_eq!(e1.stats.bounces, 1);
    assert!(
        s.hidden_texels > 0,
        "the wall reflects with objects off: {s:?}"
    );
    let e = std::f32::consts::FRAC_1_SQRT_2; // the face's E_0: c·cos 45°
    let (w, v) = (32usize, 2usize);
    let mut checked = 0;
    for u in 0..7 {
        let k = v * w + u;
        let bounce = e1.lightmap.data[k][0] - e0.data[k][0];
        let (x0, x1) = (FACE_X - (u + 1) as f32, FACE_X - u as f32);
        let want = wall_bounce(e, x0, x1);
        if want > 0.02 {
            checked += 1;
            assert!(
                (bounce - want).abs() <= 0.02 * want,
                "{backend:?} lumel {u}: E_1 {bounce}, analytic {want}"
            );
            let halved = h1.data[k][0] - e0.data[k][0];
            assert!(
                (halved - want / 2.0).abs() <= 0.02 * want / 2.0,
                "{backend:?} lumel {u}: ρ = 0.5 gives {halved}, want {}",
                want / 2.0
            );
        }
    }
    assert!(checked >= 4, "only {checked} lumels above 0.02");
    // Behind the wall the ground sees only the shadowed back face (E_0 = 0 there, no
    // sky): nothing comes back. Its own E_0 is 0 in the shadow, c·sin 45° beyond it.
    // The Vulkan baker's lumel 8 (a quarter under the wall's foot) takes, for lines it
    // has no pixel on, the mean of its neighbours, lumel 7 in front of the wall among
    // them (0.007 measured); from lumel 9 on, its back-face texels' E_0 (counted, not
    // exactly 0) is all that comes.
    let (first, slack) = match backend {
        Backend::Vulkan => (9, 2e-3),
        _ => (8, 0.0),
    };
    for u in first..32 {
        let k = v * w + u;
        let d = (e1.lightmap.data[k][0] - e0.data[k][0]).abs();
        assert!(d <= slack, "{backend:?} lumel {u} behind the wall: {d}");
    }
}

#[test]
fn open_flat_ground_and_black_surfaces_bounce_nothing() {
    let dir = tempfile::tempdir().unwrap();
    write_heightmap(&dir.path().join("flat.png"), 17, 17, |_, _| 0.0);
    let flat = write_scene(
        dir.path(),
        "flat",
        "size = 16\nheightmap = flat.png\nlightmapsize = 16\nalbedo = 1\n",
        &format!(
            "{}{}",
            sun(50.0, 30.0, [255, 200, 100]),
            sky([90, 100, 120])
        ),
    );
    let b0 = bake(&flat, 0, Quality::Draft).lightmap;
    let b3 = bake(&flat, 3, Quality::Draft).lightmap;
    // Every gather ray from flat ground goes up and meets nothing: E_1 = 0 exactly.
    assert_eq!(b0, b3);
    // Black everywhere (a valley's walls and a box in it): bounces change no bit.
    let cube = shapes::cuboid(Vec3::ONE);
    std::fs::write(dir.path().join("box.obj"), write::to_obj(&cube)).unwrap();
    let black = v_valley(
        dir.path(),
        12,
        16,
        45.0,
        &format!(
            "{}{}[mesh]\nfile = box.obj\nx = 12\nz = 8\nscale = 3\nalbedo = 0, 0, 0\n",
            sun(30.0, 60.0, [255, 255, 255]),
            sky([100, 110, 130])
        ),
    );
    let text = std::fs::read_to_string(&black).unwrap().replacen(
        "[terrain]\n",
        "[terrain]\nalbedo = 0\n",
        1,
    );
    std::fs::write(&black, text).unwrap();
    let a0 = bake(&black, 0, Quality::Draft).lightmap;
    let a2 = bake(&black, 2, Quality::Draft).lightmap;
    assert_eq!(a0, a2);
    // The negative control: the same valley with albedo 0.5 does change.
    let grey = std::fs::read_to_string(&black)
        .unwrap()
        .replace("albedo = 0\n", "albedo = 0.5\n");
    std::fs::write(&black, grey).unwrap();
    let g2 = bake(&black, 2, Quality::Draft).lightmap;
    let changed = a0.data.iter().zip(&g2.data).filter(|(a, b)| a != b).count();
    assert!(changed > a0.data.len() / 4, "{changed} lumels changed");
}

#[test]
fn the_series_grows_with_bounces_and_stays_under_its_bound() {
    let dir = tempfile::tempdir().unwrap();
    let rho = 0.6f32;
    let scene = v_valley(
        dir.path(),
        16,
        24,
        50.0,
        &format!(
            "{}{}",
            sun(35.0, 80.0, [255, 255, 255]),
            sky([120, 130, 150])
        ),
    );
    let text = std::fs::read_to_string(&scene).unwrap().replacen(
        "[terrain]\n",
        &format!("[terrain]\nalbedo = {rho}\n"),
        1,
    );
    std::fs::write(&scene, text).unwrap();
    let runs: Vec<_> = [0, 1, 2, 4]
        .iter()
        .map(|&n| bake(&scene, n, Quality::Draft).lightmap)
        .collect();
    let sum = |lm: &lumel::lightmap::Lightmap| lm.data.iter().map(|p| p[0] as f64).sum::<f64>();
    for pair in runs.windows(2) {
        assert!(
            pair[1]
                .data
                .iter()
                .zip(&pair[0].data)
                .all(|(a, b)| a[0] >= b[0]),
            "a bounce took light away"
        );
        assert!(sum(&pair[1]) > sum(&pair[0]), "no growth");
    }
    let e0_max = runs[0].data.iter().map(|p| p[0]).fold(0.0, f32::max);
    let top = runs[3].data.iter().map(|p| p[0]).fold(0.0, f32::max);
    assert!(
        top <= e0_max / (1.0 - rho),
        "E_total {top} above E_0/(1 − ρ) = {}",
        e0_max / (1.0 - rho)
    );
    // Each bounce adds less than the one before (ρ < 1 and the valley's walls see
    // part of the sky).
    let added: Vec<f64> = runs.windows(2).map(|p| sum(&p[1]) - sum(&p[0])).collect();
    assert!(
        added[1] < added[0] && added[0] > 0.05 * sum(&runs[0]),
        "{added:?}"
    );
}

#[test]
fn bad_bounces_and_albedos_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    write_heightmap(&dir.path().join("flat.png"), 9, 9, |_, _| 0.0);
    let cases = [
        ("albedo = 1.5", "", "`albedo = 1.5`"),
        ("albedo = 0.2, 0.3", "", "expected an albedo"),
        ("albedo = nan", "", "expected an albedo"),
        ("", "[bake]\nbounces = 9\n", "`bounces = 9`"),
        ("", "[bake]\nbounces = -1\n", "`bounces = -1`"),
        ("", "[bake]\nbounces = two\n", "`bounces = two`"),
    ];
    for (k, (terrain, bake, what)) in cases.iter().enumerate() {
        let p = write_scene(
            dir.path(),
            &format!("bad{k}"),
            &format!("size = 8\nheightmap = flat.png\nlightmapsize = 8\n{terrain}\n"),
            &format!("{}{bake}", sky([100, 100, 100])),
        );
        let out = dir.path().join(format!("bad{k}.png"));
        let o = run(&["bake", p.to_str().unwrap(), "-o", out.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{terrain}{bake}: {err}");
        assert!(
            err.contains(what) && err.contains(&format!("bad{k}.ini:")),
            "{err}"
        );
        assert!(!out.exists());
    }
    let ok = write_scene(
        dir.path(),
        "ok",
        "size = 8\nheightmap = flat.png\nlightmapsize = 8\n",
        &sky([100, 100, 100]),
    );
    for (flags, what) in [
        (&["--bounces", "9"][..], "--bounces"),
        (
            &["--bounces", "1", "--output", "svf"][..],
            "sky-view factor",
        ),
    ] {
        let out = dir.path().join("ok.png");
        let mut args = vec!["bake", ok.to_str().unwrap(), "-o", out.to_str().unwrap()];
        args.extend_from_slice(flags);
        let o = run(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{flags:?}: {err}");
        assert!(err.contains(what), "{flags:?}: {err}");
        assert!(!out.exists(), "{flags:?} wrote output");
    }
}

#[test]
fn bounces_are_the_same_bytes_on_any_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let scene = wall_scene(dir.path(), "wall", 0.8);
    let mut backends = vec!["cpu"];
    if have_device() {
        backends.push("vulkan");
    }
    for backend in backends {
        let mut outs = Vec::new();
        for threads in ["1", "2"] {
            let out = dir.path().join(format!("{backend}{threads}.exr"));
            let o = lumel()
                .args(["bake", scene.to_str().unwrap(), "-o", out.to_str().unwrap()])
                .args([
                    "--backend",
                    backend,
                    "--quality",
                    "draft",
                    "--bounces",
                    "2",
                    "--quiet",
                ])
                .env("RAYON_NUM_THREADS", threads)
                .env("LP_NUM_THREADS", threads)
                .output()
                .unwrap();
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            outs.push(std::fs::read(out).unwrap());
        }
        assert_eq!(
            outs[0], outs[1],
            "{backend}: thread counts changed the bytes"
        );
    }
}

/// The shipped scenes the bounce bounds are held on, their bounces, at 64².
/// (canyon and village-summer ship with two; hills with none, checked at one;
/// canyon-dusk, with none, at two under its image sky.)
const AGAINST_REFERENCE: [(&str, u32); 4] = [
    ("hills", 1),
    ("canyon", 2),
    ("canyon-dusk", 2),
    ("village-summer", 2),
];

fn shipped(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(format!("{name}.ini"))
}

fn stored_reference(name: &str, bounces: u32) -> lumel::lightmap::Lightmap {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/references")
        .join(format!("{name}-64-bounces{bounces}.exr"));
    lumel::lightmap::files::read(&p).unwrap_or_else(|e| {
        panic!(
            "{}: {e}; regenerate with `lumel bake scenes/{name}.ini --backend cpu --quality reference --bounces {bounces} --size 64 -o {}`",
            p.display(),
            p.display()
        )
    })
}

fn bake_at_64(
    scene: &Path,
    backend: Backend,
    quality: Quality,
    bounces: u32,
) -> lumel::lightmap::Lightmap {
    let scene = Scene::load(scene).unwrap();
    let mut opts = BakeOptions::from_scene(&scene);
    opts.size = (64, 64);
    opts.quality = quality;
    opts.backend = backend;
    opts.bounces = bounces;
    bake_with_options(&scene, opts).lightmap
}

#[test]
fn both_bakers_keep_the_bound_with_bounces() {
    for (name, bounces) in AGAINST_REFERENCE {
        // Under an image sky the bounds are relative to the E of open flat ground under
        // its map, per channel (SPEC §12; canyon-dusk's).
        let unit = image_sky_unit(&shipped(name));
        let reference = per_channel(&stored_reference(name, bounces), unit);
        for backend in backends() {
            for q in [Quality::Draft, Quality::Normal] {
                let lm = per_channel(&bake_at_64(&shipped(name), backend, q, bounces), unit);
                let m =
                    lumel::tools::compare::compare(&reference, &lm, "reference", "bake").unwrap();
                let b = q.bound();
                eprintln!(
                    "{name}, {bounces} bounces, {backend:?} at {q}: mean {:.5} / p99 {:.5}",
                    m.all.mae, m.all.p99
                );
                assert!(
                    m.all.mae <= b.mae && m.all.p99 <= b.p99,
                    "{name}, {bounces} bounces, {backend:?} at {q}: mean {:.5} / p99 {:.5} against {} / {}",
                    m.all.mae,
                    m.all.p99,
                    b.mae,
                    b.p99
                );
            }
        }
    }
    // The control: canyon's material (its albedo) 20 % brighter, in linear light, falls
    // outside `normal` against the same reference, so the bound can tell.
    let dir = tempfile::tempdir().unwrap();
    let scenes = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    std::fs::copy(scenes.join("canyon.ini"), dir.path().join("canyon.ini")).unwrap();
    std::fs::copy(scenes.join("canyon.png"), dir.path().join("canyon.png")).unwrap();
    let mut material = image::open(scenes.join("canyon-material.png"))
        .unwrap()
        .to_rgb8();
    let srgb = |c: f32| {
        if c <= 0.0031308 {
            12.92 * c
        } else {
            1.055 * c.powf(1.0 / 2.4) - 0.055
        }
    };
    let linear = |c: f32| {
        if c <= 0.04045 {
            c / 12.92
        } else {
            ((c + 0.055) / 1.055).powf(2.4)
        }
    };
    for p in material.pixels_mut() {
        for c in p.0.iter_mut() {
            let l = (linear(*c as f32 / 255.0) * 1.2).min(1.0);
            *c = (srgb(l) * 255.0).round() as u8;
        }
    }
    material
        .save(dir.path().join("canyon-material.png"))
        .unwrap();
    let reference = stored_reference("canyon", 2);
    let brighter = bake_at_64(
        &dir.path().join("canyon.ini"),
        Backend::Cpu,
        Quality::Normal,
        2,
    );
    let m = lumel::tools::compare::compare(&reference, &brighter, "reference", "bake").unwrap();
    let b = Quality::Normal.bound();
    eprintln!(
        "canyon, albedo +20 %, cpu at normal: mean {:.5} / p99 {:.5}",
        m.all.mae, m.all.p99
    );
    assert!(
        m.all.mae > b.mae || m.all.p99 > b.p99,
        "albedo +20 % still within normal: mean {:.5} / p99 {:.5}",
        m.all.mae,
        m.all.p99
    );
}

#[test]
fn gpu_and_readback_reductions_give_identical_bounces() {
    // docs/bounces.md: `--reduce readback` reads each direction's pixel lists back and
    // pairs them on the host; the lightmaps (and atlases) are the device's bit for bit.
    if !have_device() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    // canyon as shipped (two bounces, a material albedo); the village with one bounce
    // and its houses lit (objects on: texels reflect and receive).
    for (name, bounces) in [("canyon", "2"), ("village", "1")] {
        let scene = shipped(name);
        let path = |what: &str| dir.path().join(format!("{name}-{what}.exr"));
        let flags = |reduce, b| {
            [
                "--reduce",
                reduce,
                "--size",
                "48",
                "--quality",
                "draft",
                "--bounces",
                b,
            ]
        };
        let (gpu, sg) = bake_vulkan(&scene, &path("gpu"), &flags("gpu", bounces));
        let (host, sh) = bake_vulkan(&scene, &path("readback"), &flags("readback", bounces));
        let (direct, sd) = bake_vulkan(&scene, &path("direct"), &flags("readback", "0"));
        assert_eq!(
            std::fs::read(path("gpu")).unwrap(),
            std::fs::read(path("readback")).unwrap(),
            "{name}: lightmaps differ"
        );
        let atlas = |what| std::fs::read(lumel::bake::objects::paths(&path(what)).0).ok();
        assert_eq!(atlas("gpu"), atlas("readback"), "{name}: atlases differ");
        assert_eq!(atlas("gpu").is_some(), name == "village");
        // Not vacuous: the bounces add light, and the readback bake did read the lists
        // back (per bounce the previous bounce's light, per direction at least the
        // counter and the heads of the whole raster).
        assert_eq!(gpu.data, host.data);
        let added = gpu
            .data
            .iter()
            .zip(&direct.data)
            .filter(|(a, b)| a[1] > b[1] + 1e-4);
        assert!(
            added.count() > 48 * 48 / 2,
            "{name}: the bounces added little"
        );
        let b = &sh["bounce"];
        let fb = b["framebuffer"][0].as_u64().unwrap() * b["framebuffer"][1].as_u64().unwrap();
        let ids = 48 * 48 + sh["object_texels"].as_u64().unwrap_or(0);
        let n: u64 = bounces.parse().unwrap();
        let lists = n * (ids * 16 + b["directions"].as_u64().unwrap() * (16 + fb * 4));
        let extra =
            sh["bytes_read_back"].as_u64().unwrap() - sd["bytes_read_back"].as_u64().unwrap();
        assert!(
            extra >= lists,
            "{name}: readback moved {extra} bytes for the bounces, under {lists}"
        );
        assert!(sg["bytes_read_back"].as_u64().unwrap() < sd["bytes_read_back"].as_u64().unwrap());
        // The device's shader and the host count the same pairs (fragments that
        // received from a facing neighbour), and there are some.
        let pairs = sg["bounce"]["pairs"].as_u64().unwrap();
        assert_eq!(
            sh["bounce"]["pairs"].as_u64(),
            Some(pairs),
            "{name}: pairs differ"
        );
        assert!(pairs > 1000, "{name}: {pairs} pairs");
    }
}

#[test]
fn the_sun_map_pairs_the_same_on_device_and_host() {
    // `high`'s first bounce on the Vulkan baker reads the suns from a map F times finer
    // than the lightmap (docs/bounces.md, "E_0 at the hit"): the host's pairing under
    // `--reduce readback` reads it as the shader does, bit for bit, and it does change
    // the bounce (canyon as shipped at 48², draft's directions, two bounces, the suns at
    // the hit turned on; 5.3 cells a lumel: F = 4).
    if !have_device() {
        return;
    }
    let scene = Scene::load(&shipped("canyon")).unwrap();
    // Two sun-map lumels a heightmap cell (255 cells), at most 4, none where the
    // lightmap is that fine itself.
    let factor = |n| lumel::bake::vulkan::sun_map_factor(&scene, (n, n));
    assert_eq!(
        [factor(48), factor(200), factor(256), factor(512)],
        [Some(4), Some(3), Some(2), None]
    );
    let bake = |reduce, at_hits: bool| {
        let mut opts = BakeOptions::from_scene(&scene);
        opts.size = (48, 48);
        opts.quality = Quality::Draft;
        opts.backend = Backend::Vulkan;
        opts.bounces = 2;
        opts.reduce = reduce;
        opts.suns_at_hits = Some(at_hits);
        bake_with_options(&scene, opts)
    };
    let gpu = bake(lumel::gpu::Reduce::Gpu, true);
    let host = bake(lumel::gpu::Reduce::Readback, true);
    let plain = bake(lumel::gpu::Reduce::Gpu, false);
    let sun_map = |b: &BakeOutput| b.stats.bounce.as_ref().and_then(|s| s.sun_map);
    assert_eq!(sun_map(&gpu), Some(4));
    assert_eq!(sun_map(&host), Some(4));
    assert_eq!(sun_map(&plain), None);
    assert!(
        gpu.lightmap.data == host.lightmap.data,
        "device and host differ"
    );
    let changed = gpu
        .lightmap
        .data
        .iter()
        .zip(&plain.lightmap.data)
        .filter(|(a, b)| (a[1] - b[1]).abs() > 1e-4)
        .count();
    assert!(
        changed > 48 * 48 / 4,
        "the sun map changed {changed} lumels"
    );
}

/// The gather pair of the convergence test: hills at 64² (a lumel 4 heightmap cells a
/// side), one bounce, over the same E_0 (draft's: the direct light's convergence is
/// tests/quality.rs's pairs), `gather` its gather over the map of cells (or the
/// lightmap's own when not `cells`), `rows` the rows its bounce gathers (None: all).
fn gather_bake(
    scene: &Scene,
    gather: Gather,
    cells: bool,
    rows: Option<[u32; 2]>,
) -> lumel::lightmap::Lightmap {
    let mut opts = BakeOptions::from_scene(scene);
    opts.size = (64, 64);
    opts.backend = Backend::Cpu;
    opts.quality = Quality::Draft;
    opts.blur = 0.0;
    opts.bounces = 1;
    opts.bounce_gather = Some(gather);
    opts.cell_map = Some(cells);
    // `reference`'s first bounce takes the suns at its hits.
    opts.suns_at_hits = Some(true);
    opts.last_bounce = rows.map(|rows| Scope {
        rows,
        texels: false,
    });
    bake_with_options(scene, opts).lightmap
}

/// `reference`'s gather on hills (`scene`) at 64².
fn reference_gather(scene: &Scene) -> Gather {
    let mut opts = BakeOptions::from_scene(scene);
    opts.size = (64, 64);
    opts.quality = Quality::Reference;
    lumel::bake::bounce::gather(scene, &opts)
}

/// The stored bakes of the convergence test: `reference`'s gather over the map of
/// cells, twice its points and directions, and (the control) `reference`'s gather over
/// the lightmap's own map.
fn gather_pair(scene: &Scene) -> [(Gather, bool, PathBuf); 3] {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/references");
    let g = reference_gather(scene);
    [
        (g, true, dir.join("hills-64-gather.exr")),
        (g.doubled(), true, dir.join("hills-64-gather-doubled.exr")),
        (g, false, dir.join("hills-64-gather-lumel-map.exr")),
    ]
}

#[test]
fn reference_gather_is_within_its_bound_of_itself_doubled() {
    // `reference` with bounces bounces over the map of cells where a lumel spans
    // several (4 a side here), and nothing else does.
    let scene = Scene::load(&shipped("hills")).unwrap();
    let map = |q: Quality, size: u32, bounces: u32| {
        let mut opts = BakeOptions::from_scene(&scene);
        (opts.quality, opts.size, opts.bounces) = (q, (size, size), bounces);
        lumel::bake::bounce::cell_map(&scene, &opts)
    };
    assert_eq!(map(Quality::Reference, 64, 1), Some([4, 4]));
    assert_eq!(map(Quality::Reference, 256, 1), None);
    assert_eq!(map(Quality::Reference, 64, 0), None);
    assert_eq!(map(Quality::Normal, 64, 1), None);
    let g = reference_gather(&scene);
    let regenerate = "regenerate with `bash tests/references/make.sh` (LUMEL_REFERENCES=none)";
    let pair = gather_pair(&scene);
    let stored = pair.clone().map(|(_, _, p)| {
        lumel::lightmap::files::read(&p).unwrap_or_else(|e| panic!("{e}; {regenerate}"))
    });
    // Two rows of each stored bake gathered again must equal it to the bit.
    let rows = [31, 33];
    for (s, (gather, cells, _)) in stored.iter().zip(pair) {
        let fresh = gather_bake(&scene, gather, cells, Some(rows));
        for v in rows[0]..rows[1] {
            for u in 0..64 {
                assert!(
                    s.get(u, v) == fresh.get(u, v),
                    "stored gather {gather:?} stale at ({u}, {v}); {regenerate}"
                );
            }
        }
    }
    let b = Quality::Reference.bound();
    let m = lumel::tools::compare::compare(&stored[1], &stored[0], "doubled", "reference").unwrap();
    eprintln!(
        "hills 64², gather {g:?} against {:?}: mean {:.6} / p99 {:.6}",
        g.doubled(),
        m.all.mae,
        m.all.p99
    );
    assert!(m.all.mae <= b.mae && m.all.p99 <= b.p99, "{m:?}");
    // The control: the same gather over the lightmap's own 64² map misses the same
    // bound (0.00092 measured).
    let m = lumel::tools::compare::compare(&stored[1], &stored[2], "doubled", "64² map").unwrap();
    eprintln!(
        "hills 64², the 64² map: mean {:.6} / p99 {:.6}",
        m.all.mae, m.all.p99
    );
    assert!(m.all.mae > b.mae || m.all.p99 > b.p99, "{m:?}");
}

/// Writes the gather pair (`bash tests/references/make.sh`).
#[test]
#[ignore]
fn write_gather_pair() {
    assert_eq!(
        std::env::var("LUMEL_WRITE_REFERENCES").as_deref(),
        Ok("1"),
        "run through tests/references/make.sh"
    );
    let scene = Scene::load(&shipped("hills")).unwrap();
    for (gather, cells, path) in gather_pair(&scene) {
        let t = std::time::Instant::now();
        crate::quality::write_exr(&gather_bake(&scene, gather, cells, None), &path);
        eprintln!("{}: {:.0} s", path.display(), t.elapsed().as_secs_f64());
    }
}

/// Cycles' bake (tests/tools/cycles-bounce.py) of `scene`'s `glb` at `res`² texels,
/// `bounces` diffuse bounces, `samples` a texel, `seed`: the indirect light (direct and
/// indirect less direct: Cycles' INDIRECT filter alone gave 0.38 of it here) as lumel
/// means over the `w`×`h` lightmap, each texel weighing the surface area it stands for
/// (1/N.y of its facet on `terrain`, SPEC §2's mean).
fn cycles_indirect(
    glb: &Path,
    terrain: &lumel::geometry::terrain::Terrain,
    (res, samples, bounces, seed): (u32, u32, u32, u32),
    (w, h): (u32, u32),
) -> lumel::lightmap::Lightmap {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cycles");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/tools/cycles-bounce.py");
    let args: Vec<String> = [res, samples, bounces, seed]
        .iter()
        .map(u32::to_string)
        .chain(RIDGE_LIGHTS.iter().map(|v| v.to_string()))
        .collect();
    let o = std::process::Command::new("blender")
        .args(["-b", "--python", script.to_str().unwrap(), "--"])
        .args([glb.to_str().unwrap(), out.to_str().unwrap()])
        .args(&args)
        .output()
        .expect("blender runs");
    let log = String::from_utf8_lossy(&o.stdout);
    assert!(log.contains("LUMEL baked direct"), "{log}");
    let read = |tag: &str| read_f32s(&format!("{}-{tag}.f32", out.display()));
    let (both, direct) = (read("both"), read("direct"));
    assert_eq!(both.len(), (res * res * 3) as usize);
    let indirect: Vec<f32> = both.iter().zip(&direct).map(|(b, d)| b - d).collect();
    texel_means(&indirect, res, terrain, (w, h))
}

/// The sun (pitch, yaw, colour) and sky colour of the rough terrain, and its albedo,
/// as tests/tools/cycles-bounce.py takes them.
const RIDGE_LIGHTS: [f64; 9] = [35.0, 200.0, 230.0, 220.0, 200.0, 60.0, 70.0, 90.0, 0.5];

/// `a − b` per lumel and channel.
fn minus(
    a: &lumel::lightmap::Lightmap,
    b: &lumel::lightmap::Lightmap,
) -> lumel::lightmap::Lightmap {
    let mut d = a.clone();
    for (x, y) in d.data.iter_mut().zip(&b.data) {
        for c in 0..3 {
            x[c] -= y[c];
        }
    }
    d
}

/// The mean of every lumel and channel.
fn mean_of(lm: &lumel::lightmap::Lightmap) -> f64 {
    lm.data.iter().flatten().map(|&v| v as f64).sum::<f64>() / (lm.data.len() * 3) as f64
}

#[test]
fn the_bounce_on_rough_ground_agrees_with_cycles() {
    // issue 48: sharp ridges (`lumel generate --style ridged --seed 3`, 129², 512 wide,
    // 160 high, 64² lumels: two cells a lumel), a strong sun, one and two bounces.
    // lumel's indirect light (the bake with N bounces less the bake without) against
    // Cycles' (16×16 texels a lumel, 16 samples each, two seeds averaged), lumel means
    // by surface area. Cycles is itself noisy: each quality's bound holds against the
    // truth when it holds against the seeds' mean within the bound plus that mean's own
    // error (half the seeds' difference, mean and p99).
    if !tools_present(&["blender"], "apt-get install blender python3-numpy") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    run_ok(&[
        "generate",
        "-o",
        d.join("ridge.png").to_str().unwrap(),
        "--size",
        "129",
        "--seed",
        "3",
        "--style",
        "ridged",
    ]);
    let scene = write_scene(
        d,
        "ridge",
        "size = 512\nheight = 160\nheightmap = ridge.png\nlightmapsize = 64\nalbedo = 0.5\n",
        &format!("{}{}", sun(35.0, 200.0, [230, 220, 200]), sky([60, 70, 90])),
    );
    let lm = d.join("ridge.exr");
    bake_into(&scene, &lm, &["--backend", "cpu", "--quality", "draft"]);
    let glb = d.join("ridge.glb");
    run_ok(&[
        "export",
        scene.to_str().unwrap(),
        "-o",
        glb.to_str().unwrap(),
        "--lightmap",
        lm.to_str().unwrap(),
        "-q",
    ]);
    let spec = Scene::load(&scene).unwrap();
    let terrain = lumel::geometry::terrain::Terrain::from_spec(&spec.terrain);
    let compare = |a: &lumel::lightmap::Lightmap, b: &lumel::lightmap::Lightmap| {
        let m = lumel::tools::compare::compare(a, b, "lumel", "cycles").unwrap();
        (m.all.mae, m.all.p99)
    };
    let mut bakers = vec!["cpu"];
    if have_device() {
        bakers.push("vulkan");
    }
    // Cycles' indirect light at one and two bounces, and how far each seeds' mean is off.
    let truths: Vec<_> = [1u32, 2]
        .map(|bounces| {
            let seeds =
                [0, 1].map(|s| cycles_indirect(&glb, &terrain, (1024, 16, bounces, s), (64, 64)));
            let mut truth = seeds[0].clone();
            for (t, b) in truth.data.iter_mut().zip(&seeds[1].data) {
                for c in 0..3 {
                    t[c] = 0.5 * (t[c] + b[c]);
                }
            }
            let spread = compare(&seeds[0], &seeds[1]);
            let noise = (spread.0 / 2.0, spread.1 / 2.0);
            eprintln!(
                "ridge, {bounces} bounce(s): Cycles {:.5}, its seeds' mean off by about {:.5} / {:.4}",
                mean_of(&truth),
                noise.0,
                noise.1
            );
            (bounces, truth, noise)
        })
        .into_iter()
        .collect();
    for baker in &bakers {
        for q in [Quality::Normal, Quality::High] {
            let at = |n: u32| {
                let n = n.to_string();
                bake_exr(
                    &scene,
                    &["--backend", baker, "--quality", q.name(), "--bounces", &n],
                )
            };
            let direct = at(0);
            for (bounces, truth, (noise_mae, noise_p99)) in &truths {
                let indirect = minus(&at(*bounces), &direct);
                let (mae, p99) = compare(&indirect, truth);
                let ratio = mean_of(&indirect) / mean_of(truth);
                eprintln!(
                    "  {baker} {q}, {bounces} bounce(s): mean {:.5} ({ratio:.4} of Cycles'), mean |Δ| {mae:.5}, p99 {p99:.4}",
                    mean_of(&indirect)
                );
                assert!(
                    (ratio - 1.0).abs() <= 0.02,
                    "{baker} {q} {bounces}: {ratio}"
                );
                // Both bakers at `high` take the suns at the hit (the cpu by a shadow
                // ray, the Vulkan baker from its sun map): without, the Vulkan baker's
                // `high` missed this bound (0.00239 / 0.0091 at one bounce).
                let b = q.bound();
                assert!(
                    mae <= b.mae + noise_mae && p99 <= b.p99 + noise_p99,
                    "{baker} {q}, {bounces} bounce(s): {mae} / {p99}"
                );
                if q == Quality::Normal && *baker == "cpu" {
                    // The control: a bounce 20 % short misses `normal`'s bound.
                    let mut short = indirect.clone();
                    for p in &mut short.data {
                        *p = p.map(|v| 0.8 * v);
                    }
                    let (short_mae, _) = compare(&short, truth);
                    assert!(
                        short_mae > b.mae + noise_mae,
                        "the 20 % short bounce: {short_mae}"
                    );
                }
            }
        }
    }
}
