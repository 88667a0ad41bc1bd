//! The two sides of the gateway. Each is one more iceoryx2 participant on its host (through
//! `sim_ipc`, with the documented service settings: a full queue loses its oldest sample,
//! nothing blocks the solver) and one Zenoh peer.
//!
//! | service | solver side | remote side |
//! | --- | --- | --- |
//! | `{prefix}/state` | subscribes; puts each stream on `{key}/state/{stream}` (decimated) | gets its stream; re-publishes on time states (the only local state publisher) |
//! | `{prefix}/diagnostics` | subscribes; puts `{key}/diagnostics` | re-publishes |
//! | `{prefix}/terrain` | subscribes; puts every message on `{key}/terrain` | re-publishes |
//! | `{prefix}/command` | re-publishes in-order, on-time commands (original `publisher_id`, `seq`) | subscribes; puts `{key}/command` |
//! | `{prefix}/control` | a Zenoh queryable `{key}/control` answered through a control client | the control server; each request is a Zenoh get |
//!
//! Adding a service: a `Topic` type with its `KIND`, then one [`Forward`] on the side that has
//! the iceoryx2 publisher and one [`Republish`] on the other, keyed `{key}/{service}`, and
//! its arm in the remote side's dispatch.

use crate::config::{Config, Role};
use crate::wire::{self, Attachment, Decimator, LateFilter, SeqFilter, WireError};
use sim_ipc::iceoryx2::port::publisher::Publisher as IoxPublisher;
use sim_ipc::iceoryx2::port::subscriber::Subscriber as IoxSubscriber;
use sim_ipc::{
    self as ipc, CommandMsg, ControlRequest, ControlResponse, ControlStatus, DiagnosticsMsg, Ipc,
    Message, StateMsg, TerrainMsg, Topic, monotonic_ns,
};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{RecvTimeoutError, SyncSender, TrySendError, sync_channel};
use std::time::{Duration, Instant};
use zenoh::Wait;
use zenoh::bytes::ZBytes;
use zenoh::qos::{CongestionControl, Priority};

/// Why the gateway stopped.
#[derive(Debug)]
pub enum GatewayError {
    Ipc(ipc::IpcError),
    Zenoh(String),
}

impl std::fmt::Display for GatewayError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            GatewayError::Ipc(e) => write!(f, "iceoryx2: {e}"),
            GatewayError::Zenoh(e) => write!(f, "zenoh: {e}"),
        }
    }
}

impl std::error::Error for GatewayError {}

impl From<ipc::IpcError> for GatewayError {
    fn from(e: ipc::IpcError) -> Self {
        GatewayError::Ipc(e)
    }
}

fn zerr(what: &str) -> impl Fn(zenoh::Error) -> GatewayError + '_ {
    move |e| GatewayError::Zenoh(format!("{what}: {e}"))
}

/// What the gateway counted; printed when it stops.
#[derive(Debug, Default)]
pub struct Counters {
    pub states_out: AtomicU64,
    pub states_in: AtomicU64,
    pub diagnostics: AtomicU64,
    pub terrain: AtomicU64,
    pub commands_out: AtomicU64,
    pub commands_in: AtomicU64,
    pub commands_late: AtomicU64,
    pub commands_out_of_order: AtomicU64,
    pub states_late: AtomicU64,
    pub rejected: AtomicU64,
    pub control: AtomicU64,
    pub control_failed: AtomicU64,
    pub stale_events: AtomicU64,
}

impl Counters {
    fn add(c: &AtomicU64) {
        Self::add_n(c, 1);
    }

    fn add_n(c: &AtomicU64, n: u64) {
        c.fetch_add(n, Ordering::Relaxed);
    }

