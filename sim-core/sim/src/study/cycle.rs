//! Work cycles a study runs every variant through: (cycle, step index, time) => Command.
//!
//! - `operator` (default): the scripted operator's trenching cycle ([`Operator`]), closed
//!   loop on the joint angles, so that every variant digs the same path at its own speed;
//!   one cycle is nominally [`OPERATOR_CYCLE_S`] long.
//! - `trench`: the open-loop lever timeline ([`trench_command`], 12.3 s).
//! - a timeline file (`.csv`): keyframes, linearly interpolated, one cycle ending at the
//!   last keyframe ([`sim_session::timeline`], format in docs/timeline.md);
//! - a recording (`.mcap`): the command each step of a live session used
//!   ([`crate::record::replay::command_timeline`]), so a variant runs exactly what the
//!   operator did.
//!
//! Scripted cycles repeat (`cycles`), a recording runs once.

use crate::record::{self, RecordError, replay::ReplayError};
use sim_physics::step::Command;
use sim_session::operator::{Operator, OperatorError};
use sim_session::timeline::{Timeline, TimelineError};
use sim_session::trench::{TRENCH_CYCLE_S, trench_command};
use sim_session::variability::{Variability, VariedOperator};

use std::fmt;
use std::path::{Path, PathBuf};

/// A `--cycle` argument that names no cycle.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CycleSourceError {
    pub arg: String,
}

impl fmt::Display for CycleSourceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "--cycle '{}': 'operator', 'trench', a timeline FILE.csv or a recording FILE.mcap",
            self.arg
        )
    }
}

impl std::error::Error for CycleSourceError {}

/// Why a work cycle could not be loaded; `Display` names the file.
#[derive(Debug)]
pub enum CycleError {
    /// `--cycles 0`.
    NoRepeats,
    /// `--seconds` not a positive number.
    Duration(f64),
    /// The timeline file: file, line and what.
    Timeline(TimelineError),
    /// A timeline with fewer than two keyframes.
    TooFewKeyframes { file: PathBuf, keyframes: usize },
    /// The recording file.
    Recording(RecordError),
    /// The recording holds no command timeline.
    Replay(ReplayError),
}

impl fmt::Display for CycleError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CycleError::NoRepeats => write!(f, "--cycles 0: nothing to run"),
            CycleError::Duration(s) => write!(f, "--seconds {s}: must be > 0"),
            CycleError::Timeline(e) => write!(f, "cycle {e}"),
            CycleError::TooFewKeyframes { file, keyframes } => write!(
                f,
                "cycle {}: a cycle needs at least two keyframes (it ends at the last), it has \
                 {keyframes}",
                file.display()
            ),
            CycleError::Recording(e) => write!(f, "cycle {e}"),
            CycleError::Replay(e) => write!(f, "cycle {e}"),
        }
    }
}

impl std::error::Error for CycleError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            CycleError::Timeline(e) => Some(e),
            CycleError::Recording(e) => Some(e),
            CycleError::Replay(e) => Some(e),
            _ => None,
        }
    }
}

/// Where the cycle comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum CycleSource {
    /// The scripted operator's trenching cycle, closed loop on the joint angles
    /// ([`sim_session::operator`]): every variant runs the same path at its own speed.
    Operator,
    Trench,
    Timeline(PathBuf),
    Recording(PathBuf),
}

impl CycleSource {
    /// `trench`, or a file by its extension.
    pub fn parse(arg: &str) -> Result<CycleSource, CycleSourceError> {
        if arg == "trench" {
            return Ok(CycleSource::Trench);
        }
        if arg == "operator" {
            return Ok(CycleSource::Operator);
        }
        let p = PathBuf::from(arg);
        match p.extension().and_then(|e| e.to_str()) {
            Some("mcap") => Ok(CycleSource::Recording(p)),
            Some("csv") => Ok(CycleSource::Timeline(p)),
            _ => Err(CycleSourceError {
                arg: arg.to_owned(),
            }),
        }
    }
}

