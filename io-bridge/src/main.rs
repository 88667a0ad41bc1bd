//! `io-bridge`: the bridge processes. Each subcommand is its own process:
//!
//! - `io-bridge can`: CAN valve commands (slcan, SocketCAN, candump log) -> commands.
//! - `io-bridge joystick`: evdev joysticks (or a recorded event stream) -> commands.
//! - `io-bridge timeline`: a scripted timeline -> commands.
//! - `io-bridge motion`: solver state -> washout -> platform IK -> UDP.
//!
//! `io-bridge SUBCOMMAND --help` lists the flags.

use io_bridge::BridgeError;
use io_bridge::can::run::{CanRunConfig, Transport};
use io_bridge::can::valve_bridge::ValveBridgeConfig;
use sim_ipc as ipc;
use sim_ipc::cli::Args;
use std::path::PathBuf;
use std::process::ExitCode;

const USAGE: &str = "usage: io-bridge <can|joystick|timeline|motion> [flags] (--help for each)";

const CAN_HELP: &str = "io-bridge can: ISO 11783-7 auxiliary valve commands -> {prefix}/command
  --slcan PATH          an slcan (LAWICEL) adapter on this serial device
  --baud N              serial speed (115200)
  --bitrate N           CAN bit rate (250000)
  --socketcan IFACE     a SocketCAN interface (can0, vcan0)
  --candump FILE        a candump log (-L format or screen format), played in its timing
  --fast                play the log as fast as possible
  --max-gap-s S         a longer gap between logged frames is replayed as 1 s (or S if
                        shorter) (10)
  --feedback-log FILE   write the estimated-flow frames of a log replay here
  --prefix P            service prefix (sim)
  --valve N=CH[:GAIN]   valve N drives channel CH (default valve n -> channel n)
  --timeout-ms N        a silent valve goes to fail-safe after this (300)
  --throttle T          engine throttle sent with the commands (0.8)
  --source-address A    our J1939 source address for feedback (0xF0)
  --accept-source A     only frames from this source address
  --feedback-hz F       estimated-flow frames per second per valve (10; 0 none)
  --status-s S          seconds between status lines (2; 0 none)
  --seconds S           stop after S seconds
  --linger-s S          keep the publisher up S seconds after the end (0.2)
  --quiet";

fn parse_u8(s: &str, flag: &str) -> Result<u8, BridgeError> {
    let r = if let Some(h) = s.strip_prefix("0x").or_else(|| s.strip_prefix("0X")) {
        u8::from_str_radix(h, 16)
    } else {
        s.parse()
    };
    r.map_err(|_| BridgeError::BadValue {
        flag: flag.to_owned(),
        value: s.to_owned(),
        expected: "a byte (0..255 or 0x00..0xFF)",
    })
}

