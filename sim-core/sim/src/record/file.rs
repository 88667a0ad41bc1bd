//! Writing and reading recordings: MCAP files with one channel per service.
//!
//! (CommandMsg, StateMsg, metadata) => MCAP file => (CommandMsg, StateMsg, metadata).
//!
//! - Written without chunks: every message is its own record, appended to the file and
//!   flushed by the recorder every poll, so a file cut anywhere (the recorder killed, the
//!   disk full) still holds every message whose record ended before the cut, and
//!   [`read`] returns exactly those and says that the file is truncated. No compression
//!   either (no C library in the build); see docs/recording.md for the sizes.
//! - A recording stopped normally ends with the summary (schemas, channels, statistics)
//!   and the footer.
//! - [`read`] streams the file record by record (uncompressed chunks of other writers are
//!   read too) and refuses, with the reason, what it cannot read: not MCAP, compressed
//!   chunks, another message layout.

use super::schema::{self, COMMAND_FIELDS, STATE_FIELDS};
use mcap::records::{MessageHeader, Metadata, Record};
use sim_ipc::{CommandMsg, Message, StateMsg};
use std::collections::BTreeMap;
use std::fmt;
use std::fs::File;
use std::io::{BufReader, BufWriter, Read};
use std::path::{Path, PathBuf};

/// Schema name of the command channel.
pub const COMMAND_SCHEMA: &str = "sim_core/msg/CommandMsg";
/// Schema name of the state channel.
pub const STATE_SCHEMA: &str = "sim_core/msg/StateMsg";
/// Name of the metadata record written at the start.
pub const START_METADATA: &str = "sim_recording";
/// Name of the metadata record written when a recording is stopped normally.
pub const END_METADATA: &str = "sim_recording_end";

/// What went wrong with a recording file, and which one.
#[derive(Debug)]
pub enum RecordError {
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    Mcap {
        path: PathBuf,
        error: String,
    },
    /// Not an MCAP file, or one this build cannot read.
    Format {
        path: PathBuf,
        reason: String,
    },
    /// The message types of this build do not match the schema tables.
    Schema(String),
}

impl fmt::Display for RecordError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RecordError::Io { path, error } => write!(f, "{}: {error}", path.display()),
            RecordError::Mcap { path, error } => {
                write!(f, "{}: MCAP writer: {error}", path.display())
            }
            RecordError::Format { path, reason } => write!(f, "{}: {reason}", path.display()),
            RecordError::Schema(e) => write!(f, "recording schema: {e}"),
        }
    }
}

impl std::error::Error for RecordError {}

/// An open recording.
pub struct Writer {
    path: PathBuf,
    mcap: mcap::Writer<BufWriter<File>>,
    command_channel: u16,
    state_channel: u16,
    command_sequence: u32,
    state_sequence: u32,
    buf: Vec<u8>,
    /// Messages written per channel.
    pub commands: u64,
    pub states: u64,
}

