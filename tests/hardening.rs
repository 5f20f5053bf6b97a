//! Hardening, round two: the faults an adversarial run found, each as it was reported,
//! and the classes behind them. Bad input exits 2 naming the file, line or value and
//! writes nothing; faults while running exit 1; nothing a user gives puts a NaN into a
//! lightmap or lets a panic through.

use crate::common::*;
use std::path::{Path, PathBuf};
use std::process::Output;

/// A 17×17 hill heightmap and a scene over it in `dir`, with `rest` after [terrain].
fn scene(dir: &Path, name: &str, terrain_extra: &str, rest: &str) -> PathBuf {
    let hm = dir.join("h.png");
    if !hm.exists() {
        write_heightmap(&hm, 17, 17, |i, j| {
            let (x, z) = (i as f64 / 16.0 - 0.5, j as f64 / 16.0 - 0.5);
            (1.0 - 2.0 * (x * x + z * z)).max(0.0)
        });
    }
    write_scene(
        dir,
        name,
        &format!("size = 64\nheightmap = h.png\nheight = 16\n{terrain_extra}"),
        rest,
    )
}

pub(crate) fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Runs `args`, expects exit `code` and stderr containing every one of `says`.
pub(crate) fn expect(args: &[&str], code: i32, says: &[&str]) -> Output {
    let o = run(args);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(code), "lumel {args:?}: {err}");
    for s in says {
        assert!(err.contains(s), "lumel {args:?}: expected {s:?} in: {err}");
    }
    o
}

/// The names of the files in `dir`, sorted.
fn files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn device_nodes_are_written_through_not_replaced_and_a_full_one_fails() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sc = scene(d, "s", "", &sky([200, 200, 200]));
    let null = d.join("null");
    let full = d.join("full");
    let mk = |p: &Path, minor: &str| {
        let ok = std::process::Command::new("mknod")
            .args([s(p), "c", "1", minor])
            .status()
            .is_ok_and(|st| st.success());
        assert!(ok, "mknod needs root (tests run as root here and in CI)");
    };
    mk(&null, "3");
    mk(&full, "7");
    use std::os::unix::fs::FileTypeExt;
    let o = run_ok(&[
        "bake",
        s(&sc),
        "-o",
        s(&null),
        "--format",
        "png8",
        "--size",
        "8",
        "--quiet",
    ]);
    assert!(o.status.success());
    assert!(
        std::fs::metadata(&null)
            .unwrap()
            .file_type()
            .is_char_device(),
        "the node was replaced"
    );
    expect(
        &[
            "bake",
            s(&sc),
            "-o",
            s(&full),
            "--format",
            "png8",
            "--size",
            "8",
            "--quiet",
        ],
        1,
        &["No space left on device"],
    );
    assert!(std::fs::metadata(&full)
        .unwrap()
        .file_type()
        .is_char_device());
    // Standard output takes the PNG bytes themselves.
    let o = run_ok(&[
        "bake",
        s(&sc),
        "-o",
        "/dev/stdout",
        "--format",
        "png8",
        "--size",
        "8",
        "--quiet",
    ]);
    assert!(
        o.stdout.starts_with(b"\x89PNG"),
        "{:?}",
        &o.stdout[..8.min(o.stdout.len())]
    );
    // A socket is neither: refused before the bake.
    let sock = d.join("sock");
    let _l = std::os::unix::net::UnixListener::bind(&sock).unwrap();
    expect(
        &[
            "bake",
            s(&sc),
            "-o",
            s(&sock),
            "--format",
            "png8",
            "--quiet",
        ],
        2,
        &["not a regular file"],
    );
    // Nothing else was left in the folder (no temporary files).
    assert_eq!(files(d), ["full", "h.png", "null", "s.ini", "sock"]);
}

