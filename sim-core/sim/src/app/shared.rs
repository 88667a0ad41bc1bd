//! What the solver's threads share: the loaded [`Instance`] the real-time loop owns, the
//! [`Shared`] atomics and slots between the loop, the control service and the main thread,
//! and the sentences both report with. The solver ([`super::solver`]) and the control
//! service ([`super::control`]) both build on this; neither imports the other's internals.

use sim_ipc::rt::exchange::Exchange;
use sim_ipc::terrain::{Grid, TerrainTracker};
use sim_ipc::{self as ipc, signals};
use sim_physics::model::Model;
use sim_physics::step::Data;
use sim_physics::terrain::heightfield::HeightGrid;
use sim_session::state::SeatTracker;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

/// Loop rates the solver accepts, Hz.
pub const RATE_RANGE: (f64, f64) = (1.0, 10_000.0);

/// A loaded machine as the real-time loop owns it: built and dropped off that thread.
pub struct Instance {
    pub model: Arc<Model>,
    pub data: Data,
    pub seat: SeatTracker,
    /// Counts loads and resets from 1.
    pub generation: u64,
    /// The soil bed as last published on `{prefix}/terrain`, allocated here, off the
    /// real-time thread, for this model's bed.
    pub terrain: TerrainTracker,
    /// Frozen sensors and the malfunction event count (the circuit's malfunctions are in
    /// `data`, the channels' in the loop's command gate).
    pub faults: sim_session::fault::Faults,
}

impl Instance {
    /// Fresh data for `model`.
    pub fn new(model: Arc<Model>, generation: u64) -> Instance {
        let data = Data::new(&model);
        let seat = SeatTracker::new(&model);
        let terrain = match bed(&data) {
            Some(b) => TerrainTracker::new(generation, Some(bed_grid(b)), |i, j| b.at(i, j)),
            None => TerrainTracker::new(generation, None, |_, _| 0.0),
        };
        Instance {
            model,
            data,
            seat,
            generation,
            terrain,
            faults: sim_session::fault::Faults::default(),
        }
    }

    /// The terrain tracker made again for the bed `data` holds now (after `data` was
    /// restored from a snapshot: the rolling keyframes then publish that bed).
    pub fn refresh_terrain(&mut self) {
        self.terrain = match bed(&self.data) {
            Some(b) => TerrainTracker::new(self.generation, Some(bed_grid(b)), |i, j| b.at(i, j)),
            None => TerrainTracker::new(self.generation, None, |_, _| 0.0),
        };
    }
}

/// The soil bed of `data` (the heights the bucket cuts), if the model has one.
pub fn bed(data: &Data) -> Option<&HeightGrid> {
    data.contact.soil.as_ref().map(|s| &s.bed)
}

/// The bed at the start, as the model gives it.
pub fn initial_bed(model: &Model) -> Option<&HeightGrid> {
    model.contact.soil.as_ref().map(|s| &s.bed)
}

/// The grid of `bed` as the terrain service carries it.
pub fn bed_grid(bed: &HeightGrid) -> Grid {
    Grid {
        nx: bed.nx,
        ny: bed.ny,
        dx: bed.dx,
        dy: bed.dy,
        origin: bed.origin,
    }
}

/// `excavator (bucket=medium)`.
pub use sim_session::loading::model_label;

/// What the model loader was last asked for (the control thread's view).
#[derive(Debug, Clone)]
pub struct LoaderState {
    pub path: PathBuf,
    pub choices: Vec<(String, String)>,
}

/// The current model for the non-real-time threads.
pub struct Current {
    pub generation: u64,
    pub model: Arc<Model>,
}

/// State shared between the solver's threads. The real-time thread touches only atomics.
pub struct Shared {
    pub stop: AtomicBool,
    pub paused: AtomicBool,
    pub offline: bool,
    /// Loop period, ns (control `SetRate`).
    pub period_ns: AtomicU64,
    pub exchange: Exchange<Instance>,
    pub control_rejected: AtomicU64,
    /// Published by the loop every tick: simulation time (f64 bits), steps, safety state.
    pub sim_time_bits: AtomicU64,
    pub steps: AtomicU64,
    pub safety: AtomicU32,
    pub generation: AtomicU64,
    /// Incremented after the loop records a new fault in the fields below.
    pub fault_seq: AtomicU64,
    pub fault_code: AtomicU32,
    pub fault_index: AtomicU32,
    pub fault_time_bits: AtomicU64,
    pub fault_generation: AtomicU64,
    /// Non-real-time threads only.
    pub current: Mutex<Current>,
    pub loader: Mutex<LoaderState>,
    pub next_generation: AtomicU64,
    /// The ids of the command, state, diagnostics and terrain services the loop has open (written by
    /// the loop when it opens them, read by the main thread's check).
    pub service_ids: Mutex<[u128; 4]>,
    /// Set by the main thread (bit i: service `LOOP_SERVICES[i]` was removed or replaced);
    /// the loop opens its services again and clears it.
    pub reopen: AtomicU32,
    /// Times the loop opened its services again.
    pub reopened: AtomicU64,
    /// Malfunction requests from the control thread to the loop.
    pub faults: FaultMailbox,
}

