//! The house (docs/code-map.md): no module imports one above it. The bakers' building
//! blocks (scene, geometry, lightmap, cpu, gpu, preview and the leaves) use nothing of
//! `bake`, `tools` or `cli`; `bake` and `tools` nothing of `cli`. Doc comments may
//! name what sits above; code may not.

use std::path::{Path, PathBuf};

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// `file:line: text` for every code line under `src/<part>` naming one of `above`.
fn upward_uses(part: &str, above: &[&str]) -> Vec<String> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let root = src.join(part);
    let mut files = Vec::new();
    if root.is_dir() {
        rust_files(&root, &mut files);
    } else {
        files.push(root.with_extension("rs"));
    }
    let mut found = Vec::new();
    for f in files {
        let text = std::fs::read_to_string(&f).unwrap();
        for (i, line) in text.lines().enumerate() {
            let code = line.trim_start();
            if code.starts_with("//") {
                continue;
            }
            for a in above {
                if code.contains(&format!("crate::{a}::"))
                    || code.contains(&format!("crate::{a}}}"))
                    || code.contains(&format!("use crate::{{{a}"))
                {
                    found.push(format!("{}:{}: {}", f.display(), i + 1, code));
                }
            }
        }
    }
    found
}

#[test]
fn no_module_imports_one_above_it() {
    let blocks = [
        "scene", "geometry", "lightmap", "cpu", "gpu", "preview", "quality", "progress", "env",
        "error", "colour",
    ];
    let mut found = Vec::new();
    for part in blocks {
        found.extend(upward_uses(part, &["bake", "tools", "cli"]));
    }
    for part in ["bake", "tools"] {
        found.extend(upward_uses(part, &["cli"]));
    }
    assert!(found.is_empty(), "upward imports:\n{}", found.join("\n"));
}

#[test]
fn the_check_sees_an_upward_import() {
    // Negative control: the same scan over `bake` for `gpu` (which bake rightly uses)
    // finds lines, so an empty result above is not a scan that reads nothing.
    assert!(!upward_uses("bake", &["gpu"]).is_empty());
    assert!(!upward_uses("gpu", &["scene"]).is_empty());
}
