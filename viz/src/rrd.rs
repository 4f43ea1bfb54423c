//! Reading a `.rrd` back: which recordings and entities it holds, and how many rows each entity has.
//! A file may hold several recordings one after the other (a session writes one per block).

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use rerun::external::re_log_encoding::DecoderApp;
use rerun::log::{Chunk, LogMsg};

use crate::target::VizError;

/// What a `.rrd` file holds.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RrdSummary {
    /// Recording ids.
    pub recordings: BTreeSet<String>,
    /// Rows per entity path (without the leading `/`; rerun's own `__properties` left out).
    pub entities: BTreeMap<String, u64>,
}

impl RrdSummary {
    /// Rows logged to `entity` (0 if absent).
    pub fn rows(&self, entity: &str) -> u64 {
        self.entities.get(entity).copied().unwrap_or(0)
    }
}

/// Appends the recording in `part` to `file` (truncating `file` first when `start`), then removes
/// `part`: a session's `.rrd` holds its blocks' recordings one after the other.
pub fn append(part: &Path, file: &Path, start: bool) -> Result<(), VizError> {
    let err = |path: &Path, e: std::io::Error| VizError::File {
        path: path.to_owned(),
        message: e.to_string(),
    };
    if let Some(dir) = file.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| err(dir, e))?;
    }
    let mut out = std::fs::OpenOptions::new()
        .create(true)
        .write(true)
        .append(!start)
        .truncate(start)
        .open(file)
        .map_err(|e| err(file, e))?;
    let mut input = std::fs::File::open(part).map_err(|e| err(part, e))?;
    std::io::copy(&mut input, &mut out).map_err(|e| err(file, e))?;
    out.sync_all().map_err(|e| err(file, e))?;
    std::fs::remove_file(part).map_err(|e| err(part, e))
}

/// Reads `path`.
pub fn summarize(path: &Path) -> Result<RrdSummary, VizError> {
    let err = |message: String| VizError::File {
        path: path.to_owned(),
        message,
    };
    let file = std::fs::File::open(path).map_err(|e| err(e.to_string()))?;
    let decoder =
        DecoderApp::decode_eager(std::io::BufReader::new(file)).map_err(|e| err(e.to_string()))?;
    let mut summary = RrdSummary::default();
    for msg in decoder {
        let msg = msg.map_err(|e| err(e.to_string()))?;
        if let LogMsg::ArrowMsg(store, arrow) = msg {
            if store.kind() != rerun::StoreKind::Recording {
                continue;
            }
            summary.recordings.insert(store.recording_id().to_string());
            let chunk = Chunk::from_arrow_msg(&arrow).map_err(|e| err(e.to_string()))?;
            let entity = chunk.entity_path().to_string();
            let entity = entity.trim_start_matches('/');
            if entity.starts_with("__") {
                continue;
            }
            *summary.entities.entry(entity.to_owned()).or_default() += chunk.num_rows() as u64;
        }
    }
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::screen::ScreenTracker;
    use crate::{RerunTarget, VizLogger, paths};
    use aibmi_proto::{TaskState, task_kind};

    fn log_block(path: &Path, recording: &str, ticks: u64) {
        let rec = RerunTarget::Save {
            path: path.to_owned(),
        }
        .open(recording)
        .unwrap();
        let mut logger = VizLogger::new(rec, 0.5);
        let mut screen = ScreenTracker::new(40, 1000.0);
        for i in 0..ticks {
            let s = TaskState {
                end_sample: 1000 + 50 * i,
                task: task_kind::CENTER_OUT,
                trial: (i / 10) as u32,
                cursor: [0.01 * (i % 10) as f64, 0.0].into(),
                target: Some([0.7, 0.0].into()),
                target_diameter: 0.6,
                avoid: Vec::new(),
                prompted: None,
                rest: false,
                adapt: false,
                trial_end: i % 10 == 9,
                sync: false,
                done: false,
            };
            logger.frame(&screen.update(&s).unwrap());
        }
        logger.flush();
        assert_eq!(logger.failures(), 0);
    }

    #[test]
    fn a_saved_view_reads_back_and_blocks_join_into_one_file() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b, joined) = (
            dir.path().join("a.rrd"),
            dir.path().join("b.rrd"),
            dir.path().join("session.rrd"),
        );
        log_block(&a, "block-a", 30);
        log_block(&b, "block-b", 20);
        let one = summarize(&a).unwrap();
        assert_eq!(one.rows(paths::CURSOR), 30);
        assert_eq!(one.rows(paths::TARGET), 30);
        // no velocity on the first tick of each of the 3 trials
        assert_eq!(one.rows(paths::VELOCITY_BLENDED), 27);
        assert_eq!(one.rows(paths::SCREEN_BOUNDS), 1);
        // block start + 3 targets + 3 trial ends
        assert_eq!(one.rows(paths::EVENTS), 7);
        append(&a, &joined, true).unwrap();
        append(&b, &joined, false).unwrap();
        assert!(!a.exists() && !b.exists());
        let both = summarize(&joined).unwrap();
        assert_eq!(
            both.recordings
                .iter()
                .map(String::as_str)
                .collect::<Vec<_>>(),
            ["block-a", "block-b"]
        );
        assert_eq!(both.rows(paths::CURSOR), 50);
        assert!(summarize(&dir.path().join("missing.rrd")).is_err());
        std::fs::write(dir.path().join("junk.rrd"), b"not a recording").unwrap();
        assert!(summarize(&dir.path().join("junk.rrd")).is_err());
    }
}
