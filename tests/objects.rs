//! Object lightmaps (docs/objects.md) against analytic answers, in both bakers: boxes
//! on flat ground under a noon sun and under the sky, a box half in a taller one's
//! shadow (the shadow's area on its top worked out from the geometry, not from a
//! baker), a file's own TEXCOORD_1 kept, and bad input refused.

use crate::common::*;
use glam::{Vec2, Vec3};
use lumel::bake::objects::BakedObjects;
use lumel::bake::quality::Quality;
use lumel::bake::{Backend, BakeOptions, BakeOutput};
use lumel::geometry::mesh::{shapes, write, FileUvs, MeshData};
use lumel::progress::NoProgress;
use lumel::scene::Scene;
use std::path::{Path, PathBuf};

/// A flat 16 × 16 ground of 32² lumels (texel 0.5) with `meshes` (`[mesh]` sections
/// naming box.obj, the unit cube on its base) and `lights`, objects on.
fn flat_scene(dir: &Path, name: &str, lights: &str, meshes: &str) -> PathBuf {
    write_heightmap(&dir.join("flat.png"), 17, 17, |_, _| 0.0);
    let cube = shapes::cuboid(Vec3::ONE);
    std::fs::write(dir.join("box.obj"), write::to_obj(&cube)).unwrap();
    write_scene(
        dir,
        name,
        "size = 16\nheightmap = flat.png\nlightmapsize = 32\n",
        &format!("{lights}\n{meshes}\n[bake]\nobjects = yes\n"),
    )
}

fn placed(name: &str, x: f32, z: f32, scale: &str) -> String {
    format!("[mesh]\nname = {name}\nfile = box.obj\nx = {x}\nz = {z}\nscale = {scale}\n")
}

fn bake(scene: &Path, backend: Backend, quality: Quality) -> BakeOutput {
    let scene = Scene::load(scene).unwrap();
    let mut opts = BakeOptions::from_scene(&scene);
    opts.quality = quality;
    opts.backend = backend;
    bake_with_options(&scene, opts)
}

fn backends() -> Vec<Backend> {
    test_backends()
}

/// The mapped texels whose every piece lies on triangles of normal ≈ `n` and of the
/// instance `inst`, with their value (first channel) and their area.
fn texels_facing(o: &BakedObjects, inst: usize, n: Vec3) -> Vec<(usize, f32, f32)> {
    let a = &o.atlas;
    let [u0, v0, w, h] = a.instances[inst].rect;
    let mut out = Vec::new();
    for y in v0..v0 + h {
        for x in u0..u0 + w {
            let t = (y * a.size[0] + x) as usize;
            let pieces = a.texels.of(t);
            if pieces.is_empty() {
                continue;
            }
            let all = pieces
                .iter()
                .all(|p| a.triangles[p.triangle as usize].normal.dot(n) > 0.999);
            if all {
                let area = pieces.iter().map(|p| p.area).sum();
                out.push((t, o.lightmap.data[t][0], area));
            }
        }
    }
    out
}

/// The area-weighted fraction of texel `t` whose surface point passes `lit`, by a
/// 64×64 grid over the texel (geometry only: the atlas's triangles and UVs).
fn texel_fraction(o: &BakedObjects, t: usize, lit: impl Fn(Vec3) -> bool) -> f64 {
    let a = &o.atlas;
    let (x, y) = (
        (t % a.size[0] as usize) as f32,
        (t / a.size[0] as usize) as f32,
    );
    let (mut yes, mut all) = (0.0f64, 0.0f64);
    let n = 64;
    for j in 0..n {
        for i in 0..n {
            let p = Vec2::new(
                x + (i as f32 + 0.5) / n as f32,
                y + (j as f32 + 0.5) / n as f32,
            );
            for pc in a.texels.of(t) {
                let tri = &a.triangles[pc.triangle as usize];
                if tri.contains(p) {
                    all += tri.density as f64;
                    if lit(tri.world_at(p)) {
                        yes += tri.density as f64;
                    }
                    break;
                }
            }
        }
    }
    yes / all
}

#[test]
fn a_box_under_a_noon_sun_lights_its_top_alone() {
    let dir = tempfile::tempdir().unwrap();
    let scene = flat_scene(
        dir.path(),
        "noon",
        &sun(90.0, 0.0, [255; 3]),
        &placed("box", 8.0, 8.0, "1"),
    );
    for backend in backends() {
        let out = bake(&scene, backend, Quality::Normal);
        let o = out.objects.as_ref().unwrap();
        let top = texels_facing(o, 0, Vec3::Y);
        let walls: Vec<_> = [Vec3::X, -Vec3::X, Vec3::Z, -Vec3::Z]
            .iter()
            .flat_map(|n| texels_facing(o, 0, *n))
            .collect();
        assert!(
            top.len() >= 4 && walls.len() >= 16,
            "{} top, {} wall texels",
            top.len(),
            walls.len()
        );
        for (t, v, _) in &top {
            assert!(
                (v - 1.0).abs() < 1e-3,
                "{backend:?}: top texel {t} holds {v}"
            );
        }
        for (t, v, _) in &walls {
            assert!(v.abs() < 1e-6, "{backend:?}: wall texel {t} holds {v}");
        }
        assert_eq!(
            out.stats.objects.as_ref().unwrap().mapped_texels as usize,
            o.mapped.iter().filter(|m| **m).count()
        );
    }
}

/// Also for a box of 0.2 (its faces smaller than a texel, a pixel or two in the
/// sky's raster): the Vulkan baker's texels that get no pixel in a direction take
/// their chart's, else their instance's lit fraction (glsl/accumulate.comp); without
/// that fallback this box's top held 0.973 and its walls 0.40–0.44.
#[test]
fn an_isolated_box_under_the_sky_sees_half_of_it_on_its_walls() {
    for scale in ["1", "0.2"] {
        isolated_box_under_the_sky(scale);
    }
}

fn isolated_box_under_the_sky(scale: &str) {
    let dir = tempfile::tempdir().unwrap();
    let scene = flat_scene(
        dir.path(),
        "sky",
        &sky([255; 3]),
        &placed("box", 8.0, 8.0, scale),
    );
    for backend in backends() {
        let out = bake(&scene, backend, Quality::Normal);
        let o = out.objects.as_ref().unwrap();
        let mean = |v: &[(usize, f32, f32)]| {
            v.iter().map(|e| (e.1 * e.2) as f64).sum::<f64>()
                / v.iter().map(|e| e.2 as f64).sum::<f64>()
        };
        let top = texels_facing(o, 0, Vec3::Y);
        assert!(
            (mean(&top) - 1.0).abs() < 0.004,
            "{backend:?} at {scale}: top {}",
            mean(&top)
        );
        for n in [Vec3::X, -Vec3::X, Vec3::Z, -Vec3::Z] {
            let wall = texels_facing(o, 0, n);
            // docs/lumels.md: an open vertical wall sees half the sky (the ground
            // counts as blocked).
            assert!(
                (mean(&wall) - 0.5).abs() < 0.01,
                "{backend:?} at {scale}: wall {n} {}",
                mean(&wall)
            );
        }
    }
}

