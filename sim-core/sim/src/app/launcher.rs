//! `sim` with no subcommand, the main job: the solver (`sim solver`, real time), the viewer
//! (the `viewer` binary, when a display is available) and the scripted operator's cycle
//! (`sim script`) as child processes on one service prefix, a live status line read from the
//! state and diagnostics services, and a summary when the cycle is done or on Ctrl-C.
//!
//! The viewer binary is looked up next to the `sim` executable (both land in
//! `target/release/` or `target/debug/`). `cargo run --release` builds only the `sim`
//! package, so when the viewer is missing there and `sim` itself runs under cargo (`$CARGO`
//! is set), the launcher builds it once with the same cargo, profile and target directory
//! (`cargo build --release -p viewer`) before it starts the solver. Without a display
//! (`DISPLAY` and `WAYLAND_DISPLAY` unset) or with `--no-viewer` it starts none and says so.
//!
//! A reload (the configurator's Apply, `sim ctl variant|load|reset`) begins a new part of
//! the run: the scripted operator starts its cycle over on the reloaded machine
//! ([`super::script::FollowingOperator`]), the launcher notes the part's end (its simulated
//! time, dumps, delivered mass and fuel, read from the state as
//! [`sim_session::cycle_clock`] does) and the summary covers every part.
//!
//! The launcher is an ordinary client of the services: everything it shows, any other
//! process can read the same way. On a terminal the status line is redrawn in place; into a
//! pipe it is printed once a second.

use sim_ipc::signals::{self, SignalError};
use sim_ipc::{
    self as ipc, DiagnosticsMsg, IpcError, RT_FLAG_FIFO, RT_FLAG_MEMORY_LOCKED, RT_FLAG_PINNED,
    SafetyState, StateMsg,
};
use sim_physics::load::{LoadError, VariantArgError};
use std::fmt;
use std::io::Write;
use std::path::PathBuf;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// Why the main job could not run, or how it failed.
#[derive(Debug)]
pub enum LaunchError {
    Signals(SignalError),
    Variant(VariantArgError),
    /// The model, read before anything starts: file, line, column, element.
    Model(LoadError),
    Ipc(IpcError),
    /// The path of the running `sim` binary is unknown.
    CurrentExe(std::io::Error),
    /// A child process could not be started.
    Spawn {
        exe: PathBuf,
        error: std::io::Error,
    },
    /// The solver ended before it published a state.
    SolverExitedAtStart(ExitStatus),
    /// The solver published no state within 60 s.
    NoState,
    /// The solver ended with a failure status at the end of the job.
    SolverFailed(ExitStatus),
}

impl fmt::Display for LaunchError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LaunchError::Signals(e) => write!(f, "{e}"),
            LaunchError::Variant(e) => write!(f, "{e}"),
            LaunchError::Model(e) => write!(f, "{e}"),
            LaunchError::Ipc(e) => write!(f, "{e}"),
            LaunchError::CurrentExe(e) => write!(f, "cannot find the sim binary: {e}"),
            LaunchError::Spawn { exe, error } => {
                write!(f, "cannot start `{}`: {error}", exe.display())
            }
            LaunchError::SolverExitedAtStart(s) => {
                write!(f, "the solver exited at start-up ({s})")
            }
            LaunchError::NoState => write!(f, "the solver published no state within 60 s"),
            LaunchError::SolverFailed(s) => write!(f, "the solver ended with {s}"),
        }
    }
}

impl std::error::Error for LaunchError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            LaunchError::Signals(e) => Some(e),
            LaunchError::Variant(e) => Some(e),
            LaunchError::Model(e) => Some(e),
            LaunchError::Ipc(e) => Some(e),
            LaunchError::CurrentExe(e) | LaunchError::Spawn { error: e, .. } => Some(e),
            _ => None,
        }
    }
}

impl From<SignalError> for LaunchError {
    fn from(e: SignalError) -> Self {
        LaunchError::Signals(e)
    }
}

