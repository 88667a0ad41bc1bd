//! Work cycles a study runs every variant through: (cycle, step index, time) => Command.
//!
//! - `operator` (default): the scripted operator's trenching cycle ([`Operator`]), closed
//!   loop on the joint angles, so that every variant digs the same path at its own speed;
//!   one cycle is nominally [`OPERATOR_CYCLE_S`] long.
//! - `trench`: the open-loop lever timeline ([`trench_command`], 12.3 s).
//! - a timeline file (`.csv`): keyframes, linearly interpolated, one cycle ending at the
//!   last keyframe (format in docs/study.md);
//! - a recording (`.mcap`): the command each step of a live session used
//!   ([`crate::record::replay::command_timeline`]), so a variant runs exactly what the
//!   operator did.
//!
//! Scripted cycles repeat (`cycles`), a recording runs once.

use crate::app::operator::Operator;
use crate::app::script::{TRENCH_CYCLE_S, trench_command};
use crate::sim::{Command, MAX_CHANNELS};
use std::path::{Path, PathBuf};

/// Where the cycle comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum CycleSource {
    /// The scripted operator's trenching cycle, closed loop on the joint angles
    /// ([`crate::app::operator`]): every variant runs the same path at its own speed.
    Operator,
    Trench,
    Timeline(PathBuf),
    Recording(PathBuf),
}

impl CycleSource {
    /// `trench`, or a file by its extension.
    pub fn parse(arg: &str) -> Result<CycleSource, String> {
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
            _ => Err(format!(
                "--cycle '{arg}': 'operator', 'trench', a timeline FILE.csv or a recording FILE.mcap"
            )),
        }
    }
}

/// One keyframe of a timeline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Keyframe {
    pub t: f64,
    pub command: Command,
}

#[derive(Debug, Clone)]
enum Kind {
    Operator,
    Trench,
    Keyframes(Vec<Keyframe>),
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

/// Channel names a timeline header may use besides `c0`..`c15`.
const CHANNEL_NAMES: [&str; 4] = ["slew", "boom", "arm", "bucket"];

fn column(name: &str) -> Option<Option<usize>> {
    let n = name.trim();
    if n == "throttle" {
        return Some(None);
    }
    if let Some(i) = CHANNEL_NAMES.iter().position(|c| *c == n) {
        return Some(Some(i));
    }
    n.strip_prefix('c')
        .and_then(|d| d.parse::<usize>().ok())
        .filter(|&i| i < MAX_CHANNELS)
        .map(Some)
}

/// Parses a timeline: a header `t,<columns>` (`throttle`, `c0`..`c15` or `slew`, `boom`,
/// `arm`, `bucket`), then one keyframe a line with increasing `t`; `#` starts a comment.
/// Channels not in the header stay 0, a missing throttle is 0.8 (the script's).
pub fn parse_timeline(path: &Path, text: &str) -> Result<Vec<Keyframe>, String> {
    let at = |line: usize, what: String| format!("{} line {line}: {what}", path.display());
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.split('#').next().unwrap_or("").trim()))
        .filter(|(_, l)| !l.is_empty());
    let Some((hl, header)) = lines.next() else {
        return Err(format!(
            "{}: empty timeline (no header line)",
            path.display()
        ));
    };
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    if names.first() != Some(&"t") {
        return Err(at(
            hl,
            format!("the header must start with 't', not '{header}'"),
        ));
    }
    let mut cols = Vec::new();
    for n in &names[1..] {
        cols.push(column(n).ok_or_else(|| {
            at(
                hl,
                format!(
                    "unknown column '{n}' (throttle, c0..c{}, slew, boom, arm, bucket)",
                    MAX_CHANNELS - 1
                ),
            )
        })?);
    }
    let has_throttle = cols.contains(&None);
    let mut frames: Vec<Keyframe> = Vec::new();
    for (ln, line) in lines {
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        if cells.len() != names.len() {
            return Err(at(
                ln,
                format!(
                    "{} values, the header has {} columns",
                    cells.len(),
                    names.len()
                ),
            ));
        }
        let num = |i: usize| -> Result<f64, String> {
            cells[i]
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| {
                    at(
                        ln,
                        format!("'{}' in column '{}' is not a number", cells[i], names[i]),
                    )
                })
        };
        let t = num(0)?;
        if let Some(p) = frames.last()
            && t <= p.t
        {
            return Err(at(
                ln,
                format!("t = {t} does not increase (previous {})", p.t),
            ));
        }
        if frames.is_empty() && t < 0.0 {
            return Err(at(ln, format!("t = {t} is negative")));
        }
        let mut c = Command {
            throttle: if has_throttle { 0.0 } else { 0.8 },
            ..Command::default()
        };
        for (k, col) in cols.iter().enumerate() {
            let v = num(k + 1)?;
            match col {
                None => c.throttle = v,
                Some(ch) => c.channels[*ch] = v,
            }
        }
        frames.push(Keyframe { t, command: c });
    }
    if frames.len() < 2 {
        return Err(format!(
            "{}: a timeline needs at least two keyframes, it has {}",
            path.display(),
            frames.len()
        ));
    }
    Ok(frames)
}