#[test]
fn a_box_in_a_taller_ones_shadow_loses_the_shadows_area() {
    // A sun at 45° travelling toward +x (yaw −90); a box 2 high at x ∈ [7.5, 8.5] and
    // the unit box at x ∈ [9, 10], both over z ∈ [7.5, 8.5]: at y = 1 the tall box's
    // shadow reaches x = 8.5 + (2 − 1)/tan 45° = 9.5, half the small box's top.
    let dir = tempfile::tempdir().unwrap();
    let light = sun(45.0, -90.0, [255; 3]);
    let boxes = placed("small", 9.5, 8.0, "1") + &placed("tall", 8.0, 8.0, "1, 2, 1");
    let scene = flat_scene(dir.path(), "shadow", &light, &boxes);
    let alone = flat_scene(dir.path(), "alone", &light, &placed("small", 9.5, 8.0, "1"));
    let c = 45f64.to_radians().sin();
    for backend in backends() {
        for (scene, shadowed) in [(&scene, true), (&alone, false)] {
            let out = bake(scene, backend, Quality::High);
            let o = out.objects.as_ref().unwrap();
            let top = texels_facing(o, 0, Vec3::Y);
            assert!(top.len() >= 2);
            let (mut err, mut area, mut total, mut lit_area) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
            for (t, v, a) in &top {
                let frac = texel_fraction(o, *t, |p| !shadowed || p.x > 9.5);
                err += (*v as f64 - c * frac).abs() * *a as f64;
                total += *v as f64 * *a as f64;
                lit_area += c * frac * *a as f64;
                area += *a as f64;
            }
            assert!(
                err / area < 0.01,
                "{backend:?} shadowed={shadowed}: mean |Δ| {}",
                err / area
            );
            assert!(
                (total - lit_area).abs() / area < 0.005,
                "{backend:?}: {total} vs {lit_area}"
            );
        }
    }
}

/// The corners of a quad 2 wide at x = 0 from height `y0` to `y1`, facing −x with
/// triangles [0, 2, 1] and [0, 3, 2].
fn standing_quad(y0: f32, y1: f32) -> [Vec3; 4] {
    [
        Vec3::new(0.0, y0, -1.0),
        Vec3::new(0.0, y0, 1.0),
        Vec3::new(0.0, y1, 1.0),
        Vec3::new(0.0, y1, -1.0),
    ]
}

/// [`flat_scene`] under a white sky with `NAME.glb` (written by the caller) placed at
/// (8, 8), texels of 0.25.
fn one_glb_under_the_sky(dir: &Path, name: &str) -> PathBuf {
    let scene = flat_scene(
        dir,
        name,
        &sky([255; 3]),
        &format!("[mesh]\nfile = {name}.glb\nx = 8\nz = 8\n"),
    );
    let text = std::fs::read_to_string(&scene).unwrap();
    std::fs::write(&scene, text + "texel = 0.25\n").unwrap();
    scene
}

#[test]
fn a_gltf_keeps_its_own_lightmap_uvs() {
    // A 2 × 2 quad standing at x = 8 facing −x, its TEXCOORD_1 the unit square: at
    // texel 0.25 its rectangle is 8 texels plus padding, and texel centres land where
    // the set puts them: atlas (x, y) ↔ UV ((x − 2 + ½)/8, …).
    let dir = tempfile::tempdir().unwrap();
    let mut quad = MeshData::new(standing_quad(0.0, 2.0).to_vec(), vec![[0, 2, 1], [0, 3, 2]]);
    quad.lightmap_uvs = Some(FileUvs {
        uvs: vec![Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y],
        set: "TEXCOORD_1",
    });
    std::fs::write(dir.path().join("quad.glb"), write::to_glb(&quad)).unwrap();
    assert_eq!(
        MeshData::load(&dir.path().join("quad.glb"))
            .unwrap()
            .lightmap_uvs,
        quad.lightmap_uvs
    );
    let scene = one_glb_under_the_sky(dir.path(), "quad");
    let out = bake(&scene, Backend::Cpu, Quality::Draft);
    let o = out.objects.unwrap();
    assert_eq!(o.atlas.instances[0].uv, "TEXCOORD_1");
    assert_eq!(o.atlas.instances[0].rect[2..], [12, 12]);
    for (x, y) in [(2u32, 2u32), (5, 8), (9, 9)] {
        let t = (y * o.atlas.size[0] + x) as usize;
        let pc = o.atlas.texels.of(t)[0];
        let tri = &o.atlas.triangles[pc.triangle as usize];
        let p = tri.world_at(Vec2::new(x as f32 + 0.5, y as f32 + 0.5));
        // UV (s, t) ↦ corner 0 + s·(corner 1 − corner 0) + t·(corner 3 − corner 0).
        let (s, tt) = ((x as f32 - 2.0 + 0.5) / 8.0, (y as f32 - 2.0 + 0.5) / 8.0);
        let want = Vec3::new(8.0, 2.0 * tt, 8.0 - 1.0 + 2.0 * s);
        assert!(
            (p - want).length() < 1e-4,
            "texel ({x}, {y}): {p} vs {want}"
        );
    }
}

/// A sliver texel wholly under the ground has no exposed part (SPEC §2): in either
/// baker it holds the mean of its chart's exposed neighbours, not 0 and not its own
/// count's fallback. The wall (2 × 2, facing −x, TEXCOORD_1 rows 0 to ⅞) stands on the
/// ground; a strip 0.001 high, 0.3 under it, is mapped to the set's last thousandth,
/// alone in the rect's top row. No pixel falls on the strip, so the Vulkan count's
/// fallback once took its lit wall neighbours' fraction while the cpu gave 0 (on the
/// forest's trees six such texels held 0.06–0.89 against the cpu's 0); both bakers now
/// fill it from the same neighbours. Control: the wall's own texels beside them are lit.
#[test]
fn a_buried_sliver_texel_holds_its_neighbours_light() {
    let dir = tempfile::tempdir().unwrap();
    let (y0, y1) = (-0.301, -0.3);
    let mut wall = MeshData::new(
        [standing_quad(0.0, 2.0), standing_quad(y0, y1)].concat(),
        vec![[0, 2, 1], [0, 3, 2], [4, 6, 5], [4, 7, 6]],
    );
    let v = |u: f32, v: f32| Vec2::new(u, v);
    wall.lightmap_uvs = Some(FileUvs {
        uvs: vec![
            v(0.0, 0.0),
            v(1.0, 0.0),
            v(1.0, 0.875),
            v(0.0, 0.875),
            v(0.0, 0.999),
            v(1.0, 0.999),
            v(1.0, 1.0),
            v(0.0, 1.0),
        ],
        set: "TEXCOORD_1",
    });
    std::fs::write(dir.path().join("wall.glb"), write::to_glb(&wall)).unwrap();
    let scene = one_glb_under_the_sky(dir.path(), "wall");
    let mut fills = Vec::new();
    for backend in backends() {
        let o = bake(&scene, backend, Quality::Draft).objects.unwrap();
        assert_eq!(o.atlas.instances[0].uv, "TEXCOORD_1");
        let (mut buried, mut lit) = (Vec::new(), Vec::new());
        for t in (0..o.mapped.len()).filter(|&t| o.mapped[t]) {
            let heights: Vec<f32> = o
                .atlas
                .texels
                .of(t)
                .iter()
                .map(|pc| {
                    o.atlas.triangles[pc.triangle as usize]
                        .world_at(pc.centroid)
                        .y
                })
                .collect();
            let value = o.lightmap.data[t][0];
            if heights.iter().all(|&y| y < 0.0) {
                buried.push(value);
            } else if heights.iter().all(|&y| y > 1.0) {
                lit.push(value);
            }
        }
        assert!(
            buried.len() >= 8,
            "{backend:?}: {} strip texels",
            buried.len()
        );
        // Filled from the wall's top row, which sees about half the sky.
        assert!(
            buried.iter().all(|&e| e > 0.3),
            "{backend:?}: buried texels hold {buried:?}"
        );
        fills.push(buried);
        // An open wall sees half the sky (§4); its upper texels a little less than that
        // but far from 0.
        assert!(
            lit.len() >= 16 && lit.iter().all(|&e| e > 0.3),
            "{backend:?}: the wall's upper texels hold {lit:?}"
        );
    }
    // The bakers fill the same texels from the same neighbours: within draft's bound.
    if let [a, b] = &fills[..] {
        for (x, y) in a.iter().zip(b) {
            assert!((x - y).abs() < 0.06, "cpu {a:?} against Vulkan {b:?}");
        }
    }
}

