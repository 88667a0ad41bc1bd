//! The viewer's side of the solver's services: the newest state, diagnostics and command
//! (subscribers that never hold the solver back), and the control client on a thread of its
//! own so a slow or absent solver never stalls a frame.
//!
//! (`{prefix}/state`, `{prefix}/diagnostics`, `{prefix}/command`, `{prefix}/terrain`) =>
//! ([`Link::state`], [`Link::diag`], [`Link::command`], [`Link::terrain`],
//! [`Link::connection`], [`Link::terrain_status`]);
//! configurator choices => `{prefix}/control` => [`ControlOutcome`].
//!
//! Subscribing to a service that does not exist yet creates it (with the settings every
//! process uses), so a viewer started before the solver simply waits; when the solver stops
//! and another starts on the same prefix, its publisher connects to the same subscribers.

use crate::terrain::TerrainStatus;
use sim_ipc::terrain::TerrainView;
use sim_ipc::{
    self as ipc, CommandMsg, ControlKind, ControlRequest, ControlStatus, DiagnosticsMsg, Ipc,
    Message, StateMsg, decode_str,
};
use std::sync::mpsc::{self, Receiver, Sender, TryRecvError};
use std::time::{Duration, Instant};

type Sub<T> = iceoryx2::port::subscriber::Subscriber<Ipc, T, ()>;
use sim_ipc::iceoryx2;

/// No state for this long: the solver is taken as gone (stopped, restarting, stalled).
pub const STALE_AFTER: Duration = Duration::from_millis(1000);

/// Whether states arrive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Connection {
    /// No state seen since the viewer started.
    Waiting,
    /// States arrive.
    Live,
    /// The last state is this old: the solver stopped or stalls.
    Lost { since_s: f64 },
}

/// Subscribers on one solver instance and the newest of everything they received.
pub struct Link {
    pub prefix: String,
    _node: iceoryx2::node::Node<Ipc>,
    states: Sub<StateMsg>,
    diags: Sub<DiagnosticsMsg>,
    commands: Option<Sub<CommandMsg>>,
    terrain_sub: Option<Sub<ipc::TerrainMsg>>,
    /// The soil bed assembled from `{prefix}/terrain` (every message applied, in order).
    pub terrain: TerrainView,
    last_terrain_at: Option<Instant>,
    /// Why the terrain is not shown, if it is not.
    pub terrain_note: Option<String>,
    /// Set by [`Link::freeze`]: ages are taken at this instant (the off-screen frame draws
    /// what was received by then).
    frozen_at: Option<Instant>,
    /// Newest state (boxed: it is a few kB).
    pub state: Option<Box<StateMsg>>,
    pub diag: Option<DiagnosticsMsg>,
    pub command: Option<CommandMsg>,
    last_state_at: Option<Instant>,
    /// States taken (the newest of each poll).
    pub states_seen: u64,
    /// Times the state's `seq` went back: a new solver (or publisher) on the prefix.
    pub solver_starts: u32,
    /// Times `step_count` went back without a new solver: a reset or a model reload.
    pub reloads: u32,
    /// Samples of another layout (a solver built from another sim-core), ignored.
    pub foreign_samples: u64,
    /// Receive errors (counted, never fatal).
    pub receive_errors: u64,
    /// Why commands are not shown, if they are not.
    pub command_note: Option<String>,
}

impl Link {
    /// Opens the services of `prefix` (creating them if no solver runs yet).
    pub fn open(prefix: &str) -> Result<Link, ipc::IpcError> {
        let node = ipc::node("viewer")?;
        let states = ipc::subscriber(&ipc::open_state(&node, prefix)?, None)?;
        let diags = ipc::subscriber(&ipc::open_diagnostics(&node, prefix)?, None)?;
        // The command service has few subscriber slots; the plots of the spool references
        // are worth one, but the viewer works without.
        let (commands, command_note) =
            match ipc::open_command(&node, prefix).and_then(|s| ipc::subscriber(&s, None)) {
                Ok(s) => (Some(s), None),
                Err(e) => (None, Some(format!("no spool references: {e}"))),
            };
        let (terrain_sub, terrain_note) =
            match ipc::open_terrain(&node, prefix).and_then(|s| ipc::subscriber(&s, None)) {
                Ok(s) => (Some(s), None),
                Err(e) => (None, Some(format!("no terrain: {e}"))),
            };
        Ok(Link {
            prefix: prefix.to_owned(),
            _node: node,
            states,
            diags,
            commands,
            terrain_sub,
            terrain: TerrainView::new(),
            last_terrain_at: None,
            terrain_note,
            frozen_at: None,
            state: None,
            diag: None,
            command: None,
            last_state_at: None,
            states_seen: 0,
            solver_starts: 0,
            reloads: 0,
            foreign_samples: 0,
            receive_errors: 0,
            command_note,
        })
    }

