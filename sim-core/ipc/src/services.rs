//! Opening the services with the settings every process must agree on, and the ports.

use super::messages::StateMsg;
use super::messages::{
    CommandMsg, ControlRequest, ControlResponse, DiagnosticsMsg, Message, TerrainMsg,
};
use super::{ServiceKind, service_name};
use iceoryx2::config::Config;
use iceoryx2::node::{Node, NodeBuilder, NodeState, NodeView};
use iceoryx2::port::client::Client;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::server::Server;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::{
    DegradationAction, DegradationCause, DegradationInfo, LoanError, ReceiveError, SendError,
};
use iceoryx2::prelude::{
    BackpressureStrategy, CallbackProgression, FilePath, MessagingPattern, NodeName,
    SemanticString, ServiceName,
};
use iceoryx2::sample::Sample;
use iceoryx2::sample_mut::SampleMut;
use iceoryx2::service::Service as _;
use iceoryx2::service::port_factory::PortFactory as _;
use iceoryx2::service::static_config::publish_subscribe::StaticConfig as PubSubConfig;
use iceoryx2::service::static_config::request_response::StaticConfig as ControlConfig;
use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

/// The iceoryx2 service flavour every process uses: inter-process, shared memory.
pub type Ipc = iceoryx2::service::ipc::Service;
/// An opened publish-subscribe service carrying `T`.
pub type PubSub<T> = iceoryx2::service::port_factory::publish_subscribe::PortFactory<Ipc, T, ()>;
/// The opened control request-response service.
pub type ControlService = iceoryx2::service::port_factory::request_response::PortFactory<
    Ipc,
    ControlRequest,
    (),
    ControlResponse,
    (),
>;
/// The solver's end of the control service.
pub type ControlServer = Server<Ipc, ControlRequest, (), ControlResponse, ()>;
/// A client's end of the control service.
pub type ControlClient = Client<Ipc, ControlRequest, (), ControlResponse, ()>;

/// What went wrong, with the service it concerns and a hint at the usual cause.
///
/// The variants on the per-step path (`Loan`, `Send`, `Receive`) hold only `Copy` data, so
/// building them never allocates.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum IpcError {
    /// A service prefix or node name iceoryx2 does not accept.
    InvalidName { name: String, reason: String },
    /// The iceoryx2 config file exists but cannot be read.
    Config { path: PathBuf, reason: String },
    /// The node (this process's iceoryx2 identity) could not be created.
    Node { name: String, reason: String },
    /// A service could not be opened or created.
    OpenService { service: String, reason: String },
    /// The service exists with settings other than the documented ones (someone created it
    /// differently): which settings differ, and the processes attached to it.
    ServiceSettings {
        service: String,
        /// `max_publishers 1 (documented 4), ...`.
        differences: String,
        /// `node "x" (pid 12), ...`.
        holders: String,
    },
    /// Another process already publishes the state of this prefix: a solver runs there.
    SolverRunning {
        prefix: String,
        /// The publishers of `{prefix}/state`: `node "sim_solver" (pid 12)`.
        holders: String,
    },
    /// A publisher, subscriber, server or client could not be created.
    CreatePort {
        service: String,
        port: &'static str,
        reason: String,
    },
    /// Listing or cleaning up nodes failed.
    Nodes { reason: String },
    /// No sample could be loaned from the publisher's shared memory.
    Loan {
        service: ServiceKind,
        error: LoanError,
    },
    /// A sample could not be delivered.
    Send {
        service: ServiceKind,
        error: SendError,
    },
    /// A sample could not be received.
    Receive {
        service: ServiceKind,
        error: ReceiveError,
    },
    /// A control request could not be sent or its response not received.
    Request { reason: String },
    /// No control server answered within the time given.
    NoAnswer {
        /// How long the client waited.
        waited: Duration,
        /// Whether any server had received the request.
        reached_server: bool,
    },
}

/// The usual cause behind an iceoryx2 error name.
fn hint(reason: &str) -> &'static str {
    const HINTS: &[(&str, &str)] = &[
        // More specific names first: the first substring match wins.
        (
            "ExceedsMaximumLength",
            "names are limited to 255 bytes (services) / 128 bytes (nodes)",
        ),
        (
            "IncompatibleTypes",
            "the service exists with another message type or size: a process built against a \
             different sim-core layout (LAYOUT_VERSION / MAX_* constants) is running; rebuild \
             it or stop it",
        ),
        (
            "IncompatiblePayload",
            "the service exists with another message type or size: a process built against a \
             different sim-core layout is running",
        ),
        (
            "IncompatibleMessagingPattern",
            "a service of the same name exists with another messaging pattern",
        ),
        (
            "IncompatibleOverflowBehavior",
            "the service was created with other settings; every process must open it through \
             sim_ipc (or request at most the documented settings)",
        ),
        (
            "DoesNotSupport",
            "the service was created with smaller limits than requested; every process must \
             open it through sim_ipc (or request at most the documented settings)",
        ),
        (
            "ExceedsMax",
            "too many ports or nodes on the service: crashed processes may still hold slots, \
             sim_ipc::cleanup_dead_nodes() frees them",
        ),
        (
            "InsufficientPermissions",
            "the shared memory belongs to another user",
        ),
        (
            "VersionMismatch",
            "created by another iceoryx2 version; all processes (Rust crate, Python package) \
             must use iceoryx2 0.10",
        ),
        (
            "Corrupted",
            "stale resources of a crashed process: run sim_ipc::cleanup_dead_nodes(), or \
             remove /tmp/iceoryx2 and /dev/shm/iox2_* when nothing runs",
        ),
        (
            "HangsInCreation",
            "a process crashed while creating the service: run \
             sim_ipc::cleanup_dead_nodes()",
        ),
        (
            "InvalidContent",
            "the name is empty or has invalid characters",
        ),
    ];
    HINTS
        .iter()
        .find(|(k, _)| reason.contains(k))
        .map_or("", |(_, h)| h)
}

