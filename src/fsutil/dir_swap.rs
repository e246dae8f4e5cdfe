//! A folder of outputs replaced whole: every file is written into a staging
//! folder beside the target, and only when all are written is the staging
//! folder renamed into place (the old folder moved aside first, then removed).
//! A reader therefore sees one run's folder, old or new, never a mix; a failed
//! or interrupted run leaves the old folder as it was.

use std::path::{Path, PathBuf};

use super::cleanup::{self, forget, live, sibling_name};
use super::{WriteError, resolve_symlinks};

/// The staging folder a [`replace_dir_with`] closure writes into. Paths are
/// given relative to the final folder, and errors name the final path, never
/// the staging folder's.
pub struct Staging {
    root: PathBuf,
    shown: PathBuf,
}

impl Staging {
    /// Where the staged files are now (valid only during the closure).
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// The path `rel` will have once the folder is swapped in.
    pub fn final_path(&self, rel: impl AsRef<Path>) -> PathBuf {
        self.shown.join(rel)
    }

    /// Writes `bytes` to `rel` inside the staging folder, creating subfolders.
    pub fn write(&self, rel: impl AsRef<Path>, bytes: &[u8]) -> Result<PathBuf, WriteError> {
        let rel = rel.as_ref();
        let shown = self.final_path(rel);
        let err = |source| WriteError::new(&shown, source);
        let p = self.root.join(rel);
        if let Some(d) = p.parent() {
            std::fs::create_dir_all(d).map_err(err)?;
        }
        std::fs::write(&p, bytes).map_err(err)?;
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o644)).map_err(err)?;
        }
        Ok(shown)
    }
}

/// Builds a new `dir` through `fill` in a staging folder and swaps it in whole.
/// If `fill` fails, `dir` is untouched and the staging folder removed. A
/// symlink `dir` is followed: the folder it points at is replaced, the link
/// stays. The staging folder is registered for the signal handler, so an
/// interrupted run leaves neither it nor a moved-aside old folder behind.
pub fn replace_dir_with<T, E: From<WriteError>>(
    dir: &Path,
    fill: impl FnOnce(&Staging) -> Result<T, E>,
) -> Result<T, E> {
    let err = |source| WriteError::new(dir, source);
    cleanup::install_signal_cleanup();
    let target = resolve_symlinks(dir).map_err(err)?;
    if target.file_name().is_none() {
        return Err(err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "a results folder needs a name of its own (not `/`, `.` or `..`)",
        ))
        .into());
    }
    let staging = sibling_name(&target, "staging");
    {
        let mut list = live();
        std::fs::create_dir(&staging).map_err(err)?;
        list.push(staging.clone());
    }
    let drop_staging = |staging: &Path| {
        let mut list = live();
        cleanup::remove_any(staging);
        forget(&mut list, staging);
    };
    let st = Staging {
        root: staging.clone(),
        shown: dir.to_path_buf(),
    };
    let value = match fill(&st) {
        Ok(v) => v,
        Err(e) => {
            drop_staging(&staging);
            return Err(e);
        }
    };
    match swap_in(&staging, &target) {
        Ok(()) => Ok(value),
        Err(e) => {
            drop_staging(&staging);
            Err(err(e).into())
        }
    }
}

/// Moves `target` aside (if present), renames `staging` onto it, removes the
/// old folder. The renames happen under the registry's lock so the signal
/// handler sees either the old folder in place or the new one, never neither.
fn swap_in(staging: &Path, target: &Path) -> std::io::Result<()> {
    let old = sibling_name(target, "old");
    {
        let mut list = live();
        let had_old = match std::fs::symlink_metadata(target) {
            Ok(m) if m.is_dir() => {
                std::fs::rename(target, &old)?;
                true
            }
            Ok(_) => {
                return Err(std::io::Error::new(
                    std::io::ErrorKind::AlreadyExists,
                    "exists and is not a folder",
                ));
            }
            Err(_) => false,
        };
        if let Err(e) = std::fs::rename(staging, target) {
            if had_old {
                let _ = std::fs::rename(&old, target);
            }
            return Err(e);
        }
        forget(&mut list, staging);
        if !had_old {
            return Ok(());
        }
        list.push(old.clone());
    }
    let mut list = live();
    cleanup::remove_any(&old);
    forget(&mut list, &old);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn files_under(dir: &Path) -> Vec<String> {
        let mut out = Vec::new();
        let mut stack = vec![dir.to_path_buf()];
        while let Some(d) = stack.pop() {
            for e in std::fs::read_dir(&d).unwrap() {
                let p = e.unwrap().path();
                if p.is_dir() {
                    stack.push(p);
                } else {
                    out.push(p.strip_prefix(dir).unwrap().display().to_string());
                }
            }
        }
        out.sort();
        out
    }

    #[test]
    fn a_failed_fill_leaves_the_old_folder_and_no_staging() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("results");
        replace_dir_with(&out, |s| -> Result<(), WriteError> {
            s.write("a.txt", b"A")?;
            s.write("figures/f.svg", b"A")?;
            Ok(())
        })
        .unwrap();
        let r: Result<(), WriteError> = replace_dir_with(&out, |s| {
            s.write("a.txt", b"B")?;
            Err(WriteError::new(
                &s.final_path("figures/f.svg"),
                std::io::Error::other("injected"),
            ))
        });
        let e = r.unwrap_err();
        assert!(e.to_string().contains("results"), "{e}");
        assert!(!e.to_string().contains("staging"), "{e}");
        assert_eq!(std::fs::read(out.join("a.txt")).unwrap(), b"A");
        assert_eq!(files_under(&out), ["a.txt", "figures/f.svg"]);
        assert_eq!(files_under(dir.path()).len(), 2, "no staging left");
        assert!(
            cleanup::live_paths()
                .iter()
                .all(|p| !p.starts_with(dir.path()))
        );
    }

    #[test]
    fn a_successful_fill_leaves_only_the_new_files() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("results");
        replace_dir_with(&out, |s| s.write("old-only.txt", b"A").map(|_| ())).unwrap();
        let p = replace_dir_with(&out, |s| s.write("new.txt", b"B")).unwrap();
        assert_eq!(p, out.join("new.txt"));
        assert_eq!(files_under(&out), ["new.txt"]);
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(names.len(), 1, "neither staging nor old folder left");
    }

    #[cfg(unix)]
    #[test]
    fn a_symlinked_folder_is_replaced_at_its_target() {
        let dir = tempfile::tempdir().unwrap();
        let real = dir.path().join("real");
        std::fs::create_dir(&real).unwrap();
        std::fs::write(real.join("old.txt"), b"A").unwrap();
        let link = dir.path().join("link");
        std::os::unix::fs::symlink(&real, &link).unwrap();
        replace_dir_with(&link, |s| s.write("new.txt", b"B").map(|_| ())).unwrap();
        assert!(
            std::fs::symlink_metadata(&link)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        assert_eq!(files_under(&real), ["new.txt"]);
    }

    #[test]
    fn a_file_in_the_way_is_an_error_and_stays() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("results");
        std::fs::write(&out, b"keep").unwrap();
        let r = replace_dir_with(&out, |s| s.write("x", b"B").map(|_| ()));
        assert!(r.is_err());
        assert_eq!(std::fs::read(&out).unwrap(), b"keep");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }
}