fn interpolate(frames: &[Keyframe], t: f64) -> Command {
    let i = frames.partition_point(|k| k.t <= t);
    if i == 0 {
        return frames[0].command;
    }
    if i >= frames.len() {
        return frames[frames.len() - 1].command;
    }
    let (a, b) = (&frames[i - 1], &frames[i]);
    let s = (t - a.t) / (b.t - a.t);
    let mut c = a.command;
    for (x, y) in c.channels.iter_mut().zip(&b.command.channels) {
        *x += s * (y - *x);
    }
    c.throttle += s * (b.command.throttle - c.throttle);
    c
}

impl Cycle {
    /// Loads the cycle; `repeats` applies to scripted cycles.
    pub fn load(source: &CycleSource, repeats: u32) -> Result<Cycle, String> {
        if repeats == 0 {
            return Err("--cycles 0: nothing to run".to_owned());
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
                let text = std::fs::read_to_string(p)
                    .map_err(|e| format!("cycle {}: {e}", p.display()))?;
                let frames = parse_timeline(p, &text)?;
                Ok(Cycle {
                    name: file_name(p),
                    length_s: frames[frames.len() - 1].t,
                    repeats,
                    duration_s: None,
                    kind: Kind::Keyframes(frames),
                })
            }
            CycleSource::Recording(p) => {
                let rec = crate::record::read(p).map_err(|e| format!("cycle {e}"))?;
                if let Some(t) = &rec.truncated {
                    eprintln!("sim study: cycle {}: truncated recording: {t}", p.display());
                }
                let steps = crate::record::replay::command_timeline(&rec)
                    .map_err(|e| format!("cycle {e}"))?;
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
    pub fn set_duration(&mut self, seconds: f64) -> Result<(), String> {
        if !(seconds.is_finite() && seconds > 0.0) {
            return Err(format!("--seconds {seconds}: must be > 0"));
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
    pub fn driver(&self, model: &crate::model::Model) -> Result<Driver<'_>, String> {
        Ok(match self.kind {
            Kind::Operator => Driver::Operator(Box::new(Operator::for_model(model)?)),
            _ => Driver::Cycle(self),
        })
    }

    /// The command of step `index` (0-based), which starts at time `t` (an operator cycle
    /// needs the state: [`Cycle::driver`]).
    pub fn command(&self, index: u64, t: f64) -> Command {
        match &self.kind {
            Kind::Operator => Command::default(),
            Kind::Trench => trench_command(t),
            Kind::Keyframes(f) => interpolate(f, t.rem_euclid(self.length_s)),
            Kind::Steps(s) => s.get(index as usize).copied().unwrap_or_default(),
        }
    }
}

/// Nominal length of one operator cycle, s (about what the default excavator takes).
pub const OPERATOR_CYCLE_S: f64 = 20.0;

/// Commands for one run: from the cycle, or from the operator watching the state.
#[derive(Debug)]
pub enum Driver<'a> {
    Cycle(&'a Cycle),
    Operator(Box<Operator>),
}

impl Driver<'_> {
    /// The command of step `index`, at the state `data`.
    pub fn command(&mut self, index: u64, data: &crate::sim::Data) -> Command {
        match self {
            Driver::Cycle(c) => c.command(index, data.time),
            Driver::Operator(op) => op.command(data.q(), data.time),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timelines_interpolate_and_bad_lines_are_named() {
        let p = Path::new("c.csv");
        let f = parse_timeline(
            p,
            "# a cycle\nt, arm, throttle\n0, 0, 0.5\n2, 1, 0.5 # in\n",
        )
        .unwrap();
        assert_eq!(f.len(), 2);
        let c = interpolate(&f, 1.0);
        assert_eq!((c.channels[2], c.throttle), (0.5, 0.5));
        let e = parse_timeline(p, "t,arm\n0,0\n1,x\n").unwrap_err();
        assert!(e.contains("line 3") && e.contains("'x'"), "{e}");
        let e = parse_timeline(p, "t,elbow\n0,0\n1,1\n").unwrap_err();
        assert!(e.contains("unknown column 'elbow'"), "{e}");
        let e = parse_timeline(p, "t,arm\n0,0\n0,1\n").unwrap_err();
        assert!(e.contains("does not increase"), "{e}");
        assert!(parse_timeline(p, "").unwrap_err().contains("empty"));
        assert!(
            parse_timeline(p, "t,arm\n0,1\n")
                .unwrap_err()
                .contains("two keyframes")
        );
    }
}
