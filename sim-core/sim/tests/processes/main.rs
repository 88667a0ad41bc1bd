//! The `sim` binary as real processes, one test binary: the solver, its control service,
//! reconnecting clients, the main job, the Python client, the solver thread's allocations
//! and `sim offline`; poisonous models sent to a running solver (issue 18); the soil bed over the terrain
//! service (issue 15);. The harness is sim-testkit's `process`.

mod allocations;
mod control;
mod main_job;
mod offline_cli;
mod python_client;
mod reconnect;
mod robust_control;
mod robust_ipc;
mod scenario;
mod solver;
mod terrain;

/// The `sim` binary of this package.
const SIM: &str = env!("CARGO_BIN_EXE_sim");