#[test]
fn sun_path_samples_are_bounded_and_always_inside_the_window() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let path = |name: &str, keys: &str| {
        scene(
            d,
            name,
            "lightmapsize = 8",
            &format!("[light]\ntype = 4\nlatitude = 50\nday = 172\n{keys}\n"),
        )
    };
    for step in ["0.000001", "0.0001", "0.01"] {
        let sc = path("tiny", &format!("step = {step}"));
        let out = d.join("tiny.exr");
        expect(
            &["bake", s(&sc), "-o", s(&out), "--quiet"],
            2,
            &["tiny.ini:10", &format!("step = {step}"), "at most 86400"],
        );
        assert!(!out.exists());
    }
    // One sample of a 10–14 h window with a step longer than it: at 12:00, its middle
    // (the sun at its highest: the same as a directional light there).
    let p = lumel::scene::lighting::SunPath {
        latitude: 50.0,
        transmittance: 0.7,
        beam: false,
        day: 172.0,
        from: 10.0,
        to: 14.0,
        step: 1000.0,
        days: (172, 172),
        day_step: 1,
        linke: [3.0; 12],
    };
    let t: Vec<f64> = p.positions().iter().map(|q| q.time).collect();
    assert_eq!(t, [12.0]);
    let p = lumel::scene::lighting::SunPath { step: 1e9, ..p };
    assert_eq!(p.positions()[0].time, 12.0);
    // Where the step divides the window, every step minutes, centred in each.
    let p = lumel::scene::lighting::SunPath { step: 60.0, ..p };
    let t: Vec<f64> = p.positions().iter().map(|q| q.time).collect();
    assert_eq!(t, [10.5, 11.5, 12.5, 13.5]);
    // A 7-minute step over 4 h: 34 samples spread evenly, the last inside the window.
    let p = lumel::scene::lighting::SunPath { step: 7.0, ..p };
    let t: Vec<f64> = p.positions().iter().map(|q| q.time).collect();
    assert_eq!(t.len(), 34);
    assert!(t[0] > 10.0 && *t.last().unwrap() < 14.0, "{t:?}");
}

#[test]
fn huge_lamp_ranges_give_finite_light_in_both_bakers() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let device = have_device();
    for range in ["1e19", "1e20", "1e30"] {
        let sc = scene(
            d,
            "lamp",
            "lightmapsize = 16",
            &format!("[light]\ntype = 3\nx = 32\ny = 30\nz = 32\nrange = {range}\n"),
        );
        let mut backends = vec!["cpu"];
        if device {
            backends.push("vulkan");
        }
        for b in backends {
            let lm = bake_exr(&sc, &["--backend", b]);
            let bad = lm.data.iter().flatten().filter(|v| !v.is_finite()).count();
            assert_eq!(bad, 0, "range {range}, {b}: {bad} non-finite values");
            // r ≫ d: no falloff, so the lamp straight above the hilltop gives N·l ≈ 1.
            let top = lm.get(8, 8)[0];
            assert!(top > 0.9 && top <= 1.0 + 1e-4, "range {range}, {b}: {top}");
        }
    }
}

#[test]
fn a_non_finite_lightmap_is_an_internal_error_and_nothing_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let mut lm = lumel::lightmap::Lightmap::filled(4, 4, [0.5; 3]);
    lm.data[6] = [f32::NAN, 0.0, 0.0];
    let out = dir.path().join("x.exr");
    let e =
        lumel::lightmap::files::write(&lm, &out, lumel::lightmap::files::Format::Exr).unwrap_err();
    assert!(!e.is_input(), "{e}");
    assert!(e.to_string().contains("u = 2, v = 1"), "{e}");
    assert!(files(dir.path()).is_empty());
}

#[test]
fn placements_that_lose_f32_precision_are_refused_before_any_bake() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("t.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    for (scale, refused) in [
        ("1e19", true),
        ("1e15", true),
        ("1e12", true),
        ("1e5", true),
        ("10", false),
    ] {
        let sc = scene(
            d,
            "big",
            "lightmapsize = 8",
            &format!(
                "{}[mesh]\nfile = t.obj\nx = 30\nz = 30\nscale = {scale}\n",
                sky([200; 3])
            ),
        );
        let out = d.join("big.exr");
        for b in ["cpu", "vulkan"] {
            let args = ["bake", s(&sc), "-o", s(&out), "--backend", b, "--quiet"];
            if refused {
                expect(&args, 2, &["big.ini:11", "1000 × the terrain's size"]);
                assert!(!out.exists());
            } else if b == "cpu" || have_device() {
                run_ok(&args);
            }
        }
    }
}

