#![deny(unsafe_code)]
//! A mutation fuzzer for everything a user feeds lumel: the scene parser, heightmap
//! decoding (PNG, TIFF, BMP, PGM, elevation TIFFs) and the OBJ, glTF and B3D loaders.
//! Stable Rust (cargo-fuzz needs nightly): seeds are the shipped files and a few
//! generated ones; each input is a seed after 1–8 random edits (bit flips, byte
//! changes, inserted and deleted runs, duplicated chunks, numbers in text replaced by
//! extreme ones, lines swapped), run in-process. A panic is a crash, an input that runs
//! over 5 s a hang; both are saved and reported, and the exit status is 1 when any was
//! found.
//!
//!     cargo run --release --bin lumel-fuzz -- [SECONDS | --inputs N] [TARGET...]
//!
//! TARGET: scene, keys, heightmap, obj, gltf, b3d (default: all, the time split evenly).
//! `--inputs N` runs exactly N inputs per target instead of a time budget: the same
//! inputs on every machine, however loaded (the test suite's campaign uses it; a
//! time budget once ran 1 864 inputs instead of the usual 2 500 on a busy CI machine).
//! `keys` mutates small scenes around the keys whose extremes once broke a bake (a sun
//! path's `step`, a lamp's `range`, a mesh's `scale`, the `lightmap` output path) and
//! bakes each that loads on the cpu at 4×4 lumels: a panic, a hang or a non-finite
//! lumel is a crash.

use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// How long a campaign runs: a time split evenly over the targets, or a fixed number
/// of inputs per target.
#[derive(Clone, Copy)]
enum Budget {
    Seconds(f64),
    Inputs(u64),
}

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        // SplitMix64.
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

const EXTREMES: [&str; 19] = [
    "1e19",
    "1e20",
    "1e30",
    "0.000001",
    "/dev/null",
    "/",
    "..",
    "0",
    "-1",
    "1e39",
    "-1e39",
    "NaN",
    "inf",
    "4294967296",
    "18446744073709551616",
    "1e-45",
    "65536",
    "-0",
    "99999999",
];

fn mutate(seed: &[u8], text: bool, rng: &mut Rng) -> Vec<u8> {
    let mut v = seed.to_vec();
    for _ in 0..1 + rng.below(8) {
        let len = v.len().max(1);
        match rng.below(if text { 8 } else { 6 }) {
            0 if !v.is_empty() => {
                let i = rng.below(v.len());
                v[i] ^= 1 << rng.below(8);
            }
            1 if !v.is_empty() => {
                let i = rng.below(v.len());
                v[i] = [0u8, 0xff, 0x7f, 0x80, 1, b'9'][rng.below(6)];
            }
            2 => {
                let i = rng.below(len);
                let n = 1 + rng.below(16);
                let bytes: Vec<u8> = (0..n).map(|_| rng.next() as u8).collect();
                v.splice(i.min(v.len())..i.min(v.len()), bytes);
            }
            3 if !v.is_empty() => {
                let i = rng.below(v.len());
                let n = (1 + rng.below(64)).min(v.len() - i);
                v.drain(i..i + n);
            }
            4 if !v.is_empty() => {
                let i = rng.below(v.len());
                let n = (1 + rng.below(256)).min(v.len() - i);
                let chunk = v[i..i + n].to_vec();
                let at = rng.below(v.len());
                v.splice(at..at, chunk);
            }
            5 if !v.is_empty() => {
                let cut = rng.below(v.len());
                v.truncate(cut);
            }
            6 => {
                // A number in text replaced by an extreme one.
                let s = String::from_utf8_lossy(&v).into_owned();
                let starts: Vec<usize> = s
                    .char_indices()
                    .filter(|(_, c)| c.is_ascii_digit())
                    .map(|(i, _)| i)
                    .collect();
                if let Some(&i) = starts.get(rng.below(starts.len().max(1))) {
                    let end = s[i..]
                        .find(|c: char| !(c.is_ascii_digit() || c == '.' || c == 'e' || c == '-'))
                        .map_or(s.len(), |e| i + e);
                    let mut t = s[..i].to_string();
                    t.push_str(EXTREMES[rng.below(EXTREMES.len())]);
                    t.push_str(&s[end..]);
                    v = t.into_bytes();
                }
            }
            _ => {
                // Two lines swapped, or one repeated.
                let s = String::from_utf8_lossy(&v).into_owned();
                let mut lines: Vec<&str> = s.lines().collect();
                if lines.len() > 1 {
                    let (a, b) = (rng.below(lines.len()), rng.below(lines.len()));
                    if rng.below(2) == 0 {
                        lines.swap(a, b);
                    } else {
                        let l = lines[a];
                        lines.insert(b, l);
                    }
                    v = lines.join("\n").into_bytes();
                }
            }
        }
    }
    v
}