#[test]
fn bad_object_settings_are_refused_with_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let scene = flat_scene(
        dir.path(),
        "ok",
        &sky([255; 3]),
        &placed("box", 8.0, 8.0, "1"),
    );
    let text = std::fs::read_to_string(&scene).unwrap();
    let line = text.lines().position(|l| l == "objects = yes").unwrap() + 1;
    for (bad, want) in [
        ("objects = maybe", "expected yes or no"),
        ("objects = yes\ntexel = 0", "expected a texel size > 0"),
        ("objects = yes\ntexel = -1", "expected a texel size > 0"),
        ("objects = yes\ntexel = nan", "expected a texel size > 0"),
        (
            "objects = yes\npadding = 1",
            "expected a whole number from 2 to 32",
        ),
        (
            "objects = yes\npadding = 4.5",
            "expected a whole number from 2 to 32",
        ),
        (
            "objects = yes\ncrease = 181",
            "expected a crease angle in degrees from 0 to 180",
        ),
        (
            "objects = yes\ncrease = -1",
            "expected a crease angle in degrees from 0 to 180",
        ),
        (
            "objects = yes\ntexel = 0.0001",
            "the object atlas would need at least",
        ),
    ] {
        let path = dir.path().join("bad.ini");
        std::fs::write(&path, text.replace("objects = yes", bad)).unwrap();
        let out = dir.path().join("bad.png");
        let err = bake_refused(&path, &out, bad);
        assert!(err.contains(want), "{bad}: {err}");
        let at = if bad.contains("0.0001") {
            // The atlas names the first [mesh]'s line.
            text.lines().position(|l| l == "[mesh]").unwrap() + 1
        } else {
            line + usize::from(bad.contains('\n'))
        };
        assert!(err.contains(&format!("bad.ini:{at}:")), "{bad}: {err}");
        assert!(!out.exists() && !dir.path().join("bad-objects.png").exists());
    }
    // Every mesh opted out: a warning, and an empty atlas.
    let path = dir.path().join("none.ini");
    std::fs::write(&path, text.replace("scale = 1", "scale = 1\nlightmap = no")).unwrap();
    let out = dir.path().join("none.exr");
    let o = run_ok(&[
        "bake",
        path.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
    ]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("every [mesh] has `lightmap = no`"));
}

/// docs/objects.md: objects on in a scene that places no mesh is a warning, and each
/// baker bakes the terrain as with objects off, byte for byte (the Vulkan baker once
/// divided by the empty atlas's zero texels and stopped with an internal error).
#[test]
fn objects_on_without_meshes_warn_and_bake_the_terrain_alone() {
    let dir = tempfile::tempdir().unwrap();
    let scene = flat_scene(dir.path(), "bare", &sun(60.0, 30.0, [200, 180, 160]), "");
    for backend in test_backends() {
        let name = format!("{backend:?}").to_lowercase();
        let validate: &[&str] = match backend {
            Backend::Vulkan => &["--validate"],
            _ => &[],
        };
        let bake = |out: &str, extra: &[&str]| {
            let out = dir.path().join(out);
            let o = bake_ok(&scene, &out, &name, &[validate, extra].concat());
            (
                std::fs::read(&out).unwrap(),
                String::from_utf8_lossy(&o.stderr).to_string(),
            )
        };
        let (on, err) = bake(&format!("{name}-on.exr"), &[]);
        assert!(err.contains("the scene places no [mesh]"), "{name}: {err}");
        let (off, _) = bake(&format!("{name}-off.exr"), &["--no-objects"]);
        assert!(
            on == off,
            "{name}: objects on without meshes changed the terrain"
        );
    }
}

#[test]
fn the_atlas_and_its_json_land_beside_the_lightmap() {
    let dir = tempfile::tempdir().unwrap();
    let scene = flat_scene(
        dir.path(),
        "files",
        &sun(60.0, 30.0, [200, 180, 160]),
        &placed("box", 8.0, 8.0, "1"),
    );
    let out = dir.path().join("files.exr");
    let stats = dir.path().join("stats.json");
    run_ok(&[
        "bake",
        scene.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
        "--stats",
        stats.to_str().unwrap(),
    ]);
    let json: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("files-objects.json")).unwrap(),
    )
    .unwrap();
    let atlas = lumel::lightmap::files::read(&dir.path().join("files-objects.exr")).unwrap();
    assert_eq!(
        json["atlas"],
        serde_json::json!([atlas.width, atlas.height])
    );
    assert_eq!(json["instances"][0]["uv"], "generated");
    let mesh_line = std::fs::read_to_string(&scene)
        .unwrap()
        .lines()
        .position(|l| l == "[mesh]")
        .unwrap()
        + 1;
    assert_eq!(json["instances"][0]["section"], mesh_line);
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    assert!(s["object_texels"].as_u64().unwrap() > 20, "{s}");
    // docs/cluster.md: of a bake's parts, the one holding lumel (0, 0) carries the
    // whole atlas, the same bytes; the others carry none (merged: tests/regions.rs).
    for (region, carries) in [("0,0,4,4", true), ("4,0,28,4", false)] {
        let part = dir.path().join(format!("part-{carries}.exr"));
        run_ok(&[
            "bake",
            scene.to_str().unwrap(),
            "-o",
            part.to_str().unwrap(),
            "--backend",
            "cpu",
            "--region",
            region,
            "-q",
        ]);
        let (atlas_path, json_path) = lumel::bake::objects::paths(&part);
        assert_eq!(
            (atlas_path.exists(), json_path.exists()),
            (carries, carries),
            "{region}"
        );
        if carries {
            assert_eq!(
                lumel::lightmap::files::read(&atlas_path).unwrap().data,
                atlas.data
            );
        }
    }
}