impl From<VariantArgError> for LaunchError {
    fn from(e: VariantArgError) -> Self {
        LaunchError::Variant(e)
    }
}

impl From<LoadError> for LaunchError {
    fn from(e: LoadError) -> Self {
        LaunchError::Model(e)
    }
}

impl From<IpcError> for LaunchError {
    fn from(e: IpcError) -> Self {
        LaunchError::Ipc(e)
    }
}

/// What the main job starts.
#[derive(Debug, Clone)]
pub struct LaunchConfig {
    pub model: PathBuf,
    /// `slot=variant` arguments passed to the solver.
    pub variants: Vec<String>,
    pub prefix: String,
    /// Solver thread core (`None`: not pinned).
    pub core: Option<usize>,
    /// `SCHED_FIFO` priority (`None`: none).
    pub priority: Option<i32>,
    pub rate_hz: f64,
    pub spin_us: u64,
    pub watchdog_ms: u64,
    /// Trenching cycles (`None`: until Ctrl-C).
    pub cycles: Option<u32>,
    /// Start the viewer when a display is available.
    pub viewer: bool,
    /// At the end of the run, leave the viewer with its last frame until its window is
    /// closed (or Ctrl-C), instead of stopping it with the rest.
    pub keep_viewer: bool,
}

impl Default for LaunchConfig {
    fn default() -> Self {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        LaunchConfig {
            model: sim_physics::load::default_model(),
            variants: Vec::new(),
            prefix: ipc::DEFAULT_PREFIX.to_owned(),
            // The last core: the first one takes most interrupts and the other processes.
            core: (cores > 1).then_some(cores - 1),
            priority: Some(80),
            rate_hz: 1000.0,
            spin_us: 0,
            watchdog_ms: 250,
            cycles: Some(1),
            viewer: true,
            keep_viewer: false,
        }
    }
}

/// A child process killed when dropped.
struct Kid {
    name: &'static str,
    child: Option<Child>,
}

impl Kid {
    fn spawn(name: &'static str, args: &[String]) -> Result<Kid, LaunchError> {
        let exe = std::env::current_exe().map_err(LaunchError::CurrentExe)?;
        Kid::spawn_exe(name, &exe, args)
    }

    fn spawn_exe(
        name: &'static str,
        exe: &std::path::Path,
        args: &[String],
    ) -> Result<Kid, LaunchError> {
        let child = Command::new(exe)
            .args(args)
            .stdin(Stdio::null())
            .spawn()
            .map_err(|error| LaunchError::Spawn {
                exe: exe.to_path_buf(),
                error,
            })?;
        Ok(Kid {
            name,
            child: Some(child),
        })
    }

    fn pid(&self) -> Option<u32> {
        self.child.as_ref().map(Child::id)
    }

    fn exited(&mut self) -> Option<std::process::ExitStatus> {
        self.child
            .as_mut()
            .and_then(|c| c.try_wait().ok().flatten())
    }

    /// SIGTERM, then SIGKILL after `grace`.
    fn stop(&mut self, grace: Duration) -> Option<std::process::ExitStatus> {
        let mut child = self.child.take()?;
        if let Ok(Some(s)) = child.try_wait() {
            return Some(s);
        }
        // SAFETY: plain syscall on our own child's pid.
        unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGTERM) };
        let end = Instant::now() + grace;
        while Instant::now() < end {
            if let Ok(Some(s)) = child.try_wait() {
                return Some(s);
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        tracing::warn!(
            "sim: `sim {}` did not stop within {grace:?}: killing it",
            self.name
        );
        let _ = child.kill();
        child.wait().ok()
    }
}

