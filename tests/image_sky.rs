//! Skies from an image (`[light] type = 5`, SPEC §12, docs/skies.md): both bakers
//! against closed forms and against Blender Cycles lighting the same terrain with the
//! same map as its world.

use crate::common::*;
use lumel::bake::quality::Quality;
use lumel::lightmap::Lightmap;
use std::path::Path;

/// Writes an equirectangular `w`×`h` map whose pixel (i, j from the top) holds
/// `f(direction)` at its centre, in SPEC §12's orientation (rotation 0).
pub fn write_map(path: &Path, w: u32, h: u32, f: impl Fn(glam::Vec3) -> [f32; 3]) {
    let mut data = Vec::with_capacity((w * h) as usize);
    for jt in 0..h {
        for i in 0..w {
            let u = (i as f64 + 0.5) / w as f64;
            let v = 1.0 - (jt as f64 + 0.5) / h as f64;
            data.push(f(lumel::scene::image_sky::map_direction(u, v, (1.0, 0.0))));
        }
    }
    let lm = Lightmap {
        width: w,
        height: h,
        data,
    };
    lumel::lightmap::files::write(&lm, path, lumel::lightmap::files::Format::Exr).unwrap();
}

/// A `type = 5` light section.
pub fn image_light(file: &str, extra: &str) -> String {
    format!("[light]\ntype = 5\nfile = {file}\n{extra}\n")
}

/// The valley's half width L in cells (a cell is 1 × 1) and its length, as tests/sky.rs.
const HALF: u32 = 32;
const LENGTH: u32 = 1280;

/// The window checked: up to 8 cells from the floor on either face, the middle tenth of
/// the valley's length.
const WINDOW: [u32; 4] = [
    HALF - 8,
    LENGTH * 9 / 20,
    16,
    LENGTH * 11 / 20 - LENGTH * 9 / 20,
];

/// The split sky: radiance `EAST` toward +x, `WEST` toward −x.
const EAST: [f32; 3] = [1.2, 1.0, 0.8];
const WEST: [f32; 3] = [0.3, 0.4, 0.5];

/// E at a point of the valley's face at signed distance `x − L` = `d` from the floor
/// line under the split sky, in the valley's cross-section (SPEC §12's integral of an
/// infinitely long valley is the 2D view factor, tests/sky.rs): the face x < L (normal
/// tilted β toward +x) sees east from the zenith down to the far ridge's elevation γ,
/// ψ ∈ [−β, π/2 − γ − β] from its normal, (cos(γ + β) + sin β)/2 of the sky, and west
/// down to its own plane, ψ ∈ [−π/2, −β], (1 − sin β)/2; the face x > L the mirror.
fn split_sky_light(beta: f64, d: f64, east: f64, west: f64) -> f64 {
    let l = HALF as f64;
    let s = d.abs();
    let gamma = (beta.tan() * (l - s) / (l + s)).atan();
    let toward = ((gamma + beta).cos() + beta.sin()) / 2.0;
    let away = (1.0 - beta.sin()) / 2.0;
    if d < 0.0 {
        east * toward + west * away
    } else {
        west * toward + east * away
    }
}

/// Lumel u's E in channel c: the closed form averaged over its patch.
fn expected(beta: f64, u: u32, c: usize, sky: [[f32; 3]; 2]) -> f64 {
    let n = 64;
    (0..n)
        .map(|k| {
            let x = u as f64 + (k as f64 + 0.5) / n as f64;
            split_sky_light(beta, x - HALF as f64, sky[0][c] as f64, sky[1][c] as f64)
        })
        .sum::<f64>()
        / n as f64
}

/// Mean and p99 of |lumel − expected|/E_flat over the window's lumels and channels.
fn errors(lm: &Lightmap, beta: f64, sky: [[f32; 3]; 2]) -> (f64, f64) {
    let [u0, v0, w, h] = WINDOW;
    let mut d: Vec<f64> = (v0..v0 + h)
        .flat_map(|v| (u0..u0 + w).map(move |u| (u, v)))
        .flat_map(|(u, v)| {
            let px = lm.data[(v * lm.width + u) as usize];
            (0..3).map(move |c| {
                let flat = (EAST[c] + WEST[c]) as f64 / 2.0;
                (px[c] as f64 - expected(beta, u, c, sky)).abs() / flat
            })
        })
        .collect();
    d.sort_by(f64::total_cmp);
    let mean = d.iter().sum::<f64>() / d.len() as f64;
    (mean, d[(d.len() as f64 * 0.99) as usize])
}

