//! The solver process (`sim solver`): one real-time thread that steps the model and talks to
//! the other processes over iceoryx2, and helper threads for everything that may block.
//!
//! # Threads
//!
//! - **solver** (real-time): marks itself for [`sim_ipc::rt::RtAllocator`] (so what iceoryx2
//!   allocates for its ports and their connections is pool memory, and a connection torn
//!   down while looping returns pool blocks), creates its node and ports (iceoryx2's `ipc`
//!   ports are single-threaded), then pins itself, locks memory, prefaults its stack and the
//!   pool, asks for `SCHED_FIFO` (one warning per refusal, then it runs without) and loops.
//!   Its heap calls are counted from the first tick on. Each tick: wait for the absolute deadline
//!   (`clock_nanosleep(TIMER_ABSTIME)`, optional final spin) -> take a handed-over model, if
//!   any -> newest command without blocking, checked and counted, watchdog -> `step` (unless
//!   paused or faulted) -> seat motion -> loan a state sample, write it in place, send ->
//!   step time, lateness and overruns into the histograms -> diagnostics every
//!   `1/diagnostics_hz`. It never blocks on a consumer (safe overflow everywhere) and never
//!   drops anything it did not allocate: old models leave through [`Exchange`].
//! - **control**: serves `{prefix}/control` ([`super::control`]); loads models off the
//!   real-time thread.
//! - **main**: waits for SIGINT/SIGTERM or the end of the run, prints a numerical fault as a
//!   sentence naming the joint (`Data::fault_message`), then stops and joins the others and
//!   prints the summary. Dropping the nodes removes the services once no other process uses
//!   them.
//!
//! At start, the resources of crashed predecessors (nodes whose process is gone) are removed
//! (iceoryx2 dead-node cleanup), so a solver killed with SIGKILL can simply be started again.
//!
//! # One solver per prefix, its services its own
//!
//! - A solver that finds another process publishing `{prefix}/state` refuses to start, with a
//!   sentence naming the prefix and that process (node name, pid); the state service allows
//!   one publisher, so a second solver, or a process publishing fake states, cannot join.
//! - Every service is opened with exactly the documented settings; one that exists with
//!   other settings is refused with the settings that differ and who is attached.
//! - The main thread checks four times a second that the services on disk are still the
//!   ones the solver opened (iceoryx2 gives every created service a new id). When another
//!   process removed one (`force_remove_service`) or removed and created it again, the
//!   solver says so and opens its services again with a new node, so that new clients (a new
//!   `sim script`) reach it. The old service handles are never dropped (forgotten): dropping
//!   the last handle of a removed service would remove the files of its replacement, which
//!   have the same names. Clients still attached to a removed service must reconnect.

use sim_ipc::rt::exchange::Exchange;
use sim_ipc::rt::{
    self, HeapStats, OverrunPolicy, PeriodicTimer, RtConfig, RtReport, monotonic_ns,
};
use sim_ipc::signals::{self, SignalError};
use sim_ipc::{
    self as ipc, DiagnosticsMsg, Message, RT_FLAG_FIFO, RT_FLAG_MEMORY_LOCKED, RT_FLAG_OFFLINE,
    RT_FLAG_PINNED, RT_FLAG_STACK_PREFAULTED, SafetyState,
};
use sim_physics::data::MAX_CHANNELS;
use sim_physics::model::Model;
use sim_physics::step::Data;
use sim_session::command::CommandGate;
use sim_session::state::{StateInputs, fault_code, fill_state};
use sim_session::{LoadModelError, load_model};

pub use super::shared::{
    Current, Instance, LOOP_SERVICES, LoaderState, RATE_RANGE, SERVICE_CHECK_INTERVAL, Shared,
    fault_sentence, model_label,
};
use std::fmt;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

/// Why the solver could not start or stopped with an error.
#[derive(Debug)]
pub enum SolverError {
    Signals(SignalError),
    /// `--rate` outside [`RATE_RANGE`].
    Rate(f64),
    /// `--diagnostics-hz` not a positive number.
    DiagnosticsRate(f64),
    /// The model: the loader's error (file, line, column, element) or the state capacity.
    Model(LoadModelError),
    /// The solver thread's services and ports.
    Ipc(ipc::IpcError),
    /// The solver thread's periodic timer.
    Timer(rt::RtError),
    /// A thread could not be started (`what`: "solver", "control").
    Thread {
        what: &'static str,
        error: std::io::Error,
    },
    /// The solver thread did not report its set-up in time.
    StartTimeout,
    SolverPanicked,
    /// Another process removed the loop's services and they could not be opened again.
    Reopen(ipc::IpcError),
    /// `--snapshot-s` negative or not finite.
    SnapshotInterval(f64),
    /// The start snapshot does not fit the model or is corrupt.
    Snapshot(sim_physics::snapshot::SnapshotError),
}

impl fmt::Display for SolverError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SolverError::Signals(e) => write!(f, "{e}"),
            SolverError::Reopen(e) => write!(
                f,
                "cannot open the services again after another process removed them: {e}"
            ),
            SolverError::Rate(r) => write!(
                f,
                "--rate {r} is outside {}..={} Hz",
                RATE_RANGE.0, RATE_RANGE.1
            ),
            SolverError::DiagnosticsRate(r) => {
                write!(
                    f,
                    "the diagnostics and terrain rates must be > 0, found {r}"
                )
            }
            SolverError::Model(e) => write!(f, "{e}"),
            SolverError::Ipc(e) => write!(f, "{e}"),
            SolverError::Timer(e) => write!(f, "{e}"),
            SolverError::Thread { what, error } => {
                write!(f, "cannot start the {what} thread: {error}")
            }
            SolverError::StartTimeout => {
                write!(f, "the solver thread did not come up within 60 s")
            }
            SolverError::SolverPanicked => write!(f, "the solver thread panicked"),
            SolverError::SnapshotInterval(s) => {
                write!(
                    f,
                    "--snapshot-s {s}: must be 0 (none) or a positive number of seconds"
                )
            }
            SolverError::Snapshot(e) => write!(f, "the start snapshot: {e}"),
        }
    }
}

