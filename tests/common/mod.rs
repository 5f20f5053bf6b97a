//! Helpers shared by the integration tests: writing heightmaps and scenes, running the
//! binary, reading lightmaps.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The built `lumel` binary, its cache (pipelines, `auto`'s calibration) in the target
/// folder rather than the user's: a calibration measured while the suite keeps both
/// cores busy is several times slow, and stored in `~/.cache/lumel` it skewed the next
/// bakes' `auto` picks outside the suite until they missed by 1.5× (2026-12-23: canyon
/// and hills at 128² predicted at 2.6–2.8× their Vulkan times). A test that sets its own
/// `LUMEL_CACHE_DIR` overrides this.
pub fn lumel() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_lumel"));
    c.env("LUMEL_CACHE_DIR", cache_dir());
    c
}

/// The cache folder the suite's `lumel` runs share (see [`lumel`]).
pub fn cache_dir() -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR")).join("lumel-cache")
}

/// Runs `lumel` with `args`, returning its output.
pub fn run(args: &[&str]) -> Output {
    lumel().args(args).output().expect("lumel runs")
}

/// Runs `lumel` and panics with its stderr unless it exits 0.
pub fn run_ok(args: &[&str]) -> Output {
    let out = run(args);
    assert!(
        out.status.success(),
        "lumel {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// `lumel bake SCENE -o OUT --backend BACKEND EXTRA…`, which must succeed; its output.
pub fn bake_ok(scene: &Path, out: &Path, backend: &str, extra: &[&str]) -> Output {
    let mut args = vec![
        "bake",
        scene.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--backend",
        backend,
    ];
    args.extend_from_slice(extra);
    run_ok(&args)
}

/// `lumel bake SCENE -o OUT --backend cpu`, which must exit 2 (bad input); its stderr.
/// `what` names the case in the failure message.
pub fn bake_refused(scene: &Path, out: &Path, what: &str) -> String {
    let o = run(&[
        "bake",
        scene.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
    ]);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(2), "{what}: {err}");
    err
}

/// `lumel sky` of turbidity `t`, the sun at `pitch`, `yaw`, `size` pixels wide, into
/// `dir/name.exr`; its path.
pub fn lumel_sky(dir: &Path, name: &str, t: f64, pitch: f64, yaw: f64, size: u32) -> PathBuf {
    let out = dir.join(format!("{name}.exr"));
    run_ok(&[
        "sky",
        "-o",
        out.to_str().unwrap(),
        "--turbidity",
        &t.to_string(),
        "--pitch",
        &pitch.to_string(),
        "--yaw",
        &yaw.to_string(),
        "--size",
        &size.to_string(),
    ]);
    out
}

/// Writes an n×m 16-bit grey PNG from `f(i, j)` in [0, 1].
pub fn write_heightmap(path: &Path, n: u32, m: u32, f: impl Fn(u32, u32) -> f64) {
    let raw: Vec<u16> = (0..n * m)
        .map(|k| (f(k % n, k / n).clamp(0.0, 1.0) * 65535.0).round() as u16)
        .collect();
    image::ImageBuffer::<image::Luma<u16>, _>::from_raw(n, m, raw)
        .unwrap()
        .save(path)
        .unwrap();
}

/// A sun `[light]` section.
pub fn sun(pitch: f64, yaw: f64, rgb: [u8; 3]) -> String {
    format!(
        "[light]\ntype = 2\npitch = {pitch}\nyaw = {yaw}\nred = {}\ngreen = {}\nblue = {}\n",
        rgb[0], rgb[1], rgb[2]
    )
}

/// An ambient `[light]` section.
pub fn sky(rgb: [u8; 3]) -> String {
    format!(
        "[light]\ntype = 1\nred = {}\ngreen = {}\nblue = {}\n",
        rgb[0], rgb[1], rgb[2]
    )
}

/// Writes `dir/name.ini` with a terrain section and `rest`, returning its path.
pub fn write_scene(dir: &Path, name: &str, terrain: &str, rest: &str) -> PathBuf {
    let p = dir.join(format!("{name}.ini"));
    std::fs::write(&p, format!("[terrain]\n{terrain}\n{rest}")).unwrap();
    p
}

/// Runs `lumel bake scene -o out --quiet` with `extra` flags.
pub fn bake_into(scene: &Path, out: &Path, extra: &[&str]) {
    let mut args = vec![
        "bake",
        scene.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--quiet",
    ];
    args.extend_from_slice(extra);
    run_ok(&args);
}

/// Bakes `scene` to an EXR (in a temporary folder, never beside the scene) with extra
/// flags and reads it back.
pub fn bake_exr(scene: &Path, extra: &[&str]) -> lumel::lightmap::Lightmap {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("lightmap.exr");
    bake_into(scene, &out, extra);
    lumel::lightmap::files::read(&out).unwrap()
}

/// Bakes only the window `[u0, v0, w, h]` of `scene`'s lightmap (`--region`: its lumels
/// are the whole bake's, to the bit on the cpu) and returns it placed in a full-size
/// lightmap whose other lumels are NaN, so a check that strays outside the window it
/// asked for fails instead of reading zeros.
pub fn bake_window(scene: &Path, extra: &[&str], window: [u32; 4]) -> lumel::lightmap::Lightmap {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("part.exr");
    let region = window.map(|x| x.to_string()).join(",");
    bake_into(
        scene,
        &out,
        &[&["--region", region.as_str()], extra].concat(),
    );
    let part = lumel::lightmap::part::read(&out).unwrap();
    let lumel::lightmap::part::Lumels::Light(lumels) = &part.lumels else {
        panic!("{}: not a light part", out.display());
    };
    let (fw, fh) = part.header.full;
    let mut lm = lumel::lightmap::Lightmap::filled(fw, fh, [f32::NAN; 3]);
    let [u0, v0, w, h] = window;
    for v in 0..h {
        for u in 0..w {
            lm.data[((v0 + v) * fw + u0 + u) as usize] = lumels.get(u, v);
        }
    }
    lm
}

/// True when a Vulkan device is usable. Outside CI a missing device prints why and the
/// caller skips; with `CI=true` it panics, since CI installs lavapipe.
pub fn have_device() -> bool {
    let ok = lumel::gpu::list_devices().is_ok_and(|d| d.iter().any(|d| d.queue_family.is_some()));
    if !ok {
        if std::env::var("CI").is_ok_and(|v| v == "true") {
            panic!("CI=true but no Vulkan device: install mesa-vulkan-drivers (lavapipe)");
        }
        eprintln!("skipping: no Vulkan device (install mesa-vulkan-drivers for lavapipe)");
    }
    ok
}

/// Bakes with vulkan and the validation layer; checks the stats and that the layer
/// reported nothing. Returns the lightmap and the stats.
pub fn bake_vulkan(
    scene: &Path,
    out: &Path,
    extra: &[&str],
) -> (lumel::lightmap::Lightmap, serde_json::Value) {
    let stats = out.with_extension("json");
    let flags = ["--validate", "--stats", stats.to_str().unwrap(), "--quiet"];
    let o = bake_ok(scene, out, "vulkan", &[&flags[..], extra].concat());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !err.contains("vulkan validation"),
        "validation messages: {err}"
    );
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    assert_eq!(s["backend"], "vulkan");
    assert_eq!(
        s["validation_messages"], 0,
        "validation layer inactive or reported: {s}"
    );
    (lumel::lightmap::files::read(out).unwrap(), s)
}

