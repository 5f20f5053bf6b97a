//! Where outputs go, checked before any work, and written together or not at all.
//!
//! A regular file (or a new one) is written through a temporary file beside it and a
//! rename, so a reader never sees half of it. A character device or a pipe (`/dev/stdout`,
//! `/dev/null`, a FIFO) cannot be renamed over without replacing the node itself (as
//! root, `rename` onto `/dev/null` makes it a regular file), so it is written straight
//! through once the whole output is ready; a full device is then an I/O error ("No space
//! left on device"). Folders, sockets and block devices are refused up front.

use crate::error::{Error, Result};
use crate::scene::paths::lexical;
use std::os::unix::fs::FileTypeExt;
use std::path::{Path, PathBuf};

/// What an output path names.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target {
    /// A regular file, or nothing yet: temporary file, then rename.
    File,
    /// A character device or a pipe: written straight through.
    Stream,
}

/// Checks `path` as an output before the work: it must name a file (not a folder, not a
/// path ending in `/`), its folder must exist, and if it exists it must be a regular
/// file, a character device or a pipe.
pub fn check(path: &Path) -> Result<Target> {
    let shown = path.display();
    let text = path.as_os_str().to_string_lossy();
    if text.is_empty() {
        return Err(Error::Usage("an empty output path; expected a file".into()));
    }
    if text.ends_with('/') || path.file_name().is_none() {
        return Err(Error::Usage(format!(
            "{shown}: names a folder; expected a file path"
        )));
    }
    match std::fs::metadata(path) {
        Ok(m) if m.is_dir() => Err(Error::Usage(format!(
            "{shown}: is a folder; expected a file path"
        ))),
        Ok(m) if m.is_file() => Ok(Target::File),
        Ok(m) if m.file_type().is_char_device() || m.file_type().is_fifo() => Ok(Target::Stream),
        Ok(_) => Err(Error::Usage(format!(
            "{shown}: is not a regular file, a character device or a pipe; expected a file to write"
        ))),
        Err(_) => {
            let dir = folder(path);
            if dir.is_dir() {
                Ok(Target::File)
            } else {
                Err(Error::Usage(format!(
                    "{shown}: folder {} does not exist",
                    dir.display()
                )))
            }
        }
    }
}

