//! The solver's control service `{prefix}/control`, served on its own (non-real-time)
//! thread: reset, pause and resume, select variants, load another model, set the rate, ping.
//!
//! Reset, select variants and load model build a new `Model` + `Data` here (file reading,
//! compiling, allocating), hand it to the loop through the [`Exchange`](sim_ipc::rt::exchange)
//! and drop the old one here once the loop gave it back: the process keeps running and its
//! services stay up. Every request is answered; a malformed one (unknown kind, bad string,
//! rate out of range) is `Invalid` and counted in `DiagnosticsMsg::control_rejected`.

use super::shared::{Current, Instance, RATE_RANGE, Shared, fault_sentence, model_label};
use sim_ipc::{
    self as ipc, ControlKind, ControlRequest, ControlResponse, ControlStatus, Message, SafetyState,
    decode_str,
};
use std::fmt;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

/// How long a handed-over model may wait for the loop to take it.
const HANDOVER_TIMEOUT: Duration = Duration::from_secs(5);

/// Why a built model did not reach the loop.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum HandOverError {
    /// An earlier model is still waiting for the loop.
    InProgress,
    /// The loop did not take it within the timeout; it was withdrawn.
    Timeout(Duration),
}

impl fmt::Display for HandOverError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            HandOverError::InProgress => write!(f, "another model change is in progress"),
            HandOverError::Timeout(t) => {
                write!(f, "the solver loop did not take the new model within {t:?}")
            }
        }
    }
}

impl std::error::Error for HandOverError {}

/// Why a load-model or select-variants request did not change the model: the model did
/// not load (answered `Failed`) or the loop did not take it (answered `Busy`).
#[derive(Debug, Clone, PartialEq)]
pub enum ModelChangeError {
    Load(LoadModelError),
    HandOver(HandOverError),
}

impl ModelChangeError {
    /// The status the request is answered with.
    pub fn status(&self) -> ControlStatus {
        match self {
            ModelChangeError::Load(_) => ControlStatus::Failed,
            ModelChangeError::HandOver(_) => ControlStatus::Busy,
        }
    }
}

impl fmt::Display for ModelChangeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ModelChangeError::Load(e) => write!(f, "{e}"),
            ModelChangeError::HandOver(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for ModelChangeError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            ModelChangeError::Load(e) => Some(e),
            ModelChangeError::HandOver(e) => Some(e),
        }
    }
}

impl From<LoadModelError> for ModelChangeError {
    fn from(e: LoadModelError) -> Self {
        ModelChangeError::Load(e)
    }
}

impl From<HandOverError> for ModelChangeError {
    fn from(e: HandOverError) -> Self {
        ModelChangeError::HandOver(e)
    }
}

/// The control service's node, service and server.
struct ControlPorts {
    server: ipc::ControlServer,
    service: ipc::ControlService,
    _node: ipc::iceoryx2::node::Node<ipc::Ipc>,
    id: u128,
}

impl ControlPorts {
    fn open(prefix: &str) -> Result<ControlPorts, ipc::IpcError> {
        let node = ipc::node("sim_control")?;
        let service = ipc::open_control(&node, prefix)?;
        let server = ipc::control_server(&service)?;
        let id = ipc::control_service_id(&service);
        Ok(ControlPorts {
            server,
            service,
            _node: node,
            id,
        })
    }

    /// Whether the control service on disk is no longer this one (removed or replaced by
    /// another process); a service that cannot be read counts as unchanged.
    fn stale(&self, prefix: &str) -> bool {
        ipc::current_service_id(prefix, ipc::ServiceKind::Control)
            .is_ok_and(|now| now != Some(self.id))
    }

    /// Opens it again with a new node; the stale service is forgotten, never dropped (its
    /// last handle would remove the files of the replacement, which have the same names).
    fn reopen(self, prefix: &str) -> Result<ControlPorts, ipc::IpcError> {
        let ControlPorts {
            server,
            service,
            _node,
            ..
        } = self;
        drop(server);
        std::mem::forget(service);
        drop(_node);
        ControlPorts::open(prefix)
    }
}