/// Mean and 99th percentile |Δ| over the mapped texels' channels of `a` against `r`.
fn mapped_errors(a: &BakedObjects, r: &BakedObjects) -> (f64, f64) {
    assert_eq!(a.atlas.size, r.atlas.size);
    let mut d: Vec<f64> = (0..a.mapped.len())
        .filter(|&t| a.mapped[t])
        .flat_map(|t| {
            (0..3).map(move |k| (a.lightmap.data[t][k] - r.lightmap.data[t][k]).abs() as f64)
        })
        .collect();
    d.sort_by(|x, y| x.total_cmp(y));
    let mean = d.iter().sum::<f64>() / d.len() as f64;
    (mean, d[(d.len() * 99 / 100).min(d.len() - 1)])
}

/// A yard: gentle ground, a sun at `pitch` and the sky, boxes of three sizes (one
/// turned), a rock (generated UVs of a round mesh) and a tall post.
fn yard(dir: &Path, name: &str, pitch: f64) -> PathBuf {
    write_heightmap(&dir.join("yard.png"), 25, 25, |i, j| {
        0.5 + 0.2 * ((i as f64 * 0.4).sin() + (j as f64 * 0.3).cos())
    });
    std::fs::write(
        dir.join("box.obj"),
        write::to_obj(&shapes::cuboid(Vec3::ONE)),
    )
    .unwrap();
    std::fs::write(dir.join("rock.obj"), write::to_obj(&shapes::rock(4))).unwrap();
    let meshes = [
        "[mesh]\nfile = box.obj\nx = 8\ny = 0.5\nz = 8\nscale = 3, 2, 2\nyaw = 30\n",
        "[mesh]\nfile = box.obj\nx = 11\ny = 0.6\nz = 10\n",
        "[mesh]\nfile = box.obj\nx = 15\ny = 0.5\nz = 14\nscale = 1, 5, 1\n",
        "[mesh]\nfile = rock.obj\nx = 6\ny = 1\nz = 15\nscale = 1.5\n",
    ]
    .concat();
    write_scene(
        dir,
        name,
        "size = 24\nheightmap = yard.png\nheight = 2\nlightmapsize = 48\n",
        &format!(
            // The rock is a faceted blob: see forest.ini's `crease`.
            "{}{}{meshes}[bake]\nobjects = yes\ncrease = 180\n",
            sun(pitch, 30.0, [255, 240, 220]),
            sky([80, 90, 110])
        ),
    )
}

#[test]
fn both_bakers_keep_each_quality_on_object_texels() {
    let dir = tempfile::tempdir().unwrap();
    let scene = yard(dir.path(), "yard", 40.0);
    let reference = bake(&scene, Backend::Cpu, Quality::Reference);
    let r = reference.objects.as_ref().unwrap();
    assert!(
        r.mapped.iter().filter(|m| **m).count() > 250,
        "{}",
        r.mapped.len()
    );
    for backend in backends() {
        for q in [Quality::Draft, Quality::Normal, Quality::High] {
            let out = bake(&scene, backend, q);
            let (mean, p99) = mapped_errors(out.objects.as_ref().unwrap(), r);
            assert_within_texel_bounds("yard", backend, q, mean, p99);
        }
    }
    // Negative control: the sun 3° higher is outside `normal`.
    let moved = yard(dir.path(), "moved", 43.0);
    let out = bake(&moved, Backend::Cpu, Quality::Normal);
    let (mean, p99) = mapped_errors(out.objects.as_ref().unwrap(), r);
    let b = Quality::Normal.bound();
    assert!(
        mean > b.mae || p99 > b.p99,
        "moved sun: mean {mean:.5} p99 {p99:.5}"
    );
}

#[test]
fn gpu_and_readback_count_the_same_object_pixels() {
    if !have_device() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let scene = Scene::load(&yard(dir.path(), "yard", 40.0)).unwrap();
    let mut opts = BakeOptions::from_scene(&scene);
    opts.quality = Quality::Draft;
    let gpu = lumel::bake::vulkan::bake(&scene, &opts, 0.0, &NoProgress).unwrap();
    opts.reduce = lumel::bake::Reduce::Readback;
    let back = lumel::bake::vulkan::bake(&scene, &opts, 0.0, &NoProgress).unwrap();
    let (g, b) = (gpu.objects.unwrap(), back.objects.unwrap());
    assert!(g.lightmap.data.iter().any(|e| e[0] > 0.1));
    assert_eq!(g.lightmap.data, b.lightmap.data);
    assert_eq!(gpu.lightmap.data, back.lightmap.data);
}

/// docs/quality.md: `reference` is converged on object texels too — within its bound
/// (0.0005 / 0.004) of itself with twice the samples per texel side in every grid and
/// twice the sky's sectors and mesh directions, on the mapped texels of every shipped
/// scene with objects (at 64², as above); `draft` is not (the check can fail).
#[test]
fn the_texel_reference_is_within_its_bound_of_itself_doubled() {
    let b = Quality::Reference.bound();
    for name in SHIPPED_WITH_OBJECTS {
        let (scene, mut opts) = shipped(name);
        opts.quality = Quality::Reference;
        // Relative to the E of open flat ground under an image sky, per channel.
        let unit = image_sky_unit(&scene.path);
        let relative = |mut t: BakedObjects| {
            t.lightmap = per_channel(&t.lightmap, unit);
            t
        };
        let reference = relative(cpu_objects(&scene, &opts));
        let doubled = relative(doubled_reference(&scene, &opts));
        let (mean, p99) = mapped_errors(&reference, &doubled);
        eprintln!("{name}: reference vs doubled mean {mean:.6} p99 {p99:.6}");
        // Not vacuous: the doubled bake samples other points and directions.
        assert!(mean > 0.0, "{name}: the doubled bake is the reference");
        assert!(
            mean <= b.mae && p99 <= b.p99,
            "{name}: reference vs doubled mean {mean:.6} p99 {p99:.6} over {b:?}"
        );
        // Negative control: draft is far outside the reference's own bound.
        let coarse = relative(cpu_objects(
            &scene,
            &BakeOptions {
                quality: Quality::Draft,
                ..opts.clone()
            },
        ));
        let (mean, p99) = mapped_errors(&coarse, &doubled);
        eprintln!("{name}: draft vs doubled mean {mean:.6} p99 {p99:.6}");
        assert!(
            mean > b.mae && p99 > b.p99,
            "{name}: draft passes the reference's bound"
        );
    }
}

