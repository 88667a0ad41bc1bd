//! `sim foxglove`: the live Foxglove WebSocket bridge. It subscribes to `{prefix}/state` (and
//! `{prefix}/terrain`) over iceoryx2 and serves the Foxglove WebSocket protocol
//! (subprotocol `foxglove.websocket.v1`), so that Foxglove, connected to `ws://HOST:8765`,
//! shows the machine moving in its 3D panel and the named signals in its Plot panel with no
//! viewer: the channels a recording has ([`super::foxglove`]: `{prefix}/tf`,
//! `{prefix}/scene`, `{prefix}/signals`, JSON with JSON Schema), encoded by the same code.
//!
//! Protocol (Foxglove's ws-protocol spec, v1): on connect the server sends the JSON ops
//! `serverInfo` and `advertise` (the three channels: id, topic, encoding `json`,
//! schemaName, schema, schemaEncoding `jsonschema`); the client sends `subscribe`
//! (`{"op":"subscribe","subscriptions":[{"id":S,"channelId":C}]}`) and `unsubscribe`
//! (`{"op":"unsubscribe","subscriptionIds":[S]}`); the server sends each message of a
//! subscribed channel as a binary frame: opcode `0x01`, `u32` LE subscription id, `u64` LE
//! log time (ns since the Unix epoch), the JSON message. A bad request is answered by a
//! `status` op (level 1, warning) and otherwise ignored.
//!
//! Threads: the main one drains the state queue every millisecond, keeps one state per
//! `1/--rate` s (by the states' stamps), encodes it once and offers it to every client's
//! bounded queue without waiting (a full queue drops the frame for that client alone: a
//! slow client never holds up the subscription or the other clients); one acceptor; one
//! thread per client (the handshake, its requests, its sends). Bounds on what a client
//! sends: [`MAX_MESSAGE`] bytes a message, [`MAX_SUBSCRIPTIONS`] subscriptions, at most
//! [`MAX_CLIENTS`] clients; a handshake that does not finish in 10 s is dropped.
//!
//! Loopback (`127.0.0.1:8765`) by default: the bridge has no authentication.
//! User documentation: docs/recording.md, "Live in Foxglove".

use super::foxglove::{self, Names};
use super::recorder::{Terrain, realtime_offset_ns};
use sim_ipc::rt::monotonic_ns;
use sim_ipc::signals::{self, SignalError};
use sim_ipc::{self as ipc, IpcError, StateMsg};
use std::fmt;
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::mpsc::{self, Receiver, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::time::Duration;
use tungstenite::Message;
use tungstenite::handshake::server::{ErrorResponse, Request, Response};
use tungstenite::protocol::WebSocketConfig;

/// The WebSocket subprotocol of Foxglove's protocol.
pub const SUBPROTOCOL: &str = "foxglove.websocket.v1";
/// The default address: loopback only.
pub const DEFAULT_LISTEN: &str = "127.0.0.1:8765";
/// Largest message (and frame) a client may send, bytes.
pub const MAX_MESSAGE: usize = 64 * 1024;
/// Bytes waiting for a client's socket at most; a client this far behind is dropped.
pub const MAX_WRITE_BUFFER: usize = 4 * 1024 * 1024;
/// Subscriptions one client may hold at once.
pub const MAX_SUBSCRIPTIONS: usize = 64;
/// Connections served at once (handshakes included); more are closed at once.
pub const MAX_CLIENTS: usize = 16;
/// Frames queued per client (~0.25 s at 60 Hz of the three channels); more are dropped.
pub const CLIENT_QUEUE: usize = 48;
/// Channel ids as advertised (tf, scene, signals).
pub const TF_CHANNEL: u32 = 1;
pub const SCENE_CHANNEL: u32 = 2;
pub const SIGNALS_CHANNEL: u32 = 3;

/// Why `sim foxglove` could not serve, or stopped.
#[derive(Debug)]
pub enum BridgeError {
    Signals(SignalError),
    /// The model (for the names and shapes) does not load.
    Model(String),
    Ipc(IpcError),
    /// The listening socket.
    Listen {
        addr: SocketAddr,
        error: std::io::Error,
    },
    /// Receiving a state failed.
    Receive(String),
}

impl fmt::Display for BridgeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BridgeError::Signals(e) => write!(f, "{e}"),
            BridgeError::Model(e) => write!(f, "the model does not load: {e}"),
            BridgeError::Ipc(e) => write!(f, "{e}"),
            BridgeError::Listen { addr, error } => write!(f, "--listen {addr}: {error}"),
            BridgeError::Receive(e) => write!(f, "state: {e}"),
        }
    }
}

