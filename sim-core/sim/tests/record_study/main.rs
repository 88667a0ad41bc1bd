//! Recording, replay and design studies, one test binary: `sim record` / `sim replay` over
//! real processes and `sim study` sweeps.

mod record_replay;
mod study_sweep;

/// The `sim` binary of this package.
const SIM: &str = env!("CARGO_BIN_EXE_sim");
