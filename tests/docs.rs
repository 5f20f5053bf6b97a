//! The documentation stays true to the program: every flag a subcommand's `--help`
//! lists is in docs/command-line.md and every flag the docs name is in some `--help`;
//! every key the scene parser knows is in docs/scene-format.md and every key its
//! example sets is known; every field `--stats` writes is in docs/command-line.md;
//! every link of the README and docs/ resolves inside the repository.

use crate::common::*;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

const SUBCOMMANDS: [&str; 8] = [
    "bake", "merge", "compare", "generate", "devices", "profile", "preview", "sky",
];

/// Flags other programs take, named in the docs' shell lines (cargo, gdal, kubectl, …).
const NOT_LUMELS: [&str; 20] = [
    "--python", // blender's (docs/objects.sh)
    "--ignored",
    "--lib",
    "--report-time",
    "--bin",
    "--no-fail-fast",
    "--bench",
    "--release",
    "--path",
    "--test",
    "--nocapture",
    "--no-deps",
    "--features",
    "--array",
    "--dependency",
    "--for",
    "--timeout",
    "--gpus",
    "--all-targets",
    "--inputs", // lumel-fuzz's
];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn read(rel: &str) -> String {
    std::fs::read_to_string(root().join(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"))
}

/// Every `--flag` token of `text`.
fn flags(text: &str) -> BTreeSet<String> {
    let b = text.as_bytes();
    let mut out = BTreeSet::new();
    let mut i = 0;
    while i + 2 < b.len() {
        let starts = b[i] == b'-'
            && b[i + 1] == b'-'
            && b[i + 2].is_ascii_lowercase()
            && (i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'-'));
        if starts {
            let mut j = i + 2;
            while j < b.len()
                && (b[j].is_ascii_lowercase() || b[j].is_ascii_digit() || b[j] == b'-')
            {
                j += 1;
            }
            // `--max-*` names a family of flags, not one.
            if b.get(j) != Some(&b'*') {
                out.insert(text[i..j].trim_end_matches('-').to_string());
            }
            i = j;
        } else {
            i += 1;
        }
    }
    out
}

fn help(sub: &str) -> String {
    let o = run_ok(&[sub, "--help"]);
    String::from_utf8_lossy(&o.stdout).into_owned()
}

#[test]
fn every_flag_in_help_is_documented_and_every_documented_flag_exists() {
    let doc = read("docs/command-line.md");
    let mut all_help = flags(&String::from_utf8_lossy(&run_ok(&["--help"]).stdout));
    for sub in SUBCOMMANDS {
        let h = flags(&help(sub));
        for f in h
            .iter()
            .filter(|f| !["--help", "--version"].contains(&f.as_str()))
        {
            assert!(
                doc.contains(f.as_str()),
                "`lumel {sub} --help` lists {f}, docs/command-line.md does not"
            );
        }
        all_help.extend(h);
    }
    all_help.insert("--help".into());
    all_help.insert("--version".into());
    let mut docs = vec![("README.md".to_string(), read("README.md"))];
    for e in std::fs::read_dir(root().join("docs")).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            continue; // docs/skies/: pictures
        }
        let rel = format!("docs/{}", p.file_name().unwrap().to_string_lossy());
        docs.push((rel.clone(), read(&rel)));
    }
    let unknown: Vec<String> = docs
        .iter()
        .flat_map(|(name, text)| flags(text).into_iter().map(move |f| (name, f)))
        .filter(|(_, f)| !all_help.contains(f) && !NOT_LUMELS.contains(&f.as_str()))
        .map(|(name, f)| format!("{name} names {f}"))
        .collect();
    assert!(
        unknown.is_empty(),
        "flags no `lumel … --help` lists: {unknown:?}"
    );
}

