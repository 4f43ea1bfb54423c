//! Following a recording while it is written: each poll reads only what was appended since the last,
//! across the parts a restarted recorder starts, so that a watcher can say at any moment how much of
//! the session is readable from disk.

use crate::RecorderError;
use crate::reader::{MAX_RECORD_BYTES, RecordedMessage};
use aibmi_proto::decode_any;
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use std::collections::HashMap;
use std::io::Read;
use std::path::{Path, PathBuf};

/// How many part numbers past the current one a poll looks for the next part (a life that failed
/// before writing leaves its number unused).
const PART_LOOKAHEAD: u32 = 8;

/// One part being followed.
struct Part {
    path: PathBuf,
    number: u32,
    file: Option<std::fs::File>,
    reader: LinearReader,
    channels: HashMap<u16, String>,
}

impl Part {
    fn new(base: &Path, number: u32) -> Part {
        Part {
            path: aibmi_runtime::part_path(base, number),
            number,
            file: None,
            reader: LinearReader::new_with_options(
                LinearReaderOptions::default()
                    .with_skip_end_magic(true)
                    .with_record_length_limit(MAX_RECORD_BYTES),
            ),
            channels: HashMap::new(),
        }
    }

    /// Reads what was appended to this part, handing each complete message to `each`.
    fn drain(&mut self, each: &mut dyn FnMut(RecordedMessage)) -> Result<u64, RecorderError> {
        let io = |path: &Path, cause| RecorderError::Io {
            path: path.display().to_string(),
            cause,
        };
        if self.file.is_none() {
            match std::fs::File::open(&self.path) {
                Ok(f) => self.file = Some(f),
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(0),
                Err(e) => return Err(io(&self.path, e)),
            }
        }
        let mut read = 0;
        while let Some(event) = self.reader.next_event() {
            let event = event
                .map_err(|e| RecorderError::Content(format!("{}: {e}", self.path.display())))?;
            match event {
                LinearReadEvent::ReadRequest(n) => {
                    let file = self.file.as_mut().expect("opened above");
                    let buf = self.reader.insert(n.max(1 << 16));
                    let got = file.read(buf).map_err(|e| io(&self.path, e))?;
                    if got == 0 {
                        // the writer has not written more yet: the reader keeps its place
                        return Ok(read);
                    }
                    self.reader.notify_read(got);
                }
                LinearReadEvent::Record { data, opcode } => {
                    match mcap::parse_record(opcode, data).map_err(|e| {
                        RecorderError::Content(format!("{}: {e}", self.path.display()))
                    })? {
                        mcap::records::Record::Channel(c) => {
                            self.channels.insert(c.id, c.topic);
                        }
                        mcap::records::Record::Message { header, data } => {
                            let key = self.channels.get(&header.channel_id).ok_or_else(|| {
                                RecorderError::Content(format!(
                                    "{}: a message on channel {} before the channel",
                                    self.path.display(),
                                    header.channel_id
                                ))
                            })?;
                            let message = decode_any(&data).map_err(|e| {
                                RecorderError::Content(format!(
                                    "{}: an undecodable message on {key} (logged at {} ns): {e}",
                                    self.path.display(),
                                    header.log_time
                                ))
                            })?;
                            read += 1;
                            each(RecordedMessage {
                                key: key.clone(),
                                log_time_ns: header.log_time,
                                message,
                            });
                        }
                        _ => {}
                    }
                }
            }
        }
        Ok(read)
    }
}

/// A recording followed as it grows ([`LiveTail::poll`]).
pub struct LiveTail {
    base: PathBuf,
    part: Part,
    messages: u64,
    last_log_time_ns: Option<u64>,
}

impl LiveTail {
    /// Follows the recording at `path` (its first file; the parts beside it are followed in turn). The
    /// file need not exist yet.
    pub fn new(path: &Path) -> LiveTail {
        LiveTail {
            base: path.to_owned(),
            part: Part::new(path, 0),
            messages: 0,
            last_log_time_ns: None,
        }
    }

