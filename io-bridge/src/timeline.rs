//! Scripted timelines (`io-bridge timeline`): a command timeline file (keyframes,
//! linearly interpolated; the format and its one parser are
//! [`sim_session::timeline`], documented in `docs/timeline.md`) published at a fixed rate.
//! Replays of recorded inputs go through the bridges that read them: candump logs
//! (`io-bridge can --candump`) and evdev recordings (`io-bridge joystick --recorded`),
//! each in its recorded timing.
//!
//! ```text
//! # comment lines start with '#'
//! t,boom,arm,throttle
//! 0,0,0,0.8
//! 1.0,0.5,0,0.8
//! 3.0,0.5,-0.4,0.8
//! 3.5,0,0,0.8
//! ```

use crate::BridgeError;
use crate::publish::{CommandPublisher, CommandSample};
use sim_ipc::cli::Args;
use sim_ipc::rt::{OverrunPolicy, PeriodicTimer};
use sim_ipc::signals;
use sim_ipc::{self as ipc, CommandSource};
use sim_session::timeline::{DEFAULT_THROTTLE, Timeline};
use std::path::Path;

/// The sample `timeline` gives at `t` s (held before the first and after the last
/// keyframe).
pub fn sample(timeline: &Timeline, t: f64) -> CommandSample {
    let c = timeline.sample(t);
    CommandSample {
        channels: c.channels,
        throttle: c.throttle,
        buttons: 0,
        neutral: false,
    }
}

const HELP: &str =
    "io-bridge timeline FILE: a command timeline (docs/timeline.md) -> {prefix}/command
  --prefix P     service prefix (sim)
  --rate HZ      publish rate (100)
  --loops N      play N times (1; 0 forever)
  --seconds S    stop after S seconds at the latest
  --quiet";

pub fn main(mut a: Args) -> Result<(), BridgeError> {
    let mut file = None;
    let mut prefix = ipc::DEFAULT_PREFIX.to_owned();
    let mut rate = 100.0;
    let mut loops = 1u32;
    let mut seconds = f64::INFINITY;
    let mut quiet = false;
    while let Some(flag) = a.next_flag() {
        match flag.as_str() {
            "--help" | "-h" => {
                println!("{HELP}");
                return Ok(());
            }
            "--prefix" => prefix = a.value(&flag)?,
            "--rate" => rate = a.number(&flag, 1.0, 10_000.0)?,
            "--loops" => loops = a.parse(&flag)?,
            "--seconds" => seconds = a.number(&flag, 0.0, 1e9)?,
            "--quiet" => quiet = true,
            f if !f.starts_with("--") && file.is_none() => file = Some(f.to_owned()),
            other => {
                return Err(BridgeError::UnknownFlag {
                    command: "io-bridge timeline",
                    flag: other.to_owned(),
                    help: HELP,
                });
            }
        }
    }
    let file = file.ok_or(BridgeError::Usage(HELP))?;
    let tl = Timeline::load(Path::new(&file))?;
    signals::install()?;
    let mut publisher =
        CommandPublisher::new(&prefix, "io_bridge_timeline", CommandSource::Scripted)?;
    // The loop ticks at least every 20 ms, whatever the publish rate, so that SIGINT,
    // SIGTERM and `--seconds` are seen within one tick; it publishes at `rate`.
    let tick_rate = rate.max(50.0);
    let mut timer = PeriodicTimer::with_rate(tick_rate, 0, OverrunPolicy::Skip)?;
    let start = ipc::monotonic_ns();
    timer.start_at(start);
    let total = if loops == 0 {
        f64::INFINITY
    } else {
        tl.duration() * f64::from(loops)
    }
    .min(seconds);
    let mut published_slot = None;
    loop {
        timer.wait()?;
        let t = ipc::monotonic_ns().saturating_sub(start) as f64 * 1e-9;
        if signals::stop_requested() || t > total {
            break;
        }
        let slot = (t * rate).floor() as u64;
        if published_slot == Some(slot) {
            continue;
        }
        published_slot = Some(slot);
        let local = if tl.duration() > 0.0 {
            t % tl.duration()
        } else {
            0.0
        };
        if let Err(e) = publisher.publish(&sample(&tl, local)) {
            eprintln!("io-bridge timeline: {e}");
        }
    }
    let _ = publisher.publish(&CommandSample::neutral(DEFAULT_THROTTLE));
    if !quiet {
        println!(
            "io-bridge timeline: {} commands published",
            publisher.published()
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keyframes_become_command_samples() {
        let tl = Timeline::parse(
            Path::new("a.csv"),
            "# x\nt,boom,ch5,throttle\n0,0,0,0.5\n2,1,-1,1\n",
        )
        .unwrap();
        let s = sample(&tl, 1.0);
        assert!((s.channels[1] - 0.5).abs() < 1e-12 && (s.channels[5] + 0.5).abs() < 1e-12);
        assert!((s.throttle - 0.75).abs() < 1e-12);
        assert!(!s.neutral);
        assert_eq!(sample(&tl, 5.0).channels[1], 1.0);
        let e = Timeline::parse(Path::new("a.csv"), "t,boom\n0,2\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "a.csv:2: column 2 'boom': 2 is out of range -1..1"
        );
    }
}
