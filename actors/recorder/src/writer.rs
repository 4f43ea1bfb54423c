//! Writing messages into an MCAP file: a channel per key, a schema per message kind.

use crate::RecorderError;
use aibmi_proto::{Header, Kind, schema};
use mcap::records::MessageHeader;
use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::{Instant, SystemTime, UNIX_EPOCH};

/// An open MCAP recording.
pub struct McapSink {
    path: PathBuf,
    writer: Option<mcap::Writer<BufWriter<File>>>,
    schemas: HashMap<Kind, u16>,
    channels: HashMap<String, u16>,
    messages: u64,
    dirty: bool,
    last_flush: Instant,
}

impl McapSink {
    /// Creates the file (its folder too). An existing file is never overwritten.
    pub fn create(path: &Path) -> Result<McapSink, RecorderError> {
        let io = |source| RecorderError::Io {
            path: path.display().to_string(),
            cause: source,
        };
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(io)?;
        }
        let file = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(path)
            .map_err(io)?;
        let writer = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Lz4))
            .chunk_size(Some(4 << 20))
            // append only: a chunk is compressed in memory and written whole, so that the file never
            // holds a placeholder header to be rewritten, for a crash or for a reader following it
            .disable_seeking(true)
            .profile("aibmi")
            .create(BufWriter::with_capacity(1 << 20, file))?;
        Ok(McapSink {
            path: path.to_owned(),
            writer: Some(writer),
            schemas: HashMap::new(),
            channels: HashMap::new(),
            messages: 0,
            dirty: false,
            last_flush: Instant::now(),
        })
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Messages written.
    pub fn messages(&self) -> u64 {
        self.messages
    }

    /// Writes one message as received on `key`.
    pub fn write(&mut self, key: &str, header: &Header, bytes: &[u8]) -> Result<(), RecorderError> {
        let writer = self
            .writer
            .as_mut()
            .ok_or_else(|| RecorderError::Content("recording already finished".into()))?;
        let schema_id = match self.schemas.get(&header.kind) {
            Some(id) => *id,
            None => {
                let id = writer.add_schema(
                    header.kind.schema_name(),
                    schema::ENCODING,
                    schema::describe(header.kind).as_bytes(),
                )?;
                self.schemas.insert(header.kind, id);
                id
            }
        };
        let channel_id = match self.channels.get(key) {
            Some(id) => *id,
            None => {
                let id = writer.add_channel(schema_id, key, schema::ENCODING, &BTreeMap::new())?;
                self.channels.insert(key.to_owned(), id);
                id
            }
        };
        let now = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map(|d| d.as_nanos() as u64)
            .unwrap_or(0);
        writer.write_to_known_channel(
            &MessageHeader {
                channel_id,
                sequence: header.seq as u32,
                log_time: now,
                publish_time: header.wall_time_ns,
            },
            bytes,
        )?;
        self.messages += 1;
        self.dirty = true;
        Ok(())
    }

    /// Flushes to the operating system if `every` has passed since the last flush and something is new.
    pub fn flush_if_due(&mut self, every: std::time::Duration) -> Result<bool, RecorderError> {
        if self.dirty && self.last_flush.elapsed() >= every {
            self.flush()?;
            return Ok(true);
        }
        Ok(false)
    }

    /// Closes the current chunk and writes it out: after this returns, a crash loses nothing written before.
    pub fn flush(&mut self) -> Result<(), RecorderError> {
        if let Some(w) = self.writer.as_mut() {
            w.flush()?;
        }
        self.dirty = false;
        self.last_flush = Instant::now();
        Ok(())
    }

    /// Writes the summary and footer and syncs the file to disk.
    pub fn finish(&mut self) -> Result<(), RecorderError> {
        if let Some(mut w) = self.writer.take() {
            w.finish()?;
            let file = w.into_inner().into_inner().map_err(|e| RecorderError::Io {
                path: self.path.display().to_string(),
                cause: e.into_error(),
            })?;
            file.sync_all().map_err(|source| RecorderError::Io {
                path: self.path.display().to_string(),
                cause: source,
            })?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::read_messages;
    use aibmi_proto::{RawChunk, encode};

    fn message(i: u64) -> (Header, Vec<u8>) {
        let h = Header {
            seq: i,
            ..Header::new(Kind::RawChunk, i * 10)
        };
        let body = RawChunk {
            first_sample: i * 10,
            n_channels: 2,
            samples: vec![i as f32; 20],
        };
        (h, encode(&h, &body).unwrap())
    }

    #[test]
    fn a_finished_file_reads_back_in_order() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.mcap");
        let mut sink = McapSink::create(&path).unwrap();
        for i in 0..100 {
            let (h, b) = message(i);
            sink.write("aibmi/t/eeg/raw", &h, &b).unwrap();
        }
        sink.finish().unwrap();
        let mut seen = Vec::new();
        let tail = read_messages(&path, |m| seen.push(m.message.header.sample_index)).unwrap();
        assert!(tail.is_none());
        assert_eq!(seen, (0..100).map(|i| i * 10).collect::<Vec<_>>());
        assert!(
            McapSink::create(&path).is_err(),
            "an existing recording was overwritten"
        );
    }

    #[test]
    fn an_unfinished_file_keeps_everything_flushed() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("crash.mcap");
        let mut sink = McapSink::create(&path).unwrap();
        for i in 0..50 {
            let (h, b) = message(i);
            sink.write("aibmi/t/eeg/raw", &h, &b).unwrap();
        }
        sink.flush().unwrap();
        for i in 50..60 {
            let (h, b) = message(i);
            sink.write("aibmi/t/eeg/raw", &h, &b).unwrap();
        }
        // a crash: no finish, no destructor
        std::mem::forget(sink);
        let mut n = 0;
        read_messages(&path, |_| n += 1).unwrap();
        assert!(n >= 50, "only {n} of the 50 flushed messages survived");
    }
}
