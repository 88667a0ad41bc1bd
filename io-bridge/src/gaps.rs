//! Timing of recorded input streams (evdev recordings, candump logs) as the bridges replay
//! them, and the waits of every bridge: nothing a recording holds can make a bridge sleep
//! past its `--seconds`, a SIGINT or a SIGTERM.
//!
//! - A gap between two recorded events longer than the bridge's `--max-gap-s`
//!   ([`DEFAULT_MAX_GAP_S`], 10 s) is not a stick held still but a stale input (a recording
//!   paused, a clock jump, a crafted file): it is replayed as [`STALE_GAP_REPLAY_S`] (1 s,
//!   or `--max-gap-s` when shorter), and the bridge says so and goes neutral for it.
//! - Every wait is cut into slices of at most [`SLICE`] (20 ms) and checks the stop flag of
//!   [`sim_ipc::signals`] and the deadline between them.

use sim_ipc::signals;
use std::path::Path;
use std::time::{Duration, Instant};

/// Longest gap between recorded events replayed as recorded, s.
pub const DEFAULT_MAX_GAP_S: f64 = 10.0;
/// How long a longer gap is replayed, s.
pub const STALE_GAP_REPLAY_S: f64 = 1.0;
/// Longest single sleep of a bridge.
pub const SLICE: Duration = Duration::from_millis(20);

/// Replay times of recorded event times, gaps capped.
#[derive(Debug, Clone)]
pub struct GapClock {
    max_gap_us: i64,
    stale_us: i64,
    last_us: Option<i64>,
    offset_us: i64,
}

/// A recorded gap longer than the cap.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StaleGap {
    /// The gap in the recording, s.
    pub recorded_s: f64,
    /// How long it is replayed, s.
    pub replayed_s: f64,
}

impl GapClock {
    /// Gaps longer than `max_gap_s` (at least 1 ms) are replayed as
    /// `min(STALE_GAP_REPLAY_S, max_gap_s)`.
    pub fn new(max_gap_s: f64) -> GapClock {
        let max_gap_us = (max_gap_s.max(1e-3) * 1e6) as i64;
        GapClock {
            max_gap_us,
            stale_us: ((STALE_GAP_REPLAY_S * 1e6) as i64).min(max_gap_us),
            last_us: None,
            offset_us: 0,
        }
    }

    /// The replay time (from the first event) of an event recorded at `t_us`, and the
    /// stale gap before it if there was one. Times out of order count as no gap.
    pub fn at(&mut self, t_us: i64) -> (Duration, Option<StaleGap>) {
        let gap = self
            .last_us
            .map_or(0, |last| t_us.saturating_sub(last).max(0));
        self.last_us = Some(t_us);
        let stale = (gap > self.max_gap_us).then_some(StaleGap {
            recorded_s: gap as f64 * 1e-6,
            replayed_s: self.stale_us as f64 * 1e-6,
        });
        let step = if stale.is_some() { self.stale_us } else { gap };
        self.offset_us = self.offset_us.saturating_add(step);
        (Duration::from_micros(self.offset_us as u64), stale)
    }
}

/// `start + seconds`, `None` for no limit (or one too far to represent).
pub fn deadline(start: Instant, seconds: Option<f64>) -> Option<Instant> {
    seconds.and_then(|s| start.checked_add(Duration::try_from_secs_f64(s).ok()?))
}

/// A stop was asked for (SIGINT, SIGTERM) or `deadline` has passed.
pub fn should_stop(deadline: Option<Instant>) -> bool {
    signals::stop_requested() || deadline.is_some_and(|d| Instant::now() >= d)
}

/// Waits until `until` in slices of at most `slice` (and [`SLICE`]), running `tick` after
/// each; returns `false` (early) when [`should_stop`].
pub fn wait_until(
    until: Instant,
    deadline: Option<Instant>,
    slice: Duration,
    mut tick: impl FnMut(),
) -> bool {
    loop {
        if should_stop(deadline) {
            return false;
        }
        let now = Instant::now();
        if now >= until {
            return true;
        }
        std::thread::sleep((until - now).min(slice).min(SLICE));
        tick();
    }
}

/// The largest file a bridge reads whole (a recorded evdev stream, a candump log, a mapping
/// or a config): 512 MiB, some 20 hours of a joystick at 1 kHz or of a busy CAN bus at 8 kB/s.
pub const MAX_FILE_BYTES: u64 = 512 << 20;

/// Refuses a path that is not a regular file (a FIFO would block the read, a device never
/// end) or is larger than [`MAX_FILE_BYTES`], from its metadata before it is opened.
pub fn check_regular(path: &Path) -> std::io::Result<()> {
    use std::os::unix::fs::FileTypeExt;
    let meta = std::fs::metadata(path)?;
    let ft = meta.file_type();
    let kind = if ft.is_file() {
        if meta.len() > MAX_FILE_BYTES {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                format!(
                    "is {} bytes, more than the {MAX_FILE_BYTES} a bridge reads",
                    meta.len()
                ),
            ));
        }
        return Ok(());
    } else if ft.is_dir() {
        "a directory"
    } else if ft.is_fifo() {
        "a FIFO (named pipe)"
    } else if ft.is_char_device() {
        "a character device"
    } else if ft.is_block_device() {
        "a block device"
    } else if ft.is_socket() {
        "a socket"
    } else {
        "a special file"
    };
    Err(std::io::Error::new(
        std::io::ErrorKind::InvalidInput,
        format!("is {kind}, not a regular file: recordings are read from regular files only"),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaps_up_to_the_cap_are_kept_longer_ones_replayed_as_one_second() {
        let mut c = GapClock::new(10.0);
        assert_eq!(c.at(5_000_000), (Duration::ZERO, None));
        assert_eq!(c.at(5_500_000).0, Duration::from_millis(500));
        assert_eq!(c.at(14_500_000), (Duration::from_millis(9500), None));
        let (t, stale) = c.at(14_500_000 + 1_000_000_000_000);
        assert_eq!(t, Duration::from_millis(10_500));
        assert_eq!(
            stale,
            Some(StaleGap {
                recorded_s: 1e6,
                replayed_s: 1.0
            })
        );
        // Out of order and saturated times: no gap, no overflow.
        assert_eq!(c.at(0).0, Duration::from_millis(10_500));
        assert!(c.at(i64::MAX).1.is_some());
        assert!(c.at(i64::MIN).1.is_none());
        // A cap under 1 s replays long gaps as the cap.
        let mut c = GapClock::new(0.2);
        c.at(0);
        assert_eq!(c.at(3_000_000).0, Duration::from_millis(200));
    }

    #[test]
    fn deadlines_and_file_kinds() {
        let now = Instant::now();
        assert!(deadline(now, None).is_none());
        assert!(deadline(now, Some(1e30)).is_none());
        assert!(deadline(now, Some(2.0)).is_some_and(|d| d > now));
        assert!(check_regular(Path::new("/dev/null")).is_err_and(|e| {
            e.to_string()
                .contains("is a character device, not a regular file")
        }));
        assert!(check_regular(Path::new("/")).is_err());
        assert!(check_regular(Path::new(env!("CARGO_MANIFEST_PATH"))).is_ok());
    }
}
