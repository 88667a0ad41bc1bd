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

use sim_physics::model::Model;
pub use sim_session::cycle_clock::CycleClock;

/// What the HUD shows besides the figures every machine has, chosen by the model: a
/// machine that digs (a soil model) shows its payload, delivered mass and cycle time; a
/// crane with a head (the harvester) its reach, slew and grip and the log's height.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Fields {
    pub soil: bool,
    /// (slewing body, head body): the horizontal distance between their origins.
    pub reach: Option<(usize, usize)>,
    /// `q` index of the slew joint.
    pub slew_q: Option<usize>,
    /// `q` index of a grip arm's joint.
    pub grip_q: Option<usize>,
    /// The log body.
    pub log: Option<usize>,
}

impl Fields {
    pub fn from_model(model: &Model) -> Fields {
        let q_of = |joint: &str| {
            model
                .joint_body(joint)
                .map(|b| &model.bodies[b].joint)
                .filter(|j| j.kind.nq() == 1)
                .map(|j| j.q_adr)
        };
        let head = model.body_index("head");
        let slewing = model.joint_body("slew");
        Fields {
            soil: model.contact.soil.is_some(),
            reach: slewing.zip(head),
            slew_q: head.and(q_of("slew")),
            grip_q: head.and(q_of("grip_left")),
            log: head.and(model.body_index("log")),
        }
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

/// The cycle time's words: the last complete cycle (dump to dump, the first from the
/// part's start), and the one under way.
pub fn cycle_words(c: &CycleClock) -> String {
    match (c.last_cycle_s, c.current_s()) {
        (Some(l), Some(n)) => format!("{l:.1} s (this one {n:.0} s)"),
        (Some(l), None) => format!("{l:.1} s"),
        (None, Some(n)) => format!("first under way, {n:.0} s"),
        (None, None) => "-- (from the next dump)".to_owned(),
    }
}

/// The HUD for a state, the newest diagnostics (if any), the real-time factor and the
/// cycle clock; `fields` says which machine figures mean something; `pair_names` names the
/// counted contact pairs where the model does.
pub fn hud_lines(
    st: &StateMsg,
    diag: Option<&DiagnosticsMsg>,
    rtf: Option<f64>,
    cycle: &CycleClock,
    fields: &Fields,
    pair_names: &[String],
) -> Vec<Line> {
    let mut v = vec![
        line("sim time", format!("{:.2} s", st.sim_time)),
        line(
            "real-time factor",
            rtf.map_or_else(|| "--".to_owned(), |r| format!("{r:.2}")),
        ),
    ];
    if fields.soil {
        v.push(line("cycle time", cycle_words(cycle)));
        v.push(line("payload", format!("{:.0} kg", st.payload_mass)));
        v.push(line(
            "delivered",
            format!("{:.0} kg in {} dumps", st.delivered_mass, cycle.dumps),
        ));
    }
    let nb = (st.body_count as usize).min(st.body_position.len());
    if let Some((a, b)) = fields.reach
        && a < nb
        && b < nb
    {
        let (p, q) = (st.body_position[a], st.body_position[b]);
        let r = ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)).sqrt();
        v.push(line("crane reach", format!("{r:.2} m")));
    }
    let nq = (st.nq as usize).min(st.q.len());
    if let Some(i) = fields.slew_q.filter(|&i| i < nq) {
        v.push(line("slew", format!("{:.0} deg", st.q[i].to_degrees())));
    }
    if let Some(i) = fields.grip_q.filter(|&i| i < nq) {
        v.push(line("grip arm", format!("{:.0} deg", st.q[i].to_degrees())));
    }
    if let Some(b) = fields.log.filter(|&b| b < nb) {
        v.push(line(
            "log height",
            format!("{:.2} m", st.body_position[b][2]),
        ));
    }
    v.extend([
        line("fuel rate", format!("{:.2} g/s", st.fuel_rate * 1e3)),
        line("fuel total", format!("{:.3} kg", st.fuel_total)),
        line(
            "engine",
            format!("{:.0} rpm", st.engine_speed * 60.0 / std::f64::consts::TAU),
        ),
    ]);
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
    fn cycle_words_say_what_is_measured() {
        let mut c = CycleClock::default();
        assert_eq!(cycle_words(&c), "-- (from the next dump)");
        c.push(0.0, 0, 0.0);
        c.push(3.0, 3000, 0.0);
        assert_eq!(cycle_words(&c), "first under way, 3 s");
        c.push(24.0, 24_000, 10.0);
        c.push(30.0, 30_000, 10.0);
        assert_eq!(cycle_words(&c), "24.0 s (this one 6 s)");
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
        let soil = Fields {
            soil: true,
            ..Fields::default()
        };
        let c = CycleClock::default();
        let lines = hud_lines(
            &st,
            None,
            Some(0.998),
            &c,
            &soil,
            &["bucket-hopper".to_owned()],
        );
        let find = |l: &str| lines.iter().filter(|x| x.label == l).collect::<Vec<_>>();
        assert_eq!(find("sim time")[0].value, "12.35 s");
        assert_eq!(find("real-time factor")[0].value, "1.00");
        assert_eq!(find("cycle time")[0].value, "-- (from the next dump)");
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
        let mut c = CycleClock::default();
        c.push(0.0, 0, 0.0);
        c.push(10.5, 10_500, 5.0);
        let lines = hud_lines(&st, Some(&d), None, &c, &soil, &[]);
        assert!(
            lines
                .iter()
                .any(|l| l.label == "overruns" && l.value.starts_with("4 "))
        );
        assert!(
            lines
                .iter()
                .any(|l| l.label == "cycle time" && l.value.starts_with("10.5 s"))
        );
        // A machine without soil has no payload, delivered mass or cycle time.
        let lines = hud_lines(&st, Some(&d), None, &c, &Fields::default(), &[]);
        for l in ["payload", "delivered", "cycle time"] {
            assert!(lines.iter().all(|x| x.label != l), "{l}");
        }
    }

    /// The harvester's HUD: reach, slew, grip and log, no soil figures.
    #[test]
    fn the_harvesters_hud_shows_its_crane_and_log() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let model = Model::load(root.join("models/harvester")).expect("model");
        let f = Fields::from_model(&model);
        assert!(!f.soil);
        let (col, head) = f.reach.expect("reach");
        assert_eq!(model.bodies[col].joint.name, "slew");
        assert_eq!(model.bodies[head].name, "head");
        let mut st = StateMsg::new();
        st.body_count = model.bodies.len() as u32;
        st.nq = model.nq as u32;
        st.body_position[head] = [3.0, 4.0, 2.0];
        st.body_position[f.log.expect("log")] = [0.0, 0.0, 1.25];
        let lines = hud_lines(&st, None, None, &CycleClock::default(), &f, &[]);
        let find = |l: &str| lines.iter().find(|x| x.label == l).map(|x| x.value.clone());
        assert_eq!(find("crane reach").as_deref(), Some("5.00 m"));
        assert_eq!(find("log height").as_deref(), Some("1.25 m"));
        assert!(find("slew").is_some() && find("grip arm").is_some());
        assert_eq!(find("payload"), None);
    }
}