/// Serves requests until the process stops. Four times a second it checks that the control
/// service is still its own; when another process removed or replaced it, it opens it again
/// (see [`super::solver`]).
pub fn serve(prefix: &str, shared: &Shared) -> Result<(), ipc::IpcError> {
    let mut ports = ControlPorts::open(prefix)?;
    let mut next_check = Instant::now();
    let mut seen_stale = false;
    while !shared.stop.load(Ordering::Relaxed) && !sim_ipc::signals::stop_requested() {
        if Instant::now() >= next_check {
            next_check = Instant::now() + super::shared::SERVICE_CHECK_INTERVAL;
            let stale = ports.stale(prefix);
            if stale && seen_stale {
                tracing::warn!(
                    "sim solver: '{}' was removed or replaced by another process while \
                     the solver ran; opening it again",
                    ipc::service_name(prefix, ipc::ServiceKind::Control)
                );
                ports = ports.reopen(prefix)?;
                shared.reopened.fetch_add(1, Ordering::Relaxed);
                seen_stale = false;
            } else {
                seen_stale = stale;
            }
        }
        match ports.server.receive() {
            Ok(Some(active)) => {
                let request = *active.payload();
                let response = handle_guarded(shared, &request);
                if let Err(e) = active.send_copy(response) {
                    tracing::warn!("sim solver: cannot answer a control request: {e:?}");
                }
            }
            Ok(None) => std::thread::sleep(Duration::from_millis(1)),
            Err(e) => {
                tracing::warn!("sim solver: control receive failed: {e:?}");
                std::thread::sleep(Duration::from_millis(10));
            }
        }
    }
    drop(ports.service);
    Ok(())
}

fn reject(
    shared: &Shared,
    req: &ControlRequest,
    status: ControlStatus,
    msg: &str,
) -> ControlResponse {
    if status == ControlStatus::Invalid {
        shared.control_rejected.fetch_add(1, Ordering::Relaxed);
    }
    ControlResponse::answer(req, status, msg)
}

/// [`handle`], with a panic (a loader bug a file found) answered as a failure: the control
/// thread stays up and the running model is untouched (issue 18).
pub fn handle_guarded(shared: &Shared, req: &ControlRequest) -> ControlResponse {
    guard(req, || handle(shared, req))
}

fn guard(req: &ControlRequest, f: impl FnOnce() -> ControlResponse) -> ControlResponse {
    use std::panic::{AssertUnwindSafe, catch_unwind};
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| (*s).to_owned())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_default();
            let what: String = what.chars().take(120).collect();
            tracing::warn!("sim solver: a control request panicked: {what}");
            ControlResponse::answer(
                req,
                ControlStatus::Failed,
                "the request failed: the loader panicked (a bug; the running model is unchanged, see the solver's stderr)",
            )
        }
    }
}

/// The answer to one request (runs the request).
pub fn handle(shared: &Shared, req: &ControlRequest) -> ControlResponse {
    if !req.layout_matches() {
        return reject(
            shared,
            req,
            ControlStatus::VersionMismatch,
            &format!(
                "request layout {} / {} bytes, solver layout {} / {} bytes",
                req.layout_version,
                req.msg_size,
                ipc::LAYOUT_VERSION,
                std::mem::size_of::<ControlRequest>()
            ),
        );
    }
    let Some(kind) = ControlKind::from_u32(req.kind) else {
        return reject(
            shared,
            req,
            ControlStatus::Invalid,
            &format!("unknown request kind {}", req.kind),
        );
    };
    let ok = |msg: &str| ControlResponse::answer(req, ControlStatus::Ok, msg);
    match kind {
        ControlKind::Ping => ok(&status_text(shared)),
        ControlKind::Pause => {
            shared.paused.store(true, Ordering::Relaxed);
            ok("paused")
        }
        ControlKind::Resume => {
            shared.paused.store(false, Ordering::Relaxed);
            ok("running")
        }
        ControlKind::SetRate => {
            let r = req.rate_hz;
            if !(r >= RATE_RANGE.0 && r <= RATE_RANGE.1) {
                return reject(
                    shared,
                    req,
                    ControlStatus::Invalid,
                    &format!(
                        "rate {r} Hz is outside {}..={} Hz",
                        RATE_RANGE.0, RATE_RANGE.1
                    ),
                );
            }
            let period = (1e9 / r).round() as u64;
            shared.period_ns.store(period, Ordering::Relaxed);
            if shared.offline {
                ok(&format!(
                    "rate {r} Hz stored; the offline loop runs as fast as possible"
                ))
            } else {
                ok(&format!("rate {r} Hz (period {period} ns)"))
            }
        }
        ControlKind::Reset => {
            let model = current(shared).1;
            let label = model_label(&model);
            match hand_over(shared, model) {
                Ok(()) => ok(&format!("reset {label}")),
                Err(e) => ControlResponse::answer(req, ControlStatus::Busy, &e.to_string()),
            }
        }
        ControlKind::SelectVariants => {
            let mut wanted = Vec::new();
            for c in req.variant_choices() {
                match c {
                    Ok((s, v)) if !s.is_empty() && !v.is_empty() => {
                        wanted.push((s.to_owned(), v.to_owned()))
                    }
                    Ok(_) => {
                        return reject(
                            shared,
                            req,
                            ControlStatus::Invalid,
                            "empty slot or variant name",
                        );
                    }
                    Err(e) => {
                        return reject(
                            shared,
                            req,
                            ControlStatus::Invalid,
                            &format!("bad UTF-8: {e}"),
                        );
                    }
                }
            }
            if wanted.is_empty() {
                return reject(shared, req, ControlStatus::Invalid, "no variant choices");
            }
            let (path, mut choices) = loader(shared);
            for (s, v) in wanted {
                choices.retain(|(cs, _)| *cs != s);
                choices.push((s, v));
            }
            load_and_hand_over(shared, req, path, choices)
        }
        ControlKind::InjectFault | ControlKind::ClearFault => {
            fault(shared, req, kind == ControlKind::ClearFault)
        }
        ControlKind::LoadModel => match decode_str(&req.path) {
            Ok(p) if !p.is_empty() => load_and_hand_over(shared, req, PathBuf::from(p), Vec::new()),
            Ok(_) => reject(shared, req, ControlStatus::Invalid, "empty model path"),
            Err(e) => reject(
                shared,
                req,
                ControlStatus::Invalid,
                &format!("bad UTF-8: {e}"),
            ),
        },
    }
}