#[test]
fn every_scene_key_is_documented_and_the_documented_example_uses_known_keys() {
    use lumel::scene::{BAKE_KEYS, LIGHT_KEYS, MESH_KEYS, TERRAIN_KEYS};
    let doc = read("docs/scene-format.md");
    let sections = [
        ("terrain", TERRAIN_KEYS),
        ("light", LIGHT_KEYS),
        ("mesh", MESH_KEYS),
        ("bake", BAKE_KEYS),
    ];
    // The example scene (the first ```ini block) sets keys in sections.
    let ini = doc
        .split("```ini")
        .nth(1)
        .and_then(|b| b.split("```").next())
        .expect("docs/scene-format.md has an ```ini example");
    let mut section = "";
    let mut shown: BTreeSet<(String, String)> = BTreeSet::new();
    for line in ini.lines() {
        let l = line.trim().trim_start_matches(';').trim();
        if let Some(s) = l.strip_prefix('[').and_then(|s| s.strip_suffix(']')) {
            section = s;
            continue;
        }
        if let Some((k, _)) = l.split_once('=') {
            let k = k.trim();
            if !k.contains(' ') && !k.is_empty() {
                let known = sections.iter().find(|(s, _)| *s == section).map(|s| s.1);
                assert!(
                    known.is_some_and(|keys| keys.contains(&k)),
                    "docs/scene-format.md's example sets [{section}] {k}, which the parser does not know"
                );
                shown.insert((section.to_string(), k.to_string()));
            }
        }
    }
    for (section, keys) in sections {
        for k in keys {
            let documented = shown.contains(&(section.to_string(), k.to_string()))
                || doc.contains(&format!("`{k}`"));
            assert!(
                documented,
                "[{section}] {k} is a key the parser knows and docs/scene-format.md never names"
            );
        }
    }
}

/// The top-level keys of a `--stats` file.
fn stats_keys(scene: &Path, backend: &str, dir: &Path) -> Vec<String> {
    let stats = dir.join(format!("{backend}.json"));
    let out = dir.join(format!("{backend}.exr"));
    bake_ok(
        scene,
        &out,
        backend,
        &["--stats", stats.to_str().unwrap(), "-q"],
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    v.as_object().unwrap().keys().cloned().collect()
}

#[test]
fn every_stats_field_is_documented() {
    let doc = read("docs/command-line.md");
    let dir = tempfile::tempdir().unwrap();
    write_heightmap(&dir.path().join("h.png"), 9, 9, |i, j| {
        (i * j) as f64 / 64.0
    });
    let scene = write_scene(
        dir.path(),
        "s",
        "size = 8\nheightmap = h.png",
        &(sky([80, 90, 100]) + &sun(40.0, 0.0, [250, 240, 200])),
    );
    let mut backends = vec!["cpu"];
    if have_device() {
        backends.push("vulkan");
    }
    for backend in backends {
        let keys = stats_keys(&scene, backend, dir.path());
        assert!(keys.len() > 10, "{keys:?}");
        for k in keys {
            assert!(
                doc.contains(&format!("`{k}`")),
                "--stats ({backend}) writes `{k}`, docs/command-line.md does not name it"
            );
        }
    }
}

#[test]
fn every_link_resolves_inside_the_repository() {
    let root = root().canonicalize().unwrap();
    let mut files = vec![root.join("README.md")];
    for e in std::fs::read_dir(root.join("docs")).unwrap() {
        let p = e.unwrap().path();
        if !p.is_dir() {
            files.push(p);
        }
    }
    let mut checked = 0;
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        let targets = text
            .split("](")
            .skip(1)
            .filter_map(|s| s.split(')').next())
            .chain(
                text.split("src=\"")
                    .skip(1)
                    .filter_map(|s| s.split('"').next()),
            );
        for t in targets {
            if t.starts_with("http") || t.starts_with('#') {
                continue;
            }
            let path = t.split('#').next().unwrap();
            let p = f.parent().unwrap().join(path);
            let p = p
                .canonicalize()
                .unwrap_or_else(|_| panic!("{}: link {t} leads nowhere", f.display()));
            assert!(
                p.starts_with(&root),
                "{}: {t} is outside the repository",
                f.display()
            );
            checked += 1;
        }
        assert!(
            !text.contains("SPEC.md") && !text.contains("../shared"),
            "{}: refers to a contract outside the repository",
            f.display()
        );
    }
    assert!(checked > 30, "only {checked} links found");
}
