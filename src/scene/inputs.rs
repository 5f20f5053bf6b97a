//! What a command reads: every input file with the role it plays (the scene, its
//! heightmap, a mesh's buffer, a lightmap, a part), so that no output can be one of
//! them ([`crate::lightmap::output::not_inputs`]), and the check that an input is a
//! regular file before it is opened (a FIFO blocks `open` until a writer comes; a device
//! node reads forever).

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// Input files and their roles, in the order they were read. Clones share the list, so
/// a loader deep inside a mesh file records into the scene's.
#[derive(Debug, Clone, Default)]
pub struct Inputs(Arc<Mutex<Vec<(String, PathBuf)>>>);

impl Inputs {
    /// None yet.
    pub fn new() -> Self {
        Inputs::default()
    }

    /// Records `path` as read in `role` ("the heightmap", "buffer 0 of house.gltf").
    pub fn add(&self, role: impl Into<String>, path: &Path) {
        self.lock().push((role.into(), path.to_path_buf()));
    }

    /// Every input with its role.
    pub fn list(&self) -> Vec<(String, PathBuf)> {
        self.lock().clone()
    }

    /// A list of its own holding these inputs and `more`.
    pub fn with(&self, more: &[(&str, &Path)]) -> Inputs {
        let out = Inputs(Arc::new(Mutex::new(self.list())));
        for (role, p) in more {
            out.add(*role, p);
        }
        out
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Vec<(String, PathBuf)>> {
        // Whole entries only are pushed: a poisoned list is still good.
        self.0.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// Ok when `path` is a regular file (links followed); else a message naming it and
/// what it is instead (the caller adds what was expected). Called before an input is
/// opened.
pub fn regular(path: &Path) -> Result<(), String> {
    use std::os::unix::fs::FileTypeExt;
    let m = std::fs::metadata(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let t = m.file_type();
    let what = if t.is_file() {
        return Ok(());
    } else if t.is_dir() {
        "a folder"
    } else if t.is_fifo() {
        "a named pipe (FIFO)"
    } else if t.is_socket() {
        "a socket"
    } else if t.is_char_device() || t.is_block_device() {
        "a device"
    } else {
        "not a regular file"
    };
    Err(format!("{} is not a file but {what}", path.display()))
}

/// The bytes of the input `path`, a `what` ("a scene file"): a regular file
/// ([`regular`]), else bad input naming it; a read that fails is bad input too.
pub fn read_file(path: &Path, what: &str) -> crate::Result<Vec<u8>> {
    let bad = |m: String| crate::Error::input(path, 0, m);
    regular(path).map_err(|m| bad(format!("{m}; expected {what}")))?;
    std::fs::read(path).map_err(|e| bad(format!("cannot read {what}: {e}")))
}

/// [`read_file`] as UTF-8 text.
pub fn read_text(path: &Path, what: &str) -> crate::Result<String> {
    String::from_utf8(read_file(path, what)?)
        .map_err(|e| crate::Error::input(path, 0, format!("{e}; expected {what} in UTF-8")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fifos_folders_and_devices_are_not_regular_files() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("f");
        std::fs::write(&f, b"x").unwrap();
        assert!(regular(&f).is_ok());
        assert!(regular(dir.path()).unwrap_err().contains("a folder"));
        assert!(regular(Path::new("/dev/null"))
            .unwrap_err()
            .contains("a device"));
        let fifo = dir.path().join("p");
        let ok = std::process::Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .is_ok_and(|s| s.success());
        assert!(ok, "mkfifo");
        assert!(regular(&fifo).unwrap_err().contains("FIFO"));
        assert!(regular(&dir.path().join("none"))
            .unwrap_err()
            .contains("cannot read"));
    }

    #[test]
    fn clones_share_the_list_and_with_copies_it() {
        let a = Inputs::new();
        let b = a.clone();
        b.add("the heightmap", Path::new("h.png"));
        assert_eq!(a.list().len(), 1);
        let c = a.with(&[("--lightmap", Path::new("l.png"))]);
        assert_eq!(c.list().len(), 2);
        assert_eq!(a.list().len(), 1);
    }
}