#[test]
fn a_v_valley_under_a_sky_bright_to_the_east_sees_its_closed_form_in_both_bakers() {
    let dir = tempfile::tempdir().unwrap();
    // 1024 × 512: the step at x = 0 blurs over half a pixel each side (bilinear).
    let split = |d: glam::Vec3| if d.x > 0.0 { EAST } else { WEST };
    std::fs::create_dir(dir.path().join("turned")).unwrap();
    write_map(&dir.path().join("split.exr"), 1024, 512, split);
    write_map(&dir.path().join("turned/split.exr"), 1024, 512, split);
    let beta_deg = 30.0f64;
    let beta = beta_deg.to_radians();
    let mut backends = vec!["cpu"];
    if have_device() {
        backends.push("vulkan");
    }
    let scene = v_valley(
        dir.path(),
        HALF,
        LENGTH,
        beta_deg,
        &image_light("split.exr", ""),
    );
    // The sky turned half round (`rotation = 180`: the bright side west) is the
    // negative control: the same closed form with the sides swapped must fail.
    let turned = v_valley(
        &dir.path().join("turned"),
        HALF,
        LENGTH,
        beta_deg,
        &image_light("split.exr", "rotation = 180"),
    );
    for backend in backends {
        for q in [Quality::Normal, Quality::High] {
            let mut flags = vec!["--backend", backend, "--quality", q.name()];
            if backend == "vulkan" {
                flags.push("--validate");
            }
            let lm = bake_window(&scene, &flags, WINDOW);
            let (mae, p99) = errors(&lm, beta, [EAST, WEST]);
            let b = q.bound();
            eprintln!("split sky, β {beta_deg}, {backend} {q}: mean {mae:.5} p99 {p99:.5}");
            assert!(
                mae <= b.mae && p99 <= b.p99,
                "{backend} {q}: mean {mae} p99 {p99} over {b:?}"
            );
            if q == Quality::Normal {
                let wrong = bake_window(&turned, &flags, WINDOW);
                let (mae_t, _) = errors(&wrong, beta, [EAST, WEST]);
                let (mae_s, p99_s) = errors(&wrong, beta, [WEST, EAST]);
                eprintln!(
                    "  turned 180°: against the sky as it was {mae_t:.5}, swapped {mae_s:.5}"
                );
                assert!(mae_t > 0.05, "rotation = 180 changed nothing: {mae_t}");
                assert!(mae_s <= b.mae && p99_s <= b.p99, "turned: {mae_s} {p99_s}");
            }
        }
    }
}

/// Cycles' direct light (tests/tools/cycles-sky.py) on `glb` under the map `sky` at
/// `res`² texels, `samples` a texel and `seed`, as lumel means over the `w`×`h`
/// lightmap (each texel weighing the surface it stands for, SPEC §2's mean).
fn cycles_sky(
    glb: &Path,
    sky: &Path,
    terrain: &lumel::geometry::terrain::Terrain,
    (res, samples, seed): (u32, u32, u32),
    (w, h): (u32, u32),
) -> Lightmap {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cycles");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/tools/cycles-sky.py");
    let o = std::process::Command::new("blender")
        .args(["-b", "--python", script.to_str().unwrap(), "--"])
        .args([glb, sky, &out].map(|p| p.to_str().unwrap()))
        .args([res, samples, seed].map(|v| v.to_string()))
        .output()
        .expect("blender runs");
    let log = String::from_utf8_lossy(&o.stdout);
    assert!(log.contains("LUMEL baked"), "{log}");
    let texels = read_f32s(&format!("{}.f32", out.display()));
    assert_eq!(texels.len(), (res * res * 3) as usize);
    texel_means(&texels, res, terrain, (w, h))
}

/// E of open flat ground under the map at `path`, by direct summation over its pixels:
/// (1/π) Σ L · sin(latitude) · dΩ over the rows above the horizon.
fn flat_light(path: &Path) -> [f64; 3] {
    let map = lumel::lightmap::files::read(path).unwrap();
    let (w, h) = (map.width as usize, map.height as usize);
    let mut e = [0.0f64; 3];
    for jt in 0..h / 2 {
        let lat = std::f64::consts::FRAC_PI_2 - (jt as f64 + 0.5) * std::f64::consts::PI / h as f64;
        let dw = std::f64::consts::TAU / w as f64 * std::f64::consts::PI / h as f64 * lat.cos();
        for i in 0..w {
            let p = map.data[jt * w + i];
            (0..3).for_each(|c| e[c] += p[c] as f64 * lat.sin() * dw / std::f64::consts::PI);
        }
    }
    e
}

