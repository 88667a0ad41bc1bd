//! `sim record`: subscribes to `{prefix}/command` and `{prefix}/state` (and, in the writing
//! thread, `{prefix}/terrain` and `{prefix}/snapshot`) and writes every message it receives
//! to an MCAP file ([`super::file::Writer`]).
//!
//! Two threads: the receiving one (pinned with `--core`, `SCHED_FIFO` with `--priority`)
//! only drains the queues and hands each message to the writing one (unpinned,
//! `SCHED_OTHER`), which encodes, compresses and writes; so a chunk being compressed never
//! keeps the receiver from its queues. The handover is a lock-free queue allocated once
//! (`crossbeam_queue::ArrayQueue` of [`HANDOVER`] messages by value): the receiver takes no
//! lock and calls no allocator that the writer, preempted on a busy machine, could hold.
//!
//! Lifecycle: open the services and the file -> poll every `poll_us` (drain both queues,
//! hand over; close the open chunk every [`FLUSH_MS`]) -> on SIGINT/SIGTERM or after
//! `--seconds`: one last drain, the end metadata, the summary and the footer. So a stopped
//! recording holds everything received, and a killed one everything up to its last closed
//! chunk (at most [`FLUSH_MS`] or one chunk of [`super::file::CHUNK_BYTES`] earlier).
//!
//! The state queue holds `STATE_QOS.subscriber_max_buffer_size` (16) states, 16 ms at
//! 1 kHz: a recorder that is not scheduled for longer loses the oldest ones. It counts them
//! (gaps in `seq`) and says so; `--core` (the solver's core) and `--priority` (SCHED_FIFO
//! below the solver's) keep it scheduled on a busy machine, see docs/recording.md.

use super::file::{RecordError, Writer, format_variants};
use crossbeam_queue::ArrayQueue;
use sim_ipc::iceoryx2::port::ReceiveError;
use sim_ipc::rt::{self, RtConfig, monotonic_ns};
use sim_ipc::signals::{self, SignalError};
use sim_ipc::{self as ipc, IpcError, Message};
use sim_ipc::{CommandMsg, StateMsg};
use std::collections::BTreeMap;
use std::fmt;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// The open chunk is closed (compressed and written) at least this often, ms: what a
/// killed recorder can lose at most.
pub const FLUSH_MS: u64 = 500;

/// Why `sim record` could not record, or stopped.
#[derive(Debug)]
pub enum RecorderError {
    Signals(SignalError),
    /// `--poll-us` outside 1..=16000.
    PollPeriod(u64),
    /// The `--model` path does not resolve.
    Model {
        path: PathBuf,
        error: std::io::Error,
    },
    Ipc(IpcError),
    /// Receiving from a service failed (`service`: "command" or "state").
    Receive {
        service: &'static str,
        error: ReceiveError,
    },
    /// The recording file.
    File(RecordError),
}

impl fmt::Display for RecorderError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RecorderError::Signals(e) => write!(f, "{e}"),
            RecorderError::PollPeriod(p) => write!(
                f,
                "--poll-us {p}: must be 1..=16000 (the state queue holds 16 ms at 1 kHz)"
            ),
            RecorderError::Model { path, error } => {
                write!(f, "--model {}: {error}", path.display())
            }
            RecorderError::Ipc(e) => write!(f, "{e}"),
            RecorderError::Receive { service, error } => write!(f, "{service}: {error:?}"),
            RecorderError::File(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for RecorderError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            RecorderError::Signals(e) => Some(e),
            RecorderError::Model { error, .. } => Some(error),
            RecorderError::Ipc(e) => Some(e),
            RecorderError::File(e) => Some(e),
            RecorderError::PollPeriod(_) | RecorderError::Receive { .. } => None,
        }
    }
}

impl From<SignalError> for RecorderError {
    fn from(e: SignalError) -> Self {
        RecorderError::Signals(e)
    }
}

impl From<IpcError> for RecorderError {
    fn from(e: IpcError) -> Self {
        RecorderError::Ipc(e)
    }
}

