//! Atomic output folders. Before any work, [`stage`] checks `--out` and creates a temporary folder
//! `.NAME.partial-PID-XXXX` next to it (so that an unwritable place is found at once); the command
//! writes into it, and [`Staged::write`] renames it into place. On error, and on Ctrl-C (the
//! caller's handler calls [`abandon_staged`]), the temporary folder is removed and the target is left as it was (absent, or the previous result).
//!
//! Concurrent runs into one `--out` take turns for the rename (a lock on `.NAME.lock`, removed
//! after), so each succeeds and the last one's result stays. A run that died (killed, power cut)
//! leaves its temporary folder: its lock file `.owner` inside is no longer locked, and the next
//! run into the same `--out` removes it.

use crate::error::{Error, InputError};
use crate::reporter::Reporter;
use std::fs::{File, OpenOptions, TryLockError};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The lock file inside a temporary folder, held by the run that writes it.
const OWNER: &str = ".owner";

/// Temporary folders of this process, removed on Ctrl-C. Held during the final renames, so that
/// an interrupt waits until the target is whole.
static STAGED: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn staged_list() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    STAGED.lock().unwrap_or_else(|e| e.into_inner())
}

/// Removes this process's temporary output folders, then runs `then` (which may exit the process)
/// while still holding their list, so that no folder is renamed into place after: what a Ctrl-C
/// handler calls. A folder being renamed when the interrupt comes is whole before this runs.
pub fn abandon_staged(then: impl FnOnce()) {
    let list = staged_list();
    for p in list.iter() {
        let _ = std::fs::remove_dir_all(p);
    }
    then();
}

