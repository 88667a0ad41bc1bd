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
use sim_ipc::rt::{OverrunPolicy, PeriodicTimer};
use sim_ipc::signals;
use sim_ipc::{self as ipc, CommandSource};
use sim_session::timeline::{DEFAULT_THROTTLE, Timeline};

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

/// `io-bridge timeline FILE`.
pub fn main(a: crate::cli::TimelineArgs) -> Result<(), BridgeError> {
    let (prefix, rate, loops, quiet) = (a.prefix, a.rate, a.loops, a.quiet);
    let seconds = a.seconds.unwrap_or(f64::INFINITY);
    let file = a.file;
    let tl = Timeline::load(&file)?;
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
            tracing::warn!("io-bridge timeline: {e}");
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
            std::path::Path::new("a.csv"),
            "# x\nt,boom,ch5,throttle\n0,0,0,0.5\n2,1,-1,1\n",
        )
        .unwrap();
        let s = sample(&tl, 1.0);
        assert!((s.channels[1] - 0.5).abs() < 1e-12 && (s.channels[5] + 0.5).abs() < 1e-12);
        assert!((s.throttle - 0.75).abs() < 1e-12);
        assert!(!s.neutral);
        assert_eq!(sample(&tl, 5.0).channels[1], 1.0);
        let e = Timeline::parse(std::path::Path::new("a.csv"), "t,boom\n0,2\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "a.csv:2: column 2 'boom': 2 is out of range -1..1"
        );
    }
}
