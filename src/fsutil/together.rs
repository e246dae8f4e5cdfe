//! The outputs of one run written together: all of them or none. Each is
//! staged in a temporary file beside its target and only once every one is
//! staged are they renamed into place, so an output that cannot be written
//! (a missing folder, a folder in the way, a full disk) leaves every other
//! path as it was; and [`probe_output`] lets a command find a bad path
//! before its run rather than after it.

use std::io::Write;
use std::path::Path;

use super::{WriteError, cleanup, file_target, is_direct, stage, write_direct};

/// What writes one output's bytes into the writer it is given.
pub type Fill<'a> = &'a mut dyn FnMut(&mut dyn Write) -> std::io::Result<()>;

/// Writes every `(path, bytes)` whole, or, if one cannot be staged, none of
/// them (see [`write_together_with`]).
pub fn write_together(outputs: &[(&Path, &[u8])]) -> Result<(), WriteError> {
    let mut fills: Vec<_> = outputs
        .iter()
        .map(|&(_, bytes)| move |w: &mut dyn Write| w.write_all(bytes))
        .collect();
    let mut pairs: Vec<(&Path, Fill<'_>)> = outputs
        .iter()
        .zip(fills.iter_mut())
        .map(|(&(path, _), fill)| (path, fill as Fill<'_>))
        .collect();
    write_together_with(&mut pairs)
}

/// Streams each output through its fill into a temporary file beside its
/// target, and renames them only once every one is staged: all or none.
/// A fill streams rather than hands over bytes, so a large table is never
/// held twice. Standard output and streams (FIFOs, devices) cannot be
/// staged: they are written after every file is staged and before the
/// renames.
pub fn write_together_with(outputs: &mut [(&Path, Fill<'_>)]) -> Result<(), WriteError> {
    cleanup::install_signal_cleanup();
    let mut staged = Vec::with_capacity(outputs.len());
    for (path, fill) in outputs.iter_mut().filter(|(p, _)| !is_direct(p)) {
        staged.push((*path, stage(path, |w| fill(w))?));
    }
    for (path, fill) in outputs.iter_mut().filter(|(p, _)| is_direct(p)) {
        write_direct(path, |w| fill(w))?;
    }
    for (path, (tmp, target)) in staged {
        tmp.persist(&target)
            .map_err(|source| WriteError::new(path, source))?;
    }
    Ok(())
}

/// Checks that `path` could be written now: not a folder, in a folder that
/// exists and takes a new file (a temporary file is made there and
/// removed). Standard output and streams pass.
pub fn probe_output(path: &Path) -> Result<(), WriteError> {
    if is_direct(path) {
        return Ok(());
    }
    let (target, _) = file_target(path)?;
    cleanup::install_signal_cleanup();
    cleanup::TempFile::create_beside(&target).map_err(|source| WriteError::new(path, source))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_output_that_cannot_be_staged_leaves_every_path_as_it_was() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a.csv"), dir.path().join("b.json"));
        std::fs::write(&a, b"old").unwrap();
        let missing = dir.path().join("nodir/c.svg");
        let e = write_together(&[(&a, b"new"), (&b, b"{}"), (&missing, b"<svg/>")]).unwrap_err();
        assert_eq!(e.path, missing);
        assert_eq!(std::fs::read(&a).unwrap(), b"old");
        assert!(!b.exists());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
        write_together(&[(&a, b"new"), (&b, b"{}")]).unwrap();
        assert_eq!(std::fs::read(&a).unwrap(), b"new");
        assert_eq!(std::fs::read(&b).unwrap(), b"{}");
    }

    #[test]
    fn a_probe_finds_a_missing_folder_or_a_folder_in_the_way_and_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        assert!(probe_output(&dir.path().join("new.csv")).is_ok());
        assert!(probe_output(&dir.path().join("nodir/new.csv")).is_err());
        let e = probe_output(dir.path()).unwrap_err();
        assert!(e.source.to_string().contains("folder"), "{e}");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }
}
