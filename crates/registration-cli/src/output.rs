//! Atomic output folders: everything is written into a temporary folder next to the target, which
//! is then renamed into place. On error the temporary folder is removed and the target is left as
//! it was (absent, or the previous result).

use crate::error::{Error, InputError};
use std::path::{Path, PathBuf};

fn parent_of(out: &Path) -> PathBuf {
    match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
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

/// Runs `write(tmp)` on a fresh temporary folder next to `out`, then renames it to `out`
/// (replacing a previous result that [`check_target`] accepted).
pub fn write_atomically(
    out: &Path,
    ours: &[&str],
    write: impl FnOnce(&Path) -> Result<(), Error>,
) -> Result<(), Error> {
    check_target(out, ours)?;
    let parent = parent_of(out);
    std::fs::create_dir_all(&parent).map_err(|e| Error::write(&parent, e))?;
    let name = out
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = tempfile::Builder::new()
        .prefix(&format!(".{name}.partial-"))
        .tempdir_in(&parent)
        .map_err(|e| Error::write(&parent, e))?;
    write(tmp.path())?;
    let tmp_path = tmp.keep();
    let cleanup = |e: std::io::Error| {
        let _ = std::fs::remove_dir_all(&tmp_path);
        Error::write(out, e)
    };
    if out.exists() {
        let old = parent.join(format!(".{name}.old-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&old);
        std::fs::rename(out, &old).map_err(cleanup)?;
        if let Err(e) = std::fs::rename(&tmp_path, out) {
            let _ = std::fs::rename(&old, out);
            return Err(cleanup(e));
        }
        let _ = std::fs::remove_dir_all(&old);
    } else {
        std::fs::rename(&tmp_path, out).map_err(cleanup)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_replaces_and_refuses_foreign_folders() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("result");
        write_atomically(&out, &["a.txt"], |t| {
            std::fs::write(t.join("a.txt"), "1").map_err(|e| Error::write(t, e))
        })
        .unwrap();
        assert_eq!(std::fs::read_to_string(out.join("a.txt")).unwrap(), "1");
        write_atomically(&out, &["a.txt"], |t| {
            std::fs::write(t.join("a.txt"), "2").map_err(|e| Error::write(t, e))
        })
        .unwrap();
        assert_eq!(std::fs::read_to_string(out.join("a.txt")).unwrap(), "2");
        // A failing write leaves the previous result and no temporary folder.
        let r = write_atomically(&out, &["a.txt"], |t| {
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
