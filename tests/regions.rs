//! Regions and parts (`--region`, `--tiles`, `merge`): parts run as separate processes,
//! with the index from the batch engines' variables, merge into the whole bake's bytes.

use crate::common::*;
use std::path::{Path, PathBuf};

fn village() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/village.ini")
}

/// Bakes `n` bands of `scene` as separate processes, the index given as `how` does
/// (flag, Kubernetes or Slurm), and merges them; returns the merged bytes.
fn tiled(dir: &Path, scene: &Path, n: u32, how: &str, flags: &[&str]) -> Vec<u8> {
    let mut parts = Vec::new();
    for i in 0..n {
        let part = dir.join(format!("part-{n}-{i}.exr"));
        clear_atlas(&part);
        let mut cmd = lumel();
        cmd.args([
            "bake",
            scene.to_str().unwrap(),
            "-o",
            part.to_str().unwrap(),
            "-q",
        ])
        .args(["--tiles", &n.to_string()])
        .args(flags);
        match how {
            "flag" => {
                cmd.args(["--tile-index", &i.to_string()]);
            }
            "k8s" => {
                cmd.env("JOB_COMPLETION_INDEX", i.to_string());
            }
            _ => {
                cmd.env("SLURM_ARRAY_TASK_ID", i.to_string());
            }
        }
        let o = cmd.output().unwrap();
        assert!(
            o.status.success(),
            "part {i}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        parts.push(part);
    }
    let out = dir.join(format!("merged-{n}.exr"));
    clear_atlas(&out);
    let mut args = vec!["merge".to_string()];
    args.extend(parts.iter().map(|p| p.to_str().unwrap().to_string()));
    args.extend(["-o".into(), out.to_str().unwrap().into()]);
    let a: Vec<&str> = args.iter().map(String::as_str).collect();
    run_ok(&a);
    with_atlas(&out)
}

/// Removes an earlier case's atlas beside `lightmap` (a scene without objects writes
/// none).
fn clear_atlas(lightmap: &Path) {
    let (atlas, json) = lumel::bake::objects::paths(lightmap);
    let _ = (std::fs::remove_file(atlas), std::fs::remove_file(json));
}

/// The lightmap's bytes followed by its object atlas's and the atlas JSON's, where
/// the bake wrote them (docs/cluster.md: merge writes the atlas part 0 carried).
fn with_atlas(lightmap: &Path) -> Vec<u8> {
    let (atlas, json) = lumel::bake::objects::paths(lightmap);
    let mut bytes = std::fs::read(lightmap).unwrap();
    for p in [atlas, json] {
        if p.exists() {
            bytes.extend(std::fs::read(p).unwrap());
        }
    }
    bytes
}

fn whole(dir: &Path, scene: &Path, flags: &[&str]) -> Vec<u8> {
    let out = dir.join("whole.exr");
    clear_atlas(&out);
    let mut args = vec![
        "bake",
        scene.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "-q",
    ];
    args.extend_from_slice(flags);
    run_ok(&args);
    with_atlas(&out)
}

#[test]
fn merged_parts_are_the_whole_bake_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // Every quality: the village (meshes) at draft, normal and high, the night village
    // (lamps on the adaptive lattice) at high, the summer village (a sun path) at
    // reference (among the cheapest scenes at reference: 9.8 s for the whole at 48² on
    // the 2-core VM, jacksboro-insolation 9.5 s, terraces 27 s; 7.1 s at 32², 9.0 s at
    // 24²: the grids grow with the heightmap cells a lumel spans).
    let night = village().with_file_name("village-night.ini");
    let summer = village().with_file_name("village-summer.ini");
    // Each case splits one way; together they use every index source (flag, Kubernetes,
    // Slurm) and 1, 3 and 7 parts (every way for every case was 60 s more of the suite:
    // the index source and the part count do not depend on the quality).
    let cases = [
        (village(), "draft", 1, "flag"),
        (village(), "draft", 7, "slurm"),
        (village(), "normal", 3, "k8s"),
        (village(), "high", 7, "flag"),
        (night, "high", 3, "slurm"),
        (summer, "reference", 3, "k8s"),
    ];
    for (scene, q, n, how) in &cases {
        // Without bounces (the summer village ships with two): parts with bounces are
        // the next test's.
        let flags = [
            "--backend",
            "cpu",
            "--size",
            "48",
            "--quality",
            q,
            "--blur",
            "1.5",
            "--bounces",
            "0",
        ];
        let w = whole(d, scene, &flags);
        // The shipped villages but the summer one have objects on: their atlases are
        // compared too.
        let atlas = lumel::bake::objects::paths(&d.join("whole.exr")).0.exists();
        let summer = scene.ends_with("village-summer.ini");
        assert_eq!(atlas, !summer, "{}", scene.display());
        assert!(
            tiled(d, scene, *n, how, &flags) == w,
            "cpu {} {q}: {n} parts ({how})",
            scene.display()
        );
    }
    if have_device() {
        let flags = ["--backend", "vulkan", "--size", "48", "--quality", "draft"];
        let w = whole(d, &village(), &flags);
        assert!(
            tiled(d, &village(), 3, "flag", &flags) == w,
            "vulkan: 3 parts, identical"
        );
        // Lamps' cube faces are drawn whole by every part: identical too.
        let night = village().with_file_name("village-night.ini");
        let w = whole(d, &night, &flags);
        assert!(
            tiled(d, &night, 3, "k8s", &flags) == w,
            "vulkan night: 3 parts, identical"
        );
        // With small tiles a part draws only the tiles its lumels fall in: the same
        // bytes when merged, fewer pixels a part.
        let flags = [
            "--backend",
            "vulkan",
            "--size",
            "48",
            "--quality",
            "draft",
            "--tile-max",
            "64",
        ];
        let w = whole(d, &village(), &flags);
        assert!(
            tiled(d, &village(), 4, "flag", &flags) == w,
            "vulkan, 4 parts of small tiles"
        );
        let pixels = |extra: &[&str]| {
            bake_stats(d, &village(), &[&flags[..], extra].concat())["pixels"]
                .as_u64()
                .unwrap()
        };
        let (all, part) = (pixels(&[]), pixels(&["--tiles", "4", "--tile-index", "1"]));
        // Measured: 2 185 118 of 3 268 770 (67 %): low sky views see a band over much of
        // their width, and each kept tile is whole.
        assert!(
            part * 10 < all * 8,
            "a quarter band drew {part} of {all} pixels"
        );
    }
}