impl std::error::Error for SolverError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            SolverError::Signals(e) => Some(e),
            SolverError::Model(e) => Some(e),
            SolverError::Ipc(e) => Some(e),
            SolverError::Timer(e) => Some(e),
            SolverError::Thread { error, .. } => Some(error),
            _ => None,
        }
    }
}

impl From<SignalError> for SolverError {
    fn from(e: SignalError) -> Self {
        SolverError::Signals(e)
    }
}

impl From<LoadModelError> for SolverError {
    fn from(e: LoadModelError) -> Self {
        SolverError::Model(e)
    }
}

impl From<ipc::IpcError> for SolverError {
    fn from(e: ipc::IpcError) -> Self {
        SolverError::Ipc(e)
    }
}

impl From<rt::RtError> for SolverError {
    fn from(e: rt::RtError) -> Self {
        SolverError::Timer(e)
    }
}

/// What the real-time thread reports once set up: the real-time report, or why it could
/// not start (its services, its timer).
#[derive(Debug, Clone)]
enum RtSetupError {
    Ipc(ipc::IpcError),
    Timer(rt::RtError),
}

impl From<RtSetupError> for SolverError {
    fn from(e: RtSetupError) -> Self {
        match e {
            RtSetupError::Ipc(e) => SolverError::Ipc(e),
            RtSetupError::Timer(e) => SolverError::Timer(e),
        }
    }
}

/// What `sim solver` is asked to do.
#[derive(Debug, Clone)]
pub struct SolverConfig {
    /// Machine folder or file.
    pub model: PathBuf,
    /// `(slot, variant)` choices.
    pub variants: Vec<(String, String)>,
    /// Service prefix.
    pub prefix: String,
    /// Pin the solver thread to this core.
    pub core: Option<usize>,
    /// `SCHED_FIFO` priority; `None` stays `SCHED_OTHER`.
    pub priority: Option<i32>,
    /// Loop rate, Hz (real time).
    pub rate_hz: f64,
    /// Busy-wait the last µs before each deadline.
    pub spin_us: u64,
    /// As fast as possible, no real-time requests.
    pub offline: bool,
    /// Stop after this many seconds: simulated offline, wall-clock in real time.
    pub seconds: Option<f64>,
    /// Command watchdog timeout, ms.
    pub watchdog_ms: u64,
    /// Diagnostics publish rate, Hz.
    pub diagnostics_hz: f64,
    /// Terrain (soil bed) publish rate, Hz.
    pub terrain_hz: f64,
    /// `mlockall` (real time only).
    pub lock_memory: bool,
    /// No banner and no summary (warnings and errors still go to stderr).
    pub quiet: bool,
    /// A full state snapshot on `{prefix}/snapshot` every this many seconds of sim time
    /// (`crate::app::snapshot`); 0: none.
    pub snapshot_s: f64,
    /// Start from this snapshot (bytes of `crate::app::snapshot`) instead of the
    /// model's initial state: `sim replay --resume`.
    pub start: Option<Arc<[u8]>>,
}

impl Default for SolverConfig {
    fn default() -> Self {
        SolverConfig {
            model: sim_physics::load::default_model(),
            variants: Vec::new(),
            prefix: ipc::DEFAULT_PREFIX.to_owned(),
            core: None,
            priority: Some(80),
            rate_hz: 1000.0,
            spin_us: 0,
            offline: false,
            seconds: None,
            watchdog_ms: 250,
            diagnostics_hz: 10.0,
            terrain_hz: TERRAIN_HZ,
            lock_memory: true,
            quiet: false,
            snapshot_s: 1.0,
            start: None,
        }
    }
}

/// The default rate of the terrain service, Hz: a bucket pass (a few seconds) shows as it
/// digs, and a bed of up to 81 920 cells has a whole keyframe every second.
pub const TERRAIN_HZ: f64 = 10.0;

/// The bed at the end of the run, as the summary reports it.
#[derive(Debug, Clone, PartialEq)]
pub struct TerrainSummary {
    pub nx: usize,
    pub ny: usize,
    pub generation: u64,
    /// Cell changes published on `{prefix}/terrain` in this generation.
    pub changes_published: u64,
    /// Cells more than 1 mm below / above the model's bed at the start.
    pub lowered: usize,
    pub raised: usize,
    /// Volume below / above the starting bed, m³ (each sample a `dx dy` column).
    pub cut_volume: f64,
    pub fill_volume: f64,
    /// Lowest height, m.
    pub min_height: f64,
    /// [`sim_ipc::terrain::digest`] of the heights.
    pub digest: u64,
}

impl TerrainSummary {
    fn of(inst: &Instance) -> Option<TerrainSummary> {
        let bed = super::shared::bed(&inst.data)?;
        let start = super::shared::initial_bed(&inst.model)?;
        let mut t = TerrainSummary {
            nx: bed.nx,
            ny: bed.ny,
            generation: inst.generation,
            changes_published: inst.terrain.changes_published(),
            lowered: 0,
            raised: 0,
            cut_volume: 0.0,
            fill_volume: 0.0,
            min_height: f64::INFINITY,
            digest: 0,
        };
        let cell = bed.dx * bed.dy;
        let mut heights = Vec::with_capacity(bed.nx * bed.ny);
        for j in 0..bed.ny {
            for i in 0..bed.nx {
                let (h, h0) = (bed.at(i, j), start.at(i, j));
                heights.push(h);
                t.min_height = t.min_height.min(h);
                if h < h0 - 1e-3 {
                    t.lowered += 1;
                }
                if h > h0 + 1e-3 {
                    t.raised += 1;
                }
                t.cut_volume += (h0 - h).max(0.0) * cell;
                t.fill_volume += (h - h0).max(0.0) * cell;
            }
        }
        t.digest = sim_ipc::terrain::digest(heights);
        Some(t)
    }
}