/// What one target reads: seeds, whether they are text, the file extension, and the
/// call on a file holding the input.
/// Every target with its seeds: the shipped scenes (with absolute paths) and their
/// keys, meshes, colours, GeoTIFFs and heightmaps (written under `dir`).
fn targets(dir: &Path) -> Vec<Target> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    // Scenes with absolute paths, so a mutated scene still finds its files.
    let scenes: Vec<Vec<u8>> = seeds_from(&root, "ini")
        .into_iter()
        .map(|b| {
            let t = String::from_utf8_lossy(&b).into_owned();
            t.lines()
                .map(|l| match l.split_once('=') {
                    Some((k, v)) if ["heightmap", "material", "file"].contains(&k.trim()) => {
                        format!("{} = {}", k.trim(), root.join(v.trim()).display())
                    }
                    _ => l.to_string(),
                })
                .collect::<Vec<_>>()
                .join("\n")
                .into_bytes()
        })
        .collect();
    let hm = heightmap_seeds(dir);
    let mut targets = vec![
        Target {
            name: "scene",
            seeds: scenes,
            text: true,
            ext: "ini",
            run: scene_run,
        },
        Target {
            name: "keys",
            seeds: key_seeds(dir, &root),
            text: true,
            ext: "ini",
            run: keys_run,
        },
        Target {
            name: "obj",
            seeds: seeds_from(&root, "obj"),
            text: true,
            ext: "obj",
            run: mesh_run,
        },
        Target {
            name: "gltf",
            seeds: seeds_from(&root, "glb"),
            text: false,
            ext: "glb",
            run: mesh_run,
        },
        Target {
            name: "b3d",
            seeds: seeds_from(&root, "b3d"),
            text: false,
            ext: "b3d",
            run: mesh_run,
        },
    ];
    let colours = colour_seeds();
    for ext in ["gltf", "mtl"] {
        targets.push(Target {
            name: "colours",
            seeds: colours
                .iter()
                .filter(|(_, e)| *e == ext)
                .map(|(b, _)| b.clone())
                .collect(),
            text: true,
            ext,
            run: colours_run,
        });
    }
    targets.push(Target {
        name: "geotiff",
        seeds: geotiff_seeds(dir),
        text: false,
        ext: "tif",
        run: geotiff_run,
    });
    for ext in ["png", "bmp", "pgm", "tif"] {
        let seeds: Vec<Vec<u8>> = hm
            .iter()
            .filter(|(_, e)| *e == ext)
            .map(|(b, _)| b.clone())
            .collect();
        let seeds = if ext == "png" {
            seeds
                .into_iter()
                .chain(seeds_from(&root, "png").into_iter().take(1))
                .collect()
        } else {
            seeds
        };
        targets.push(Target {
            name: "heightmap",
            seeds,
            text: false,
            ext,
            run: heightmap_run,
        });
    }
    targets
}

struct Target {
    name: &'static str,
    seeds: Vec<Vec<u8>>,
    text: bool,
    ext: &'static str,
    run: fn(&Path),
}

fn scene_run(p: &Path) {
    if let Ok(text) = std::fs::read_to_string(p) {
        let _ = lumel::scene::Scene::parse_with(p, &text, true);
    }
}
/// Parses, checks the output path, bakes at 4×4 on the cpu; a non-finite lumel panics.
fn keys_run(p: &Path) {
    let Ok(text) = std::fs::read_to_string(p) else {
        return;
    };
    let Ok(scene) = lumel::scene::Scene::parse_with(p, &text, true) else {
        return;
    };
    if let Some(out) = &scene.terrain.lightmap {
        let _ = lumel::lightmap::output::check(out);
    }
    let mut opts = lumel::bake::BakeOptions::from_scene(&scene);
    opts.size = (4, 4);
    opts.quality = lumel::bake::quality::Quality::Draft;
    opts.sky_samples = Some(opts.sky_samples.unwrap_or(8).min(8));
    if let Ok(out) = lumel::bake::bake_cpu(&scene, &opts, 0.0, &lumel::progress::NoProgress) {
        assert!(out.lightmap.check_finite().is_ok(), "a non-finite lumel");
    }
}

