//! A periodic loop timer on absolute `CLOCK_MONOTONIC` deadlines.

use super::{RtError, try_monotonic_ns};

/// What the timer does when a wake-up comes a whole period or more after its deadline.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum OverrunPolicy {
    /// Drop the deadlines already passed: the next deadline is the first one of the
    /// original grid that lies in the future. Real time is kept, simulated time falls behind.
    #[default]
    Skip,
    /// Keep every deadline: the following waits return at once until the loop has caught up.
    CatchUp,
}

/// One wake-up of [`PeriodicTimer::wait`]. All times are `CLOCK_MONOTONIC` ns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Tick {
    /// Number of this tick since [`PeriodicTimer::start`] (0 first).
    pub index: u64,
    /// The deadline this wake-up was for.
    pub deadline_ns: u64,
    /// When the wait returned; never before `deadline_ns`.
    pub woke_ns: u64,
    /// `woke_ns - deadline_ns`.
    pub lateness_ns: u64,
    /// Further deadlines that had already passed at wake-up (0 when on time). With
    /// [`OverrunPolicy::Skip`] they are dropped; with `CatchUp` they are still to come.
    pub missed: u64,
}

/// `clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)` to a grid of deadlines `period_ns`
/// apart, optionally sleeping only to `deadline - spin_ns` and busy-waiting the rest (the
/// spin trades one core's idle time for less wake-up jitter). No allocation, no lock.
#[derive(Debug, Clone)]
pub struct PeriodicTimer {
    period_ns: u64,
    spin_ns: u64,
    policy: OverrunPolicy,
    next_ns: u64,
    index: u64,
    missed_total: u64,
}