impl std::error::Error for BridgeError {}

impl From<SignalError> for BridgeError {
    fn from(e: SignalError) -> Self {
        BridgeError::Signals(e)
    }
}

impl From<IpcError> for BridgeError {
    fn from(e: IpcError) -> Self {
        BridgeError::Ipc(e)
    }
}

/// What `sim foxglove` is asked to do.
#[derive(Debug, Clone)]
pub struct BridgeConfig {
    pub listen: SocketAddr,
    pub prefix: String,
    /// The model the solver runs (names and shapes) and its variant choices.
    pub model: PathBuf,
    pub variants: Vec<(String, String)>,
    /// States sent per second at most.
    pub rate_hz: f64,
    pub quiet: bool,
}

/// What the bridge did.
#[derive(Debug, Clone, Default)]
pub struct BridgeSummary {
    pub states: u64,
    /// States kept (at most `--rate` a second) and encoded.
    pub kept: u64,
    pub clients: u64,
    /// Binary frames sent, over all clients.
    pub frames_sent: u64,
    /// Frames dropped because a client's queue was full.
    pub frames_dropped: u64,
    pub stopped_by: String,
}

/// One encoded message of a channel.
struct Frame {
    channel: u32,
    log_time: u64,
    json: Vec<u8>,
}

/// What a client needs on subscribing to the scene: the model's scene and the last bed.
#[derive(Default)]
struct Latched {
    scene: Option<Arc<Frame>>,
    bed: Option<Arc<Frame>>,
}

/// Shared by the main thread, the acceptor and the clients.
struct Shared {
    /// `serverInfo` and `advertise`, sent on connect.
    hello: [String; 2],
    latched: Mutex<Latched>,
    clients: AtomicUsize,
    clients_total: AtomicU64,
    sent: AtomicU64,
}

/// The `serverInfo` and `advertise` ops for `channels` (ids 1, 2, 3 in order).
fn hello(cfg: &BridgeConfig, channels: &[foxglove::Channel; 3]) -> [String; 2] {
    let info = serde_json::json!({
        "op": "serverInfo",
        "name": concat!("sim foxglove ", env!("CARGO_PKG_VERSION")),
        "capabilities": [],
        "supportedEncodings": [],
        "metadata": {
            "prefix": cfg.prefix,
            "model": cfg.model.display().to_string(),
            "rate_hz": cfg.rate_hz.to_string(),
        },
        "sessionId": monotonic_ns().to_string(),
    });
    let list: Vec<serde_json::Value> = channels
        .iter()
        .zip([TF_CHANNEL, SCENE_CHANNEL, SIGNALS_CHANNEL])
        .map(|(c, id)| {
            serde_json::json!({
                "id": id,
                "topic": c.topic,
                "encoding": "json",
                "schemaName": c.schema_name,
                "schema": c.schema,
                "schemaEncoding": "jsonschema",
            })
        })
        .collect();
    let advertise = serde_json::json!({"op": "advertise", "channels": list});
    [info.to_string(), advertise.to_string()]
}

