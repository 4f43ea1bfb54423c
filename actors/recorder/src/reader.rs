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
        source,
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
