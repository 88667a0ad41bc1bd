//! Helpers for the io-bridge process tests: the real `sim` solver and `io-bridge` as child
//! processes, a test client on the services, a pty pair from `socat`, python helpers.
//! Timeouts only bound waits; no test asserts how long something took.

#![allow(dead_code)]

use sim_ipc::iceoryx2::port::subscriber::Subscriber;
use sim_ipc::{self as ipc, CommandMsg, Ipc, Message, StateMsg};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

pub const PATIENCE: Duration = Duration::from_secs(30);

pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from(".."))
}

pub fn crate_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A prefix no other test process uses.
pub fn prefix(test: &str) -> String {
    format!("iotest_{}_{test}", std::process::id())
}

/// The `sim` binary of this workspace (built by `cargo test --workspace`; with
/// `cargo test -p io-bridge` build it first: `cargo build -p sim-core --bin sim`).
pub fn sim_binary() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    // target/<profile>/deps/<test> -> target/<profile>/sim
    let dir = exe.parent().and_then(Path::parent).expect("target dir");
    let sim = dir.join("sim");
    assert!(
        sim.is_file(),
        "the solver binary {} is missing: run `cargo build -p sim-core --bin sim` (or `cargo test --workspace`)",
        sim.display()
    );
    sim
}

/// A child process with its output in files; killed when dropped.
pub struct Proc {
    pub name: String,
    child: Option<Child>,
    out: PathBuf,
    err: PathBuf,
}

impl Proc {
    pub fn spawn(name: &str, program: &Path, args: &[&str]) -> Proc {
        Proc::spawn_with(name, program, args, Stdio::null())
    }

    pub fn spawn_with(name: &str, program: &Path, args: &[&str], stdin: Stdio) -> Proc {
        let dir = std::env::temp_dir();
        let tag = format!("{}_{}_{}", std::process::id(), name, ipc::monotonic_ns());
        let out = dir.join(format!("io_{tag}.out"));
        let err = dir.join(format!("io_{tag}.err"));
        let child = Command::new(program)
            .args(args)
            .current_dir(workspace_root())
            .stdin(stdin)
            .stdout(std::fs::File::create(&out).expect("stdout file"))
            .stderr(std::fs::File::create(&err).expect("stderr file"))
            .spawn()
            .unwrap_or_else(|e| panic!("start {}: {e}", program.display()));
        Proc {
            name: name.to_owned(),
            child: Some(child),
            out,
            err,
        }
    }

    /// `sim solver --prefix P ARGS`.
    pub fn solver(prefix: &str, args: &[&str]) -> Proc {
        let mut a = vec!["solver", "--prefix", prefix, "--quiet"];
        a.extend_from_slice(args);
        Proc::spawn("solver", &sim_binary(), &a)
    }

    /// `io-bridge ARGS`.
    pub fn bridge(name: &str, args: &[&str]) -> Proc {
        Proc::spawn(name, Path::new(env!("CARGO_BIN_EXE_io-bridge")), args)
    }

    pub fn child_mut(&mut self) -> &mut Child {
        self.child.as_mut().expect("child")
    }

    pub fn stdout(&self) -> String {
        std::fs::read_to_string(&self.out).unwrap_or_default()
    }

    pub fn stderr(&self) -> String {
        std::fs::read_to_string(&self.err).unwrap_or_default()
    }

    pub fn assert_running(&mut self) {
        if let Some(s) = self
            .child
            .as_mut()
            .and_then(|c| c.try_wait().ok().flatten())
        {
            panic!(
                "`{}` exited early with {s}\nstdout:\n{}\nstderr:\n{}",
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

    /// Waits for the exit (SIGKILL after `PATIENCE`); returns success.
    pub fn wait(&mut self) -> bool {
        let mut child = self.child.take().expect("child already reaped");
        let end = Instant::now() + PATIENCE;
        loop {
            if let Some(s) = child.try_wait().expect("try_wait") {
                return s.success();
            }
            if Instant::now() > end {
                let _ = child.kill();
                let _ = child.wait();
                panic!(
                    "`{}` did not exit within {PATIENCE:?}\nstdout:\n{}\nstderr:\n{}",
                    self.name,
                    self.stdout(),
                    self.stderr()
                );
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    pub fn terminate(&mut self) -> bool {
        self.signal(libc::SIGTERM);
        self.wait()
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
        let _ = std::fs::remove_file(&self.out);
        let _ = std::fs::remove_file(&self.err);
    }
}

/// The test's subscribers on one instance.
pub struct Client {
    pub node: sim_ipc::iceoryx2::node::Node<Ipc>,
    pub commands: Subscriber<Ipc, CommandMsg, ()>,
    pub states: Subscriber<Ipc, StateMsg, ()>,
}

impl Client {
    pub fn new(prefix: &str) -> Client {
        let node = ipc::node("io_bridge_test").expect("node");
        let commands = ipc::subscriber(&ipc::open_command(&node, prefix).expect("command"), None)
            .expect("command subscriber");
        let states = ipc::subscriber(&ipc::open_state(&node, prefix).expect("state"), None)
            .expect("state subscriber");
        Client {
            node,
            commands,
            states,
        }
    }

    pub fn drain_commands(&self) -> Vec<CommandMsg> {
        let mut v = Vec::new();
        while let Ok(Some(c)) = self.commands.receive() {
            assert!(c.layout_matches());
            v.push(*c);
        }
        v
    }

    /// The first state satisfying `pred` within `PATIENCE`; `tick` runs every ~2 ms.
    pub fn wait_state(
        &self,
        what: &str,
        mut tick: impl FnMut(),
        mut pred: impl FnMut(&StateMsg) -> bool,
    ) -> StateMsg {
        let end = Instant::now() + PATIENCE;
        loop {
            while let Ok(Some(s)) = self.states.receive() {
                if pred(&s) {
                    return *s;
                }
            }
            assert!(Instant::now() < end, "no state {what} within {PATIENCE:?}");
            tick();
            std::thread::sleep(Duration::from_millis(2));
        }
    }
}

/// A pseudo-terminal pair made by `socat`, removed when dropped; `None` (with the reason
/// printed) when socat is not installed.
pub struct PtyPair {
    pub a: PathBuf,
    pub b: PathBuf,
    socat: Proc,
}

impl PtyPair {
    pub fn new(tag: &str) -> Option<PtyPair> {
        let Ok(socat) = which("socat") else {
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

pub fn which(program: &str) -> Result<PathBuf, ()> {
    let path = std::env::var_os("PATH").ok_or(())?;
    std::env::split_paths(&path)
        .map(|d| d.join(program))
        .find(|p| p.is_file())
        .ok_or(())
}

/// `python3 -c "import MODULES"` works; else prints why the test skips.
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

pub fn python_helper(name: &str) -> PathBuf {
    crate_dir().join("tests/python").join(name)
}

/// Prints why a test skips; under CI (`CI` set, where .ci/run installs everything) a
/// missing tool is a failure instead.
pub fn skip_or_fail(why: &str) {
    if std::env::var_os("CI").is_some() {
        panic!("{why}");
    }
    eprintln!("SKIP: {why}");
}

/// The `q` and `v` index of the joint the excavator's `channel` drives: the servo on that
/// channel if the model has one, else the joint of the command convention (channels 0-3:
/// slew, boom, arm, bucket), which the hydraulic valves follow.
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

/// Runs a python helper to its end; returns its stdout parsed as JSON.
pub fn run_python(script: &str, args: &[&str]) -> serde_json::Value {
    let out = Command::new("python3")
        .arg(python_helper(script))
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