    pub fn summary(&self) -> String {
        let g = |c: &AtomicU64| c.load(Ordering::Relaxed);
        format!(
            "states out {} in {} (late {}), diagnostics {}, terrain {}, commands out {} in {} \
             (late {}, out of order {}), control {} (failed {}), rejected {}, stale events {}",
            g(&self.states_out),
            g(&self.states_in),
            g(&self.states_late),
            g(&self.diagnostics),
            g(&self.terrain),
            g(&self.commands_out),
            g(&self.commands_in),
            g(&self.commands_late),
            g(&self.commands_out_of_order),
            g(&self.control),
            g(&self.control_failed),
            g(&self.rejected),
            g(&self.stale_events),
        )
    }
}

/// One sample off the wire, as the Zenoh callback hands it to the gateway's loop.
struct Received {
    kind: ipc::ServiceKind,
    payload: Vec<u8>,
    attachment: Option<Vec<u8>>,
    recv_ns: u64,
}

impl Received {
    fn of(kind: ipc::ServiceKind, payload: &ZBytes, attachment: Option<&ZBytes>) -> Received {
        Received {
            kind,
            payload: payload.to_bytes().into_owned(),
            attachment: attachment.map(|a| a.to_bytes().into_owned()),
            recv_ns: monotonic_ns(),
        }
    }
}

/// A random id of this gateway's run (its samples' `session`).
fn session_id() -> u64 {
    let t = monotonic_ns();
    let pid = u64::from(std::process::id());
    let mut x = t ^ (pid << 40) ^ 0x9E37_79B9_7F4A_7C15;
    // splitmix64 finaliser
    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^ (x >> 31)
}

/// A Zenoh publisher of one service, with the gateway attachment on every sample.
struct Outbound<'a> {
    publisher: zenoh::pubsub::Publisher<'a>,
    session: u64,
}

impl Outbound<'_> {
    fn put(&self, payload: &[u8]) -> Result<(), GatewayError> {
        let a = Attachment::new(self.session, monotonic_ns()).encode();
        self.publisher
            .put(ZBytes::from(payload))
            .attachment(ZBytes::from(&a[..]))
            .wait()
            .map_err(zerr("put"))
    }
}

fn outbound<'a>(
    z: &'a zenoh::Session,
    key: String,
    session: u64,
    priority: Priority,
) -> Result<Outbound<'a>, GatewayError> {
    // Drop, never block: a slow or dead link loses samples, it does not stall the loop
    // (and through it nothing upstream). Express: not batched with other samples.
    let publisher = z
        .declare_publisher(key.clone())
        .congestion_control(CongestionControl::Drop)
        .priority(priority)
        .express(true)
        .wait()
        .map_err(|e| GatewayError::Zenoh(format!("declaring publisher {key}: {e}")))?;
    Ok(Outbound { publisher, session })
}

/// A Zenoh subscriber feeding `tx` (a full queue drops the sample: the loop is behind).
fn inbound(
    z: &zenoh::Session,
    key: String,
    kind: ipc::ServiceKind,
    tx: SyncSender<Received>,
) -> Result<zenoh::pubsub::Subscriber<()>, GatewayError> {
    z.declare_subscriber(key.clone())
        .callback(move |sample: zenoh::sample::Sample| {
            let r = Received::of(kind, sample.payload(), sample.attachment());
            match tx.try_send(r) {
                Ok(()) | Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => {}
            }
        })
        .wait()
        .map_err(|e| GatewayError::Zenoh(format!("declaring subscriber {key}: {e}")))
}

/// Checks a received sample: gateway attachment of this version, payload of this layout.
fn decode<T: Message>(r: &Received) -> Result<(Attachment, T), WireError> {
    let a = Attachment::decode(r.attachment.as_deref().unwrap_or(&[]))?;
    let m = wire::message_from::<T>(&r.payload)?;
    Ok((a, m))
}

/// Prints a rejected sample once per kind of error (then counts it quietly).
#[derive(Default)]
struct RejectLog {
    seen: Vec<String>,
}

impl RejectLog {
    fn report(&mut self, key: &str, e: &WireError, counters: &Counters) {
        Counters::add(&counters.rejected);
        let line = format!("gateway: error: {key}: {e}");
        if !self.seen.contains(&line) {
            eprintln!("{line}");
            self.seen.push(line);
        }
    }
}

