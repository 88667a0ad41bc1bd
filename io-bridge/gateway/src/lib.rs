//! The cross-host gateway: carries the solver's iceoryx2 services (`{prefix}/state`,
//! `{prefix}/diagnostics`, `{prefix}/command`, `{prefix}/control`) between hosts over
//! Zenoh and re-publishes them into iceoryx2 on the far side, so that the viewer, the
//! io-bridge and the motion bridge run unchanged on another computer. See
//! `docs/deployment.md`.

pub mod config;
pub mod link;
pub mod run;
pub mod wire;

/// The zenoh crate the gateway is built with (its benchmark's raw Zenoh reference uses the
/// same one).
pub use zenoh;