impl From<RecordError> for RecorderError {
    fn from(e: RecordError) -> Self {
        RecorderError::File(e)
    }
}

/// What `sim record` is asked to do.
#[derive(Debug, Clone)]
pub struct RecordConfig {
    pub prefix: String,
    pub out: PathBuf,
    /// The model and variants the solver runs (written to the file for `sim replay`).
    pub model: PathBuf,
    pub variants: Vec<(String, String)>,
    /// Stop after this many seconds (wall clock).
    pub seconds: Option<f64>,
    /// Pin the recorder to this core.
    pub core: Option<usize>,
    /// `SCHED_FIFO` priority; `None` stays `SCHED_OTHER`.
    pub priority: Option<i32>,
    /// Poll period, µs.
    pub poll_us: u64,
    pub quiet: bool,
}

impl Default for RecordConfig {
    fn default() -> Self {
        RecordConfig {
            prefix: ipc::DEFAULT_PREFIX.to_owned(),
            out: PathBuf::from("recording.mcap"),
            model: sim_physics::load::default_model(),
            variants: Vec::new(),
            seconds: None,
            core: None,
            priority: None,
            poll_us: 1000,
            quiet: false,
        }
    }
}

/// What the recorder wrote.
#[derive(Debug, Clone, Default)]
pub struct RecordSummary {
    pub commands: u64,
    pub states: u64,
    /// Full state snapshots written.
    pub snapshots: u64,
    /// States never received (gaps in the state `seq`).
    pub states_lost: u64,
    /// Commands never received (gaps in the command `seq` of one publisher).
    pub commands_lost: u64,
    pub bytes: u64,
    pub stopped_by: String,
}

/// `CLOCK_REALTIME - CLOCK_MONOTONIC`, ns: added to the message stamps to get log times
/// since the Unix epoch (what Foxglove shows).
pub(crate) fn realtime_offset_ns() -> i128 {
    let real = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as i128);
    real - monotonic_ns() as i128
}

/// What the receiving thread hands to the writing one. By value, states too: the queue's
/// slots are allocated once, so handing over allocates nothing.
#[allow(clippy::large_enum_variant)]
enum Item {
    Command(CommandMsg, u64, u64),
    State(StateMsg, u64, u64),
    /// Close the open chunk.
    Flush,
}

/// Messages in flight between the threads at most (~2 s of states, 14 MB allocated once):
/// the receiver waits when the writer is that far behind.
const HANDOVER: usize = 2048;

/// The handover and the receiver's "no more" flag.
struct Handover {
    queue: ArrayQueue<Item>,
    done: AtomicBool,
}

/// How often the writing thread reads the terrain service, ms; a changed bed (the trench)
/// is written as a SceneUpdate of the bed at most this often.
pub const BED_EVERY_MS: u64 = 1000;

/// The terrain service as the writing thread follows it (its own node: the receiver's
/// ports stay in the receiving thread); `sim foxglove` follows it the same way.
pub(crate) struct Terrain {
    _node: sim_ipc::iceoryx2::node::Node<sim_ipc::Ipc>,
    _service: sim_ipc::PubSub<sim_ipc::TerrainMsg>,
    subscriber:
        sim_ipc::iceoryx2::port::subscriber::Subscriber<sim_ipc::Ipc, sim_ipc::TerrainMsg, ()>,
    view: sim_ipc::terrain::TerrainView,
    written: u64,
    at: u64,
}

impl Terrain {
    pub(crate) fn open(prefix: &str, node_name: &str) -> Result<Terrain, IpcError> {
        let node = ipc::node(node_name)?;
        let service = ipc::open_terrain(&node, prefix)?;
        let subscriber = ipc::subscriber(&service, None)?;
        Ok(Terrain {
            _node: node,
            _service: service,
            subscriber,
            view: sim_ipc::terrain::TerrainView::new(),
            written: 0,
            at: 0,
        })
    }