/// Scenes for `keys`: a 9×9 heightmap written beside them, each light type and a mesh.
fn key_seeds(dir: &Path, root: &Path) -> Vec<Vec<u8>> {
    let g = image::GrayImage::from_fn(9, 9, |i, j| image::Luma([(i * 20 + j * 9) as u8]));
    let _ = g.save(dir.join("keys.png"));
    let mesh = root.join("house.obj");
    let terrain =
        "[terrain]\nsize = 64\nheightmap = keys.png\nheight = 16\nlightmap = out/keys.exr\n";
    [
        "[light]\ntype = 4\nlatitude = 50\nday = 172\nfrom = 4\nto = 20\nstep = 240\n".to_string(),
        "[light]\ntype = 3\nx = 32\ny = 20\nz = 32\nrange = 8\nred = 255\n".to_string(),
        format!(
            "[light]\ntype = 1\n[light]\ntype = 2\npitch = 40\n[mesh]\nfile = {}\nx = 30\nz = 30\nscale = 0.5\n",
            mesh.display()
        ),
    ]
    .iter()
    .map(|l| format!("{terrain}{l}").into_bytes())
    .collect()
}

fn heightmap_run(p: &Path) {
    let mut w = Vec::new();
    let _ = lumel::scene::heightmap::Heightmap::load(p, p, 1, Default::default(), &mut w);
}
fn mesh_run(p: &Path) {
    let _ = lumel::geometry::mesh::MeshData::load(p);
}

/// A mesh file's colours: a glTF (a data: buffer, materials) or a material library that
/// an OBJ beside it names. Whatever loads must have an albedo in [0, 1] (file colours
/// are range-checked like the scene's keys); anything else must be refused, not panic.
fn colours_run(p: &Path) {
    let mesh = if p.extension().is_some_and(|e| e == "mtl") {
        let obj = p.with_extension("obj");
        let name = p
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let cube = lumel::geometry::mesh::write::to_obj(&lumel::geometry::mesh::shapes::cuboid(
            glam::Vec3::ONE,
        ));
        if std::fs::write(&obj, format!("mtllib {name}\nusemtl paint\n{cube}")).is_err() {
            return;
        }
        lumel::geometry::mesh::MeshData::load(&obj)
    } else {
        lumel::geometry::mesh::MeshData::load(p)
    };
    if let Ok(m) = mesh {
        if let Some(a) = m.albedo {
            assert!(
                a.iter().all(|c| c.is_finite() && (0.0..=1.0).contains(c)),
                "an albedo out of range: {a:?}"
            );
        }
    }
}

/// Seeds for `colours`: glTF texts with one material each, and material libraries.
fn colour_seeds() -> Vec<(Vec<u8>, &'static str)> {
    let tri = lumel::geometry::mesh::MeshData::new(
        vec![glam::Vec3::ZERO, glam::Vec3::X, glam::Vec3::Z],
        vec![[0, 2, 1]],
    );
    let (json, bin) = lumel::geometry::mesh::write::to_gltf(&tri, "x.bin");
    let uri = format!(
        "data:application/octet-stream;base64,{}",
        base64::encode(&bin)
    );
    let mut out = Vec::new();
    for factor in ["[0.8, 0.5, 0.2, 1]", "[1, 1, 1, 1]", "[0, 0, 0, 0.5]"] {
        if let Ok(mut doc) = serde_json::from_str::<serde_json::Value>(&json) {
            doc["buffers"][0]["uri"] = serde_json::json!(uri);
            doc["materials"] = serde_json::from_str(&format!(
                "[{{\"pbrMetallicRoughness\": {{\"baseColorFactor\": {factor}}}}}]"
            ))
            .unwrap_or_default();
            doc["meshes"][0]["primitives"][0]["material"] = serde_json::json!(0);
            out.push((serde_json::to_vec_pretty(&doc).unwrap_or_default(), "gltf"));
        }
    }
    for kd in ["0.8 0.5 0.2", "1 1 1", "0 0.25 1"] {
        out.push((
            format!("newmtl paint\nKd {kd}\nKa 0 0 0\n").into_bytes(),
            "mtl",
        ));
    }
    out
}