/// How long a malfunction request may wait for the loop to apply it.
const FAULT_TIMEOUT: Duration = Duration::from_secs(2);

/// Resolves an inject / clear fault request against the running model and hands it to the
/// loop through the mailbox ([`super::shared::FaultMailbox`]); answered once applied.
fn fault(shared: &Shared, req: &ControlRequest, clear: bool) -> ControlResponse {
    use super::shared::{FAULT_APPLIED, FAULT_BAD_VALUE};
    use sim_ipc::MalfunctionKind;
    let model = current(shared).1;
    let kind = MalfunctionKind::from_u32(req.fault);
    let all = clear && req.fault == 0;
    let Some(kind) = kind.or(if all {
        Some(MalfunctionKind::HoseBurst)
    } else {
        None
    }) else {
        return reject(
            shared,
            req,
            ControlStatus::Invalid,
            &format!("unknown malfunction kind {}", req.fault),
        );
    };
    let target = match decode_str(&req.path) {
        Ok("") => req.fault_target,
        Ok(name) if !all => match sim_session::fault::resolve_target(&model, kind, name) {
            Ok(t) => t,
            Err(e) => return reject(shared, req, ControlStatus::Invalid, &e),
        },
        Ok(_) => 0,
        Err(e) => {
            return reject(
                shared,
                req,
                ControlStatus::Invalid,
                &format!("bad UTF-8: {e}"),
            );
        }
    };
    let mb = &shared.faults;
    let start = Instant::now();
    // One request at a time: the previous one is applied (or abandoned after its timeout).
    while mb.posted.load(Ordering::Acquire) != mb.done.load(Ordering::Acquire) {
        if start.elapsed() > FAULT_TIMEOUT {
            return ControlResponse::answer(
                req,
                ControlStatus::Busy,
                "the solver loop has not taken the previous malfunction request",
            );
        }
        std::thread::sleep(Duration::from_micros(200));
    }
    mb.kind.store(req.fault, Ordering::Relaxed);
    mb.target.store(target, Ordering::Relaxed);
    mb.value_bits
        .store(req.fault_value.to_bits(), Ordering::Relaxed);
    mb.clear.store(clear, Ordering::Relaxed);
    let seq = mb.posted.load(Ordering::Relaxed) + 1;
    mb.posted.store(seq, Ordering::Release);
    while mb.done.load(Ordering::Acquire) != seq {
        if start.elapsed() > FAULT_TIMEOUT {
            return ControlResponse::answer(
                req,
                ControlStatus::Busy,
                "the solver loop did not apply the malfunction within 2 s",
            );
        }
        std::thread::sleep(Duration::from_micros(200));
    }
    let what = if all {
        "every malfunction".to_owned()
    } else {
        sim_session::fault::describe(
            &model,
            &sim_session::fault::FaultRequest {
                kind,
                target,
                value: req.fault_value,
            },
        )
    };
    match mb.result.load(Ordering::Relaxed) {
        FAULT_APPLIED => ControlResponse::answer(
            req,
            ControlStatus::Ok,
            &format!("{} {what}", if clear { "cleared" } else { "injected" }),
        ),
        FAULT_BAD_VALUE => reject(
            shared,
            req,
            ControlStatus::Invalid,
            &format!("{what}: parameter not finite or out of range"),
        ),
        _ => reject(
            shared,
            req,
            ControlStatus::Invalid,
            &format!("{what}: no such target in model '{}'", model.name),
        ),
    }
}

fn current(shared: &Shared) -> (u64, Arc<Model>) {
    let c = shared.current.lock().unwrap_or_else(|p| p.into_inner());
    (c.generation, Arc::clone(&c.model))
}

use sim_physics::model::Model;
use sim_session::{LoadModelError, load_model};