impl Drop for Kid {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

fn solver_args(cfg: &LaunchConfig) -> Vec<String> {
    let mut a = vec![
        "solver".to_owned(),
        "--quiet".to_owned(),
        "--prefix".to_owned(),
        cfg.prefix.clone(),
        "--model".to_owned(),
        cfg.model.display().to_string(),
        "--rate".to_owned(),
        cfg.rate_hz.to_string(),
        "--spin-us".to_owned(),
        cfg.spin_us.to_string(),
        "--watchdog-ms".to_owned(),
        cfg.watchdog_ms.to_string(),
    ];
    for v in &cfg.variants {
        a.push("--variant".to_owned());
        a.push(v.clone());
    }
    if let Some(c) = cfg.core {
        a.push("--core".to_owned());
        a.push(c.to_string());
    }
    match cfg.priority {
        Some(p) => {
            a.push("--priority".to_owned());
            a.push(p.to_string());
        }
        None => a.push("--no-fifo".to_owned()),
    }
    a
}

/// Whether a display server is named in the environment (X11 or Wayland).
pub fn display_available() -> bool {
    ["DISPLAY", "WAYLAND_DISPLAY"]
        .iter()
        .any(|v| std::env::var_os(v).is_some_and(|s| !s.is_empty()))
}

/// The cargo arguments that select the profile `dir` (a `target/<profile>` folder) was
/// built with.
fn profile_args(dir: &std::path::Path) -> Option<Vec<String>> {
    match dir.file_name()?.to_str()? {
        "release" => Some(vec!["--release".to_owned()]),
        "debug" => Some(Vec::new()),
        // `deps` holds test binaries, not a profile.
        "deps" => None,
        other => Some(vec!["--profile".to_owned(), other.to_owned()]),
    }
}

/// The viewer binary next to `sim`; built with the running cargo when missing and `sim`
/// runs from a cargo target directory under cargo. Errors say why there is none.
fn find_or_build_viewer() -> Result<PathBuf, String> {
    let exe = std::env::current_exe().map_err(|e| format!("cannot find the sim binary: {e}"))?;
    let dir = exe
        .parent()
        .ok_or_else(|| format!("{} has no folder", exe.display()))?;
    let viewer = dir.join(format!("viewer{}", std::env::consts::EXE_SUFFIX));
    if viewer.is_file() {
        return Ok(viewer);
    }
    let missing = format!("no viewer binary at {}", viewer.display());
    let (Some(cargo), Some(profile), Some(target_dir)) =
        (std::env::var_os("CARGO"), profile_args(dir), dir.parent())
    else {
        return Err(format!(
            "{missing}; build it with `cargo build --release -p viewer`"
        ));
    };
    let manifest = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../Cargo.toml");
    if !manifest.is_file() {
        return Err(format!(
            "{missing}, and no workspace at {}",
            manifest.display()
        ));
    }
    let mut args = vec![
        "build".to_owned(),
        "--manifest-path".to_owned(),
        manifest.display().to_string(),
        "--target-dir".to_owned(),
        target_dir.display().to_string(),
        "-p".to_owned(),
        "viewer".to_owned(),
        "--bin".to_owned(),
        "viewer".to_owned(),
    ];
    args.extend(profile);
    crate::outln!(
        "sim: building the viewer once (cargo {}); --no-viewer skips it",
        args.join(" ")
    );
    let status = Command::new(&cargo)
        .args(&args)
        .stdin(Stdio::null())
        .status()
        .map_err(|e| format!("{missing}, and cargo could not be run: {e}"))?;
    if !status.success() {
        return Err(format!("{missing}, and building it failed ({status})"));
    }
    if viewer.is_file() {
        Ok(viewer)
    } else {
        Err(format!("{missing} after building it"))
    }
}

fn viewer_args(cfg: &LaunchConfig) -> Vec<String> {
    let mut a = vec![
        "--prefix".to_owned(),
        cfg.prefix.clone(),
        "--model".to_owned(),
        cfg.model.display().to_string(),
    ];
    for v in &cfg.variants {
        a.push("--variant".to_owned());
        a.push(v.clone());
    }
    a
}

/// Real-time factor over a sliding window of states.
struct Rtf {
    window: std::collections::VecDeque<(u64, f64)>,
}

impl Rtf {
    fn push(&mut self, stamp_ns: u64, sim_time: f64) -> Option<f64> {
        self.window.push_back((stamp_ns, sim_time));
        while self
            .window
            .front()
            .is_some_and(|(s, _)| stamp_ns - s > 2_000_000_000)
        {
            self.window.pop_front();
        }
        let (s0, t0) = *self.window.front()?;
        (stamp_ns > s0 + 100_000_000).then(|| (sim_time - t0) / ((stamp_ns - s0) as f64 * 1e-9))
    }
}

fn safety_word(s: u32) -> &'static str {
    match SafetyState::from_u32(s) {
        Some(SafetyState::Ok) => "ok",
        Some(SafetyState::WatchdogNeutral) => "WATCHDOG-NEUTRAL",
        Some(SafetyState::Faulted) => "FAULTED",
        Some(SafetyState::Paused) => "paused",
        None => "?",
    }
}

