//! File errors in words a lab can act on ("no such file"), for every crate that reads a lab's files: the
//! standard library's own text names neither the file nor, for some kinds, the problem.

use std::io::ErrorKind;
use std::path::Path;

/// What is wrong, in words: "no such file", "permission denied", ...
pub fn io_in_words(e: &std::io::Error) -> String {
    match e.kind() {
        ErrorKind::NotFound => "no such file".into(),
        ErrorKind::PermissionDenied => "permission denied".into(),
        ErrorKind::IsADirectory => "a directory, not a file".into(),
        ErrorKind::NotADirectory => "a part of the path is a file, not a directory".into(),
        ErrorKind::UnexpectedEof => "the file ends too early (truncated?)".into(),
        ErrorKind::InvalidData => "not text (bytes that are not UTF-8)".into(),
        ErrorKind::StorageFull => "the disk is full".into(),
        ErrorKind::ReadOnlyFilesystem => "the file system is read-only".into(),
        _ => e.to_string(),
    }
}

/// Runs a third-party parser on outside data and turns its panic into an error with the panic's
/// message: a damaged model file must be refused, not take its actor down (tract panics on some).
pub fn without_panic<T>(parse: impl FnOnce() -> T) -> Result<T, String> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(parse)).map_err(|p| {
        p.downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| p.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "a panic without a message".into())
    })
}

/// The text of the file at `path`, or an error that names it and says what is wrong in words.
pub fn read_text(path: &Path) -> Result<String, FileError> {
    std::fs::read_to_string(path).map_err(|e| FileError::new(path, &e))
}

/// Writes `bytes` to the file at `path`, or an error that names it and says what is wrong in words.
pub fn write(path: &Path, bytes: impl AsRef<[u8]>) -> Result<(), FileError> {
    std::fs::write(path, bytes).map_err(|e| FileError::new(path, &e))
}

/// Replaces the file at `path` with `bytes` whole or not at all: they are written beside it and renamed
/// over it, so a process killed mid-write leaves the previous file (not half of each).
pub fn replace(path: &Path, bytes: impl AsRef<[u8]>) -> Result<(), FileError> {
    let mut beside = path.as_os_str().to_owned();
    beside.push(".part");
    let beside = std::path::PathBuf::from(beside);
    write(&beside, bytes)?;
    std::fs::rename(&beside, path).map_err(|e| FileError::new(path, &e))
}

/// A file that could not be read or written: which, and why in words.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{path}: {reason}")]
pub struct FileError {
    /// The file.
    pub path: String,
    /// What is wrong, in words.
    pub reason: String,
}

impl FileError {
    /// The error of `e` on `path`.
    pub fn new(path: &Path, e: &std::io::Error) -> FileError {
        FileError {
            path: path.display().to_string(),
            reason: io_in_words(e),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_replaced_file_holds_the_new_bytes_and_nothing_is_left_beside_it() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("state.json");
        replace(&path, "old").unwrap();
        replace(&path, "new").unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "new");
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, ["state.json"]);
        let e = replace(&dir.path().join("no/such/dir/x"), "x").unwrap_err();
        assert!(e.to_string().contains("no such file"), "{e}");
    }

    #[test]
    fn a_missing_file_is_named_and_said_in_words() {
        let e = read_text(Path::new("/nonexistent/plan.toml")).unwrap_err();
        assert_eq!(e.to_string(), "/nonexistent/plan.toml: no such file");
        let dir = std::env::temp_dir();
        let e = read_text(&dir).unwrap_err();
        assert!(e.to_string().ends_with("a directory, not a file"), "{e}");
    }
}
