//! Design studies over component variants, the excavator paper's method automated: every
//! combination of the swept slots' variants runs the same work cycle offline, in parallel
//! across cores, and the figures the paper compares come out as a table, plots and time
//! series.
//!
//! What this module owns:
//! - [`sweep`]: the combinations, checked against the slots the machine declares;
//! - [`cycle`]: the work cycle (the scripted trenching, a keyframe timeline, a recorded
//!   session);
//! - [`metrics`]: one variant through the cycle and what it measures (pick force of the arm
//!   cylinder, fuel, cycle time, delivered mass, productivity, payload per cycle,
//!   collisions per pair, peak pressures, warnings);
//! - [`report`]: `metrics.csv`, `summary.md`, `series/*.csv`; [`plots`]: the paper's
//!   Figs. 9a (arm-cylinder force), 10 (fuel) and 7 (productivity against collisions) as
//!   PNG and SVG;
//! - [`refine`]: the next round's three values of a parameter, and their variant folders;
//! - [`cli`]: `sim study` and `sim study refine`.
//!
//! Reads `Model`/`Data` and the published state mapping (`app::state::fill_state`); writes
//! only files in the output folder (and, for `refine --write`, variant folders).
//! docs/study.md has the columns, the cycle format and an example.

pub mod cycle;
pub mod jobs;
pub mod measures;
pub mod metrics;
pub mod plan;
pub mod plots;
pub mod refine;
pub mod report;
pub mod sweep;

use cycle::{Cycle, CycleError, CycleSource};
use metrics::{ArmCylinderError, Metrics, SeriesRow};
use sim_physics::load::{LoadError, Loader};
use sim_physics::model::Model;
use std::fmt;
use std::path::PathBuf;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use sweep::SweepError;

/// A file or folder of a study that could not be read or written.
#[derive(Debug)]
pub struct FileError {
    pub path: PathBuf,
    pub error: std::io::Error,
}

impl fmt::Display for FileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.path.display(), self.error)
    }
}

impl std::error::Error for FileError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        Some(&self.error)
    }
}

/// Why a study did not run or wrote no results.
#[derive(Debug)]
pub enum StudyError {
    /// `--series-hz` not a positive number.
    SeriesRate(f64),
    /// The machine (default or `--variant` choices) does not load: file, line, column,
    /// element.
    Load(LoadError),
    /// One combination of variants does not load (`choices`: `slot=variant, ...`).
    Variant {
        choices: String,
        error: LoadError,
    },
    /// The `--sweep` and `--variant` slots against the ones the machine declares.
    Sweep(SweepError),
    Cycle(CycleError),
    ArmCylinder(ArmCylinderError),
    File(FileError),
    /// A worker thread panicked: its results are missing.
    WorkerPanicked,
    /// A plan's job could not be set up (its parameters could not be written).
    Job {
        id: String,
        error: String,
    },
    /// `--job ID` names no job of the plan.
    NoJob {
        id: String,
        count: u64,
    },
    /// The records of a gather are incomplete, of another plan, or disagree.
    Gather(String),
}

impl StudyError {
    /// An error of the model, the plan or the cycle: running the same job again, on any
    /// node, fails the same way (the Ray driver does not retry it: `sim` exits with
    /// [`EXIT_MODEL_ERROR`]).
    pub fn is_model_error(&self) -> bool {
        matches!(
            self,
            StudyError::Load(_)
                | StudyError::Variant { .. }
                | StudyError::Sweep(_)
                | StudyError::Cycle(_)
                | StudyError::ArmCylinder(_)
                | StudyError::Job { .. }
                | StudyError::NoJob { .. }
                | StudyError::SeriesRate(_)
        )
    }
}

/// `sim study --plan`'s exit status for a model, plan or cycle error (any other failure: 1).
pub const EXIT_MODEL_ERROR: u8 = 3;