/// How a [`Forward`] reads its iceoryx2 subscriber.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Take {
    /// Only the newest sample waiting (state, diagnostics: a newer one supersedes it).
    Newest,
    /// Every sample, in order (commands, terrain changes: each one counts).
    All,
}

/// iceoryx2 -> Zenoh: one local subscriber, put on one or more keys, each decimated.
struct Forward<'a, T: Topic> {
    subscriber: IoxSubscriber<Ipc, T, ()>,
    outs: Vec<(Outbound<'a>, Decimator)>,
    take: Take,
}

impl<'a, T: Topic> Forward<'a, T> {
    fn new(
        subscriber: IoxSubscriber<Ipc, T, ()>,
        outs: Vec<(Outbound<'a>, Decimator)>,
        take: Take,
    ) -> Self {
        Forward {
            subscriber,
            outs,
            take,
        }
    }

    /// Forwards what waits; returns how many samples were put.
    fn pump(&mut self) -> Result<u64, GatewayError> {
        let mut puts = 0;
        loop {
            let got = match self.take {
                Take::Newest => ipc::receive_latest(&self.subscriber).map(|l| l.map(|l| l.sample)),
                Take::All => self
                    .subscriber
                    .receive()
                    .map_err(|error| ipc::IpcError::Receive {
                        service: T::KIND,
                        error,
                    }),
            };
            let sample = match got {
                Ok(Some(s)) => s,
                Ok(None) => return Ok(puts),
                Err(e) => {
                    eprintln!("gateway: warning: {e}");
                    return Ok(puts);
                }
            };
            let now = monotonic_ns();
            for (o, dec) in &mut self.outs {
                if dec.take(now) {
                    o.put(wire::bytes_of(sample.payload()))?;
                    puts += 1;
                }
            }
            if self.take == Take::Newest {
                return Ok(puts);
            }
        }
    }
}

/// What became of one received sample in a [`Republish`].
enum Fate<T> {
    /// Re-published into iceoryx2.
    Published(T),
    /// Later than `max_late_ms` against the fastest transit: not re-published.
    Late,
    /// On time, but refused by the caller's check (a command out of order).
    Refused,
    /// Not a message of this wire and layout version (reported).
    Rejected,
}

/// Zenoh -> iceoryx2: one key, checked (versions, lateness) and re-published locally.
struct Republish<T: Topic> {
    key: String,
    publisher: IoxPublisher<Ipc, T, ()>,
    late: LateFilter,
}

impl<T: Topic> Republish<T> {
    fn new(key: String, publisher: IoxPublisher<Ipc, T, ()>, max_late_ms: f64) -> Self {
        Republish {
            key,
            publisher,
            late: LateFilter::new(max_late_ms),
        }
    }

