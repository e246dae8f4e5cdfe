//! Output files are written whole or not at all, and no input is destroyed:
//! a regular file (or a new one) is written into a temporary file beside it,
//! flushed, then renamed over it; a symlink is written through to its target
//! (the link stays a link); a FIFO, a character device or `-` (standard
//! output) is streamed into directly, since renaming over one would replace
//! the pipe or device with a plain file. Temporary files and staging folders
//! in flight are listed in a registry that a SIGINT/SIGTERM handler empties
//! before exiting ([`cleanup`]).

pub mod cleanup;
mod dir_swap;
mod same_file;
mod together;

use std::io::Write;
use std::path::{Path, PathBuf};

pub use dir_swap::{Staging, replace_dir_with};
pub use same_file::{
    OutputIsInput, RepeatedOutput, refuse_output_naming_input, refuse_repeated_outputs,
};
pub use together::{Fill, probe_output, write_together, write_together_with};

/// Failure to write an output file, naming the file the user gave.
#[derive(Debug, thiserror::Error)]
#[error("cannot write {}", path.display())]
pub struct WriteError {
    pub path: PathBuf,
    #[source]
    pub source: std::io::Error,
}

impl WriteError {
    pub(crate) fn new(path: &Path, source: std::io::Error) -> Self {
        Self {
            path: path.to_path_buf(),
            source,
        }
    }
}

/// Whether `path` is the `-` that stands for standard input or output.
pub fn is_stdio(path: &Path) -> bool {
    path.as_os_str() == "-"
}

/// Whether `path` names standard output: `-`, or another name for the pipe,
/// terminal or file it is (`/dev/stdout`, `/proc/self/fd/1`, the file a shell
/// redirected it to), compared by device and inode. Writing such a name
/// through standard output keeps the bytes in order with anything else the
/// process prints there, and tells a caller to print its summary elsewhere.
pub fn is_stdout(path: &Path) -> bool {
    if is_stdio(path) {
        return true;
    }
    #[cfg(unix)]
    {
        use std::os::fd::AsFd;
        use std::os::unix::fs::MetadataExt;
        let Ok(fd) = std::io::stdout().as_fd().try_clone_to_owned() else {
            return false;
        };
        let Ok(out) = std::fs::File::from(fd).metadata() else {
            return false;
        };
        std::fs::metadata(path).is_ok_and(|m| m.dev() == out.dev() && m.ino() == out.ino())
    }
    #[cfg(not(unix))]
    false
}

/// Symlinks may be chained; past this many the name is refused as a loop, as
/// the kernel does (`ELOOP`).
const MAX_LINKS: usize = 40;

/// Follows `path` while it is a symlink, even a dangling one, so a new file can
/// be created where the link points. Folders along the way are left as they are:
/// renaming inside a symlinked folder already writes into its target.
pub fn resolve_symlinks(path: &Path) -> std::io::Result<PathBuf> {
    let mut p = path.to_path_buf();
    for _ in 0..MAX_LINKS {
        match std::fs::symlink_metadata(&p) {
            Ok(m) if m.file_type().is_symlink() => {
                let link = std::fs::read_link(&p)?;
                p = if link.is_absolute() {
                    link
                } else {
                    parent_or_dot(&p).join(link)
                };
            }
            _ => return Ok(p),
        }
    }
    Err(std::io::Error::other(format!(
        "more than {MAX_LINKS} symbolic links in a chain"
    )))
}