/// The solver thread's figures at the end.
#[derive(Debug, Clone)]
pub struct SolverSummary {
    pub diagnostics: DiagnosticsMsg,
    /// Heap calls of the solver thread while it looped.
    pub heap: HeapStats,
    /// The allocator counted (it is the process's global allocator).
    pub heap_counted: bool,
    pub sim_time: f64,
    pub wall_s: f64,
    pub faulted: Option<String>,
    pub stopped_by: String,
    pub commands: sim_session::command::CommandCounters,
    /// Connections to peers iceoryx2 could not establish ([`ipc::degradations`]).
    pub degradations: u64,
    /// Times the loop opened its services again after another process removed them.
    pub reopened: u64,
    /// The soil bed at the end (`None`: the model has none).
    pub terrain: Option<TerrainSummary>,
    /// Terrain messages sent, and loans or sends of them that failed.
    pub terrain_messages: u64,
    pub terrain_failures: u64,
    /// Snapshots sent on `{prefix}/snapshot`, loans or sends that failed, their size
    /// (bytes) and the longest time one took on the real-time thread (loan, encode, send;
    /// ns).
    pub snapshots: SnapshotStats,
}

/// The snapshot path's figures.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SnapshotStats {
    pub sent: u64,
    pub failures: u64,
    pub bytes: usize,
    pub max_ns: u64,
    pub total_ns: u64,
}

struct RtOutcome {
    instance: Box<Instance>,
    snapshots: SnapshotStats,
    terrain_messages: u64,
    terrain_failures: u64,
    diagnostics: DiagnosticsMsg,
    heap: HeapStats,
    wall_s: f64,
    commands: sim_session::command::CommandCounters,
}

fn rt_flags(report: &RtReport, offline: bool) -> u32 {
    let mut f = 0;
    if report.pinned.is_ok() {
        f |= RT_FLAG_PINNED;
    }
    if report.memory_locked.is_ok() {
        f |= RT_FLAG_MEMORY_LOCKED;
    }
    if report.stack_prefaulted.is_ok() {
        f |= RT_FLAG_STACK_PREFAULTED;
    }
    if report.fifo.is_ok() {
        f |= RT_FLAG_FIFO;
    }
    if offline {
        f |= RT_FLAG_OFFLINE;
    }
    f
}

fn diag_every(period_ns: u64, diagnostics_hz: f64) -> u64 {
    ((1e9 / diagnostics_hz) / period_ns as f64).round().max(1.0) as u64
}