/// Mean and p99 over lumels and channels of |a − b|/E_flat.
fn relative(a: &Lightmap, b: &Lightmap, flat: [f64; 3]) -> (f64, f64) {
    let mut d: Vec<f64> = a
        .data
        .iter()
        .zip(&b.data)
        .flat_map(|(x, y)| (0..3).map(move |c| (x[c] as f64 - y[c] as f64).abs() / flat[c]))
        .collect();
    d.sort_by(f64::total_cmp);
    (
        d.iter().sum::<f64>() / d.len() as f64,
        d[((d.len() as f64 * 0.99) as usize).min(d.len() - 1)],
    )
}

fn channel_means(lm: &Lightmap) -> [f64; 3] {
    let n = lm.data.len() as f64;
    [0, 1, 2].map(|c| lm.data.iter().map(|p| p[c] as f64).sum::<f64>() / n)
}

#[test]
fn an_image_sky_lights_as_cycles_lights_it_on_a_plane_a_tilted_plane_and_a_valley() {
    if !tools_present(&["blender"], "apt-get install blender python3-numpy") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // The sun at pitch 30, yaw 90 (toward +x): the sky's brightest region.
    let sky = lumel_sky(d, "sky", 3.0, 30.0, 90.0, 512);
    // The same sky holding a sun: 2×2 pixels at the sun's place 10⁴× as bright
    // (SPEC §12: 0.003 % of the pixels, about two thirds of the light on flat ground).
    let mut with_sun = lumel::lightmap::files::read(&sky).unwrap();
    let (mw, mh) = (with_sun.width, with_sun.height);
    // Toward (cos 30°, sin 30°, 0): u = ½, v = ½ + 30/180 (rows from the top here).
    for (i, jt) in [(mw / 2 - 1, 0), (mw / 2, 0), (mw / 2 - 1, 1), (mw / 2, 1)] {
        let jt = mh - 1 - (mh * 2 / 3) + jt;
        let p = &mut with_sun.data[(jt * mw + i) as usize];
        *p = p.map(|v| v * 1e4);
    }
    let sun_sky = d.join("sun.exr");
    lumel::lightmap::files::write(&with_sun, &sun_sky, lumel::lightmap::files::Format::Exr)
        .unwrap();
    let n = 33;
    let tan = |deg: f64| deg.to_radians().tan();
    // (name, heightmap, heights 0..1 over the 33² grid, height scale, sky): the face
    // of the tilted plane descends toward +x, so it faces the bright side; in the
    // valley under the sun the far face shades the floor of the face turned to it.
    type Case = (
        &'static str,
        &'static str,
        fn(u32, u32) -> f64,
        f64,
        &'static str,
    );
    let valley: fn(u32, u32) -> f64 = |i, _| (i as f64 - 16.0).abs() / 16.0;
    let cases: [Case; 4] = [
        ("plane", "plane", |_, _| 0.0, 1.0, "sky.exr"),
        (
            "tilted",
            "tilted",
            |i, _| 1.0 - i as f64 / 32.0,
            64.0 * tan(30.0),
            "sky.exr",
        ),
        ("valley", "valley", valley, 32.0 * tan(35.0), "sky.exr"),
        ("valley-sun", "valley", valley, 32.0 * tan(35.0), "sun.exr"),
    ];
    let mut bakers = vec!["cpu"];
    if have_device() {
        bakers.push("vulkan");
    }
    for (name, hm, height, rise, sky_file) in cases {
        let sky = d.join(sky_file);
        let flat = flat_light(&sky);
        write_heightmap(&d.join(format!("{hm}.png")), n, n, height);
        let scene = write_scene(
            d,
            name,
            &format!("size = 64\nheight = {rise}\nheightmap = {hm}.png\nlightmapsize = 16\n"),
            &image_light(sky_file, ""),
        );
        let lm = d.join(format!("{name}.exr"));
        bake_into(&scene, &lm, &["--backend", "cpu", "--quality", "normal"]);
        let glb = d.join(format!("{name}.glb"));
        run_ok(&[
            "export",
            scene.to_str().unwrap(),
            "-o",
            glb.to_str().unwrap(),
            "--lightmap",
            lm.to_str().unwrap(),
            "-q",
        ]);
        let spec = lumel::scene::Scene::load(&scene).unwrap();
        let terrain = lumel::geometry::terrain::Terrain::from_spec(&spec.terrain);
        let split = lumel::scene::lighting::LightSet::new(&spec.lights)
            .image
            .map(|i| i.suns.clone())
            .unwrap_or_default();
        if sky_file == "sun.exr" {
            // Split out as one sun toward it (docs/skies.md).
            let want = glam::Vec3::new(30f32.to_radians().cos(), 0.5, 0.0);
            assert_eq!(split.len(), 1, "{split:?}");
            assert!(split[0].toward.angle_between(want) < 0.01, "{split:?}");
        } else {
            assert!(split.is_empty(), "{split:?}");
        }
        let seeds = [0, 1].map(|s| cycles_sky(&glb, &sky, &terrain, (128, 96, s), (16, 16)));
        let mut truth = seeds[0].clone();
        for (t, b) in truth.data.iter_mut().zip(&seeds[1].data) {
            (0..3).for_each(|c| t[c] = 0.5 * (t[c] + b[c]));
        }
        let spread = relative(&seeds[0], &seeds[1], flat);
        let noise = (spread.0 / 2.0, spread.1 / 2.0);
        let tm = channel_means(&truth);
        eprintln!(
            "{name}: Cycles {:.4} {:.4} {:.4} (E flat by summation {:.4} {:.4} {:.4}), seeds' mean off by about {:.5} / {:.4}",
            tm[0], tm[1], tm[2], flat[0], flat[1], flat[2], noise.0, noise.1
        );
        if name == "plane" {
            for c in 0..3 {
                assert!(
                    (tm[c] / flat[c] - 1.0).abs() < 0.01,
                    "Cycles on the plane: {tm:?} vs {flat:?}"
                );
            }
        }
        let b = Quality::Normal.bound();
        for baker in &bakers {
            let mut flags = vec!["--backend", baker, "--quality", "normal"];
            if *baker == "vulkan" {
                flags.push("--validate");
            }
            let ours = bake_exr(&scene, &flags);
            let (mae, p99) = relative(&ours, &truth, flat);
            let m = channel_means(&ours);
            eprintln!(
                "  {baker} normal: {:.4} {:.4} {:.4}, mean |Δ|/E {mae:.5}, p99 {p99:.4}",
                m[0], m[1], m[2]
            );
            assert!(
                mae <= b.mae + noise.0 && p99 <= b.p99 + noise.1,
                "{name}, {baker}: {mae} / {p99}"
            );
            if name == "plane" {
                for c in 0..3 {
                    assert!(
                        (m[c] / flat[c] - 1.0).abs() < 0.002,
                        "{baker} on the plane: {m:?} vs {flat:?}"
                    );
                }
            }
        }
        if name == "tilted" {
            // The control: the same map turned 90° (its bright side to +z, beside the
            // face instead of before it) misses.
            let turned = write_scene(
                d,
                "tilted-turned",
                &format!("size = 64\nheight = {rise}\nheightmap = {hm}.png\nlightmapsize = 16\n"),
                &image_light("sky.exr", "rotation = 90"),
            );
            let wrong = bake_exr(&turned, &["--backend", "cpu", "--quality", "normal"]);
            let (mae, _) = relative(&wrong, &truth, flat);
            eprintln!("  cpu normal, the map turned 90°: mean |Δ|/E {mae:.5}");
            assert!(mae > 4.0 * (b.mae + noise.0), "turned 90°: {mae}");
        }
    }
}

