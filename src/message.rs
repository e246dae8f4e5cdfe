//! An error and its causes as one line, the way the CLI prints them, for the
//! callers that cannot hand the chain on (the C API, Python exceptions).

/// The error and its causes joined by `": "`.
///
/// ```
/// use std::io;
/// #[derive(Debug, thiserror::Error)]
/// #[error("cannot read model.json")]
/// struct Read(#[source] io::Error);
/// let e = Read(io::Error::new(io::ErrorKind::NotFound, "no such file"));
/// assert_eq!(tendon_ik::message::chain(&e), "cannot read model.json: no such file");
/// ```
pub fn chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut source = e.source();
    while let Some(cause) = source {
        s.push_str(": ");
        s.push_str(&cause.to_string());
        source = cause.source();
    }
    s
}