/// The real-time thread. Sends its set-up result through `ready`, then loops until asked
/// to stop or the run ends.
fn rt_main(
    cfg: &SolverConfig,
    shared: &Shared,
    mut inst: Box<Instance>,
    channel_faults: [sim_session::command::ChannelFault; sim_physics::data::MAX_CHANNELS],
    ready: std::sync::mpsc::Sender<Result<RtReport, RtSetupError>>,
) -> Result<RtOutcome, SolverError> {
    // Marked from here on, so that what iceoryx2 allocates for the ports and their
    // connections comes from the pool too: a connection set up now and torn down while
    // looping (a client leaving) then returns pool blocks instead of calling `free`.
    let mark = rt::mark_current_thread();
    // The snapshot's size is fixed by the model; room for a model twice as large loaded
    // later through the control service.
    let snapshot_len =
        crate::app::snapshot::layout(&inst.model, &mut inst.data, &mut inst.seat).len;
    let snapshot_room = 2 * snapshot_len;
    let mut ports = match LoopPorts::open(&cfg.prefix, shared, snapshot_room) {
        Ok(p) => p,
        Err(e) => {
            let _ = ready.send(Err(RtSetupError::Ipc(e.clone())));
            return Err(e.into());
        }
    };
    let rt_config = if cfg.offline {
        RtConfig::NONE
    } else {
        RtConfig {
            core: cfg.core,
            lock_memory: cfg.lock_memory,
            prefault_stack_bytes: 512 * 1024,
            fifo_priority: cfg.priority,
        }
    };
    let report = rt::setup_current_thread(&rt_config);
    rt::alloc::prefault_pool();
    let period0 = shared.period_ns.load(Ordering::Relaxed);
    let mut timer = match PeriodicTimer::new(
        period0,
        cfg.spin_us.saturating_mul(1000),
        OverrunPolicy::Skip,
    ) {
        Ok(t) => t,
        Err(e) => {
            let _ = ready.send(Err(RtSetupError::Timer(e)));
            return Err(e.into());
        }
    };
    let mut diag = DiagnosticsMsg::new();
    diag.rt_flags = rt_flags(&report, cfg.offline);
    diag.rt_core = match (report.pinned.is_ok(), cfg.core) {
        (true, Some(c)) => c as i32,
        _ => -1,
    };
    diag.rt_priority = match (report.fifo.is_ok(), cfg.priority) {
        (true, Some(p)) => p,
        _ => 0,
    };
    diag.period_ns = if cfg.offline { 0 } else { period0 };
    let mut gate = CommandGate::new(cfg.watchdog_ms.saturating_mul(1_000_000));
    gate.channel_faults = channel_faults;
    let snapshot_every = if cfg.snapshot_s > 0.0 {
        ((cfg.snapshot_s / inst.model.timestep).round() as u64).max(1)
    } else {
        0
    };
    let mut snapshots = SnapshotStats {
        bytes: snapshot_len,
        ..SnapshotStats::default()
    };
    // (generation, step) of the last snapshot: one per step count, also while paused.
    let mut last_snapshot = (0u64, u64::MAX);
    let mut snapshot_layout = (
        inst.generation,
        crate::app::snapshot::layout(&inst.model, &mut inst.data, &mut inst.seat),
    );
    let mut every = diag_every(period0, cfg.diagnostics_hz);
    let diag_interval_ns = (1e9 / cfg.diagnostics_hz) as u64;
    let mut terrain_every = diag_every(period0, cfg.terrain_hz);
    let terrain_interval_ns = (1e9 / cfg.terrain_hz) as u64;
    let mut last_terrain_ns = 0u64;
    let mut terrain_seq = 0u64;
    let (mut terrain_messages, mut terrain_failures) = (0u64, 0u64);
    let mut state_seq = 0u64;
    let mut reported_fault_gen = 0u64;
    let _ = ready.send(Ok(report));

    let heap0 = rt::heap_stats();
    let start_ns = monotonic_ns();
    diag.stats_since_ns = start_ns;
    let end_ns = match (cfg.offline, cfg.seconds) {
        (false, Some(s)) => start_ns + (s * 1e9) as u64,
        _ => u64::MAX,
    };
    let end_time = match (cfg.offline, cfg.seconds) {
        (true, Some(s)) => s,
        _ => f64::INFINITY,
    };
    let mut last_diag_ns = start_ns;
    if !cfg.offline {
        timer.start_at(start_ns + period0);
    }
    let mut result = Ok(());
    while !shared.stopping() {
        let (woke, lateness, missed) = if cfg.offline {
            (monotonic_ns(), None, 0)
        } else {
            match timer.wait() {
                Ok(t) => (t.woke_ns, Some(t.lateness_ns), t.missed),
                Err(e) => {
                    result = Err(SolverError::Timer(e));
                    break;
                }
            }
        };
        let period = shared.period_ns.load(Ordering::Relaxed);
        if !cfg.offline && period != timer.period_ns() && timer.set_period(period).is_ok() {
            diag.period_ns = period;
            every = diag_every(period, cfg.diagnostics_hz);
            terrain_every = diag_every(period, cfg.terrain_hz);
        }
        let events = inst.faults.events;
        if shared.exchange.swap_in(&mut inst) {
            shared.generation.store(inst.generation, Ordering::Relaxed);
            // A reset or a new model clears every malfunction, the channels' too.
            inst.faults.clear_all(&mut inst.data, &mut gate);
            inst.faults.events = events;
        }
        shared.faults.take(&mut inst, &mut gate);
        let stale = shared.reopen.load(Ordering::Acquire);
        if stale != 0 {
            // Another process removed or replaced a service (the main thread saw it): the
            // one exceptional path of the loop that opens files and allocates.
            match ports.reopen(stale, &cfg.prefix, shared, snapshot_room) {
                Ok(p) => ports = p,
                Err(e) => {
                    shared.reopen.store(0, Ordering::Release);
                    drop(mark);
                    return Err(SolverError::Reopen(e));
                }
            }
            shared.reopened.fetch_add(1, Ordering::Relaxed);
            shared.reopen.store(0, Ordering::Release);
        }

        // Every command received is followed in its publisher's sequence; the newest is taken.
        match ipc::receive_latest_noting(&ports.commands, |m| gate.skip(m)) {
            Ok(Some(latest)) => gate.take(&latest.sample, woke),
            Ok(None) => {}
            Err(_) => diag.receive_failures += 1,
        }
        let (cmd, watchdog) = gate.effective(woke);
        let paused = shared.paused.load(Ordering::Relaxed);
        let inst_ref = &mut *inst;
        if !paused {
            let was_faulted = inst_ref.data.fault.is_some();
            guarded_step(&inst_ref.model, &mut inst_ref.data, &cmd);
            if !was_faulted && inst_ref.data.fault.is_none() {
                inst_ref.seat.update(&inst_ref.model, &inst_ref.data);
            }
        }
        let safety = if inst_ref.data.fault.is_some() {
            SafetyState::Faulted
        } else if paused {
            SafetyState::Paused
        } else {
            watchdog
        };
        if let Some(f) = &inst_ref.data.fault
            && reported_fault_gen != inst_ref.generation
        {
            reported_fault_gen = inst_ref.generation;
            let (code, index) = fault_code(&f.kind);
            shared.fault_code.store(code as u32, Ordering::Relaxed);
            shared.fault_index.store(index, Ordering::Relaxed);
            shared
                .fault_time_bits
                .store(f.time.to_bits(), Ordering::Relaxed);
            shared
                .fault_generation
                .store(inst_ref.generation, Ordering::Relaxed);
            shared.fault_seq.fetch_add(1, Ordering::Release);
        }

        match ipc::loan(&ports.states) {
            Ok(mut sample) => {
                state_seq += 1;
                let inputs = StateInputs {
                    seq: state_seq,
                    stamp_ns: 0,
                    safety,
                    gate: &gate,
                    seat: &inst_ref.seat.motion,
                };
                let st = sample.payload_mut();
                fill_state(st, &inst_ref.model, &inst_ref.data, &inputs);
                inst_ref.faults.publish(st, &inst_ref.data, &gate);
                st.stamp_ns = monotonic_ns();
                if ipc::send(sample).is_err() {
                    diag.publish_failures += 1;
                }
            }
            Err(_) => diag.publish_failures += 1,
        }
        // The full state snapshot, after the state was sent: in place into the loaned
        // sample, allocation-free (`crate::app::snapshot`).
        if snapshot_every > 0
            && inst_ref.data.steps.is_multiple_of(snapshot_every)
            && last_snapshot != (inst_ref.generation, inst_ref.data.steps)
        {
            last_snapshot = (inst_ref.generation, inst_ref.data.steps);
            let t0 = monotonic_ns();
            if snapshot_layout.0 != inst_ref.generation {
                // A new model (or a reset): its layout, once (a counting pass, no
                // allocation).
                snapshot_layout = (
                    inst_ref.generation,
                    crate::app::snapshot::layout(
                        &inst_ref.model,
                        &mut inst_ref.data,
                        &mut inst_ref.seat,
                    ),
                );
            }
            if publish_snapshot(&ports.snapshot, &snapshot_layout.1, inst_ref, &mut gate) {
                snapshots.sent += 1;
            } else {
                snapshots.failures += 1;
                diag.publish_failures += 1;
            }
            let dt = monotonic_ns().saturating_sub(t0);
            snapshots.max_ns = snapshots.max_ns.max(dt);
            snapshots.total_ns += dt;
        }
        let done = monotonic_ns();
        diag.steps += 1;
        diag.step_time.record(done.saturating_sub(woke));
        if let Some(late) = lateness {
            diag.lateness.record(late);
            diag.missed_deadlines += missed;
            if done > timer.next_deadline_ns() {
                diag.overruns += 1;
            }
        }
        shared
            .sim_time_bits
            .store(inst_ref.data.time.to_bits(), Ordering::Relaxed);
        shared.steps.store(inst_ref.data.steps, Ordering::Relaxed);
        shared.safety.store(safety as u32, Ordering::Relaxed);

        let finished = done >= end_ns || inst_ref.data.time >= end_time;
        let due = if cfg.offline {
            done - last_diag_ns >= diag_interval_ns
        } else {
            diag.steps.is_multiple_of(every)
        };
        if due || finished {
            last_diag_ns = done;
            update_diagnostics(&mut diag, &gate, inst_ref, shared, safety, &heap0);
            diag.seq += 1;
            diag.stamp_ns = monotonic_ns();
            if ipc::publish(&ports.diags, &diag).is_err() {
                diag.publish_failures += 1;
            }
        }
        // The soil bed: changed cells and the next keyframe part(s), at a low rate; off the
        // state's path (after it was sent) and allocation-free.
        let terrain_due = if cfg.offline {
            done - last_terrain_ns >= terrain_interval_ns
        } else {
            (diag.steps - 1).is_multiple_of(terrain_every)
        };
        if terrain_due || finished {
            last_terrain_ns = done;
            let tick = match super::shared::bed(&inst_ref.data) {
                Some(b) => inst_ref.terrain.publish(
                    &ports.terrain,
                    &mut terrain_seq,
                    inst_ref.data.time,
                    monotonic_ns,
                    |i, j| b.at(i, j),
                ),
                None => inst_ref.terrain.publish(
                    &ports.terrain,
                    &mut terrain_seq,
                    inst_ref.data.time,
                    monotonic_ns,
                    |_, _| 0.0,
                ),
            };
            terrain_messages += u64::from(tick.messages);
            terrain_failures += u64::from(tick.failures);
            diag.publish_failures += u64::from(tick.failures);
        }
        if finished {
            break;
        }
    }
    let wall_s = (monotonic_ns() - start_ns) as f64 * 1e-9;
    let heap = rt::heap_stats().since(&heap0);
    drop(mark);
    update_diagnostics(
        &mut diag,
        &gate,
        &inst,
        shared,
        SafetyState::from_u32(shared.safety.load(Ordering::Relaxed)).unwrap_or(SafetyState::Ok),
        &heap0,
    );
    diag.solver_allocations = heap.system_calls();
    drop(ports);
    result.map(|()| RtOutcome {
        instance: inst,
        snapshots,
        terrain_messages,
        terrain_failures,
        diagnostics: diag,
        heap,
        wall_s,
        commands: gate.counters,
    })
}