#[test]
fn a_radiance_hdr_map_lights_flat_ground_with_its_value_and_bad_maps_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // A constant map of 0.5, 0.75, 1.25 as Radiance RGBE (exact in its 8-bit mantissas):
    // E on open flat ground is the value itself (SPEC §12), as a type = 1 sky's.
    let px = vec![image::Rgb([0.5f32, 0.75, 1.25]); 64 * 32];
    let f = std::fs::File::create(d.join("sky.hdr")).unwrap();
    image::codecs::hdr::HdrEncoder::new(std::io::BufWriter::new(f))
        .encode(&px, 64, 32)
        .unwrap();
    write_heightmap(&d.join("flat.png"), 9, 9, |_, _| 0.0);
    let terrain = "size = 8\nheight = 1\nheightmap = flat.png\nlightmapsize = 8\n";
    let scene = write_scene(d, "hdr", terrain, &image_light("sky.hdr", ""));
    let mut backends = vec!["cpu"];
    if have_device() {
        backends.push("vulkan");
    }
    for b in backends {
        let lm = bake_exr(&scene, &["--backend", b, "--quality", "draft"]);
        // The Vulkan baker's counts at `draft` on this 8 × 8 plane come out a few parts
        // in a thousand short under any sky (a uniform white sky gives 0.99902).
        let tolerance = if b == "cpu" { 1e-3 } else { 5e-3 };
        for p in &lm.data {
            for (c, want) in [0.5f32, 0.75, 1.25].iter().enumerate() {
                assert!((p[c] - want).abs() < tolerance * want, "{b}: {p:?}");
            }
        }
    }
    // Bad maps: exit 2, the scene's line named, nothing written.
    std::fs::write(
        d.join("grey.png"),
        std::fs::read(d.join("flat.png")).unwrap(),
    )
    .unwrap();
    let mut nan = lumel::lightmap::Lightmap::filled(8, 4, [0.5; 3]);
    nan.data[5] = [-1.0, 0.0, 0.0];
    lumel::lightmap::files::write(
        &nan,
        &d.join("nan.exr"),
        lumel::lightmap::files::Format::Exr,
    )
    .unwrap();
    std::fs::write(d.join("broken.exr"), b"not an exr").unwrap();
    for (light, want) in [
        ("[light]\ntype = 5\n", "has no `file`"),
        (
            &image_light("grey.png", "") as &str,
            "neither .exr nor .hdr",
        ),
        (&image_light("missing.exr", ""), "missing.exr"),
        (&image_light("broken.exr", ""), "cannot be decoded"),
        (&image_light("nan.exr", ""), "pixel (5, 0)"),
        (&image_light("sky.hdr", "rotation = x"), "rotation"),
        (&image_light("../sky.hdr", ""), "outside"),
    ] {
        let scene = write_scene(d, "bad", terrain, light);
        let out = d.join("bad-out.exr");
        let err = bake_refused(&scene, &out, light);
        assert!(
            err.contains("bad.ini:") && err.contains(want),
            "{light}: {err}"
        );
        assert!(!out.exists(), "{light}: wrote {}", out.display());
    }
}