    /// Reads everything appended since the last poll, in this part and in the parts started since,
    /// handing each message to `each`; an error says which file is damaged and where.
    pub fn poll(&mut self, mut each: impl FnMut(RecordedMessage)) -> Result<(), RecorderError> {
        let mut last = self.last_log_time_ns;
        let mut note = |m: RecordedMessage| {
            last = Some(last.map_or(m.log_time_ns, |t: u64| t.max(m.log_time_ns)));
            each(m);
        };
        loop {
            self.messages += self.part.drain(&mut note)?;
            let next = (self.part.number + 1..=self.part.number + PART_LOOKAHEAD)
                .find(|&n| aibmi_runtime::part_path(&self.base, n).exists());
            let Some(n) = next else { break };
            // the old part's last bytes were written before the new life created its file
            self.messages += self.part.drain(&mut note)?;
            self.part = Part::new(&self.base, n);
        }
        self.last_log_time_ns = last;
        Ok(())
    }

    /// Messages read so far, over every part.
    pub fn messages(&self) -> u64 {
        self.messages
    }

    /// The latest receive time among the messages read so far (ns since the Unix epoch).
    pub fn last_log_time_ns(&self) -> Option<u64> {
        self.last_log_time_ns
    }

    /// The file being followed now.
    pub fn current_file(&self) -> &Path {
        &self.part.path
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reader::write_test_message as write;

    #[test]
    fn a_growing_recording_is_read_as_it_is_flushed_and_into_the_next_part() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("block.mcap");
        let mut tail = LiveTail::new(&path);
        let mut seen = Vec::new();
        tail.poll(|m| seen.push(m.message.header.seq)).unwrap();
        assert_eq!(tail.messages(), 0, "no file yet is nothing to read");

        let now = || {
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .unwrap()
                .as_nanos() as u64
        };
        let before = now();
        let mut sink = crate::McapSink::create(&path).unwrap();
        for n in 0..10 {
            write(&mut sink, n);
        }
        sink.flush().unwrap();
        tail.poll(|m| seen.push(m.message.header.seq)).unwrap();
        assert_eq!(seen, (0..10).collect::<Vec<_>>());
        for n in 10..25 {
            write(&mut sink, n);
        }
        tail.poll(|m| seen.push(m.message.header.seq)).unwrap();
        assert_eq!(seen.len(), 10, "nothing new is on disk before the flush");
        sink.flush().unwrap();
        tail.poll(|m| seen.push(m.message.header.seq)).unwrap();
        assert_eq!(seen, (0..25).collect::<Vec<_>>());
        // the sink logs each message at the time it wrote it
        let logged = tail.last_log_time_ns().unwrap();
        assert!(logged >= before && logged <= now(), "{before} <= {logged}");

        // a restarted recorder's part: the first file's unflushed tail is read first, then the part
        for n in 25..30 {
            write(&mut sink, n);
        }
        drop(sink);
        let mut part = crate::McapSink::create(&aibmi_runtime::part_path(&path, 1)).unwrap();
        for n in 30..33 {
            write(&mut part, n);
        }
        part.flush().unwrap();
        tail.poll(|m| seen.push(m.message.header.seq)).unwrap();
        assert_eq!(seen, (0..33).collect::<Vec<_>>());
        assert_eq!(tail.messages(), 33);
        assert!(tail.current_file().ends_with("block.part1.mcap"));
    }

    #[test]
    fn damage_in_a_followed_recording_names_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("block.mcap");
        let mut bytes = mcap::MAGIC.to_vec();
        // a record whose length field claims more than any record may hold
        bytes.push(0x05);
        bytes.extend_from_slice(&u64::MAX.to_le_bytes());
        std::fs::write(&path, bytes).unwrap();
        let e = LiveTail::new(&path).poll(|_| {}).unwrap_err().to_string();
        assert!(e.contains("block.mcap"), "{e}");
    }
}
