//! The real binaries as child processes, for the process tests of `sim`, `io-bridge` and
//! the viewer: a [`Proc`] runs a binary by path in the workspace root with its output in
//! files, waits for a line on its stdout, and is killed when dropped; a [`Client`] (or an
//! [`Observer`]) has the test's own iceoryx2 ports on one solver's services, under a
//! [`prefix`] no other test uses. Also an [`Xvfb`] display, a `socat` [`PtyPair`] and the
//! Python helpers of `tests/python/`.
//!
//! `env!("CARGO_BIN_EXE_<name>")` exists only in the tests of the package that has the
//! binary: the tests pass the path (`env!("CARGO_BIN_EXE_sim")`, ...), and the tests of the
//! other packages find `sim` beside their own binary with [`sim_beside`].
//!
//! Timeouts are generous (this machine is a VM that stalls for tens of ms at times, and the
//! viewer renders with software OpenGL) and only bound a wait: no test asserts how long
//! something took.

use sim_ipc::iceoryx2;
use sim_ipc::rt::monotonic_ns;
use sim_ipc::{
    self as ipc, CommandMsg, CommandSource, ControlClient, ControlRequest, ControlResponse,
    DiagnosticsMsg, Ipc, Message, StateMsg,
};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Output, Stdio};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

pub use iceoryx2::port::publisher::Publisher;
pub use iceoryx2::port::subscriber::Subscriber;

/// Generous upper bound for anything to happen.
pub const PATIENCE: Duration = Duration::from_secs(60);

/// The workspace root (the folder holding `models/`, `docs/` and this crate's `tests/`).
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from(".."))
}

/// An iceoryx2 service prefix no other test (in this or another test process) uses: the
/// process id, a counter of this process and `test`.
pub fn prefix(test: &str) -> String {
    static NEXT: AtomicUsize = AtomicUsize::new(0);
    let n = NEXT.fetch_add(1, Ordering::Relaxed);
    format!("ptest_{}_{n}_{test}", std::process::id())
}

/// A scratch file path of this test process (not created).
pub fn temp_file(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("sim_test_{}_{name}", std::process::id()))
}

/// `EXE ARGS...` run to its end in the workspace root, its output captured.
pub fn run(exe: impl AsRef<Path>, args: &[&str]) -> Output {
    let exe = exe.as_ref();
    Command::new(exe)
        .args(args)
        .current_dir(workspace_root())
        .output()
        .unwrap_or_else(|e| panic!("run {}: {e}", exe.display()))
}