/// The cpu's horizon sectors under an image sky are its pilot's (src/bake/sky_pilot.rs,
/// docs/skies.md): twice the quality's under canyon-dusk's low glow, whose light
/// varies with azimuth where the canyon's walls hide it; the quality's own on hills
/// under a Preetham sky, where they keep the bound (docs/skies.md's table); a uniform
/// sky always the quality's, `reference` always twice.
#[test]
fn the_cpu_sky_pilot_doubles_the_sectors_only_where_the_map_needs_them() {
    use lumel::bake::sky_pilot::cpu_image_sectors;
    use lumel::scene::Scene;
    let scenes = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let canyon = Scene::load(&scenes.join("canyon-dusk.ini")).unwrap();
    let uniform = Scene::load(&scenes.join("canyon.ini")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(scenes.join("hills.png"), dir.path().join("hills.png")).unwrap();
    lumel_sky(dir.path(), "sky", 3.0, 30.0, 45.0, 512);
    let hills = write_scene(
        dir.path(),
        "hills",
        "size = 256\nheight = 48\nheightmap = hills.png\nlightmapsize = 64\n",
        &format!(
            "{}\n{}",
            image_light("sky.exr", ""),
            sun(30.0, 45.0, [255, 240, 215])
        ),
    );
    let hills = Scene::load(&hills).unwrap();
    for q in [Quality::Draft, Quality::Normal, Quality::High] {
        let lumel::cpu::sky::Sky::Horizon { sectors: n, .. } = q.cpu_sky() else {
            panic!("{q}: not a horizon sky");
        };
        assert_eq!(
            cpu_image_sectors(&canyon, q, n),
            2 * n,
            "canyon-dusk at {q}"
        );
        assert_eq!(
            cpu_image_sectors(&hills, q, n),
            n,
            "hills under Preetham at {q}"
        );
        assert_eq!(
            cpu_image_sectors(&uniform, q, n),
            n,
            "canyon, uniform sky, at {q}"
        );
    }
    assert_eq!(cpu_image_sectors(&hills, Quality::Reference, 64), 128);
}
