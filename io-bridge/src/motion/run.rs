//! The motion bridge process (`io-bridge motion`): every solver state through the washout,
//! the platform state machine and the limited inverse kinematics at the output rate, UDP
//! packets to the configured destinations only. Commands on stdin (`engage`, `disengage`,
//! `quit`); SIGINT/SIGTERM disengage to park before the process ends.

use super::config::{Format, MotionConfig};
use super::packet::{MotionSample, encode_moog_dof, encode_pose};
use super::platform::{Platform, PlatformCommand, PlatformState};
use super::stewart::Stewart;
use super::washout::Washout;
use crate::BridgeError;
use crate::status::Reporter;
use sim_ipc::signals;
use sim_ipc::{self as ipc, Message, SafetyState};
use std::net::UdpSocket;
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// `io-bridge motion`.
pub fn main(a: crate::cli::MotionArgs) -> Result<(), BridgeError> {
    let (path, prefix, engage, status_s, seconds, quiet) =
        (a.config, a.prefix, a.engage, a.status_s, a.seconds, a.quiet);
    let cfg = MotionConfig::load(&path)?;
    run(&cfg, &prefix, engage, status_s, seconds, quiet)
}

fn stdin_commands() -> mpsc::Receiver<String> {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let mut line = String::new();
        while std::io::stdin().read_line(&mut line).is_ok_and(|n| n > 0) {
            if tx.send(line.trim().to_owned()).is_err() {
                break;
            }
            line.clear();
        }
    });
    rx
}

pub fn run(
    cfg: &MotionConfig,
    prefix: &str,
    engage: bool,
    status_s: f64,
    seconds: Option<f64>,
    quiet: bool,
) -> Result<(), BridgeError> {
    signals::install()?;
    let mut stewart = Stewart::new(cfg.platform.clone())?;
    let dests = cfg.destinations()?;
    // The configured interface only (checked: never every interface).
    let bind = cfg.bind_address(&dests)?;
    let socket = UdpSocket::bind(bind).map_err(|error| BridgeError::Bind {
        addr: bind.to_string(),
        error,
    })?;
    if cfg.output.allow_broadcast {
        socket.set_broadcast(true).map_err(BridgeError::Socket)?;
    }
    let node = ipc::node("io_bridge_motion")?;
    let states = ipc::subscriber(&ipc::open_state(&node, prefix)?, None)?;
    let mut washout = Washout::new(cfg.washout);
    let mut platform = Platform::new(stewart.park_pose(), cfg.output.ramp_s);
    if engage {
        platform.command(PlatformCommand::Engage);
    }
    let report = Reporter::new("io-bridge motion", quiet);
    report.note(&format!(
        "sending to {} at {} Hz; {}",
        dests
            .iter()
            .map(|(a, f)| format!("{a} ({f:?})"))
            .collect::<Vec<_>>()
            .join(", "),
        cfg.output.rate_hz,
        if engage {
            "engaging"
        } else {
            "parked: send 'engage' on stdin"
        }
    ));
    let commands = stdin_commands();
    let period = Duration::from_secs_f64(1.0 / cfg.output.rate_hz);
    let dt = period.as_secs_f64();
    let stale = Duration::from_secs_f64(cfg.output.stale_ms * 1e-3);
    let start = Instant::now();
    let mut next_out = Instant::now();
    let mut next_status = Instant::now();
    let mut last_rx: Option<Instant> = None;
    let mut last_safety = SafetyState::Ok;
    let mut last_state_seq = 0u64;
    let mut seq = 0u64;
    let (mut rejected, mut send_failures, mut limited) = (0u64, 0u64, 0u64);
    let mut stopping = false;
    loop {
        // Every state sample through the washout, in order.
        loop {
            match states.receive() {
                Ok(Some(s)) => {
                    let ok = s.layout_matches()
                        && s.seat_angular_acceleration.iter().all(|x| x.is_finite());
                    if !ok {
                        rejected += 1;
                        continue;
                    }
                    let before = washout.rejected;
                    washout.step(s.seat_specific_force, s.seat_angular_velocity);
                    if washout.rejected > before {
                        rejected += 1;
                        continue;
                    }
                    last_rx = Some(Instant::now());
                    last_safety =
                        SafetyState::from_u32(s.safety_state).unwrap_or(SafetyState::Faulted);
                    last_state_seq = s.seq;
                }
                Ok(None) => break,
                Err(e) => {
                    rejected += 1;
                    report.note(&format!("state receive: {e:?}"));
                    break;
                }
            }
        }
        while let Ok(c) = commands.try_recv() {
            match c.as_str() {
                "engage" => platform.command(PlatformCommand::Engage),
                "disengage" | "park" => platform.command(PlatformCommand::Disengage),
                "quit" => {
                    platform.command(PlatformCommand::Disengage);
                    stopping = true;
                }
                "" => {}
                other => report.note(&format!(
                    "unknown command '{other}' (engage, disengage, quit)"
                )),
            }
        }
        if !stopping
            && (signals::stop_requested()
                || seconds.is_some_and(|s| start.elapsed().as_secs_f64() >= s))
        {
            platform.command(PlatformCommand::Disengage);
            stopping = true;
        }
        let now = Instant::now();
        if now >= next_out {
            next_out += period;
            if next_out < now {
                next_out = now + period;
            }
            let fresh = last_rx.is_some_and(|t| t.elapsed() < stale);
            let healthy =
                fresh && matches!(last_safety, SafetyState::Ok | SafetyState::WatchdogNeutral);
            let (state, target) = platform.update(dt, healthy, &washout.pose());
            let (pose, lengths, flags) = stewart.step(&target, dt);
            // Parked means the legs are there, not only the ramp.
            let lag = pose
                .as_array()
                .iter()
                .zip(target.as_array())
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            let state = if state == PlatformState::Parked && lag > 1e-9 {
                PlatformState::Disengaging
            } else {
                state
            };
            if flags != 0 {
                limited += 1;
            }
            seq += 1;
            let sample = MotionSample {
                state: state as u16,
                seq,
                stamp_ns: ipc::monotonic_ns(),
                pose,
                lengths,
                flags,
                state_seq: last_state_seq,
            };
            let word = match state {
                PlatformState::Parked => cfg.output.moog.control_word_parked,
                PlatformState::Engaging => cfg.output.moog.control_word_engaging,
                PlatformState::Engaged | PlatformState::Neutral => {
                    cfg.output.moog.control_word_engaged
                }
                PlatformState::Disengaging => cfg.output.moog.control_word_disengaging,
            };
            for (addr, fmt) in &dests {
                let r = match fmt {
                    Format::Pose => socket.send_to(&encode_pose(&sample), addr),
                    Format::MoogDof => socket.send_to(&encode_moog_dof(&pose, word), addr),
                };
                if r.is_err() {
                    send_failures += 1;
                }
            }
            if stopping && state == PlatformState::Parked {
                break;
            }
            if status_s > 0.0 && now >= next_status {
                next_status = now + Duration::from_secs_f64(status_s);
                report.status(&format!(
                    "{state:?} | solver {} | cue gain {:.2} | sent {seq} | limited {limited} | states {} rejected {rejected} | send failures {send_failures}",
                    if !fresh { "STALE" } else if healthy { "ok" } else { "faulted/paused" },
                    platform.cue_gain(),
                    washout.samples
                ));
            }
        }
        std::thread::sleep(Duration::from_micros(500));
    }
    if !quiet {
        println!(
            "io-bridge motion: parked; {seq} packets per destination, {} states, {rejected} rejected, {limited} limited outputs, {send_failures} send failures",
            washout.samples
        );
    }
    Ok(())
}
