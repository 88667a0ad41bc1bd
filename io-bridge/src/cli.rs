//! The `io-bridge` command line (`clap` derive): one subcommand per bridge process. Values
//! are checked by their parsers (the error names the flag; usage errors exit 2).

use clap::{Args, Parser, Subcommand};
use sim_ipc::cli::clap_args::{LogArgs, Meta, number_in};
use std::path::PathBuf;

/// io-bridge - input bridges (CAN, joystick, timeline) and the motion-platform bridge
#[derive(Debug, Parser)]
// A flag given twice: the last one wins, as the bridges always did (clap propagates the
// setting to the subcommands).
#[command(name = "io-bridge", version, args_override_self = true)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
    #[command(flatten)]
    pub log: LogArgs,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// ISO 11783-7 auxiliary valve commands (slcan, SocketCAN, candump log) -> {prefix}/command
    Can(CanArgs),
    /// Evdev joysticks (live or recorded) through a mapping -> {prefix}/command
    Joystick(JoystickArgs),
    /// A command timeline (docs/timeline.md) -> {prefix}/command
    Timeline(TimelineArgs),
    /// Solver state -> washout -> platform IK -> UDP (stdin: engage | disengage | quit)
    Motion(MotionArgs),
    #[command(flatten)]
    Meta(Meta),
}

/// A byte: decimal 0..255 or hex 0x00..0xFF.
pub fn byte(s: &str) -> Result<u8, String> {
    let r = if let Some(h) = s.strip_prefix("0x").or_else(|| s.strip_prefix("0X")) {
        u8::from_str_radix(h, 16)
    } else {
        s.parse()
    };
    r.map_err(|_| format!("'{s}' is not a byte (0..255 or 0x00..0xFF)"))
}

/// `N=CH` or `N=CH:GAIN`: valve N (0..15) drives channel CH with a finite gain.
pub fn valve(v: &str) -> Result<(usize, usize, f64), String> {
    let bad = || format!("'{v}' is not N=CH or N=CH:GAIN (valve 0..15, channel 0..15)");
    let (n, rest) = v.split_once('=').ok_or_else(bad)?;
    let (ch, gain) = rest.split_once(':').unwrap_or((rest, "1"));
    let n: usize = n.parse().ok().filter(|&n| n < 16).ok_or_else(bad)?;
    let ch: usize = ch
        .parse()
        .ok()
        .filter(|&c| c < sim_ipc::MAX_CHANNELS)
        .ok_or_else(bad)?;
    let gain: f64 = gain
        .parse()
        .ok()
        .filter(|g: &f64| g.is_finite())
        .ok_or_else(bad)?;
    Ok((n, ch, gain))
}

/// `ID=PATH`.
pub fn id_path(v: &str) -> Result<(String, PathBuf), String> {
    let (id, p) = v
        .split_once('=')
        .ok_or_else(|| format!("'{v}' is not ID=PATH"))?;
    Ok((id.to_owned(), PathBuf::from(p)))
}

/// The control pattern of the sticks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PatternArg {
    #[value(alias = "ISO")]
    Iso,
    #[value(alias = "SAE")]
    Sae,
}

#[derive(Debug, Clone, Args)]
#[command(group = clap::ArgGroup::new("transport").required(true).args(["slcan", "socketcan", "candump"]))]
pub struct CanArgs {
    /// An slcan (LAWICEL) adapter on this serial device
    #[arg(long, value_name = "PATH")]
    pub slcan: Option<PathBuf>,
    /// Serial speed
    #[arg(long, value_name = "N", default_value_t = 115_200)]
    pub baud: u32,
    /// CAN bit rate
    #[arg(long, value_name = "N", default_value_t = 250_000)]
    pub bitrate: u32,
    /// A SocketCAN interface (can0, vcan0)
    #[arg(long, value_name = "IFACE")]
    pub socketcan: Option<String>,
    /// A candump log (-L format or screen format), played in its timing
    #[arg(long, value_name = "FILE")]
    pub candump: Option<PathBuf>,
    /// Play the log as fast as possible
    #[arg(long)]
    pub fast: bool,
    /// A longer gap between logged frames is replayed as 1 s (or S if shorter)
    #[arg(long, value_name = "S", default_value_t = crate::gaps::DEFAULT_MAX_GAP_S,
          value_parser = number_in(0.01, 3600.0))]
    pub max_gap_s: f64,
    /// Write the estimated-flow frames of a log replay here
    #[arg(long, value_name = "FILE")]
    pub feedback_log: Option<PathBuf>,
    /// Service prefix
    #[arg(short, long, value_name = "P", default_value = sim_ipc::DEFAULT_PREFIX)]
    pub prefix: String,
    /// Valve N drives channel CH (default valve n -> channel n), repeatable
    #[arg(long, value_name = "N=CH[:GAIN]", value_parser = valve)]
    pub valve: Vec<(usize, usize, f64)>,
    /// A silent valve goes to fail-safe after this, ms
    #[arg(long, value_name = "N", default_value_t = 300.0, value_parser = number_in(1.0, 60_000.0))]
    pub timeout_ms: f64,
    /// Engine throttle sent with the commands
    #[arg(long, value_name = "T", default_value_t = 0.8, value_parser = number_in(0.0, 1.0))]
    pub throttle: f64,
    /// Our J1939 source address for feedback [default: 0xF0]
    #[arg(long, value_name = "A", value_parser = byte)]
    pub source_address: Option<u8>,
    /// Only frames from this source address
    #[arg(long, value_name = "A", value_parser = byte)]
    pub accept_source: Option<u8>,
    /// Estimated-flow frames per second per valve (0: none)
    #[arg(long, value_name = "F", default_value_t = 10.0, value_parser = number_in(0.0, 1000.0))]
    pub feedback_hz: f64,
    /// Seconds between status lines (0: none)
    #[arg(long, value_name = "S", default_value_t = 2.0, value_parser = number_in(0.0, 3600.0))]
    pub status_s: f64,
    /// Stop after S seconds
    #[arg(short, long, value_name = "S", value_parser = number_in(0.0, 1e9))]
    pub seconds: Option<f64>,
    /// Keep the publisher up S seconds after the end
    #[arg(long, value_name = "S", default_value_t = 0.2, value_parser = number_in(0.0, 60.0))]
    pub linger_s: f64,
    /// No status lines
    #[arg(short, long)]
    pub quiet: bool,
}

