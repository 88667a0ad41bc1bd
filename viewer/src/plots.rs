//! Histories for the scrolling plots: cylinder forces, chamber pressures, spool references
//! and engine speed over the last [`WINDOW_S`] seconds of simulated time, one point per frame
//! from the newest state (the plots scroll at the display's rate; a slow frame only thins
//! them). A solver restart or reload (time going back) starts them over.
//!
//! Every line is named by the model ([`PlotNames::from_model`]): the forces by actuator, the
//! pressures by the cylinder chamber (or motor port) whose net they are, the spool
//! references by the valve (or servo) on the channel. Without a model, by index.

use sim_ipc::{CommandMsg, MAX_VOLUMES, StateMsg};
use sim_physics::model::Model;
use std::collections::VecDeque;

/// Simulated seconds shown.
pub const WINDOW_S: f64 = 20.0;
/// Where a plot and its legend were drawn (points), for the screenshot's report.
#[derive(Debug, Clone, PartialEq)]
pub struct PlotLayout {
    pub title: &'static str,
    /// The plot's frame.
    pub plot: three_d::egui::Rect,
    /// The legend's, below the frame, never over it.
    pub legend: three_d::egui::Rect,
    pub names: Vec<String>,
}

/// At most this many pressure series.
pub const MAX_PRESSURES: usize = 8;

/// The model's names for the plotted signals.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PlotNames {
    /// Actuators in the state's order (cylinders, then motors).
    pub actuators: Vec<String>,
    /// (net index into `volume_pressure`, name): the chambers of the actuators.
    pub pressures: Vec<(usize, String)>,
    /// Command channels the model listens to, by channel index.
    pub channels: Vec<String>,
}

impl PlotNames {
    /// The names `model` gives: cylinders' and motors' names; their chambers' nets (`boom_cyl
    /// piston`, `boom_cyl rod`, `slew_motor A`), the first [`MAX_PRESSURES`]; each channel
    /// by the valve or servo on it (`valve_boom` as `boom`).
    pub fn from_model(model: &Model) -> PlotNames {
        let h = &model.hydraulics;
        let actuators = h
            .cylinders
            .iter()
            .map(|c| c.name.clone())
            .chain(h.motors.iter().map(|m| m.name.clone()))
            .collect();
        let mut pressures: Vec<(usize, String)> = Vec::new();
        let chambers = h
            .cylinders
            .iter()
            .flat_map(|c| {
                [
                    (c.a, format!("{} piston", c.name)),
                    (c.b, format!("{} rod", c.name)),
                ]
            })
            .chain(h.motors.iter().flat_map(|m| {
                [
                    (m.a, format!("{} A", m.name)),
                    (m.b, format!("{} B", m.name)),
                ]
            }));
        for (net, name) in chambers {
            if pressures.len() < MAX_PRESSURES
                && net < h.free.min(MAX_VOLUMES)
                && !pressures.iter().any(|(n, _)| *n == net)
            {
                pressures.push((net, name));
            }
        }
        let n = model
            .servos
            .iter()
            .map(|s| s.channel + 1)
            .chain(h.valves.iter().map(|v| v.params.channel + 1))
            .max()
            .unwrap_or(0);
        let channels = (0..n)
            .map(|ch| {
                let valves: Vec<&str> = h
                    .valves
                    .iter()
                    .filter(|v| v.params.channel == ch)
                    .map(|v| v.name.strip_prefix("valve_").unwrap_or(&v.name))
                    .chain(
                        model
                            .servos
                            .iter()
                            .filter(|s| s.channel == ch)
                            .map(|s| s.name.as_str()),
                    )
                    .collect();
                if valves.is_empty() {
                    format!("channel {ch}")
                } else {
                    valves.join("+")
                }
            })
            .collect();
        PlotNames {
            actuators,
            pressures,
            channels,
        }
    }
}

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
    /// The model's names (empty without a model: the lines are named by index).
    pub names: PlotNames,
    last_t: f64,
}

impl Plots {
    pub fn new(names: PlotNames) -> Plots {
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
            names,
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
        let names = &self.names;
        self.forces.ensure(nc, |i| {
            names
                .actuators
                .get(i)
                .cloned()
                .unwrap_or_else(|| format!("actuator {i}"))
        });
        for (i, s) in self.forces.series.iter_mut().enumerate() {
            s.push(t, st.cylinder_force[i] * 1e-3);
        }
        let nv = (st.volume_count as usize).min(st.volume_pressure.len());
        if names.pressures.is_empty() {
            self.pressures
                .ensure(nv.min(MAX_PRESSURES), |i| format!("net {i}"));
            for (i, s) in self.pressures.series.iter_mut().enumerate() {
                s.push(t, st.volume_pressure[i] * 1e-5);
            }
        } else {
            let shown: Vec<&(usize, String)> =
                names.pressures.iter().filter(|(n, _)| *n < nv).collect();
            self.pressures.ensure(shown.len(), |i| shown[i].1.clone());
            for (s, (net, _)) in self.pressures.series.iter_mut().zip(&shown) {
                s.push(t, st.volume_pressure[*net] * 1e-5);
            }
        }
        if let Some(c) = cmd {
            let n = names.channels.len().min(c.channels.len());
            self.spools.ensure(n, |i| names.channels[i].clone());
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
        let names = PlotNames {
            actuators: vec!["boom".to_owned()],
            pressures: Vec::new(),
            channels: (0..4).map(|i| format!("channel {i}")).collect(),
        };
        let mut p = Plots::new(names);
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
        assert_eq!(p.forces.series[1].name, "actuator 1");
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

#[cfg(test)]
mod named {
    use super::*;

    /// The excavator's lines carry its names: no "volume 0", no "channel 0".
    #[test]
    fn the_excavators_lines_are_named_by_the_model() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let model = Model::load(root.join("models/excavator")).expect("model");
        let n = PlotNames::from_model(&model);
        assert_eq!(n.channels.len(), 4, "{:?}", n.channels);
        assert_eq!(n.channels[1], "boom");
        assert_eq!(n.channels[3], "bucket");
        assert_eq!(n.pressures.len(), MAX_PRESSURES, "{:?}", n.pressures);
        assert!(
            n.pressures.iter().all(|(_, s)| s.ends_with(" piston")
                || s.ends_with(" rod")
                || s.ends_with(" A")
                || s.ends_with(" B")),
            "{:?}",
            n.pressures
        );
        // Each named net is the chamber's own: the boom cylinder's piston side.
        let boom = model
            .hydraulics
            .cylinders
            .iter()
            .find(|c| c.name.contains("boom"))
            .expect("a boom cylinder");
        assert!(
            n.pressures
                .contains(&(boom.a, format!("{} piston", boom.name)))
        );
        assert_eq!(n.actuators.len(), model.hydraulics.actuators());
    }
}