/// The shipped scenes with `objects = yes` whose whole scene is checked at 64² here.
/// (forest ships with objects on too; its 550 placements at 64² are minutes of Vulkan
/// bakes, so its trees are checked on its first 40 placements:
/// `both_bakers_keep_each_quality_on_the_forests_trees`.)
const SHIPPED_WITH_OBJECTS: [&str; 2] = ["village", "village-night"];

/// A shipped scene at 64² lumels (texels of 64² lumels' size).
fn shipped(name: &str) -> (Scene, BakeOptions) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(format!("{name}.ini"));
    let scene = Scene::load(&path).unwrap();
    assert!(scene.bake.objects, "{name} ships with objects = yes");
    let mut opts = BakeOptions::from_scene(&scene);
    opts.size = (64, 64);
    opts.blur = 0.0;
    (scene, opts)
}

/// The cpu's texels at `reference` with every grid doubled and twice the sky's sectors
/// and mesh directions (the convergence check of docs/quality.md).
fn doubled_reference(scene: &Scene, opts: &BakeOptions) -> BakedObjects {
    let o = BakeOptions {
        quality: Quality::Reference,
        ..opts.clone()
    };
    let (atlas, ms) = lumel::bake::objects::atlas(scene, &o).unwrap().unwrap();
    let terrain = lumel::geometry::terrain::Terrain::from_spec(&scene.terrain);
    let cs = lumel::cpu::CpuScene::with_meshes(terrain, &scene.mesh_triangles());
    let (data, _) = lumel::cpu::objects::bake(
        &cs,
        &scene.lights,
        &atlas,
        o.cpu_sky_on(scene).doubled(),
        lumel::bake::objects::texel_grid(Quality::Reference).doubled(),
        o.seed,
        &NoProgress,
    );
    let shares = lumel::bake::objects::texel_shares(&atlas, &cs.terrain);
    lumel::bake::objects::finish(atlas, data, ms, &shares)
}

/// One baker's texels of `scene` at `quality`, its time on stderr.
fn texels_at(
    name: &str,
    scene: &Scene,
    opts: &BakeOptions,
    backend: Backend,
    quality: Quality,
) -> BakedObjects {
    let o = BakeOptions {
        backend,
        quality,
        ..opts.clone()
    };
    let t = std::time::Instant::now();
    let out = match backend {
        Backend::Cpu => cpu_objects(scene, &o),
        _ => bake_with_options(scene, o).objects.unwrap(),
    };
    eprintln!(
        "  {name} {backend:?} {quality:?}: {:.1} s",
        t.elapsed().as_secs_f64()
    );
    out
}

/// The cpu baker's object texels alone, by the function `bake_cpu` calls.
fn cpu_objects(scene: &Scene, opts: &BakeOptions) -> BakedObjects {
    let (atlas, ms) = lumel::bake::objects::atlas(scene, opts).unwrap().unwrap();
    let terrain = lumel::geometry::terrain::Terrain::from_spec(&scene.terrain);
    let cs = lumel::cpu::CpuScene::with_meshes(terrain, &scene.mesh_triangles());
    let (data, _) = lumel::bake::objects::cpu_texels(&cs, scene, &atlas, opts, &NoProgress);
    let shares = lumel::bake::objects::texel_shares(&atlas, &cs.terrain);
    lumel::bake::objects::finish(atlas, data, ms, &shares)
}

/// A baker's errors on mapped texels within `q`'s bound, printed either way. (Before
/// 2026-12-22's tenth session the Vulkan p99 was held to twice the bound: the lamps'
/// term G taken at the texels' piece centroids put village-night's `high` at 0.0114.)
fn assert_within_texel_bounds(what: &str, backend: Backend, q: Quality, mean: f64, p99: f64) {
    let b = q.bound();
    eprintln!("{what} {backend:?} {q:?}: mean {mean:.5} p99 {p99:.5}");
    assert!(
        mean <= b.mae && p99 <= b.p99,
        "{what} {backend:?} {q:?}: mean {mean:.5} p99 {p99:.5}"
    );
}

/// docs/objects.md: both bakers keep each quality's bound on the mapped texels of every
/// shipped scene with objects on, against the cpu `reference`; and the sun 3° higher is
/// outside `normal`.
#[test]
fn shipped_scenes_with_objects_keep_each_quality_on_their_texels() {
    for name in SHIPPED_WITH_OBJECTS {
        let (scene, opts) = shipped(name);
        // Under an image sky the bounds are relative to the E of open flat ground under
        // its map, per channel (SPEC §12; neither village with objects has one: under
        // one the Vulkan baker's texels miss, docs/skies.md).
        let unit = image_sky_unit(&scene.path);
        let at = |backend, quality| {
            let mut t = texels_at(name, &scene, &opts, backend, quality);
            t.lightmap = per_channel(&t.lightmap, unit);
            t
        };
        let reference = at(Backend::Cpu, Quality::Reference);
        assert!(reference.mapped.iter().filter(|m| **m).count() > 500);
        for backend in backends() {
            for q in [Quality::Draft, Quality::Normal, Quality::High] {
                let (mean, p99) = mapped_errors(&at(backend, q), &reference);
                assert_within_texel_bounds(name, backend, q, mean, p99);
            }
        }
        if name == "village" {
            // Negative control: the sun 3° higher.
            let moved = sun_raised(&scene, 3.0);
            let out = bake_with_options(
                &moved,
                BakeOptions {
                    backend: Backend::Cpu,
                    ..opts.clone()
                },
            );
            let (mean, p99) = mapped_errors(&out.objects.unwrap(), &reference);
            let b = Quality::Normal.bound();
            assert!(
                mean > b.mae || p99 > b.p99,
                "moved sun: mean {mean:.5} p99 {p99:.5}"
            );
        }
    }
}

/// `scene` with every sun `degrees` higher: the negative controls' moved light.
fn sun_raised(scene: &Scene, degrees: f32) -> Scene {
    let mut moved = scene.clone();
    moved.memo = Default::default();
    for l in &mut moved.lights {
        if let lumel::scene::lighting::LightKind::Directional { travel } = &mut l.kind {
            let toward = -*travel;
            let axis = toward.cross(Vec3::Y).normalize();
            *travel = -(glam::Quat::from_axis_angle(axis, degrees.to_radians()) * toward);
        }
    }
    moved
}

