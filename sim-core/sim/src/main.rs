//! `sim`: the solver process and its companions (see [`sim::app`]).
//!
//! - `sim` (or `sim run`): the main job: the real-time solver and the scripted trenching
//!   input as child processes, a live status line, a summary at the end.
//! - `sim solver`: the real-time solver process with its iceoryx2 services.
//! - `sim script`: the scripted input client.
//! - `sim offline`: the model stepped in-process as fast as possible, with a summary.
//!
//! The global allocator is [`RtAllocator`]: the solver thread's small allocations (one per
//! published sample inside iceoryx2 0.10) come from a preallocated pool, and every call of
//! that thread into the system allocator is counted and published.

use sim::app::{launcher, offline, script, solver};
use sim::study::cli::StudyArgError;
use sim_ipc::cli::{ArgError, Args, ChannelValueError, channel_value};
use sim_ipc::rt::RtAllocator;
use std::fmt;
use std::path::PathBuf;
use std::process::ExitCode;

#[global_allocator]
static GLOBAL: RtAllocator = RtAllocator;

const HELP: &str = "\
sim - real-time machine simulator

USAGE:
    sim [run] [OPTIONS]      the main job: solver + scripted trenching + live status
    sim solver [OPTIONS]     the real-time solver process (iceoryx2 services)
    sim script [OPTIONS]     the scripted input client (publishes commands)
    sim offline [OPTIONS]    step a model in-process as fast as possible, print a summary
    sim record [OPTIONS]     record the command and state services to an MCAP file
    sim replay FILE          replay a recording's commands offline, compare every state
    sim study [OPTIONS]      sweep component variants over a work cycle, report and plot
    sim help | --help        this text; `sim SUBCOMMAND --help` for its options
";

const RUN_HELP: &str = "\
sim [run] - the default excavator in real time with the scripted trenching input

Starts `sim solver`, the viewer (when a display is available) and `sim script` as child
processes on one service prefix, shows a live status line (sim time, real-time factor, step
time p50/p99, overruns, warnings, safety state, payload, fuel) and prints a summary after the
cycle or on Ctrl-C. The viewer binary is taken from beside `sim` (built once on first use
under `cargo run`).

OPTIONS:
    --model PATH          machine folder or file (default: models/excavator)
    --variant SLOT=NAME   component variant, repeatable (e.g. --variant bucket=large)
    --prefix P            service prefix (default: sim)
    --core N              pin the solver thread to core N (default: the last core)
    --no-pin              do not pin
    --priority P          SCHED_FIFO priority of the solver thread (default: 80)
    --no-fifo             stay SCHED_OTHER
    --rate HZ             loop rate (default: 1000)
    --spin-us N           busy-wait the last N us before each deadline (default: 0)
    --watchdog-ms N       command watchdog timeout (default: 250)
    --cycles N            trenching cycles (default: 1)
    --forever             repeat the cycle until Ctrl-C
    --no-viewer           do not start the viewer
";

const SOLVER_HELP: &str = "\
sim solver - the real-time solver process

Serves {prefix}/command (in), {prefix}/state (every step), {prefix}/diagnostics (low rate)
and {prefix}/control (request-response) over iceoryx2; layouts in docs/ipc-layout.md.
Stops cleanly on SIGINT/SIGTERM; at start removes what crashed predecessors left behind.

OPTIONS:
    --model PATH          machine folder or file (default: models/excavator)
    --variant SLOT=NAME   component variant, repeatable
    --prefix P            service prefix (default: sim)
    --core N              pin the solver thread to core N (default: not pinned)
    --priority P          SCHED_FIFO priority (default: 80; refused -> one warning, SCHED_OTHER)
    --no-fifo             stay SCHED_OTHER
    --no-mlock            do not lock memory
    --rate HZ             loop rate, 1..10000 (default: 1000)
    --spin-us N           busy-wait the last N us before each deadline (default: 0)
    --offline             run the same loop as fast as possible (no real-time requests)
    --seconds S           stop after S s (simulated offline, wall-clock in real time)
    --watchdog-ms N       no command for N ms -> valves neutral, engine idle (default: 250)
    --diagnostics-hz F    diagnostics publish rate (default: 10)
    --terrain-hz F        soil-bed (terrain service) publish rate (default: 10)
    --quiet               no banner and no summary