fn with_hint(f: &mut fmt::Formatter<'_>, reason: &str) -> fmt::Result {
    let h = hint(reason);
    if h.is_empty() {
        write!(f, "{reason}")
    } else {
        write!(f, "{reason} ({h})")
    }
}

impl fmt::Display for IpcError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            IpcError::InvalidName { name, reason } => {
                write!(f, "invalid iceoryx2 name {name:?}: ")?;
                with_hint(f, reason)
            }
            IpcError::Config { path, reason } => {
                write!(
                    f,
                    "cannot read iceoryx2 config {}: {reason}",
                    path.display()
                )
            }
            IpcError::Node { name, reason } => {
                write!(f, "cannot create iceoryx2 node {name:?}: ")?;
                with_hint(f, reason)
            }
            IpcError::OpenService { service, reason } => {
                write!(f, "cannot open or create service {service:?}: ")?;
                with_hint(f, reason)
            }
            IpcError::ServiceSettings {
                service,
                differences,
                holders,
            } => write!(
                f,
                "service {service:?} exists with settings other than the documented ones \
                 (docs/ipc-layout.md): {differences}; another process created it differently, \
                 attached: {holders}. Stop that process (services opened through sim_ipc, or \
                 with `.open()`, never differ); the service goes when its last process does"
            ),
            IpcError::SolverRunning { prefix, holders } => write!(
                f,
                "a solver already runs on prefix '{}': {holders} publishes '{}' (it allows \
                 one publisher); stop it, or start this one with another --prefix",
                prefix.trim_end_matches('/'),
                super::service_name(prefix, ServiceKind::State)
            ),
            IpcError::CreatePort {
                service,
                port,
                reason,
            } => {
                write!(f, "cannot create a {port} on {service:?}: ")?;
                with_hint(f, reason)
            }
            IpcError::Nodes { reason } => write!(f, "cannot list iceoryx2 nodes: {reason}"),
            IpcError::Loan { service, error } => write!(
                f,
                "cannot loan a {} sample: {error:?} (all samples of the publisher are in use)",
                service.suffix()
            ),
            IpcError::Send { service, error } => {
                write!(f, "cannot send a {} sample: {error:?}", service.suffix())
            }
            IpcError::Receive { service, error } => {
                write!(f, "cannot receive a {} sample: {error:?}", service.suffix())
            }
            IpcError::Request { reason } => write!(f, "control request failed: {reason}"),
            IpcError::NoAnswer {
                waited,
                reached_server,
            } => {
                if *reached_server {
                    write!(
                        f,
                        "the solver received the control request but did not answer within \
                         {waited:?}"
                    )
                } else {
                    write!(
                        f,
                        "no solver serves the control service (waited {waited:?}): is `sim \
                         solver` running with this --prefix?"
                    )
                }
            }
        }
    }
}

impl std::error::Error for IpcError {}

/// Where [`config`] took the iceoryx2 configuration from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ConfigSource {
    /// This file.
    File(PathBuf),
    /// No file found: iceoryx2's built-in defaults (identical to `config/iceoryx2.toml`).
    Defaults,
}

/// Environment variable naming an iceoryx2 config file to use instead of the lookup.
pub const CONFIG_ENV: &str = "SIM_IOX2_CONFIG";

fn find_config_file() -> Option<PathBuf> {
    let rel = Path::new("config").join("iceoryx2.toml");
    if let Ok(cwd) = std::env::current_dir() {
        // iceoryx2's own first choice is ./config/iceoryx2.toml; also look in the parents so
        // `cargo test` (run in sim-core/) finds the workspace file.
        for dir in cwd.ancestors() {
            let p = dir.join(&rel);
            if p.is_file() {
                return Some(p);
            }
        }
    }
    let built = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(&rel);
    built.is_file().then_some(built)
}

fn load_config() -> Result<(&'static Config, ConfigSource), IpcError> {
    static DEFAULTS: OnceLock<Config> = OnceLock::new();
    let path = match std::env::var_os(CONFIG_ENV) {
        Some(p) => Some(PathBuf::from(p)),
        None => find_config_file(),
    };
    let Some(path) = path else {
        return Ok((
            DEFAULTS.get_or_init(Config::default),
            ConfigSource::Defaults,
        ));
    };
    let path = path.canonicalize().map_err(|e| IpcError::Config {
        path: path.clone(),
        reason: e.to_string(),
    })?;
    let fail = |reason: String| IpcError::Config {
        path: path.clone(),
        reason,
    };
    let bytes = path.as_os_str().as_encoded_bytes();
    let file = FilePath::new(bytes).map_err(|e| fail(format!("{e:?}")))?;
    // Installs it as iceoryx2's global config too, so nothing inside iceoryx2 falls back to
    // its own lookup (which warns when the working directory has no config/).
    let cfg = Config::setup_global_config_from_file(&file).map_err(|e| fail(format!("{e:?}")))?;
    Ok((cfg, ConfigSource::File(path)))
}

fn config_result() -> &'static Result<(&'static Config, ConfigSource), IpcError> {
    static CONFIG: OnceLock<Result<(&'static Config, ConfigSource), IpcError>> = OnceLock::new();
    CONFIG.get_or_init(load_config)
}

/// The iceoryx2 configuration every node of this process uses, loaded once: the file named
/// by `$SIM_IOX2_CONFIG`, else the first `config/iceoryx2.toml` in the working directory or
/// its parents, else the workspace's `config/iceoryx2.toml`, else iceoryx2's defaults.
pub fn config() -> Result<&'static Config, IpcError> {
    config_result()
        .as_ref()
        .map(|(c, _)| *c)
        .map_err(Clone::clone)
}

