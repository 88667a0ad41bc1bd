//! `sim offline`: the model stepped in this process, as fast as possible, with the scripted
//! operator's cycle of the model (trenching for the excavator, the crane cycle for the
//! harvester; the lever timeline for a model without the cycle's joints), and a summary
//! (bodies, degrees of freedom, steps per second, energy, loop closure, warnings). No
//! iceoryx2, no real-time requests: the quick look at a model.

use super::solver::model_label;
use sim_physics::load::{LoadError, Loader, VariantArgError};
use sim_physics::mbs::constraints::mobility;
use sim_physics::model::Model;
use sim_physics::step::{Command, Data, step};
use sim_session::operator::Operator;
use sim_session::timeline::{Column, Timeline, TimelineError};
use sim_session::trench::trench_command;
use std::fmt;
use std::path::PathBuf;
use std::time::Instant;

/// Why `sim offline` failed.
#[derive(Debug)]
pub enum OfflineError {
    Variant(VariantArgError),
    /// The model: file, line, column, element.
    Model(LoadError),
    /// The simulation faulted (the sentence naming the joint).
    Faulted(String),
    /// `--write-cycle` could not write the operator's cycle.
    WriteCycle(WriteCycleError),
}

impl fmt::Display for OfflineError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            OfflineError::Variant(e) => write!(f, "{e}"),
            OfflineError::Model(e) => write!(f, "{e}"),
            OfflineError::Faulted(msg) => write!(f, "the simulation faulted: {msg}"),
            OfflineError::WriteCycle(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for OfflineError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            OfflineError::Variant(e) => Some(e),
            OfflineError::Model(e) => Some(e),
            OfflineError::Faulted(_) => None,
            OfflineError::WriteCycle(e) => Some(e),
        }
    }
}

impl From<VariantArgError> for OfflineError {
    fn from(e: VariantArgError) -> Self {
        OfflineError::Variant(e)
    }
}

impl From<LoadError> for OfflineError {
    fn from(e: LoadError) -> Self {
        OfflineError::Model(e)
    }
}

impl From<WriteCycleError> for OfflineError {
    fn from(e: WriteCycleError) -> Self {
        OfflineError::WriteCycle(e)
    }
}

/// Why `--write-cycle FILE` wrote nothing; `Display` starts with `--write-cycle`.
#[derive(Debug)]
pub enum WriteCycleError {
    /// The model has no scripted operator cycle (its label).
    NoOperator { model: String },
    /// The folder of the file does not exist.
    NoFolder { path: PathBuf, dir: PathBuf },
    /// The operator's first cycle did not complete in the simulated time.
    Incomplete { path: PathBuf, cycle: String },
    /// The commands cannot be fitted as a timeline.
    NoFit { path: PathBuf },
    /// The written text does not read back.
    ReadBack(TimelineError),
    /// The timeline read back is further than the tolerance from the commands.
    Off { path: PathBuf, worst: f64 },
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
}

impl fmt::Display for WriteCycleError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            WriteCycleError::NoOperator { model } => write!(
                f,
                "--write-cycle: {model} has no scripted operator cycle \
                 (sim-core/src/app/operator.rs)"
            ),
            WriteCycleError::NoFolder { path, dir } => write!(
                f,
                "--write-cycle {}: the folder {} does not exist",
                path.display(),
                dir.display()
            ),
            WriteCycleError::Incomplete { path, cycle } => write!(
                f,
                "--write-cycle {}: the {cycle} cycle did not complete in the simulated time \
                 (give more --seconds)",
                path.display()
            ),
            WriteCycleError::NoFit { path } => write!(
                f,
                "--write-cycle {}: the operator's commands do not fit",
                path.display()
            ),
            WriteCycleError::ReadBack(e) => write!(f, "--write-cycle: {e}"),
            WriteCycleError::Off { path, worst } => write!(
                f,
                "--write-cycle {}: the timeline is {worst:.2e} off the operator's commands",
                path.display()
            ),
            WriteCycleError::Io { path, error } => {
                write!(f, "--write-cycle {}: {error}", path.display())
            }
        }
    }
}

impl std::error::Error for WriteCycleError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            WriteCycleError::ReadBack(e) => Some(e),
            WriteCycleError::Io { error, .. } => Some(error),
            _ => None,
        }
    }
}

