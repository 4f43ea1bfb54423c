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

/// The longest record a recording may hold: the recorder's chunks are 4 MiB and its largest message a
/// camera frame. A longer length field is damage, refused before anything that size is allocated.
pub const MAX_RECORD_BYTES: usize = 64 << 20;

/// Calls `each` for every message of the recording in file order. Returns a description of the damaged
/// tail if the file ends inside a record (an unfinished recording), `None` if it is intact.
pub fn read_messages(
    path: &Path,
    mut each: impl FnMut(RecordedMessage),
) -> Result<Option<String>, RecorderError> {
    let io = |cause| RecorderError::Io {
        path: path.display().to_string(),
        cause,
    };
    let mut file = std::fs::File::open(path).map_err(io)?;
    let mut magic = Vec::with_capacity(8);
    std::io::Read::read_to_end(&mut std::io::Read::take(&mut file, 8), &mut magic).map_err(io)?;
    if magic != mcap::MAGIC {
        let found = if magic.is_empty() {
            "it is empty".to_string()
        } else {
            format!("it begins with {magic:02x?}")
        };
        return Err(RecorderError::Content(format!(
            "{}: not an MCAP recording ({found}; an MCAP file begins with \\x89MCAP0\\r\\n)",
            path.display()
        )));
    }
    std::io::Seek::rewind(&mut file).map_err(io)?;
    let options = LinearReaderOptions::default()
        .with_skip_end_magic(true)
        .with_record_length_limit(MAX_RECORD_BYTES);
    let (mut read, mut last) = (0usize, None::<(String, u64)>);
    for m in mcap::io::MessageReader::new_with_options(
        std::io::BufReader::with_capacity(1 << 20, file),
        options,
    ) {
        match m {
            Ok(m) => {
                let message = decode_any(&m.data).map_err(|e| {
                    RecorderError::Content(format!(
                        "{}: an undecodable message on {} (logged at {} ns): {e}",
                        path.display(),
                        m.channel.topic,
                        m.log_time
                    ))
                })?;
                read += 1;
                last = Some((m.channel.topic.clone(), m.log_time));
                each(RecordedMessage {
                    key: m.channel.topic.clone(),
                    log_time_ns: m.log_time,
                    message,
                });
            }
            Err(e) => {
                let after = match &last {
                    Some((topic, t)) => format!(
                        "after {read} readable messages, the last on {topic} logged at {t} ns"
                    ),
                    None => "before its first message".into(),
                };
                return Ok(Some(format!("it ends {after}: {e}")));
            }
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

/// Writes message `n` of a test recording: a small message, its sequence and sample `n`.
#[cfg(test)]
pub(crate) fn write_test_message(sink: &mut crate::McapSink, n: u64) {
    use aibmi_proto::{Header, Kind, PROTOCOL_VERSION, Resume};
    let header = Header {
        version: PROTOCOL_VERSION,
        kind: Kind::Resume,
        sample_index: n,
        wall_time_ns: 1000 + n,
        seq: n,
        epoch: 0,
    };
    let body = Resume {
        host: "display-pc".into(),
        ahead_samples: n,
    };
    let bytes = aibmi_proto::encode(&header, &body).unwrap();
    sink.write("aibmi/s/control/resume", &header, &bytes)
        .unwrap();
}

#[cfg(test)]
mod tests {
    use super::*;

    fn recording(dir: &Path, messages: u64) -> std::path::PathBuf {
        let path = dir.join("block.mcap");
        let mut sink = crate::McapSink::create(&path).unwrap();
        for n in 0..messages {
            write_test_message(&mut sink, n);
        }
        sink.finish().unwrap();
        path
    }

    #[test]
    fn a_truncated_recording_gives_what_is_readable_and_says_where_it_ends() {
        let dir = tempfile::tempdir().unwrap();
        let path = recording(dir.path(), 200);
        let whole = std::fs::read(&path).unwrap();
        assert_eq!(read_messages(&path, |_| {}).unwrap(), None);
        // the recorder killed: no summary, no footer, a chunk cut
        std::fs::write(&path, &whole[..whole.len() / 2]).unwrap();
        let mut seen = 0;
        let tail = read_messages(&path, |_| seen += 1)
            .unwrap()
            .expect("a damaged tail");
        assert!(tail.starts_with("it ends "), "{tail}");
        assert!(
            tail.contains(&format!("after {seen} readable messages"))
                || tail.contains("before its first"),
            "{tail}"
        );
        let tails = read_recording(&path, |_| {}).unwrap();
        assert!(
            tails[0].starts_with(&format!("{}: it ends", path.display())),
            "{tails:?}"
        );

        let png = dir.path().join("frame.mcap");
        std::fs::write(&png, b"\x89PNG\r\n\x1a\n....").unwrap();
        let e = read_messages(&png, |_| {}).unwrap_err().to_string();
        assert!(e.contains("frame.mcap: not an MCAP recording"), "{e}");
        std::fs::write(&png, b"").unwrap();
        let e = read_messages(&png, |_| {}).unwrap_err().to_string();
        assert!(e.contains("it is empty"), "{e}");
    }
}
