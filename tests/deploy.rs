//! The batch-engine recipes in deploy/ run as written: the command lines are read out
//! of the Kubernetes manifests and the Slurm scripts, run as separate processes with the
//! engine's index variable set, and their merge gives the whole bake's bytes.

use crate::common::*;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;

fn deploy(p: &str) -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("deploy").join(p)).unwrap()
}

/// The village at 48² and `draft` (objects on, as shipped), with copies of its files beside it (a scene may
/// only name files in its own folder).
fn small_scene(dir: &Path) -> PathBuf {
    let scenes = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let text = std::fs::read_to_string(scenes.join("village.ini")).unwrap();
    let t: Vec<String> = text
        .lines()
        .map(|l| match l.split_once('=') {
            Some((k, v)) if ["heightmap", "material", "file"].contains(&k.trim()) => {
                let name = v.trim();
                if !dir.join(name).exists() {
                    std::fs::copy(scenes.join(name), dir.join(name)).unwrap();
                }
                l.to_string()
            }
            Some((k, _)) if k.trim() == "lightmapsize" => "lightmapsize = 48".into(),
            _ => l.to_string(),
        })
        .collect();
    let p = dir.join("scene.ini");
    // The village's own [bake] (objects on) takes the quality and blur.
    let text = t
        .join("\n")
        .replace("[bake]", "[bake]\nquality = draft\nblur = 1");
    assert!(text.contains("objects = yes"), "the village has objects on");
    std::fs::write(&p, text + "\n").unwrap();
    p
}

/// `c` finding the built `lumel` first on its PATH, with the suite's cache folder.
fn with_lumel(c: &mut Command) -> &mut Command {
    c.env("PATH", path_with_lumel())
        .env("LUMEL_CACHE_DIR", cache_dir())
}

/// PATH with the built `lumel` first, as the container's /usr/local/bin.
fn path_with_lumel() -> String {
    let bin = Path::new(env!("CARGO_BIN_EXE_lumel"))
        .parent()
        .unwrap()
        .to_path_buf();
    format!(
        "{}:{}",
        bin.display(),
        std::env::var("PATH").unwrap_or_default()
    )
}

/// A manifest's `- name: X` / `value: V` pairs and its `args:` line.
fn manifest(text: &str) -> (HashMap<String, String>, String, Option<u32>) {
    let lines: Vec<&str> = text.lines().map(str::trim).collect();
    let mut env = HashMap::new();
    for w in lines.windows(2) {
        if let (Some(n), Some(v)) = (w[0].strip_prefix("- name: "), w[1].strip_prefix("value: ")) {
            env.insert(n.to_string(), v.trim_matches('"').to_string());
        }
    }
    let args = lines
        .iter()
        .position(|l| *l == "args:")
        .map(|i| lines[i + 1].trim_start_matches("- ").to_string())
        .expect("an args: line");
    let completions = lines
        .iter()
        .find_map(|l| l.strip_prefix("completions: "))
        .and_then(|v| v.split_whitespace().next()?.parse().ok());
    (env, args, completions)
}

/// Kubernetes' $(VAR) expansion.
fn expand(line: &str, env: &HashMap<String, String>) -> String {
    let mut s = line.to_string();
    for (k, v) in env {
        s = s.replace(&format!("$({k})"), v);
    }
    s
}

fn whole(dir: &Path, scene: &Path) -> Vec<u8> {
    let out = dir.join("whole.exr");
    run_ok(&[
        "bake",
        scene.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "-q",
    ]);
    std::fs::read(out).unwrap()
}

/// The object atlas beside `lightmap` (merge writes the one the parts' glob carried).
fn atlas_of(lightmap: &Path) -> Vec<u8> {
    std::fs::read(lumel::bake::objects::paths(lightmap).0).unwrap()
}

#[test]
fn the_kubernetes_indexed_job_and_its_merge_run_as_written() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let scene = small_scene(d);
    let (mut env, bake, completions) = manifest(&deploy("kubernetes/bake.yaml"));
    let tiles: u32 = env["TILES"].parse().unwrap();
    assert_eq!(completions, Some(tiles), "completions = TILES");
    assert!(deploy("kubernetes/bake.yaml").contains("completionMode: Indexed"));
    env.insert("SCENE".into(), scene.display().to_string());
    env.insert("PARTS".into(), d.join("parts").display().to_string());
    for i in 0..tiles {
        let mut e = env.clone();
        e.insert("JOB_COMPLETION_INDEX".into(), i.to_string());
        let line = expand(&bake, &e);
        let o = with_lumel(Command::new("sh").args(["-c", &line]))
            .env("JOB_COMPLETION_INDEX", i.to_string())
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{line}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    let (mut menv, merge, _) = manifest(&deploy("kubernetes/merge.yaml"));
    menv.insert("PARTS".into(), env["PARTS"].clone());
    menv.insert("OUT".into(), d.join("merged.exr").display().to_string());
    let line = expand(&merge, &menv);
    let o = with_lumel(Command::new("sh").args(["-c", &line]))
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{line}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(std::fs::read(d.join("merged.exr")).unwrap() == whole(d, &scene));
    assert!(atlas_of(&d.join("merged.exr")) == atlas_of(&d.join("whole.exr")));
    // Schema check where kubernetes-validate is installed (pip install kubernetes-validate).
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("deploy/kubernetes");
    match Command::new("kubernetes-validate")
        .args(["bake.yaml", "merge.yaml", "volume.yaml"])
        .current_dir(&root)
        .output()
    {
        Ok(o) => assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stdout)),
        Err(_) => eprintln!("skipping the schema check: kubernetes-validate is not installed"),
    }
}

#[test]
fn the_slurm_array_and_its_dependent_merge_run_as_written() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let scene = small_scene(d);
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("deploy/slurm");
    let submit = deploy("slurm/submit.sh");
    assert!(submit.contains("--array=0-$((TILES - 1))") && submit.contains("--dependency=afterok"));
    let tiles = 3;
    for i in 0..tiles {
        let o = with_lumel(Command::new("bash").arg(root.join("bake.sbatch")))
            .env("SCENE", &scene)
            .env("PARTS", d.join("parts"))
            .env("TILES", tiles.to_string())
            .env("SLURM_ARRAY_TASK_ID", i.to_string())
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "task {i}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    let out = d.join("merged.exr");
    let o = with_lumel(Command::new("bash").arg(root.join("merge.sbatch")))
        .env("PARTS", d.join("parts"))
        .env("OUT", &out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(std::fs::read(&out).unwrap() == whole(d, &scene));
    assert!(atlas_of(&out) == atlas_of(&d.join("whole.exr")));
}
