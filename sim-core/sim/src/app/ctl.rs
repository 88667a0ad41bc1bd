//! `sim ctl`: one request to a running solver's control service ({prefix}/control) through
//! the client of [`sim_ipc::control_request`] (the one the viewer's configurator and the
//! tests use), its answer as one line.

use clap::Subcommand;
use sim_ipc::{
    self as ipc, ControlKind, ControlRequest, ControlStatus, IpcError, MalfunctionKind, decode_str,
};

/// A malfunction kind by name.
fn malfunction_kind(s: &str) -> Result<MalfunctionKind, String> {
    MalfunctionKind::from_name(s).ok_or_else(|| {
        let names: Vec<&str> = MalfunctionKind::ALL.iter().map(|k| k.name()).collect();
        format!("unknown malfunction '{s}' (one of {})", names.join(", "))
    })
}
use std::fmt;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// What `sim ctl` asks the solver (one `ControlRequest` each).
#[derive(Debug, Clone, Subcommand)]
pub enum CtlRequest {
    /// Is the solver there? Prints its answer and the round-trip time
    Ping,
    /// Back to the model's initial state (time 0)
    Reset,
    /// Hold the simulation (the state keeps being published, the time stops)
    Pause,
    /// Go on after a pause
    Resume,
    /// Load another model (every slot at its default variant) in the running solver; the
    /// path as the solver's process sees it
    Load {
        /// Machine folder or file
        #[arg(value_name = "PATH")]
        model: PathBuf,
    },
    /// Reload the present model with other variant choices
    Variant {
        /// SLOT=NAME, one or more
        #[arg(value_name = "SLOT=NAME", required = true, value_parser = sim_ipc::cli::clap_args::slot_variant)]
        choices: Vec<(String, String)>,
    },
    /// Inject a malfunction (docs/instructor.md): KIND TARGET [VALUE], e.g.
    /// `hose_burst boom_a 2e-7`, `spool_stuck valve_boom`, `engine_derate - 0.5`,
    /// `channel_frozen 1`, `sensor_frozen boom_cyl_left`
    Fault {
        /// hose_burst, spool_stuck, pump_displacement, engine_derate, engine_stall,
        /// relief_setting, channel_frozen, channel_lost, sensor_frozen
        #[arg(value_name = "KIND", value_parser = malfunction_kind)]
        kind: MalfunctionKind,
        /// The element's name (or index; `-` for the engine kinds)
        #[arg(value_name = "TARGET", default_value = "-")]
        target: String,
        /// Burst orifice Cv, m³/(s·√Pa), or the factor
        #[arg(
            value_name = "VALUE",
            default_value_t = 0.0,
            allow_negative_numbers = true
        )]
        value: f64,
    },
    /// Clear a malfunction (KIND TARGET), or every one (`all`)
    Clear {
        /// A malfunction kind, or `all`
        #[arg(value_name = "KIND")]
        kind: String,
        #[arg(value_name = "TARGET", default_value = "-")]
        target: String,
    },
    /// Set the loop rate, Hz
    Rate {
        #[arg(value_name = "HZ", value_parser = sim_ipc::cli::clap_args::number_in(super::solver::RATE_RANGE.0, super::solver::RATE_RANGE.1))]
        hz: f64,
    },
}

/// Why `sim ctl` did not get an `Ok` answer.
#[derive(Debug)]
pub enum CtlError {
    /// The request could not be built (a string too long for its field).
    Encode(String),
    /// No node, no service, no answer in time.
    Ipc(IpcError),
    /// The solver answered with another status than `Ok`.
    Refused { status: String, message: String },
}

impl fmt::Display for CtlError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CtlError::Encode(e) => write!(f, "cannot build the request: {e}"),
            CtlError::Ipc(e) => write!(f, "{e}"),
            CtlError::Refused { status, message } => {
                write!(f, "the solver answered {status}: {message}")
            }
        }
    }
}

impl std::error::Error for CtlError {}

impl From<IpcError> for CtlError {
    fn from(e: IpcError) -> Self {
        CtlError::Ipc(e)
    }
}

/// The request `r` asks for.
pub fn request(r: &CtlRequest) -> Result<ControlRequest, CtlError> {
    let select = |choices: &[(String, String)]| {
        let refs: Vec<(&str, &str)> = choices
            .iter()
            .map(|(s, v)| (s.as_str(), v.as_str()))
            .collect();
        ControlRequest::select_variants(&refs).map_err(|e| CtlError::Encode(format!("{e:?}")))
    };
    Ok(match r {
        CtlRequest::Ping => ControlRequest::of(ControlKind::Ping),
        CtlRequest::Reset => ControlRequest::of(ControlKind::Reset),
        CtlRequest::Pause => ControlRequest::of(ControlKind::Pause),
        CtlRequest::Resume => ControlRequest::of(ControlKind::Resume),
        CtlRequest::Rate { hz } => ControlRequest::set_rate(*hz),
        CtlRequest::Variant { choices } => select(choices)?,
        CtlRequest::Fault {
            kind,
            target,
            value,
        } => {
            let t = if target == "-" { "" } else { target.as_str() };
            ControlRequest::fault_on(*kind, t, *value, false)
                .map_err(|e| CtlError::Encode(format!("{e:?}")))?
        }
        CtlRequest::Clear { kind, target } if kind == "all" => {
            let _ = target;
            ControlRequest::clear_fault(None, 0)
        }
        CtlRequest::Clear { kind, target } => {
            let kind = malfunction_kind(kind).map_err(CtlError::Encode)?;
            let t = if target == "-" { "" } else { target.as_str() };
            ControlRequest::fault_on(kind, t, 0.0, true)
                .map_err(|e| CtlError::Encode(format!("{e:?}")))?
        }
        CtlRequest::Load { model } => ControlRequest::load_model(&model.to_string_lossy())
            .map_err(|e| CtlError::Encode(format!("{e:?}")))?,
    })
}

/// Sends `request` to the solver on `prefix` and waits at most `timeout` s for the answer:
/// `Ok(line)` for an `Ok` answer.
pub fn run(prefix: &str, timeout: f64, request: &CtlRequest) -> Result<String, CtlError> {
    let req = self::request(request)?;
    let node = ipc::node("sim_ctl")?;
    let service = ipc::open_control(&node, prefix)?;
    let client = ipc::control_client(&service)?;
    let t0 = Instant::now();
    let r = ipc::control_request(&client, &req, Duration::from_secs_f64(timeout))?;
    let rtt = t0.elapsed();
    let status = ControlStatus::from_u32(r.status);
    let message = decode_str(&r.message).unwrap_or("(undecodable)").to_owned();
    match status {
        Some(ControlStatus::Ok) => Ok(format!(
            "{}: ok ({:.1} ms){}",
            prefix,
            rtt.as_secs_f64() * 1e3,
            if message.is_empty() {
                String::new()
            } else {
                format!(": {message}")
            }
        )),
        other => Err(CtlError::Refused {
            status: other.map_or(format!("status {}", r.status), |s| format!("{s:?}")),
            message,
        }),
    }
}