/// A GeoTIFF DEM: whatever loads lies in world orientation (docs/gis.md), so its
/// georeferencing is north-up and unrotated; a rotated one is refused, not baked.
fn geotiff_run(p: &Path) {
    let mut w = Vec::new();
    let Ok(hm) = lumel::scene::heightmap::Heightmap::load(p, p, 1, Default::default(), &mut w)
    else {
        return;
    };
    if let Some(g) = &hm.geo {
        if let Some(m) = g.transformation.as_ref().filter(|m| m.len() == 16) {
            assert!(
                m[1] == 0.0 && m[4] == 0.0,
                "a rotated transform was read: {m:?}"
            );
            assert!(
                m[0] >= 0.0 && m[5] <= 0.0 || m.iter().any(|v| v.is_nan()),
                "not north-up: {m:?}"
            );
        } else if let (Some(sc), Some(tp)) = (&g.pixel_scale, &g.tiepoints) {
            if sc.len() >= 2 && tp.len() == 6 {
                assert!(
                    sc[0] >= 0.0 && sc[1] >= 0.0 || sc.iter().any(|v| v.is_nan()),
                    "not north-up: {sc:?}"
                );
            }
        }
    }
}

/// GeoTIFF DEMs north-up, south-up (scale or matrix), east-left and rotated.
fn geotiff_seeds(dir: &Path) -> Vec<Vec<u8>> {
    use tiff::encoder::{colortype, TiffEncoder};
    use tiff::tags::Tag;
    let mut out = Vec::new();
    let forms: [(&str, [f64; 3], [f64; 16]); 5] = [
        ("scale", [30.0, 30.0, 0.0], [0.0; 16]),
        ("scale", [30.0, -30.0, 0.0], [0.0; 16]),
        ("scale", [-30.0, 30.0, 0.0], [0.0; 16]),
        (
            "matrix",
            [0.0; 3],
            [
                30.0, 0.0, 0.0, 5e5, 0.0, 30.0, 0.0, 4e6, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0,
            ],
        ),
        (
            "matrix",
            [0.0; 3],
            [
                30.0, 4.0, 0.0, 5e5, -3.0, -30.0, 0.0, 4e6, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0,
            ],
        ),
    ];
    for (k, (form, scale, matrix)) in forms.iter().enumerate() {
        let p = dir.join(format!("seed-geo-{k}.tif"));
        let Ok(f) = std::fs::File::create(&p) else {
            continue;
        };
        let Ok(mut enc) = TiffEncoder::new(f) else {
            continue;
        };
        let data: Vec<f32> = (0..30).map(|i| i as f32 * 2.5).collect();
        if let Ok(mut img) = enc.new_image::<colortype::Gray32Float>(6, 5) {
            let e = img.encoder();
            if *form == "scale" {
                let _ = e.write_tag(Tag::ModelPixelScaleTag, &scale[..]);
                let _ = e.write_tag(
                    Tag::ModelTiepointTag,
                    &[0.0f64, 0.0, 0.0, 5e5, 4e6, 0.0][..],
                );
            } else {
                let _ = e.write_tag(Tag::ModelTransformationTag, &matrix[..]);
            }
            let _ = e.write_tag(Tag::GeoKeyDirectoryTag, &[1u16, 1, 0, 1, 1025, 0, 1, 1][..]);
            let _ = img.write_data(&data);
        }
        if let Ok(b) = std::fs::read(&p) {
            out.push(b);
        }
    }
    out
}

fn seeds_from(root: &Path, ext: &str) -> Vec<Vec<u8>> {
    let mut v: Vec<(PathBuf, Vec<u8>)> = std::fs::read_dir(root)
        .map(|d| {
            d.flatten()
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|e| e == ext))
                .filter_map(|p| std::fs::read(&p).ok().map(|b| (p, b)))
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v.into_iter().map(|(_, b)| b).collect()
}