/// The `--stats` of a bake of `scene` with `flags`.
fn bake_stats(dir: &Path, scene: &Path, flags: &[&str]) -> serde_json::Value {
    let stats = dir.join("stats.json");
    let out = dir.join("stats.exr");
    let mut a = vec![
        "bake",
        scene.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "-q",
        "--stats",
        stats.to_str().unwrap(),
    ];
    a.extend_from_slice(flags);
    run_ok(&a);
    serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap()
}

/// The bounces' rays (`bounce.rays`) from a bake's `--stats`.
fn rays_of(dir: &Path, scene: &Path, flags: &[&str]) -> u64 {
    bake_stats(dir, scene, flags)["bounce"]["rays"]
        .as_u64()
        .unwrap()
}

#[test]
fn parts_with_bounces_merge_to_the_whole_bake_byte_for_byte() {
    // docs/cluster.md "Bounces in parts": every part lights the whole map up to the
    // last bounce, which the cpu gathers for the part's rows alone.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let canyon = village().with_file_name("canyon.ini");
    // canyon as shipped (two bounces, a material albedo); the village with one bounce,
    // its houses lit (objects on) and reflecting, the atlas compared too.
    let cases = [
        (
            canyon.clone(),
            "cpu",
            &["--size", "32", "--quality", "draft"][..],
            3,
            "k8s",
        ),
        (
            village(),
            "cpu",
            &["--size", "32", "--quality", "draft", "--bounces", "1"][..],
            3,
            "flag",
        ),
        (
            village(),
            "vulkan",
            &["--size", "32", "--quality", "draft", "--bounces", "1"][..],
            3,
            "slurm",
        ),
        // The village under an image sky (village-sky, SPEC §12) with objects and a
        // bounce, both bakers.
        (
            village().with_file_name("village-sky.ini"),
            "cpu",
            &[
                "--size",
                "32",
                "--quality",
                "normal",
                "--bounces",
                "1",
                "--objects",
            ][..],
            3,
            "flag",
        ),
        (
            village().with_file_name("village-sky.ini"),
            "vulkan",
            &[
                "--size",
                "32",
                "--quality",
                "draft",
                "--bounces",
                "1",
                "--objects",
            ][..],
            2,
            "k8s",
        ),
    ];
    for (scene, backend, rest, n, how) in cases {
        if backend == "vulkan" && !have_device() {
            continue;
        }
        let mut flags = vec!["--backend", backend];
        flags.extend_from_slice(rest);
        let w = whole(d, &scene, &flags);
        assert!(
            lumel::bake::objects::paths(&d.join("whole.exr")).0.exists()
                != scene.ends_with("canyon.ini"),
            "{}",
            scene.display()
        );
        assert!(
            tiled(d, &scene, n, how, &flags) == w,
            "{backend} {} with bounces: {n} parts ({how})",
            scene.display()
        );
    }
    // The cpu's last bounce is the part's rows alone: a middle band of three traces
    // fewer bounce rays than the whole bake (the first bounce is whole in both): at
    // most 3/4 of them (measured 51 084 of 76 032: half, and the band's 11 of 32 rows of
    // the other half).
    let flags = ["--backend", "cpu", "--size", "32", "--quality", "draft"];
    let all = rays_of(d, &canyon, &flags);
    let mut part_flags = flags.to_vec();
    part_flags.extend(["--tiles", "3", "--tile-index", "1"]);
    let part = rays_of(d, &canyon, &part_flags);
    assert!(
        4 * part < 3 * all,
        "a band traced {part} bounce rays, the whole {all}"
    );
}