/// The folder a file path lies in (`.` for a bare name).
fn folder(path: &Path) -> PathBuf {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Refuses two outputs that name the same file (`-o out.exr --stats out.exr`): the
/// second would replace the first. Paths are compared absolute, with `.` and `..`
/// folded, and by device and inode where both exist.
pub fn distinct(paths: &[(&str, &Path)]) -> Result<()> {
    for (i, (what_a, a)) in paths.iter().enumerate() {
        for (what_b, b) in &paths[i + 1..] {
            if same_file(a, b) {
                return Err(Error::Usage(format!(
                    "{what_a} and {what_b} both name {}; expected different files",
                    a.display()
                )));
            }
        }
    }
    Ok(())
}

/// Refuses any of `outputs` that is one of the command's `inputs` (`bake -o` the scene's
/// own heightmap, `export -o` the scene file, `compare A B --diff A`), by path, through
/// links and hard links ([`distinct`]'s comparison): writing it would destroy what the
/// command reads. Checked before any work.
pub fn not_inputs(outputs: &[(&str, &Path)], inputs: &crate::scene::inputs::Inputs) -> Result<()> {
    let inputs = inputs.list();
    for (what, out) in outputs {
        if let Some((role, p)) = inputs.iter().find(|(_, p)| same_file(out, p)) {
            return Err(Error::Usage(format!(
                "{what} {} is {role} this command reads ({}); expected an output that is not one of its inputs",
                out.display(),
                p.display()
            )));
        }
    }
    Ok(())
}

fn same_file(a: &Path, b: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    if let (Ok(ma), Ok(mb)) = (std::fs::metadata(a), std::fs::metadata(b)) {
        // Two writes to one stream (`-o /dev/stdout --stats /dev/stdout`) are allowed:
        // nothing is replaced.
        if ma.file_type().is_char_device() || ma.file_type().is_fifo() {
            return false;
        }
        return ma.dev() == mb.dev() && ma.ino() == mb.ino();
    }
    lexical(a) == lexical(b)
}

/// Temporary files being written now, for [`remove_pending`] (a signal handler).
static PENDING: std::sync::Mutex<Vec<PathBuf>> = std::sync::Mutex::new(Vec::new());

/// Removes every temporary file being written now: what a process that is being
/// interrupted calls before it exits, so that nothing half-written stays.
pub fn remove_pending() {
    if let Ok(mut p) = PENDING.lock() {
        for tmp in p.drain(..) {
            let _ = std::fs::remove_file(tmp);
        }
    }
}

fn set_pending(tmp: &Path, on: bool) {
    if let Ok(mut p) = PENDING.lock() {
        if on {
            p.push(tmp.to_path_buf());
        } else {
            p.retain(|q| q != tmp);
        }
    }
}

/// One output written to its temporary file, waiting for [`Outputs::commit`].
#[derive(Debug)]
struct Staged {
    tmp: PathBuf,
    path: PathBuf,
    target: Target,
}

/// The outputs of one command: each is produced into a temporary file, and only when
/// all are ready are they moved into place, so a failure in any of them (a stats file
/// that cannot be written) leaves none behind. Dropped uncommitted, it removes its
/// temporary files.
#[derive(Debug, Default)]
pub struct Outputs {
    staged: Vec<Staged>,
}

impl Outputs {
    /// No outputs yet.
    pub fn new() -> Self {
        Outputs::default()
    }

    /// Checks `path` ([`check`]) and lets `produce` write the output to a temporary file
    /// (beside it; in the system's temporary folder for a device or a pipe).
    pub fn stage(&mut self, path: &Path, produce: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
        let target = check(path)?;
        let name = path.file_name().unwrap_or_default().to_string_lossy();
        let dir = match target {
            Target::File => folder(path),
            Target::Stream => std::env::temp_dir(),
        };
        let n = self.staged.len();
        let tmp = dir.join(format!(".{name}.{}.{n}.tmp", std::process::id()));
        set_pending(&tmp, true);
        self.staged.push(Staged {
            tmp: tmp.clone(),
            path: path.to_path_buf(),
            target,
        });
        produce(&tmp)
    }

    /// Moves every staged output into place: a rename for files, a copy for streams.
    pub fn commit(mut self) -> Result<()> {
        for s in std::mem::take(&mut self.staged) {
            let r = match s.target {
                Target::File => std::fs::rename(&s.tmp, &s.path).map_err(|cause| Error::Io {
                    context: format!("renaming {} to {}", s.tmp.display(), s.path.display()),
                    cause,
                }),
                Target::Stream => copy_to_stream(&s.tmp, &s.path),
            };
            let _ = std::fs::remove_file(&s.tmp);
            set_pending(&s.tmp, false);
            r?;
        }
        Ok(())
    }
}

impl Drop for Outputs {
    fn drop(&mut self) {
        for s in self.staged.drain(..) {
            let _ = std::fs::remove_file(&s.tmp);
            set_pending(&s.tmp, false);
        }
    }
}

fn copy_to_stream(tmp: &Path, path: &Path) -> Result<()> {
    use std::io::Write;
    let io = |cause| Error::Io {
        context: format!("writing {}", path.display()),
        cause,
    };
    let bytes = std::fs::read(tmp).map_err(io)?;
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .open(path)
        .map_err(io)?;
    f.write_all(&bytes).and_then(|()| f.flush()).map_err(io)
}

/// Writes `path` whole or not at all: `produce` writes a temporary file, which is moved
/// into place on success and removed on failure (see [`Outputs`]).
pub fn write_atomic(path: &Path, produce: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let mut out = Outputs::new();
    out.stage(path, produce)?;
    out.commit()
}

/// [`write_atomic`] of plain bytes.
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic(path, |tmp| write_file(tmp, bytes))
}

/// `std::fs::write` with the error type of this crate.
pub fn write_file(tmp: &Path, bytes: &[u8]) -> Result<()> {
    std::fs::write(tmp, bytes).map_err(|cause| Error::Io {
        context: format!("writing {}", tmp.display()),
        cause,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn folders_and_missing_folders_are_refused_files_and_streams_told_apart() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        assert!(check(d).is_err());
        assert!(check(&d.join("x/")).is_err());
        assert!(check(&d.join("missing/x.png")).is_err());
        assert_eq!(check(&d.join("x.png")).unwrap(), Target::File);
        assert_eq!(check(Path::new("/dev/null")).unwrap(), Target::Stream);
    }

    #[test]
    fn same_names_are_found_through_dots() {
        let a = Path::new("out/../out.exr");
        let b = Path::new("./out.exr");
        assert!(distinct(&[("-o", a), ("--stats", b)]).is_err());
        assert!(distinct(&[("-o", a), ("--stats", Path::new("out.json"))]).is_ok());
    }

    #[test]
    fn a_failed_output_leaves_none_behind() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a.txt");
        let mut o = Outputs::new();
        o.stage(&a, |t| write_file(t, b"a")).unwrap();
        let b = dir.path().join("b.txt");
        assert!(o.stage(&b, |_| Err(Error::Usage("failed".into()))).is_err());
        drop(o);
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }
}
