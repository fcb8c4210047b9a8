//! Results of established implementations (networkx, scipy, resemblyzer, the 2023 client), as
//! `fixtures/reference/README.md` describes. Each test may let a variable name another file of
//! the same format.

use std::path::PathBuf;

/// The reference file to read: the one `variable` names when it is set, else `file` of the
/// repository's copy.
pub fn path(file: &str, variable: &str) -> PathBuf {
    std::env::var_os(variable)
        .map(PathBuf::from)
        .unwrap_or_else(|| crate::fixtures().join("reference").join(file))
}

/// The reference's path (for messages) and its JSON.
pub fn json(file: &str, variable: &str) -> (PathBuf, serde_json::Value) {
    let path = path(file, variable);
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read the reference {}: {e}", path.display()));
    let value = serde_json::from_str(&text)
        .unwrap_or_else(|e| panic!("the reference {} is not JSON: {e}", path.display()));
    (path, value)
}