fn warnings(st: &StateMsg, d: &DiagnosticsMsg) -> u64 {
    st.commands_nonfinite
        + st.commands_clamped
        + d.projection_not_converged
        + d.assembly_not_converged
        + d.publish_failures
        + d.receive_failures
}

/// What the status shows besides the figures every machine has.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shown {
    /// The bucket's payload and the delivered mass (a machine with a soil model).
    pub soil: bool,
}

/// The status line.
pub fn status_line(st: &StateMsg, d: &DiagnosticsMsg, rtf: Option<f64>, show: Shown) -> String {
    let s = d.step_time.summary();
    let payload = if show.soil {
        format!("payload {:.0} kg | ", st.payload_mass)
    } else {
        String::new()
    };
    format!(
        "t {:7.2} s | RTF {} | step p50 {:.1} us p99 {:.1} us | overruns {} | warnings {} | {} | \
         {payload}fuel {:.3} kg",
        st.sim_time,
        rtf.map_or_else(|| " -- ".to_owned(), |r| format!("{r:.2}")),
        s.p50 as f64 / 1e3,
        s.p99 as f64 / 1e3,
        d.overruns,
        warnings(st, d),
        safety_word(st.safety_state),
        st.fuel_total,
    )
}

/// The end of a part of the run (a reload or reset ended it), as the last state showed it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PartEnd {
    pub sim_time: f64,
    pub dumps: u32,
    pub delivered_mass: f64,
    pub fuel_total: f64,
}

/// The parts of the run as the states show them.
#[derive(Debug, Default, Clone)]
pub struct Parts {
    pub clock: sim_session::cycle_clock::CycleClock,
    /// The parts a reload or reset ended.
    pub ended: Vec<PartEnd>,
    last: Option<PartEnd>,
}

impl Parts {
    /// Takes a state; `true` when it begins a new part.
    pub fn push(&mut self, st: &StateMsg) -> bool {
        let new = self
            .clock
            .push(st.sim_time, st.step_count, st.delivered_mass);
        if new && let Some(e) = self.last {
            self.ended.push(e);
        }
        self.last = Some(PartEnd {
            sim_time: st.sim_time,
            dumps: self.clock.dumps,
            delivered_mass: st.delivered_mass,
            fuel_total: st.fuel_total,
        });
        new
    }

    /// Every part, the one under way last.
    pub fn all(&self) -> Vec<PartEnd> {
        self.ended.iter().copied().chain(self.last).collect()
    }
}