/// A V valley along z, `2·half` cells wide and `length` long (a cell is 1 × 1): height
/// |x − half|·tan β, the floor at x = half, the ridges at the terrain's edges; a lumel a
/// cell; `rest` the scene's lights (and `[bake]`). Written into `dir` as `NAME.ini`,
/// NAME from β and whether there is light, so two variants can sit side by side.
pub fn v_valley(dir: &Path, half: u32, length: u32, beta_deg: f64, rest: &str) -> PathBuf {
    let name = format!(
        "valley{beta_deg}{}",
        if rest.is_empty() { "" } else { "-lit" }
    );
    write_heightmap(
        &dir.join(format!("{name}.png")),
        2 * half + 1,
        length + 1,
        |i, _| (i as f64 - half as f64).abs() / half as f64,
    );
    let rise = half as f64 * beta_deg.to_radians().tan();
    write_scene(
        dir,
        &name,
        &format!(
            "size = {}, {length}\nheightmap = {name}.png\nheight = {rise}\nlightmapsize = {}x{length}",
            2 * half,
            2 * half
        ),
        rest,
    )
}

/// Bakes `scene` in-process with `opts` (its backend: cpu, or Vulkan with the validation
/// layer, which must report nothing).
pub fn bake_with_options(
    scene: &lumel::scene::Scene,
    mut opts: lumel::bake::BakeOptions,
) -> lumel::bake::BakeOutput {
    use lumel::progress::NoProgress;
    match opts.backend {
        lumel::bake::Backend::Vulkan => {
            opts.validate = true;
            let out = lumel::bake::vulkan::bake(scene, &opts, 0.0, &NoProgress).unwrap();
            assert_eq!(out.stats.vulkan().unwrap().validation_messages, Some(0));
            out
        }
        _ => lumel::bake::bake_cpu(scene, &opts, 0.0, &NoProgress).unwrap(),
    }
}