impl Writer {
    /// Creates `path` with the two channels for `prefix` and `metadata` (the recorder's
    /// `sim_recording` record: model, variants, clocks).
    pub fn create(
        path: &Path,
        prefix: &str,
        metadata: &BTreeMap<String, String>,
    ) -> Result<Writer, RecordError> {
        schema::check_tables().map_err(RecordError::Schema)?;
        let mc = |error: mcap::McapError| RecordError::Mcap {
            path: path.to_owned(),
            error: error.to_string(),
        };
        let file = File::create(path).map_err(|error| RecordError::Io {
            path: path.to_owned(),
            error,
        })?;
        let opts = mcap::WriteOptions::new()
            .use_chunks(false)
            .compression(None)
            .profile("")
            .library(concat!(
                "sim-core ",
                env!("CARGO_PKG_VERSION"),
                " (mcap crate)"
            ));
        let mut w = opts
            .create(BufWriter::with_capacity(1 << 16, file))
            .map_err(mc)?;
        let layout = sim_ipc::LAYOUT_VERSION.to_string();
        let mut add = |schema_name: &str, type_name: &str, fields, topic: String| {
            let text = schema::ros2msg(type_name, fields);
            let sid = w.add_schema(schema_name, "ros2msg", text.as_bytes())?;
            let mut meta = BTreeMap::new();
            meta.insert("type_name".to_owned(), type_name.to_owned());
            meta.insert("layout_version".to_owned(), layout.clone());
            w.add_channel(sid, &topic, "cdr", &meta)
        };
        let command_channel = add(
            COMMAND_SCHEMA,
            CommandMsg::TYPE_NAME,
            COMMAND_FIELDS,
            sim_ipc::service_name(prefix, sim_ipc::ServiceKind::Command),
        )
        .map_err(mc)?;
        let state_channel = add(
            STATE_SCHEMA,
            StateMsg::TYPE_NAME,
            STATE_FIELDS,
            sim_ipc::service_name(prefix, sim_ipc::ServiceKind::State),
        )
        .map_err(mc)?;
        w.write_metadata(&Metadata {
            name: START_METADATA.to_owned(),
            metadata: metadata.clone(),
        })
        .map_err(mc)?;
        w.flush().map_err(mc)?;
        Ok(Writer {
            path: path.to_owned(),
            mcap: w,
            command_channel,
            state_channel,
            command_sequence: 0,
            state_sequence: 0,
            buf: Vec::with_capacity(size_of::<StateMsg>() + 4),
            commands: 0,
            states: 0,
        })
    }

    fn mcap_error(&self, error: mcap::McapError) -> RecordError {
        RecordError::Mcap {
            path: self.path.clone(),
            error: error.to_string(),
        }
    }

    fn write<T: Message>(
        &mut self,
        channel_id: u16,
        sequence: u32,
        msg: &T,
        log_time: u64,
        publish_time: u64,
    ) -> Result<(), RecordError> {
        schema::encode(msg, &mut self.buf);
        let header = MessageHeader {
            channel_id,
            sequence,
            log_time,
            publish_time,
        };
        self.mcap
            .write_to_known_channel(&header, &self.buf)
            .map_err(|e| self.mcap_error(e))
    }

    /// Appends a command; `log_time` and `publish_time` in ns (see docs/recording.md).
    pub fn command(
        &mut self,
        msg: &CommandMsg,
        log_time: u64,
        publish_time: u64,
    ) -> Result<(), RecordError> {
        self.command_sequence = self.command_sequence.wrapping_add(1);
        let (c, s) = (self.command_channel, self.command_sequence);
        self.write(c, s, msg, log_time, publish_time)?;
        self.commands += 1;
        Ok(())
    }

    /// Appends a state.
    pub fn state(
        &mut self,
        msg: &StateMsg,
        log_time: u64,
        publish_time: u64,
    ) -> Result<(), RecordError> {
        self.state_sequence = self.state_sequence.wrapping_add(1);
        let (c, s) = (self.state_channel, self.state_sequence);
        self.write(c, s, msg, log_time, publish_time)?;
        self.states += 1;
        Ok(())
    }

    /// Everything written so far reaches the file.
    pub fn flush(&mut self) -> Result<(), RecordError> {
        self.mcap.flush().map_err(|e| self.mcap_error(e))
    }

    /// Writes `end` as the `sim_recording_end` metadata, the summary and the footer.
    pub fn finish(mut self, end: &BTreeMap<String, String>) -> Result<u64, RecordError> {
        self.mcap
            .write_metadata(&Metadata {
                name: END_METADATA.to_owned(),
                metadata: end.clone(),
            })
            .map_err(|e| self.mcap_error(e))?;
        self.mcap.finish().map_err(|e| self.mcap_error(e))?;
        let path = self.path.clone();
        let mut inner = self.mcap.into_inner();
        std::io::Write::flush(&mut inner).map_err(|error| RecordError::Io {
            path: path.clone(),
            error,
        })?;
        let f = inner.into_inner().map_err(|e| RecordError::Io {
            path: path.clone(),
            error: e.into_error(),
        })?;
        f.sync_all().map_err(|error| RecordError::Io {
            path: path.clone(),
            error,
        })?;
        let len = f
            .metadata()
            .map_err(|error| RecordError::Io { path, error })?
            .len();
        Ok(len)
    }
}