/// docs/skies.md: under an image sky (village-sky's map, objects on: the scene ships
/// with them off) both bakers keep each quality's bound on the houses' texels at 64²,
/// relative to the map's E per channel. Before the Vulkan baker's lumels and texels
/// borrowed counts from wholly exposed neighbours only (docs/lumels.md) its texels were
/// outside all three (`draft` p99 0.092). Negative control: the sun 3° higher is
/// outside `normal`.
#[test]
fn village_sky_texels_keep_each_quality_under_its_image_sky() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/village-sky.ini");
    let scene = Scene::load(&path).unwrap();
    let mut opts = BakeOptions::from_scene(&scene);
    opts.size = (64, 64);
    opts.blur = 0.0;
    opts.objects = true;
    let unit = image_sky_unit(&scene.path);
    let relative = |mut t: BakedObjects| {
        t.lightmap = per_channel(&t.lightmap, unit);
        t
    };
    let at = |backend, quality| relative(texels_at("village-sky", &scene, &opts, backend, quality));
    let reference = at(Backend::Cpu, Quality::Reference);
    assert!(reference.mapped.iter().filter(|m| **m).count() > 500);
    for backend in backends() {
        for q in [Quality::Draft, Quality::Normal, Quality::High] {
            let (mean, p99) = mapped_errors(&at(backend, q), &reference);
            assert_within_texel_bounds("village-sky", backend, q, mean, p99);
        }
    }
    let moved = sun_raised(&scene, 3.0);
    let o = BakeOptions {
        backend: Backend::Cpu,
        ..opts.clone()
    };
    let (mean, p99) = mapped_errors(&relative(cpu_objects(&moved, &o)), &reference);
    eprintln!("village-sky, the sun 3° higher: mean {mean:.5} p99 {p99:.5}");
    let b = Quality::Normal.bound();
    assert!(
        mean > b.mae || p99 > b.p99,
        "moved sun: mean {mean:.5} p99 {p99:.5}"
    );
}

/// docs/objects.md: both bakers keep each quality on trees, whose texels hold many
/// triangles far smaller than a texel and shadows and sky of their own branches (the
/// cpu: a texel whose samples disagree is sampled again, its sky too; Vulkan: the sky
/// drawn at twice the pixels along a side and the sun at four times, `MeshDetail::
/// SmallTexels`): the forest's first 40 placements at 64² against the cpu `reference`
/// (the Vulkan `high` is held to its bound by the ignored tests below, not baked here).
#[test]
fn both_bakers_keep_each_quality_on_the_forests_trees() {
    let (scene, opts) = forest_placements(40);
    let at = |backend, quality| texels_at("forest", &scene, &opts, backend, quality);
    let reference = at(Backend::Cpu, Quality::Reference);
    let mapped = reference.mapped.iter().filter(|m| **m).count();
    assert!(mapped > 500, "{mapped} mapped texels");
    for backend in backends() {
        for q in [Quality::Draft, Quality::Normal, Quality::High] {
            if backend == Backend::Vulkan && q == Quality::High {
                // 127 s of lavapipe here, so held to the bound by the ignored
                // `forest_trees_keep_each_quality_against_the_doubled_reference` and
                // `forest_trees_at_256` (docs/objects.md), not by the suite.
                continue;
            }
            let (mean, p99) = mapped_errors(&at(backend, q), &reference);
            assert_within_texel_bounds("forest's trees", backend, q, mean, p99);
        }
    }
}

/// The forest with only its first `n` placements, objects on, at 64² lumels.
fn forest_placements(n: usize) -> (Scene, BakeOptions) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/forest.ini");
    let mut scene = Scene::load(&path).unwrap();
    scene.meshes.truncate(n);
    scene.bake.objects = true;
    let mut opts = BakeOptions::from_scene(&scene);
    opts.objects = true;
    opts.size = (64, 64);
    opts.blur = 0.0;
    (scene, opts)
}

/// docs/objects.md, "Shipped scenes": the forest's trees (its first 40 placements at
/// 64², cpu and Vulkan at each quality) against the cpu `reference` with every grid and
/// sky count doubled — what the villages' texels are held to above, on the hardest
/// texels lumel has; each bake is printed against `reference` too. About five minutes
/// here, so not in the suite:
/// `cargo test --release --test suite objects::forest -- --ignored --nocapture`.
#[test]
#[ignore]
fn forest_trees_keep_each_quality_against_the_doubled_reference() {
    let (scene, opts) = forest_placements(40);
    let at = |backend, quality| texels_at("forest", &scene, &opts, backend, quality);
    let reference = at(Backend::Cpu, Quality::Reference);
    let t = std::time::Instant::now();
    let doubled = doubled_reference(&scene, &opts);
    eprintln!(
        "  forest doubled reference: {:.1} s",
        t.elapsed().as_secs_f64()
    );
    let (mean, p99) = mapped_errors(&reference, &doubled);
    assert_within_texel_bounds(
        "forest's trees (reference vs doubled)",
        Backend::Cpu,
        Quality::Reference,
        mean,
        p99,
    );
    for backend in backends() {
        for q in [Quality::Draft, Quality::Normal, Quality::High] {
            // Vulkan's `high` too, which the suite does not bake.
            let baked = at(backend, q);
            let (mean, p99) = mapped_errors(&baked, &reference);
            eprintln!(
                "forest's trees {backend:?} {q:?} against reference: mean {mean:.5} p99 {p99:.5}"
            );
            assert_within_texel_bounds("forest's trees", backend, q, mean, p99);
            let (mean, p99) = mapped_errors(&baked, &doubled);
            assert_within_texel_bounds("forest's trees (doubled)", backend, q, mean, p99);
        }
    }
}

/// docs/objects.md, "Shipped scenes": the forest's first 40 placements at 256² (texels
/// of 1 unit, as shipped), both bakers at each quality against the cpu `reference`, and
/// `reference` against itself doubled (printed: 0.00029 / 0.0017, within its own bound,
/// on 2026-12-23). 18–25 minutes here (the doubled reference 13 of them), so not in
/// the suite:
/// `cargo test --release --test suite objects::forest_trees_at_256 -- --ignored --nocapture`.
#[test]
#[ignore]
fn forest_trees_at_256() {
    let (scene, mut opts) = forest_placements(40);
    opts.size = (256, 256);
    let at = |backend, quality| texels_at("forest", &scene, &opts, backend, quality);
    let reference = at(Backend::Cpu, Quality::Reference);
    let mapped = reference.mapped.iter().filter(|m| **m).count();
    eprintln!("atlas {:?}, {mapped} mapped texels", reference.atlas.size);
    let (mean, p99) = mapped_errors(&reference, &doubled_reference(&scene, &opts));
    eprintln!("forest reference vs doubled: mean {mean:.5} p99 {p99:.5}");
    for backend in backends() {
        for q in [Quality::Draft, Quality::Normal, Quality::High] {
            let (mean, p99) = mapped_errors(&at(backend, q), &reference);
            eprintln!("forest {backend:?} {q:?}: mean {mean:.5} p99 {p99:.5}");
            assert_within_texel_bounds("forest's trees at 256²", backend, q, mean, p99);
        }
    }
}