#[test]
fn long_thin_lumels_cost_what_their_cells_cost() {
    // 1×1024 lumels over a 257×257 heightmap: each lumel spans 256 cells along x and a
    // quarter of one along z. The cpu's lattice is per axis: 4·256 × 4·1 coarse cells a
    // lumel, not 1024 × 1024, which is what made this bake run for minutes.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_heightmap(&d.join("h.png"), 257, 257, |i, j| {
        ((i as f64 * 0.07).sin() + (j as f64 * 0.05).cos() + 2.0) / 4.0
    });
    let sc = write_scene(
        d,
        "s",
        "size = 256\nheightmap = h.png\nheight = 30",
        &(sky([100; 3]) + &sun(35.0, 20.0, [200; 3])),
    );
    let (_, stats) = bake_with_stats(&sc, &["--size", "1x1024", "--backend", "cpu"]);
    assert!(
        stats["sampling"]
            .as_str()
            .unwrap()
            .contains("256 along x, 1 along z"),
        "{stats}"
    );
    let rays = stats["rays"].as_u64().unwrap();
    let (_, square) = bake_with_stats(&sc, &["--size", "32", "--backend", "cpu"]);
    // 1024 lumels either way, covering 64 cells each; the thin ones are clamped to one
    // cell along z (4096 coarse cells a lumel against 1024), and their long shadow
    // edges refine more: measured 6.1 times the square bake's rays (it was over 50).
    let sq = square["rays"].as_u64().unwrap();
    assert!(rays < 8 * sq, "thin {rays} rays, square {sq}");
    if have_device() {
        let out = d.join("v.exr");
        let (_, v) = bake_vulkan(&sc, &out, &["--size", "1x1024"]);
        let px = v["pixels"].as_u64().unwrap();
        // 0.25-cell pixels over 256×256 cells: about 1 M a direction, not 1 G.
        assert!(px < 500_000_000, "{px} pixels");
    }
}

fn bake_with_stats(scene: &Path, extra: &[&str]) -> (lumel::lightmap::Lightmap, serde_json::Value) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o.exr");
    let st = dir.path().join("o.json");
    let mut args = vec![
        "bake",
        s(scene),
        "-o",
        s(&out),
        "--stats",
        s(&st),
        "--quiet",
    ];
    args.extend_from_slice(extra);
    run_ok(&args);
    (
        lumel::lightmap::files::read(&out).unwrap(),
        serde_json::from_str(&std::fs::read_to_string(&st).unwrap()).unwrap(),
    )
}

#[test]
fn merge_checks_the_parts_blur() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sc = scene(d, "s", "lightmapsize = 8", &sky([200; 3]));
    let part = |i: &str| d.join(format!("p{i}.exr"));
    for i in ["0", "1"] {
        run_ok(&[
            "bake",
            s(&sc),
            "-o",
            s(&part(i)),
            "--tiles",
            "2",
            "--tile-index",
            i,
            "--blur",
            "1",
            "--quiet",
        ]);
    }
    let out = d.join("m.exr");
    run_ok(&["merge", s(&part("0")), s(&part("1")), "-o", s(&out)]);
    std::fs::remove_file(&out).unwrap();
    // Rewrite one part's blur in its header (same length, so the EXR stays valid).
    let patch = |i: &str, from: &str, to: &str| {
        let mut b = std::fs::read(part(i)).unwrap();
        let k = b
            .windows(from.len())
            .position(|w| w == from.as_bytes())
            .unwrap();
        b[k..k + to.len()].copy_from_slice(to.as_bytes());
        std::fs::write(part(i), b).unwrap();
    };
    // Since round three a part's checksum covers its blur: the changed part is named
    // whichever order the parts come in.
    patch("1", "1.0", "1.5");
    expect(
        &["merge", s(&part("0")), s(&part("1")), "-o", s(&out)],
        2,
        &["p1.exr", "changed after the bake"],
    );
    expect(
        &["merge", s(&part("1")), s(&part("0")), "-o", s(&out)],
        2,
        &["p1.exr", "changed after the bake"],
    );
    patch("0", "1.0", "NaN");
    patch("1", "1.5", "inf");
    expect(
        &["merge", s(&part("0")), s(&part("1")), "-o", s(&out)],
        2,
        &["lumel.blur", "NaN"],
    );
    assert!(!out.exists());
}

