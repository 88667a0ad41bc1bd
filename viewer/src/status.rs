//! The numbers of the HUD, derived from the newest state and diagnostics: real-time factor,
//! cycle time, and the labelled lines themselves. Plain functions of the messages, so they
//! are tested without a window.

use sim_ipc::{DiagnosticsMsg, SafetyState, StateMsg};
use std::collections::VecDeque;

/// Real-time factor over a sliding window of (stamp, simulation time): simulated seconds per
/// wall-clock second of the solver's own stamps, so the viewer's frame rate does not enter.
#[derive(Debug, Default, Clone)]
pub struct RealTimeFactor {
    window: VecDeque<(u64, f64)>,
}

/// Width of the window, ns.
const RTF_WINDOW_NS: u64 = 2_000_000_000;

impl RealTimeFactor {
    /// Adds a state; returns the factor once the window spans 100 ms.
    pub fn push(&mut self, stamp_ns: u64, sim_time: f64) -> Option<f64> {
        if let Some(&(s, t)) = self.window.back()
            && (stamp_ns < s || sim_time < t)
        {
            // A new solver or a reload: start over.
            self.window.clear();
        }
        self.window.push_back((stamp_ns, sim_time));
        while self
            .window
            .front()
            .is_some_and(|(s, _)| stamp_ns - s > RTF_WINDOW_NS)
        {
            self.window.pop_front();
        }
        self.value()
    }

    /// The factor over the window, if it spans 100 ms.
    pub fn value(&self) -> Option<f64> {
        let (s0, t0) = *self.window.front()?;
        let (s1, t1) = *self.window.back()?;
        (s1 > s0 + 100_000_000).then(|| (t1 - t0) / ((s1 - s0) as f64 * 1e-9))
    }
}

/// Digging cycle time: the simulated time between the starts of two dumps, a dump being
/// `delivered_mass` rising after it stood still for `QUIET_S`.
#[derive(Debug, Default, Clone)]
pub struct CycleTimer {
    last_delivered: f64,
    last_rise_t: Option<f64>,
    dump_start: Option<f64>,
    /// The last complete cycle, s.
    pub last_cycle_s: Option<f64>,
    /// Dumps seen.
    pub dumps: u32,
}

const QUIET_S: f64 = 1.0;

impl CycleTimer {
    pub fn push(&mut self, sim_time: f64, delivered_mass: f64) {
        if delivered_mass < self.last_delivered || sim_time < self.last_rise_t.unwrap_or(0.0) {
            *self = CycleTimer::default();
        }
        if delivered_mass > self.last_delivered + 1e-6 {
            let new_dump = self.last_rise_t.is_none_or(|t| sim_time - t > QUIET_S);
            if new_dump {
                if let Some(s) = self.dump_start {
                    self.last_cycle_s = Some(sim_time - s);
                }
                self.dump_start = Some(sim_time);
                self.dumps += 1;
            }
            self.last_rise_t = Some(sim_time);
        }
        self.last_delivered = delivered_mass;
    }
}

/// The safety state as a word.
pub fn safety_word(s: u32) -> &'static str {
    match SafetyState::from_u32(s) {
        Some(SafetyState::Ok) => "ok",
        Some(SafetyState::WatchdogNeutral) => "WATCHDOG NEUTRAL",
        Some(SafetyState::Faulted) => "FAULTED",
        Some(SafetyState::Paused) => "paused",
        None => "unknown",
    }
}

/// A HUD line: label, value, and whether it needs attention (drawn in red).
#[derive(Debug, Clone, PartialEq)]
pub struct Line {
    pub label: &'static str,
    pub value: String,
    pub alarm: bool,
}

fn line(label: &'static str, value: String) -> Line {
    Line {
        label,
        value,
        alarm: false,
    }
}