/// Serves until SIGINT/SIGTERM.
pub fn run(cfg: &BridgeConfig) -> Result<BridgeSummary, BridgeError> {
    signals::install()?;
    let model = sim_session::load_model(&cfg.model, &cfg.variants)
        .map_err(|e| BridgeError::Model(e.to_string()))?;
    let names = Names::new(&model);
    drop(model);
    let channels = names.channels(&cfg.prefix);
    let node = ipc::node("sim_foxglove")?;
    let state_service = ipc::open_state(&node, &cfg.prefix)?;
    let states = ipc::subscriber(&state_service, None)?;
    let mut terrain = match Terrain::open(&cfg.prefix, "sim_foxglove_terrain") {
        Ok(t) => Some(t),
        Err(e) => {
            tracing::warn!("sim foxglove: no terrain updates in the scene: {e}");
            None
        }
    };
    let listener = TcpListener::bind(cfg.listen).map_err(|error| BridgeError::Listen {
        addr: cfg.listen,
        error,
    })?;
    let local = listener.local_addr().unwrap_or(cfg.listen);
    let shared = Arc::new(Shared {
        hello: hello(cfg, &channels),
        latched: Mutex::new(Latched::default()),
        clients: AtomicUsize::new(0),
        clients_total: AtomicU64::new(0),
        sent: AtomicU64::new(0),
    });
    let (register, registered) = mpsc::channel::<SyncSender<Arc<Frame>>>();
    {
        let shared = Arc::clone(&shared);
        std::thread::Builder::new()
            .name("foxglove_accept".to_owned())
            .spawn(move || accept(listener, &shared, &register))
            .map_err(|error| BridgeError::Listen {
                addr: cfg.listen,
                error,
            })?;
    }
    if !cfg.quiet {
        crate::outln!(
            "sim foxglove: serving ws://{local} ({}, {}, {}; {} Hz); open Foxglove, \
             Open connection -> Foxglove WebSocket -> ws://{local}",
            channels[0].topic,
            channels[1].topic,
            channels[2].topic,
            cfg.rate_hz
        );
    }

    let offset = realtime_offset_ns();
    let log_time = |stamp: u64| (stamp as i128 + offset).max(0) as u64;
    let period = (1e9 / cfg.rate_hz) as u64;
    let mut sum = BridgeSummary::default();
    let mut clients: Vec<SyncSender<Arc<Frame>>> = Vec::new();
    let mut next_due = 0u64;
    let mut scene_bodies: Option<u32> = None;
    let mut last_log = 0u64;
    let mut json = String::new();
    let mut last: Option<StateMsg> = None;
    let broadcast =
        |clients: &mut Vec<SyncSender<Arc<Frame>>>, f: Arc<Frame>, dropped: &mut u64| {
            clients.retain(|c| match c.try_send(Arc::clone(&f)) {
                Ok(()) => true,
                Err(TrySendError::Full(_)) => {
                    *dropped += 1;
                    true
                }
                Err(TrySendError::Disconnected(_)) => false,
            });
        };
    while !signals::stop_requested() {
        while let Ok(c) = registered.try_recv() {
            clients.push(c);
        }
        loop {
            match states.receive() {
                Ok(Some(s)) => {
                    sum.states += 1;
                    let stamp = s.payload().stamp_ns;
                    if stamp >= next_due {
                        // No catching up after a pause: at most one state per period.
                        next_due = if stamp - next_due > period {
                            stamp + period
                        } else {
                            next_due + period
                        };
                        last = Some(*s.payload());
                    }
                }
                Ok(None) => break,
                Err(e) => return Err(BridgeError::Receive(format!("{e:?}"))),
            }
        }
        if let Some(st) = last.take() {
            sum.kept += 1;
            let t = log_time(st.stamp_ns.max(1));
            last_log = t;
            if scene_bodies != Some(st.body_count) {
                scene_bodies = Some(st.body_count);
                let f = Arc::new(Frame {
                    channel: SCENE_CHANNEL,
                    log_time: t,
                    json: names.scene_update(t).into_bytes(),
                });
                if let Ok(mut l) = shared.latched.lock() {
                    l.scene = Some(Arc::clone(&f));
                }
                broadcast(&mut clients, f, &mut sum.frames_dropped);
            }
            names.frame_transforms(&st, t, &mut json);
            let tf = Arc::new(Frame {
                channel: TF_CHANNEL,
                log_time: t,
                json: json.as_bytes().to_vec(),
            });
            broadcast(&mut clients, tf, &mut sum.frames_dropped);
            names.signals(&st, &mut json);
            let sig = Arc::new(Frame {
                channel: SIGNALS_CHANNEL,
                log_time: t,
                json: json.as_bytes().to_vec(),
            });
            broadcast(&mut clients, sig, &mut sum.frames_dropped);
        }
        if let Some(tr) = terrain.as_mut()
            && last_log != 0
        {
            let mut bed = None;
            let _ = tr.poll(|b| {
                bed = Some(foxglove::bed_update(b, last_log));
                Ok::<(), ()>(())
            });
            if let Some(b) = bed {
                let f = Arc::new(Frame {
                    channel: SCENE_CHANNEL,
                    log_time: last_log,
                    json: b.into_bytes(),
                });
                if let Ok(mut l) = shared.latched.lock() {
                    l.bed = Some(Arc::clone(&f));
                }
                broadcast(&mut clients, f, &mut sum.frames_dropped);
            }
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    drop(clients);
    sum.clients = shared.clients_total.load(Ordering::Relaxed);
    sum.frames_sent = shared.sent.load(Ordering::Relaxed);
    sum.stopped_by = signals::received().map_or_else(|| "a stop request".to_owned(), signals::name);
    Ok(sum)
}

/// The summary line at the end.
pub fn summary_line(s: &BridgeSummary) -> String {
    format!(
        "sim foxglove: stopped by {}: {} states received, {} kept at --rate; {} client(s), \
         {} frames sent, {} dropped for slow clients",
        s.stopped_by, s.states, s.kept, s.clients, s.frames_sent, s.frames_dropped
    )
}

/// Accepts connections, a thread each, [`MAX_CLIENTS`] at once.
fn accept(
    listener: TcpListener,
    shared: &Arc<Shared>,
    register: &mpsc::Sender<SyncSender<Arc<Frame>>>,
) {
    for stream in listener.incoming() {
        let stream = match stream {
            Ok(s) => s,
            Err(e) => {
                tracing::warn!("sim foxglove: accept: {e}");
                std::thread::sleep(Duration::from_millis(10));
                continue;
            }
        };
        let peer = stream
            .peer_addr()
            .map_or_else(|_| "?".to_owned(), |a| a.to_string());
        // Counted here (not in the thread) so that a burst of connections cannot overrun
        // the bound; a connection over it is closed at once, no thread started.
        if shared.clients.fetch_add(1, Ordering::AcqRel) >= MAX_CLIENTS {
            shared.clients.fetch_sub(1, Ordering::AcqRel);
            tracing::warn!("sim foxglove: {peer} refused: {MAX_CLIENTS} clients already");
            drop(stream);
            continue;
        }
        let (shared, register) = (Arc::clone(shared), register.clone());
        let left = Arc::clone(&shared);
        let spawned = std::thread::Builder::new()
            .name("foxglove_client".to_owned())
            .spawn(move || {
                if let Err(e) = client(stream, &shared, &register) {
                    tracing::info!("sim foxglove: client {peer}: {e}");
                } else {
                    tracing::info!("sim foxglove: client {peer} left");
                }
                shared.clients.fetch_sub(1, Ordering::AcqRel);
            });
        if let Err(e) = spawned {
            left.clients.fetch_sub(1, Ordering::AcqRel);
            tracing::warn!("sim foxglove: cannot start a client thread: {e}");
        }
    }
}

/// The handshake's answer: the subprotocol when the client offers it, else a refusal.
#[allow(clippy::result_large_err)]
fn negotiate(req: &Request, mut resp: Response) -> Result<Response, ErrorResponse> {
    let refuse = |code: u16, why: &str| {
        let mut r = ErrorResponse::new(Some(why.to_owned()));
        *r.status_mut() = tungstenite::http::StatusCode::from_u16(code)
            .unwrap_or(tungstenite::http::StatusCode::BAD_REQUEST);
        r
    };
    let offered = req
        .headers()
        .get_all("Sec-WebSocket-Protocol")
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(','))
        .any(|p| p.trim() == SUBPROTOCOL);
    if !offered {
        return Err(refuse(
            400,
            "this is a Foxglove WebSocket server: subprotocol foxglove.websocket.v1 required",
        ));
    }
    resp.headers_mut().insert(
        "Sec-WebSocket-Protocol",
        tungstenite::http::HeaderValue::from_static(SUBPROTOCOL),
    );
    Ok(resp)
}

/// A `status` op (level 0 info, 1 warning, 2 error).
fn status(level: u8, message: &str) -> Message {
    Message::text(
        serde_json::json!({"op": "status", "level": level, "message": message}).to_string(),
    )
}

fn is_timeout(e: &tungstenite::Error) -> bool {
    matches!(e, tungstenite::Error::Io(e) if matches!(
        e.kind(),
        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
    ))
}

/// The client's subscriptions: (subscription id, channel id).
type Subs = Vec<(u32, u32)>;

/// A request of the client: the status to answer with when it is refused (in part).
fn request(text: &str, subs: &mut Subs, newly: &mut Vec<u32>) -> Option<String> {
    let v: serde_json::Value = match serde_json::from_str(text) {
        Ok(v) => v,
        Err(e) => return Some(format!("not JSON: {e}")),
    };
    let op = v.get("op").and_then(|o| o.as_str()).unwrap_or("");
    let mut refused = Vec::new();
    match op {
        "subscribe" => {
            let Some(list) = v.get("subscriptions").and_then(|s| s.as_array()) else {
                return Some("subscribe: no subscriptions array".to_owned());
            };
            for s in list {
                let id = s
                    .get("id")
                    .and_then(|x| x.as_u64())
                    .and_then(|x| u32::try_from(x).ok());
                let ch = s
                    .get("channelId")
                    .and_then(|x| x.as_u64())
                    .and_then(|x| u32::try_from(x).ok());
                match (id, ch) {
                    (Some(id), Some(ch)) if (TF_CHANNEL..=SIGNALS_CHANNEL).contains(&ch) => {
                        if subs.iter().any(|s| s.0 == id) {
                            refused.push(format!("subscription {id} exists"));
                        } else if subs.len() >= MAX_SUBSCRIPTIONS {
                            refused.push(format!(
                                "subscription {id}: at most {MAX_SUBSCRIPTIONS} subscriptions"
                            ));
                        } else {
                            subs.push((id, ch));
                            newly.push(ch);
                        }
                    }
                    (Some(id), Some(ch)) => {
                        refused.push(format!("subscription {id}: no channel {ch}"))
                    }
                    _ => refused.push(format!("subscribe: bad subscription {s}")),
                }
            }
        }
        "unsubscribe" => {
            let Some(list) = v.get("subscriptionIds").and_then(|s| s.as_array()) else {
                return Some("unsubscribe: no subscriptionIds array".to_owned());
            };
            for id in list {
                match id.as_u64() {
                    Some(id) => subs.retain(|s| u64::from(s.0) != id),
                    None => refused.push(format!("unsubscribe: bad id {id}")),
                }
            }
        }
        "" => return Some("a request without an op".to_owned()),
        op => return Some(format!("op '{op}' is not supported by this server")),
    }
    (!refused.is_empty()).then(|| refused.join("; "))
}

/// The binary frame of `f` for subscription `sub`.
fn binary(sub: u32, f: &Frame) -> Message {
    let mut b = Vec::with_capacity(13 + f.json.len());
    b.push(0x01);
    b.extend_from_slice(&sub.to_le_bytes());
    b.extend_from_slice(&f.log_time.to_le_bytes());
    b.extend_from_slice(&f.json);
    Message::binary(b)
}

/// One client: handshake, hello, then its requests and the frames of its subscriptions.
fn client(
    stream: TcpStream,
    shared: &Shared,
    register: &mpsc::Sender<SyncSender<Arc<Frame>>>,
) -> Result<(), String> {
    let io = |e: std::io::Error| e.to_string();
    stream
        .set_read_timeout(Some(Duration::from_secs(10)))
        .map_err(io)?;
    stream
        .set_write_timeout(Some(Duration::from_secs(10)))
        .map_err(io)?;
    let config = WebSocketConfig::default()
        .max_message_size(Some(MAX_MESSAGE))
        .max_frame_size(Some(MAX_MESSAGE))
        .max_write_buffer_size(MAX_WRITE_BUFFER);
    let mut ws = tungstenite::accept_hdr_with_config(stream, negotiate, Some(config))
        .map_err(|e| format!("handshake: {e}"))?;
    shared.clients_total.fetch_add(1, Ordering::Relaxed);
    ws.get_ref()
        .set_read_timeout(Some(Duration::from_millis(5)))
        .map_err(io)?;
    ws.get_ref()
        .set_write_timeout(Some(Duration::from_secs(2)))
        .map_err(io)?;
    for h in &shared.hello {
        ws.send(Message::text(h.clone()))
            .map_err(|e| e.to_string())?;
    }
    let (tx, rx): (SyncSender<Arc<Frame>>, Receiver<Arc<Frame>>) = mpsc::sync_channel(CLIENT_QUEUE);
    register
        .send(tx)
        .map_err(|_| "the bridge stopped".to_owned())?;
    let mut subs = Subs::new();
    let mut newly = Vec::new();
    loop {
        match ws.read() {
            Ok(Message::Text(t)) => {
                if let Some(why) = request(t.as_str(), &mut subs, &mut newly) {
                    tracing::warn!("sim foxglove: request refused: {why}");
                    ws.write(status(1, &why)).map_err(|e| e.to_string())?;
                }
            }
            Ok(Message::Binary(_)) => {
                let why = "binary client messages are not supported (no client publishing)";
                tracing::warn!("sim foxglove: {why}");
                ws.write(status(1, why)).map_err(|e| e.to_string())?;
            }
            Ok(Message::Close(_)) => return Ok(()),
            Ok(_) => {}
            Err(e) if is_timeout(&e) => {}
            Err(tungstenite::Error::ConnectionClosed | tungstenite::Error::AlreadyClosed) => {
                return Ok(());
            }
            Err(e) => return Err(e.to_string()),
        }
        // A new scene subscription gets the scene (and the bed) at once.
        if newly.contains(&SCENE_CHANNEL) {
            let (scene, bed) = match shared.latched.lock() {
                Ok(l) => (l.scene.clone(), l.bed.clone()),
                Err(_) => (None, None),
            };
            for f in [scene, bed].into_iter().flatten() {
                for &(id, _) in subs.iter().filter(|s| s.1 == SCENE_CHANNEL) {
                    ws.write(binary(id, &f)).map_err(|e| e.to_string())?;
                    shared.sent.fetch_add(1, Ordering::Relaxed);
                }
            }
        }
        newly.clear();
        loop {
            match rx.try_recv() {
                Ok(f) => {
                    for &(id, _) in subs.iter().filter(|s| s.1 == f.channel) {
                        ws.write(binary(id, &f)).map_err(|e| e.to_string())?;
                        shared.sent.fetch_add(1, Ordering::Relaxed);
                    }
                }
                Err(mpsc::TryRecvError::Empty) => break,
                Err(mpsc::TryRecvError::Disconnected) => {
                    let _ = ws.close(None);
                    let _ = ws.flush();
                    return Ok(());
                }
            }
        }
        match ws.flush() {
            Ok(()) => {}
            Err(e) if is_timeout(&e) => return Err("not reading: dropped".to_owned()),
            Err(e) => return Err(e.to_string()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn requests_are_bounded_and_bad_ones_answered() {
        let mut subs = Subs::new();
        let mut newly = Vec::new();
        assert!(
            request("{nope", &mut subs, &mut newly)
                .unwrap()
                .contains("not JSON")
        );
        assert!(request("[1,2]", &mut subs, &mut newly).is_some());
        assert!(request(r#"{"op":"publish"}"#, &mut subs, &mut newly).is_some());
        let ok =
            r#"{"op":"subscribe","subscriptions":[{"id":7,"channelId":1},{"id":8,"channelId":3}]}"#;
        assert_eq!(request(ok, &mut subs, &mut newly), None);
        assert_eq!(subs, vec![(7, 1), (8, 3)]);
        assert_eq!(newly, vec![1, 3]);
        let dup = r#"{"op":"subscribe","subscriptions":[{"id":7,"channelId":2},{"id":9,"channelId":99},{"id":-1}]}"#;
        let why = request(dup, &mut subs, &mut newly).unwrap();
        assert!(
            why.contains("subscription 7 exists") && why.contains("no channel 99"),
            "{why}"
        );
        assert_eq!(subs.len(), 2);
        for id in 100..200 {
            let s =
                format!(r#"{{"op":"subscribe","subscriptions":[{{"id":{id},"channelId":2}}]}}"#);
            let _ = request(&s, &mut subs, &mut newly);
        }
        assert_eq!(subs.len(), MAX_SUBSCRIPTIONS);
        assert_eq!(
            request(
                r#"{"op":"unsubscribe","subscriptionIds":[7,8]}"#,
                &mut subs,
                &mut newly
            ),
            None
        );
        assert_eq!(subs.len(), MAX_SUBSCRIPTIONS - 2);
        let f = Frame {
            channel: 1,
            log_time: 0x0102_0304_0506_0708,
            json: b"{}".to_vec(),
        };
        let Message::Binary(b) = binary(0xAABB_CCDD, &f) else {
            panic!("binary")
        };
        assert_eq!(b[0], 1);
        assert_eq!(&b[1..5], &0xAABB_CCDDu32.to_le_bytes());
        assert_eq!(&b[5..13], &0x0102_0304_0506_0708u64.to_le_bytes());
        assert_eq!(&b[13..], b"{}");
    }
}