    /// Takes the newest sample of each service, never blocking. Returns whether a new state
    /// arrived.
    pub fn poll(&mut self) -> bool {
        let mut fresh = false;
        match ipc::receive_latest(&self.states) {
            Ok(Some(l)) => {
                let s: &StateMsg = &l.sample;
                if s.layout_matches() {
                    if let Some(prev) = &self.state {
                        if s.seq < prev.seq {
                            self.solver_starts += 1;
                        } else if s.step_count < prev.step_count {
                            self.reloads += 1;
                        }
                    }
                    match &mut self.state {
                        Some(b) => **b = *s,
                        None => self.state = Some(Box::new(*s)),
                    }
                    self.states_seen += 1;
                    self.last_state_at = Some(Instant::now());
                    fresh = true;
                } else {
                    self.foreign_samples += 1;
                }
            }
            Ok(None) => {}
            Err(_) => self.receive_errors += 1,
        }
        match ipc::receive_latest(&self.diags) {
            Ok(Some(l)) if l.sample.layout_matches() => self.diag = Some(*l.sample),
            Ok(Some(_)) => self.foreign_samples += 1,
            Ok(None) => {}
            Err(_) => self.receive_errors += 1,
        }
        if let Some(t) = &self.terrain_sub {
            match ipc::terrain::receive_into(t, &mut self.terrain) {
                Ok(0) => {}
                Ok(_) => self.last_terrain_at = Some(Instant::now()),
                Err(_) => self.receive_errors += 1,
            }
        }
        if let Some(c) = &self.commands {
            match ipc::receive_latest(c) {
                Ok(Some(l)) if l.sample.layout_matches() => self.command = Some(*l.sample),
                Ok(Some(_)) => self.foreign_samples += 1,
                Ok(None) => {}
                Err(_) => self.receive_errors += 1,
            }
        }
        fresh
    }

    /// Whether states arrive.
    pub fn connection(&self) -> Connection {
        match self.last_state_at {
            None => Connection::Waiting,
            Some(t) if t.elapsed() > STALE_AFTER => Connection::Lost {
                since_s: t.elapsed().as_secs_f64(),
            },
            Some(_) => Connection::Live,
        }
    }

    /// What the HUD says about the terrain.
    pub fn terrain_status(&self) -> TerrainStatus {
        let now = self.frozen_at.unwrap_or_else(Instant::now);
        TerrainStatus::of(
            &self.terrain,
            self.last_terrain_at
                .map(|t| now.saturating_duration_since(t)),
        )
    }

    /// Ages (of the terrain) from now on are taken at this instant: for a frame drawn from
    /// what was received so far, however long drawing takes.
    pub fn freeze(&mut self) {
        self.frozen_at = Some(Instant::now());
    }

    /// Waits (polling every 5 ms) up to `timeout` for a state; returns whether one came.
    pub fn wait_for_state(&mut self, timeout: Duration) -> bool {
        let end = Instant::now() + timeout;
        loop {
            if self.poll() {
                return true;
            }
            if Instant::now() >= end {
                return false;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }
}

/// Why a variant request got no answer from the solver.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum NoAnswer {
    /// The control client could not be created.
    NoClient(ipc::IpcError),
    /// The choices do not fit the request.
    Encode(ipc::StringTooLong),
    /// The request failed or timed out.
    Request(ipc::IpcError),
    /// The control thread ended.
    ThreadEnded,
}

impl std::fmt::Display for NoAnswer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            NoAnswer::NoClient(e) => write!(f, "no control client: {e}"),
            NoAnswer::Encode(e) => write!(f, "cannot encode the request: {e}"),
            NoAnswer::Request(e) => write!(f, "{e}"),
            NoAnswer::ThreadEnded => write!(f, "the control thread ended"),
        }
    }
}

impl std::error::Error for NoAnswer {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            NoAnswer::NoClient(e) | NoAnswer::Request(e) => Some(e),
            NoAnswer::Encode(e) => Some(e),
            NoAnswer::ThreadEnded => None,
        }
    }
}

/// The control thread is gone: no request can be sent.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ControlThreadGone;

impl std::fmt::Display for ControlThreadGone {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "the control thread is gone")
    }
}

impl std::error::Error for ControlThreadGone {}

