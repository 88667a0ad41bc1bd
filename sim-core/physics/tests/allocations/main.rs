//! Allocation tests, one binary with the counting global allocator of sim-testkit (it
//! counts per thread: the tests run in parallel): the step and the contact stage allocate
//! nothing once their data exists.

mod contact;
mod step;

#[global_allocator]
static GLOBAL: sim_testkit::alloc::Counting = sim_testkit::alloc::Counting;
