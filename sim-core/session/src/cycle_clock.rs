//! Work cycles and parts of a run, seen from the published state alone (the launcher's
//! summary and the viewer's HUD read them the same way).
//!
//! - A **dump** begins when `delivered_mass` rises after it stood still for [`QUIET_S`];
//!   the **cycle time** is the simulated time from one dump's start to the next (the first
//!   cycle of a part runs from the part's start, when the reader saw that start).
//! - A **part** is the run between two model loads or resets: `step_count` ("steps since
//!   the model was loaded or reset") goes back, the simulated time starts at 0 again and
//!   the delivered mass and fuel start over (a configurator's Apply, `sim ctl reset`).

/// Seconds `delivered_mass` must stand still before a rise counts as a new dump.
pub const QUIET_S: f64 = 1.0;

/// A state read this early in a part (simulated seconds) starts the part's first cycle.
pub const START_S: f64 = 1.0;

/// The cycle clock of one reader of the state.
#[derive(Debug, Default, Clone, PartialEq)]
pub struct CycleClock {
    last_steps: Option<u64>,
    last_delivered: f64,
    last_rise_t: Option<f64>,
    cycle_start: Option<f64>,
    now: f64,
    /// The last complete cycle of this part, s.
    pub last_cycle_s: Option<f64>,
    /// Dumps seen in this part.
    pub dumps: u32,
    /// Parts that began since the first state (0 for a run never reloaded).
    pub restarts: u32,
}

impl CycleClock {
    /// Takes a state's simulated time, step count and delivered mass; `true` when it begins
    /// a new part (the model was reloaded or reset since the previous state).
    pub fn push(&mut self, sim_time: f64, step_count: u64, delivered_mass: f64) -> bool {
        let first = self.last_steps.is_none();
        let new_part = self.last_steps.is_some_and(|s| step_count < s);
        if new_part {
            *self = CycleClock {
                restarts: self.restarts + 1,
                ..CycleClock::default()
            };
        }
        if (first || new_part) && sim_time < START_S {
            self.cycle_start = Some(0.0);
        }
        self.last_steps = Some(step_count);
        self.now = sim_time;
        if delivered_mass > self.last_delivered + 1e-6 {
            let new_dump = self.last_rise_t.is_none_or(|t| sim_time - t > QUIET_S);
            if new_dump {
                if let Some(s) = self.cycle_start {
                    self.last_cycle_s = Some(sim_time - s);
                }
                self.cycle_start = Some(sim_time);
                self.dumps += 1;
            }
            self.last_rise_t = Some(sim_time);
        }
        self.last_delivered = delivered_mass;
        new_part
    }

    /// Simulated seconds since the cycle now under way began, if that start was seen.
    pub fn current_s(&self) -> Option<f64> {
        self.cycle_start.map(|s| (self.now - s).max(0.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Dumps of 0.5 s at 5, 15.5 and 26 s of a part read from its start: cycles of 5 s
    /// (start to the first dump) and 10.5 s.
    #[test]
    fn a_cycle_runs_from_dump_start_to_dump_start() {
        let mut c = CycleClock::default();
        let mut mass = 0.0;
        let mut cycles = Vec::new();
        for i in 0..3000u64 {
            let t = i as f64 * 0.01;
            if [5.0, 15.5, 26.0].iter().any(|s| t >= *s && t < s + 0.5) {
                mass += 10.0;
            }
            let dumps = c.dumps;
            assert!(!c.push(t, i * 10, mass));
            if c.dumps > dumps {
                cycles.extend(c.last_cycle_s);
            }
        }
        assert_eq!(c.dumps, 3);
        assert_eq!(cycles.len(), 3, "{cycles:?}");
        assert!((cycles[0] - 5.0).abs() < 0.02, "{cycles:?}");
        assert!((cycles[2] - 10.5).abs() < 0.02, "{cycles:?}");
        assert!((c.current_s().unwrap() - (29.99 - 26.0)).abs() < 0.02);
    }

    /// A reader that joins mid-part has no cycle start until it sees a dump.
    #[test]
    fn a_late_reader_waits_for_a_dump() {
        let mut c = CycleClock::default();
        c.push(12.0, 12_000, 0.0);
        assert_eq!(c.current_s(), None);
        c.push(13.0, 13_000, 50.0);
        assert_eq!(c.last_cycle_s, None);
        assert_eq!(c.current_s(), Some(0.0));
    }

    /// A reload (the step count goes back) begins a new part: cycles and dumps start over.
    #[test]
    fn a_reload_begins_a_part() {
        let mut c = CycleClock::default();
        c.push(0.0, 0, 0.0);
        c.push(6.0, 6_000, 300.0);
        assert_eq!(c.dumps, 1);
        assert!(c.push(0.001, 1, 0.0));
        assert_eq!((c.dumps, c.restarts, c.last_cycle_s), (0, 1, None));
        assert_eq!(c.current_s(), Some(0.001));
        assert!(!c.push(0.002, 2, 0.0));
    }
}
