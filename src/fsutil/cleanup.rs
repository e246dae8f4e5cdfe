//! The temporary files and staging folders in flight, and the SIGINT/SIGTERM
//! handler that removes them before the process exits with 130 or 143 (128 plus
//! the signal's number, what a shell reports for a job the signal killed).
//!
//! Creating, renaming and removing a registered path happen while the registry's
//! lock is held, and the handler takes the same lock and exits without
//! releasing it: a temp file is therefore either still registered (and removed
//! by the handler) or already renamed to its final, complete name; never left.

use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, MutexGuard, Once};

static LIVE: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());
static INSTALL: Once = Once::new();
static COUNTER: AtomicU64 = AtomicU64::new(0);

pub(crate) fn live() -> MutexGuard<'static, Vec<PathBuf>> {
    // A panic while holding the lock leaves a list that is still correct:
    // every push and removal is a single step.
    LIVE.lock().unwrap_or_else(|p| p.into_inner())
}

pub(crate) fn forget(list: &mut Vec<PathBuf>, path: &Path) {
    if let Some(i) = list.iter().rposition(|p| p == path) {
        list.swap_remove(i);
    }
}

/// The paths registered now, for tests and diagnostics.
pub fn live_paths() -> Vec<PathBuf> {
    live().clone()
}

/// Installs, once per process, the handler that removes the registered paths
/// on SIGINT or SIGTERM and exits with 128 plus the signal's number. Every
/// atomic write calls it, so a program gains it by writing; a binary may call it
/// first thing so that a signal during long work also exits with that status.
/// Failing to install (no thread, no signal pipe) leaves the default action.
pub fn install_signal_cleanup() {
    INSTALL.call_once(|| {
        #[cfg(unix)]
        {
            use signal_hook::consts::{SIGINT, SIGTERM};
            let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM]) else {
                return;
            };
            let _ = std::thread::Builder::new()
                .name("signal-cleanup".into())
                .spawn(move || {
                    if let Some(sig) = signals.forever().next() {
                        let list = live();
                        for p in list.iter() {
                            remove_any(p);
                        }
                        // Exits holding the lock, so no writer renames or
                        // creates anything after the list was emptied.
                        std::process::exit(128 + sig);
                    }
                });
        }
    });
}

pub(crate) fn remove_any(p: &Path) {
    match std::fs::symlink_metadata(p) {
        Ok(m) if m.is_dir() => {
            let _ = std::fs::remove_dir_all(p);
        }
        Ok(_) => {
            let _ = std::fs::remove_file(p);
        }
        Err(_) => {}
    }
}

/// A name beside `target` that no other writer (thread or process) picks:
/// dot-prefixed so listings hide it, and naming the file it will become.
pub(crate) fn sibling_name(target: &Path, kind: &str) -> PathBuf {
    let base = target
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0);
    super::parent_or_dot(target).join(format!(
        ".{base}.{kind}-{}-{n}-{nanos:x}",
        std::process::id()
    ))
}

/// A registered temporary file, removed on drop unless persisted. Its errors
/// carry no path: the caller names the user's file instead.
pub(crate) struct TempFile {
    path: PathBuf,
    file: Option<File>,
}

impl TempFile {
    /// A new file beside `target`, in the folder the rename will happen in.
    pub(crate) fn create_beside(target: &Path) -> std::io::Result<Self> {
        loop {
            let path = sibling_name(target, "tmp");
            let mut list = live();
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&path)
            {
                Ok(file) => {
                    list.push(path.clone());
                    return Ok(Self {
                        path,
                        file: Some(file),
                    });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
                Err(e) => return Err(e),
            }
        }
    }

    /// A new file inside `dir`.
    pub(crate) fn create_in(dir: &Path, stem: &str) -> std::io::Result<Self> {
        Self::create_beside(&dir.join(stem))
    }

    pub(crate) fn file_mut(&mut self) -> &mut File {
        self.file.as_mut().expect("open until persisted")
    }

    /// Gives the file the mode of the file it replaces, or 0644 for a new one:
    /// outputs are ordinary documents, readable by group and world.
    pub(crate) fn set_mode_like(
        &self,
        existing: Option<&std::fs::Metadata>,
    ) -> std::io::Result<()> {
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = existing.map_or(0o644, |m| m.permissions().mode() & 0o7777);
            self.file
                .as_ref()
                .expect("open until persisted")
                .set_permissions(std::fs::Permissions::from_mode(mode))?;
        }
        #[cfg(not(unix))]
        let _ = existing;
        Ok(())
    }

    /// Renames the temp file to `target` and forgets it.
    pub(crate) fn persist(mut self, target: &Path) -> std::io::Result<()> {
        drop(self.file.take());
        let mut list = live();
        std::fs::rename(&self.path, target)?;
        forget(&mut list, &self.path);
        self.path = PathBuf::new();
        Ok(())
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        if self.path.as_os_str().is_empty() {
            return;
        }
        drop(self.file.take());
        let mut list = live();
        let _ = std::fs::remove_file(&self.path);
        forget(&mut list, &self.path);
    }
}