#[test]
fn compare_fails_every_bound_on_nan_and_counts_it() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let a = lumel::lightmap::Lightmap::filled(4, 4, [0.5; 3]);
    let mut b = a.clone();
    b.data[0] = [f32::NAN, 0.5, 0.5];
    let (pa, pb) = (d.join("a.exr"), d.join("b.exr"));
    let exr = lumel::lightmap::files::Format::Exr;
    lumel::lightmap::files::write(&a, &pa, exr).unwrap();
    // The writers refuse NaN; a foreign EXR can hold it.
    image::Rgb32FImage::from_raw(4, 4, b.data.iter().flatten().copied().collect())
        .unwrap()
        .save(&pb)
        .unwrap();
    for bound in ["--max-mae", "--max-p99"] {
        let o = expect(
            &["compare", s(&pa), s(&pb), bound, "0.01"],
            1,
            &["NaN or infinite"],
        );
        assert!(String::from_utf8_lossy(&o.stdout).contains("non-finite: 1 values"));
    }
    let o = run(&["compare", s(&pa), s(&pb), "--json", "--max-mae", "0.01"]);
    assert_eq!(o.status.code(), Some(1));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["non_finite"], 1);
    assert_eq!(v["mae"], 0.0);
    assert_eq!(v["pass"], false);
    // Negative control: the same files without the NaN pass.
    run_ok(&[
        "compare",
        s(&pa),
        s(&pa),
        "--max-mae",
        "0.01",
        "--max-p99",
        "0.01",
    ]);
}

#[test]
fn outputs_are_checked_before_the_work_and_land_together() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sc = scene(d, "s", "lightmapsize = 8", &sky([200; 3]));
    std::fs::create_dir(d.join("out")).unwrap();
    let o = |p: &str| d.join(p).to_str().unwrap().to_string();
    // generate writes PNG: other extensions are refused.
    for name in ["g.exr", "g.txt"] {
        expect(
            &["generate", "-o", &o(name)],
            2,
            &[name, "expected a .png path"],
        );
    }
    // -o and --stats naming one file.
    expect(
        &[
            "bake",
            s(&sc),
            "-o",
            &o("x.exr"),
            "--stats",
            &o("./x.exr"),
            "--quiet",
        ],
        2,
        &["both name"],
    );
    // A folder, or a path ending in /, for every command that writes.
    for out in [o("out"), format!("{}/", o("out"))] {
        expect(&["bake", s(&sc), "-o", &out, "--quiet"], 2, &["folder"]);
        expect(&["generate", "-o", &out], 2, &["folder"]);
        expect(
            &["compare", "--scene", s(&sc), "--diff", &out],
            2,
            &["folder"],
        );
    }
    // A --stats path that is a folder: refused before the bake, no lightmap written.
    let stats = d.join("stats.json");
    std::fs::create_dir(&stats).unwrap();
    let lm = o("lm.exr");
    expect(
        &["bake", s(&sc), "-o", &lm, "--stats", s(&stats), "--quiet"],
        2,
        &["folder"],
    );
    assert!(!Path::new(&lm).exists());
    let mut left = files(d);
    left.retain(|f| f.starts_with('.'));
    assert!(left.is_empty(), "temporary files left: {left:?}");
}

#[test]
fn outputs_of_one_bake_land_together_or_not_at_all() {
    // The stats' rename fails after the lightmap's temporary file is ready: a folder
    // named like the stats file is made in the short window by a watcher is racy, so the
    // library is driven directly.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut out = lumel::lightmap::output::Outputs::new();
    let lm = lumel::lightmap::Lightmap::filled(2, 2, [0.5; 3]);
    lumel::lightmap::files::stage(
        &mut out,
        &lm,
        &d.join("a.exr"),
        lumel::lightmap::files::Format::Exr,
        &Default::default(),
    )
    .unwrap();
    let r = out.stage(&d.join("a.json"), |_| {
        Err(lumel::Error::Io {
            context: "writing a.json".into(),
            cause: std::io::Error::from(std::io::ErrorKind::StorageFull),
        })
    });
    assert!(r.is_err());
    drop(out);
    assert!(files(d).is_empty(), "{:?}", files(d));
}