/// Small heightmaps of every kind lumel reads, made here (the shipped ones are 16-bit
/// PNGs only).
fn heightmap_seeds(dir: &Path) -> Vec<(Vec<u8>, &'static str)> {
    use tiff::encoder::{colortype, TiffEncoder};
    let mut out = Vec::new();
    let g = image::GrayImage::from_fn(6, 5, |i, j| image::Luma([(i * 40 + j * 7) as u8]));
    for ext in ["png", "bmp", "pgm", "tif"] {
        let p = dir.join(format!("seed.{ext}"));
        if g.save(&p).is_ok() {
            if let Ok(b) = std::fs::read(&p) {
                out.push((b, ext));
            }
        }
    }
    let p = dir.join("seed-f32.tif");
    if let Ok(f) = std::fs::File::create(&p) {
        if let Ok(mut enc) = TiffEncoder::new(f) {
            let data: Vec<f32> = (0..30).map(|k| k as f32 * 1.5 - 3.0).collect();
            if let Ok(mut img) = enc.new_image::<colortype::Gray32Float>(6, 5) {
                let _ = img.encoder().write_tag(tiff::tags::Tag::GdalNodata, "-3");
                let _ = img.write_data(&data);
            }
        }
        if let Ok(b) = std::fs::read(&p) {
            out.push((b, "tif"));
        }
    }
    out
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (budget, rest) = match args.first().map(String::as_str) {
        Some("--inputs") => {
            let n = args.get(1).and_then(|s| s.parse().ok());
            let Some(n) = n else {
                eprintln!("lumel-fuzz: --inputs needs a whole number of inputs per target");
                std::process::exit(2);
            };
            (Budget::Inputs(n), &args[2.min(args.len())..])
        }
        Some(s) => match s.parse() {
            Ok(secs) => (Budget::Seconds(secs), &args[1..]),
            Err(_) => (Budget::Seconds(60.0), &args[..]),
        },
        None => (Budget::Seconds(60.0), &args[..]),
    };
    let wanted: Vec<&str> = rest.iter().map(String::as_str).collect();
    let dir = std::env::temp_dir().join(format!("lumel-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a temporary folder");
    let mut targets = targets(&dir);
    targets.retain(|t| (wanted.is_empty() || wanted.contains(&t.name)) && !t.seeds.is_empty());
    std::panic::set_hook(Box::new(|_| {}));
    let share = targets.len().max(1) as f64;
    let mut rng = Rng(0x1u64);
    let (mut total, mut bad) = (0u64, 0u64);
    let start = Instant::now();
    for t in &targets {
        let (mut runs, mut crashes, mut hangs) = (0u64, 0u64, 0u64);
        let until = match budget {
            Budget::Seconds(s) => Some(Instant::now() + Duration::from_secs_f64(s / share)),
            Budget::Inputs(_) => None,
        };
        let more = |runs: u64| match (budget, until) {
            (Budget::Inputs(n), _) => runs < n,
            (_, Some(t)) => Instant::now() < t,
            _ => false,
        };
        while more(runs) {
            let seed = &t.seeds[rng.below(t.seeds.len())];
            let input = mutate(seed, t.text, &mut rng);
            let path = dir.join(format!("input-{}.{}", t.name, t.ext));
            std::fs::write(&path, &input).expect("writable temp folder");
            let (tx, rx) = mpsc::channel();
            let (run, p) = (t.run, path.clone());
            std::thread::spawn(move || {
                let r = std::panic::catch_unwind(|| run(&p));
                let _ = tx.send(r.is_ok());
            });
            runs += 1;
            match rx.recv_timeout(Duration::from_secs(5)) {
                Ok(true) => {}
                Ok(false) => {
                    crashes += 1;
                    let keep = dir.join(format!("crash-{}-{runs}.{}", t.name, t.ext));
                    let _ = std::fs::write(&keep, &input);
                    eprintln!("crash: {} ({})", keep.display(), t.name);
                }
                Err(_) => {
                    hangs += 1;
                    let keep = dir.join(format!("hang-{}-{runs}.{}", t.name, t.ext));
                    let _ = std::fs::write(&keep, &input);
                    eprintln!("hang: {} ({})", keep.display(), t.name);
                    break; // the stuck thread cannot be stopped; report what we have
                }
            }
        }
        println!(
            "{:<10} .{:<4} {runs:>8} inputs, {crashes} crashes, {hangs} hangs",
            t.name, t.ext
        );
        total += runs;
        bad += crashes + hangs;
    }
    println!(
        "total: {total} inputs in {:.0} s, {bad} crashes or hangs (inputs kept in {})",
        start.elapsed().as_secs_f64(),
        dir.display()
    );
    if bad == 0 {
        let _ = std::fs::remove_dir_all(&dir);
    }
    std::process::exit(if bad == 0 { 0 } else { 1 });
}