/// Loans a sample of the snapshot's size, writes the snapshot into it and sends it;
/// `false` when the loan (a model larger than the room fixed at start-up), the encoding or
/// the send failed. No allocation.
fn publish_snapshot(
    publisher: &ipc::iceoryx2::port::publisher::Publisher<ipc::Ipc, [u8], ()>,
    layout: &sim_physics::snapshot::Layout,
    inst: &mut Instance,
    gate: &mut CommandGate,
) -> bool {
    let len = layout.len;
    let Ok(mut sample) = publisher.loan_slice(len) else {
        return false;
    };
    let written = crate::app::snapshot::encode(
        layout,
        &inst.model,
        &mut inst.data,
        &mut inst.seat,
        gate,
        &mut inst.faults,
        sample.payload_mut(),
    );
    matches!(written, Ok(n) if n == len) && sample.send().is_ok()
}

/// `step`, with a panic turned into a fault ([`sim_physics::step::step_guarded`]).
fn guarded_step(model: &Model, data: &mut Data, cmd: &sim_physics::step::Command) {
    sim_physics::step::step_guarded(model, data, cmd);
}

/// The real-time loop's node, services and ports (dropped in this order: ports first).
struct LoopPorts {
    commands: ipc::iceoryx2::port::subscriber::Subscriber<ipc::Ipc, ipc::CommandMsg, ()>,
    states: ipc::iceoryx2::port::publisher::Publisher<ipc::Ipc, ipc::StateMsg, ()>,
    diags: ipc::iceoryx2::port::publisher::Publisher<ipc::Ipc, DiagnosticsMsg, ()>,
    terrain: ipc::iceoryx2::port::publisher::Publisher<ipc::Ipc, ipc::TerrainMsg, ()>,
    snapshot: ipc::iceoryx2::port::publisher::Publisher<ipc::Ipc, [u8], ()>,
    snapshot_service: ipc::SnapshotService,
    command_service: ipc::PubSub<ipc::CommandMsg>,
    state_service: ipc::PubSub<ipc::StateMsg>,
    diag_service: ipc::PubSub<DiagnosticsMsg>,
    terrain_service: ipc::PubSub<ipc::TerrainMsg>,
    node: ipc::iceoryx2::node::Node<ipc::Ipc>,
}