fn can_main(mut a: Args) -> Result<(), BridgeError> {
    let mut transport = None;
    let (mut baud, mut bitrate) = (115_200u32, 250_000u32);
    let mut realtime = true;
    let mut feedback_log = None;
    let mut cfg = CanRunConfig {
        prefix: ipc::DEFAULT_PREFIX.to_owned(),
        transport: Transport::SocketCan {
            iface: String::new(),
        },
        valves: ValveBridgeConfig::default(),
        feedback_hz: 10.0,
        status_s: 2.0,
        seconds: None,
        max_gap_s: io_bridge::gaps::DEFAULT_MAX_GAP_S,
        quiet: false,
        linger_s: 0.2,
    };
    let mut custom_map = false;
    while let Some(flag) = a.next_flag() {
        match flag.as_str() {
            "--help" | "-h" => {
                println!("{CAN_HELP}");
                return Ok(());
            }
            "--slcan" => transport = Some(("slcan", a.value(&flag)?)),
            "--socketcan" => transport = Some(("socketcan", a.value(&flag)?)),
            "--candump" => transport = Some(("candump", a.value(&flag)?)),
            "--baud" => baud = a.parse(&flag)?,
            "--bitrate" => bitrate = a.parse(&flag)?,
            "--fast" => realtime = false,
            "--max-gap-s" => cfg.max_gap_s = a.number(&flag, 0.01, 3600.0)?,
            "--feedback-log" => feedback_log = Some(PathBuf::from(a.value(&flag)?)),
            "--prefix" => cfg.prefix = a.value(&flag)?,
            "--valve" => {
                let v = a.value(&flag)?;
                if !custom_map {
                    cfg.valves.valve_channel = [None; 16];
                    custom_map = true;
                }
                let bad = || BridgeError::BadValue {
                    flag: "--valve".to_owned(),
                    value: v.clone(),
                    expected: "N=CH or N=CH:GAIN (valve 0..15, channel 0..15)",
                };
                let (n, rest) = v.split_once('=').ok_or_else(bad)?;
                let (ch, gain) = rest.split_once(':').unwrap_or((rest, "1"));
                let n: usize = n.parse().ok().filter(|&n| n < 16).ok_or_else(bad)?;
                let ch: usize = ch
                    .parse()
                    .ok()
                    .filter(|&c| c < ipc::MAX_CHANNELS)
                    .ok_or_else(bad)?;
                let gain: f64 = gain
                    .parse()
                    .ok()
                    .filter(|g: &f64| g.is_finite())
                    .ok_or_else(bad)?;
                cfg.valves.valve_channel[n] = Some((ch, gain));
            }
            "--timeout-ms" => {
                cfg.valves.timeout_ns = (a.number(&flag, 1.0, 60_000.0)? * 1e6) as u64
            }
            "--throttle" => cfg.valves.throttle = a.number(&flag, 0.0, 1.0)?,
            "--source-address" => cfg.valves.source_address = parse_u8(&a.value(&flag)?, &flag)?,
            "--accept-source" => {
                cfg.valves.accept_source = Some(parse_u8(&a.value(&flag)?, &flag)?)
            }
            "--feedback-hz" => cfg.feedback_hz = a.number(&flag, 0.0, 1000.0)?,
            "--status-s" => cfg.status_s = a.number(&flag, 0.0, 3600.0)?,
            "--seconds" => cfg.seconds = Some(a.number(&flag, 0.0, 1e9)?),
            "--quiet" => cfg.quiet = true,
            "--linger-s" => cfg.linger_s = a.number(&flag, 0.0, 60.0)?,
            other => {
                return Err(BridgeError::UnknownFlag {
                    command: "io-bridge can",
                    flag: other.to_owned(),
                    help: CAN_HELP,
                });
            }
        }
    }
    cfg.transport = match transport {
        Some(("slcan", p)) => Transport::Slcan {
            path: p.into(),
            baud,
            bitrate,
        },
        Some(("socketcan", i)) => Transport::SocketCan { iface: i },
        Some((_, p)) => Transport::Candump {
            path: p.into(),
            realtime,
            feedback_log,
        },
        None => {
            return Err(BridgeError::Missing {
                command: "io-bridge can",
                what: "give --slcan, --socketcan or --candump",
                help: CAN_HELP,
            });
        }
    };
    io_bridge::can::run::run(&cfg).map(|_| ())
}

fn main() -> ExitCode {
    let mut argv: Vec<String> = std::env::args().skip(1).collect();
    if argv.is_empty() {
        eprintln!("{USAGE}");
        return ExitCode::from(2);
    }
    let sub = argv.remove(0);
    let args = Args::new(argv);
    let r = match sub.as_str() {
        "can" => can_main(args),
        "joystick" => io_bridge::joystick::run::main(args),
        "timeline" => io_bridge::timeline::main(args),
        "motion" => io_bridge::motion::run::main(args),
        "--help" | "-h" | "help" => {
            println!("{USAGE}");
            Ok(())
        }
        other => Err(BridgeError::UnknownSubcommand {
            name: other.to_owned(),
            usage: USAGE,
        }),
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{e}");
            ExitCode::FAILURE
        }
    }
}