/// The HUD for a state, the newest diagnostics (if any), the real-time factor and the
/// cycle time; `pair_names` names the counted contact pairs where the model does.
pub fn hud_lines(
    st: &StateMsg,
    diag: Option<&DiagnosticsMsg>,
    rtf: Option<f64>,
    cycle_s: Option<f64>,
    pair_names: &[String],
) -> Vec<Line> {
    let mut v = vec![
        line("sim time", format!("{:.2} s", st.sim_time)),
        line(
            "real-time factor",
            rtf.map_or_else(|| "--".to_owned(), |r| format!("{r:.2}")),
        ),
        line(
            "cycle time",
            cycle_s.map_or_else(|| "--".to_owned(), |c| format!("{c:.1} s")),
        ),
        line("payload", format!("{:.0} kg", st.payload_mass)),
        line("delivered", format!("{:.0} kg", st.delivered_mass)),
        line("fuel rate", format!("{:.2} g/s", st.fuel_rate * 1e3)),
        line("fuel total", format!("{:.3} kg", st.fuel_total)),
        line(
            "engine",
            format!("{:.0} rpm", st.engine_speed * 60.0 / std::f64::consts::TAU),
        ),
    ];
    let pairs = (st.pair_count as usize).min(st.pair_collisions.len());
    if pairs == 0 {
        v.push(line("collisions", "no counted pairs".to_owned()));
    }
    let counts = st.pair_collisions.iter().zip(&st.pair_in_contact);
    for (i, (count, in_contact)) in counts.take(pairs).enumerate() {
        let name = pair_names
            .get(i)
            .cloned()
            .unwrap_or_else(|| format!("pair {i}"));
        let touching = *in_contact != 0;
        v.push(Line {
            label: "collisions",
            value: format!(
                "{name}: {count}{}",
                if touching { " IN CONTACT" } else { "" }
            ),
            alarm: touching,
        });
    }
    v.push(Line {
        label: "safety",
        value: safety_word(st.safety_state).to_owned(),
        alarm: st.safety_state != SafetyState::Ok as u32,
    });
    match diag {
        Some(d) => {
            let s = d.step_time.summary();
            v.push(line(
                "step time",
                format!(
                    "p50 {:.1} us, p99 {:.1} us",
                    s.p50 as f64 / 1e3,
                    s.p99 as f64 / 1e3
                ),
            ));
            v.push(Line {
                label: "overruns",
                value: format!("{} (missed deadlines {})", d.overruns, d.missed_deadlines),
                alarm: false,
            });
        }
        None => v.push(line("step time", "no diagnostics yet".to_owned())),
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;
    use sim_ipc::Message;

    #[test]
    fn real_time_factor_follows_the_solver_stamps_and_restarts() {
        let mut r = RealTimeFactor::default();
        assert_eq!(r.push(1_000_000_000, 0.0), None);
        let f = r.push(1_500_000_000, 0.25).unwrap();
        assert!((f - 0.5).abs() < 1e-12, "{f}");
        // A new solver: time goes back, the window starts over.
        assert_eq!(r.push(2_000_000_000, 0.0), None);
    }

    #[test]
    fn cycle_time_is_the_time_between_dump_starts() {
        let mut c = CycleTimer::default();
        let mut mass = 0.0;
        for i in 0..3000 {
            let t = i as f64 * 0.01;
            // Dumps of 0.5 s starting at 5, 15.5 and 26 s.
            if [5.0, 15.5, 26.0].iter().any(|s| t >= *s && t < s + 0.5) {
                mass += 10.0;
            }
            c.push(t, mass);
        }
        assert_eq!(c.dumps, 3);
        let cycle = c.last_cycle_s.unwrap();
        assert!((cycle - 10.5).abs() < 0.02, "{cycle}");
    }

    #[test]
    fn hud_names_every_number_and_flags_alarms() {
        let mut st = StateMsg::new();
        st.sim_time = 12.345;
        st.payload_mass = 812.0;
        st.fuel_rate = 0.0042;
        st.engine_speed = 1800.0 * std::f64::consts::TAU / 60.0;
        st.pair_count = 2;
        st.pair_collisions[1] = 3;
        st.pair_in_contact[1] = 1;
        st.safety_state = SafetyState::WatchdogNeutral as u32;
        let lines = hud_lines(&st, None, Some(0.998), None, &["bucket-hopper".to_owned()]);
        let find = |l: &str| lines.iter().filter(|x| x.label == l).collect::<Vec<_>>();
        assert_eq!(find("sim time")[0].value, "12.35 s");
        assert_eq!(find("real-time factor")[0].value, "1.00");
        assert_eq!(find("cycle time")[0].value, "--");
        assert_eq!(find("payload")[0].value, "812 kg");
        assert_eq!(find("fuel rate")[0].value, "4.20 g/s");
        assert_eq!(find("engine")[0].value, "1800 rpm");
        let pairs = find("collisions");
        assert_eq!(pairs[0].value, "bucket-hopper: 0");
        assert_eq!(pairs[1].value, "pair 1: 3 IN CONTACT");
        assert!(pairs[1].alarm && !pairs[0].alarm);
        assert!(find("safety")[0].alarm);
        let mut d = DiagnosticsMsg::new();
        d.overruns = 4;
        d.step_time.record(5_000);
        let lines = hud_lines(&st, Some(&d), None, Some(10.5), &[]);
        assert!(
            lines
                .iter()
                .any(|l| l.label == "overruns" && l.value.starts_with("4 "))
        );
        assert!(
            lines
                .iter()
                .any(|l| l.label == "cycle time" && l.value == "10.5 s")
        );
    }
}