fn summary(
    st: &StateMsg,
    d: &DiagnosticsMsg,
    wall_s: f64,
    why: &str,
    show: Shown,
    parts: &Parts,
) -> Vec<String> {
    let all = parts.all();
    let sim_time: f64 = if all.is_empty() {
        st.sim_time
    } else {
        all.iter().map(|p| p.sim_time).sum()
    };
    let s = d.step_time.summary();
    let l = d.lateness.summary();
    let us = |ns: u64| ns as f64 / 1e3;
    let mut rt = Vec::new();
    if d.rt_flags & RT_FLAG_PINNED != 0 {
        rt.push(format!("pinned to core {}", d.rt_core));
    }
    if d.rt_flags & RT_FLAG_FIFO != 0 {
        rt.push(format!("SCHED_FIFO {}", d.rt_priority));
    } else {
        rt.push("SCHED_OTHER".to_owned());
    }
    if d.rt_flags & RT_FLAG_MEMORY_LOCKED != 0 {
        rt.push("memory locked".to_owned());
    }
    let mut lines = vec![
        format!("sim: {why}"),
        format!(
            "  simulated {:.2} s in {:.2} s wall ({:.2}x real time), {} steps, safety {}",
            sim_time,
            wall_s,
            if wall_s > 0.0 { sim_time / wall_s } else { 0.0 },
            d.steps,
            safety_word(st.safety_state)
        ),
        format!(
            "  step time p50 {:.1} us, p99 {:.1} us, p99.9 {:.1} us, max {:.1} us",
            us(s.p50),
            us(s.p99),
            us(s.p999),
            us(s.max)
        ),
        format!(
            "  wake-up lateness p50 {:.1} us, p99 {:.1} us, max {:.1} us; overruns {}, missed \
             deadlines {}",
            us(l.p50),
            us(l.p99),
            us(l.max),
            d.overruns,
            d.missed_deadlines
        ),
        format!(
            "  commands {} received, {} lost, {} non-finite, {} clamped; watchdog trips {}",
            st.commands_received,
            st.commands_lost,
            st.commands_nonfinite,
            st.commands_clamped,
            st.watchdog_trips
        ),
        format!(
            "  solver thread: {}; system allocator calls after start-up: {}",
            rt.join(", "),
            d.solver_allocations
        ),
    ];
    let delivered: f64 = all.iter().map(|p| p.delivered_mass).sum();
    let fuel: f64 = all.iter().map(|p| p.fuel_total).sum();
    let (delivered, fuel) = if all.is_empty() {
        (st.delivered_mass, st.fuel_total)
    } else {
        (delivered, fuel)
    };
    if all.len() > 1 {
        for (i, p) in all.iter().enumerate() {
            let when = if i == 0 {
                "until the first reload".to_owned()
            } else {
                format!("after reload {i}")
            };
            lines.push(if show.soil {
                format!(
                    "  part {} ({when}): {:.2} s simulated, {} dumps, delivered {:.0} kg, fuel \
                     {:.3} kg",
                    i + 1,
                    p.sim_time,
                    p.dumps,
                    p.delivered_mass,
                    p.fuel_total
                )
            } else {
                format!(
                    "  part {} ({when}): {:.2} s simulated, fuel {:.3} kg",
                    i + 1,
                    p.sim_time,
                    p.fuel_total
                )
            });
        }
    }
    if show.soil {
        let dumps: u32 = all.iter().map(|p| p.dumps).sum();
        let last = parts
            .clock
            .last_cycle_s
            .map_or_else(String::new, |c| format!(", the last cycle {c:.1} s"));
        lines.push(format!(
            "  payload {:.0} kg, delivered {delivered:.0} kg in {dumps} dumps{last}, fuel \
             {fuel:.3} kg",
            st.payload_mass
        ));
    } else {
        lines.push(format!("  fuel {fuel:.3} kg"));
    }
    lines
}

