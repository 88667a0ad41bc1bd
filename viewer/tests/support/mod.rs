//! Helpers for the viewer's process tests: an Xvfb display of the test's own, the real `sim`
//! and `viewer` binaries as child processes (killed when dropped), a test client on the
//! solver's services, PNG reading and the camera projection written out independently of
//! three-d.
//!
//! A machine without Xvfb skips the tests that need a display and says why. Timeouts only
//! bound waits; no test asserts how long something took.

#![allow(dead_code)]

use sim_ipc::iceoryx2;
use sim_ipc::{self as ipc, CommandMsg, CommandSource, DiagnosticsMsg, Ipc, Message, StateMsg};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Generous bound for anything to happen.
pub const PATIENCE: Duration = Duration::from_secs(60);

pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from(".."))
}

/// A prefix no other test (or test process) uses.
pub fn prefix(test: &str) -> String {
    format!("vtest_{}_{test}", std::process::id())
}

/// A scratch file path of this test process.
pub fn temp_file(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("viewer_test_{}_{name}", std::process::id()))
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
        // Displays 50..150, starting from one derived from the pid so parallel tests and
        // test binaries do not collide.
        let base = 50 + (std::process::id() % 50) as u32;
        for k in 0..100 {
            let n = base + (k * 7) % 100;
            let lock = PathBuf::from(format!("/tmp/.X{n}-lock"));
            let sock = PathBuf::from(format!("/tmp/.X11-unix/X{n}"));
            if lock.exists() || sock.exists() {
                continue;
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
                if sock.exists() {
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

/// The `sim` binary beside the viewer's; built once (same cargo, profile and target
/// folder) if this test run did not build it.
pub fn sim_binary() -> PathBuf {
    static BUILT: Mutex<bool> = Mutex::new(false);
    let viewer = PathBuf::from(env!("CARGO_BIN_EXE_viewer"));
    let dir = viewer.parent().expect("viewer binary folder").to_path_buf();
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
            "sim-core".to_owned(),
            "--bin".to_owned(),
            "sim".to_owned(),
        ];
        match dir.file_name().and_then(|n| n.to_str()) {
            Some("release") => args.push("--release".to_owned()),
            Some("debug") | None => {}
            Some(other) => args.extend(["--profile".to_owned(), other.to_owned()]),
        }
        let status = Command::new(env!("CARGO"))
            .args(&args)
            .status()
            .expect("run cargo to build sim");
        assert!(status.success(), "building sim failed: {status}");
        *built = true;
    }
    assert!(sim.is_file(), "no sim binary at {}", sim.display());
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
    pub fn spawn(name: &str, exe: &Path, args: &[&str], display: Option<&str>) -> Proc {
        let tag = format!("{}_{}_{}", std::process::id(), name, ipc::monotonic_ns());
        let out = std::env::temp_dir().join(format!("vt_{tag}.out"));
        let err = std::env::temp_dir().join(format!("vt_{tag}.err"));
        let mut cmd = Command::new(exe);
        cmd.args(args)
            .current_dir(workspace_root())
            .stdin(Stdio::null())
            .stdout(std::fs::File::create(&out).expect("stdout file"))
            .stderr(std::fs::File::create(&err).expect("stderr file"));
        match display {
            Some(d) => {
                cmd.env("DISPLAY", d).env_remove("WAYLAND_DISPLAY");
            }
            None => {
                cmd.env_remove("DISPLAY").env_remove("WAYLAND_DISPLAY");
            }
        }
        let child = cmd.spawn().expect("start the process");
        Proc {
            name: name.to_owned(),
            child: Some(child),
            out,
            err,
        }
    }

    /// `sim solver --prefix P ARGS...`.
    pub fn solver(prefix: &str, args: &[&str]) -> Proc {
        let mut a = vec!["solver", "--prefix", prefix];
        a.extend_from_slice(args);
        Proc::spawn("solver", &sim_binary(), &a, None)
    }

    /// `viewer --prefix P ARGS...` on `display`.
    pub fn viewer(prefix: &str, args: &[&str], display: &str) -> Proc {
        let mut a = vec!["--prefix", prefix];
        a.extend_from_slice(args);
        Proc::spawn(
            "viewer",
            Path::new(env!("CARGO_BIN_EXE_viewer")),
            &a,
            Some(display),
        )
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

    pub fn output(&self) -> String {
        format!("stdout:\n{}\nstderr:\n{}", self.stdout(), self.stderr())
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

    /// SIGKILL and reap.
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

type Sub<T> = iceoryx2::port::subscriber::Subscriber<Ipc, T, ()>;
type Pub<T> = iceoryx2::port::publisher::Publisher<Ipc, T, ()>;

/// The test's own ports on one solver's services.
pub struct Client {
    pub node: iceoryx2::node::Node<Ipc>,
    pub states: Sub<StateMsg>,
    pub diagnostics: Sub<DiagnosticsMsg>,
    pub commands: Pub<CommandMsg>,
    seq: u64,
}

impl Client {
    pub fn new(prefix: &str) -> Client {
        let node = ipc::node("viewer_test").expect("node");
        let states = ipc::subscriber(&ipc::open_state(&node, prefix).expect("state"), None)
            .expect("state subscriber");
        let diagnostics = ipc::subscriber(
            &ipc::open_diagnostics(&node, prefix).expect("diagnostics"),
            None,
        )
        .expect("diagnostics subscriber");
        let commands = ipc::publisher(&ipc::open_command(&node, prefix).expect("command"))
            .expect("command publisher");
        Client {
            node,
            states,
            diagnostics,
            commands,
            seq: 0,
        }
    }

    /// Publishes `channels` as the next command.
    pub fn send(&mut self, channels: &[(usize, f64)]) {
        let mut c = CommandMsg::new();
        self.seq += 1;
        c.seq = self.seq;
        c.source = CommandSource::Test as u32;
        c.throttle = 0.8;
        for &(i, v) in channels {
            c.channels[i] = v;
        }
        c.send_time_ns = ipc::monotonic_ns();
        ipc::publish(&self.commands, &c).expect("publish command");
    }

    /// The first state satisfying `pred`; `tick` runs every ~2 ms.
    pub fn wait_state(
        &self,
        what: &str,
        mut tick: impl FnMut(),
        mut pred: impl FnMut(&StateMsg) -> bool,
    ) -> StateMsg {
        let end = Instant::now() + PATIENCE;
        loop {
            while let Some(s) = self.states.receive().expect("receive state") {
                if s.layout_matches() && pred(&s) {
                    return *s;
                }
            }
            assert!(Instant::now() < end, "no state {what} within {PATIENCE:?}");
            tick();
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    /// The newest state after draining the queue (waiting for one if it is empty).
    pub fn newest_state(&self, tick: impl FnMut()) -> StateMsg {
        let mut last = None;
        while let Some(s) = self.states.receive().expect("receive state") {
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
                if d.layout_matches() && pred(&d) {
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
}

/// A decoded PNG as RGB rows, top row first.
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<u8>,
}

impl Image {
    pub fn read(path: &Path) -> Image {
        let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let decoder = png::Decoder::new(std::io::BufReader::new(file));
        let mut reader = decoder.read_info().expect("png header");
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).expect("png frame");
        assert_eq!(info.bit_depth, png::BitDepth::Eight);
        let channels = match info.color_type {
            png::ColorType::Rgb => 3,
            png::ColorType::Rgba => 4,
            other => panic!("unexpected PNG colour type {other:?}"),
        };
        let rgb = buf[..info.buffer_size()]
            .chunks_exact(channels)
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect();
        Image {
            width: info.width,
            height: info.height,
            rgb,
        }
    }

    pub fn pixel(&self, x: u32, y: u32) -> [u8; 3] {
        let i = 3 * (y * self.width + x) as usize;
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }

    /// Pixels within `tol` per channel of `c`: count and centroid (x right, y down).
    pub fn region(&self, c: [u8; 3], tol: u8) -> (usize, f64, f64) {
        let (mut n, mut sx, mut sy) = (0usize, 0.0, 0.0);
        for y in 0..self.height {
            for x in 0..self.width {
                let p = self.pixel(x, y);
                if p.iter().zip(c).all(|(a, b)| a.abs_diff(b) <= tol) {
                    n += 1;
                    sx += x as f64;
                    sy += y as f64;
                }
            }
        }
        if n == 0 {
            (0, f64::NAN, f64::NAN)
        } else {
            (n, sx / n as f64, sy / n as f64)
        }
    }

    /// Distinct colours (a blank or single-colour image has one or two).
    pub fn distinct_colours(&self) -> usize {
        let mut set = std::collections::HashSet::new();
        for p in self.rgb.chunks_exact(3) {
            set.insert([p[0], p[1], p[2]]);
        }
        set.len()
    }
}

/// Where a world point lands in a `w`×`h` image of a perspective camera at `eye` looking at
/// `target` with z up and a vertical field of view of `fov_y_deg` (OpenGL conventions:
/// right-handed look-at, symmetric frustum), in pixels from the top left. Written out here,
/// not taken from three-d, so the test checks the renderer rather than repeating it.
pub fn project(
    p: [f64; 3],
    eye: [f64; 3],
    target: [f64; 3],
    fov_y_deg: f64,
    w: u32,
    h: u32,
) -> Option<(f64, f64)> {
    use nalgebra::Vector3;
    let e = Vector3::from(eye);
    let f = (Vector3::from(target) - e).normalize();
    let r = f.cross(&Vector3::z()).normalize();
    let u = r.cross(&f);
    let d = Vector3::from(p) - e;
    let (x, y, z) = (d.dot(&r), d.dot(&u), d.dot(&f));
    if z <= 0.0 {
        return None;
    }
    let t = (fov_y_deg.to_radians() / 2.0).tan();
    let aspect = w as f64 / h as f64;
    let ndc_x = x / (z * t * aspect);
    let ndc_y = y / (z * t);
    Some((
        (ndc_x + 1.0) / 2.0 * w as f64,
        (1.0 - ndc_y) / 2.0 * h as f64,
    ))
}