/// Exit status, stdout and stderr of a finished process, for an assertion's message.
pub fn output_text(o: &Output) -> String {
    format!(
        "status {}\nstdout:\n{}\nstderr:\n{}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// The `sim` binary beside `exe` (a binary of this cargo run: same target folder and
/// profile), for the tests of packages other than `sim`'s. `cargo test --workspace` builds
/// it; if this run did not (`cargo test -p viewer`), it is built once, with the same cargo,
/// target folder and profile.
pub fn sim_beside(exe: impl AsRef<Path>) -> PathBuf {
    static BUILT: Mutex<bool> = Mutex::new(false);
    let dir = exe.as_ref().parent().expect("binary folder").to_path_buf();
    let sim = dir.join("sim");
    let mut built = BUILT.lock().unwrap_or_else(|p| p.into_inner());
    if !sim.is_file() && !*built {
        let mut args = vec![
            "build".to_owned(),
            "--manifest-path".to_owned(),
            workspace_root().join("Cargo.toml").display().to_string(),
            "--target-dir".to_owned(),
            dir.parent().expect("target dir").display().to_string(),
            "-p".to_owned(),
            "sim".to_owned(),
            "--bin".to_owned(),
            "sim".to_owned(),
        ];
        match dir.file_name().and_then(|n| n.to_str()) {
            Some("release") => args.push("--release".to_owned()),
            Some("debug") | None => {}
            Some(other) => args.extend(["--profile".to_owned(), other.to_owned()]),
        }
        let cargo = std::env::var_os("CARGO").unwrap_or_else(|| env!("CARGO").into());
        let status = Command::new(cargo)
            .args(&args)
            .status()
            .expect("run cargo to build sim");
        assert!(status.success(), "building sim failed: {status}");
        *built = true;
    }
    assert!(
        sim.is_file(),
        "no sim binary at {}: `cargo build -p sim --bin sim` (or `cargo test --workspace`)",
        sim.display()
    );
    sim
}

/// A child process with its output captured in files; killed when dropped.
pub struct Proc {
    pub name: String,
    child: Option<Child>,
    out: PathBuf,
    err: PathBuf,
}

impl Proc {
    /// `EXE ARGS...` from the workspace root, stdin empty.
    pub fn spawn(name: &str, exe: impl AsRef<Path>, args: &[&str]) -> Proc {
        Proc::spawn_with(name, exe, args, |_| {})
    }

    /// As [`Proc::spawn`], on the X display `display` (`None`: no display at all: `DISPLAY`
    /// and `WAYLAND_DISPLAY` removed from the environment).
    pub fn spawn_on(
        name: &str,
        exe: impl AsRef<Path>,
        args: &[&str],
        display: Option<&str>,
    ) -> Proc {
        Proc::spawn_with(name, exe, args, |cmd| {
            match display {
                Some(d) => cmd.env("DISPLAY", d),
                None => cmd.env_remove("DISPLAY"),
            }
            .env_remove("WAYLAND_DISPLAY");
        })
    }

    /// As [`Proc::spawn`], `setup` changing the command first (stdin, environment).
    pub fn spawn_with(
        name: &str,
        exe: impl AsRef<Path>,
        args: &[&str],
        setup: impl FnOnce(&mut Command),
    ) -> Proc {
        let exe = exe.as_ref();
        let dir = std::env::temp_dir();
        let tag = format!("{}_{}_{}", std::process::id(), name, monotonic_ns());
        let out = dir.join(format!("proc_{tag}.out"));
        let err = dir.join(format!("proc_{tag}.err"));
        let mut cmd = Command::new(exe);
        cmd.args(args)
            .current_dir(workspace_root())
            .stdin(Stdio::null())
            .stdout(std::fs::File::create(&out).expect("stdout file"))
            .stderr(std::fs::File::create(&err).expect("stderr file"));
        setup(&mut cmd);
        let child = cmd
            .spawn()
            .unwrap_or_else(|e| panic!("start {}: {e}", exe.display()));
        Proc {
            name: name.to_owned(),
            child: Some(child),
            out,
            err,
        }
    }

    /// `SIM solver --prefix P ARGS...`.
    pub fn solver(sim: impl AsRef<Path>, prefix: &str, args: &[&str]) -> Proc {
        let mut a = vec!["solver", "--prefix", prefix];
        a.extend_from_slice(args);
        Proc::spawn("solver", sim, &a)
    }

    /// `SIM script --prefix P ARGS...`.
    pub fn script(sim: impl AsRef<Path>, prefix: &str, args: &[&str]) -> Proc {
        let mut a = vec!["script", "--prefix", prefix];
        a.extend_from_slice(args);
        Proc::spawn("script", sim, &a)
    }

    /// The process id (-1 once reaped).
    pub fn pid(&self) -> i32 {
        self.child.as_ref().map_or(-1, |c| c.id() as i32)
    }

    pub fn child_mut(&mut self) -> &mut Child {
        self.child.as_mut().expect("child already reaped")
    }

    pub fn stdout(&self) -> String {
        std::fs::read_to_string(&self.out).unwrap_or_default()
    }

    pub fn stderr(&self) -> String {
        std::fs::read_to_string(&self.err).unwrap_or_default()
    }

    /// Both outputs, for an assertion's message.
    pub fn output(&self) -> String {
        format!("stdout:\n{}\nstderr:\n{}", self.stdout(), self.stderr())
    }

    /// Waits until the child's stdout contains `needle` (it must keep running).
    pub fn wait_stdout(&mut self, needle: &str) {
        let end = Instant::now() + PATIENCE;
        while !self.stdout().contains(needle) {
            self.assert_running();
            assert!(
                Instant::now() < end,
                "`{}` never printed {needle:?}\n{}",
                self.name,
                self.output()
            );
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    /// Panics (with the output) if the process has exited.
    pub fn assert_running(&mut self) {
        if let Some(s) = self
            .child
            .as_mut()
            .and_then(|c| c.try_wait().ok().flatten())
        {
            panic!("`{}` exited early with {s}\n{}", self.name, self.output());
        }
    }

    /// The exit status, if it has exited (reaped then).
    pub fn try_wait(&mut self) -> Option<ExitStatus> {
        let s = self.child.as_mut()?.try_wait().ok().flatten()?;
        self.child = None;
        Some(s)
    }

    /// Waits for the exit (SIGKILL and a panic after `PATIENCE`).
    pub fn wait(&mut self) -> ExitStatus {
        let mut child = self.child.take().expect("child already reaped");
        let end = Instant::now() + PATIENCE;
        loop {
            if let Some(s) = child.try_wait().expect("try_wait") {
                return s;
            }
            if Instant::now() > end {
                let _ = child.kill();
                let _ = child.wait();
                panic!(
                    "`{}` did not exit within {PATIENCE:?}\n{}",
                    self.name,
                    self.output()
                );
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    pub fn signal(&self, sig: i32) {
        if let Some(c) = &self.child {
            // SAFETY: a plain syscall on our own child.
            unsafe { libc::kill(c.id() as libc::pid_t, sig) };
        }
    }

    /// SIGTERM and wait.
    pub fn terminate(&mut self) -> ExitStatus {
        self.signal(libc::SIGTERM);
        self.wait()
    }

    /// SIGKILL and reap (nothing if already reaped).
    pub fn kill(&mut self) {
        if let Some(mut child) = self.child.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        self.kill();
        let _ = std::fs::remove_file(&self.out);
        let _ = std::fs::remove_file(&self.err);
    }
}

/// The test's own ports on the services of one solver: it commands, reads states and
/// diagnostics, and asks the control service.
pub struct Client {
    pub prefix: String,
    pub node: iceoryx2::node::Node<Ipc>,
    pub commands: Publisher<Ipc, CommandMsg, ()>,
    pub states: Subscriber<Ipc, StateMsg, ()>,
    pub diagnostics: Subscriber<Ipc, DiagnosticsMsg, ()>,
    pub control: ControlClient,
    pub seq: u64,
}

impl Client {
    pub fn new(prefix: &str) -> Client {
        let node = ipc::node("sim_process_test").expect("node");
        let commands = ipc::publisher(&ipc::open_command(&node, prefix).expect("command"))
            .expect("command publisher");
        let states = ipc::subscriber(&ipc::open_state(&node, prefix).expect("state"), None)
            .expect("state subscriber");
        let diagnostics =
            ipc::subscriber(&ipc::open_diagnostics(&node, prefix).expect("diag"), None)
                .expect("diagnostics subscriber");
        let control = ipc::control_client(&ipc::open_control(&node, prefix).expect("control"))
            .expect("control client");
        Client {
            prefix: prefix.to_owned(),
            node,
            commands,
            states,
            diagnostics,
            control,
            seq: 0,
        }
    }

    /// Publishes `channels` (and `throttle`) as the next command; returns its seq.
    pub fn send(&mut self, channels: &[(usize, f64)], throttle: f64) -> u64 {
        let mut c = CommandMsg::new();
        self.seq += 1;
        c.seq = self.seq;
        c.source = CommandSource::Test as u32;
        for &(i, v) in channels {
            c.channels[i] = v;
        }
        c.throttle = throttle;
        c.send_time_ns = monotonic_ns();
        ipc::publish(&self.commands, &c).expect("publish command");
        self.seq
    }

    /// Every state received since the last call.
    pub fn drain(&self) -> Vec<StateMsg> {
        let mut v = Vec::new();
        while let Some(s) = self.states.receive().expect("receive state") {
            v.push(*s);
        }
        v
    }

    /// The first state satisfying `pred`, receiving for at most `PATIENCE`; `tick` runs
    /// every ~2 ms (e.g. to keep sending commands or to check the solver is alive).
    pub fn wait_state(
        &self,
        what: &str,
        tick: impl FnMut(),
        pred: impl FnMut(&StateMsg) -> bool,
    ) -> StateMsg {
        wait_state(&self.states, what, tick, pred)
    }

    /// The newest state after draining the queue (waiting for one if it is empty).
    pub fn newest_state(&self, tick: impl FnMut()) -> StateMsg {
        let mut last = None;
        while let Some(s) = self.states.receive().expect("receive state") {
            assert_state_sane(&s);
            last = Some(*s);
        }
        match last {
            Some(s) => s,
            None => self.wait_state("(newest)", tick, |_| true),
        }
    }

    /// The first diagnostics satisfying `pred`.
    pub fn wait_diagnostics(
        &self,
        what: &str,
        mut tick: impl FnMut(),
        mut pred: impl FnMut(&DiagnosticsMsg) -> bool,
    ) -> DiagnosticsMsg {
        let end = Instant::now() + PATIENCE;
        loop {
            while let Some(d) = self.diagnostics.receive().expect("receive diagnostics") {
                assert!(d.layout_matches());
                if pred(&d) {
                    return *d;
                }
            }
            assert!(
                Instant::now() < end,
                "no diagnostics {what} within {PATIENCE:?}"
            );
            tick();
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    /// Sends `channels` every 10 ms until a state satisfies `pred` (at most `PATIENCE`);
    /// `tick` runs every ~2 ms.
    pub fn send_until(
        &mut self,
        what: &str,
        channels: &[(usize, f64)],
        throttle: f64,
        mut tick: impl FnMut(),
        mut pred: impl FnMut(&StateMsg) -> bool,
    ) -> StateMsg {
        let end = Instant::now() + PATIENCE;
        let mut last_send: Option<Instant> = None;
        loop {
            if last_send.is_none_or(|t| t.elapsed() >= Duration::from_millis(10)) {
                last_send = Some(Instant::now());
                self.send(channels, throttle);
            }
            while let Some(s) = self.states.receive().expect("receive state") {
                assert_state_sane(&s);
                if pred(&s) {
                    return *s;
                }
            }
            assert!(Instant::now() < end, "no state {what} within {PATIENCE:?}");
            tick();
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    /// A control request and its answer.
    pub fn control(&self, req: &ControlRequest) -> ControlResponse {
        ipc::control_request(&self.control, req, PATIENCE).expect("control request")
    }
}

/// The test's subscribers on one instance when something else commands it (a bridge
/// process): the commands published there and the solver's states.
pub struct Observer {
    pub node: iceoryx2::node::Node<Ipc>,
    pub commands: Subscriber<Ipc, CommandMsg, ()>,
    pub states: Subscriber<Ipc, StateMsg, ()>,
}

impl Observer {
    pub fn new(prefix: &str) -> Observer {
        let node = ipc::node("sim_observer_test").expect("node");
        let commands = ipc::subscriber(&ipc::open_command(&node, prefix).expect("command"), None)
            .expect("command subscriber");
        let states = ipc::subscriber(&ipc::open_state(&node, prefix).expect("state"), None)
            .expect("state subscriber");
        Observer {
            node,
            commands,
            states,
        }
    }

    /// Every command received since the last call.
    pub fn drain_commands(&self) -> Vec<CommandMsg> {
        let mut v = Vec::new();
        while let Some(c) = self.commands.receive().expect("receive command") {
            assert!(c.layout_matches());
            v.push(*c);
        }
        v
    }

    /// The first state satisfying `pred` within `PATIENCE`; `tick` runs every ~2 ms.
    pub fn wait_state(
        &self,
        what: &str,
        tick: impl FnMut(),
        pred: impl FnMut(&StateMsg) -> bool,
    ) -> StateMsg {
        wait_state(&self.states, what, tick, pred)
    }
}

/// A subscriber on `{prefix}/terrain` with its own node (a client of its own, as a viewer
/// is) and the bed it assembled ([`sim_ipc::terrain::TerrainView`]).
pub struct TerrainWatcher {
    pub node: iceoryx2::node::Node<Ipc>,
    pub subscriber: Subscriber<Ipc, sim_ipc::TerrainMsg, ()>,
    pub view: sim_ipc::terrain::TerrainView,
}

impl TerrainWatcher {
    pub fn new(prefix: &str) -> TerrainWatcher {
        let node = ipc::node("sim_terrain_test").expect("node");
        let subscriber = ipc::subscriber(&ipc::open_terrain(&node, prefix).expect("terrain"), None)
            .expect("terrain subscriber");
        TerrainWatcher {
            node,
            subscriber,
            view: sim_ipc::terrain::TerrainView::new(),
        }
    }

    /// Applies every terrain message waiting; returns how many came.
    pub fn poll(&mut self) -> usize {
        sim_ipc::terrain::receive_into(&self.subscriber, &mut self.view).expect("receive terrain")
    }

    /// Polls (every ~5 ms, `tick` between) until `pred` holds on the view, at most
    /// `PATIENCE`.
    pub fn wait(
        &mut self,
        what: &str,
        mut tick: impl FnMut(),
        mut pred: impl FnMut(&sim_ipc::terrain::TerrainView) -> bool,
    ) {
        let end = Instant::now() + PATIENCE;
        loop {
            self.poll();
            if pred(&self.view) {
                return;
            }
            assert!(
                Instant::now() < end,
                "terrain {what} not seen within {PATIENCE:?}: coverage {:.3}, {} messages, \
                 {} lost, {} changes",
                self.view.coverage(),
                self.view.messages,
                self.view.lost,
                self.view.changed_cells
            );
            tick();
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    /// Keeps reading the terrain while `script` runs (a subscriber that stops reading loses
    /// the oldest messages of its queue and waits for a whole keyframe again), asserts that
    /// it succeeded and that `solver` kept running, then waits for the bed to rest for 1 s.
    pub fn follow(&mut self, script: &mut Proc, solver: &mut Proc) {
        let status = loop {
            self.poll();
            solver.assert_running();
            if let Some(s) = script.try_wait() {
                break s;
            }
            std::thread::sleep(Duration::from_millis(10));
        };
        assert!(status.success(), "{}", script.output());
        self.wait_at_rest(Duration::from_secs(1), || solver.assert_running());
    }

    /// Polls until no height changed for `quiet` (the bed at rest), at most `PATIENCE`.
    pub fn wait_at_rest(&mut self, quiet: Duration, mut tick: impl FnMut()) {
        let end = Instant::now() + PATIENCE;
        let mut rev = self.view.revision;
        let mut since = Instant::now();
        loop {
            self.poll();
            if self.view.revision != rev {
                rev = self.view.revision;
                since = Instant::now();
            }
            if since.elapsed() >= quiet && self.view.complete() {
                return;
            }
            assert!(Instant::now() < end, "the bed did not come to rest");
            tick();
            std::thread::sleep(Duration::from_millis(5));
        }
    }
}

/// The `digest 0123abcd...` of the solver summary's terrain line.
pub fn summary_terrain_digest(out: &str) -> Option<u64> {
    let line = out
        .lines()
        .find(|l| l.trim_start().starts_with("terrain:"))?;
    let hex = line.rsplit("digest ").next()?.trim();
    u64::from_str_radix(hex, 16).ok()
}

/// The first state on `states` satisfying `pred`, each one checked with
/// [`assert_state_sane`], receiving for at most `PATIENCE`; `tick` runs every ~2 ms.
pub fn wait_state(
    states: &Subscriber<Ipc, StateMsg, ()>,
    what: &str,
    mut tick: impl FnMut(),
    mut pred: impl FnMut(&StateMsg) -> bool,
) -> StateMsg {
    let end = Instant::now() + PATIENCE;
    loop {
        while let Some(s) = states.receive().expect("receive state") {
            assert_state_sane(&s);
            if pred(&s) {
                return *s;
            }
        }
        assert!(Instant::now() < end, "no state {what} within {PATIENCE:?}");
        tick();
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// Every number finite, the header this layout, counts within capacity.
pub fn assert_state_sane(s: &StateMsg) {
    assert!(s.layout_matches(), "{:?}", (s.layout_version, s.msg_size));
    let finite = |xs: &[f64]| xs.iter().all(|x| x.is_finite());
    assert!(
        finite(&s.q)
            && finite(&s.v)
            && finite(s.body_position.as_flattened())
            && finite(s.body_quaternion.as_flattened())
            && finite(&s.seat_specific_force)
            && finite(&s.seat_angular_velocity)
            && finite(&s.seat_angular_acceleration)
            && s.sim_time.is_finite(),
        "a state carries a non-finite number: seq {}",
        s.seq
    );
    assert!(s.body_count as usize <= ipc::MAX_BODIES);
    assert!(s.nq as usize <= ipc::MAX_COORDS && s.nv as usize <= ipc::MAX_COORDS);
}

/// The `q` and `v` indices of the joint that `channel` drives in the default excavator
/// (`models/excavator`): the servo on that channel if the model has one, else the joint
/// of the command convention (channels 0-3: slew, boom, arm, bucket), which the hydraulic
/// valves follow.
pub fn driven_coordinate(channel: usize) -> (usize, usize) {
    let model =
        sim_physics::model::Model::load(workspace_root().join("models/excavator")).expect("model");
    let (body, dof) = match model.servos.iter().find(|s| s.channel == channel) {
        Some(s) => (model.dofs[s.dof].body, s.dof),
        None => {
            let name = sim_session::operator::JOINTS[channel];
            let b = model.joint_body(name).expect("joint of the channel");
            (b, model.bodies[b].joint.v_adr)
        }
    };
    let j = &model.bodies[body].joint;
    (j.q_adr + (dof - j.v_adr), dof)
}

/// An Xvfb server on a free display, stopped when dropped.
pub struct Xvfb {
    pub display: String,
    child: Child,
}

impl Xvfb {
    /// Starts Xvfb, or says why not (`Err` is the reason to skip).
    pub fn start() -> Result<Xvfb, String> {
        let Some(bin) = ["/usr/bin/Xvfb", "/usr/local/bin/Xvfb"]
            .iter()
            .map(PathBuf::from)
            .find(|p| p.is_file())
        else {
            return Err("Xvfb is not installed (apt-get install xvfb; .ci/run does)".into());
        };
        // Displays 50..150, starting from one derived from the pid and a per-process count,
        // one start at a time in this process: two tests of one binary starting together
        // could otherwise both see the socket of one server appear and both take it, and
        // the first to finish would stop the other's display under its viewer.
        static STARTING: std::sync::Mutex<u32> = std::sync::Mutex::new(0);
        let mut started = STARTING.lock().unwrap_or_else(|p| p.into_inner());
        *started += 1;
        let base = 50 + (std::process::id() + 13 * *started) % 50;
        for k in 0..100 {
            let n = base + (k * 7) % 100;
            let lock = PathBuf::from(format!("/tmp/.X{n}-lock"));
            let sock = PathBuf::from(format!("/tmp/.X11-unix/X{n}"));
            // A display in use has a lock naming a live server. A lock whose server is
            // gone (killed with its test) is stale: Xvfb replaces it and the socket itself.
            if lock.exists() && lock_is_live(&lock) {
                continue;
            }
            if sock.exists() && std::fs::remove_file(&sock).is_err() {
                continue; // a stale socket of another user's: not ours to take
            }
            let mut child = Command::new(&bin)
                .args([
                    format!(":{n}"),
                    "-screen".into(),
                    "0".into(),
                    "1600x1000x24".into(),
                    "-nolisten".into(),
                    "tcp".into(),
                ])
                .stdin(Stdio::null())
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .map_err(|e| format!("cannot start {}: {e}", bin.display()))?;
            let end = Instant::now() + Duration::from_secs(15);
            while Instant::now() < end {
                // The socket is there and this server is still running: it is ours (a server
                // that lost a race for the display exits at once on the lock).
                if sock.exists() && matches!(child.try_wait(), Ok(None)) {
                    std::thread::sleep(Duration::from_millis(100));
                    if !matches!(child.try_wait(), Ok(None)) {
                        break;
                    }
                    return Ok(Xvfb {
                        display: format!(":{n}"),
                        child,
                    });
                }
                if let Ok(Some(_)) = child.try_wait() {
                    break; // lost a race for this display: try the next
                }
                std::thread::sleep(Duration::from_millis(20));
            }
            let _ = child.kill();
            let _ = child.wait();
        }
        Err("no Xvfb display could be started".into())
    }
}

/// Whether an X lock file names a running process (its pid, as ASCII, in the file).
fn lock_is_live(lock: &std::path::Path) -> bool {
    match std::fs::read_to_string(lock) {
        Ok(text) => match text.trim().parse::<u32>() {
            Ok(pid) => PathBuf::from(format!("/proc/{pid}")).exists(),
            // Being written by a server starting now, or not a pid: in use.
            Err(_) => true,
        },
        Err(_) => true,
    }
}

impl Drop for Xvfb {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Xvfb for a test, or `None` after printing why the test is skipped.
pub fn display_or_skip(test: &str) -> Option<Xvfb> {
    match Xvfb::start() {
        Ok(x) => Some(x),
        Err(why) => {
            println!("SKIPPED {test}: {why}");
            eprintln!("SKIPPED {test}: {why}");
            None
        }
    }
}

/// A pseudo-terminal pair made by `socat`, removed when dropped; `None` (with the reason
/// printed, see [`skip_or_fail`]) when socat is not installed.
pub struct PtyPair {
    pub a: PathBuf,
    pub b: PathBuf,
    socat: Proc,
}

impl PtyPair {
    pub fn new(tag: &str) -> Option<PtyPair> {
        let Some(socat) = which("socat") else {
            skip_or_fail("socat is not installed (apt-get install socat); .ci/run installs it");
            return None;
        };
        let dir = std::env::temp_dir();
        let a = dir.join(format!("io_pty_{}_{tag}_a", std::process::id()));
        let b = dir.join(format!("io_pty_{}_{tag}_b", std::process::id()));
        let la = format!("pty,raw,echo=0,link={}", a.display());
        let lb = format!("pty,raw,echo=0,link={}", b.display());
        let p = Proc::spawn("socat", &socat, &["-d", "-d", &la, &lb]);
        let end = Instant::now() + PATIENCE;
        while !(a.exists() && b.exists()) {
            assert!(
                Instant::now() < end,
                "socat made no pty pair: {}",
                p.stderr()
            );
            std::thread::sleep(Duration::from_millis(10));
        }
        Some(PtyPair { a, b, socat: p })
    }
}

impl Drop for PtyPair {
    fn drop(&mut self) {
        self.socat.signal(libc::SIGTERM);
    }
}

/// `program` on the `PATH`.
pub fn which(program: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|d| d.join(program))
        .find(|p| p.is_file())
}

/// Prints why a test skips; under CI (`CI` set, where .ci/run installs everything) a
/// missing tool is a failure instead.
pub fn skip_or_fail(why: &str) {
    if std::env::var_os("CI").is_some() {
        panic!("{why}");
    }
    eprintln!("SKIP: {why}");
}

/// `python3 -c "import MODULES"` works; else says why the test skips ([`skip_or_fail`]).
pub fn python_has(modules: &str) -> bool {
    let ok = Command::new("python3")
        .args(["-c", &format!("import {modules}")])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !ok {
        skip_or_fail(&format!(
            "python3 cannot import {modules} (pip install python-can cantools; .ci/run installs them)"
        ));
    }
    ok
}

/// A Python client or peer of `tests/python/`.
pub fn python_script(name: &str) -> PathBuf {
    workspace_root().join("tests/python").join(name)
}

/// Runs the Python helper `tests/python/SCRIPT` to its end in the workspace root; returns
/// the last line of its stdout parsed as JSON.
pub fn run_python(script: &str, args: &[&str]) -> serde_json::Value {
    let out = Command::new("python3")
        .arg(python_script(script))
        .args(args)
        .current_dir(workspace_root())
        .output()
        .expect("run python3");
    assert!(
        out.status.success(),
        "{script} failed: {}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let last = text.lines().last().unwrap_or("");
    serde_json::from_str(last).unwrap_or_else(|e| panic!("{script} printed no JSON ({e}): {text}"))
}