";

const SCRIPT_HELP: &str = "\
sim script - the scripted input client

Publishes commands on {prefix}/command: the trenching cycle (reach, penetrate, drag, fill,
lift, swing to the hopper, dump; each pass at a fresh face) steered by the joint angles in
{prefix}/state, the open-loop lever timeline (12.3 s), or constant channel values; then a
neutral command.

OPTIONS:
    --prefix P            service prefix (default: sim)
    --model PATH          the solver's model, for the operator's joints (default:
                          models/excavator)
    --variant SLOT=NAME   its variants, repeatable
    --open-loop           the lever timeline instead of steering by the state
    --rate HZ             publish rate (default: 100)
    --cycles N            trenching cycles (default: until stopped)
    --forever             until stopped (the default)
    --seconds S           stop after S s
    --set CH=V            constant value V on channel CH instead of the cycle, repeatable
    --throttle T          throttle with --set (default: 0.8)
    --quiet               no banner
";

const OFFLINE_HELP: &str = "\
sim offline - step a model in this process as fast as possible and print a summary

OPTIONS:
    --model PATH          machine folder or file (default: models/excavator)
    --variant SLOT=NAME   component variant, repeatable
    --seconds S           simulated time (default: 5)
    --write-cycle FILE    write the operator's first complete cycle as a command timeline
                          (docs/timeline.md), e.g. models/excavator/cycles/trench.csv
";

const RECORD_HELP: &str = "\
sim record - record {prefix}/command and {prefix}/state to an MCAP file

One channel per service, each message its repr(C) bytes as CDR with a ROS 2 .msg schema
(docs/recording.md). SIGINT/SIGTERM finish the file with everything received; a killed
recorder leaves a file that reads back up to its last complete message. Start it before
the input so that `sim replay` can reproduce the session.

OPTIONS:
    --out FILE            the MCAP file (default: recording.mcap)
    --prefix P            service prefix (default: sim)
    --model PATH          the model the solver runs, written to the file (default:
                          models/excavator)
    --variant SLOT=NAME   its variant choices, repeatable
    --seconds S           stop after S s (default: until SIGINT/SIGTERM)
    --core N              pin the recorder to core N (the solver's core keeps it scheduled)
    --priority P          SCHED_FIFO priority (below the solver's; default: SCHED_OTHER)
    --poll-us N           poll period (default: 1000)
    --quiet               no banner and no summary
";

const REPLAY_HELP: &str = "\
sim replay FILE - the recorded commands through the solver's step offline, every recorded
state compared bit for bit (exit status 1 if one differs)

OPTIONS:
    --model PATH          instead of the recorded model
    --variant SLOT=NAME   instead of the recorded variants, repeatable
";

/// A command line that was refused (exit status 2).
#[derive(Debug)]
enum UsageError {
    Arg(ArgError),
    Channel(ChannelValueError),
    Study(StudyArgError),
    /// `--variant` that is not `SLOT=NAME`.
    Variant(String),
    /// `command`: `sim`, `sim solver`, ...
    Unknown {
        arg: String,
        command: &'static str,
    },
    ReplayExtraFile(String),
    ReplayNoFile,
    UnknownSubcommand(String),
}

impl fmt::Display for UsageError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            UsageError::Arg(e) => write!(f, "{e}"),
            UsageError::Channel(e) => write!(f, "{e}"),
            UsageError::Study(e) => write!(f, "{e}"),
            UsageError::Variant(arg) => write!(f, "--variant: '{arg}' is not SLOT=NAME"),
            UsageError::Unknown { arg, command } => {
                write!(f, "unknown argument '{arg}' (see {command} --help)")
            }
            UsageError::ReplayExtraFile(extra) => {
                write!(f, "sim replay takes one FILE, '{extra}' is a second")
            }
            UsageError::ReplayNoFile => {
                write!(
                    f,
                    "sim replay needs a recording FILE (see sim replay --help)"
                )
            }
            UsageError::UnknownSubcommand(sub) => {
                write!(f, "unknown subcommand '{sub}' (see sim --help)")
            }
        }
    }
}

