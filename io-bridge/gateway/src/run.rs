//! The two sides of the gateway. Each is one more iceoryx2 participant on its host (through
//! `sim_ipc`, with the documented service settings: a full queue loses its oldest sample,
//! nothing blocks the solver) and one Zenoh peer.
//!
//! | service | solver side | remote side |
//! | --- | --- | --- |
//! | `{prefix}/state` | subscribes; puts each stream on `{key}/state/{stream}` (decimated) | gets its stream; re-publishes on time states (the only local state publisher) |
//! | `{prefix}/diagnostics` | subscribes; puts `{key}/diagnostics` | re-publishes |
//! | `{prefix}/command` | re-publishes in-order, on-time commands (original `publisher_id`, `seq`) | subscribes; puts `{key}/command` |
//! | `{prefix}/control` | a Zenoh queryable `{key}/control` answered through a control client | the control server; each request is a Zenoh get |
//!
//! Adding a service (the terrain, `{prefix}/terrain`, once `sim_ipc` has it): a `Topic` type
//! with its `KIND`, then one [`Outbound`] on the side that has the publisher and one
//! [`Inbound`] on the other, keyed `{key}/terrain`; the loop needs nothing else.

use crate::config::{Config, Role};
use crate::wire::{self, Attachment, Decimator, LateFilter, SeqFilter, WireError};
use sim_ipc::iceoryx2::port::publisher::Publisher as IoxPublisher;
use sim_ipc::iceoryx2::port::subscriber::Subscriber as IoxSubscriber;
use sim_ipc::{
    self as ipc, CommandMsg, ControlRequest, ControlResponse, ControlStatus, DiagnosticsMsg, Ipc,
    Message, StateMsg, Topic, monotonic_ns,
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
        c.fetch_add(1, Ordering::Relaxed);
    }

    pub fn summary(&self) -> String {
        let g = |c: &AtomicU64| c.load(Ordering::Relaxed);
        format!(
            "states out {} in {} (late {}), diagnostics {}, commands out {} in {} (late {}, \
             out of order {}), control {} (failed {}), rejected {}, stale events {}",
            g(&self.states_out),
            g(&self.states_in),
            g(&self.states_late),
            g(&self.diagnostics),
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
            let r = Received {
                kind,
                payload: sample.payload().to_bytes().into_owned(),
                attachment: sample.attachment().map(|a| a.to_bytes().into_owned()),
                recv_ns: monotonic_ns(),
            };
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

fn publish<T: Topic>(p: &IoxPublisher<Ipc, T, ()>, m: &T) {
    if let Err(e) = ipc::publish(p, m) {
        eprintln!("gateway: warning: re-publishing {}: {e}", T::TYPE_NAME);
    }
}

fn newest<T: Topic>(s: &IoxSubscriber<Ipc, T, ()>) -> Option<T> {
    match ipc::receive_latest(s) {
        Ok(Some(l)) => Some(*l.sample.payload()),
        Ok(None) => None,
        Err(e) => {
            eprintln!("gateway: warning: {e}");
            None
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

fn solver_side(
    cfg: &Config,
    z: &zenoh::Session,
    stop: &Arc<AtomicBool>,
    counters: &Arc<Counters>,
) -> Result<(), GatewayError> {
    let key = cfg.key_prefix();
    let session = session_id();
    let node = ipc::node("sim_gateway")?;
    let states = ipc::subscriber(&ipc::open_state(&node, &cfg.prefix)?, None)?;
    let diagnostics = ipc::subscriber(&ipc::open_diagnostics(&node, &cfg.prefix)?, None)?;
    let commands = ipc::publisher(&ipc::open_command(&node, &cfg.prefix)?)?;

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
    let diag_out = outbound(z, format!("{key}/diagnostics"), session, Priority::DataHigh)?;
    let mut diag_dec = Decimator::new(cfg.diagnostics.rate_hz);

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
    let mut late = LateFilter::new(cfg.command.max_late_ms);
    let mut order = SeqFilter::default();
    let mut rejects = RejectLog { seen: Vec::new() };
    let command_key = format!("{key}/command");
    let mut handle = |r: Received| {
        Counters::add(&counters.commands_in);
        match decode::<CommandMsg>(&r) {
            Err(e) => rejects.report(&command_key, &e, counters),
            Ok((a, c)) => {
                if !late.on_time(a.session, a.send_ns, r.recv_ns) {
                    Counters::add(&counters.commands_late);
                } else if !order.in_order(c.publisher_id, c.seq) {
                    Counters::add(&counters.commands_out_of_order);
                } else {
                    publish(&commands, &c);
                }
            }
        }
    };
    while !stopping(stop) {
        while let Ok(r) = rx.try_recv() {
            handle(r);
        }
        if let Some(s) = newest(&states) {
            let now = monotonic_ns();
            for (o, dec) in &mut streams {
                if dec.take(now) {
                    o.put(wire::bytes_of(&s))?;
                    Counters::add(&counters.states_out);
                }
            }
        }
        if cfg.diagnostics.enabled
            && let Some(d) = newest(&diagnostics)
            && diag_dec.take(monotonic_ns())
        {
            diag_out.put(wire::bytes_of(&d))?;
            Counters::add(&counters.diagnostics);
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
    let stop = stop.clone();
    let session = session_id();
    std::thread::Builder::new()
        .name("gateway-control".to_owned())
        .spawn(move || {
            let client = match ipc::node("sim_gateway_control")
                .and_then(|n| ipc::open_control(&n, &prefix).map(|s| (n, s)))
                .and_then(|(n, s)| ipc::control_client(&s).map(|c| (n, s, c)))
            {
                Ok(c) => c,
                Err(e) => {
                    eprintln!("gateway: error: control: {e}");
                    return;
                }
            };
            let mut rejects = RejectLog { seen: Vec::new() };
            while !stopping(&stop) {
                let query = match queryable.recv_timeout(Duration::from_millis(50)) {
                    Ok(Some(q)) => q,
                    Ok(None) => continue,
                    Err(_) => break,
                };
                Counters::add(&counters.control);
                let r = Received {
                    kind: ipc::ServiceKind::Control,
                    payload: query
                        .payload()
                        .map(|p| p.to_bytes().into_owned())
                        .unwrap_or_default(),
                    attachment: query.attachment().map(|a| a.to_bytes().into_owned()),
                    recv_ns: monotonic_ns(),
                };
                let response = match decode::<ControlRequest>(&r) {
                    Err(e) => {
                        rejects.report(&key, &e, &counters);
                        let mut resp = ControlResponse::new();
                        resp.status = ControlStatus::VersionMismatch as u32;
                        sim_ipc::encode_str_lossy(&mut resp.message, &e.to_string());
                        resp
                    }
                    Ok((_, req)) => match ipc::control_request(&client.2, &req, timeout) {
                        Ok(resp) => resp,
                        Err(e) => {
                            Counters::add(&counters.control_failed);
                            let mut resp = ControlResponse::answer(&req, ControlStatus::Failed, "");
                            sim_ipc::encode_str_lossy(&mut resp.message, &format!("gateway: {e}"));
                            resp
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
            }
        })
        .map_err(|e| GatewayError::Zenoh(format!("control thread: {e}")))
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
    let states = ipc::publisher(&ipc::open_state(&node, &cfg.prefix)?)?;
    let diagnostics = ipc::publisher(&ipc::open_diagnostics(&node, &cfg.prefix)?)?;
    let commands = ipc::subscriber(&ipc::open_command(&node, &cfg.prefix)?, None)?;
    let cmd_out = outbound(
        z,
        format!("{key}/command"),
        session,
        Priority::InteractiveHigh,
    )?;

    let (tx, rx) = sync_channel::<Received>(256);
    let state_key = format!("{key}/state/{}", cfg.state.stream);
    let _state_sub = inbound(z, state_key.clone(), ipc::ServiceKind::State, tx.clone())?;
    let _diag_sub = if cfg.diagnostics.enabled {
        Some(inbound(
            z,
            format!("{key}/diagnostics"),
            ipc::ServiceKind::Diagnostics,
            tx.clone(),
        )?)
    } else {
        None
    };
    drop(tx);

    let control = if cfg.control.enabled {
        Some(spawn_control_server(cfg, z, stop, counters)?)
    } else {
        None
    };

    println!("gateway: ready");
    let poll = Duration::from_micros(cfg.poll_us);
    let stale_after = Duration::from_secs_f64(cfg.state.stale_ms * 1e-3);
    let mut late = LateFilter::new(cfg.state.max_late_ms);
    let mut diag_late = LateFilter::new(cfg.state.max_late_ms.max(1000.0));
    let mut rejects = RejectLog { seen: Vec::new() };
    let mut last_state: Option<Instant> = None;
    let mut stale = true;
    let diag_key = format!("{key}/diagnostics");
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
                ipc::ServiceKind::State => match decode::<StateMsg>(&r) {
                    Err(e) => rejects.report(&state_key, &e, counters),
                    Ok((a, s)) => {
                        if late.on_time(a.session, a.send_ns, r.recv_ns) {
                            publish(&states, &s);
                            Counters::add(&counters.states_in);
                            last_state = Some(Instant::now());
                            if stale {
                                stale = false;
                                println!("gateway: link: state fresh (seq {})", s.seq);
                            }
                        } else {
                            Counters::add(&counters.states_late);
                        }
                    }
                },
                ipc::ServiceKind::Diagnostics => match decode::<DiagnosticsMsg>(&r) {
                    Err(e) => rejects.report(&diag_key, &e, counters),
                    Ok((a, d)) => {
                        if diag_late.on_time(a.session, a.send_ns, r.recv_ns) {
                            publish(&diagnostics, &d);
                            Counters::add(&counters.diagnostics);
                        }
                    }
                },
                _ => {}
            }
        }
        if cfg.command.enabled {
            loop {
                match commands.receive() {
                    Ok(Some(c)) => {
                        cmd_out.put(wire::bytes_of(c.payload()))?;
                        Counters::add(&counters.commands_out);
                    }
                    Ok(None) => break,
                    Err(e) => {
                        eprintln!("gateway: warning: command receive: {e:?}");
                        break;
                    }
                }
            }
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
    let stop = stop.clone();
    let session = session_id();
    std::thread::Builder::new()
        .name("gateway-control".to_owned())
        .spawn(move || {
            let server = match ipc::node("sim_gateway_control")
                .and_then(|n| ipc::open_control(&n, &prefix).map(|s| (n, s)))
                .and_then(|(n, s)| ipc::control_server(&s).map(|c| (n, s, c)))
            {
                Ok(c) => c,
                Err(e) => {
                    eprintln!("gateway: error: control: {e}");
                    return;
                }
            };
            let mut rejects = RejectLog { seen: Vec::new() };
            while !stopping(&stop) {
                let active = match server.2.receive() {
                    Ok(Some(a)) => a,
                    Ok(None) => {
                        std::thread::sleep(Duration::from_millis(1));
                        continue;
                    }
                    Err(e) => {
                        eprintln!("gateway: warning: control receive: {e:?}");
                        std::thread::sleep(Duration::from_millis(10));
                        continue;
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
                        while let Ok(reply) = replies.recv() {
                            match reply.result() {
                                Ok(sample) => {
                                    let r = Received {
                                        kind: ipc::ServiceKind::Control,
                                        payload: sample.payload().to_bytes().into_owned(),
                                        attachment: sample
                                            .attachment()
                                            .map(|a| a.to_bytes().into_owned()),
                                        recv_ns: monotonic_ns(),
                                    };
                                    match decode::<ControlResponse>(&r) {
                                        Ok((_, resp)) => response = Some(resp),
                                        Err(e) => rejects.report(&key, &e, &counters),
                                    }
                                }
                                Err(e) => eprintln!("gateway: warning: control reply error: {e:?}"),
                            }
                            if response.is_some() {
                                break;
                            }
                        }
                    }
                }
                let response = response.unwrap_or_else(|| {
                    Counters::add(&counters.control_failed);
                    let mut r = ControlResponse::answer(&req, ControlStatus::Failed, "");
                    sim_ipc::encode_str_lossy(
                        &mut r.message,
                        &format!(
                            "gateway: no answer from the solver's gateway on '{key}' within {} ms",
                            timeout.as_millis()
                        ),
                    );
                    r
                });
                if let Err(e) = active.send_copy(response) {
                    eprintln!("gateway: warning: control answer: {e:?}");
                }
            }
        })
        .map_err(|e| GatewayError::Zenoh(format!("control thread: {e}")))
}
