//! Which files a scene may name. A scene from the internet must not make the baker
//! read (or, through its `lightmap` key, write) the baker's own files: every path a
//! scene or a mesh file names must lie inside the scene's folder — no absolute paths,
//! no `..` or link that leads out — unless the user allows it (`--allow-outside`).

use std::path::{Component, Path, PathBuf};

/// The scene's folder and whether paths may leave it.
#[derive(Debug, Clone)]
pub struct Confinement {
    root: PathBuf,
    allow_outside: bool,
    /// Every input checked through [`Confinement::input`], with its role.
    pub read: super::inputs::Inputs,
}

impl Confinement {
    /// Paths confined to `root` (the scene file's folder), or anywhere with
    /// `allow_outside`.
    pub fn new(root: &Path, allow_outside: bool) -> Self {
        let root = if root.as_os_str().is_empty() {
            Path::new(".")
        } else {
            root
        };
        Confinement {
            root: resolved(root),
            allow_outside,
            read: super::inputs::Inputs::new(),
        }
    }

    /// Nowhere is out of bounds (tools that read files the user named themselves).
    pub fn anywhere() -> Self {
        Confinement {
            root: PathBuf::new(),
            allow_outside: true,
            read: super::inputs::Inputs::new(),
        }
    }

    /// Ok when `path` — as `named` in the file, already joined to its folder — may be
    /// used; else a message saying why not.
    pub fn check(&self, named: &str, path: &Path) -> Result<(), String> {
        if self.allow_outside {
            return Ok(());
        }
        if Path::new(named).is_absolute() {
            return Err(format!(
                "`{named}` is an absolute path; expected a path inside the scene's folder {} (or run with --allow-outside)",
                self.root.display()
            ));
        }
        if !resolved(path).starts_with(&self.root) {
            return Err(format!(
                "`{named}` leads outside the scene's folder {} (to {}); expected a path inside it (or run with --allow-outside)",
                self.root.display(),
                resolved(path).display()
            ));
        }
        Ok(())
    }
}

impl Confinement {
    /// [`Confinement::check`] for a file about to be read in `role`: it must also be a
    /// regular file ([`super::inputs::regular`]), and it is recorded in [`Self::read`].
    pub fn input(&self, role: &str, named: &str, path: &Path) -> Result<(), String> {
        self.check(named, path)?;
        super::inputs::regular(path)?;
        self.read.add(role, path);
        Ok(())
    }
}

/// `p` made absolute with links followed as far as it exists, and `.`/`..` folded in
/// the part that does not exist yet (an output file).
fn resolved(p: &Path) -> PathBuf {
    if let Ok(c) = p.canonicalize() {
        return c;
    }
    let (Some(parent), Some(name)) = (p.parent(), p.file_name()) else {
        return lexical(p);
    };
    let parent = if parent.as_os_str().is_empty() {
        Path::new(".")
    } else {
        parent
    };
    resolved(parent).join(name)
}

/// `p` made absolute with `.` and `..` folded, without touching the file system.
pub(crate) fn lexical(p: &Path) -> PathBuf {
    let abs = std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let mut out = PathBuf::new();
    for c in abs.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                out.pop();
            }
            c => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn absolute_and_escaping_paths_are_refused_inside_ones_kept() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        std::fs::create_dir(d.join("sub")).unwrap();
        std::fs::write(d.join("sub/a.png"), b"x").unwrap();
        let c = Confinement::new(&d.join("sub"), false);
        assert!(c.check("a.png", &d.join("sub/a.png")).is_ok());
        assert!(c.check("new.exr", &d.join("sub/new.exr")).is_ok());
        assert!(c.check("../a.png", &d.join("sub/../a.png")).is_err());
        assert!(c.check("/etc/passwd", Path::new("/etc/passwd")).is_err());
        std::os::unix::fs::symlink("/etc", d.join("sub/etc")).unwrap();
        assert!(c.check("etc/passwd", &d.join("sub/etc/passwd")).is_err());
        let open = Confinement::new(&d.join("sub"), true);
        assert!(open.check("/etc/passwd", Path::new("/etc/passwd")).is_ok());
    }
}