    fn take(
        &mut self,
        r: &Received,
        rejects: &mut RejectLog,
        counters: &Counters,
        accept: impl FnOnce(&T) -> bool,
    ) -> Fate<T> {
        match decode::<T>(r) {
            Err(e) => {
                rejects.report(&self.key, &e, counters);
                Fate::Rejected
            }
            Ok((a, m)) => {
                if !self.late.on_time(a.session, a.send_ns, r.recv_ns) {
                    Fate::Late
                } else if !accept(&m) {
                    Fate::Refused
                } else {
                    if let Err(e) = ipc::publish(&self.publisher, &m) {
                        eprintln!("gateway: warning: re-publishing {}: {e}", T::TYPE_NAME);
                    }
                    Fate::Published(m)
                }
            }
        }
    }
}

/// Runs the gateway until `stop` (or SIGINT/SIGTERM) is set.
pub fn run(
    cfg: &Config,
    stop: &Arc<AtomicBool>,
    counters: &Arc<Counters>,
) -> Result<(), GatewayError> {
    let z = crate::link::open(cfg).map_err(|e| GatewayError::Zenoh(e.to_string()))?;
    println!(
        "gateway: {} side, prefix '{}', keys '{}/**', zenoh id {}, listening on {:?}, \
         connecting to {:?}",
        match cfg.role {
            Role::Solver => "solver",
            Role::Remote => "remote",
        },
        cfg.prefix,
        cfg.key_prefix(),
        z.zid(),
        cfg.zenoh.listen,
        cfg.zenoh.connect
    );
    let r = match cfg.role {
        Role::Solver => solver_side(cfg, &z, stop, counters),
        Role::Remote => remote_side(cfg, &z, stop, counters),
    };
    let _ = z.close().wait();
    r
}

fn stopping(stop: &AtomicBool) -> bool {
    stop.load(Ordering::Relaxed) || ipc::signals::stop_requested()
}

/// A thread that opens its iceoryx2 port (ports stay on the thread that made them) and
/// runs `step` until the gateway stops. A port that cannot be opened is reported and the
/// thread ends (the rest of the gateway goes on).
fn spawn_service_loop<P: 'static>(
    name: &str,
    stop: &Arc<AtomicBool>,
    open: impl FnOnce() -> Result<P, ipc::IpcError> + Send + 'static,
    mut step: impl FnMut(&P) + Send + 'static,
) -> Result<std::thread::JoinHandle<()>, GatewayError> {
    let stop = stop.clone();
    let what = name.to_owned();
    std::thread::Builder::new()
        .name(format!("gateway-{name}"))
        .spawn(move || {
            let port = match open() {
                Ok(p) => p,
                Err(e) => {
                    eprintln!("gateway: error: {what}: {e}");
                    return;
                }
            };
            while !stopping(&stop) {
                step(&port);
            }
        })
        .map_err(|e| GatewayError::Zenoh(format!("{name} thread: {e}")))
}

/// The control service of `prefix` with one port made by `port` (a client or a server),
/// kept with its node and service.
fn open_control_port<P>(
    prefix: &str,
    port: impl FnOnce(&ipc::ControlService) -> Result<P, ipc::IpcError>,
) -> Result<(sim_ipc::iceoryx2::node::Node<Ipc>, ipc::ControlService, P), ipc::IpcError> {
    let node = ipc::node("sim_gateway_control")?;
    let service = ipc::open_control(&node, prefix)?;
    let p = port(&service)?;
    Ok((node, service, p))
}

/// A failed control answer to `req` with `message`.
fn control_failed(req: &ControlRequest, status: ControlStatus, message: &str) -> ControlResponse {
    let mut r = ControlResponse::answer(req, status, "");
    sim_ipc::encode_str_lossy(&mut r.message, message);
    r
}

