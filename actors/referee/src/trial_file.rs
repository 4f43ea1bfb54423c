//! The block's trial file: finished trials appended as JSON lines as they end and flushed, so a crash
//! loses none.

use std::io::Write;
use std::path::{Path, PathBuf};

use aibmi_proto::FileError;
use aibmi_runtime::part_path;
use serde::Serialize;

/// An open trial file (or none: records are kept in memory only).
#[derive(Debug, Default)]
pub struct TrialFile {
    file: Option<(std::fs::File, PathBuf)>,
    written: usize,
}

impl TrialFile {
    /// Creates the file of life `part` (0 first, +1 per restart) at `path` (part 0) or beside it
    /// (`NAME.partN.jsonl`, [`part_path`]), with its directory. A restarted referee starts its block
    /// over in a file of its own: the trials an earlier life finished stay where they were written.
    pub fn create(path: Option<&Path>, part: u32) -> Result<TrialFile, FileError> {
        let file = match path.map(|p| part_path(p, part)) {
            Some(p) => {
                if let Some(dir) = p.parent().filter(|d| !d.as_os_str().is_empty()) {
                    std::fs::create_dir_all(dir).map_err(|e| FileError::new(dir, &e))?;
                }
                let file = std::fs::File::create(&p).map_err(|e| FileError::new(&p, &e))?;
                Some((file, p))
            }
            None => None,
        };
        Ok(TrialFile { file, written: 0 })
    }

    /// Appends the records past the ones already written.
    pub fn append<T: Serialize>(&mut self, records: &[T]) -> Result<(), FileError> {
        if let Some((f, path)) = self.file.as_mut() {
            for r in records.get(self.written..).unwrap_or_default() {
                let line = serde_json::to_string(r).map_err(|e| FileError {
                    path: path.display().to_string(),
                    reason: format!("a trial record as JSON: {e}"),
                })?;
                writeln!(f, "{line}").map_err(|e| FileError::new(path, &e))?;
            }
            f.flush().map_err(|e| FileError::new(path, &e))?;
        }
        self.written = records.len();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_restarted_referee_leaves_the_trials_of_its_last_life_in_place() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("day1").join("b.trials.jsonl");
        let mut first = TrialFile::create(Some(&path), 0).unwrap();
        first.append(&[1, 2]).unwrap();
        first.append(&[1, 2, 3]).unwrap();
        let mut second = TrialFile::create(Some(&path), 1).unwrap();
        second.append(&[7]).unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "1\n2\n3\n");
        let part = dir.path().join("day1").join("b.trials.part1.jsonl");
        assert_eq!(std::fs::read_to_string(part).unwrap(), "7\n");
    }
}