/// Where [`config`] came from.
pub fn config_source() -> Result<&'static ConfigSource, IpcError> {
    config_result()
        .as_ref()
        .map(|(_, s)| s)
        .map_err(Clone::clone)
}

/// A node (this process's iceoryx2 identity) named `name`, with [`config`]. Creating a node
/// also removes the stale resources of dead nodes (`cleanup-dead-nodes-on-creation`).
pub fn node(name: &str) -> Result<Node<Ipc>, IpcError> {
    let cfg = config()?;
    let node_name = NodeName::new(name).map_err(|e| IpcError::InvalidName {
        name: name.to_owned(),
        reason: format!("{e:?}"),
    })?;
    NodeBuilder::new()
        .name(&node_name)
        .config(cfg)
        .create::<Ipc>()
        .map_err(|e| IpcError::Node {
            name: name.to_owned(),
            reason: format!("{e:?}"),
        })
}

/// The settings of a publish-subscribe service. Every process opens a service with the same
/// values (through this module); a non-Rust client must request at most these.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PubSubQos {
    pub max_publishers: usize,
    pub max_subscribers: usize,
    pub max_nodes: usize,
    /// Samples a late subscriber receives at connect.
    pub history_size: usize,
    /// Per-subscriber queue; with safe overflow the oldest sample is overwritten when full,
    /// so the publisher never blocks.
    pub subscriber_max_buffer_size: usize,
    pub subscriber_max_borrowed_samples: usize,
}

/// Command: a few bridges publish, the solver (and a recorder) subscribe. No history: a
/// solver that (re)starts acts only on fresh commands.
pub const COMMAND_QOS: PubSubQos = PubSubQos {
    max_publishers: 4,
    max_subscribers: 4,
    max_nodes: 16,
    history_size: 0,
    subscriber_max_buffer_size: 8,
    subscriber_max_borrowed_samples: 2,
};

/// State: the solver is its only publisher (one solver per prefix: a second one, or a
/// process publishing fake states, cannot join), many consumers subscribe; a late subscriber
/// gets the newest state at once.
pub const STATE_QOS: PubSubQos = PubSubQos {
    max_publishers: 1,
    max_subscribers: 16,
    max_nodes: 32,
    history_size: 1,
    subscriber_max_buffer_size: 16,
    subscriber_max_borrowed_samples: 2,
};

/// Diagnostics: the solver publishes (the only publisher), low rate, a few consumers.
pub const DIAGNOSTICS_QOS: PubSubQos = PubSubQos {
    max_publishers: 1,
    max_subscribers: 8,
    max_nodes: 16,
    history_size: 1,
    subscriber_max_buffer_size: 4,
    subscriber_max_borrowed_samples: 2,
};

/// Terrain: the solver publishes (the only publisher) at a low rate, a few messages a tick;
/// no history (a late subscriber has the whole bed from the rolling keyframes within a
/// keyframe period); a queue of 32 holds several ticks for a slow viewer frame.
pub const TERRAIN_QOS: PubSubQos = PubSubQos {
    max_publishers: 1,
    max_subscribers: 8,
    max_nodes: 16,
    history_size: 0,
    subscriber_max_buffer_size: 32,
    subscriber_max_borrowed_samples: 2,
};

/// The settings of the control request-response service.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ControlQos {
    pub max_servers: usize,
    pub max_clients: usize,
    pub max_nodes: usize,
    pub max_active_requests_per_client: usize,
    pub max_response_buffer_size: usize,
}

/// Control: the solver is the only server, tools and tests are clients.
pub const CONTROL_QOS: ControlQos = ControlQos {
    max_servers: 1,
    max_clients: 8,
    max_nodes: 16,
    max_active_requests_per_client: 4,
    max_response_buffer_size: 4,
};

/// The settings of the service of `kind` (`None` for [`ServiceKind::Control`]).
pub const fn pubsub_qos(kind: ServiceKind) -> Option<PubSubQos> {
    match kind {
        ServiceKind::Command => Some(COMMAND_QOS),
        ServiceKind::State => Some(STATE_QOS),
        ServiceKind::Diagnostics => Some(DIAGNOSTICS_QOS),
        ServiceKind::Terrain => Some(TERRAIN_QOS),
        ServiceKind::Control => None,
    }
}

fn iox_service_name(prefix: &str, kind: ServiceKind) -> Result<(String, ServiceName), IpcError> {
    let name = service_name(prefix, kind);
    let sn = ServiceName::new(&name).map_err(|e| IpcError::InvalidName {
        name: name.clone(),
        reason: format!("{e:?}"),
    })?;
    Ok((name, sn))
}

/// A message type that travels on a publish-subscribe service.
pub trait Topic: Message {
    /// Its service.
    const KIND: ServiceKind;
    /// The settings of its service.
    const QOS: PubSubQos;
    /// Names the sending publisher in the message, if the message has a place for it and it
    /// is not named yet ([`CommandMsg::publisher_id`]).
    fn name_publisher(&mut self, _tag: u32) {}
}

impl Topic for CommandMsg {
    const KIND: ServiceKind = ServiceKind::Command;
    const QOS: PubSubQos = COMMAND_QOS;
    fn name_publisher(&mut self, tag: u32) {
        if self.publisher_id == 0 {
            self.publisher_id = tag;
        }
    }
}
impl Topic for StateMsg {
    const KIND: ServiceKind = ServiceKind::State;
    const QOS: PubSubQos = STATE_QOS;
}
impl Topic for DiagnosticsMsg {
    const KIND: ServiceKind = ServiceKind::Diagnostics;
    const QOS: PubSubQos = DIAGNOSTICS_QOS;
}
impl Topic for TerrainMsg {
    const KIND: ServiceKind = ServiceKind::Terrain;
    const QOS: PubSubQos = TERRAIN_QOS;
}