/// A recording read back.
#[derive(Debug, Clone, Default)]
pub struct Recording {
    pub path: PathBuf,
    /// The `sim_recording` metadata (model, variants, prefix, clocks).
    pub metadata: BTreeMap<String, String>,
    /// The `sim_recording_end` metadata, when the recorder stopped normally.
    pub end: Option<BTreeMap<String, String>>,
    /// Commands in file order, with their log times.
    pub commands: Vec<(u64, CommandMsg)>,
    /// States in file order, with their log times.
    pub states: Vec<(u64, StateMsg)>,
    /// Why the file ends early, when it does (no footer: the recorder did not finish it).
    pub truncated: Option<String>,
    /// File size, bytes.
    pub bytes: u64,
}

impl Recording {
    /// The model path and variant choices the recorder was told.
    pub fn model_and_variants(&self) -> (Option<PathBuf>, Vec<(String, String)>) {
        let model = self.metadata.get("model").map(PathBuf::from);
        let variants = self
            .metadata
            .get("variants")
            .map(|v| parse_variants(v))
            .unwrap_or_default();
        (model, variants)
    }
}

/// `"a=b,c=d"` as pairs (empty string: none).
pub fn parse_variants(s: &str) -> Vec<(String, String)> {
    s.split(',')
        .filter_map(|p| p.split_once('='))
        .map(|(a, b)| (a.trim().to_owned(), b.trim().to_owned()))
        .filter(|(a, b)| !a.is_empty() && !b.is_empty())
        .collect()
}

/// Pairs as `"a=b,c=d"`.
pub fn format_variants(v: &[(String, String)]) -> String {
    v.iter()
        .map(|(s, n)| format!("{s}={n}"))
        .collect::<Vec<_>>()
        .join(",")
}

#[derive(Clone, Copy, PartialEq)]
enum Topic {
    Command,
    State,
    Other,
}

struct ReadState {
    channels: BTreeMap<u16, Topic>,
    rec: Recording,
}

impl ReadState {
    fn record(&mut self, r: Record<'_>, path: &Path) -> Result<bool, RecordError> {
        let bad = |reason: String| RecordError::Format {
            path: path.to_owned(),
            reason,
        };
        match r {
            Record::Channel(c) => {
                let t = if c.topic.ends_with("/command") {
                    Topic::Command
                } else if c.topic.ends_with("/state") {
                    Topic::State
                } else {
                    Topic::Other
                };
                self.channels.insert(c.id, t);
            }
            Record::Message { header, data } => match self.channels.get(&header.channel_id) {
                Some(Topic::Command) => {
                    let m = schema::decode::<CommandMsg>(&data)
                        .map_err(|e| bad(format!("command message {}: {e}", header.sequence)))?;
                    self.rec.commands.push((header.log_time, m));
                }
                Some(Topic::State) => {
                    let m = schema::decode::<StateMsg>(&data)
                        .map_err(|e| bad(format!("state message {}: {e}", header.sequence)))?;
                    self.rec.states.push((header.log_time, m));
                }
                Some(Topic::Other) => {}
                None => {
                    return Err(bad(format!(
                        "message on channel {} before its channel record",
                        header.channel_id
                    )));
                }
            },
            Record::Metadata(m) if m.name == START_METADATA => self.rec.metadata = m.metadata,
            Record::Metadata(m) if m.name == END_METADATA => self.rec.end = Some(m.metadata),
            Record::Chunk { header, data } => {
                if !header.compression.is_empty() {
                    return Err(bad(format!(
                        "a chunk compressed with '{}': this build reads uncompressed MCAP \
                         only (`mcap convert --compression none` decompresses)",
                        header.compression
                    )));
                }
                for inner in mcap::read::LinearReader::sans_magic(&data) {
                    let inner = inner.map_err(|e| bad(format!("inside a chunk: {e}")))?;
                    self.record(inner, path)?;
                }
            }
            Record::Footer(_) => return Ok(true),
            _ => {}
        }
        Ok(false)
    }
}

