//! The processes of the `sim` binary: the real-time solver, the scripted input client, the
//! main job that starts both and shows a live status line, and the offline summary run.
//!
//! What this module owns:
//! - [`solver`]: the solver process. A real-time thread loads nothing and allocates nothing
//!   after start-up: each tick it takes the newest command ([`command::CommandGate`]: checks,
//!   counts, watchdog), steps, writes the state in place into shared memory
//!   ([`state::fill_state`]) and accounts step time, lateness and overruns. Everything that
//!   may block or allocate runs on other threads: the control service ([`control`]) builds a
//!   new `Model` + `Data` and hands it to the loop through a lock-free slot
//!   ([`exchange::Exchange`]), which returns the old one to be dropped off the real-time
//!   thread.
//! - [`script`]: a client process that publishes a scripted trenching cycle (or constant
//!   channel values) as commands.
//! - [`launcher`]: `sim` with no subcommand: solver and script as child processes, a live
//!   status line from the state and diagnostics services, a summary at the end.
//! - [`offline`]: the in-process offline run with its summary.
//! - [`signals`]: SIGINT/SIGTERM to a flag; [`cli`]: argument parsing helpers.

pub mod cli;
pub mod command;
pub mod control;
pub mod exchange;
pub mod launcher;
pub mod offline;
pub mod operator;
pub mod script;
pub mod signals;
pub mod solver;
pub mod state;

use std::path::PathBuf;

/// `models/excavator` in the working directory, else the one of this workspace.
pub fn default_model() -> PathBuf {
    let local = PathBuf::from("models/excavator");
    if local.is_dir() {
        return local;
    }
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../models/excavator")
}