fn solver_side(
    cfg: &Config,
    z: &zenoh::Session,
    stop: &Arc<AtomicBool>,
    counters: &Arc<Counters>,
) -> Result<(), GatewayError> {
    let key = cfg.key_prefix();
    let session = session_id();
    let node = ipc::node("sim_gateway")?;
    let mut streams = Vec::new();
    for s in &cfg.state.streams {
        let o = outbound(
            z,
            format!("{key}/state/{}", s.name),
            session,
            Priority::RealTime,
        )?;
        streams.push((o, Decimator::new(s.rate_hz)));
    }
    let mut states = Forward::new(
        ipc::subscriber(&ipc::open_state(&node, &cfg.prefix)?, None)?,
        streams,
        Take::Newest,
    );
    let mut diagnostics = if cfg.diagnostics.enabled {
        let o = outbound(z, format!("{key}/diagnostics"), session, Priority::DataHigh)?;
        Some(Forward::new(
            ipc::subscriber(&ipc::open_diagnostics(&node, &cfg.prefix)?, None)?,
            vec![(o, Decimator::new(cfg.diagnostics.rate_hz))],
            Take::Newest,
        ))
    } else {
        None
    };
    let mut terrain = if cfg.terrain.enabled {
        let o = outbound(z, format!("{key}/terrain"), session, Priority::Data)?;
        Some(Forward::new(
            ipc::subscriber(&ipc::open_terrain(&node, &cfg.prefix)?, None)?,
            vec![(o, Decimator::new(0.0))],
            Take::All,
        ))
    } else {
        None
    };
    let mut commands = Republish::<CommandMsg>::new(
        format!("{key}/command"),
        ipc::publisher(&ipc::open_command(&node, &cfg.prefix)?)?,
        cfg.command.max_late_ms,
    );

    let (tx, rx) = sync_channel::<Received>(256);
    let _cmd_sub = if cfg.command.enabled {
        Some(inbound(
            z,
            format!("{key}/command"),
            ipc::ServiceKind::Command,
            tx,
        )?)
    } else {
        drop(tx);
        None
    };

    let control = if cfg.control.enabled {
        Some(spawn_control_queryable(cfg, z, stop, counters)?)
    } else {
        None
    };

    println!("gateway: ready");
    let poll = Duration::from_micros(cfg.poll_us);
    let mut order = SeqFilter::default();
    let mut rejects = RejectLog::default();
    let mut handle = |r: Received| {
        Counters::add(&counters.commands_in);
        match commands.take(&r, &mut rejects, counters, |c| {
            order.in_order(c.publisher_id, c.seq)
        }) {
            Fate::Late => Counters::add(&counters.commands_late),
            Fate::Refused => Counters::add(&counters.commands_out_of_order),
            Fate::Published(_) | Fate::Rejected => {}
        }
    };
    while !stopping(stop) {
        while let Ok(r) = rx.try_recv() {
            handle(r);
        }
        Counters::add_n(&counters.states_out, states.pump()?);
        if let Some(d) = diagnostics.as_mut() {
            Counters::add_n(&counters.diagnostics, d.pump()?);
        }
        if let Some(t) = terrain.as_mut() {
            Counters::add_n(&counters.terrain, t.pump()?);
        }
        match rx.recv_timeout(poll) {
            Ok(r) => handle(r),
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => std::thread::sleep(poll),
        }
    }
    if let Some(t) = control {
        let _ = t.join();
    }
    Ok(())
}

/// The solver side's control: a Zenoh queryable whose queries carry a `ControlRequest` and
/// whose reply is the solver's `ControlResponse` (reliable: queries and replies are never
/// dropped by congestion control; a request goes to the solver at most once).
fn spawn_control_queryable(
    cfg: &Config,
    z: &zenoh::Session,
    stop: &Arc<AtomicBool>,
    counters: &Arc<Counters>,
) -> Result<std::thread::JoinHandle<()>, GatewayError> {
    let key = format!("{}/control", cfg.key_prefix());
    let queryable = z
        .declare_queryable(key.clone())
        .wait()
        .map_err(|e| GatewayError::Zenoh(format!("declaring queryable {key}: {e}")))?;
    let prefix = cfg.prefix.clone();
    // A little less than the remote side's timeout, so that a solver that does not answer
    // is reported back before the remote get gives up.
    let timeout = Duration::from_millis(cfg.control.timeout_ms).mul_f64(0.9);
    let counters = counters.clone();
    let session = session_id();
    let mut rejects = RejectLog::default();
    spawn_service_loop(
        "control",
        stop,
        move || open_control_port(&prefix, ipc::control_client),
        move |(_, _, client)| {
            let query = match queryable.recv_timeout(Duration::from_millis(50)) {
                Ok(Some(q)) => q,
                Ok(None) => return,
                Err(_) => {
                    // The session is closed: nothing more will come.
                    std::thread::sleep(Duration::from_millis(50));
                    return;
                }
            };
            Counters::add(&counters.control);
            let empty = ZBytes::default();
            let r = Received::of(
                ipc::ServiceKind::Control,
                query.payload().unwrap_or(&empty),
                query.attachment(),
            );
            let response = match decode::<ControlRequest>(&r) {
                Err(e) => {
                    rejects.report(&key, &e, &counters);
                    let mut resp = ControlResponse::new();
                    resp.status = ControlStatus::VersionMismatch as u32;
                    sim_ipc::encode_str_lossy(&mut resp.message, &e.to_string());
                    resp
                }
                Ok((_, req)) => match ipc::control_request(client, &req, timeout) {
                    Ok(resp) => resp,
                    Err(e) => {
                        Counters::add(&counters.control_failed);
                        control_failed(&req, ControlStatus::Failed, &format!("gateway: {e}"))
                    }
                },
            };
            let a = Attachment::new(session, monotonic_ns()).encode();
            if let Err(e) = query
                .reply(
                    query.key_expr().clone(),
                    ZBytes::from(wire::bytes_of(&response)),
                )
                .attachment(ZBytes::from(&a[..]))
                .wait()
            {
                eprintln!("gateway: warning: control reply: {e}");
            }
        },
    )
}