/// Notes `what` in `d` when the existing service's value is not the documented one.
fn differs(d: &mut Vec<String>, what: &str, is: usize, documented: usize) {
    if is != documented {
        d.push(format!("{what} {is} (documented {documented})"));
    }
}

/// What differs between an existing publish-subscribe service and the documented settings.
fn pubsub_differences(c: &PubSubConfig, q: &PubSubQos) -> Vec<String> {
    let mut d = Vec::new();
    let mut cmp = |what: &str, is: usize, documented: usize| differs(&mut d, what, is, documented);
    cmp("max_publishers", c.max_publishers(), q.max_publishers);
    cmp("max_subscribers", c.max_subscribers(), q.max_subscribers);
    cmp("max_nodes", c.max_nodes(), q.max_nodes);
    cmp("history_size", c.history_size(), q.history_size);
    cmp(
        "subscriber_max_buffer_size",
        c.subscriber_max_buffer_size(),
        q.subscriber_max_buffer_size,
    );
    cmp(
        "subscriber_max_borrowed_samples",
        c.subscriber_max_borrowed_samples(),
        q.subscriber_max_borrowed_samples,
    );
    if !c.has_safe_overflow() {
        d.push("no safe overflow (documented: safe overflow)".to_owned());
    }
    d
}

/// What differs between an existing control service and the documented settings.
fn control_differences(c: &ControlConfig, q: &ControlQos) -> Vec<String> {
    let mut d = Vec::new();
    let mut cmp = |what: &str, is: usize, documented: usize| differs(&mut d, what, is, documented);
    cmp("max_servers", c.max_servers(), q.max_servers);
    cmp("max_clients", c.max_clients(), q.max_clients);
    cmp("max_nodes", c.max_nodes(), q.max_nodes);
    cmp(
        "max_active_requests_per_client",
        c.max_active_requests_per_client(),
        q.max_active_requests_per_client,
    );
    cmp(
        "max_response_buffer_size",
        c.max_response_buffer_size(),
        q.max_response_buffer_size,
    );
    if !c.has_safe_overflow_for_requests() || !c.has_safe_overflow_for_responses() {
        d.push("no safe overflow (documented: safe overflow for requests and responses)".into());
    }
    d
}

fn pattern(kind: ServiceKind) -> MessagingPattern {
    match kind {
        ServiceKind::Control => MessagingPattern::RequestResponse,
        _ => MessagingPattern::PublishSubscribe,
    }
}

/// What differs between the service of `kind` as it exists and the documented settings,
/// and who is attached to it; `None` when it does not exist (or cannot be read).
fn existing_differences(sn: &ServiceName, kind: ServiceKind) -> Option<(Vec<String>, String)> {
    let cfg = config().ok()?;
    let details = Ipc::details(sn, cfg, pattern(kind)).ok()??;
    let differences = match pubsub_qos(kind) {
        Some(q) => pubsub_differences(details.static_details.publish_subscribe(), &q),
        None => control_differences(details.static_details.request_response(), &CONTROL_QOS),
    };
    let holders = details
        .dynamic_details
        .map(|d| d.nodes.iter().filter_map(holder_of).collect::<Vec<_>>())
        .unwrap_or_default();
    Some((differences, describe_holders(&holders)))
}

/// The error of a failed open: the settings that differ when the service exists otherwise.
fn open_error(name: String, sn: &ServiceName, kind: ServiceKind, reason: String) -> IpcError {
    match existing_differences(sn, kind) {
        Some((differences, holders)) if !differences.is_empty() => IpcError::ServiceSettings {
            service: name,
            differences: differences.join(", "),
            holders,
        },
        _ => IpcError::OpenService {
            service: name,
            reason,
        },
    }
}

/// Opens (or creates) the publish-subscribe service for `T` under `prefix`, with the settings
/// of [`pubsub_qos`]: safe overflow, so a publisher never blocks on a slow subscriber. Whoever
/// creates it, it has exactly these settings: a service that exists with any other setting
/// (created by some other process) is an [`IpcError::ServiceSettings`] naming what differs
/// and who is attached, never opened.
pub fn open_topic<T: Topic>(node: &Node<Ipc>, prefix: &str) -> Result<PubSub<T>, IpcError> {
    let (name, sn) = iox_service_name(prefix, T::KIND)?;
    let q = T::QOS;
    let service = node
        .service_builder(&sn)
        .publish_subscribe::<T>()
        .enable_safe_overflow(true)
        .history_size(q.history_size)
        .subscriber_max_buffer_size(q.subscriber_max_buffer_size)
        .subscriber_max_borrowed_samples(q.subscriber_max_borrowed_samples)
        .max_publishers(q.max_publishers)
        .max_subscribers(q.max_subscribers)
        .max_nodes(q.max_nodes)
        .open_or_create()
        .map_err(|e| open_error(name.clone(), &sn, T::KIND, format!("{e:?}")))?;
    let differences = pubsub_differences(service.static_config(), &q);
    if !differences.is_empty() {
        let holders = holders_of_nodes(|cb| service.nodes(cb));
        return Err(IpcError::ServiceSettings {
            service: name,
            differences: differences.join(", "),
            holders: describe_holders(&holders),
        });
    }
    Ok(service)
}

/// `{prefix}/command`.
pub fn open_command(node: &Node<Ipc>, prefix: &str) -> Result<PubSub<CommandMsg>, IpcError> {
    open_topic(node, prefix)
}