#[derive(Debug, Clone)]
enum Kind {
    Operator,
    Trench,
    Keyframes(Timeline),
    Steps(Vec<Command>),
}

/// A loaded work cycle.
#[derive(Debug, Clone)]
pub struct Cycle {
    /// For reports: `trench`, the file name.
    pub name: String,
    /// One cycle, s.
    pub length_s: f64,
    /// Times it runs.
    pub repeats: u32,
    /// Instead of `repeats`: run this long, s (a recording: at most this long).
    pub duration_s: Option<f64>,
    kind: Kind,
}

impl Cycle {
    /// Loads the cycle; `repeats` applies to scripted cycles.
    pub fn load(source: &CycleSource, repeats: u32) -> Result<Cycle, CycleError> {
        if repeats == 0 {
            return Err(CycleError::NoRepeats);
        }
        let file_name = |p: &Path| {
            p.file_name().map_or_else(
                || p.display().to_string(),
                |n| n.to_string_lossy().into_owned(),
            )
        };
        match source {
            CycleSource::Operator => Ok(Cycle {
                name: "operator".to_owned(),
                // Nominal: the operator's cycles take as long as the variant needs.
                length_s: OPERATOR_CYCLE_S,
                repeats,
                duration_s: None,
                kind: Kind::Operator,
            }),
            CycleSource::Trench => Ok(Cycle {
                name: "trench".to_owned(),
                length_s: TRENCH_CYCLE_S,
                repeats,
                duration_s: None,
                kind: Kind::Trench,
            }),
            CycleSource::Timeline(p) => {
                let timeline = Timeline::load(p).map_err(CycleError::Timeline)?;
                let n = timeline.keyframes().len();
                if n < 2 {
                    return Err(CycleError::TooFewKeyframes {
                        file: p.clone(),
                        keyframes: n,
                    });
                }
                Ok(Cycle {
                    name: file_name(p),
                    length_s: timeline.duration(),
                    repeats,
                    duration_s: None,
                    kind: Kind::Keyframes(timeline),
                })
            }
            CycleSource::Recording(p) => {
                let rec = record::read(p).map_err(CycleError::Recording)?;
                if let Some(t) = &rec.truncated {
                    tracing::warn!("sim study: cycle {}: truncated recording: {t}", p.display());
                }
                let steps = record::replay::command_timeline(&rec).map_err(CycleError::Replay)?;
                Ok(Cycle {
                    name: file_name(p),
                    // Converted with the model's step when run; a recording's is 1 ms.
                    length_s: f64::NAN,
                    repeats: 1,
                    duration_s: None,
                    kind: Kind::Steps(steps),
                })
            }
        }
    }

    /// Runs `seconds` instead of whole repeats (scripted cycles repeat as needed).
    pub fn set_duration(&mut self, seconds: f64) -> Result<(), CycleError> {
        if !(seconds.is_finite() && seconds > 0.0) {
            return Err(CycleError::Duration(seconds));
        }
        self.duration_s = Some(seconds);
        Ok(())
    }

    /// Steps the cycle takes at `timestep`.
    pub fn steps(&self, timestep: f64) -> u64 {
        let limit = self.duration_s.map(|d| (d / timestep).round() as u64);
        match &self.kind {
            Kind::Steps(s) => limit.map_or(s.len() as u64, |l| l.min(s.len() as u64)),
            _ => limit.unwrap_or_else(|| {
                (self.length_s * f64::from(self.repeats) / timestep).round() as u64
            }),
        }
    }

    /// Length of one cycle at `timestep`, s.
    pub fn cycle_length(&self, timestep: f64) -> f64 {
        match &self.kind {
            Kind::Steps(s) => s.len() as f64 * timestep,
            _ => self.length_s,
        }
    }