/// What `sim offline` runs.
#[derive(Debug, Clone)]
pub struct OfflineConfig {
    pub model: PathBuf,
    /// `slot=variant` arguments.
    pub variants: Vec<String>,
    /// Simulated time, s.
    pub seconds: f64,
    /// Write the operator's first complete cycle here as a command timeline
    /// (`docs/timeline.md`).
    pub write_cycle: Option<PathBuf>,
}

/// Largest difference between the operator's command and the written timeline, on every
/// channel and the throttle.
pub const CYCLE_FILE_TOLERANCE: f64 = 1e-4;

/// The command channels the model reads (its valves and servos) and the throttle.
pub fn model_columns(model: &Model) -> Vec<Column> {
    let mut ch: Vec<usize> = model
        .hydraulics
        .valves
        .iter()
        .map(|v| v.params.channel)
        .chain(model.servos.iter().map(|s| s.channel))
        .collect();
    ch.sort_unstable();
    ch.dedup();
    let mut cols: Vec<Column> = ch.into_iter().map(Column::Channel).collect();
    cols.push(Column::Throttle);
    cols
}

/// What drives each channel of `model`, for a timeline's header comment.
fn channel_names(model: &Model) -> String {
    let mut names: Vec<(usize, &str)> = model
        .hydraulics
        .valves
        .iter()
        .map(|v| (v.params.channel, v.name.as_str()))
        .chain(model.servos.iter().map(|s| (s.channel, s.name.as_str())))
        .collect();
    names.sort_unstable();
    names
        .iter()
        .map(|(c, n)| format!("c{c} {n}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Runs and prints the summary.
pub fn run(cfg: &OfflineConfig) -> Result<(), OfflineError> {
    let mut loader = Loader::new(&cfg.model);
    for v in &cfg.variants {
        loader = loader.variant_arg(v)?;
    }
    let model: Model = loader.load()?;
    let mut data = Data::new(&model);
    let dof = mobility(&model, &mut data);
    crate::outln!(
        "{}: {} bodies, {} joint coordinates, {} loop-closure equations, {} degrees of freedom",
        model_label(&model),
        model.body_count(),
        model.nv,
        model.loops.iter().map(|l| l.rows).sum::<usize>(),
        dof,
    );
    // The scripted operator where the model has its joints, else the lever timeline.
    let mut operator = Operator::for_model(&model).ok();
    if cfg.write_cycle.is_some() && operator.is_none() {
        return Err(WriteCycleError::NoOperator {
            model: model_label(&model),
        }
        .into());
    }
    if let Some(path) = &cfg.write_cycle {
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => std::path::Path::new("."),
        };
        if !dir.is_dir() {
            return Err(WriteCycleError::NoFolder {
                path: path.clone(),
                dir: dir.to_path_buf(),
            }
            .into());
        }
    }
    // The operator's commands until its first cycle is complete, for --write-cycle.
    let mut cycle: Vec<(f64, Command)> = Vec::new();
    let e0 = data.energy();
    let steps = (cfg.seconds / model.timestep).round() as u64;
    let start = Instant::now();
    let mut worst_loop: f64 = 0.0;
    for _ in 0..steps {
        let cmd = match &mut operator {
            Some(op) => {
                op.sense(&data);
                let cmd = op.command(data.q(), data.time);
                if cfg.write_cycle.is_some() && op.cycles == 0 {
                    cycle.push((data.time, cmd));
                }
                cmd
            }
            None => trench_command(data.time),
        };
        step(&model, &mut data, &cmd);
        worst_loop = worst_loop.max(data.loop_violation_length);
        if data.fault.is_some() {
            break;
        }
    }
    let wall = start.elapsed().as_secs_f64().max(1e-9);
    if let Some(msg) = data.fault_message(&model) {
        return Err(OfflineError::Faulted(msg));
    }
    crate::outln!(
        "ran {:.2} s simulated in {:.3} s wall: {:.0} steps/s, {:.2} us/step, {:.0}x real time",
        data.time,
        wall,
        steps as f64 / wall,
        1e6 * wall / steps.max(1) as f64,
        data.time / wall
    );
    crate::outln!(
        "energy: start {:.1} J, end {:.1} J (kinetic {:.1} J); loop closure worst {:.2e} m",
        e0,
        data.energy(),
        data.kinetic_energy,
        worst_loop
    );
    let work = data.work;
    crate::outln!(
        "work-energy: dE {:.1} J = applied {:.1} J + actuators {:.1} J + contact {:.1} J + numerical {:.1} J",
        data.energy() - work.energy_start,
        work.applied,
        work.actuators,
        work.contact,
        work.residual(data.energy())
    );
    let w = data.warnings;
    crate::outln!(
        "warnings: {} non-finite and {} clamped command values, {} projections not converged",
        w.command_nonfinite,
        w.command_clamped,
        w.projection_not_converged
    );
    if let Some(soil) = &data.contact.soil {
        crate::outln!(
            "soil: dug {:.0} kg, delivered {:.0} kg, spilled {:.0} kg, in the bucket {:.0} kg",
            soil.removed_mass,
            soil.delivered_mass,
            soil.spilled_mass,
            soil.payload_mass
        );
    }
    if !model.contact.counters.is_empty() {
        let counts: Vec<String> = model
            .contact
            .counters
            .iter()
            .zip(&data.contact.counts)
            .map(|(n, c)| format!("{n} {c}"))
            .collect();
        crate::outln!("collisions: {}", counts.join(", "));
    }
    if !model.hydraulics.is_empty() {
        let hw = data.hydraulics.warnings;
        crate::outln!(
            "hydraulics: {} cavitating steps, {} active sets not converged; fuel {:.3} kg ({:.3} L)",
            hw.cavitating_steps,
            hw.active_set_not_converged,
            data.hydraulics.engine.fuel_used_kg,
            data.hydraulics.engine.fuel_used_l
        );
    }
    if let Some(op) = &operator {
        crate::outln!(
            "operator: {} {} cycles, {} phases ended by their time limit",
            op.cycles,
            op.cycle().name,
            op.timeouts
        );
        if let Some(path) = &cfg.write_cycle {
            let mut command = format!("sim offline --model {}", cfg.model.display());
            for v in &cfg.variants {
                command += &format!(" --variant {v}");
            }
            command += &format!(
                " --seconds {} --write-cycle {}",
                cfg.seconds,
                path.display()
            );
            write_cycle(path, &model, op.cycle().name, op.cycles, &cycle, &command)?;
        }
    }
    Ok(())
}

fn write_cycle(
    path: &std::path::Path,
    model: &Model,
    name: &str,
    cycles: u32,
    samples: &[(f64, Command)],
    command: &str,
) -> Result<(), WriteCycleError> {
    let what = path.display();
    if cycles == 0 {
        return Err(WriteCycleError::Incomplete {
            path: path.to_path_buf(),
            cycle: name.to_owned(),
        });
    }
    let columns = model_columns(model);
    let t = Timeline::fit(&columns, samples, CYCLE_FILE_TOLERANCE).ok_or_else(|| {
        WriteCycleError::NoFit {
            path: path.to_path_buf(),
        }
    })?;
    let comment = format!(
        "The {name} cycle of {} by the scripted operator (sim-core/src/app/operator.rs),\n\
         its first cycle, {:.3} s, within {CYCLE_FILE_TOLERANCE} of the operator's commands.\n\
         Written by: {command}\n\
         Channels: {}",
        model_label(model),
        t.duration(),
        channel_names(model)
    );
    let text = t.to_csv(&comment);
    // What a reader gets back: every sample within the tolerance (and the 1e-6 of the
    // file's digits).
    let back = Timeline::parse(path, &text).map_err(WriteCycleError::ReadBack)?;
    let worst = samples.iter().fold(0.0f64, |w, (ts, c)| {
        let b = back.sample(*ts);
        columns.iter().fold(w, |w, col| {
            let (x, y) = match col {
                Column::Channel(i) => (b.channels[*i], c.channels[*i]),
                Column::Throttle => (b.throttle, c.throttle),
            };
            w.max((x - y).abs())
        })
    });
    if worst > CYCLE_FILE_TOLERANCE + 2e-6 {
        return Err(WriteCycleError::Off {
            path: path.to_path_buf(),
            worst,
        });
    }
    std::fs::write(path, text).map_err(|error| WriteCycleError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    crate::outln!(
        "wrote {what}: {} keyframes over {:.3} s",
        t.keyframes().len(),
        t.duration()
    );
    Ok(())
}