/// Reads a recording. A file that ends early (no footer, or a record cut short) is not an
/// error: every complete message before the cut is returned and `truncated` says where
/// the file ends.
pub fn read(path: &Path) -> Result<Recording, RecordError> {
    let io = |error: std::io::Error| RecordError::Io {
        path: path.to_owned(),
        error,
    };
    let bad = |reason: String| RecordError::Format {
        path: path.to_owned(),
        reason,
    };
    let file = File::open(path).map_err(io)?;
    let bytes = file.metadata().map_err(io)?.len();
    let mut r = BufReader::with_capacity(1 << 20, file);
    let mut magic = [0u8; 8];
    let got = read_full(&mut r, &mut magic).map_err(io)?;
    if got < 8 || magic != *mcap::MAGIC {
        return Err(bad(format!(
            "not an MCAP file ({} bytes, no MCAP magic at the start)",
            bytes
        )));
    }
    let mut st = ReadState {
        channels: BTreeMap::new(),
        rec: Recording {
            path: path.to_owned(),
            bytes,
            ..Recording::default()
        },
    };
    let mut at = 8u64;
    let mut body = Vec::new();
    loop {
        let mut head = [0u8; 9];
        let got = read_full(&mut r, &mut head).map_err(io)?;
        if got == 0 {
            st.rec.truncated = Some(format!(
                "the file ends after {at} bytes without a footer (the recorder did not finish \
                 it); {} commands and {} states read",
                st.rec.commands.len(),
                st.rec.states.len()
            ));
            break;
        }
        let len = u64::from_le_bytes(head[1..9].try_into().unwrap_or([0; 8]));
        if got < 9 || len > bytes.saturating_sub(at + 9) {
            st.rec.truncated = Some(format!(
                "the file is cut inside a record at byte {at} of {bytes}; {} commands and {} \
                 states read up to there",
                st.rec.commands.len(),
                st.rec.states.len()
            ));
            break;
        }
        body.resize(len as usize, 0);
        read_full(&mut r, &mut body).map_err(io)?;
        let record = mcap::read::parse_record(head[0], &body)
            .map_err(|e| bad(format!("record at byte {at}: {e}")))?;
        if st.record(record, path)? {
            break;
        }
        at += 9 + len;
    }
    Ok(st.rec)
}

fn read_full(r: &mut impl Read, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match r.read(&mut buf[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(n)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// What another writer (or `mcap recover`) makes: chunked, uncompressed, indexed.
    #[test]
    fn chunked_files_of_other_writers_read_too() {
        let path = std::env::temp_dir().join(format!("chunked_{}.mcap", std::process::id()));
        let file = File::create(&path).unwrap();
        let mut w = mcap::WriteOptions::new()
            .compression(None)
            .chunk_size(Some(20_000))
            .create(BufWriter::new(file))
            .unwrap();
        let text = schema::ros2msg(StateMsg::TYPE_NAME, STATE_FIELDS);
        let sid = w
            .add_schema(STATE_SCHEMA, "ros2msg", text.as_bytes())
            .unwrap();
        let ch = w
            .add_channel(sid, "x/state", "cdr", &BTreeMap::new())
            .unwrap();
        let mut buf = Vec::new();
        for k in 1..=10u64 {
            let mut s = StateMsg::new();
            s.seq = k;
            s.q[1] = k as f64 * 0.5;
            schema::encode(&s, &mut buf);
            let h = MessageHeader {
                channel_id: ch,
                sequence: k as u32,
                log_time: k,
                publish_time: k,
            };
            w.write_to_known_channel(&h, &buf).unwrap();
        }
        w.finish().unwrap();
        drop(w);
        let r = read(&path).unwrap();
        let _ = std::fs::remove_file(&path);
        assert!(r.truncated.is_none());
        assert_eq!(r.states.len(), 10);
        assert_eq!(r.states[9].1.q[1], 5.0);
        assert!(r.commands.is_empty() && r.metadata.is_empty());
    }
}