#[test]
fn gaps_overlaps_and_mixed_parts_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let part = |name: &str, region: &str, extra: &[&str]| {
        let p = d.join(format!("{name}.exr"));
        let scene = village();
        let mut a = vec![
            "bake",
            scene.to_str().unwrap(),
            "-o",
            p.to_str().unwrap(),
            "-q",
        ];
        a.extend([
            "--backend",
            "cpu",
            "--size",
            "32",
            "--quality",
            "draft",
            "--region",
            region,
        ]);
        a.extend_from_slice(extra);
        run_ok(&a);
        p
    };
    let top = part("top", "0,0,32,16", &[]);
    let bottom = part("bottom", "0,16,32,16", &[]);
    let short = part("short", "0,16,32,15", &[]);
    let over = part("over", "0,15,32,17", &[]);
    let other_flags = part("flags", "0,16,32,16", &["--sky-samples", "8"]);
    let ok = d.join("ok.exr");
    run_ok(&[
        "merge",
        top.to_str().unwrap(),
        bottom.to_str().unwrap(),
        "-o",
        ok.to_str().unwrap(),
    ]);
    let merge = |a: &Path, b: &Path| {
        let out = d.join("bad.exr");
        let r = run(&[
            "merge",
            a.to_str().unwrap(),
            b.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ]);
        assert!(!out.exists());
        (
            r.status.code(),
            String::from_utf8_lossy(&r.stderr).to_string(),
        )
    };
    let (code, err) = merge(&top, &short);
    assert_eq!(code, Some(2));
    assert!(
        err.contains("lumels 0,31,32,1 (U0,V0,W,H) uncovered"),
        "{err}"
    );
    let (code, err) = merge(&top, &over);
    assert_eq!(code, Some(2));
    assert!(
        err.contains("overlaps") && err.contains("lumels 0,15,32,1"),
        "{err}"
    );
    // The village has objects on: the top part (lumel (0, 0)) carries the atlas, the
    // bottom does not; a second carrier is refused.
    let (atlas, json) = lumel::bake::objects::paths(&top);
    assert!(atlas.exists() && !lumel::bake::objects::paths(&bottom).1.exists());
    let (_, other_json) = lumel::bake::objects::paths(&bottom);
    std::fs::copy(&json, &other_json).unwrap();
    let (code, err) = merge(&top, &bottom);
    assert_eq!(code, Some(2));
    assert!(err.contains("both carry an object atlas"), "{err}");
    std::fs::remove_file(&other_json).unwrap();
    let (code, err) = merge(&top, &other_flags);
    assert_eq!(code, Some(2));
    assert!(err.contains("another scene or other flags"), "{err}");
    // Another scene, and another size.
    let hills = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/hills.ini");
    let hp = d.join("hills.exr");
    run_ok(&[
        "bake",
        hills.to_str().unwrap(),
        "-o",
        hp.to_str().unwrap(),
        "-q",
        "--backend",
        "cpu",
        "--size",
        "32",
        "--quality",
        "draft",
        "--region",
        "0,16,32,16",
    ]);
    assert_eq!(merge(&top, &hp).0, Some(2));
    let big = d.join("big.exr");
    run_ok(&[
        "bake",
        village().to_str().unwrap(),
        "-o",
        big.to_str().unwrap(),
        "-q",
        "--backend",
        "cpu",
        "--size",
        "32x40",
        "--quality",
        "draft",
        "--region",
        "0,16,32,24",
    ]);
    assert_eq!(merge(&top, &big).0, Some(2));
    // Bad regions and indices are usage errors.
    for bad in [
        vec!["--region", "0,0,33,1"],
        vec!["--tiles", "3", "--tile-index", "3"],
        vec!["--tiles", "3"],
        vec!["--region", "1,2,3"],
    ] {
        let out = d.join("x.exr");
        let scene = village();
        let mut a = vec![
            "bake",
            scene.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--size",
            "32",
            "--backend",
            "cpu",
        ];
        a.extend(bad.iter());
        let r = lumel()
            .args(&a)
            .env_remove("JOB_COMPLETION_INDEX")
            .env_remove("SLURM_ARRAY_TASK_ID")
            .output()
            .unwrap();
        assert_eq!(
            r.status.code(),
            Some(2),
            "{bad:?}: {}",
            String::from_utf8_lossy(&r.stderr)
        );
        assert!(!out.exists());
    }
}