/// docs/objects.md, "Bakers": how `reference`'s texel grids were chosen. The forest's
/// first 40 placements at 64², lit by the sun alone and by the sky alone, each baked
/// with the doubled `reference` and with the grids of `LUMEL_TEXEL_GRIDS` (`n,f,m,m_f`
/// separated by `;`, the sky's 64 sectors and 512 mesh directions; by default the
/// ones the doc lists), the mean and p99 against the doubled bake printed with the time.
/// About six minutes: `cargo test --release --test suite objects::texel_reference_grids
/// -- --ignored --nocapture`. `LUMEL_TEXEL_LIGHTS=all` (or `sun`, `sky`, a list) picks
/// the lights, `LUMEL_PLACEMENTS` and `LUMEL_SIZE` the placements and lightmap side.
#[test]
#[ignore]
fn texel_reference_grids_against_the_doubled_bake() {
    use lumel::cpu::objects::TexelGrid;
    use lumel::cpu::sky::Sky;
    use lumel::scene::lighting::LightKind;
    let var = |name: &str, default: &str| std::env::var(name).unwrap_or(default.into());
    let (scene, mut opts) = forest_placements(var("LUMEL_PLACEMENTS", "40").parse().unwrap());
    let side = var("LUMEL_SIZE", "64").parse().unwrap();
    opts.size = (side, side);
    let o = BakeOptions {
        quality: Quality::Reference,
        ..opts
    };
    let (atlas, ms) = lumel::bake::objects::atlas(&scene, &o).unwrap().unwrap();
    let terrain = lumel::geometry::terrain::Terrain::from_spec(&scene.terrain);
    let cs = lumel::cpu::CpuScene::with_meshes(terrain, &scene.mesh_triangles());
    let grids = var(
        "LUMEL_TEXEL_GRIDS",
        "8,40,6,24;12,60,6,24;12,60,8,32;12,60,9,36;12,60,8,24;12,60,10,30",
    );
    for part in var("LUMEL_TEXEL_LIGHTS", "sun,sky").split(',') {
        let lights: Vec<_> = scene
            .lights
            .iter()
            .filter(|l| match part {
                "sky" => l.kind == LightKind::Ambient,
                "sun" => l.kind != LightKind::Ambient,
                _ => true,
            })
            .cloned()
            .collect();
        let run = |sky: Sky, grid: TexelGrid| {
            let t = std::time::Instant::now();
            let (data, _) =
                lumel::cpu::objects::bake(&cs, &lights, &atlas, sky, grid, o.seed, &NoProgress);
            let shares = lumel::bake::objects::texel_shares(&atlas, &cs.terrain);
            let baked = lumel::bake::objects::finish(atlas.clone(), data, ms, &shares);
            (baked, t.elapsed().as_secs_f64())
        };
        let reference = lumel::bake::objects::texel_grid(Quality::Reference);
        let (doubled, _) = run(o.cpu_sky().doubled(), reference.doubled());
        for g in grids.split(';') {
            let n: Vec<u32> = g.split(',').map(|v| v.trim().parse().unwrap()).collect();
            let grid = TexelGrid {
                direct: n[0],
                fine: n[1],
                sky: n[2],
                sky_fine: n[3],
            };
            let (baked, secs) = run(o.cpu_sky(), grid);
            let (mean, p99) = mapped_errors(&baked, &doubled);
            eprintln!("{part} at {g}: mean {mean:.5} p99 {p99:.5} in {secs:.1} s");
        }
    }
}

/// docs/objects.md, "Limits": where a raster finer only where texels are would have to
/// be fine on the forest. For the sun and each of the sky's 32 draft directions, the
/// share of the view's pixels (centres a quarter unit apart: the sky's texel raster at
/// `normal`) that show the terrain or a mesh and fall in a mesh triangle, and the share
/// of 8-unit tiles (32 such pixels a side) that hold one — what a pass drawing the
/// texels finer in those tiles alone would draw finer. A measurement, printed:
/// `cargo test --release --test suite objects::forest_meshes_cover -- --ignored
/// --nocapture` (about 2 s).
#[test]
#[ignore]
fn forest_meshes_cover_their_light_views() {
    use lumel::geometry::terrain_mesh::{terrain_indices, terrain_points};
    use lumel::scene::lighting::{sky_directions, LightKind};
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/forest.ini");
    let scene = Scene::load(&path).unwrap();
    let t = lumel::geometry::terrain::Terrain::from_spec(&scene.terrain);
    let points = terrain_points(&t);
    let terrain: Vec<[Vec3; 3]> = terrain_indices(&t)
        .chunks_exact(3)
        .map(|k| [0, 1, 2].map(|c| points[k[c] as usize]))
        .collect();
    let meshes = scene.mesh_triangles();
    let mut travels: Vec<Vec3> = scene
        .lights
        .iter()
        .filter_map(|l| match l.kind {
            LightKind::Directional { travel } => Some(travel),
            _ => None,
        })
        .collect();
    travels.extend(sky_directions(32).into_iter().map(|w| -w));
    let mut shares = Vec::new();
    for travel in travels {
        let view = MeshCover::draw(travel, &terrain, &meshes);
        let (share, tiles) = (view.pixel_share(), view.tile_share(32));
        let elevation = (-travel.normalize().y).asin().to_degrees();
        eprintln!(
            "elevation {elevation:5.1}°: meshes on {share:.3} of the pixels drawn, in {tiles:.3} of the tiles drawn"
        );
        assert!(share > 0.0 && share <= 1.0 && tiles >= share);
        shares.push((share, tiles));
    }
    shares.sort_by(|a, b| a.0.total_cmp(&b.0));
    let n = shares.len();
    eprintln!(
        "{n} directions: pixels on meshes min {:.3} median {:.3} max {:.3}; tiles holding a mesh: mean {:.3}",
        shares[0].0,
        shares[n / 2].0,
        shares[n - 1].0,
        shares.iter().map(|s| s.1).sum::<f64>() / n as f64
    );
}

/// One light view's pixels, a quarter unit apart: 0 nothing drawn, 1 the terrain, 2 a
/// mesh (whatever lies in front).
struct MeshCover {
    pixels: Vec<u8>,
    size: [usize; 2],
}

impl MeshCover {
    const PITCH: f32 = 0.25;

    fn draw(travel: Vec3, terrain: &[[Vec3; 3]], meshes: &[[Vec3; 3]]) -> MeshCover {
        let basis = lumel::geometry::light_view::LightBasis::new(travel);
        let at = |p: Vec3| {
            let p = p.as_dvec3();
            Vec2::new(p.dot(basis.right) as f32, p.dot(basis.up) as f32)
        };
        let all = || terrain.iter().chain(meshes).flatten().map(|p| at(*p));
        let lo = all().fold(Vec2::INFINITY, Vec2::min);
        let hi = all().fold(Vec2::NEG_INFINITY, Vec2::max);
        let extent = ((hi - lo) / Self::PITCH).ceil() + 1.0;
        let size = [extent.x as usize, extent.y as usize];
        let mut pixels = vec![0u8; size[0] * size[1]];
        for (tris, value) in [(terrain, 1u8), (meshes, 2)] {
            for tri in tris {
                let corners = tri.map(|p| (at(p) - lo) / Self::PITCH);
                let bounds = [size[0] as u32, size[1] as u32];
                lumel::geometry::objects::unwrap::for_each_centre(corners, bounds, |x, y| {
                    pixels[y * size[0] + x] = value;
                });
            }
        }
        MeshCover { pixels, size }
    }

