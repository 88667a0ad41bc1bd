//! What the workspace's tests share, as a dev-dependency of the crates whose integration
//! tests use it:
//!
//! - [`process`]: the real binaries as child processes (output captured, a line awaited,
//!   killed when dropped), the test's own iceoryx2 ports on a solver's services, unique
//!   service prefixes, an Xvfb display, a `socat` pty pair, the Python helpers;
//! - [`alloc`]: the counting global allocator of the allocation tests (per thread);
//! - [`fixtures`]: inline models and the neutral-command run, the zigzag counter, the
//!   hydraulic cylinder rig and the free-body integrator of the contact tests.
//!
//! The Python clients and peers the tests run are in `tests/python/`
//! ([`process::python_script`]).

pub mod alloc;
pub mod fixtures;
pub mod process;
