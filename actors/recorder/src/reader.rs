//! Reading a recording back, finished or not (a crashed recorder leaves no footer).

use crate::RecorderError;
use aibmi_proto::{AnyMessage, Envelope, decode_any};
use mcap::sans_io::LinearReaderOptions;
use std::path::Path;

/// One message of a recording.
#[derive(Debug, Clone)]
pub struct RecordedMessage {
    /// The key it was published on.
    pub key: String,
    /// Receive time at the recorder, ns since the Unix epoch.
    pub log_time_ns: u64,
    /// The decoded message.
    pub message: Envelope<AnyMessage>,
}

/// Calls `each` for every message of the recording in file order. Returns a description of the damaged
/// tail if the file ends inside a record (an unfinished recording), `None` if it is intact.
pub fn read_messages(
    path: &Path,
    mut each: impl FnMut(RecordedMessage),
) -> Result<Option<String>, RecorderError> {
    let file = std::fs::File::open(path).map_err(|source| RecorderError::Io {
        path: path.display().to_string(),
        cause: source,
    })?;
    let options = LinearReaderOptions::default().with_skip_end_magic(true);
    for m in mcap::io::MessageReader::new_with_options(
        std::io::BufReader::with_capacity(1 << 20, file),
        options,
    ) {
        match m {
            Ok(m) => {
                let message = decode_any(&m.data).map_err(|e| {
                    RecorderError::Content(format!(
                        "undecodable message on {}: {e}",
                        m.channel.topic
                    ))
                })?;
                each(RecordedMessage {
                    key: m.channel.topic.clone(),
                    log_time_ns: m.log_time,
                    message,
                });
            }
            Err(e) => return Ok(Some(e.to_string())),
        }
    }
    Ok(None)
}

/// The files of one recording: the file itself, then the parts a restarted recorder wrote beside it
/// (`<stem>.part1.mcap`, `<stem>.part2.mcap`, ...), in order.
pub fn recording_parts(path: &Path) -> Vec<std::path::PathBuf> {
    let mut parts = vec![path.to_owned()];
    for n in 1.. {
        let part = aibmi_runtime::part_path(path, n);
        if !part.exists() {
            break;
        }
        parts.push(part);
    }
    parts
}

/// [`read_messages`] over every part of a recording, in order. Returns the damaged tails found, as
/// `file: description`.
pub fn read_recording(
    path: &Path,
    mut each: impl FnMut(RecordedMessage),
) -> Result<Vec<String>, RecorderError> {
    let mut tails = Vec::new();
    for part in recording_parts(path) {
        if let Some(t) = read_messages(&part, &mut each)? {
            tails.push(format!("{}: {t}", part.display()));
        }
    }
    Ok(tails)
}