impl fmt::Display for StudyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StudyError::SeriesRate(hz) => write!(f, "--series-hz {hz}: must be > 0"),
            StudyError::Load(e) => write!(f, "{e}"),
            StudyError::Variant { choices, error } => write!(f, "{choices}: {error}"),
            StudyError::Sweep(e) => write!(f, "{e}"),
            StudyError::Cycle(e) => write!(f, "{e}"),
            StudyError::ArmCylinder(e) => write!(f, "{e}"),
            StudyError::File(e) => write!(f, "{e}"),
            StudyError::WorkerPanicked => write!(f, "a study worker panicked"),
            StudyError::Job { id, error } => write!(f, "job {id}: {error}"),
            StudyError::NoJob { id, count } => write!(
                f,
                "--job {id}: the plan has no such job (its {count} jobs are j000000 to {})",
                plan::job_id(count.saturating_sub(1))
            ),
            StudyError::Gather(e) => write!(f, "gather: {e}"),
        }
    }
}

impl std::error::Error for StudyError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            StudyError::Load(e) | StudyError::Variant { error: e, .. } => Some(e),
            StudyError::Sweep(e) => Some(e),
            StudyError::Cycle(e) => Some(e),
            StudyError::ArmCylinder(e) => Some(e),
            StudyError::File(e) => Some(e),
            StudyError::SeriesRate(_)
            | StudyError::WorkerPanicked
            | StudyError::Job { .. }
            | StudyError::NoJob { .. }
            | StudyError::Gather(_) => None,
        }
    }
}

impl From<LoadError> for StudyError {
    fn from(e: LoadError) -> Self {
        StudyError::Load(e)
    }
}

impl From<SweepError> for StudyError {
    fn from(e: SweepError) -> Self {
        StudyError::Sweep(e)
    }
}

impl From<CycleError> for StudyError {
    fn from(e: CycleError) -> Self {
        StudyError::Cycle(e)
    }
}

impl From<ArmCylinderError> for StudyError {
    fn from(e: ArmCylinderError) -> Self {
        StudyError::ArmCylinder(e)
    }
}

impl From<FileError> for StudyError {
    fn from(e: FileError) -> Self {
        StudyError::File(e)
    }
}

/// What `sim study` is asked to do.
#[derive(Debug, Clone)]
pub struct StudyConfig {
    pub model: PathBuf,
    /// `--sweep SLOT[=A,B]`; empty: every slot the model declares.
    pub sweep: Vec<(String, Option<Vec<String>>)>,
    /// Slots held at one variant.
    pub fixed: Vec<(String, String)>,
    pub cycle: CycleSource,
    /// Repeats of a scripted cycle.
    pub cycles: u32,
    /// Instead of `cycles`: run this long (scripted cycles), s.
    pub seconds: Option<f64>,
    pub out: PathBuf,
    /// Worker threads (default: the cores available).
    pub threads: Option<usize>,
    /// The arm cylinder's name in the circuit (default: `arm_cyl`, else the first `arm*`).
    pub arm_cylinder: Option<String>,
    /// Time-series rate, Hz.
    pub series_hz: f64,
    pub plots: bool,
    pub quiet: bool,
    /// `--seeds N`: every variant runs N times with the operator's variability seeded
    /// 1..=N (scripted-operator cycles only); `None`: once, the scripted operator as it is.
    pub seeds: Option<u32>,
}

impl Default for StudyConfig {
    fn default() -> Self {
        StudyConfig {
            model: sim_physics::load::default_model(),
            sweep: Vec::new(),
            fixed: Vec::new(),
            cycle: CycleSource::Operator,
            cycles: 1,
            seconds: None,
            out: PathBuf::from("study"),
            threads: None,
            arm_cylinder: None,
            series_hz: 100.0,
            plots: true,
            quiet: false,
            seeds: None,
        }
    }
}

/// One finished variant.
#[derive(Debug, Clone)]
pub struct VariantRun {
    pub metrics: Metrics,
    pub series: Vec<SeriesRow>,
}

/// What a study produced.
#[derive(Debug, Clone)]
pub struct StudyResult {
    pub slots: Vec<String>,
    pub runs: Vec<VariantRun>,
    pub wall_s: f64,
    pub threads: usize,
    /// Files written, relative to the output folder.
    pub files: Vec<String>,
    pub notes: Vec<String>,
}

