//! Refusing an output path that names one of the inputs: writing it would
//! replace the input with the output. Paths are compared after resolving
//! symlinks, `.` and `..` (and, on Unix, by device and inode too, which also
//! catches a hard link or a second mount of the same folder).

use std::path::{Path, PathBuf};

use super::{is_stdio, resolve_symlinks};

/// An output path that is one of the inputs.
#[derive(Debug, thiserror::Error)]
#[error(
    "the output {} is the input {}: writing it would destroy the input; choose another output path",
    output.display(),
    input.display()
)]
pub struct OutputIsInput {
    pub output: PathBuf,
    pub input: PathBuf,
}

/// Refuses `output` if it names any of `inputs`. `-` (standard input or
/// output) never names a file; an output that does not exist yet is resolved
/// through its parent folder; an input that cannot be resolved (missing) is
/// skipped, since reading it fails with its own error.
pub fn refuse_output_naming_input<P: AsRef<Path>>(
    output: &Path,
    inputs: &[P],
) -> Result<(), OutputIsInput> {
    if is_stdio(output) {
        return Ok(());
    }
    let Some(out) = canonical_maybe_new(output) else {
        return Ok(());
    };
    let out_id = file_id(&out);
    for input in inputs {
        let input = input.as_ref();
        if is_stdio(input) {
            continue;
        }
        let Ok(inp) = std::fs::canonicalize(input) else {
            continue;
        };
        let same_id = matches!((out_id, file_id(&inp)), (Some(a), Some(b)) if a == b);
        if inp == out || same_id {
            return Err(OutputIsInput {
                output: output.to_path_buf(),
                input: input.to_path_buf(),
            });
        }
    }
    Ok(())
}

/// Two outputs of one run that name the same file.
#[derive(Debug, thiserror::Error)]
#[error(
    "the outputs {} and {} are the same file: the second would replace the first; choose another path for one of them",
    first.display(),
    second.display()
)]
pub struct RepeatedOutput {
    pub first: PathBuf,
    pub second: PathBuf,
}

/// Refuses two of `outputs` that name one file, whether it exists yet or
/// not (resolved as [`refuse_output_naming_input`] resolves an output).
/// `-` is not compared: which outputs may share standard output is the
/// caller's to decide.
pub fn refuse_repeated_outputs(outputs: &[&Path]) -> Result<(), RepeatedOutput> {
    let resolved: Vec<Option<PathBuf>> = outputs
        .iter()
        .map(|p| (!is_stdio(p)).then(|| canonical_maybe_new(p)).flatten())
        .collect();
    for (i, a) in resolved.iter().enumerate() {
        for (j, b) in resolved.iter().enumerate().take(i) {
            let same_id = || matches!((a.as_deref().and_then(file_id), b.as_deref().and_then(file_id)), (Some(x), Some(y)) if x == y);
            if a.is_some() && (a == b || same_id()) {
                return Err(RepeatedOutput {
                    first: outputs[j].to_path_buf(),
                    second: outputs[i].to_path_buf(),
                });
            }
        }
    }
    Ok(())
}

/// The canonical form of `p`, which need not exist: its symlinks are followed
/// to their (possibly missing) target and that target's folder canonicalised.
fn canonical_maybe_new(p: &Path) -> Option<PathBuf> {
    if let Ok(c) = std::fs::canonicalize(p) {
        return Some(c);
    }
    let target = resolve_symlinks(p).ok()?;
    let name = target.file_name()?;
    let parent = std::fs::canonicalize(super::parent_or_dot(&target)).ok()?;
    Some(parent.join(name))
}

#[cfg(unix)]
fn file_id(p: &Path) -> Option<(u64, u64)> {
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata(p).ok().map(|m| (m.dev(), m.ino()))
}

#[cfg(not(unix))]
fn file_id(_: &Path) -> Option<(u64, u64)> {
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_same_file_by_another_spelling_is_refused_naming_both() {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join("data.csv");
        std::fs::write(&input, b"x\n1\n").unwrap();
        std::fs::create_dir(dir.path().join("sub")).unwrap();
        let other = dir.path().join("sub/../data.csv");
        let e = refuse_output_naming_input(&other, &[&input]).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains(&*other.to_string_lossy()) && msg.contains(&*input.to_string_lossy()),
            "{msg}"
        );
        assert!(refuse_output_naming_input(&dir.path().join("out.csv"), &[&input]).is_ok());
    }

    #[cfg(unix)]
    #[test]
    fn a_symlink_to_an_input_and_a_hard_link_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join("model.json");
        std::fs::write(&input, b"{}").unwrap();
        let link = dir.path().join("link.json");
        std::os::unix::fs::symlink("model.json", &link).unwrap();
        assert!(refuse_output_naming_input(&link, &[&input]).is_err());
        // The input named through a link, the output plainly.
        assert!(refuse_output_naming_input(&input, &[&link]).is_err());
        let hard = dir.path().join("hard.json");
        std::fs::hard_link(&input, &hard).unwrap();
        assert!(refuse_output_naming_input(&hard, &[&input]).is_err());
    }

    #[test]
    fn a_new_output_in_the_inputs_folder_is_resolved_through_its_parent() {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join("a.csv");
        std::fs::write(&input, b"x").unwrap();
        let new = dir.path().join("sub-missing/../b.csv");
        assert!(refuse_output_naming_input(&new, &[&input]).is_ok());
        assert!(refuse_output_naming_input(Path::new("-"), &[Path::new("-")]).is_ok());
        assert!(
            refuse_output_naming_input(&dir.path().join("a.csv"), &[Path::new("missing")]).is_ok()
        );
    }

    #[cfg(unix)]
    #[test]
    fn a_dangling_link_to_where_an_input_would_be_is_not_confused() {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join("in.csv");
        std::fs::write(&input, b"x").unwrap();
        let link = dir.path().join("out.csv");
        std::os::unix::fs::symlink("new.csv", &link).unwrap();
        assert!(refuse_output_naming_input(&link, &[&input]).is_ok());
    }
}
