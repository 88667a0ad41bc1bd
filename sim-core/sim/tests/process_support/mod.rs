//! Helpers for the process tests: the real `sim` binary as a child process, and an in-test
//! client with real iceoryx2 ports. Every test uses its own service prefix.
//!
//! Timeouts are generous (this machine is a VM that stalls for tens of ms at times) and only
//! bound a wait: no test asserts how long something took.

#![allow(dead_code)]

use sim_ipc::rt::monotonic_ns;
use sim_ipc::{
    self as ipc, CommandMsg, CommandSource, ControlClient, ControlRequest, ControlResponse,
    DiagnosticsMsg, Ipc, Message, StateMsg,
};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

pub use iceoryx2::port::publisher::Publisher;
pub use iceoryx2::port::subscriber::Subscriber;
use sim_ipc::iceoryx2;

/// Generous upper bound for anything to happen.
pub const PATIENCE: Duration = Duration::from_secs(30);

pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .and_then(Path::parent)
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from(".."))
}

/// `sim ARGS...` run to its end in the workspace root, its output captured.
pub fn sim_output(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_sim"))
        .args(args)
        .current_dir(workspace_root())
        .output()
        .expect("run sim")
}

/// Exit status, stdout and stderr of a finished `sim`, for an assertion's message.
pub fn output_text(o: &std::process::Output) -> String {
    format!(
        "status {}\nstdout:\n{}\nstderr:\n{}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// A prefix no other test (or test process) uses.
pub fn prefix(test: &str) -> String {
    format!("ptest_{}_{test}", std::process::id())
}

/// A `sim` child process with its output captured in files; killed when dropped.
pub struct Sim {
    pub name: String,
    child: Option<Child>,
    out: PathBuf,
    err: PathBuf,
}

impl Sim {
    /// `sim ARGS...` from the workspace root.
    pub fn spawn(name: &str, args: &[&str]) -> Sim {
        let dir = std::env::temp_dir();
        let tag = format!("{}_{}_{}", std::process::id(), name, monotonic_ns());
        let out = dir.join(format!("sim_{tag}.out"));
        let err = dir.join(format!("sim_{tag}.err"));
        let child = Command::new(env!("CARGO_BIN_EXE_sim"))
            .args(args)
            .current_dir(workspace_root())
            .stdin(Stdio::null())
            .stdout(std::fs::File::create(&out).expect("stdout file"))
            .stderr(std::fs::File::create(&err).expect("stderr file"))
            .spawn()
            .expect("start the sim binary");
        Sim {
            name: name.to_owned(),
            child: Some(child),
            out,
            err,
        }
    }

    /// `sim solver --prefix P ARGS...`.
    pub fn solver(prefix: &str, args: &[&str]) -> Sim {
        let mut a = vec!["solver", "--prefix", prefix];
        a.extend_from_slice(args);
        Sim::spawn("solver", &a)
    }

    /// `sim script --prefix P ARGS...`.
    pub fn script(prefix: &str, args: &[&str]) -> Sim {
        let mut a = vec!["script", "--prefix", prefix];
        a.extend_from_slice(args);
        Sim::spawn("script", &a)
    }

    /// Waits until the child's stdout contains `needle` (it must keep running).
    pub fn wait_stdout(&mut self, needle: &str) {
        let end = Instant::now() + PATIENCE;
        while !self.stdout().contains(needle) {
            self.assert_running();
            assert!(
                Instant::now() < end,
                "`sim {}` never printed {needle:?}",
                self.name
            );
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    pub fn pid(&self) -> i32 {
        self.child.as_ref().map_or(-1, |c| c.id() as i32)
    }

    pub fn stdout(&self) -> String {
        std::fs::read_to_string(&self.out).unwrap_or_default()
    }

    pub fn stderr(&self) -> String {
        std::fs::read_to_string(&self.err).unwrap_or_default()
    }

    /// Panics (with the output) if the process has exited.
    pub fn assert_running(&mut self) {
        if let Some(s) = self
            .child
            .as_mut()
            .and_then(|c| c.try_wait().ok().flatten())
        {
            panic!(
                "`sim {}` exited early with {s}\nstdout:\n{}\nstderr:\n{}",
                self.name,
                self.stdout(),
                self.stderr()
            );
        }
    }

    pub fn signal(&self, sig: i32) {
        if let Some(c) = &self.child {
            // SAFETY: a plain syscall on our own child.
            unsafe { libc::kill(c.id() as libc::pid_t, sig) };
        }
    }

    /// Waits for the exit (SIGKILL after `PATIENCE`).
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
                    "`sim {}` did not exit within {PATIENCE:?}\nstdout:\n{}\nstderr:\n{}",
                    self.name,
                    self.stdout(),
                    self.stderr()
                );
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    /// SIGTERM and wait.
    pub fn terminate(&mut self) -> ExitStatus {
        self.signal(libc::SIGTERM);
        self.wait()
    }

    /// SIGKILL and reap.
    pub fn kill(&mut self) {
        let mut child = self.child.take().expect("child already reaped");
        child.kill().expect("SIGKILL");
        child.wait().expect("reap");
    }
}

impl Drop for Sim {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
        let _ = std::fs::remove_file(&self.out);
        let _ = std::fs::remove_file(&self.err);
    }
}

/// The test's own ports on the services of one solver.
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
        mut tick: impl FnMut(),
        mut pred: impl FnMut(&StateMsg) -> bool,
    ) -> StateMsg {
        let end = Instant::now() + PATIENCE;
        loop {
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

    /// The newest diagnostics satisfying `pred`.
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

/// The `q` and `v` indices of the joint driven by `channel` in the default excavator: the
/// servo on that channel (the ideal drives until the hydraulics issue replaces them), else
/// the named joint's first coordinate.
pub fn driven_coordinate(channel: usize, joint: &str) -> (usize, usize) {
    let model =
        sim_physics::model::Model::load(workspace_root().join("models/excavator")).expect("model");
    let (body, dof) = match model.servos.iter().find(|s| s.channel == channel) {
        Some(s) => (model.dofs[s.dof].body, s.dof),
        None => {
            let b = model.joint_body(joint).expect("joint");
            (b, model.bodies[b].joint.v_adr)
        }
    };
    let j = &model.bodies[body].joint;
    (j.q_adr + (dof - j.v_adr), dof)
}