fn remote_side(
    cfg: &Config,
    z: &zenoh::Session,
    stop: &Arc<AtomicBool>,
    counters: &Arc<Counters>,
) -> Result<(), GatewayError> {
    let key = cfg.key_prefix();
    let session = session_id();
    let node = ipc::node("sim_gateway")?;
    let state_key = format!("{key}/state/{}", cfg.state.stream);
    let mut states = Republish::<StateMsg>::new(
        state_key.clone(),
        ipc::publisher(&ipc::open_state(&node, &cfg.prefix)?)?,
        cfg.state.max_late_ms,
    );
    // Diagnostics and terrain are not superseded within a few ms: a generous lateness.
    let slow_late_ms = cfg.state.max_late_ms.max(1000.0);
    let mut diagnostics = Republish::<DiagnosticsMsg>::new(
        format!("{key}/diagnostics"),
        ipc::publisher(&ipc::open_diagnostics(&node, &cfg.prefix)?)?,
        slow_late_ms,
    );
    let mut terrain = if cfg.terrain.enabled {
        Some(Republish::<TerrainMsg>::new(
            format!("{key}/terrain"),
            ipc::publisher(&ipc::open_terrain(&node, &cfg.prefix)?)?,
            slow_late_ms,
        ))
    } else {
        None
    };
    let mut commands = if cfg.command.enabled {
        let o = outbound(
            z,
            format!("{key}/command"),
            session,
            Priority::InteractiveHigh,
        )?;
        Some(Forward::new(
            ipc::subscriber(&ipc::open_command(&node, &cfg.prefix)?, None)?,
            vec![(o, Decimator::new(0.0))],
            Take::All,
        ))
    } else {
        None
    };

    let (tx, rx) = sync_channel::<Received>(256);
    let mut subs = vec![inbound(
        z,
        state_key.clone(),
        ipc::ServiceKind::State,
        tx.clone(),
    )?];
    if cfg.diagnostics.enabled {
        subs.push(inbound(
            z,
            format!("{key}/diagnostics"),
            ipc::ServiceKind::Diagnostics,
            tx.clone(),
        )?);
    }
    if cfg.terrain.enabled {
        subs.push(inbound(
            z,
            format!("{key}/terrain"),
            ipc::ServiceKind::Terrain,
            tx.clone(),
        )?);
    }
    drop(tx);

    let control = if cfg.control.enabled {
        Some(spawn_control_server(cfg, z, stop, counters)?)
    } else {
        None
    };

    println!("gateway: ready");
    let poll = Duration::from_micros(cfg.poll_us);
    let stale_after = Duration::from_secs_f64(cfg.state.stale_ms * 1e-3);
    let mut rejects = RejectLog::default();
    let mut last_state: Option<Instant> = None;
    let mut stale = true;
    while !stopping(stop) {
        let first = match rx.recv_timeout(poll) {
            Ok(r) => Some(r),
            Err(RecvTimeoutError::Timeout) => None,
            Err(RecvTimeoutError::Disconnected) => break,
        };
        for r in first
            .into_iter()
            .chain(std::iter::from_fn(|| rx.try_recv().ok()))
        {
            match r.kind {
                ipc::ServiceKind::State => {
                    match states.take(&r, &mut rejects, counters, |_| true) {
                        Fate::Published(s) => {
                            Counters::add(&counters.states_in);
                            last_state = Some(Instant::now());
                            if stale {
                                stale = false;
                                println!("gateway: link: state fresh (seq {})", s.seq);
                            }
                        }
                        Fate::Late => Counters::add(&counters.states_late),
                        Fate::Refused | Fate::Rejected => {}
                    }
                }
                ipc::ServiceKind::Diagnostics => {
                    if let Fate::Published(_) =
                        diagnostics.take(&r, &mut rejects, counters, |_| true)
                    {
                        Counters::add(&counters.diagnostics);
                    }
                }
                ipc::ServiceKind::Terrain => {
                    if let Some(t) = terrain.as_mut()
                        && let Fate::Published(_) = t.take(&r, &mut rejects, counters, |_| true)
                    {
                        Counters::add(&counters.terrain);
                    }
                }
                _ => {}
            }
        }
        if let Some(c) = commands.as_mut() {
            Counters::add_n(&counters.commands_out, c.pump()?);
        }
        if !stale && last_state.is_none_or(|t| t.elapsed() > stale_after) {
            stale = true;
            Counters::add(&counters.stale_events);
            println!(
                "gateway: link: state stale (none for {:.0} ms); nothing is re-published \
                 until the link is back",
                cfg.state.stale_ms
            );
        }
    }
    drop(subs);
    if let Some(t) = control {
        let _ = t.join();
    }
    Ok(())
}