impl LoopPorts {
    /// A node and the loop's services and ports; refused when another process publishes the
    /// state of `prefix` (a solver runs there). Stores the services' ids in `shared`.
    fn open(
        prefix: &str,
        shared: &Shared,
        snapshot_room: usize,
    ) -> Result<LoopPorts, ipc::IpcError> {
        let node = ipc::node("sim_solver")?;
        // The state first: a second solver on the prefix stops here, touching nothing else.
        let state_service = ipc::open_state(&node, prefix)?;
        let running = |service: &ipc::PubSub<ipc::StateMsg>| ipc::IpcError::SolverRunning {
            prefix: prefix.to_owned(),
            holders: ipc::describe_holders(&ipc::publishers_of(service)),
        };
        if ipc::publishers_of(&state_service).iter().any(|h| h.alive) {
            return Err(running(&state_service));
        }
        let states = match ipc::publisher(&state_service) {
            Ok(p) => p,
            // Another solver came up at the same moment and took the one publisher slot.
            Err(_) if ipc::publishers_of(&state_service).iter().any(|h| h.alive) => {
                return Err(running(&state_service));
            }
            Err(e) => return Err(e),
        };
        let command_service = ipc::open_command(&node, prefix)?;
        let diag_service = ipc::open_diagnostics(&node, prefix)?;
        let commands = ipc::subscriber(&command_service, None)?;
        let diags = ipc::publisher(&diag_service)?;
        let terrain_service = ipc::open_terrain(&node, prefix)?;
        let terrain = ipc::publisher(&terrain_service)?;
        let snapshot_service = ipc::open_snapshot(&node, prefix)?;
        let snapshot = ipc::snapshot_publisher(&snapshot_service, snapshot_room)?;
        let ids = [
            ipc::service_id(&command_service),
            ipc::service_id(&state_service),
            ipc::service_id(&diag_service),
            ipc::service_id(&terrain_service),
        ];
        match shared.service_ids.lock() {
            Ok(mut g) => *g = ids,
            Err(p) => *p.into_inner() = ids,
        }
        Ok(LoopPorts {
            commands,
            states,
            diags,
            terrain,
            snapshot,
            snapshot_service,
            command_service,
            state_service,
            diag_service,
            terrain_service,
            node,
        })
    }

    /// Opens everything again with a new node after another process removed or replaced
    /// some of the services (`_stale` bits, [`LOOP_SERVICES`] order). The ports are dropped
    /// (freeing their slots); every service handle is forgotten, never dropped: the last
    /// handle of a removed service removes the files of its replacement, which have the same
    /// names, and which of them were replaced can change while this runs. A forgotten handle
    /// of a service that was not replaced only keeps the old node counted on it until this
    /// process ends.
    fn reopen(
        self,
        _stale: u32,
        prefix: &str,
        shared: &Shared,
        snapshot_room: usize,
    ) -> Result<LoopPorts, ipc::IpcError> {
        let LoopPorts {
            commands,
            states,
            diags,
            terrain,
            snapshot,
            snapshot_service,
            command_service,
            state_service,
            diag_service,
            terrain_service,
            node,
        } = self;
        drop((commands, states, diags, terrain, snapshot));
        std::mem::forget(snapshot_service);
        std::mem::forget(command_service);
        std::mem::forget(state_service);
        std::mem::forget(diag_service);
        std::mem::forget(terrain_service);
        // A new node: the old one still counts the forgotten services as registered and would
        // not register with their replacements.
        drop(node);
        LoopPorts::open(prefix, shared, snapshot_room)
    }
}

/// Which of the loop's services were removed or replaced on disk since the loop opened them
/// (bit i: [`LOOP_SERVICES`]`[i]`); a service that cannot be read now counts as unchanged.
fn stale_services(prefix: &str, shared: &Shared) -> u32 {
    let ids = match shared.service_ids.lock() {
        Ok(g) => *g,
        Err(p) => *p.into_inner(),
    };
    let mut stale = 0;
    for (i, kind) in LOOP_SERVICES.iter().enumerate() {
        if let Ok(now) = ipc::current_service_id(prefix, *kind)
            && now != Some(ids[i])
        {
            stale |= 1 << i;
        }
    }
    stale
}

fn update_diagnostics(
    diag: &mut DiagnosticsMsg,
    gate: &CommandGate,
    inst: &Instance,
    shared: &Shared,
    safety: SafetyState,
    heap0: &HeapStats,
) {
    let w = &inst.data.warnings;
    diag.solver_allocations = rt::heap_stats().since(heap0).system_calls();
    diag.projection_not_converged = w.projection_not_converged;
    diag.steps_while_faulted = w.steps_while_faulted;
    diag.assembly_not_converged = w.assembly_not_converged;
    diag.commands_nonfinite = gate.counters.nonfinite;
    diag.commands_clamped = gate.counters.clamped;
    diag.watchdog_trips = gate.counters.watchdog_trips;
    diag.receive_failures = diag.receive_failures.max(gate.counters.rejected);
    diag.control_rejected = shared.control_rejected.load(Ordering::Relaxed);
    diag.safety_state = safety as u32;
}

fn banner(cfg: &SolverConfig, model: &Model, report: &RtReport, seat: bool) -> String {
    let mode = if cfg.offline {
        "offline (as fast as possible)".to_owned()
    } else {
        format!("{} Hz", cfg.rate_hz)
    };
    format!(
        "sim solver: {} on '{}/{{command,state,diagnostics,control,terrain}}', {mode}, step {} ms, \
         watchdog {} ms, seat marker {}; {report}",
        model_label(model),
        cfg.prefix.trim_end_matches('/'),
        model.timestep * 1e3,
        cfg.watchdog_ms,
        if seat { "found" } else { "none" },
    )
}

/// One warning line for every real-time request the kernel refused.
fn rt_warning(report: &RtReport) -> Option<String> {
    let w = report.warnings();
    (!w.is_empty()).then(|| format!("sim solver: {}", w.join("; ")))
}

