//! `sim study` and `sim study refine`: arguments into [`StudyConfig`] / [`RefineConfig`].

use super::StudyConfig;
use super::cycle::{CycleSource, CycleSourceError};
use super::refine::{AttrRefError, RefineConfig, ValuesError};
use super::sweep::SweepArgError;
use sim_ipc::cli::{ArgError, Args};
use std::fmt;
use std::path::PathBuf;

/// An argument of `sim study` or `sim study refine` that was refused.
#[derive(Debug, Clone, PartialEq)]
pub enum StudyArgError {
    Arg(ArgError),
    Sweep(SweepArgError),
    /// `--variant` that is not `SLOT=NAME`.
    Variant {
        value: String,
    },
    Cycle(CycleSourceError),
    /// `--favour` that is not `max` or `min`.
    Favour {
        value: String,
    },
    Values(ValuesError),
    Attr(AttrRefError),
    /// `command`: `sim study` or `sim study refine`.
    Unknown {
        arg: String,
        command: &'static str,
    },
}

impl fmt::Display for StudyArgError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StudyArgError::Arg(e) => write!(f, "{e}"),
            StudyArgError::Sweep(e) => write!(f, "{e}"),
            StudyArgError::Variant { value } => write!(f, "--variant: '{value}' is not SLOT=NAME"),
            StudyArgError::Cycle(e) => write!(f, "{e}"),
            StudyArgError::Favour { value } => write!(f, "--favour '{value}': max or min"),
            StudyArgError::Values(e) => write!(f, "{e}"),
            StudyArgError::Attr(e) => write!(f, "{e}"),
            StudyArgError::Unknown { arg, command } => {
                write!(f, "unknown argument '{arg}' (see {command} --help)")
            }
        }
    }
}

impl std::error::Error for StudyArgError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            StudyArgError::Arg(e) => Some(e),
            StudyArgError::Sweep(e) => Some(e),
            StudyArgError::Cycle(e) => Some(e),
            StudyArgError::Values(e) => Some(e),
            StudyArgError::Attr(e) => Some(e),
            StudyArgError::Variant { .. }
            | StudyArgError::Favour { .. }
            | StudyArgError::Unknown { .. } => None,
        }
    }
}

impl From<ArgError> for StudyArgError {
    fn from(e: ArgError) -> Self {
        StudyArgError::Arg(e)
    }
}

impl From<SweepArgError> for StudyArgError {
    fn from(e: SweepArgError) -> Self {
        StudyArgError::Sweep(e)
    }
}

impl From<CycleSourceError> for StudyArgError {
    fn from(e: CycleSourceError) -> Self {
        StudyArgError::Cycle(e)
    }
}

impl From<ValuesError> for StudyArgError {
    fn from(e: ValuesError) -> Self {
        StudyArgError::Values(e)
    }
}

impl From<AttrRefError> for StudyArgError {
    fn from(e: AttrRefError) -> Self {
        StudyArgError::Attr(e)
    }
}