/// `{prefix}/state`.
pub fn open_state(node: &Node<Ipc>, prefix: &str) -> Result<PubSub<StateMsg>, IpcError> {
    open_topic(node, prefix)
}

/// `{prefix}/diagnostics`.
pub fn open_diagnostics(
    node: &Node<Ipc>,
    prefix: &str,
) -> Result<PubSub<DiagnosticsMsg>, IpcError> {
    open_topic(node, prefix)
}

/// `{prefix}/terrain`.
pub fn open_terrain(node: &Node<Ipc>, prefix: &str) -> Result<PubSub<TerrainMsg>, IpcError> {
    open_topic(node, prefix)
}

/// `{prefix}/control`: request-response with safe overflow on both sides, exactly the
/// documented settings (see [`open_topic`]).
pub fn open_control(node: &Node<Ipc>, prefix: &str) -> Result<ControlService, IpcError> {
    let (name, sn) = iox_service_name(prefix, ServiceKind::Control)?;
    let q = CONTROL_QOS;
    let service = node
        .service_builder(&sn)
        .request_response::<ControlRequest, ControlResponse>()
        .enable_safe_overflow_for_requests(true)
        .enable_safe_overflow_for_responses(true)
        .max_servers(q.max_servers)
        .max_clients(q.max_clients)
        .max_nodes(q.max_nodes)
        .max_active_requests_per_client(q.max_active_requests_per_client)
        .max_response_buffer_size(q.max_response_buffer_size)
        .open_or_create()
        .map_err(|e| open_error(name.clone(), &sn, ServiceKind::Control, format!("{e:?}")))?;
    let differences = control_differences(service.static_config(), &q);
    if !differences.is_empty() {
        let holders = holders_of_nodes(|cb| service.nodes(cb));
        return Err(IpcError::ServiceSettings {
            service: name,
            differences: differences.join(", "),
            holders: describe_holders(&holders),
        });
    }
    Ok(service)
}

/// A process attached to a service: its node's name and process id.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Holder {
    /// The iceoryx2 node name (empty when the node has none or its details are unreadable).
    pub node: String,
    /// The process id (-1 when unknown).
    pub pid: i32,
    /// Whether the process is alive (a dead one holds its slots until a dead-node cleanup).
    pub alive: bool,
}

impl fmt::Display for Holder {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "node {:?} (pid {}", self.node, self.pid)?;
        if !self.alive {
            write!(f, ", dead")?;
        }
        write!(f, ")")
    }
}

fn holder_of(state: &NodeState<Ipc>) -> Option<Holder> {
    let (view_id, details, alive) = match state {
        NodeState::Alive(v) => (*v.id(), v.details().clone(), true),
        NodeState::Dead(v) => (*v.id(), v.details().clone(), false),
        NodeState::Inaccessible(id) | NodeState::Undefined(id) => (*id, None, true),
    };
    let pid = details
        .as_ref()
        .map(|d| d.process_id().value())
        .or_else(|| view_id.pid::<Ipc>().ok().map(|p| p.value()))
        .unwrap_or(-1);
    let node = details
        .map(|d| d.name().as_str().to_owned())
        .unwrap_or_default();
    Some(Holder { node, pid, alive })
}

/// The holders of the nodes a `list` callback walks.
fn holders_of_nodes<E>(
    list: impl FnOnce(&mut dyn FnMut(NodeState<Ipc>) -> CallbackProgression) -> Result<(), E>,
) -> Vec<Holder> {
    let mut out = Vec::new();
    let _ = list(&mut |state| {
        out.extend(holder_of(&state));
        CallbackProgression::Continue
    });
    out
}