/// Runs the solver process until SIGINT/SIGTERM or the end of `--seconds`.
pub fn run(cfg: &SolverConfig) -> Result<SolverSummary, SolverError> {
    signals::install()?;
    if !(cfg.rate_hz >= RATE_RANGE.0 && cfg.rate_hz <= RATE_RANGE.1) {
        return Err(SolverError::Rate(cfg.rate_hz));
    }
    if !(cfg.diagnostics_hz.is_finite() && cfg.diagnostics_hz > 0.0) {
        return Err(SolverError::DiagnosticsRate(cfg.diagnostics_hz));
    }
    if !(cfg.terrain_hz.is_finite() && cfg.terrain_hz > 0.0) {
        return Err(SolverError::DiagnosticsRate(cfg.terrain_hz));
    }
    if !(cfg.snapshot_s.is_finite() && cfg.snapshot_s >= 0.0) {
        return Err(SolverError::SnapshotInterval(cfg.snapshot_s));
    }
    // Before anything else: a solver already on this prefix is named, and nothing of it is
    // touched. (The loop checks again when it creates its state publisher.)
    ipc::check_no_solver(&cfg.prefix)?;
    match ipc::cleanup_dead_nodes() {
        Ok(r) if !r.cleaned.is_empty() && !cfg.quiet => crate::outln!(
            "sim solver: removed the stale resources of {} crashed process(es): {:?}",
            r.cleaned.len(),
            r.cleaned
        ),
        Ok(_) => {}
        Err(e) => tracing::warn!("sim solver: dead-node cleanup failed: {e}"),
    }
    let model = Arc::new(load_model(&cfg.model, &cfg.variants)?);
    let mut instance = Box::new(Instance::new(Arc::clone(&model), 1));
    let mut channel_faults = [sim_session::command::ChannelFault::Healthy; MAX_CHANNELS];
    if let Some(bytes) = &cfg.start {
        let r = crate::app::snapshot::restore(&model, bytes).map_err(SolverError::Snapshot)?;
        instance.data = r.data;
        instance.seat = r.seat;
        instance.faults = r.faults;
        channel_faults = r.channel_faults;
        instance.refresh_terrain();
    }
    let seat = instance.seat.has_seat();
    let period_ns = (1e9 / cfg.rate_hz).round() as u64;
    let shared = Arc::new(Shared {
        stop: AtomicBool::new(false),
        paused: AtomicBool::new(false),
        offline: cfg.offline,
        period_ns: AtomicU64::new(period_ns),
        exchange: Exchange::new(),
        control_rejected: AtomicU64::new(0),
        sim_time_bits: AtomicU64::new(0),
        steps: AtomicU64::new(0),
        safety: AtomicU32::new(SafetyState::WatchdogNeutral as u32),
        generation: AtomicU64::new(1),
        fault_seq: AtomicU64::new(0),
        fault_code: AtomicU32::new(0),
        fault_index: AtomicU32::new(0),
        fault_time_bits: AtomicU64::new(0),
        fault_generation: AtomicU64::new(0),
        current: Mutex::new(Current {
            generation: 1,
            model: Arc::clone(&model),
        }),
        loader: Mutex::new(LoaderState {
            path: cfg.model.clone(),
            choices: cfg.variants.clone(),
        }),
        next_generation: AtomicU64::new(2),
        service_ids: Mutex::new([0; 4]),
        faults: Default::default(),
        reopen: AtomicU32::new(0),
        reopened: AtomicU64::new(0),
    });

    let (ready_tx, ready_rx) = std::sync::mpsc::channel();
    let rt_thread: JoinHandle<Result<RtOutcome, SolverError>> = {
        let cfg = cfg.clone();
        let shared = Arc::clone(&shared);
        std::thread::Builder::new()
            .name("sim-solver".to_owned())
            .stack_size(8 << 20)
            .spawn(move || rt_main(&cfg, &shared, instance, channel_faults, ready_tx))
            .map_err(|error| SolverError::Thread {
                what: "solver",
                error,
            })?
    };
    let report = match ready_rx.recv_timeout(Duration::from_secs(60)) {
        Ok(Ok(r)) => r,
        Ok(Err(e)) => {
            let _ = rt_thread.join();
            return Err(e.into());
        }
        Err(_) => {
            shared.stop.store(true, Ordering::Relaxed);
            return Err(SolverError::StartTimeout);
        }
    };
    if !cfg.quiet {
        crate::outln!("{}", banner(cfg, &model, &report, seat));
    }
    if let Some(w) = rt_warning(&report) {
        tracing::warn!("{w}");
    }
    drop(model);

    let control_thread = {
        let shared = Arc::clone(&shared);
        let prefix = cfg.prefix.clone();
        std::thread::Builder::new()
            .name("sim-control".to_owned())
            .spawn(move || super::control::serve(&prefix, &shared))
            .map_err(|error| SolverError::Thread {
                what: "control",
                error,
            })?
    };

    let mut fault_seen = 0u64;
    let mut faulted = None;
    let mut next_check = std::time::Instant::now();
    let mut seen_stale = 0u32;
    while !shared.stopping() && !rt_thread.is_finished() {
        if std::time::Instant::now() >= next_check && shared.reopen.load(Ordering::Acquire) == 0 {
            next_check = std::time::Instant::now() + SERVICE_CHECK_INTERVAL;
            // Twice in a row (a quarter second apart), so that a service another process is
            // just creating is not taken for a replaced one.
            let stale = stale_services(&cfg.prefix, &shared);
            let confirmed = stale & seen_stale;
            seen_stale = stale;
            if confirmed != 0 {
                seen_stale = 0;
                let names: Vec<String> = LOOP_SERVICES
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| confirmed & (1 << i) != 0)
                    .map(|(_, k)| format!("'{}'", ipc::service_name(&cfg.prefix, *k)))
                    .collect();
                tracing::warn!(
                    "sim solver: {} was removed or replaced by another process while \
                     the solver ran; opening the services again so that new clients reach the \
                     solver (clients of the removed service must reconnect)",
                    names.join(" and ")
                );
                shared.reopen.store(confirmed, Ordering::Release);
            }
        }
        let seq = shared.fault_seq.load(Ordering::Acquire);
        if seq != fault_seen {
            fault_seen = seq;
            let s = fault_sentence(&shared);
            tracing::error!(
                "sim solver: FAULT: {s}; valves neutral, state held at the last finite values \
                 until a reset"
            );
            faulted = Some(s);
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    shared.stop.store(true, Ordering::Relaxed);
    let outcome = rt_thread.join().map_err(|_| SolverError::SolverPanicked)?;
    match control_thread.join() {
        Ok(Ok(())) => {}
        Ok(Err(e)) => tracing::error!("sim solver: control service: {e}"),
        Err(_) => tracing::error!("sim solver: the control thread panicked"),
    }
    let outcome = outcome?;
    drop(shared.exchange.collect());
    drop(shared.exchange.withdraw());
    if faulted.is_none() && outcome.instance.data.fault.is_some() {
        faulted = outcome.instance.data.fault_message(&outcome.instance.model);
    }
    let stopped_by = match signals::received() {
        Some(s) => signals::name(s),
        None => "the end of the run".to_owned(),
    };
    Ok(SolverSummary {
        diagnostics: outcome.diagnostics,
        heap: outcome.heap,
        heap_counted: rt::alloc::installed(),
        sim_time: outcome.instance.data.time,
        wall_s: outcome.wall_s,
        faulted,
        stopped_by,
        commands: outcome.commands,
        degradations: ipc::degradations(),
        reopened: shared.reopened.load(Ordering::Relaxed),
        terrain: TerrainSummary::of(&outcome.instance),
        terrain_messages: outcome.terrain_messages,
        terrain_failures: outcome.terrain_failures,
        snapshots: outcome.snapshots,
    })
}

/// The summary lines `sim solver` prints at the end.
pub fn summary_lines(s: &SolverSummary) -> Vec<String> {
    let d = &s.diagnostics;
    let st = d.step_time.summary();
    let la = d.lateness.summary();
    let us = |ns: u64| ns as f64 / 1e3;
    let mut out = vec![format!(
        "sim solver: stopped by {} after {:.3} s simulated in {:.3} s wall ({:.2}x real time), \
         {} loop iterations",
        s.stopped_by,
        s.sim_time,
        s.wall_s,
        if s.wall_s > 0.0 {
            s.sim_time / s.wall_s
        } else {
            0.0
        },
        d.steps
    )];
    out.push(format!(
        "  step time p50 {:.1} us, p99 {:.1} us, p99.9 {:.1} us, max {:.1} us",
        us(st.p50),
        us(st.p99),
        us(st.p999),
        us(st.max)
    ));
    if d.rt_flags & RT_FLAG_OFFLINE == 0 {
        out.push(format!(
            "  wake-up lateness p50 {:.1} us, p99 {:.1} us, max {:.1} us; overruns {}, missed \
             deadlines {}",
            us(la.p50),
            us(la.p99),
            us(la.max),
            d.overruns,
            d.missed_deadlines
        ));
    }
    let c = &s.commands;
    out.push(format!(
        "  commands: {} received, {} lost, {} non-finite and {} clamped values, {} rejected; \
         watchdog trips {}; publish failures {}",
        c.received,
        c.lost,
        c.nonfinite,
        c.clamped,
        c.rejected,
        c.watchdog_trips,
        d.publish_failures
    ));
    if s.heap_counted {
        out.push(format!(
            "  solver thread heap after start-up: {} pool allocations, {} system allocations, \
             {} system frees",
            s.heap.pool_allocations, s.heap.system_allocations, s.heap.system_frees
        ));
    } else {
        out.push(
            "  solver thread heap: not counted (RtAllocator is not the global allocator)"
                .to_owned(),
        );
    }
    if s.degradations != 0 || s.reopened != 0 {
        out.push(format!(
            "  iceoryx2: {} connection(s) to peers could not be established (counted, not \
             logged); services opened again {} time(s) after another process removed them",
            s.degradations, s.reopened
        ));
    }
    if let Some(t) = &s.terrain {
        out.push(format!(
            "  terrain: {} x {} cells, generation {}, {} cell changes published in {} \
             messages ({} failed); {} cells lowered ({:.4} m3 cut), {} raised ({:.4} m3), \
             lowest {:.4} m; digest {:016x}",
            t.nx,
            t.ny,
            t.generation,
            t.changes_published,
            s.terrain_messages,
            s.terrain_failures,
            t.lowered,
            t.cut_volume,
            t.raised,
            t.fill_volume,
            t.min_height,
            t.digest
        ));
    }
    let n = &s.snapshots;
    if n.sent + n.failures > 0 {
        out.push(format!(
            "  snapshots: {} sent ({} failed), {} bytes each, {:.1} us mean, {:.1} us max on \
             the solver thread",
            n.sent,
            n.failures,
            n.bytes,
            n.total_ns as f64 / 1e3 / (n.sent + n.failures) as f64,
            n.max_ns as f64 / 1e3
        ));
    }
    if let Some(f) = &s.faulted {
        out.push(format!("  FAULTED: {f}"));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use sim_physics::step::{Command, FaultKind, step};

    /// The loop's last line (issue 18): a panicking step becomes a fault with its sentence,
    /// the state back at the start of that step, and further steps do nothing until reset.
    #[test]
    fn a_panicking_step_is_a_fault_with_the_last_finite_state() {
        let model = Model::load(sim_physics::load::default_model()).expect("excavator");
        let mut data = Data::new(&model);
        let cmd = Command::default();
        for _ in 0..10 {
            guarded_step(&model, &mut data, &cmd);
        }
        assert!(data.fault.is_none());
        let q = data.q().to_vec();
        sim_physics::step::guarded(&model, &mut data, |m, d| {
            step(m, d, &cmd);
            panic!("injected by the test");
        });
        let f = data.fault.expect("faulted");
        assert_eq!(f.kind, FaultKind::StepPanicked);
        assert_eq!(
            data.q(),
            &q[..],
            "back at the start of the step that panicked"
        );
        let msg = data.fault_message(&model).unwrap();
        assert!(msg.contains("the step panicked"), "{msg}");
        let (code, _) = fault_code(&f.kind);
        assert_eq!(code, ipc::FaultCode::StepPanicked);
        let steps = data.steps;
        guarded_step(&model, &mut data, &cmd);
        assert_eq!(data.steps, steps, "a faulted state is not stepped");
        assert_eq!(data.warnings.steps_while_faulted, 1);
    }
}