#[test]
fn scene_text_a_bom_is_skipped_and_latin1_is_located() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sc = scene(d, "s", "lightmapsize = 8", &sky([200; 3]));
    let text = std::fs::read(&sc).unwrap();
    let bom = d.join("bom.ini");
    std::fs::write(&bom, [&b"\xEF\xBB\xBF"[..], &text].concat()).unwrap();
    let out = d.join("bom.exr");
    run_ok(&["bake", s(&bom), "-o", s(&out), "--quiet"]);
    let latin = d.join("latin.ini");
    let t = String::from_utf8(text)
        .unwrap()
        .replace("type = 1", "name = caf#\ntype = 1");
    let bytes: Vec<u8> = t
        .bytes()
        .map(|b| if b == b'#' { 0xE9 } else { b })
        .collect();
    std::fs::write(&latin, bytes).unwrap();
    let out = d.join("latin.exr");
    expect(
        &["bake", s(&latin), "-o", s(&out), "--quiet"],
        2,
        &["latin.ini:7", "column 11", "0xE9", "UTF-8"],
    );
    assert!(!out.exists());
}

#[test]
fn paths_that_leave_the_scene_folder_are_refused_unless_allowed() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sub = d.join("sub");
    std::fs::create_dir(&sub).unwrap();
    write_heightmap(&d.join("up.png"), 9, 9, |i, _| i as f64 / 8.0);
    write_heightmap(&sub.join("h.png"), 9, 9, |i, _| i as f64 / 8.0);
    let out = d.join("o.exr");
    let bake = |sc: &Path, allow: bool| {
        let mut a = vec!["bake", s(sc), "-o", s(&out), "--quiet"];
        if allow {
            a.push("--allow-outside");
        }
        run(&a)
    };
    let abs = write_scene(
        &sub,
        "abs",
        &format!("size = 8\nheightmap = {}", d.join("up.png").display()),
        &sky([200; 3]),
    );
    let up = write_scene(
        &sub,
        "up",
        "size = 8\nheightmap = ../up.png",
        &sky([200; 3]),
    );
    let lm = write_scene(
        &sub,
        "lm",
        "size = 8\nheightmap = h.png\nlightmap = ../stolen.png",
        &sky([200; 3]),
    );
    for (sc, says) in [(&abs, "absolute path"), (&up, "leads outside")] {
        let o = bake(sc, false);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(
            stderr(&o).contains(says) && stderr(&o).contains(":3:"),
            "{}",
            stderr(&o)
        );
        assert!(!out.exists());
        let o = bake(sc, true);
        assert!(o.status.success(), "{}", stderr(&o));
        std::fs::remove_file(&out).unwrap();
    }
    let o = run(&["bake", s(&lm), "--quiet"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(!d.join("stolen.png").exists());
    // A glTF whose buffer is /etc/passwd: refused naming the buffer.
    let gltf = r#"{"asset":{"version":"2.0"},"buffers":[{"uri":"/etc/passwd","byteLength":36}],
        "bufferViews":[{"buffer":0,"byteLength":36}],
        "accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,1]}],
        "meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],"nodes":[{"mesh":0}],"scenes":[{"nodes":[0]}],"scene":0}"#;
    std::fs::write(sub.join("m.gltf"), gltf).unwrap();
    let m = write_scene(
        &sub,
        "m",
        "size = 8\nheightmap = h.png",
        &(sky([200; 3]) + "[mesh]\nfile = m.gltf\n"),
    );
    let o = bake(&m, false);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("buffer 0") && stderr(&o).contains("/etc/passwd"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn set_but_unparsable_environment_variables_are_usage_errors() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sc = scene(d, "s", "lightmapsize = 8", &sky([200; 3]));
    let out = d.join("o.exr");
    let base = ["bake", s(&sc), "-o", s(&out), "--quiet"];
    let with = |k: &str, v: &str, extra: &[&str]| {
        let o = lumel().args(base).args(extra).env(k, v).output().unwrap();
        (o.status.code(), stderr(&o))
    };
    for (k, v, extra) in [
        ("LUMEL_MEMORY_LIMIT", "abc", &[][..]),
        ("LUMEL_VALIDATION", "yes", &[][..]),
        ("JOB_COMPLETION_INDEX", "abc", &["--tiles", "2"][..]),
        ("RAYON_NUM_THREADS", "many", &[][..]),
    ] {
        let (code, err) = with(k, v, extra);
        assert_eq!(code, Some(2), "{k}={v}: {err}");
        assert!(err.contains(&format!("{k}=\"{v}\"")), "{k}: {err}");
        assert!(!out.exists());
    }
    // JOB_COMPLETION_INDEX=abc is refused even beside a valid SLURM_ARRAY_TASK_ID.
    let o = lumel()
        .args(base)
        .args(["--tiles", "2"])
        .env("JOB_COMPLETION_INDEX", "abc")
        .env("SLURM_ARRAY_TASK_ID", "1")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    if have_device() {
        let (code, err) = with("LUMEL_FAULT", "garbage", &["--backend", "vulkan"]);
        assert_eq!(code, Some(2), "{err}");
        assert!(err.contains("LUMEL_FAULT=\"garbage\""), "{err}");
    }
    // Negative control: a valid limit bakes.
    let (code, err) = with("LUMEL_MEMORY_LIMIT", "2G", &[]);
    assert_eq!(code, Some(0), "{err}");
}

#[test]
fn eight_bit_geotiffs_honour_gdal_nodata() {
    use tiff::encoder::{colortype, TiffEncoder};
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let p = d.join("h.tif");
    let mut enc = TiffEncoder::new(std::fs::File::create(&p).unwrap()).unwrap();
    let mut img = enc.new_image::<colortype::Gray8>(5, 5).unwrap();
    img.encoder()
        .write_tag(tiff::tags::Tag::GdalNodata, "0")
        .unwrap();
    let mut data = vec![100u8; 25];
    data[7] = 0;
    img.write_data(&data).unwrap();
    let sc = write_scene(d, "s", "size = 8\nheightmap = h.tif", &sky([200; 3]));
    let out = d.join("o.exr");
    expect(
        &["bake", s(&sc), "-o", s(&out), "--quiet"],
        2,
        &["1 nodata pixel", "(2, 1)"],
    );
    let fill = write_scene(
        d,
        "f",
        "size = 8\nheightmap = h.tif\nnodata = fill",
        &sky([200; 3]),
    );
    run_ok(&["bake", s(&fill), "-o", s(&out), "--quiet"]);
}

#[test]
fn refusals_name_their_limits() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sc = scene(d, "s", "", "[light]\ntype = 4\nlatitude = 90\nday = 10\n");
    let out = d.join("o.exr");
    expect(
        &["bake", s(&sc), "-o", s(&out), "--quiet"],
        2,
        &["s.ini:8", "between −90 and 90 (both exclusive)"],
    );
    let sc = scene(d, "b", "", &(sky([1; 3]) + "[bake]\nblur = 1000\n"));
    expect(
        &["bake", s(&sc), "-o", s(&out), "--quiet"],
        2,
        &["b.ini:12", "from 0 to 256"],
    );
    let sc = write_scene(d, "tiny", "size = 1e-44\nheightmap = h.png", &sky([1; 3]));
    expect(
        &["bake", s(&sc), "-o", s(&out), "--quiet"],
        2,
        &["tiny.ini:2", "at least 1e-12"],
    );
    let sc = write_scene(
        d,
        "tall",
        "size = 64\nheightmap = h.png\nheight = 1e30",
        &sky([1; 3]),
    );
    expect(
        &["bake", s(&sc), "-o", s(&out), "--quiet"],
        2,
        &["tall.ini:4", "at most 1e6 cells"],
    );
}

#[test]
fn a_panic_inside_a_bake_is_an_internal_error_naming_the_stage() {
    // No input is known to reach a panic any more (the fuzz campaign and the placement
    // check see to that), so the guard is driven by the fault hook's `panic` kind.
    if !have_device() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // A sun, so that a light pass runs (the sky alone is the horizons on the device).
    let lights = format!("{}{}", sun(40.0, 30.0, [255; 3]), sky([200; 3]));
    let sc = scene(d, "s", "lightmapsize = 8", &lights);
    let out = d.join("o.exr");
    let o = lumel()
        .args([
            "bake",
            s(&sc),
            "-o",
            s(&out),
            "--backend",
            "vulkan",
            "--quiet",
        ])
        .env("LUMEL_FAULT", "light pass:panic")
        .output()
        .unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("internal error: baking: panicked at") && err.contains("light pass"),
        "{err}"
    );
    assert!(!out.exists());
    assert_eq!(files(d), ["h.png", "s.ini"]);
}
