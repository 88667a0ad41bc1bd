//! The io-bridge tests, one binary: the bridges (timeline, CAN over candump, slcan and
//! SocketCAN, the recorded joystick, the motion platform over UDP) as real processes next to
//! the real solver. The harness is sim-testkit's `process`; what is io-bridge's own is
//! in [`support`].

mod can_candump;
mod can_slcan_solver;
mod can_slcan_unplug;
mod can_socketcan;
mod joystick_recorded;
mod motion_udp;
mod robust_bridges;
mod robust_motion;
mod timeline_solver;

/// sim-testkit's harness, with the `io-bridge` binary of this package and the `sim` beside
/// it.
mod support {
    pub use sim_testkit::process::*;
    use std::path::PathBuf;

    /// The `io-bridge` binary of this package.
    pub const BRIDGE: &str = env!("CARGO_BIN_EXE_io-bridge");

    /// This crate's folder (its `config/`).
    pub fn crate_dir() -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
    }

    /// `sim solver --prefix P --quiet ARGS`, the `sim` beside `io-bridge` (built first if
    /// this cargo run did not build it).
    pub fn spawn_solver(prefix: &str, args: &[&str]) -> Proc {
        let mut a = vec!["--quiet"];
        a.extend_from_slice(args);
        Proc::solver(sim_beside(BRIDGE), prefix, &a)
    }

    /// `io-bridge ARGS`.
    pub fn spawn_bridge(name: &str, args: &[&str]) -> Proc {
        Proc::spawn(name, BRIDGE, args)
    }
}
