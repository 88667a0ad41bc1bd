//! The messages every process exchanges with the solver, the iceoryx2 services that carry
//! them, and the plumbing every process shares: real-time helpers ([`rt`]: clock, periodic
//! timer, latency histogram, counting allocator, pinning and locking, a lock-free
//! [`rt::exchange`]), SIGINT/SIGTERM handling ([`signals`]) and argument parsing ([`cli`]).
//! Nothing here knows the physics: a process that only wants the state layout links this
//! crate and iceoryx2, no more.
//!
//! What this crate owns:
//! - the message types ([`CommandMsg`], [`StateMsg`], [`DiagnosticsMsg`], [`ControlRequest`],
//!   [`ControlResponse`]): `#[repr(C)]`, fixed capacity, plain numbers, a layout version, a
//!   sequence number and a `CLOCK_MONOTONIC` stamp in each. One definition for every
//!   process; the byte layout is in `docs/ipc-layout.md` for non-Rust clients.
//! - the service names under a per-instance prefix ([`service_name`]), so two simulators can
//!   run side by side;
//! - opening the services with the settings all processes must agree on ([`open_command`],
//!   [`open_state`], [`open_diagnostics`], [`open_control`]): safe overflow everywhere, so the
//!   solver never blocks on a consumer, a consumer that falls behind loses only its own
//!   history; exactly the documented settings, whoever creates a service, and a service that
//!   exists with other settings is an error naming what differs and who is attached
//!   ([`IpcError::ServiceSettings`]); one publisher on the state ([`check_no_solver`],
//!   [`IpcError::SolverRunning`]); errors for taken slots name their holders
//!   ([`publishers_of`], [`describe_holders`]);
//! - the ports ([`publisher`], [`subscriber`], [`control_server`], [`control_client`]), an
//!   in-place [`loan`] + [`send`], [`receive_latest`] for "newest command only";
//! - the iceoryx2 configuration ([`config`]) and dead-node cleanup ([`cleanup_dead_nodes`]);
//!   the ids of the services as they are on disk ([`current_service_id`]), to notice one
//!   removed or replaced by another process; connections to peers that failed, counted
//!   instead of logged ([`degradations`]);
//! - the soil bed on `{prefix}/terrain` ([`TerrainMsg`], [`open_terrain`]): the solver's
//!   [`terrain::TerrainTracker`] publishes changed cells and rolling keyframes, a client's
//!   [`terrain::TerrainView`] assembles them into the whole bed;
//! - a blocking control call for tools and tests ([`control_request`]).
//!
//! ```no_run
//! use sim_ipc as ipc;
//! let node = ipc::node("bridge")?;
//! let commands = ipc::publisher(&ipc::open_command(&node, "sim")?)?;
//! let mut cmd = ipc::CommandMsg::default();
//! cmd.seq = 1;
//! cmd.send_time_ns = sim_ipc::rt::monotonic_ns();
//! cmd.channels[0] = 0.5;
//! ipc::publish(&commands, &cmd)?;
//! # Ok::<(), ipc::IpcError>(())
//! ```

pub mod cli;
mod messages;
pub mod rt;
mod services;
pub mod signals;
pub mod terrain;

pub use messages::*;
pub use services::*;

pub use crate::rt::monotonic_ns;
/// The iceoryx2 crate these helpers are built on, for clients that need its types directly.
pub use iceoryx2;

/// The service prefix of the default simulator instance.
pub const DEFAULT_PREFIX: &str = "sim";

/// The services of one simulator instance.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ServiceKind {
    /// [`CommandMsg`], bridges -> solver.
    Command,
    /// [`StateMsg`], solver -> everyone.
    State,
    /// [`DiagnosticsMsg`], solver -> monitors.
    Diagnostics,
    /// [`ControlRequest`] / [`ControlResponse`], request-response on the solver.
    Control,
    /// [`TerrainMsg`], solver (low rate) -> viewers.
    Terrain,
}

impl ServiceKind {
    /// Every kind.
    pub const ALL: [ServiceKind; 5] = [
        ServiceKind::Command,
        ServiceKind::State,
        ServiceKind::Diagnostics,
        ServiceKind::Control,
        ServiceKind::Terrain,
    ];

    /// The last component of the service name.
    pub const fn suffix(self) -> &'static str {
        match self {
            ServiceKind::Command => "command",
            ServiceKind::State => "state",
            ServiceKind::Diagnostics => "diagnostics",
            ServiceKind::Control => "control",
            ServiceKind::Terrain => "terrain",
        }
    }
}

/// The iceoryx2 service name of `kind` for the instance `prefix`: `"{prefix}/command"`,
/// `"{prefix}/state"`, `"{prefix}/diagnostics"`, `"{prefix}/control"`. A trailing `/` on the
/// prefix is ignored.
pub fn service_name(prefix: &str, kind: ServiceKind) -> String {
    format!("{}/{}", prefix.trim_end_matches('/'), kind.suffix())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn service_names_live_under_the_prefix() {
        assert_eq!(service_name("sim", ServiceKind::Command), "sim/command");
        assert_eq!(service_name("sim/", ServiceKind::State), "sim/state");
        assert_eq!(
            service_name("cabin/left", ServiceKind::Diagnostics),
            "cabin/left/diagnostics"
        );
        assert_eq!(service_name("a", ServiceKind::Control), "a/control");
    }

    #[test]
    fn the_workspace_config_is_found_and_never_blocks() {
        let src = config_source().expect("config");
        match src {
            ConfigSource::File(p) => assert!(p.ends_with("config/iceoryx2.toml"), "{p:?}"),
            ConfigSource::Defaults => panic!("config/iceoryx2.toml not found"),
        }
        let c = config().unwrap();
        let d = iceoryx2::config::Config::default();
        use iceoryx2::prelude::BackpressureStrategy::DiscardData;
        assert_eq!(
            c.defaults.publish_subscribe.backpressure_strategy,
            DiscardData
        );
        assert!(c.defaults.publish_subscribe.enable_safe_overflow);
        // Same shared-memory names as a client without the file.
        assert_eq!(c.global.root_path(), d.global.root_path());
        assert_eq!(c.global.prefix, d.global.prefix);
        assert_eq!(c.global.service, d.global.service);
        assert_eq!(c.global.node, d.global.node);
    }

    #[test]
    fn bad_prefix_is_a_named_error() {
        let node = node("ipc_unit_bad_prefix").expect("node");
        let long = "p".repeat(300);
        let Err(e) = open_state(&node, &long) else {
            panic!("a 306-byte service name was accepted");
        };
        assert!(matches!(e, IpcError::InvalidName { .. }), "{e}");
        assert!(e.to_string().contains("255 bytes"), "{e}");
    }

    #[test]
    fn hot_path_errors_do_not_allocate_to_build() {
        // Their payload is Copy data only; Display names the service.
        let e = IpcError::Loan {
            service: ServiceKind::State,
            error: iceoryx2::port::LoanError::OutOfMemory,
        };
        assert!(e.to_string().contains("state"));
    }
}
