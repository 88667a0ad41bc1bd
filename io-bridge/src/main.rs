//! `io-bridge`: the bridge processes. Each subcommand is its own process:
//!
//! - `io-bridge can`: CAN valve commands (slcan, SocketCAN, candump log) -> commands.
//! - `io-bridge joystick`: evdev joysticks (or a recorded event stream) -> commands.
//! - `io-bridge timeline`: a scripted timeline -> commands.
//! - `io-bridge motion`: solver state -> washout -> platform IK -> UDP.
//!
//! `io-bridge SUBCOMMAND --help` lists the flags.

use clap::{CommandFactory, Parser};
use io_bridge::BridgeError;
use io_bridge::can::run::{CanRunConfig, Transport};
use io_bridge::can::valve_bridge::ValveBridgeConfig;
use io_bridge::cli::{CanArgs, Cli, Command};
use sim_ipc::cli::clap_args::run_meta;
use std::process::ExitCode;

fn can_main(a: CanArgs) -> Result<(), BridgeError> {
    let mut valves = ValveBridgeConfig::default();
    if !a.valve.is_empty() {
        valves.valve_channel = [None; 16];
        for &(n, ch, gain) in &a.valve {
            valves.valve_channel[n] = Some((ch, gain));
        }
    }
    valves.timeout_ns = (a.timeout_ms * 1e6) as u64;
    valves.throttle = a.throttle;
    if let Some(sa) = a.source_address {
        valves.source_address = sa;
    }
    valves.accept_source = a.accept_source;
    // Exactly one transport: the argument group requires it.
    let transport = match (a.slcan, a.socketcan, a.candump) {
        (Some(path), _, _) => Transport::Slcan {
            path,
            baud: a.baud,
            bitrate: a.bitrate,
        },
        (_, Some(iface), _) => Transport::SocketCan { iface },
        (_, _, Some(path)) => Transport::Candump {
            path,
            realtime: !a.fast,
            feedback_log: a.feedback_log,
        },
        (None, None, None) => {
            return Err(BridgeError::Missing {
                command: "io-bridge can",
                what: "give --slcan, --socketcan or --candump",
                help: "io-bridge can --help",
            });
        }
    };
    let cfg = CanRunConfig {
        prefix: a.prefix,
        transport,
        valves,
        feedback_hz: a.feedback_hz,
        status_s: a.status_s,
        seconds: a.seconds,
        max_gap_s: a.max_gap_s,
        quiet: a.quiet,
        linger_s: a.linger_s,
    };
    io_bridge::can::run::run(&cfg).map(|_| ())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    cli.log.init(Cli::command());
    let r = match cli.command {
        Command::Can(a) => can_main(a),
        Command::Joystick(a) => io_bridge::joystick::run::main(a),
        Command::Timeline(a) => io_bridge::timeline::main(a),
        Command::Motion(a) => io_bridge::motion::run::main(a),
        Command::Meta(m) => run_meta(Cli::command(), &m).map_err(|error| BridgeError::Read {
            path: "man pages".into(),
            error,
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