    /// The messages waiting; every [`BED_EVERY_MS`], the bed to `write` when it is complete
    /// and changed since it was last written.
    pub(crate) fn poll<E>(
        &mut self,
        mut write: impl FnMut(&super::foxglove::Bed<'_>) -> Result<(), E>,
    ) -> Result<(), E> {
        if let Err(e) = sim_ipc::terrain::receive_into(&self.subscriber, &mut self.view) {
            tracing::warn!("terrain: {e}");
        }
        let now = monotonic_ns();
        if now.saturating_sub(self.at) < BED_EVERY_MS * 1_000_000 {
            return Ok(());
        }
        self.at = now;
        let v = &self.view;
        if let Some(g) = v.grid
            && v.complete_once
            && v.revision != self.written
            && v.heights.len() == g.cells()
        {
            write(&super::foxglove::Bed {
                nx: g.nx,
                ny: g.ny,
                dx: g.dx,
                dy: g.dy,
                origin: g.origin,
                heights: &v.heights,
            })?;
            self.written = v.revision;
        }
        Ok(())
    }
}

/// The snapshot service as the writing thread follows it (its own node, like the
/// terrain's): every snapshot received goes to the `snapshot` channel, by the bytes.
struct Snapshots {
    _node: sim_ipc::iceoryx2::node::Node<sim_ipc::Ipc>,
    _service: sim_ipc::SnapshotService,
    subscriber: sim_ipc::iceoryx2::port::subscriber::Subscriber<sim_ipc::Ipc, [u8], ()>,
    offset_ns: i128,
}

impl Snapshots {
    fn open(prefix: &str, offset_ns: i128) -> Result<Snapshots, IpcError> {
        let node = ipc::node("sim_recorder_snapshot")?;
        let service = ipc::open_snapshot(&node, prefix)?;
        let subscriber = ipc::snapshot_subscriber(&service)?;
        Ok(Snapshots {
            _node: node,
            _service: service,
            subscriber,
            offset_ns,
        })
    }