impl StudyResult {
    /// Simulated seconds of every run over the wall time of the study.
    pub fn aggregate_speedup(&self) -> f64 {
        let sim: f64 = self.runs.iter().map(|r| r.metrics.sim_time_s).sum();
        if self.wall_s > 0.0 {
            sim / self.wall_s
        } else {
            0.0
        }
    }
}

fn load(path: &std::path::Path, choices: &[(String, String)]) -> Result<Model, LoadError> {
    let mut l = Loader::new(path);
    for (s, v) in choices {
        l = l.variant(s, v);
    }
    l.load()
}

/// The cycle, cut to `seconds` if given.
fn the_cycle(cfg: &StudyConfig) -> Result<Cycle, CycleError> {
    let mut c = Cycle::load(&cfg.cycle, cfg.cycles)?;
    if let Some(s) = cfg.seconds {
        c.set_duration(s)?;
    }
    Ok(c)
}

/// Runs the study and writes its files.
pub fn run(cfg: &StudyConfig) -> Result<StudyResult, StudyError> {
    if !(cfg.series_hz.is_finite() && cfg.series_hz > 0.0) {
        return Err(StudyError::SeriesRate(cfg.series_hz));
    }
    // The slots checked on the defaults first, so that a bad name gets the sweep's message.
    let slots = sweep::resolve(&load(&cfg.model, &[])?, &cfg.sweep, &cfg.fixed)?;
    let base = load(&cfg.model, &cfg.fixed)?;
    let combos = sweep::combinations(&slots);
    let cycle = the_cycle(cfg)?;
    let arm = metrics::arm_cylinder(&base, cfg.arm_cylinder.as_deref())?;
    let series_every = ((1.0 / cfg.series_hz) / base.timestep).round().max(1.0) as u64;
    // Runs: every combination once per seed.
    let seeds: Vec<Option<u64>> = match cfg.seeds {
        Some(n) if cycle.is_operator() => (1..=u64::from(n.max(1))).map(Some).collect(),
        _ => vec![None],
    };
    let jobs: Vec<(usize, Option<u64>)> = (0..combos.len())
        .flat_map(|i| seeds.iter().map(move |&s| (i, s)))
        .collect();
    let threads = cfg
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .clamp(1, jobs.len());
    let total_steps = cycle.steps(base.timestep) * jobs.len() as u64;
    let slot_names: Vec<String> = slots.iter().map(|s| s.slot.clone()).collect();
    if !cfg.quiet {
        crate::outln!(
            "sim study: {} ({}): {} combinations of {} over {} ({:.1} s each), {} threads",
            base.name,
            cfg.model.display(),
            combos.len(),
            slots
                .iter()
                .map(|s| format!("{} ({})", s.slot, s.variants.join(", ")))
                .collect::<Vec<_>>()
                .join(" x "),
            cycle.name,
            cycle.steps(base.timestep) as f64 * base.timestep,
            threads
        );
    }
    // Every model loads before anything runs, so a bad variant stops the study at once.
    let mut models = Vec::with_capacity(combos.len());
    for c in &combos {
        let mut choices = cfg.fixed.clone();
        choices.extend(c.iter().cloned());
        models.push(
            load(&cfg.model, &choices).map_err(|error| StudyError::Variant {
                choices: crate::record::file::format_variants(c),
                error,
            })?,
        );
    }
    std::fs::create_dir_all(cfg.out.join("series")).map_err(|error| FileError {
        path: cfg.out.clone(),
        error,
    })?;

    let bar = if cfg.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        let b = indicatif::ProgressBar::new(total_steps);
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "{bar:40} {percent:>3}% {pos}/{len} steps, {elapsed} elapsed, eta {eta}",
        ) {
            b.set_style(style);
        }
        b
    };
    let t0 = std::time::Instant::now();
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<VariantRun>>> = Mutex::new(vec![None; jobs.len()]);
    std::thread::scope(|s| {
        for _ in 0..threads {
            s.spawn(|| {
                loop {
                    let j = next.fetch_add(1, Ordering::Relaxed);
                    if j >= jobs.len() {
                        break;
                    }
                    let (i, seed) = jobs[j];
                    let (mut m, series) = metrics::run_variant_seeded(
                        &models[i],
                        &cycle,
                        arm,
                        series_every,
                        seed,
                        |n| bar.inc(n),
                    );
                    m.choices = combos[i].clone();
                    if let Ok(mut r) = results.lock() {
                        r[j] = Some(VariantRun { metrics: m, series });
                    }
                }
            });
        }
    });
    bar.finish_and_clear();
    let wall_s = t0.elapsed().as_secs_f64();
    let runs: Vec<VariantRun> = results
        .into_inner()
        .map_err(|_| StudyError::WorkerPanicked)?
        .into_iter()
        .collect::<Option<Vec<_>>>()
        .ok_or(StudyError::WorkerPanicked)?;

    let mut res = StudyResult {
        slots: slot_names,
        runs,
        wall_s,
        threads,
        files: Vec::new(),
        notes: Vec::new(),
    };
    if cfg.seeds.is_some() && !cycle.is_operator() {
        res.notes.push(
            "--seeds varies the scripted operator only: this cycle is replayed as it is, once"
                .to_owned(),
        );
    }
    if arm.is_none() {
        res.notes.push(format!(
            "{} has no arm cylinder in its hydraulics: no pick force and no arm pressures",
            base.name
        ));
    }
    if res
        .runs
        .iter()
        .all(|r| r.metrics.delivered_kg == 0.0 && r.metrics.payload_per_cycle_kg == 0.0)
    {
        res.notes.push(
            "payload and delivered mass are 0 for every variant: the model publishes no soil \
             (no cycle time is measured)"
                .to_owned(),
        );
    }
    write_outputs(cfg, &base, &cycle, &mut res)?;
    if !cfg.quiet {
        crate::outln!(
            "sim study: {} variants in {:.2} s wall, {:.0}x real time in aggregate; wrote {} \
             ({})",
            res.runs.len(),
            res.wall_s,
            res.aggregate_speedup(),
            cfg.out.display(),
            res.files.join(", ")
        );
    }
    Ok(res)
}

