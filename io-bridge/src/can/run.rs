//! The CAN bridge process (`io-bridge can`): a transport, the valve bridge, the command
//! publisher, the solver's safety state for the feedback, and a status line.

use super::socketcan_port::{CanPort, CandumpPort, PortEvent, SlcanPort, SocketCanPort};
use super::valve_bridge::{FrameOutcome, ValveBridge, ValveBridgeConfig, ValveCounters};
use crate::BridgeError;
use crate::gaps;
use crate::publish::CommandPublisher;
use crate::status::{Reporter, StateWatch};
use sim_ipc::signals;
use sim_ipc::{self as ipc, CommandSource};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// Where the frames come from.
#[derive(Debug, Clone, PartialEq)]
pub enum Transport {
    /// An slcan adapter: serial device, serial speed, CAN bit rate.
    Slcan {
        path: PathBuf,
        baud: u32,
        bitrate: u32,
    },
    /// A SocketCAN interface.
    SocketCan { iface: String },
    /// A candump log; `realtime` plays it in its own timing; feedback frames go to `feedback_log`.
    Candump {
        path: PathBuf,
        realtime: bool,
        feedback_log: Option<PathBuf>,
    },
}

/// Settings of the CAN bridge process.
#[derive(Debug, Clone)]
pub struct CanRunConfig {
    pub prefix: String,
    pub transport: Transport,
    pub valves: ValveBridgeConfig,
    /// Estimated-flow frames per second for each commanded valve (0: none).
    pub feedback_hz: f64,
    /// Seconds between status lines on stderr (0: none).
    pub status_s: f64,
    /// Stop after this long (tests, replays), s.
    pub seconds: Option<f64>,
    /// A candump log's gap longer than this is replayed as 1 s (or this, if shorter), s
    /// ([`crate::gaps`]).
    pub max_gap_s: f64,
    pub quiet: bool,
    /// After the end of a log, keep the publisher up this long so subscribers can still
    /// read the last samples (they live in the publisher's shared memory), s.
    pub linger_s: f64,
}

fn open(t: &Transport, max_gap_s: f64) -> std::io::Result<Box<dyn CanPort>> {
    Ok(match t {
        Transport::Slcan {
            path,
            baud,
            bitrate,
        } => Box::new(SlcanPort::open(path, *baud, *bitrate)?),
        Transport::SocketCan { iface } => Box::new(SocketCanPort::open(iface)?),
        Transport::Candump {
            path,
            realtime,
            feedback_log,
        } => Box::new(CandumpPort::open(
            path,
            *realtime,
            max_gap_s,
            feedback_log.as_deref(),
        )?),
    })
}

