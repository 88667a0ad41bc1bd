//! Input and output bridges between the cabin hardware and the solver process, each run as
//! its own process over the iceoryx2 services of `sim_ipc` (never touching the
//! solver's core):
//!
//! - [`can`]: ISO 11783-7 / J1939 auxiliary valve commands from SocketCAN, an slcan serial
//!   adapter or a candump log -> command samples; estimated flow back on the bus.
//! - [`joystick`]: Linux evdev joysticks (live devices or recorded `input_event` streams)
//!   through a mapping file (ISO / SAE excavator patterns) -> command samples.
//! - [`timeline`]: scripted timelines and replays -> command samples.
//! - [`motion`]: solver state -> classical washout -> Stewart platform inverse kinematics
//!   -> UDP packets, with a park / engage / disengage state machine.
//! - [`publish`]: the command publisher the input bridges share; [`status`]: reporting;
//!   [`gaps`]: recorded streams' gaps capped, every wait sliced against `--seconds` and
//!   SIGINT/SIGTERM.
//!
//! The byte formats and wiring are in `docs/io-bridge.md`.

// Parallel fixed-size arrays (legs, axes, valves) read clearer indexed.
#![allow(clippy::needless_range_loop)]

pub mod can;
pub mod cli;
pub mod error;
pub mod gaps;
pub mod joystick;
pub mod motion;
pub mod publish;
pub mod status;
pub mod timeline;

pub use error::BridgeError;