    /// Of the pixels something is drawn at, the share a mesh is drawn at.
    fn pixel_share(&self) -> f64 {
        let drawn = self.pixels.iter().filter(|p| **p > 0).count();
        let meshes = self.pixels.iter().filter(|p| **p == 2).count();
        meshes as f64 / drawn.max(1) as f64
    }

    /// Of the `tile`-pixel tiles something is drawn in, the share holding a mesh.
    fn tile_share(&self, tile: usize) -> f64 {
        let [w, h] = self.size;
        let (mut drawn, mut meshes) = (0, 0);
        for ty in (0..h).step_by(tile) {
            for tx in (0..w).step_by(tile) {
                let most = (ty..(ty + tile).min(h))
                    .flat_map(|y| (tx..(tx + tile).min(w)).map(move |x| y * w + x))
                    .map(|k| self.pixels[k])
                    .max()
                    .unwrap_or(0);
                drawn += (most > 0) as usize;
                meshes += (most == 2) as usize;
            }
        }
        meshes as f64 / drawn.max(1) as f64
    }
}

/// The atlas's texels whose pieces come from faces more than `deg` apart (a texel that
/// averages a roof with its wall), and the pairs of mapped texels of different charts
/// that are `padding` texels or fewer apart (Chebyshev: fewer than `padding` unmapped
/// texels between them).
fn crease_and_gap_faults(
    atlas: &lumel::geometry::objects::ObjectAtlas,
    deg: f32,
) -> (usize, usize) {
    let cos = deg.to_radians().cos();
    let n = atlas.texel_count();
    let spanning = (0..n)
        .filter(|&t| {
            let normals: Vec<Vec3> = atlas
                .texels
                .of(t)
                .iter()
                .map(|p| atlas.triangles[p.triangle as usize].normal)
                .collect();
            normals
                .iter()
                .any(|a| normals.iter().any(|b| a.dot(*b) < cos - 1e-4))
        })
        .count();
    let [w, h] = atlas.size.map(|s| s as usize);
    let mapped: Vec<bool> = (0..n).map(|t| atlas.texels.is_mapped(t)).collect();
    let chart = lumel::geometry::objects::texels::charts(&mapped, w, h);
    let p = atlas.padding as i64;
    let mut close = 0;
    for y in 0..h as i64 {
        for x in 0..w as i64 {
            let c = chart[y as usize * w + x as usize];
            if c == u32::MAX {
                continue;
            }
            for dy in -p..=p {
                for dx in -p..=p {
                    let (u, v) = (x + dx, y + dy);
                    if u < 0 || v < 0 || u >= w as i64 || v >= h as i64 {
                        continue;
                    }
                    let d = chart[v as usize * w + u as usize];
                    close += usize::from(d != u32::MAX && d != c);
                }
            }
        }
    }
    (spanning, close)
}

#[test]
fn generated_charts_stop_at_creases_and_keep_their_padding() {
    // The village's houses (house.obj: walls and a gable roof, every edge between them
    // at least 60° sharp): no texel averages faces more than `crease` apart, and charts
    // keep `padding` texels between them, at the default 4 and at 8 texels.
    let (scene, opts) = shipped("village");
    let atlas = |s: &Scene| lumel::bake::objects::atlas(s, &opts).unwrap().unwrap().0;
    let a = atlas(&scene);
    assert_eq!((a.padding, scene.bake.crease_deg), (4, 30.0));
    let (spanning, close) = crease_and_gap_faults(&a, 30.0);
    assert_eq!((spanning, close), (0, 0), "atlas {:?}", a.size);
    let mut wide = scene.clone();
    wide.bake.padding = 8;
    let b = atlas(&wide);
    assert_eq!(
        crease_and_gap_faults(&b, 30.0),
        (0, 0),
        "atlas {:?}",
        b.size
    );
    assert!(b.texel_count() > a.texel_count());
    // The controls: with the crease at 180° (never split) xatlas joins a roof and a
    // wall in one chart and texels span the eave; the gap check at the wide atlas's
    // padding fails on the default atlas.
    let mut joined = scene.clone();
    joined.bake.crease_deg = 180.0;
    let (spanning, _) = crease_and_gap_faults(&atlas(&joined), 30.0);
    assert!(
        spanning > 20,
        "{spanning} texels span a crease with crease = 180"
    );
    let mut narrow = a.clone();
    narrow.padding = 8;
    assert!(crease_and_gap_faults(&narrow, 30.0).1 > 0);
    eprintln!(
        "village atlas at 64²: {:?} (padding 4), {:?} (padding 8), texels spanning a crease without the split: {spanning}",
        a.size, b.size
    );
}

#[test]
fn own_uvs_across_a_crease_are_kept_with_a_warning_naming_the_mesh() {
    // A wall and a floor meeting at 90° along a shared edge. The file's TEXCOORD_1
    // runs on across the edge (the wall in v 0–½, the floor in ½–1, the edge's two
    // vertices shared): kept, with a warning naming the mesh. Control: the same set
    // split at the edge (the floor's own copies of the edge's vertices, v from 0.55)
    // gives none.
    let dir = tempfile::tempdir().unwrap();
    let lift = |p: Vec3| p + Vec3::Y * 0.5;
    let mut at: Vec<Vec3> = standing_quad(0.0, 2.0).to_vec();
    at.extend([Vec3::new(-2.0, 0.0, 1.0), Vec3::new(-2.0, 0.0, -1.0)]);
    let uvs = |edge_v: f32| {
        vec![
            Vec2::new(0.0, 0.5),
            Vec2::new(1.0, 0.5),
            Vec2::new(1.0, 0.0),
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(0.0, 1.0),
            Vec2::new(0.0, edge_v),
            Vec2::new(1.0, edge_v),
        ]
    };
    let mut positions: Vec<Vec3> = at.iter().copied().map(lift).collect();
    positions.extend([lift(at[0]), lift(at[1])]);
    let warnings = |floor: [[u32; 3]; 2], edge_v: f32| {
        let mut m = MeshData::new(
            positions.clone(),
            vec![[0, 2, 1], [0, 3, 2], floor[0], floor[1]],
        );
        m.lightmap_uvs = Some(FileUvs {
            uvs: uvs(edge_v),
            set: "TEXCOORD_1",
        });
        std::fs::write(dir.path().join("fold.glb"), write::to_glb(&m)).unwrap();
        let scene = one_glb_under_the_sky(dir.path(), "fold");
        let o = bake(&scene, Backend::Cpu, Quality::Draft).objects.unwrap();
        assert_eq!(o.atlas.instances[0].uv, "TEXCOORD_1");
        o.atlas.warnings
    };
    let joined = warnings([[0, 4, 1], [0, 5, 4]], 0.5);
    assert_eq!(joined.len(), 1, "{joined:?}");
    let w = &joined[0];
    assert!(
        w.contains("fold.glb") && w.contains("runs on across 1 crease edge") && w.contains("30°"),
        "{w}"
    );
    let split = warnings([[6, 4, 7], [6, 5, 4]], 0.55);
    assert!(split.is_empty(), "{split:?}");
}