    fn poll(&mut self, w: &mut Writer) -> Result<(), RecordError> {
        loop {
            match self.subscriber.receive() {
                Ok(Some(s)) => {
                    let t = (monotonic_ns() as i128 + self.offset_ns).max(0) as u64;
                    w.snapshot(s.payload(), t, t)?;
                }
                Ok(None) => return Ok(()),
                Err(e) => {
                    tracing::warn!("sim record: snapshot: {e:?}");
                    return Ok(());
                }
            }
        }
    }
}

/// The writing thread: every item into `w` until the receiver is done and the queue empty;
/// the terrain's bed now and then, the snapshots as they come.
fn write_items(
    mut w: Writer,
    h: &Handover,
    mut terrain: Option<Terrain>,
    mut snapshots: Option<Snapshots>,
) -> Result<Writer, RecordError> {
    loop {
        if let Some(t) = terrain.as_mut() {
            t.poll(|b| w.bed(b))?;
        }
        if let Some(s) = snapshots.as_mut() {
            s.poll(&mut w)?;
        }
        // Read before the pops: an item pushed before `done` was set is popped after.
        let done = h.done.load(Ordering::Acquire);
        let mut any = false;
        while let Some(item) = h.queue.pop() {
            any = true;
            match item {
                Item::Command(m, log, publish) => w.command(&m, log, publish)?,
                Item::State(m, log, publish) => w.state(&m, log, publish)?,
                Item::Flush => w.flush()?,
            }
        }
        if done && !any {
            return Ok(w);
        }
        if !any {
            std::thread::sleep(Duration::from_millis(1));
        }
    }
}

impl Handover {
    /// Hands `item` over, waiting while the queue is full; `false` when the writer has
    /// stopped (on an error, returned by its join).
    fn push(
        &self,
        mut item: Item,
        writer: &std::thread::JoinHandle<Result<Writer, RecordError>>,
    ) -> bool {
        loop {
            match self.queue.push(item) {
                Ok(()) => return true,
                Err(back) => {
                    if writer.is_finished() {
                        return false;
                    }
                    item = back;
                    std::thread::sleep(Duration::from_micros(200));
                }
            }
        }
    }
}

/// Records until SIGINT/SIGTERM or the end of `seconds`.
pub fn run(cfg: &RecordConfig) -> Result<RecordSummary, RecorderError> {
    signals::install()?;
    if cfg.poll_us == 0 || cfg.poll_us > 16_000 {
        return Err(RecorderError::PollPeriod(cfg.poll_us));
    }
    let model = std::fs::canonicalize(&cfg.model).map_err(|error| RecorderError::Model {
        path: cfg.model.clone(),
        error,
    })?;
    let node = ipc::node("sim_recorder")?;
    let command_service = ipc::open_command(&node, &cfg.prefix)?;
    let state_service = ipc::open_state(&node, &cfg.prefix)?;
    let commands = ipc::subscriber(&command_service, None)?;
    let states = ipc::subscriber(&state_service, None)?;

    let offset = realtime_offset_ns();
    let log_time = |stamp: u64| (stamp as i128 + offset).max(0) as u64;
    let mut meta = BTreeMap::new();
    meta.insert("model".to_owned(), model.display().to_string());
    meta.insert("variants".to_owned(), format_variants(&cfg.variants));
    meta.insert("prefix".to_owned(), cfg.prefix.clone());
    meta.insert("layout_version".to_owned(), ipc::LAYOUT_VERSION.to_string());
    meta.insert("realtime_minus_monotonic_ns".to_owned(), offset.to_string());
    meta.insert(
        "recorder".to_owned(),
        concat!("sim record ", env!("CARGO_PKG_VERSION")).to_owned(),
    );
    let mut w = Writer::create(&cfg.out, &cfg.prefix, &meta)?;
    // The Foxglove channels need the model's names and shapes: without the model (it does
    // not load) the services are recorded all the same.
    match sim_session::load_model(&model, &cfg.variants) {
        Ok(m) => w.add_foxglove(&cfg.prefix, super::foxglove::Names::new(&m))?,
        Err(e) => tracing::warn!(
            "sim record: no Foxglove channels (tf, scene, signals): the model does not load: {e}"
        ),
    }
    // Spawned before this thread is pinned and made SCHED_FIFO: the writer inherits
    // neither.
    let handover = Arc::new(Handover {
        queue: ArrayQueue::new(HANDOVER),
        done: AtomicBool::new(false),
    });
    let h = Arc::clone(&handover);
    let prefix = cfg.prefix.clone();
    let writer = std::thread::Builder::new()
        .name("sim_record_writer".to_owned())
        .spawn(move || {
            // The trench in Foxglove's 3D panel: the bed as the solver publishes it.
            let terrain = match Terrain::open(&prefix, "sim_recorder_terrain") {
                Ok(t) => Some(t),
                Err(e) => {
                    tracing::warn!("sim record: no terrain updates in the scene: {e}");
                    None
                }
            };
            let snapshots = match Snapshots::open(&prefix, offset) {
                Ok(s) => Some(s),
                Err(e) => {
                    tracing::warn!("sim record: no state snapshots (sim replay --at): {e}");
                    None
                }
            };
            write_items(w, &h, terrain, snapshots)
        })
        .map_err(|error| RecordError::Io {
            path: cfg.out.clone(),
            error,
        })?;
    let out = cfg.out.clone();
    let join = move |writer: std::thread::JoinHandle<Result<Writer, RecordError>>| {
        writer.join().unwrap_or_else(|_| {
            Err(RecordError::Mcap {
                path: out,
                error: "the writing thread panicked".to_owned(),
            })
        })
    };

    let report = rt::setup_current_thread(&RtConfig {
        core: cfg.core,
        lock_memory: false,
        prefault_stack_bytes: 0,
        fifo_priority: cfg.priority,
    });
    let warnings = report.warnings();
    if !warnings.is_empty() {
        tracing::warn!("sim record: {}", warnings.join("; "));
    }
    if !cfg.quiet {
        crate::outln!(
            "sim record: recording '{}/{{command,state}}' to {}",
            cfg.prefix.trim_end_matches('/'),
            cfg.out.display()
        );
    }
    let mut sum = RecordSummary::default();
    let mut last_state_seq: Option<u64> = None;
    let mut last_command_seq: Option<u64> = None;
    let start = monotonic_ns();
    let mut flushed = start;
    let end = cfg
        .seconds
        .map_or(u64::MAX, |s| start.saturating_add((s * 1e9) as u64));
    loop {
        // Decided before the drain, so the last drain runs after the stop was asked for.
        let stop = signals::stop_requested() || monotonic_ns() >= end;
        let mut wrote = false;
        while let Some(c) = commands.receive().map_err(|error| RecorderError::Receive {
            service: "command",
            error,
        })? {
            let m = *c.payload();
            drop(c);
            if m.layout_matches() {
                if let Some(p) = last_command_seq
                    && m.seq > p
                {
                    sum.commands_lost += m.seq - p - 1;
                }
                last_command_seq = Some(m.seq);
            }
            let now = monotonic_ns();
            let item = Item::Command(m, log_time(m.send_time_ns.max(1)), log_time(now));
            if !handover.push(item, &writer) {
                return Err(join(writer).err().map_or(
                    RecorderError::File(RecordError::Mcap {
                        path: cfg.out.clone(),
                        error: "the writing thread stopped".to_owned(),
                    }),
                    RecorderError::File,
                ));
            }
            wrote = true;
        }
        while let Some(s) = states.receive().map_err(|error| RecorderError::Receive {
            service: "state",
            error,
        })? {
            let m = *s.payload();
            drop(s);
            if let Some(p) = last_state_seq
                && m.seq > p
            {
                sum.states_lost += m.seq - p - 1;
            }
            last_state_seq = Some(m.seq);
            let (stamp, now) = (m.stamp_ns.max(1), monotonic_ns());
            if !handover.push(Item::State(m, log_time(stamp), log_time(now)), &writer) {
                return Err(join(writer).err().map_or(
                    RecorderError::File(RecordError::Mcap {
                        path: cfg.out.clone(),
                        error: "the writing thread stopped".to_owned(),
                    }),
                    RecorderError::File,
                ));
            }
            wrote = true;
        }
        let now = monotonic_ns();
        if wrote && now.saturating_sub(flushed) >= FLUSH_MS * 1_000_000 {
            // A failed send: the writer stopped on an error, reported by the join below.
            let _ = handover.push(Item::Flush, &writer);
            flushed = now;
        }
        if stop {
            break;
        }
        std::thread::sleep(Duration::from_micros(cfg.poll_us));
    }
    handover.done.store(true, Ordering::Release);
    let w = join(writer)?;
    sum.commands = w.commands;
    sum.states = w.states;
    sum.snapshots = w.snapshots;
    sum.stopped_by = match signals::received() {
        Some(s) => signals::name(s),
        None => "the end of --seconds".to_owned(),
    };
    let mut end_meta = BTreeMap::new();
    end_meta.insert("commands".to_owned(), sum.commands.to_string());
    end_meta.insert("states".to_owned(), sum.states.to_string());
    end_meta.insert("snapshots".to_owned(), sum.snapshots.to_string());
    end_meta.insert("states_lost".to_owned(), sum.states_lost.to_string());
    end_meta.insert("commands_lost".to_owned(), sum.commands_lost.to_string());
    end_meta.insert("stopped_by".to_owned(), sum.stopped_by.clone());
    sum.bytes = w.finish(&end_meta)?;
    drop((commands, states, command_service, state_service, node));
    Ok(sum)
}

/// The summary line `sim record` prints at the end.
pub fn summary_line(cfg: &RecordConfig, s: &RecordSummary) -> String {
    format!(
        "sim record: stopped by {}: {} commands, {} states, {} snapshots written to {} \
         ({:.1} MB); lost before receipt: {} states, {} commands",
        s.stopped_by,
        s.commands,
        s.states,
        s.snapshots,
        cfg.out.display(),
        s.bytes as f64 / 1e6,
        s.states_lost,
        s.commands_lost
    )
}