/// The remote side's control: the local iceoryx2 control server (no solver runs on this
/// host); each request becomes a Zenoh get on `{key}/control`, its reply the response.
fn spawn_control_server(
    cfg: &Config,
    z: &zenoh::Session,
    stop: &Arc<AtomicBool>,
    counters: &Arc<Counters>,
) -> Result<std::thread::JoinHandle<()>, GatewayError> {
    let key = format!("{}/control", cfg.key_prefix());
    let prefix = cfg.prefix.clone();
    let timeout = Duration::from_millis(cfg.control.timeout_ms);
    let counters = counters.clone();
    let z = z.clone();
    let session = session_id();
    let mut rejects = RejectLog::default();
    spawn_service_loop(
        "control",
        stop,
        move || open_control_port(&prefix, ipc::control_server),
        move |(_, _, server)| {
            let active = match server.receive() {
                Ok(Some(a)) => a,
                Ok(None) => {
                    std::thread::sleep(Duration::from_millis(1));
                    return;
                }
                Err(e) => {
                    eprintln!("gateway: warning: control receive: {e:?}");
                    std::thread::sleep(Duration::from_millis(10));
                    return;
                }
            };
            Counters::add(&counters.control);
            let req = *active.payload();
            let a = Attachment::new(session, monotonic_ns()).encode();
            let answer = z
                .get(key.clone())
                .payload(ZBytes::from(wire::bytes_of(&req)))
                .attachment(ZBytes::from(&a[..]))
                .congestion_control(CongestionControl::Block)
                .priority(Priority::InteractiveHigh)
                .timeout(timeout)
                .wait();
            let mut response = None;
            match answer {
                Err(e) => eprintln!("gateway: warning: control get: {e}"),
                Ok(replies) => {
                    while response.is_none()
                        && let Ok(reply) = replies.recv()
                    {
                        match reply.result() {
                            Ok(sample) => {
                                let r = Received::of(
                                    ipc::ServiceKind::Control,
                                    sample.payload(),
                                    sample.attachment(),
                                );
                                match decode::<ControlResponse>(&r) {
                                    Ok((_, resp)) => response = Some(resp),
                                    Err(e) => rejects.report(&key, &e, &counters),
                                }
                            }
                            Err(e) => eprintln!("gateway: warning: control reply error: {e:?}"),
                        }
                    }
                }
            }
            let response = response.unwrap_or_else(|| {
                Counters::add(&counters.control_failed);
                control_failed(
                    &req,
                    ControlStatus::Failed,
                    &format!(
                        "gateway: no answer from the solver's gateway on '{key}' within {} ms",
                        timeout.as_millis()
                    ),
                )
            });
            if let Err(e) = active.send_copy(response) {
                eprintln!("gateway: warning: control answer: {e:?}");
            }
        },
    )
}