fn name_of(out: &Path) -> String {
    out.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// An exclusive lock on `.NAME.lock` beside the target; the file is removed on release.
struct NameLock {
    path: PathBuf,
    _file: File,
}

#[cfg(unix)]
fn same_file(file: &File, path: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (file.metadata(), std::fs::metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

#[cfg(not(unix))]
fn same_file(_: &File, _: &Path) -> bool {
    true
}

impl NameLock {
    fn acquire(parent: &Path, out: &Path, ui: &dyn Reporter) -> std::io::Result<Self> {
        let path = parent.join(format!(".{}.lock", name_of(out)));
        loop {
            let file = OpenOptions::new()
                .create(true)
                .truncate(false)
                .write(true)
                .open(&path)?;
            match file.try_lock() {
                Ok(()) => {}
                Err(TryLockError::WouldBlock) => {
                    ui.note(&format!(
                        "another run is writing {}; waiting for it",
                        out.display()
                    ));
                    file.lock()?;
                }
                Err(TryLockError::Error(e)) => return Err(e),
            }
            // The holder before us removes the file on release: a lock on a removed file locks
            // nothing, so open it again.
            if same_file(&file, &path) {
                return Ok(Self { path, _file: file });
            }
        }
    }
}

impl Drop for NameLock {
    fn drop(&mut self) {
        // Removed while still held (the file is closed after), see `acquire`.
        #[cfg(unix)]
        let _ = std::fs::remove_file(&self.path);
    }
}

fn parent_of(out: &Path) -> PathBuf {
    match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Removes what dead runs into `out` left in `parent`: temporary folders whose `.owner` is no
/// longer locked, and a previous result renamed aside (`.NAME.old-PID`, put back when `out` is
/// missing). The caller holds the name lock, which every rename into `out` and every creation of
/// a temporary folder holds.
fn remove_leftovers(parent: &Path, out: &Path, ui: &dyn Reporter) -> std::io::Result<()> {
    let name = name_of(out);
    let (partial, old) = (format!(".{name}.partial-"), format!(".{name}.old-"));
    for entry in std::fs::read_dir(parent)?.flatten() {
        let file_name = entry.file_name().to_string_lossy().into_owned();
        let path = entry.path();
        if file_name.starts_with(&partial) {
            // No `.owner`: a folder being created this instant, or not ours; left alone.
            let Ok(owner) = OpenOptions::new().write(true).open(path.join(OWNER)) else {
                continue;
            };
            if owner.try_lock().is_ok() {
                drop(owner);
                std::fs::remove_dir_all(&path)?;
                ui.note(&format!(
                    "removed {}, left by a run that did not finish",
                    path.display()
                ));
            }
        } else if file_name.starts_with(&old) {
            if std::fs::symlink_metadata(out).is_err() {
                std::fs::rename(&path, out)?;
                ui.note(&format!(
                    "put back {}, moved aside by a run that did not finish",
                    out.display()
                ));
            } else {
                std::fs::remove_dir_all(&path)?;
            }
        }
    }
    Ok(())
}

/// A temporary output folder next to its target, removed unless [`Staged::write`] renames it
/// into place.
pub struct Staged<'a> {
    ui: &'a dyn Reporter,
    out: PathBuf,
    ours: Vec<String>,
    dir: PathBuf,
    owner: Option<File>,
    created: Vec<PathBuf>,
}

/// Before any work: checks that `out` can receive the output ([`check_target`]), removes what
/// dead runs left, and creates the temporary folder (and `out`'s missing parents). An unwritable
/// place is bad usage (exit code 2), named by `out`.
pub fn stage<'a>(out: &Path, ours: &[&str], ui: &'a dyn Reporter) -> Result<Staged<'a>, Error> {
    check_target(out, ours)?;
    let shown = out.display().to_string();
    let refuse = |what: &str, e: std::io::Error| -> Error {
        InputError::file(
            &shown,
            format!("cannot {what}: {e}; choose another --out (a writable folder)"),
        )
        .into()
    };
    let parent = parent_of(out);
    let mut created = Vec::new();
    let mut missing = parent.as_path();
    while std::fs::symlink_metadata(missing).is_err() {
        created.push(missing.to_path_buf());
        match missing.parent() {
            Some(p) if !p.as_os_str().is_empty() => missing = p,
            _ => break,
        }
    }
    let mut staged = Staged {
        ui,
        out: out.to_path_buf(),
        ours: ours.iter().map(|s| s.to_string()).collect(),
        dir: PathBuf::new(),
        owner: None,
        created,
    };
    std::fs::create_dir_all(&parent)
        .map_err(|e| refuse(&format!("create the folder {}", parent.display()), e))?;
    let write_here = format!("write into the folder {}", parent.display());
    // Under the name lock: another run's clean-up must not find our folder before its `.owner`
    // is locked.
    let _lock = NameLock::acquire(&parent, out, ui).map_err(|e| refuse(&write_here, e))?;
    remove_leftovers(&parent, out, ui).map_err(|e| refuse(&write_here, e))?;
    let tmp = tempfile::Builder::new()
        .prefix(&format!(
            ".{}.partial-{}-",
            name_of(out),
            std::process::id()
        ))
        .tempdir_in(&parent)
        .map_err(|e| refuse(&write_here, e))?;
    staged.dir = tmp.keep();
    staged_list().push(staged.dir.clone());
    let owner = File::create(staged.dir.join(OWNER)).map_err(|e| refuse(&write_here, e))?;
    owner.lock().map_err(|e| refuse(&write_here, e))?;
    staged.owner = Some(owner);
    Ok(staged)
}

impl std::fmt::Debug for Staged<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Staged")
            .field("out", &self.out)
            .field("dir", &self.dir)
            .finish_non_exhaustive()
    }
}

impl Staged<'_> {
    /// The temporary folder to write into.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Runs `write(dir)`, then renames the folder to the target (replacing a previous result
    /// that [`check_target`] accepts), in turn with other runs into the same target.
    pub fn write(mut self, write: impl FnOnce(&Path) -> Result<(), Error>) -> Result<(), Error> {
        write(&self.dir)?;
        let ours: Vec<&str> = self.ours.iter().map(String::as_str).collect();
        let out = self.out.clone();
        let parent = parent_of(&out);
        let _lock = NameLock::acquire(&parent, &out, self.ui).map_err(|e| Error::write(&out, e))?;
        check_target(&out, &ours)?;
        let _ = std::fs::remove_file(self.dir.join(OWNER));
        self.owner = None;
        let mut list = staged_list();
        let result = if std::fs::symlink_metadata(&out).is_ok() {
            let old = parent.join(format!(".{}.old-{}", name_of(&out), std::process::id()));
            std::fs::rename(&out, &old).and_then(|()| {
                std::fs::rename(&self.dir, &out)
                    .inspect_err(|_| {
                        let _ = std::fs::rename(&old, &out);
                    })
                    .map(|()| {
                        let _ = std::fs::remove_dir_all(&old);
                    })
            })
        } else {
            std::fs::rename(&self.dir, &out)
        };
        list.retain(|p| *p != self.dir);
        drop(list);
        result.map_err(|e| Error::write(&out, e))?;
        self.created.clear();
        self.dir = PathBuf::new();
        Ok(())
    }
}