/// `node "a" (pid 1), node "b" (pid 2)`, counting repeats: `node "a" (pid 1) x4`.
pub fn describe_holders(holders: &[Holder]) -> String {
    if holders.is_empty() {
        return "no process".to_owned();
    }
    let mut seen: Vec<(&Holder, usize)> = Vec::new();
    for h in holders {
        match seen.iter_mut().find(|(s, _)| *s == h) {
            Some((_, n)) => *n += 1,
            None => seen.push((h, 1)),
        }
    }
    seen.iter()
        .map(|(h, n)| {
            if *n > 1 {
                format!("{h} x{n}")
            } else {
                h.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// The processes whose publishers are on `service`, one entry per publisher.
pub fn publishers_of<T: Topic>(service: &PubSub<T>) -> Vec<Holder> {
    let mut ids = Vec::new();
    service.dynamic_config().list_publishers(|p| {
        ids.push(p.node_id);
        CallbackProgression::Continue
    });
    port_holders(service, &ids)
}

/// The processes whose subscribers are on `service`, one entry per subscriber.
pub fn subscribers_of<T: Topic>(service: &PubSub<T>) -> Vec<Holder> {
    let mut ids = Vec::new();
    service.dynamic_config().list_subscribers(|p| {
        ids.push(p.node_id);
        CallbackProgression::Continue
    });
    port_holders(service, &ids)
}

fn port_holders<T: Topic>(
    service: &PubSub<T>,
    ids: &[iceoryx2::identifiers::UniqueNodeId],
) -> Vec<Holder> {
    let mut nodes = Vec::new();
    let _ = service.nodes(|state| {
        let id = *state.node_id();
        nodes.extend(holder_of(&state).map(|h| (id, h)));
        CallbackProgression::Continue
    });
    ids.iter()
        .map(|id| {
            nodes
                .iter()
                .find(|(n, _)| n == id)
                .map(|(_, h)| h.clone())
                .unwrap_or_else(|| Holder {
                    node: String::new(),
                    pid: id.pid::<Ipc>().map_or(-1, |p| p.value()),
                    alive: true,
                })
        })
        .collect()
}

/// Checks that no solver runs on `prefix`: [`IpcError::SolverRunning`] naming the process
/// that publishes `{prefix}/state` when one does. Opens the state service (never creates it)
/// with a short-lived node of its own; any other problem is left to the real open.
pub fn check_no_solver(prefix: &str) -> Result<(), IpcError> {
    let (_, sn) = iox_service_name(prefix, ServiceKind::State)?;
    let probe = node("sim_probe")?;
    let Ok(service) = probe
        .service_builder(&sn)
        .publish_subscribe::<StateMsg>()
        .open()
    else {
        return Ok(());
    };
    let publishers = publishers_of(&service);
    if publishers.iter().any(|h| h.alive) {
        return Err(IpcError::SolverRunning {
            prefix: prefix.to_owned(),
            holders: describe_holders(&publishers),
        });
    }
    Ok(())
}

/// The id iceoryx2 gave the service of `kind` under `prefix` when it was created, as it is
/// now (`None`: no such service). A service removed and created again has a new id.
pub fn current_service_id(prefix: &str, kind: ServiceKind) -> Result<Option<u128>, IpcError> {
    let (_, sn) = iox_service_name(prefix, kind)?;
    let cfg = config()?;
    Ipc::details(&sn, cfg, pattern(kind))
        .map(|d| d.map(|d| d.static_details.unique_service_id().value()))
        .map_err(|e| IpcError::Nodes {
            reason: format!("reading {}: {e:?}", sn.as_str()),
        })
}

/// The id of an opened publish-subscribe service (compare with [`current_service_id`]).
pub fn service_id<T: Topic>(service: &PubSub<T>) -> u128 {
    service.unique_service_id().value()
}

/// The id of the opened control service (compare with [`current_service_id`]).
pub fn control_service_id(service: &ControlService) -> u128 {
    service.unique_service_id().value()
}

fn port_error(kind: ServiceKind, port: &'static str, e: impl fmt::Debug) -> IpcError {
    IpcError::CreatePort {
        service: kind.suffix().to_owned(),
        port,
        reason: format!("{e:?}"),
    }
}

/// A port error that, when every slot is taken, names who holds them.
fn slots_error(
    kind: ServiceKind,
    port: &'static str,
    e: impl fmt::Debug,
    max: usize,
    holders: impl FnOnce() -> Vec<Holder>,
) -> IpcError {
    let mut err = port_error(kind, port, e);
    if let IpcError::CreatePort { reason, .. } = &mut err
        && reason.contains("ExceedsMax")
    {
        reason.push_str(&format!(
            "; its {max} {port} slot(s) are held by {}",
            describe_holders(&holders())
        ));
    }
    err
}

static DEGRADATIONS: AtomicU64 = AtomicU64::new(0);

/// iceoryx2 calls this when a port cannot connect to a new peer (the peer died or is being
/// removed, or its connection file is damaged). The default handler logs a warning that
/// formats the whole port (~9 KB, allocating) on the thread that sends or receives; this
/// one only counts (see [`degradations`]) and carries on without that peer.
fn count_degradation(_: DegradationCause, _: &DegradationInfo) -> DegradationAction {
    DEGRADATIONS.fetch_add(1, Ordering::Relaxed);
    DegradationAction::Ignore
}

/// Connections to peers that this process's ports could not establish (see
/// `docs/ipc-layout.md`, "What the hot path can log or allocate").
pub fn degradations() -> u64 {
    DEGRADATIONS.load(Ordering::Relaxed)
}

/// A publisher that never blocks: a full subscriber queue loses its oldest sample. On a
/// service that allows one publisher ([`STATE_QOS`]) a second one is refused, naming the
/// first.
pub fn publisher<T: Topic>(service: &PubSub<T>) -> Result<Publisher<Ipc, T, ()>, IpcError> {
    service
        .publisher_builder()
        .backpressure_strategy(BackpressureStrategy::DiscardData)
        .max_loaned_samples(2)
        .set_degradation_handler(count_degradation)
        .create()
        .map_err(|e| {
            slots_error(
                T::KIND,
                "publisher",
                e,
                service.static_config().max_publishers(),
                || publishers_of(service),
            )
        })
}

/// A subscriber with a queue of `buffer` samples (at most the service's
/// `subscriber_max_buffer_size`; `None` takes that maximum).
pub fn subscriber<T: Topic>(
    service: &PubSub<T>,
    buffer: Option<usize>,
) -> Result<Subscriber<Ipc, T, ()>, IpcError> {
    let mut b = service
        .subscriber_builder()
        .set_degradation_handler(count_degradation);
    if let Some(n) = buffer {
        b = b.buffer_size(n);
    }
    b.create().map_err(|e| {
        slots_error(
            T::KIND,
            "subscriber",
            e,
            service.static_config().max_subscribers(),
            || subscribers_of(service),
        )
    })
}

/// The solver's control server; it never blocks on a client that does not collect answers.
pub fn control_server(service: &ControlService) -> Result<ControlServer, IpcError> {
    service
        .server_builder()
        .backpressure_strategy(BackpressureStrategy::DiscardData)
        .set_request_degradation_handler(count_degradation)
        .set_response_degradation_handler(count_degradation)
        .create()
        .map_err(|e| {
            slots_error(
                ServiceKind::Control,
                "server",
                e,
                service.static_config().max_servers(),
                || holders_of_nodes(|cb| service.nodes(cb)),
            )
        })
}

/// A control client.
pub fn control_client(service: &ControlService) -> Result<ControlClient, IpcError> {
    service
        .client_builder()
        .backpressure_strategy(BackpressureStrategy::DiscardData)
        .set_request_degradation_handler(count_degradation)
        .set_response_degradation_handler(count_degradation)
        .create()
        .map_err(|e| {
            slots_error(
                ServiceKind::Control,
                "client",
                e,
                service.static_config().max_clients(),
                || holders_of_nodes(|cb| service.nodes(cb)),
            )
        })
}

/// A publisher's id folded into the `u32` of [`CommandMsg::publisher_id`] (never 0).
pub fn publisher_tag(id: iceoryx2::identifiers::UniquePublisherId) -> u32 {
    let v = id.value();
    let t = (v as u32) ^ ((v >> 32) as u32) ^ ((v >> 64) as u32) ^ ((v >> 96) as u32);
    if t == 0 { 1 } else { t }
}

/// Loans a sample in shared memory, zeroed and with its header filled, to be written in
/// place and sent with [`send`]: no copy of the message through the stack.
pub fn loan<T: Topic>(
    publisher: &Publisher<Ipc, T, ()>,
) -> Result<SampleMut<Ipc, T, ()>, IpcError> {
    let mut s = publisher.loan_uninit().map_err(|error| IpcError::Loan {
        service: T::KIND,
        error,
    })?;
    // SAFETY: `T: Message` guarantees that all-zero bytes are a valid `T`.
    let mut s = unsafe {
        s.payload_mut().as_mut_ptr().write_bytes(0, 1);
        s.assume_init()
    };
    s.payload_mut().init_header();
    s.payload_mut()
        .name_publisher(publisher_tag(publisher.id()));
    Ok(s)
}

/// Sends a loaned sample; returns the number of subscribers it reached.
pub fn send<T: Topic>(sample: SampleMut<Ipc, T, ()>) -> Result<usize, IpcError> {
    sample.send().map_err(|error| IpcError::Send {
        service: T::KIND,
        error,
    })
}

/// Copies `msg` into a loaned sample and sends it.
pub fn publish<T: Topic>(publisher: &Publisher<Ipc, T, ()>, msg: &T) -> Result<usize, IpcError> {
    let s = publisher.loan_uninit().map_err(|error| IpcError::Loan {
        service: T::KIND,
        error,
    })?;
    let mut s = s.write_payload(*msg);
    s.payload_mut()
        .name_publisher(publisher_tag(publisher.id()));
    send(s)
}

/// The newest sample waiting, and how many older ones were passed over to reach it.
pub struct Latest<T: Topic> {
    /// The newest sample (zero-copy: it reads the shared memory).
    pub sample: Sample<Ipc, T, ()>,
    /// Older samples received and dropped on the way.
    pub skipped: u32,
}

/// Drains the subscriber's queue without blocking and keeps only the newest sample.
/// `None` when nothing new arrived.
pub fn receive_latest<T: Topic>(
    subscriber: &Subscriber<Ipc, T, ()>,
) -> Result<Option<Latest<T>>, IpcError> {
    receive_latest_noting(subscriber, |_| {})
}

/// [`receive_latest`], showing every sample passed over to `skipped` before it is released
/// (the solver's read of the command: the sequence of every publisher is followed, only the
/// newest command is taken). No allocation.
pub fn receive_latest_noting<T: Topic>(
    subscriber: &Subscriber<Ipc, T, ()>,
    mut skipped: impl FnMut(&T),
) -> Result<Option<Latest<T>>, IpcError> {
    let mut latest: Option<Latest<T>> = None;
    loop {
        match subscriber.receive() {
            Ok(Some(sample)) => {
                let n = match latest.take() {
                    Some(l) => {
                        skipped(l.sample.payload());
                        l.skipped + 1
                    }
                    None => 0,
                };
                // The previous sample is released before the next receive would need it.
                latest = Some(Latest { sample, skipped: n });
            }
            Ok(None) => return Ok(latest),
            Err(error) => {
                return Err(IpcError::Receive {
                    service: T::KIND,
                    error,
                });
            }
        }
    }
}

/// What [`cleanup_dead_nodes`] found and did.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct CleanupReport {
    /// Nodes whose process is alive.
    pub alive: usize,
    /// Dead nodes whose stale resources were removed: (node name, process id).
    pub cleaned: Vec<(String, i32)>,
    /// Dead nodes that could not be cleaned up: (node name, process id, reason).
    pub failed: Vec<(String, i32, String)>,
    /// Nodes this process may not inspect, or in an undefined state.
    pub inaccessible: usize,
}

/// Removes the shared-memory resources left by crashed processes (iceoryx2 dead-node
/// cleanup): lists every node under [`config`] and, for each whose process is gone, removes
/// its stale resources and its ports from every service. Safe to call while other processes
/// run; a node another process is already cleaning up is waited for up to 100 ms.
pub fn cleanup_dead_nodes() -> Result<CleanupReport, IpcError> {
    let cfg = config()?;
    let mut dead = Vec::new();
    let mut report = CleanupReport::default();
    Node::<Ipc>::list(cfg, |state| {
        match state {
            NodeState::Alive(_) => report.alive += 1,
            NodeState::Dead(view) => dead.push(view),
            NodeState::Inaccessible(_) | NodeState::Undefined(_) => report.inaccessible += 1,
        }
        CallbackProgression::Continue
    })
    .map_err(|e| IpcError::Nodes {
        reason: format!("{e:?}"),
    })?;
    for view in dead {
        let (name, pid) = match view.details() {
            Some(d) => (d.name().as_str().to_owned(), d.process_id().value()),
            None => (format!("{:?}", view.id()), -1),
        };
        match view.blocking_remove_stale_resources(Duration::from_millis(100)) {
            Ok(()) => report.cleaned.push((name, pid)),
            Err(e) => report.failed.push((name, pid, format!("{e:?}"))),
        }
    }
    Ok(report)
}

/// The names of the services that currently exist and start with `{prefix}/`.
pub fn list_services(prefix: &str) -> Result<Vec<String>, IpcError> {
    let cfg = config()?;
    let start = format!("{prefix}/");
    let mut names = Vec::new();
    Ipc::list(cfg, |s| {
        let n = s.static_details.name().as_str();
        if n.starts_with(&start) {
            names.push(n.to_owned());
        }
        CallbackProgression::Continue
    })
    .map_err(|e| IpcError::Nodes {
        reason: format!("listing services: {e:?}"),
    })?;
    names.sort();
    Ok(names)
}

/// Sends a control request and waits (polling every millisecond) for its response, at most
/// `timeout`. While no server is connected the request is sent again every 20 ms, so a
/// client may start before the solver; once a server has received it, it is never sent twice
/// (a reset or a reload runs once). Not for the real-time thread.
pub fn control_request(
    client: &ControlClient,
    request: &ControlRequest,
    timeout: Duration,
) -> Result<ControlResponse, IpcError> {
    let start = std::time::Instant::now();
    let mut reached_server = false;
    while start.elapsed() < timeout {
        let pending = client.send_copy(*request).map_err(|e| IpcError::Request {
            reason: format!("send: {e:?}"),
        })?;
        if pending.number_of_server_connections() == 0 {
            drop(pending);
            std::thread::sleep(Duration::from_millis(20));
            continue;
        }
        reached_server = true;
        while start.elapsed() < timeout {
            match pending.receive() {
                Ok(Some(response)) => return Ok(*response.payload()),
                Ok(None) => {
                    if !pending.is_connected() {
                        return Err(IpcError::Request {
                            reason: "the solver went away before answering".to_owned(),
                        });
                    }
                    std::thread::sleep(Duration::from_millis(1));
                }
                Err(e) => {
                    return Err(IpcError::Request {
                        reason: format!("receive: {e:?}"),
                    });
                }
            }
        }
    }
    Err(IpcError::NoAnswer {
        waited: start.elapsed(),
        reached_server,
    })
}

/// `{prefix}/snapshot`: the solver's full state snapshots (bytes of
/// `sim_physics::snapshot`, layout in docs/recording.md), published once a second of sim
/// time for the recorder. Not one of [`ServiceKind`]: its payload is a byte slice whose
/// maximum length the solver fixes at start-up from its model, so it has no fixed
/// [`Message`] layout.
pub const SNAPSHOT_SUFFIX: &str = "snapshot";

/// Snapshot service: the solver publishes (the only publisher) once a second; a recorder or
/// two subscribe; no history; a queue of 4 (4 s) for a writer busy compressing.
pub const SNAPSHOT_QOS: PubSubQos = PubSubQos {
    max_publishers: 1,
    max_subscribers: 2,
    max_nodes: 8,
    history_size: 0,
    subscriber_max_buffer_size: 4,
    subscriber_max_borrowed_samples: 1,
};

/// The opened snapshot service.
pub type SnapshotService =
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<Ipc, [u8], ()>;

/// `"{prefix}/snapshot"`.
pub fn snapshot_service_name(prefix: &str) -> String {
    format!("{}/{SNAPSHOT_SUFFIX}", prefix.trim_end_matches('/'))
}

/// Opens (or creates) `{prefix}/snapshot` with [`SNAPSHOT_QOS`] and safe overflow; a
/// service that exists with other settings is refused, naming what differs.
pub fn open_snapshot(node: &Node<Ipc>, prefix: &str) -> Result<SnapshotService, IpcError> {
    let name = snapshot_service_name(prefix);
    let sn = ServiceName::new(&name).map_err(|e| IpcError::InvalidName {
        name: name.clone(),
        reason: format!("{e:?}"),
    })?;
    let q = SNAPSHOT_QOS;
    let service = node
        .service_builder(&sn)
        .publish_subscribe::<[u8]>()
        .enable_safe_overflow(true)
        .history_size(q.history_size)
        .subscriber_max_buffer_size(q.subscriber_max_buffer_size)
        .subscriber_max_borrowed_samples(q.subscriber_max_borrowed_samples)
        .max_publishers(q.max_publishers)
        .max_subscribers(q.max_subscribers)
        .max_nodes(q.max_nodes)
        .open_or_create()
        .map_err(|e| IpcError::OpenService {
            service: name.clone(),
            reason: format!("{e:?}"),
        })?;
    let differences = pubsub_differences(service.static_config(), &q);
    if !differences.is_empty() {
        let holders = holders_of_nodes(|cb| service.nodes(cb));
        return Err(IpcError::ServiceSettings {
            service: name,
            differences: differences.join(", "),
            holders: describe_holders(&holders),
        });
    }
    Ok(service)
}

/// The solver's snapshot publisher: samples of up to `max_len` bytes, allocated once
/// (static allocation: a larger loan fails instead of growing the segment).
pub fn snapshot_publisher(
    service: &SnapshotService,
    max_len: usize,
) -> Result<Publisher<Ipc, [u8], ()>, IpcError> {
    service
        .publisher_builder()
        .initial_max_slice_len(max_len.max(8))
        .backpressure_strategy(BackpressureStrategy::DiscardData)
        .max_loaned_samples(1)
        .set_degradation_handler(count_degradation)
        .create()
        .map_err(|e| IpcError::OpenService {
            service: "snapshot publisher".to_owned(),
            reason: format!("{e:?}"),
        })
}

/// A snapshot subscriber (the recorder's).
pub fn snapshot_subscriber(
    service: &SnapshotService,
) -> Result<Subscriber<Ipc, [u8], ()>, IpcError> {
    service
        .subscriber_builder()
        .set_degradation_handler(count_degradation)
        .create()
        .map_err(|e| IpcError::OpenService {
            service: "snapshot subscriber".to_owned(),
            reason: format!("{e:?}"),
        })
}