impl From<ArgError> for UsageError {
    fn from(e: ArgError) -> Self {
        UsageError::Arg(e)
    }
}

impl From<ChannelValueError> for UsageError {
    fn from(e: ChannelValueError) -> Self {
        UsageError::Channel(e)
    }
}

impl From<StudyArgError> for UsageError {
    fn from(e: StudyArgError) -> Self {
        UsageError::Study(e)
    }
}

fn unknown(arg: &str, command: &'static str) -> UsageError {
    UsageError::Unknown {
        arg: arg.to_owned(),
        command,
    }
}

enum Job {
    Help(&'static str),
    Run(launcher::LaunchConfig),
    Solver(solver::SolverConfig),
    Script(script::ScriptConfig),
    Offline(offline::OfflineConfig),
    Record(sim::record::recorder::RecordConfig),
    Replay(sim::record::replay::ReplayConfig),
    Study(Box<sim::study::StudyConfig>),
    Refine(Box<sim::study::refine::RefineConfig>),
}

fn slot_variant(arg: &str) -> Result<(String, String), UsageError> {
    match arg.split_once('=') {
        Some((s, v)) if !s.trim().is_empty() && !v.trim().is_empty() => {
            Ok((s.trim().to_owned(), v.trim().to_owned()))
        }
        _ => Err(UsageError::Variant(arg.to_owned())),
    }
}

fn parse_run(mut a: Args) -> Result<Job, UsageError> {
    let mut c = launcher::LaunchConfig::default();
    while let Some(f) = a.next_flag() {
        match f.as_str() {
            "-h" | "--help" => return Ok(Job::Help(RUN_HELP)),
            "--model" => c.model = PathBuf::from(a.value(&f)?),
            "--variant" => {
                let v = a.value(&f)?;
                slot_variant(&v)?;
                c.variants.push(v);
            }
            "--prefix" => c.prefix = a.value(&f)?,
            "--core" => c.core = Some(a.parse(&f)?),
            "--no-pin" => c.core = None,
            "--priority" => c.priority = Some(a.parse(&f)?),
            "--no-fifo" => c.priority = None,
            "--rate" => c.rate_hz = a.number(&f, solver::RATE_RANGE.0, solver::RATE_RANGE.1)?,
            "--spin-us" => c.spin_us = a.parse(&f)?,
            "--watchdog-ms" => c.watchdog_ms = a.parse(&f)?,
            "--cycles" => c.cycles = Some(a.parse(&f)?),
            "--forever" => c.cycles = None,
            "--no-viewer" => c.viewer = false,
            other => return Err(unknown(other, "sim")),
        }
    }
    Ok(Job::Run(c))
}

fn parse_solver(mut a: Args) -> Result<Job, UsageError> {
    let mut c = solver::SolverConfig::default();
    while let Some(f) = a.next_flag() {
        match f.as_str() {
            "-h" | "--help" => return Ok(Job::Help(SOLVER_HELP)),
            "--model" => c.model = PathBuf::from(a.value(&f)?),
            "--variant" => c.variants.push(slot_variant(&a.value(&f)?)?),
            "--prefix" => c.prefix = a.value(&f)?,
            "--core" => c.core = Some(a.parse(&f)?),
            "--priority" => c.priority = Some(a.parse(&f)?),
            "--no-fifo" => c.priority = None,
            "--no-mlock" => c.lock_memory = false,
            "--rate" => c.rate_hz = a.number(&f, solver::RATE_RANGE.0, solver::RATE_RANGE.1)?,
            "--spin-us" => c.spin_us = a.parse(&f)?,
            "--offline" => c.offline = true,
            "--seconds" => c.seconds = Some(a.number(&f, 0.0, 1e9)?),
            "--watchdog-ms" => c.watchdog_ms = a.parse(&f)?,
            "--diagnostics-hz" => c.diagnostics_hz = a.number(&f, 0.01, 1000.0)?,
            "--terrain-hz" => c.terrain_hz = a.number(&f, 0.01, 1000.0)?,
            "--quiet" => c.quiet = true,
            other => return Err(unknown(other, "sim solver")),
        }
    }
    Ok(Job::Solver(c))
}

fn parse_script(mut a: Args) -> Result<Job, UsageError> {
    let mut c = script::ScriptConfig::default();
    while let Some(f) = a.next_flag() {
        match f.as_str() {
            "-h" | "--help" => return Ok(Job::Help(SCRIPT_HELP)),
            "--prefix" => c.prefix = a.value(&f)?,
            "--rate" => c.rate_hz = a.number(&f, 0.1, 100_000.0)?,
            "--cycles" => c.cycles = Some(a.parse(&f)?),
            "--forever" => c.cycles = None,
            "--seconds" => c.seconds = Some(a.number(&f, 0.0, 1e9)?),
            "--set" => c
                .set
                .push(channel_value(&a.value(&f)?, sim_ipc::MAX_CHANNELS)?),
            "--throttle" => c.throttle = a.number(&f, 0.0, 1.0)?,
            "--quiet" => c.quiet = true,
            "--model" => c.model = Some(a.value(&f)?.into()),
            "--variant" => c.variants.push(a.value(&f)?),
            "--open-loop" => c.model = None,
            other => return Err(unknown(other, "sim script")),
        }
    }
    Ok(Job::Script(c))
}

fn parse_offline(mut a: Args) -> Result<Job, UsageError> {
    let mut c = offline::OfflineConfig {
        model: sim_physics::load::default_model(),
        variants: Vec::new(),
        seconds: 5.0,
        write_cycle: None,
    };
    while let Some(f) = a.next_flag() {
        match f.as_str() {
            "-h" | "--help" => return Ok(Job::Help(OFFLINE_HELP)),
            "--model" => c.model = PathBuf::from(a.value(&f)?),
            "--variant" => {
                let v = a.value(&f)?;
                slot_variant(&v)?;
                c.variants.push(v);
            }
            "--seconds" => c.seconds = a.number(&f, 1e-6, 1e9)?,
            "--write-cycle" => c.write_cycle = Some(PathBuf::from(a.value(&f)?)),
            other => return Err(unknown(other, "sim offline")),
        }
    }
    Ok(Job::Offline(c))
}

fn parse_record(mut a: Args) -> Result<Job, UsageError> {
    let mut c = sim::record::recorder::RecordConfig::default();
    while let Some(f) = a.next_flag() {
        match f.as_str() {
            "-h" | "--help" => return Ok(Job::Help(RECORD_HELP)),
            "--out" => c.out = PathBuf::from(a.value(&f)?),
            "--prefix" => c.prefix = a.value(&f)?,
            "--model" => c.model = PathBuf::from(a.value(&f)?),
            "--variant" => c.variants.push(slot_variant(&a.value(&f)?)?),
            "--seconds" => c.seconds = Some(a.number(&f, 0.0, 1e9)?),
            "--core" => c.core = Some(a.parse(&f)?),
            "--priority" => c.priority = Some(a.parse(&f)?),
            "--poll-us" => c.poll_us = a.parse(&f)?,
            "--quiet" => c.quiet = true,
            other => return Err(unknown(other, "sim record")),
        }
    }
    Ok(Job::Record(c))
}

fn parse_replay(mut a: Args) -> Result<Job, UsageError> {
    let mut c = sim::record::replay::ReplayConfig::default();
    let mut file = None;
    while let Some(f) = a.next_flag() {
        match f.as_str() {
            "-h" | "--help" => return Ok(Job::Help(REPLAY_HELP)),
            "--model" => c.model = Some(PathBuf::from(a.value(&f)?)),
            "--variant" => c
                .variants
                .get_or_insert_with(Vec::new)
                .push(slot_variant(&a.value(&f)?)?),
            other if other.starts_with('-') => return Err(unknown(other, "sim replay")),
            path if file.is_none() => file = Some(PathBuf::from(path)),
            extra => return Err(UsageError::ReplayExtraFile(extra.to_owned())),
        }
    }
    c.file = file.ok_or(UsageError::ReplayNoFile)?;
    Ok(Job::Replay(c))
}

fn parse_study(args: Vec<String>) -> Result<Job, UsageError> {
    use sim::study::cli;
    if args.first().map(String::as_str) == Some("refine") {
        return Ok(match cli::parse_refine(args[1..].to_vec())? {
            Some(c) => Job::Refine(Box::new(c)),
            None => Job::Help(cli::REFINE_HELP),
        });
    }
    Ok(match cli::parse(args)? {
        Some(c) => Job::Study(Box::new(c)),
        None => Job::Help(cli::HELP),
    })
}

fn parse(args: Vec<String>) -> Result<Job, UsageError> {
    let (sub, rest) = match args.split_first() {
        Some((first, rest)) if !first.starts_with('-') => (first.as_str(), rest.to_vec()),
        _ => ("run", args.clone()),
    };
    let rest = Args::new(rest);
    match sub {
        "run" => parse_run(rest),
        "solver" => parse_solver(rest),
        "script" => parse_script(rest),
        "offline" => parse_offline(rest),
        "record" => parse_record(rest),
        "replay" => parse_replay(rest),
        "study" => parse_study(rest.into_vec()),
        "help" => Ok(Job::Help(HELP)),
        other => Err(UsageError::UnknownSubcommand(other.to_owned())),
    }
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if matches!(args.first().map(String::as_str), Some("-h" | "--help")) {
        sim::out!("{HELP}\n{RUN_HELP}");
        return ExitCode::SUCCESS;
    }
    let job = match parse(args) {
        Ok(j) => j,
        Err(e) => {
            eprintln!("sim: {e}");
            return ExitCode::from(2);
        }
    };
    // Each job's own error type; printed by its `Display`.
    let result: Result<(), Box<dyn std::error::Error>> = match job {
        Job::Help(text) => {
            sim::out!("{text}");
            Ok(())
        }
        Job::Run(c) => launcher::run(&c).map_err(Into::into),
        Job::Solver(c) => solver::run(&c)
            .map(|s| {
                if !c.quiet {
                    for line in solver::summary_lines(&s) {
                        sim::outln!("{line}");
                    }
                }
            })
            .map_err(Into::into),
        Job::Script(c) => script::run(&c).map(|_| ()).map_err(Into::into),
        Job::Offline(c) => offline::run(&c).map_err(Into::into),
        Job::Record(c) => sim::record::recorder::run(&c)
            .map(|s| {
                if !c.quiet {
                    sim::outln!("{}", sim::record::recorder::summary_line(&c, &s));
                }
            })
            .map_err(Into::into),
        Job::Replay(c) => match sim::record::replay::run(&c) {
            Ok(r) => {
                for line in sim::record::replay::report_lines(&r) {
                    sim::outln!("{line}");
                }
                if r.first_mismatch.is_some() {
                    return ExitCode::FAILURE;
                }
                Ok(())
            }
            Err(e) => Err(e.into()),
        },
        Job::Study(c) => sim::study::run(&c).map(|_| ()).map_err(Into::into),
        Job::Refine(c) => sim::study::refine::run(&c)
            .map(|o| {
                for line in sim::study::refine::report_lines(&c, &o) {
                    sim::outln!("{line}");
                }
            })
            .map_err(Into::into),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("sim: {e}");
            ExitCode::FAILURE
        }
    }
}