pub(crate) fn parent_or_dot(p: &Path) -> PathBuf {
    match p.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Writes `bytes` to `path` whole or not at all (see the module's doc).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), WriteError> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// Streams through `fill` into `path`: `-` (or any name of it, see
/// [`is_stdout`]) is standard output, a FIFO or a
/// device is written directly, anything else goes through a temporary file
/// beside the (symlink-resolved) target that is renamed over it once complete.
/// If `fill` fails, the target is left untouched and the temp file is removed.
pub fn write_atomic_with(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<(), WriteError> {
    cleanup::install_signal_cleanup();
    if is_direct(path) {
        return write_direct(path, fill);
    }
    let (tmp, target) = stage(path, fill)?;
    tmp.persist(&target)
        .map_err(|source| WriteError::new(path, source))
}

/// Whether `path` is written directly rather than through a temporary file:
/// standard output, or a FIFO, socket or device. Asked of the name itself,
/// the kernel following every link: a link into /proc (`/dev/stdout` ->
/// `/proc/self/fd/1` -> `pipe:[..]`) has a target that is no path, so only
/// the kernel can tell it leads to a pipe.
fn is_direct(path: &Path) -> bool {
    is_stdout(path) || std::fs::metadata(path).is_ok_and(|m| is_stream(m.file_type()))
}

/// Streams `fill` into standard output or the stream `path` names.
fn write_direct(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<(), WriteError> {
    let err = |source| WriteError::new(path, source);
    if is_stdout(path) {
        let stdout = std::io::stdout();
        let mut lock = stdout.lock();
        fill(&mut lock).map_err(err)?;
        return lock.flush().map_err(err);
    }
    let f = std::fs::OpenOptions::new()
        .write(true)
        .open(path)
        .map_err(err)?;
    let mut buf = std::io::BufWriter::new(f);
    fill(&mut buf).map_err(err)?;
    buf.flush().map_err(err)
}

/// The file `path` is written to (its symlinks resolved) and what is there
/// now, if anything; a folder at the path is refused.
fn file_target(path: &Path) -> Result<(PathBuf, Option<std::fs::Metadata>), WriteError> {
    let err = |source| WriteError::new(path, source);
    let target = resolve_symlinks(path).map_err(err)?;
    let existing = std::fs::metadata(&target).ok();
    if existing.as_ref().is_some_and(|m| m.is_dir()) {
        return Err(err(std::io::Error::new(
            std::io::ErrorKind::IsADirectory,
            "it is a folder",
        )));
    }
    Ok((target, existing))
}

/// `fill` written, flushed and synced into a temporary file beside the
/// (symlink-resolved) target of `path`, with the mode of the file it will
/// replace; returned with that target for the rename. A folder at the path
/// is refused.
fn stage(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<(cleanup::TempFile, PathBuf), WriteError> {
    let err = |source| WriteError::new(path, source);
    let (target, existing) = file_target(path)?;
    let mut tmp = cleanup::TempFile::create_beside(&target).map_err(err)?;
    {
        let mut buf = std::io::BufWriter::new(tmp.file_mut());
        fill(&mut buf).map_err(err)?;
        buf.flush().map_err(err)?;
    }
    tmp.set_mode_like(existing.as_ref()).map_err(err)?;
    tmp.file_mut().sync_all().map_err(err)?;
    Ok((tmp, target))
}

/// FIFOs, sockets and devices: a reader or the kernel is behind the name, so a
/// rename over it would replace the pipe or device instead of writing to it.
#[cfg(unix)]
fn is_stream(t: std::fs::FileType) -> bool {
    use std::os::unix::fs::FileTypeExt;
    t.is_fifo() || t.is_char_device() || t.is_block_device() || t.is_socket()
}

#[cfg(not(unix))]
fn is_stream(_: std::fs::FileType) -> bool {
    false
}

/// Checks that `dir` exists (creating it) and accepts a new file, before any long work.
pub fn ensure_writable_dir(dir: &Path) -> Result<(), WriteError> {
    let err = |source| WriteError::new(dir, source);
    std::fs::create_dir_all(dir).map_err(err)?;
    cleanup::TempFile::create_in(dir, "probe").map_err(err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn failed_fill_leaves_no_file_behind() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("out.csv");
        let r = write_atomic_with(&target, |w| {
            w.write_all(b"half")?;
            Err(std::io::Error::other("interrupted"))
        });
        assert!(r.is_err());
        assert!(!target.exists());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }

    #[test]
    fn write_replaces_whole_file() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("a.txt");
        write_atomic(&target, b"first version").unwrap();
        write_atomic(&target, b"2").unwrap();
        assert_eq!(std::fs::read(&target).unwrap(), b"2");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn unwritable_dir_is_reported_with_its_path() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("plain");
        std::fs::write(&file, b"x").unwrap();
        let e = ensure_writable_dir(&file.join("sub")).unwrap_err();
        assert!(e.to_string().contains("plain"));
    }

    #[test]
    fn a_folder_is_not_replaced_by_a_file() {
        let dir = tempfile::tempdir().unwrap();
        let e = write_atomic(dir.path(), b"x").unwrap_err();
        assert!(dir.path().is_dir());
        assert!(e.source.to_string().contains("folder"), "{e}");
    }

    #[cfg(unix)]
    #[test]
    fn a_new_file_gets_0644_and_a_replaced_file_keeps_its_mode() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a");
        write_atomic(&p, b"1").unwrap();
        let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode(&p), 0o644);
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o600)).unwrap();
        write_atomic(&p, b"2").unwrap();
        assert_eq!(mode(&p), 0o600);
    }

    /// Only the classification is checked on a real device: a regressed write
    /// run as root would rename a plain file over /dev/null, as the old code did.
    #[cfg(unix)]
    #[test]
    fn devices_and_fifos_are_streamed_into() {
        let m = std::fs::metadata("/dev/null").unwrap();
        assert!(is_stream(m.file_type()));
        let dir = tempfile::tempdir().unwrap();
        assert!(!is_stream(
            std::fs::metadata(dir.path()).unwrap().file_type()
        ));
    }

    #[test]
    fn only_names_of_standard_output_are_standard_output() {
        assert!(is_stdout(Path::new("-")));
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.csv");
        std::fs::write(&p, b"x").unwrap();
        assert!(!is_stdout(&p));
        assert!(!is_stdout(&dir.path().join("missing.csv")));
    }

    #[cfg(unix)]
    #[test]
    fn a_symlink_loop_is_an_error_not_a_hang() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a");
        let b = dir.path().join("b");
        std::os::unix::fs::symlink(&b, &a).unwrap();
        std::os::unix::fs::symlink(&a, &b).unwrap();
        let e = write_atomic(&a, b"x").unwrap_err();
        assert!(e.to_string().contains(&*a.to_string_lossy()));
    }
}