fn timespec(ns: u64) -> libc::timespec {
    libc::timespec {
        tv_sec: (ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (ns % 1_000_000_000) as libc::c_long,
    }
}

/// Sleeps until `CLOCK_MONOTONIC` reaches `ns` (`clock_nanosleep(TIMER_ABSTIME)`, retrying
/// after signals).
pub fn sleep_until(ns: u64) -> Result<(), RtError> {
    let ts = timespec(ns);
    loop {
        // SAFETY: `ts` is a valid timespec; the remainder pointer may be null with
        // TIMER_ABSTIME.
        let rc = unsafe {
            libc::clock_nanosleep(
                libc::CLOCK_MONOTONIC,
                libc::TIMER_ABSTIME,
                &ts,
                std::ptr::null_mut(),
            )
        };
        match rc {
            0 => return Ok(()),
            libc::EINTR => continue,
            errno => {
                return Err(RtError::Syscall {
                    call: "clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)",
                    errno,
                });
            }
        }
    }
}

impl PeriodicTimer {
    /// A timer with period `period_ns` and a final busy-wait of `spin_ns` (0: none; capped at
    /// the period). Call [`start`](Self::start) before the first [`wait`](Self::wait).
    pub fn new(period_ns: u64, spin_ns: u64, policy: OverrunPolicy) -> Result<Self, RtError> {
        if period_ns == 0 || period_ns >= 1 << 62 {
            return Err(RtError::InvalidPeriod);
        }
        Ok(PeriodicTimer {
            period_ns,
            spin_ns: spin_ns.min(period_ns),
            policy,
            next_ns: 0,
            index: 0,
            missed_total: 0,
        })
    }

    /// A timer at `rate_hz` (e.g. 1000.0 for the 1 ms step).
    pub fn with_rate(rate_hz: f64, spin_ns: u64, policy: OverrunPolicy) -> Result<Self, RtError> {
        if !(rate_hz.is_finite() && rate_hz > 0.0) {
            return Err(RtError::InvalidPeriod);
        }
        Self::new((1e9 / rate_hz).round() as u64, spin_ns, policy)
    }

    /// Sets the first deadline one period from now.
    pub fn start(&mut self) -> Result<(), RtError> {
        let now = try_monotonic_ns()?;
        self.start_at(now + self.period_ns);
        Ok(())
    }

    /// Sets the first deadline to `first_deadline_ns` (`CLOCK_MONOTONIC`).
    pub fn start_at(&mut self, first_deadline_ns: u64) {
        self.next_ns = first_deadline_ns;
        self.index = 0;
        self.missed_total = 0;
    }

    /// The period, ns.
    pub fn period_ns(&self) -> u64 {
        self.period_ns
    }

    /// The final busy-wait, ns.
    pub fn spin_ns(&self) -> u64 {
        self.spin_ns
    }

    /// The deadline the next [`wait`](Self::wait) sleeps to.
    pub fn next_deadline_ns(&self) -> u64 {
        self.next_ns
    }

    /// Deadlines missed since `start` (sum of [`Tick::missed`]).
    pub fn missed_total(&self) -> u64 {
        self.missed_total
    }

    /// Changes the period from the next deadline on: the pending deadline is kept, the grid
    /// continues from it with the new spacing.
    pub fn set_period(&mut self, period_ns: u64) -> Result<(), RtError> {
        if period_ns == 0 || period_ns >= 1 << 62 {
            return Err(RtError::InvalidPeriod);
        }
        self.period_ns = period_ns;
        self.spin_ns = self.spin_ns.min(period_ns);
        Ok(())
    }

    /// Blocks until the next deadline and returns the wake-up. Never returns early: after the
    /// sleep (and spin) the clock is read and, should it still be before the deadline, the
    /// wait continues.
    pub fn wait(&mut self) -> Result<Tick, RtError> {
        let deadline = self.next_ns;
        let wake_target = deadline.saturating_sub(self.spin_ns);
        let mut now = try_monotonic_ns()?;
        if now < wake_target {
            sleep_until(wake_target)?;
            now = try_monotonic_ns()?;
        }
        while now < deadline {
            std::hint::spin_loop();
            now = try_monotonic_ns()?;
        }
        let late = now - deadline;
        let missed = late / self.period_ns;
        self.next_ns = match self.policy {
            OverrunPolicy::Skip => deadline + (missed + 1) * self.period_ns,
            OverrunPolicy::CatchUp => deadline + self.period_ns,
        };
        let tick = Tick {
            index: self.index,
            deadline_ns: deadline,
            woke_ns: now,
            lateness_ns: late,
            missed,
        };
        self.index += 1;
        self.missed_total += missed;
        Ok(tick)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn invalid_periods_are_rejected() {
        assert_eq!(
            PeriodicTimer::new(0, 0, OverrunPolicy::Skip).unwrap_err(),
            RtError::InvalidPeriod
        );
        assert!(PeriodicTimer::with_rate(f64::NAN, 0, OverrunPolicy::Skip).is_err());
        assert!(PeriodicTimer::with_rate(-5.0, 0, OverrunPolicy::Skip).is_err());
        assert_eq!(
            PeriodicTimer::with_rate(1000.0, 0, OverrunPolicy::Skip)
                .unwrap()
                .period_ns(),
            1_000_000
        );
        // The spin is capped at the period.
        assert_eq!(
            PeriodicTimer::new(1000, 5000, OverrunPolicy::Skip)
                .unwrap()
                .spin_ns(),
            1000
        );
    }

    fn check_never_early(spin_ns: u64) {
        let period = 1_000_000;
        let mut t = PeriodicTimer::new(period, spin_ns, OverrunPolicy::Skip).unwrap();
        t.start().unwrap();
        let first = t.next_deadline_ns();
        let mut last_deadline = None;
        for i in 0..50 {
            let tick = t.wait().unwrap();
            assert_eq!(tick.index, i);
            assert!(tick.woke_ns >= tick.deadline_ns, "woke early: {tick:?}");
            assert_eq!(tick.lateness_ns, tick.woke_ns - tick.deadline_ns);
            // Deadlines stay on the grid and move forward.
            assert_eq!((tick.deadline_ns - first) % period, 0);
            if let Some(prev) = last_deadline {
                assert!(tick.deadline_ns > prev);
            }
            last_deadline = Some(tick.deadline_ns);
            assert!(
                t.next_deadline_ns() > tick.woke_ns,
                "Skip must schedule in the future"
            );
        }
    }

    #[test]
    fn timer_never_wakes_early_sleeping() {
        check_never_early(0);
    }

    #[test]
    fn timer_never_wakes_early_with_spin() {
        check_never_early(200_000);
    }

    #[test]
    fn skip_drops_passed_deadlines() {
        let period = 1_000_000;
        let mut t = PeriodicTimer::new(period, 0, OverrunPolicy::Skip).unwrap();
        t.start().unwrap();
        let first = t.next_deadline_ns();
        // Sleeping 5 ms puts the wake-up at least 4 periods after the first deadline.
        std::thread::sleep(Duration::from_millis(5));
        let tick = t.wait().unwrap();
        assert_eq!(tick.deadline_ns, first);
        assert!(tick.missed >= 4, "{tick:?}");
        assert_eq!(t.next_deadline_ns(), first + (tick.missed + 1) * period);
        assert!(t.next_deadline_ns() > tick.woke_ns);
        assert_eq!(t.missed_total(), tick.missed);
    }

    #[test]
    fn catch_up_keeps_every_deadline() {
        let period = 1_000_000;
        let mut t = PeriodicTimer::new(period, 0, OverrunPolicy::CatchUp).unwrap();
        t.start().unwrap();
        let first = t.next_deadline_ns();
        std::thread::sleep(Duration::from_millis(5));
        let a = t.wait().unwrap();
        let b = t.wait().unwrap();
        assert!(a.missed >= 4, "{a:?}");
        assert_eq!(a.deadline_ns, first);
        assert_eq!(b.deadline_ns, first + period);
        assert!(b.woke_ns >= b.deadline_ns);
    }

    #[test]
    fn set_period_keeps_the_pending_deadline() {
        let mut t = PeriodicTimer::new(1_000_000, 0, OverrunPolicy::CatchUp).unwrap();
        t.start_at(try_monotonic_ns().unwrap());
        let d0 = t.next_deadline_ns();
        t.set_period(2_000_000).unwrap();
        assert_eq!(t.next_deadline_ns(), d0);
        let a = t.wait().unwrap();
        assert_eq!(a.deadline_ns, d0);
        assert_eq!(t.next_deadline_ns(), d0 + 2_000_000);
        assert!(t.set_period(0).is_err());
    }
}