/// Runs the main job.
pub fn run(cfg: &LaunchConfig) -> Result<(), LaunchError> {
    signals::install()?;
    // The model, read here too: a load error is said before anything starts, and the
    // status shows the soil figures only for a machine that digs.
    let mut loader = sim_physics::load::Loader::new(&cfg.model);
    for v in &cfg.variants {
        loader = loader.variant_arg(v)?;
    }
    let model = loader.load()?;
    let show = Shown {
        soil: model.contact.soil.is_some(),
    };
    let cycle_name = sim_session::operator::Cycle::for_model(&model).name;
    // A solver already on this prefix would be the one whose figures this job shows: say so
    // and start nothing.
    ipc::check_no_solver(&cfg.prefix)?;
    let node = ipc::node("sim_launcher")?;
    let state_service = ipc::open_state(&node, &cfg.prefix)?;
    let states = ipc::subscriber(&state_service, None)?;
    let diags = ipc::subscriber(&ipc::open_diagnostics(&node, &cfg.prefix)?, None)?;
    crate::outln!(
        "sim: starting the solver ({}, {} Hz{}) and the scripted {cycle_name} cycle on '{}'",
        cfg.model.display(),
        cfg.rate_hz,
        cfg.core.map_or(String::new(), |c| format!(", core {c}")),
        cfg.prefix
    );
    // Found (or built) before the solver starts, so a build never competes with it.
    let viewer_exe = if !cfg.viewer {
        Err("--no-viewer".to_owned())
    } else if !display_available() {
        Err(
            "no display: DISPLAY and WAYLAND_DISPLAY are unset; under Xvfb set DISPLAY, or \
             pass --no-viewer"
                .to_owned(),
        )
    } else {
        find_or_build_viewer()
    };
    let mut solver = Kid::spawn("solver", &solver_args(cfg))?;
    let wait_start = Instant::now();
    let mut last_state: Option<StateMsg> = None;
    while last_state.is_none() {
        if let Some(s) = solver.exited() {
            return Err(LaunchError::SolverExitedAtStart(s));
        }
        if signals::stop_requested() {
            solver.stop(Duration::from_secs(5));
            return Ok(());
        }
        if wait_start.elapsed() > Duration::from_secs(60) {
            return Err(LaunchError::NoState);
        }
        if let Ok(Some(l)) = ipc::receive_latest(&states) {
            // Only the states of our own child: anything else (a solver started on the
            // prefix since the check) is not this job's.
            let ours = solver.pid().is_some_and(|pid| {
                ipc::publishers_of(&state_service)
                    .iter()
                    .any(|h| h.pid == pid as i32)
            });
            if ours {
                last_state = Some(*l.sample);
            }
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let mut script_args = vec![
        "script".to_owned(),
        "--quiet".to_owned(),
        "--prefix".to_owned(),
        cfg.prefix.clone(),
        "--model".to_owned(),
        cfg.model.display().to_string(),
    ];
    for v in &cfg.variants {
        script_args.push("--variant".to_owned());
        script_args.push(v.clone());
    }
    match cfg.cycles {
        Some(n) => {
            script_args.push("--cycles".to_owned());
            script_args.push(n.to_string());
        }
        None => script_args.push("--forever".to_owned()),
    }
    let mut viewer = match viewer_exe {
        Ok(exe) => match Kid::spawn_exe("viewer", &exe, &viewer_args(cfg)) {
            Ok(k) => {
                crate::outln!("sim: viewer: started ({})", exe.display());
                Some(k)
            }
            Err(e) => {
                crate::outln!("sim: viewer: none started ({e})");
                None
            }
        },
        Err(why) => {
            crate::outln!("sim: viewer: none started ({why})");
            None
        }
    };
    let mut script = Kid::spawn("script", &script_args)?;
    let tty = {
        // SAFETY: plain query on stdout.
        unsafe { libc::isatty(1) == 1 }
    };
    let start = Instant::now();
    let mut last_print = Instant::now() - Duration::from_secs(10);
    let mut rtf = Rtf {
        window: Default::default(),
    };
    let mut rtf_now = None;
    let mut diag = DiagnosticsMsg::default();
    let mut script_done_at: Option<Instant> = None;
    let mut parts = Parts::default();
    if let Some(st) = &last_state {
        parts.push(st);
    }
    let why = loop {
        while let Ok(Some(s)) = states.receive() {
            if parts.push(&s) {
                rtf.window.clear();
                rtf_now = None;
                let n = parts.ended.len();
                let e = parts.ended[n - 1];
                let ended = if show.soil {
                    format!(
                        "{:.2} s, {} dumps, {:.0} kg delivered",
                        e.sim_time, e.dumps, e.delivered_mass
                    )
                } else {
                    format!("{:.2} s", e.sim_time)
                };
                if tty {
                    crate::out!("\r\x1b[2K");
                }
                crate::outln!(
                    "sim: the solver reloaded or reset its model: part {n} ended ({ended}); \
                     part {} begins, the {cycle_name} cycle starts over",
                    n + 1
                );
            }
            rtf_now = rtf.push(s.stamp_ns, s.sim_time).or(rtf_now);
            last_state = Some(*s);
        }
        while let Ok(Some(d)) = diags.receive() {
            diag = *d;
        }
        if let Some(st) = &last_state {
            let every = if tty { 200 } else { 1000 };
            if last_print.elapsed() >= Duration::from_millis(every) {
                last_print = Instant::now();
                let line = status_line(st, &diag, rtf_now, show);
                if tty {
                    crate::out!("\r\x1b[2K{line}");
                    let _ = std::io::stdout().flush();
                } else {
                    crate::outln!("{line}");
                }
            }
        }
        if signals::stop_requested() {
            break format!(
                "stopped by {}",
                signals::received().map_or("a signal".to_owned(), signals::name)
            );
        }
        if let Some(s) = solver.exited() {
            break format!("the solver exited ({s})");
        }
        if let Some(s) = viewer.as_mut().and_then(Kid::exited) {
            // Closing the window ends only the viewer; the run goes on.
            crate::outln!("\nsim: the viewer ended ({s}); the run goes on");
            viewer = None;
        }
        if script_done_at.is_none()
            && let Some(s) = script.exited()
        {
            if !s.success() {
                break format!("the script client failed ({s})");
            }
            script_done_at = Some(Instant::now());
        }
        // Half a second more so the last neutral command and its state are seen.
        if script_done_at.is_some_and(|t| t.elapsed() > Duration::from_millis(500)) {
            let what = if cycle_name == "trench" {
                "trenching"
            } else {
                cycle_name
            };
            break format!("the {what} cycle is done");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    if tty {
        crate::outln!();
    }
    let wall_s = start.elapsed().as_secs_f64();
    script.stop(Duration::from_secs(2));
    let keep = cfg.keep_viewer && !signals::stop_requested();
    if !keep && let Some(v) = viewer.as_mut() {
        v.stop(Duration::from_secs(3));
    }
    let solver_status = solver.stop(Duration::from_secs(5));
    // The final diagnostics come with the solver's shutdown.
    while let Ok(Some(d)) = diags.receive() {
        diag = *d;
    }
    while let Ok(Some(s)) = states.receive() {
        parts.push(&s);
        last_state = Some(*s);
    }
    if let Some(st) = &last_state {
        for line in summary(st, &diag, wall_s, &why, show, &parts) {
            crate::outln!("{line}");
        }
    }
    if let Some(v) = viewer.as_mut()
        && keep
        && v.exited().is_none()
    {
        // The viewer marks the run as ended and keeps its last frame.
        crate::outln!("sim: the viewer keeps the last frame; close its window (or Ctrl-C) to end");
        while v.exited().is_none() && !signals::stop_requested() {
            std::thread::sleep(Duration::from_millis(50));
        }
        v.stop(Duration::from_secs(3));
    }
    match solver_status {
        Some(s) if s.success() => Ok(()),
        Some(s) => Err(LaunchError::SolverFailed(s)),
        None => Ok(()),
    }
}
