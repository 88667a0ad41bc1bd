//! Status and problem reporting shared by the bridge processes, and the solver's state as
//! far as the input bridges need it (is it there, and its safety state).

use sim_ipc::iceoryx2::node::Node;
use sim_ipc::iceoryx2::port::subscriber::Subscriber;
use sim_ipc::{self as ipc, Ipc, IpcError, Message, SafetyState, StateMsg};
use std::collections::HashMap;

/// Prints notes and status lines to stderr; problems of one kind are printed the first 5
/// times, then every 100th, always with their running count.
pub struct Reporter {
    name: &'static str,
    quiet: bool,
    counts: HashMap<&'static str, u64>,
}

impl Reporter {
    pub fn new(name: &'static str, quiet: bool) -> Reporter {
        Reporter {
            name,
            quiet,
            counts: HashMap::new(),
        }
    }

    pub fn note(&self, msg: &str) {
        if !self.quiet {
            tracing::info!("{}: {msg}", self.name);
        }
    }

    pub fn status(&self, msg: &str) {
        self.note(msg);
    }

    /// A rejected input of `kind`.
    pub fn problem(&mut self, kind: &'static str, msg: &str) {
        let n = self.counts.entry(kind).or_insert(0);
        *n += 1;
        if !self.quiet && (*n <= 5 || n.is_multiple_of(100)) {
            tracing::warn!("{}: rejected ({kind} #{n}): {msg}", self.name);
        }
    }

    /// How many problems of `kind` so far.
    pub fn count(&self, kind: &str) -> u64 {
        self.counts.get(kind).copied().unwrap_or(0)
    }
}

/// The newest solver state's header fields.
pub struct StateWatch {
    subscriber: Subscriber<Ipc, StateMsg, ()>,
    _node: Node<Ipc>,
    last_safety: Option<u32>,
    last_rx: Option<std::time::Instant>,
    /// Older than this, the solver counts as gone.
    pub stale_after: std::time::Duration,
}

impl StateWatch {
    pub fn new(prefix: &str) -> Result<StateWatch, IpcError> {
        let node = ipc::node("io_bridge_watch")?;
        let subscriber = ipc::subscriber(&ipc::open_state(&node, prefix)?, Some(1))?;
        Ok(StateWatch {
            subscriber,
            _node: node,
            last_safety: None,
            last_rx: None,
            stale_after: std::time::Duration::from_millis(500),
        })
    }

    /// Takes the newest state, if any.
    pub fn update(&mut self) {
        if let Ok(Some(l)) = ipc::receive_latest(&self.subscriber)
            && l.sample.layout_matches()
        {
            self.last_safety = Some(l.sample.safety_state);
            self.last_rx = Some(std::time::Instant::now());
        }
    }

    /// The solver's safety state, `None` when no fresh state is known.
    pub fn safety(&self) -> Option<SafetyState> {
        let fresh = self.last_rx.is_some_and(|t| t.elapsed() < self.stale_after);
        if !fresh {
            return None;
        }
        self.last_safety.and_then(SafetyState::from_u32)
    }

    pub fn describe(&self) -> &'static str {
        match self.safety() {
            None => "not heard",
            Some(SafetyState::Ok) => "ok",
            Some(SafetyState::WatchdogNeutral) => "watchdog neutral",
            Some(SafetyState::Faulted) => "FAULTED",
            Some(SafetyState::Paused) => "paused",
        }
    }
}
