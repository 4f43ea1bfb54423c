//! The block's trial file: finished trials appended as JSON lines as they end and flushed, so a crash
//! loses none.

use std::io::Write;
use std::path::Path;

use serde::Serialize;

/// An open trial file (or none: records are kept in memory only).
#[derive(Debug, Default)]
pub struct TrialFile {
    file: Option<std::fs::File>,
    written: usize,
}

impl TrialFile {
    /// Creates (truncates) the file at `path`, with its directory.
    pub fn create(path: Option<&Path>) -> Result<TrialFile, String> {
        let file = match path {
            Some(p) => {
                if let Some(dir) = p.parent().filter(|d| !d.as_os_str().is_empty()) {
                    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
                }
                Some(std::fs::File::create(p).map_err(|e| format!("{}: {e}", p.display()))?)
            }
            None => None,
        };
        Ok(TrialFile { file, written: 0 })
    }

    /// Appends the records past the ones already written.
    pub fn append<T: Serialize>(&mut self, records: &[T]) -> Result<(), String> {
        if let Some(f) = self.file.as_mut() {
            for r in records.get(self.written..).unwrap_or_default() {
                let line = serde_json::to_string(r).map_err(|e| e.to_string())?;
                writeln!(f, "{line}").map_err(|e| format!("trial file: {e}"))?;
            }
            f.flush().map_err(|e| format!("trial file: {e}"))?;
        }
        self.written = records.len();
        Ok(())
    }
}
