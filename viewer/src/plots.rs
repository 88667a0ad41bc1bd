//! Histories for the scrolling plots: cylinder forces, chamber pressures, spool references
//! and engine speed over the last [`WINDOW_S`] seconds of simulated time, one point per frame
//! from the newest state (the plots scroll at the display's rate; a slow frame only thins
//! them). A solver restart or reload (time going back) starts them over.

use sim_ipc::{CommandMsg, StateMsg};
use std::collections::VecDeque;

/// Simulated seconds shown.
pub const WINDOW_S: f64 = 20.0;
/// At most this many pressure series (the first volumes).
pub const MAX_PRESSURES: usize = 8;

/// One line of a plot.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Series {
    pub name: String,
    pub points: VecDeque<[f64; 2]>,
}

impl Series {
    fn named(name: String) -> Series {
        Series {
            name,
            points: VecDeque::new(),
        }
    }

    fn push(&mut self, t: f64, y: f64) {
        if y.is_finite() {
            self.points.push_back([t, y]);
        }
        while self.points.front().is_some_and(|p| t - p[0] > WINDOW_S) {
            self.points.pop_front();
        }
    }
}

/// A plot: title, unit, lines.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Plot {
    pub title: &'static str,
    pub unit: &'static str,
    pub series: Vec<Series>,
}

impl Plot {
    fn ensure(&mut self, n: usize, name: impl Fn(usize) -> String) {
        if self.series.len() != n {
            self.series = (0..n).map(|i| Series::named(name(i))).collect();
        }
    }
}

/// All four plots.
#[derive(Debug, Clone, PartialEq)]
pub struct Plots {
    pub forces: Plot,
    pub pressures: Plot,
    pub spools: Plot,
    pub engine: Plot,
    /// Names of the cylinders (from the model), by state index.
    pub cylinder_names: Vec<String>,
    /// Command channels the model listens to.
    pub channels: usize,
    last_t: f64,
}

impl Plots {
    pub fn new(cylinder_names: Vec<String>, channels: usize) -> Plots {
        Plots {
            forces: Plot {
                title: "cylinder forces",
                unit: "kN",
                series: Vec::new(),
            },
            pressures: Plot {
                title: "chamber pressures",
                unit: "bar",
                series: Vec::new(),
            },
            spools: Plot {
                title: "spool references",
                unit: "-1..1",
                series: Vec::new(),
            },
            engine: Plot {
                title: "engine speed",
                unit: "rpm",
                series: vec![Series::named("engine".to_owned())],
            },
            cylinder_names,
            channels,
            last_t: f64::NEG_INFINITY,
        }
    }

    fn clear(&mut self) {
        for p in [
            &mut self.forces,
            &mut self.pressures,
            &mut self.spools,
            &mut self.engine,
        ] {
            for s in &mut p.series {
                s.points.clear();
            }
        }
    }

    /// Adds the newest state (and the newest command, for the spool references).
    pub fn push(&mut self, st: &StateMsg, cmd: Option<&CommandMsg>) {
        let t = st.sim_time;
        if t < self.last_t {
            self.clear();
        }
        if t == self.last_t {
            return;
        }
        self.last_t = t;
        let nc = (st.cylinder_count as usize).min(st.cylinder_force.len());
        let names = &self.cylinder_names;
        self.forces.ensure(nc, |i| {
            names
                .get(i)
                .cloned()
                .unwrap_or_else(|| format!("cylinder {i}"))
        });
        for (i, s) in self.forces.series.iter_mut().enumerate() {
            s.push(t, st.cylinder_force[i] * 1e-3);
        }
        let nv = (st.volume_count as usize).min(MAX_PRESSURES);
        self.pressures.ensure(nv, |i| format!("volume {i}"));
        for (i, s) in self.pressures.series.iter_mut().enumerate() {
            s.push(t, st.volume_pressure[i] * 1e-5);
        }
        if let Some(c) = cmd {
            let n = self.channels.min(c.channels.len());
            self.spools.ensure(n, |i| format!("channel {i}"));
            for (i, s) in self.spools.series.iter_mut().enumerate() {
                s.push(t, c.channels[i]);
            }
        }
        self.engine.series[0].push(t, st.engine_speed * 60.0 / std::f64::consts::TAU);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sim_ipc::Message;

    #[test]
    fn plots_scroll_over_the_window_and_restart_with_the_solver() {
        let mut p = Plots::new(vec!["boom".to_owned()], 4);
        let mut st = StateMsg::new();
        st.cylinder_count = 2;
        st.volume_count = 20;
        let mut cmd = CommandMsg::new();
        cmd.channels[2] = 0.5;
        for i in 0..300 {
            st.sim_time = i as f64 * 0.1;
            st.cylinder_force[0] = 1e4;
            p.push(&st, Some(&cmd));
        }
        assert_eq!(p.forces.series.len(), 2);
        assert_eq!(p.forces.series[0].name, "boom");
        assert_eq!(p.forces.series[1].name, "cylinder 1");
        assert_eq!(p.pressures.series.len(), MAX_PRESSURES);
        assert_eq!(p.spools.series.len(), 4);
        let f = &p.forces.series[0].points;
        assert!(f.back().unwrap()[0] - f.front().unwrap()[0] <= WINDOW_S + 1e-9);
        assert_eq!(f.back().unwrap()[1], 10.0);
        assert_eq!(p.spools.series[2].points.back().unwrap()[1], 0.5);
        // The same state again adds nothing; time going back starts over.
        let n = f.len();
        p.push(&st, None);
        assert_eq!(p.forces.series[0].points.len(), n);
        st.sim_time = 0.0;
        p.push(&st, None);
        assert_eq!(p.forces.series[0].points.len(), 1);
    }
}