fn loader(shared: &Shared) -> (PathBuf, Vec<(String, String)>) {
    let l = shared.loader.lock().unwrap_or_else(|p| p.into_inner());
    (l.path.clone(), l.choices.clone())
}

fn load_and_hand_over(
    shared: &Shared,
    req: &ControlRequest,
    path: PathBuf,
    choices: Vec<(String, String)>,
) -> ControlResponse {
    let shown = path.display().to_string();
    match change_model(shared, path, choices) {
        Ok(label) => ControlResponse::answer(req, ControlStatus::Ok, &format!("loaded {label}")),
        Err(ModelChangeError::Load(e)) => {
            // The whole error (with the element path) on stderr; the answer has 128 bytes,
            // so it says where and why, without the element path.
            tracing::warn!("sim solver: cannot load {shown}: {e}");
            ControlResponse::answer(req, ControlStatus::Failed, &short_error(&e))
        }
        Err(e) => ControlResponse::answer(req, e.status(), &e.to_string()),
    }
}

/// Loads `path` with `choices`, hands it to the loop and remembers what was loaded; the
/// new model's label.
pub fn change_model(
    shared: &Shared,
    path: PathBuf,
    choices: Vec<(String, String)>,
) -> Result<String, ModelChangeError> {
    let model = Arc::new(load_model(&path, &choices)?);
    let label = model_label(&model);
    hand_over(shared, model)?;
    let mut l = shared.loader.lock().unwrap_or_else(|p| p.into_inner());
    l.path = path;
    l.choices = choices;
    Ok(label)
}

/// A load error as the 128-byte answer carries it: `file:line:column: reason` (the path and
/// the reason first; never the file's contents, see `docs/limits-and-trust.md`).
fn short_error(e: &LoadModelError) -> String {
    match e {
        LoadModelError::Load(le) => {
            let l = &le.location;
            if l.line > 0 {
                format!("{}:{}:{}: {}", l.file.display(), l.line, l.column, le.kind)
            } else {
                format!("{}: {}", l.file.display(), le.kind)
            }
        }
        other => other.to_string(),
    }
}

/// Builds fresh data for `model`, hands it to the loop and drops the old instance here.
fn hand_over(shared: &Shared, model: Arc<Model>) -> Result<(), HandOverError> {
    drop(shared.exchange.collect());
    let generation = shared.next_generation.fetch_add(1, Ordering::Relaxed);
    let inst = Box::new(Instance::new(Arc::clone(&model), generation));
    if shared.exchange.offer(inst).is_err() {
        return Err(HandOverError::InProgress);
    }
    let start = Instant::now();
    loop {
        if let Some(old) = shared.exchange.collect() {
            {
                let mut c = shared.current.lock().unwrap_or_else(|p| p.into_inner());
                *c = Current { generation, model };
            }
            drop(old);
            return Ok(());
        }
        // A withdraw that finds nothing means the loop took it meanwhile: the old one is
        // about to come back.
        if start.elapsed() > HANDOVER_TIMEOUT && shared.exchange.withdraw().is_some() {
            return Err(HandOverError::Timeout(HANDOVER_TIMEOUT));
        }
        std::thread::sleep(Duration::from_micros(200));
    }
}

fn status_text(shared: &Shared) -> String {
    let (_, model) = current(shared);
    let t = f64::from_bits(shared.sim_time_bits.load(Ordering::Relaxed));
    let steps = shared.steps.load(Ordering::Relaxed);
    let safety = shared.safety.load(Ordering::Relaxed);
    let what = match SafetyState::from_u32(safety) {
        Some(SafetyState::Ok) => "ok".to_owned(),
        Some(SafetyState::WatchdogNeutral) => "watchdog neutral".to_owned(),
        Some(SafetyState::Paused) => "paused".to_owned(),
        Some(SafetyState::Faulted) => format!("FAULTED: {}", fault_sentence(shared)),
        None => format!("safety state {safety}"),
    };
    format!("{} t={t:.3}s steps={steps} {what}", model.name)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A request whose handling panics (issue 18: a loader bug a file finds) is answered as
    /// a failure instead of ending the control thread.
    #[test]
    fn a_panicking_request_is_answered_as_failed() {
        let req = ControlRequest::load_model("/some/model").unwrap();
        let r = guard(&req, || panic!("injected by the test"));
        assert_eq!(r.status, ControlStatus::Failed as u32);
        assert_eq!(r.request_kind, req.kind);
        let msg = decode_str(&r.message).unwrap();
        assert!(
            msg.contains("panicked") && msg.contains("unchanged"),
            "{msg}"
        );
        let ok = guard(&req, || {
            ControlResponse::answer(&req, ControlStatus::Ok, "fine")
        });
        assert_eq!(ok.status, ControlStatus::Ok as u32);
    }
}