/// Runs until a signal, the end of a log, or `seconds`; returns the counters.
pub fn run(cfg: &CanRunConfig) -> Result<ValveCounters, BridgeError> {
    signals::install()?;
    let mut publisher = CommandPublisher::new(&cfg.prefix, "io_bridge_can", CommandSource::Can)?;
    let mut watch = StateWatch::new(&cfg.prefix)?;
    let mut bridge = ValveBridge::new(cfg.valves.clone());
    let mut report = Reporter::new("io-bridge can", cfg.quiet);
    let is_log = matches!(cfg.transport, Transport::Candump { .. });
    let start = Instant::now();
    let deadline = gaps::deadline(start, cfg.seconds);
    let feedback_every =
        (cfg.feedback_hz > 0.0).then(|| Duration::from_secs_f64(1.0 / cfg.feedback_hz));
    let mut next_feedback = Instant::now();
    let mut next_status = Instant::now() + Duration::from_secs_f64(cfg.status_s.max(0.1));
    let mut port: Option<Box<dyn CanPort>> = None;
    let mut next_open = Instant::now();
    let mut link = String::from("connecting");
    loop {
        if gaps::should_stop(deadline) {
            break;
        }
        if port.is_none() && Instant::now() >= next_open {
            match open(&cfg.transport, cfg.max_gap_s) {
                Ok(p) => {
                    link = format!("connected to {}", p.describe());
                    report.note(&link);
                    port = Some(p);
                }
                Err(e) => {
                    if is_log {
                        return Err(BridgeError::CandumpLog(e));
                    }
                    let msg = format!(
                        "cannot open {:?}: {e}; retrying every second",
                        cfg.transport
                    );
                    if link != msg {
                        report.note(&msg);
                        link = msg;
                    }
                    next_open = Instant::now() + Duration::from_secs(1);
                }
            }
        }
        let now_ns = ipc::monotonic_ns();
        let mut lost: Option<String> = None;
        let mut ended = false;
        if let Some(p) = port.as_mut() {
            match p.recv(Duration::from_millis(2)) {
                Ok(Some(PortEvent::Frame(f))) => match bridge.on_frame(&f, ipc::monotonic_ns()) {
                    FrameOutcome::Command(s) => {
                        if let Err(e) = publisher.publish(&s) {
                            report.problem("publish", &e.to_string());
                        }
                    }
                    FrameOutcome::Ignored => {}
                    FrameOutcome::Rejected(e) => {
                        report.problem("frame", &format!("frame {f}: {e}"))
                    }
                },
                Ok(Some(PortEvent::Malformed(m))) => {
                    bridge.counters.malformed += 1;
                    report.problem("malformed", &m);
                }
                Ok(Some(PortEvent::AdapterError)) => {
                    report.problem("adapter", "the adapter reported an error")
                }
                Ok(Some(PortEvent::End)) => ended = true,
                Ok(Some(PortEvent::StaleGap(g))) => report.note(&format!(
                    "{:.3} s without frames in the log (more than --max-gap-s {}): replayed as \
                     {} s; the valves go to fail-safe after their timeout",
                    g.recorded_s, cfg.max_gap_s, g.replayed_s
                )),
                Ok(None) => {}
                Err(e) => lost = Some(format!("{}: {e}", p.describe())),
            }
        } else {
            std::thread::sleep(Duration::from_millis(2));
        }
        if let Some(why) = lost {
            // The device went away: neutral at once, then reconnect attempts.
            let s = bridge.all_to_fail_safe();
            if let Err(e) = publisher.publish(&s) {
                report.problem("publish", &e.to_string());
            }
            link = format!("disconnected ({why}); neutral sent, reconnecting");
            report.note(&link);
            port = None;
            next_open = Instant::now() + Duration::from_millis(500);
        }
        if ended {
            break;
        }
        if let Some(s) = bridge.poll(now_ns) {
            report.note("valve command timed out: fail-safe (neutral) sent");
            if let Err(e) = publisher.publish(&s) {
                report.problem("publish", &e.to_string());
            }
        }
        watch.update();
        if let (Some(every), Some(p)) = (feedback_every, port.as_mut())
            && Instant::now() >= next_feedback
        {
            next_feedback += every;
            if next_feedback < Instant::now() {
                next_feedback = Instant::now() + every;
            }
            let safety = watch.safety();
            let valves: Vec<u8> = bridge.seen_valves().collect();
            for v in valves {
                if let Err(e) = p.send(&bridge.feedback(v, safety)) {
                    report.problem("send", &format!("feedback frame: {e}"));
                }
            }
        }
        if cfg.status_s > 0.0 && Instant::now() >= next_status {
            next_status = Instant::now() + Duration::from_secs_f64(cfg.status_s);
            let c = bridge.counters;
            report.status(&format!(
                "{link} | frames {} taken {} rejected {} malformed {} | timeouts {} | published {} | solver {}",
                c.frames, c.accepted, c.rejected(), c.malformed, c.timeouts, publisher.published(), watch.describe()
            ));
        }
    }
    let s = bridge.all_to_fail_safe();
    let _ = publisher.publish(&s);
    // Not after a signal: it asked to stop now. A signal during the linger ends it too.
    if cfg.linger_s > 0.0 && !signals::stop_requested() {
        let until = Instant::now() + Duration::from_secs_f64(cfg.linger_s);
        gaps::wait_until(until, None, gaps::SLICE, || {});
    }
    let c = bridge.counters;
    if !cfg.quiet {
        println!(
            "io-bridge can: {} frames, {} taken, {} rejected (not extended {}, remote {}, unknown PGN {}, wrong DLC {}, out of range {}, reserved {}, ignored {}), {} malformed, {} timeouts, {} commands published",
            c.frames,
            c.accepted,
            c.rejected(),
            c.not_extended,
            c.remote,
            c.unknown_pgn,
            c.wrong_dlc,
            c.out_of_range,
            c.reserved,
            c.ignored,
            c.malformed,
            c.timeouts,
            publisher.published()
        );
    }
    Ok(c)
}