#[derive(Debug, Clone, Args)]
#[command(group = clap::ArgGroup::new("what").required(true).args(["mapping", "list"]))]
pub struct JoystickArgs {
    /// The mapping (io-bridge/config/logitech_extreme_3d_pro_pair.toml)
    #[arg(long, value_name = "FILE")]
    pub mapping: Option<PathBuf>,
    /// Override the mapping's control pattern (iso or sae)
    #[arg(long, value_enum)]
    pub pattern: Option<PatternArg>,
    /// Replay a recorded input_event stream as device ID, repeatable
    #[arg(long, value_name = "ID=FILE", value_parser = id_path)]
    pub recorded: Vec<(String, PathBuf)>,
    /// Replay as fast as possible (default: in the recording's timing)
    #[arg(long)]
    pub fast: bool,
    /// A longer gap between recorded events is a stale input: replayed as 1 s (or S if
    /// shorter) of neutral
    #[arg(long, value_name = "S", default_value_t = crate::gaps::DEFAULT_MAX_GAP_S,
          value_parser = number_in(0.01, 3600.0))]
    pub max_gap_s: f64,
    /// Use this device node for device ID (live), repeatable
    #[arg(long, value_name = "ID=PATH", value_parser = id_path)]
    pub device: Vec<(String, PathBuf)>,
    /// List the evdev devices and exit
    #[arg(long)]
    pub list: bool,
    /// Service prefix
    #[arg(short, long, value_name = "P", default_value = sim_ipc::DEFAULT_PREFIX)]
    pub prefix: String,
    /// Republish the present sample this often while idle, Hz
    #[arg(long, value_name = "F", default_value_t = 50.0, value_parser = number_in(0.0, 1000.0))]
    pub keepalive_hz: f64,
    /// Seconds between status lines (0: none)
    #[arg(long, value_name = "S", default_value_t = 2.0, value_parser = number_in(0.0, 3600.0))]
    pub status_s: f64,
    /// Stop after S seconds
    #[arg(short, long, value_name = "S", value_parser = number_in(0.0, 1e9))]
    pub seconds: Option<f64>,
    /// No status lines
    #[arg(short, long)]
    pub quiet: bool,
}

#[derive(Debug, Clone, Args)]
pub struct TimelineArgs {
    /// The timeline file
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
    /// Service prefix
    #[arg(short, long, value_name = "P", default_value = sim_ipc::DEFAULT_PREFIX)]
    pub prefix: String,
    /// Publish rate, Hz
    #[arg(short, long, value_name = "HZ", default_value_t = 100.0, value_parser = number_in(1.0, 10_000.0))]
    pub rate: f64,
    /// Play N times (0: forever)
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub loops: u32,
    /// Stop after S seconds at the latest
    #[arg(short, long, value_name = "S", value_parser = number_in(0.0, 1e9))]
    pub seconds: Option<f64>,
    /// No status lines
    #[arg(short, long)]
    pub quiet: bool,
}

#[derive(Debug, Clone, Args)]
pub struct MotionArgs {
    /// The motion config (io-bridge/config/motion.toml)
    #[arg(short, long, value_name = "FILE")]
    pub config: PathBuf,
    /// Service prefix
    #[arg(short, long, value_name = "P", default_value = sim_ipc::DEFAULT_PREFIX)]
    pub prefix: String,
    /// Engage at start (else send 'engage' on stdin)
    #[arg(long)]
    pub engage: bool,
    /// Seconds between status lines (0: none)
    #[arg(long, value_name = "S", default_value_t = 2.0, value_parser = number_in(0.0, 3600.0))]
    pub status_s: f64,
    /// Disengage and stop after S seconds
    #[arg(short, long, value_name = "S", value_parser = number_in(0.0, 1e9))]
    pub seconds: Option<f64>,
    /// No status lines
    #[arg(short, long)]
    pub quiet: bool,
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn the_command_line_is_consistent_and_refuses_with_2() {
        Cli::command().debug_assert();
        let p =
            |a: &[&str]| Cli::try_parse_from(std::iter::once("io-bridge").chain(a.iter().copied()));
        let Command::Can(c) = p(&[
            "can",
            "--candump=x.log",
            "--valve",
            "3=2:0.5",
            "--accept-source",
            "0x2A",
        ])
        .unwrap()
        .command
        else {
            panic!("can")
        };
        assert_eq!(c.valve, [(3, 2, 0.5)]);
        assert_eq!(c.accept_source, Some(0x2A));
        for bad in [
            &["can"][..],
            &["can", "--candump", "x", "--valve", "16=0"],
            &["can", "--candump", "x", "--feedbak-hz", "1"],
            &["joystick"],
            &["timeline"],
            &["motion"],
            &[],
        ] {
            let e = p(bad).unwrap_err();
            assert_eq!(e.exit_code(), 2, "{bad:?}: {e}");
        }
        let e = p(&["can", "--candump", "x", "--feedbak-hz", "1"]).unwrap_err();
        assert!(e.to_string().contains("--feedback-hz"), "{e}");
    }
}