fn write_outputs(
    cfg: &StudyConfig,
    base: &Model,
    cycle: &Cycle,
    res: &mut StudyResult,
) -> Result<(), FileError> {
    let write = |name: &str, text: &str| {
        let path = cfg.out.join(name);
        std::fs::write(&path, text).map_err(|error| FileError { path, error })
    };
    let rows: Vec<Metrics> = res.runs.iter().map(|r| r.metrics.clone()).collect();
    write("metrics.csv", &report::metrics_csv(&res.slots, &rows))?;
    res.files.push("metrics.csv".to_owned());
    for r in &res.runs {
        let name = format!("series/{}", report::series_file_name(&r.metrics));
        report::write_series(&cfg.out.join(&name), &r.series)?;
    }
    res.files.push("series/*.csv".to_owned());
    let mut plot_files = Vec::new();
    if cfg.plots {
        match plots::write_all(&cfg.out, &res.slots, &res.runs) {
            Ok(files) => plot_files = files,
            Err(e) => res.notes.push(format!("plots not written: {e}")),
        }
    }
    res.files.extend(plot_files.iter().cloned());
    let pngs: Vec<String> = plot_files
        .iter()
        .filter(|f| f.ends_with(".png"))
        .cloned()
        .collect();
    let facts = report::RunFacts {
        model: &format!("{} ({})", base.name, cfg.model.display()),
        cycle: &format!(
            "{} ({:.1} s simulated per variant)",
            cycle.name,
            cycle.steps(base.timestep) as f64 * base.timestep
        ),
        threads: res.threads,
        wall_s: res.wall_s,
        hosts: None,
        plots: &pngs,
        notes: &res.notes,
    };
    write("summary.md", &report::summary_md(&rows, &facts))?;
    res.files.push("summary.md".to_owned());
    Ok(())
}