/// The solver's answer to a variant choice or to a pause / resume / reset button.
#[derive(Debug, Clone, PartialEq)]
pub struct ControlOutcome {
    /// The choices asked for (empty for a button's request).
    pub choices: Vec<(String, String)>,
    /// `Some(kind)` for a button's request (pause, resume, reset), `None` for variants.
    pub action: Option<ControlKind>,
    /// Status and message of the solver, or why no answer came.
    pub result: Result<(ControlStatus, String), NoAnswer>,
}

/// How long a variant request may wait for the solver (it builds the model first).
pub const CONTROL_TIMEOUT: Duration = Duration::from_secs(30);

/// A thread that sends `SelectVariants` requests and returns the answers.
pub struct ControlWorker {
    tx: Sender<Job>,
    rx: Receiver<ControlOutcome>,
    pending: usize,
}

impl ControlWorker {
    /// Starts the thread; its node and client are created on it (iceoryx2 ports stay on the
    /// thread that made them).
    pub fn start(prefix: &str) -> ControlWorker {
        let (tx, req_rx) = mpsc::channel::<Job>();
        let (out_tx, rx) = mpsc::channel();
        let prefix = prefix.to_owned();
        let spawned = std::thread::Builder::new()
            .name("viewer-control".to_owned())
            .spawn(move || control_thread(&prefix, req_rx, out_tx));
        if let Err(e) = spawned {
            tracing::error!("viewer: cannot start the control thread: {e}");
        }
        ControlWorker { tx, rx, pending: 0 }
    }

    /// Queues a request; the answer comes from [`ControlWorker::poll`].
    pub fn send(&mut self, choices: Vec<(String, String)>) -> Result<(), ControlThreadGone> {
        self.tx
            .send(Job::Variants(choices))
            .map_err(|_| ControlThreadGone)?;
        self.pending += 1;
        Ok(())
    }

    /// Queues a pause, resume or reset request (the viewer's buttons; the same requests as
    /// `sim ctl pause|resume|reset`).
    pub fn send_action(&mut self, kind: ControlKind) -> Result<(), ControlThreadGone> {
        self.tx
            .send(Job::Action(kind))
            .map_err(|_| ControlThreadGone)?;
        self.pending += 1;
        Ok(())
    }

    /// Requests sent and not answered yet.
    pub fn pending(&self) -> usize {
        self.pending
    }

    /// The next answer, if one came.
    pub fn poll(&mut self) -> Option<ControlOutcome> {
        match self.rx.try_recv() {
            Ok(o) => {
                self.pending = self.pending.saturating_sub(1);
                Some(o)
            }
            Err(TryRecvError::Empty) => None,
            Err(TryRecvError::Disconnected) if self.pending > 0 => {
                self.pending = 0;
                Some(ControlOutcome {
                    choices: Vec::new(),
                    action: None,
                    result: Err(NoAnswer::ThreadEnded),
                })
            }
            Err(TryRecvError::Disconnected) => None,
        }
    }
}

/// What the control thread is asked to send.
#[derive(Debug, Clone)]
enum Job {
    Variants(Vec<(String, String)>),
    Action(ControlKind),
}

fn control_thread(prefix: &str, requests: Receiver<Job>, out: Sender<ControlOutcome>) {
    let client = ipc::node("viewer_control").and_then(|node| {
        let service = ipc::open_control(&node, prefix)?;
        let client = ipc::control_client(&service)?;
        Ok((node, service, client))
    });
    while let Ok(job) = requests.recv() {
        let (choices, action) = match job {
            Job::Variants(c) => (c, None),
            Job::Action(k) => (Vec::new(), Some(k)),
        };
        let result = match &client {
            Err(e) => Err(NoAnswer::NoClient(e.clone())),
            Ok((_, _, c)) => {
                let pairs: Vec<(&str, &str)> = choices
                    .iter()
                    .map(|(s, v)| (s.as_str(), v.as_str()))
                    .collect();
                let request = match action {
                    Some(k) => Ok(ControlRequest::of(k)),
                    None => ControlRequest::select_variants(&pairs),
                };
                match request {
                    Err(e) => Err(NoAnswer::Encode(e)),
                    Ok(req) => ipc::control_request(c, &req, CONTROL_TIMEOUT)
                        .map(|r| {
                            let status =
                                ControlStatus::from_u32(r.status).unwrap_or(ControlStatus::Failed);
                            let msg = decode_str(&r.message).unwrap_or("(undecodable)");
                            (status, msg.to_owned())
                        })
                        .map_err(NoAnswer::Request),
                }
            }
        };
        if out
            .send(ControlOutcome {
                choices,
                action,
                result,
            })
            .is_err()
        {
            return;
        }
    }
}