pub const HELP: &str = "\
sim study - run every combination of component variants through a work cycle offline, in
parallel, and report: metrics.csv, summary.md, plots (PNG+SVG), series/*.csv

USAGE:
    sim study [OPTIONS]
    sim study refine [OPTIONS]    propose the next three values of a parameter (--help)

OPTIONS:
    --model PATH          machine folder (default: models/excavator)
    --sweep SLOT[=A,B]    sweep this slot (all its variants, or those listed), repeatable;
                          default: every slot the model declares, all combinations
    --variant SLOT=NAME   hold a slot at one variant, repeatable
    --cycle C             operator (default: the scripted operator's trenching, closed
                          loop on the joint angles), trench (the lever timeline), a
                          command timeline FILE.csv (docs/timeline.md), or
                          a recorded session FILE.mcap (docs/study.md)
    --cycles N            repeats of a scripted cycle (default: 1)
    --seconds S           run S simulated seconds instead (scripted cycles repeat)
    --out DIR             output folder (default: study)
    --threads N           worker threads (default: the cores available)
    --arm-cylinder NAME   the cylinder whose force is the pick force (default: arm_cyl)
    --series-hz F         time-series rate (default: 100)
    --no-plots            no plots
    --quiet               no progress bar and no summary line
    --seeds N             run every variant N times with a seeded operator variability
                          (reaction delay, target scatter, lever rate; seeds 1..N; the
                          scripted operator only): collisions and clearances get a
                          distribution; the same seed gives bit-identical results
";

pub const REFINE_HELP: &str = "\
sim study refine - the paper's next design iteration for one parameter: from the metric of
the three variants that span it (min, mid, max), propose the next three values and, with
--write, generate their variant folders and add them to the machine's slot

OPTIONS:
    --metrics FILE        metrics.csv of the study that ran the three variants
    --metric COLUMN       the metric to favour (e.g. productivity_kg_per_h, fuel_l)
    --favour max|min      maximize or minimize it (default: max)
    --slot SLOT           the slot whose variants carry the parameter
    --values A=X,B=Y,C=Z  the parameter's value in each of the three variants
    --model PATH          machine folder (with --write)
    --template VARIANT    the variant folder to copy (default: the middle one)
    --set TAG.ATTR[I]     the number to set to the new value: the I-th number of
                          attribute ATTR of every <TAG> in the template's component.xml,
                          repeatable (e.g. --set visual.size[1] --set collision.size[1])
    --scale TAG.ATTR      scale every number of that attribute by value/template value,
                          repeatable (e.g. --scale inertial.mass)
    --min V / --max V     bounds the proposal stays within
    --write               write the variant folders and the machine.xml entries
";

/// `Ok(None)`: help was asked for.
pub fn parse(args: Vec<String>) -> Result<Option<StudyConfig>, StudyArgError> {
    let mut c = StudyConfig::default();
    let mut a = Args::new(args);
    while let Some(f) = a.next_flag() {
        match f.as_str() {
            "-h" | "--help" => return Ok(None),
            "--model" => c.model = PathBuf::from(a.value(&f)?),
            "--sweep" => c.sweep.push(super::sweep::parse_sweep_arg(&a.value(&f)?)?),
            "--variant" => {
                let v = a.value(&f)?;
                match v.split_once('=') {
                    Some((s, n)) if !s.trim().is_empty() && !n.trim().is_empty() => {
                        c.fixed.push((s.trim().to_owned(), n.trim().to_owned()))
                    }
                    _ => return Err(StudyArgError::Variant { value: v }),
                }
            }
            "--cycle" => c.cycle = CycleSource::parse(&a.value(&f)?)?,
            "--cycles" => c.cycles = a.parse(&f)?,
            "--seconds" => c.seconds = Some(a.number(&f, 1e-3, 1e7)?),
            "--out" => c.out = PathBuf::from(a.value(&f)?),
            "--threads" => c.threads = Some(a.number(&f, 1.0, 1024.0)? as usize),
            "--arm-cylinder" => c.arm_cylinder = Some(a.value(&f)?),
            "--series-hz" => c.series_hz = a.number(&f, 1e-3, 1e6)?,
            "--no-plots" => c.plots = false,
            "--quiet" => c.quiet = true,
            "--seeds" => c.seeds = Some(a.number(&f, 1.0, 10000.0)? as u32),
            other => {
                return Err(StudyArgError::Unknown {
                    arg: other.to_owned(),
                    command: "sim study",
                });
            }
        }
    }
    Ok(Some(c))
}

/// `Ok(None)`: help was asked for.
pub fn parse_refine(args: Vec<String>) -> Result<Option<RefineConfig>, StudyArgError> {
    let mut c = RefineConfig::default();
    let mut a = Args::new(args);
    while let Some(f) = a.next_flag() {
        match f.as_str() {
            "-h" | "--help" => return Ok(None),
            "--metrics" => c.metrics = PathBuf::from(a.value(&f)?),
            "--metric" => c.metric = a.value(&f)?,
            "--favour" | "--favor" => {
                c.maximize = match a.value(&f)?.as_str() {
                    "max" => true,
                    "min" => false,
                    v => {
                        return Err(StudyArgError::Favour {
                            value: v.to_owned(),
                        });
                    }
                }
            }
            "--slot" => c.slot = a.value(&f)?,
            "--values" => c.values = super::refine::parse_values(&a.value(&f)?)?,
            "--model" => c.model = Some(PathBuf::from(a.value(&f)?)),
            "--template" => c.template = Some(a.value(&f)?),
            "--set" => c
                .set
                .push(super::refine::AttrRef::parse(&a.value(&f)?, true)?),
            "--scale" => c
                .scale
                .push(super::refine::AttrRef::parse(&a.value(&f)?, false)?),
            "--min" => c.lower = Some(a.number(&f, f64::MIN, f64::MAX)?),
            "--max" => c.upper = Some(a.number(&f, f64::MIN, f64::MAX)?),
            "--write" => c.write = true,
            other => {
                return Err(StudyArgError::Unknown {
                    arg: other.to_owned(),
                    command: "sim study refine",
                });
            }
        }
    }
    Ok(Some(c))
}