    /// What drives a run of this cycle on `model`: the cycle itself, or an operator that
    /// steers by the state.
    pub fn driver(&self, model: &sim_physics::model::Model) -> Result<Driver<'_>, OperatorError> {
        self.driver_seeded(model, None)
    }

    /// As [`Cycle::driver`], with a seeded operator's variability
    /// ([`sim_session::variability`]) when `seed` is given and the cycle is the operator's;
    /// timelines and recordings are replayed as they are.
    pub fn driver_seeded(
        &self,
        model: &sim_physics::model::Model,
        seed: Option<u64>,
    ) -> Result<Driver<'_>, OperatorError> {
        Ok(match (&self.kind, seed) {
            (Kind::Operator, None) => Driver::Operator(Box::new(Operator::for_model(model)?)),
            (Kind::Operator, Some(s)) => Driver::Varied(Box::new(VariedOperator::new(
                Operator::for_model(model)?,
                Variability::default(),
                s,
            ))),
            _ => Driver::Cycle(self),
        })
    }

    /// Whether the cycle is the scripted operator's (the one `--seeds` varies).
    pub fn is_operator(&self) -> bool {
        matches!(self.kind, Kind::Operator)
    }

    /// The command of step `index` (0-based), which starts at time `t` (an operator cycle
    /// needs the state: [`Cycle::driver`]).
    pub fn command(&self, index: u64, t: f64) -> Command {
        match &self.kind {
            Kind::Operator => Command::default(),
            Kind::Trench => trench_command(t),
            Kind::Keyframes(f) => f.sample(t.rem_euclid(self.length_s)),
            Kind::Steps(s) => s.get(index as usize).copied().unwrap_or_default(),
        }
    }
}

/// Nominal length of one operator cycle, s: a design value, the simulated time
/// `--cycles N` budgets per cycle (N × this) and the `cycle_time_s` reported when fewer than
/// two dumps were seen. Not a measurement: the operator's cycles take as long as the variant
/// needs (13.8-16.9 s measured on the nine `models/excavator` variants, BENCHMARKS.md).
pub const OPERATOR_CYCLE_S: f64 = 20.0;

/// Commands for one run: from the cycle, or from the operator watching the state.
#[derive(Debug)]
pub enum Driver<'a> {
    Cycle(&'a Cycle),
    Operator(Box<Operator>),
    Varied(Box<VariedOperator>),
}

impl Driver<'_> {
    /// The command of step `index`, at the state `data`.
    pub fn command(&mut self, index: u64, data: &sim_physics::step::Data) -> Command {
        match self {
            Driver::Cycle(c) => c.command(index, data.time),
            Driver::Operator(op) => {
                op.sense(data);
                op.command(data.q(), data.time)
            }
            Driver::Varied(op) => {
                op.sense(data);
                op.command(data.q(), data.time)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(name: &str, text: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("cycle_tests_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn a_timeline_cycle_repeats_its_keyframes() {
        let p = write(
            "c.csv",
            "# a cycle\nt, arm, throttle\n0, 0, 0.5\n2, 1, 0.5 # in\n",
        );
        let c = Cycle::load(&CycleSource::Timeline(p), 2).unwrap();
        assert_eq!((c.name.as_str(), c.length_s), ("c.csv", 2.0));
        assert_eq!(c.steps(0.001), 4000);
        let x = c.command(0, 1.0);
        assert_eq!((x.channels[2], x.throttle), (0.5, 0.5));
        // Second cycle: t wraps at the last keyframe.
        assert_eq!(c.command(0, 3.0).channels[2], 0.5);
    }

    #[test]
    fn bad_timeline_cycles_are_named_with_file_and_line() {
        let p = write("bad.csv", "t,arm\n0,0\n1,x\n");
        let e = Cycle::load(&CycleSource::Timeline(p), 1)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("bad.csv:3: column 2 'arm': 'x' is not a number"),
            "{e}"
        );
        let p = write("one.csv", "t,arm\n0,1\n");
        let e = Cycle::load(&CycleSource::Timeline(p), 1)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("one.csv: a cycle needs at least two keyframes"),
            "{e}"
        );
        let e = Cycle::load(&CycleSource::Timeline("/nonexistent/c.csv".into()), 1)
            .unwrap_err()
            .to_string();
        assert!(e.contains("/nonexistent/c.csv: cannot read"), "{e}");
    }
}