/// A single-slot mailbox of atomics carrying one malfunction request from the control
/// thread to the real-time loop (no lock, no allocation): the control thread waits until
/// `done == posted`, writes the fields and bumps `posted` (release); the loop, seeing
/// `posted != done` (acquire), reads them, applies the request between two steps, stores
/// `result` and sets `done = posted` (release). Only the control thread posts.
#[derive(Debug, Default)]
pub struct FaultMailbox {
    pub posted: AtomicU64,
    pub done: AtomicU64,
    /// `MalfunctionKind` (0 with `clear`: every malfunction).
    pub kind: AtomicU32,
    pub target: AtomicU32,
    pub value_bits: AtomicU64,
    pub clear: AtomicBool,
    /// 0 applied, 1 no such target, 2 bad value.
    pub result: AtomicU32,
}

/// [`FaultMailbox::result`] values.
pub const FAULT_APPLIED: u32 = 0;
pub const FAULT_NO_TARGET: u32 = 1;
pub const FAULT_BAD_VALUE: u32 = 2;

impl FaultMailbox {
    /// The loop's side: applies a posted request to `inst`, if there is one.
    pub fn take(&self, inst: &mut Instance, gate: &mut sim_session::command::CommandGate) {
        let posted = self.posted.load(Ordering::Acquire);
        if posted == self.done.load(Ordering::Relaxed) {
            return;
        }
        let kind = self.kind.load(Ordering::Relaxed);
        let clear = self.clear.load(Ordering::Relaxed);
        let result = match ipc::MalfunctionKind::from_u32(kind) {
            None if clear && kind == 0 => {
                inst.faults.clear_all(&mut inst.data, gate);
                FAULT_APPLIED
            }
            None => FAULT_NO_TARGET,
            Some(kind) => {
                let req = sim_session::fault::FaultRequest {
                    kind,
                    target: self.target.load(Ordering::Relaxed),
                    value: f64::from_bits(self.value_bits.load(Ordering::Relaxed)),
                };
                match inst
                    .faults
                    .apply(&inst.model, &mut inst.data, gate, &req, clear)
                {
                    Ok(()) => FAULT_APPLIED,
                    Err(sim_physics::hydraulics::MalfunctionError::NoSuchTarget) => FAULT_NO_TARGET,
                    Err(sim_physics::hydraulics::MalfunctionError::BadValue) => FAULT_BAD_VALUE,
                }
            }
        };
        self.result.store(result, Ordering::Relaxed);
        self.done.store(posted, Ordering::Release);
    }
}

/// How often the main thread checks that the services are still the solver's.
pub const SERVICE_CHECK_INTERVAL: std::time::Duration = std::time::Duration::from_millis(250);

/// The services the real-time loop opens, in the order of [`Shared::service_ids`].
pub const LOOP_SERVICES: [ipc::ServiceKind; 4] = [
    ipc::ServiceKind::Command,
    ipc::ServiceKind::State,
    ipc::ServiceKind::Diagnostics,
    ipc::ServiceKind::Terrain,
];

impl Shared {
    pub(crate) fn stopping(&self) -> bool {
        self.stop.load(Ordering::Relaxed) || signals::stop_requested()
    }
}

/// The sentence for the fault the loop last recorded.
pub fn fault_sentence(shared: &Shared) -> String {
    let code = shared.fault_code.load(Ordering::Relaxed);
    let index = shared.fault_index.load(Ordering::Relaxed);
    let time = f64::from_bits(shared.fault_time_bits.load(Ordering::Relaxed));
    let generation = shared.fault_generation.load(Ordering::Relaxed);
    let current = match shared.current.lock() {
        Ok(c) => (c.generation, Arc::clone(&c.model)),
        Err(p) => {
            let c = p.into_inner();
            (c.generation, Arc::clone(&c.model))
        }
    };
    match sim_session::state::fault_from_code(code, index, time) {
        Some(fault) if current.0 == generation => {
            // `fault_message` reads only `fault`; a scratch Data built here carries it.
            let mut scratch = Data::new(&current.1);
            scratch.fault = Some(fault);
            scratch
                .fault_message(&current.1)
                .unwrap_or_else(|| format!("fault code {code} at index {index}, t = {time:.4} s"))
        }
        _ => format!("fault code {code} at index {index}, t = {time:.4} s"),
    }
}