impl Drop for Staged<'_> {
    fn drop(&mut self) {
        if self.dir.as_os_str().is_empty() {
            return;
        }
        let _ = std::fs::remove_dir_all(&self.dir);
        staged_list().retain(|p| *p != self.dir);
        // Parents this run created, deepest first, if still empty.
        for p in &self.created {
            let _ = std::fs::remove_dir(p);
        }
    }
}

/// Checks, before any work, that `out` can receive the output: it does not exist, or it is a
/// folder holding only files named in `ours` (a previous result, which will be replaced).
pub fn check_target(out: &Path, ours: &[&str]) -> Result<(), Error> {
    let shown = out.display().to_string();
    if out.file_name().is_none() {
        return Err(InputError::file(
            &shown,
            "the output must be a new folder name (not `.`, `..` or `/`)",
        )
        .into());
    }
    match std::fs::symlink_metadata(out) {
        Err(_) => Ok(()),
        Ok(m) if !m.is_dir() => Err(InputError::file(
            &shown,
            "the output path exists and is not a folder; choose another --out",
        )
        .into()),
        Ok(_) => {
            let entries = std::fs::read_dir(out)
                .map_err(|e| InputError::file(&shown, format!("cannot read the folder: {e}")))?;
            let mut foreign = Vec::new();
            for e in entries.flatten() {
                let name = e.file_name().to_string_lossy().into_owned();
                if !ours.contains(&name.as_str()) {
                    foreign.push(format!("`{name}`"));
                }
            }
            if foreign.is_empty() {
                Ok(())
            } else {
                foreign.sort();
                Err(InputError::file(
                    &shown,
                    format!(
                        "the output folder exists and holds files this command does not write \
                         ({}); choose another --out or remove them",
                        foreign.join(", ")
                    ),
                )
                .into())
            }
        }
    }
}

/// [`stage`], then [`Staged::write`]: for callers with no work between the check and the write.
pub fn write_atomically(
    out: &Path,
    ours: &[&str],
    ui: &dyn Reporter,
    write: impl FnOnce(&Path) -> Result<(), Error>,
) -> Result<(), Error> {
    stage(out, ours, ui)?.write(write)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_replaces_and_refuses_foreign_folders() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("result");
        write_atomically(&out, &["a.txt"], &crate::Quiet, |t| {
            std::fs::write(t.join("a.txt"), "1").map_err(|e| Error::write(t, e))
        })
        .unwrap();
        assert_eq!(std::fs::read_to_string(out.join("a.txt")).unwrap(), "1");
        write_atomically(&out, &["a.txt"], &crate::Quiet, |t| {
            std::fs::write(t.join("a.txt"), "2").map_err(|e| Error::write(t, e))
        })
        .unwrap();
        assert_eq!(std::fs::read_to_string(out.join("a.txt")).unwrap(), "2");
        // A failing write leaves the previous result and no temporary folder.
        let r = write_atomically(&out, &["a.txt"], &crate::Quiet, |t| {
            std::fs::write(t.join("a.txt"), "3").unwrap();
            Err(Error::Failure("boom".into()))
        });
        assert!(r.is_err());
        assert_eq!(std::fs::read_to_string(out.join("a.txt")).unwrap(), "2");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
        // A folder with other files is refused.
        std::fs::write(out.join("notes.txt"), "mine").unwrap();
        let e = check_target(&out, &["a.txt"]).unwrap_err();
        assert!(e.to_string().contains("`notes.txt`"), "{e}");
        assert_eq!(e.exit_code(), 2);
        assert!(check_target(Path::new("."), &[]).is_err());
    }
}
