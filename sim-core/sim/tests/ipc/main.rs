//! The IPC layer, one test binary: the message layouts against docs/ipc-layout.md, a round
//! trip between processes, and the allocations of the solver's per-step IPC calls (with the
//! counting global allocator of sim-testkit, which counts per thread).

mod allocations;
mod layout;
mod roundtrip;

#[global_allocator]
static GLOBAL: sim_testkit::alloc::Counting = sim_testkit::alloc::Counting;