/// The bakers this machine has: the cpu, and Vulkan where a device is.
pub fn test_backends() -> Vec<lumel::bake::Backend> {
    let mut b = vec![lumel::bake::Backend::Cpu];
    if have_device() {
        b.push(lumel::bake::Backend::Vulkan);
    }
    b
}

/// Whether the command-line tool `tool` is on PATH.
pub fn have(tool: &str) -> bool {
    Command::new("sh")
        .args(["-c", &format!("command -v {tool}")])
        .output()
        .is_ok_and(|o| o.status.success())
}

/// Whether every one of `tools` (real clients the tests run) is installed: outside CI a
/// missing one is said and the test skips; with `CI=true` it fails (`.ci/setup-tests`
/// installs them; `install` says how by hand).
pub fn tools_present(tools: &[&str], install: &str) -> bool {
    let missing: Vec<&str> = tools.iter().copied().filter(|t| !have(t)).collect();
    if missing.is_empty() {
        return true;
    }
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!("CI=true but {missing:?} missing: run .ci/setup-tests");
    }
    eprintln!("skipping: {missing:?} not installed ({install})");
    false
}

/// The shipped scenes (`scenes/*.ini`, sorted) whose bake is a lightmap: every one but
/// those of `output = radiation`, whose five bands tests/radiation.rs bakes and checks.
pub fn light_scenes() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "ini"))
        .filter(|p| {
            let output = lumel::scene::Scene::load(p).unwrap().bake.output;
            !matches!(
                output,
                Some((lumel::scene::quantity::Quantity::Radiation, _))
            )
        })
        .collect();
    v.sort();
    v
}

/// A file of little-endian f32s (what tests/tools' Blender scripts write).
pub fn read_f32s(path: &str) -> Vec<f32> {
    std::fs::read(path)
        .unwrap_or_else(|e| panic!("{path}: {e}"))
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect()
}

/// Texels of a `res`² bake over the terrain's lightmap UVs (RGB f32s, rows from z = 0)
/// as lumel means over a `w`×`h` lightmap, each texel weighing the surface area it
/// stands for (1/N.y of its facet on `terrain`, SPEC §2's mean).
pub fn texel_means(
    texels: &[f32],
    res: u32,
    terrain: &lumel::geometry::terrain::Terrain,
    (w, h): (u32, u32),
) -> lumel::lightmap::Lightmap {
    let mut sum = vec![[0.0f64; 3]; (w * h) as usize];
    let mut weight = vec![0.0f64; (w * h) as usize];
    for j in 0..res {
        for i in 0..res {
            let (x, z) = (
                (i as f32 + 0.5) / res as f32 * terrain.sx,
                (j as f32 + 0.5) / res as f32 * terrain.sz,
            );
            let mut a = 0.0f64;
            terrain.for_each_piece(x, z, |sp, share| a += (share / sp.normal.y) as f64);
            let k = ((j * h / res) * w + i * w / res) as usize;
            let p = ((j * res + i) * 3) as usize;
            for c in 0..3 {
                sum[k][c] += a * texels[p + c] as f64;
            }
            weight[k] += a;
        }
    }
    lumel::lightmap::Lightmap {
        width: w,
        height: h,
        data: sum
            .iter()
            .zip(&weight)
            .map(|(s, a)| s.map(|v| (v / a) as f32))
            .collect(),
    }
}

/// What a light scene's quality bounds are relative to, per channel: 1, but under an
/// image sky the E of open flat ground under its map, its split-out suns included
/// (SPEC §12).
pub fn image_sky_unit(scene: &Path) -> [f32; 3] {
    let s = lumel::scene::Scene::load(scene).unwrap();
    match lumel::scene::lighting::LightSet::new(&s.lights).image {
        Some(sky) => sky.bound_unit().map(|e| e as f32),
        None => [1.0; 3],
    }
}

/// `lm` with each channel divided by `by`'s.
pub fn per_channel(lm: &lumel::lightmap::Lightmap, by: [f32; 3]) -> lumel::lightmap::Lightmap {
    lumel::lightmap::Lightmap {
        data: lm
            .data
            .iter()
            .map(|p| [0, 1, 2].map(|c| p[c] / by[c]))
            .collect(),
        ..lm.clone()
    }
}
