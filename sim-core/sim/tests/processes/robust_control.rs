//! Issue 18 ("Robustness: nothing a file, a request or a peer sends can stop the solver"),
//! findings 1-3 against a real `sim solver` process: every poisonous model of the issue is
//! sent through the control service (`LoadModel`). Each answer must be a failure naming
//! the path and the reason (and never a file's contents); after each the solver must
//! answer a ping and keep stepping the model it had (state `seq` and `step_count` go on,
//! no reset, no fault), and at the end it still loads a good model and stops on SIGTERM.

use crate::SIM;
use sim_ipc::{ControlKind, ControlRequest, ControlStatus, SafetyState, decode_str};
use sim_testkit::process::*;
use std::fs;
use std::path::{Path, PathBuf};

fn answer(client: &Client, req: &ControlRequest) -> (ControlStatus, String) {
    let r = client.control(req);
    assert_eq!(r.request_kind, req.kind);
    let status = ControlStatus::from_u32(r.status).expect("known status");
    (status, decode_str(&r.message).unwrap_or("?").to_owned())
}

/// A short temporary folder (the control answer has 128 bytes: the path must fit in it
/// with the reason).
struct TempDir(PathBuf);

impl TempDir {
    fn new() -> TempDir {
        let dir = std::env::temp_dir().join(format!("rc18-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).expect("create temp dir");
        TempDir(dir)
    }

    fn write(&self, rel: &str, text: impl AsRef<[u8]>) -> PathBuf {
        let path = self.0.join(rel);
        fs::create_dir_all(path.parent().expect("parent")).expect("create dir");
        fs::write(&path, text).expect("write file");
        path
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = fs::remove_dir_all(&self.0);
    }
}

/// A ball on a free joint over the world geometry `env`, with `solver` attributes.
fn ball(solver: &str, env: &str) -> String {
    format!(
        r#"<machine name="ball">
  <solver {solver}/>
  <environment>
{env}
    <contact>
      <material name="m" stiffness="1e5" damping="2e3" friction="coulomb" mu="0.5"/>
    </contact>
  </environment>
  <body name="ball">
    <inertial mass="1" inertia="0.004 0.004 0.004"/>
    <collision name="s" shape="sphere" radius="0.1"/>
  </body>
  <joint name="j" type="free" parent="world" child="ball" q0="0 0 0.6 1 0 0 0"/>
  <contact>
    <pair name="p" a="ball" b="world" material="m"/>
  </contact>
</machine>
"#
    )
}

const FLOOR: &str = r#"    <collision name="floor" shape="box" size="4 4 1" xyz="0 0 -0.5"/>"#;

fn mkfifo(path: &Path) {
    let st = std::process::Command::new("mkfifo")
        .arg(path)
        .status()
        .expect("run mkfifo");
    assert!(st.success(), "mkfifo {}", path.display());
}

/// One poisonous model: what to send, the path the answer must name, what it must say.
struct Poison {
    what: &'static str,
    send: PathBuf,
    names: PathBuf,
    says: &'static [&'static str],
}

fn poisons(d: &TempDir) -> Vec<Poison> {
    let h = r#"timestep="0.001""#;
    let mut v = Vec::new();
    let mut add = |what, send: PathBuf, names: PathBuf, says| {
        v.push(Poison {
            what,
            send,
            names,
            says,
        })
    };
    // Finding 1: loaded, then killed the solver.
    let f = d.write(
        "box.xml",
        ball(
            h,
            r#"    <collision name="floor" shape="box" size="1e300 1e300 1" xyz="0 0 -0.5"/>"#,
        ),
    );
    add(
        "a 1e300 m collision box",
        f.clone(),
        f,
        &["size", "out of range"][..],
    );
    let f = d.write(
        "grid.xml",
        ball(
            h,
            r#"    <terrain name="ground" nx="100000" ny="100000" dx="0.01" dy="0.01" height="0"/>"#,
        ),
    );
    add("a 100 000² terrain", f.clone(), f, &["cells"][..]);
    let max = u64::MAX;
    let f = d.write(
        "nx.xml",
        ball(
            h,
            &format!(
                r#"    <terrain name="ground" nx="{max}" ny="{max}" dx="0.01" dy="0.01" height="0"/>"#
            ),
        ),
    );
    add("nx = ny = u64::MAX", f.clone(), f, &["cells"][..]);
    let f = d.write("h.xml", ball(r#"timestep="1e-300""#, FLOOR));
    add(
        "timestep 1e-300",
        f.clone(),
        f,
        &["timestep", "out of range"][..],
    );
    // Finding 2: unbounded reads.
    for (what, dev) in [
        ("machine.xml -> /dev/zero", "/dev/zero"),
        ("machine.xml -> /dev/urandom", "/dev/urandom"),
    ] {
        let dir = d.0.join(dev.trim_start_matches("/dev/"));
        fs::create_dir_all(&dir).unwrap();
        let f = dir.join("machine.xml");
        std::os::unix::fs::symlink(dev, &f).unwrap();
        add(
            what,
            dir,
            f,
            &["character device", "not a regular file"][..],
        );
    }
    let dir = d.0.join("fifo");
    fs::create_dir_all(&dir).unwrap();
    mkfifo(&dir.join("machine.xml"));
    add(
        "machine.xml a FIFO",
        dir.clone(),
        dir.join("machine.xml"),
        &["FIFO"][..],
    );
    let dir = d.0.join("comp");
    d.write(
        "comp/machine.xml",
        "<machine name=\"c\">\n  <component name=\"arm\" path=\"arm\"/>\n</machine>\n",
    );
    fs::create_dir_all(dir.join("arm")).unwrap();
    mkfifo(&dir.join("arm/component.xml"));
    add(
        "a component file that is a FIFO",
        dir.clone(),
        dir.join("arm/component.xml"),
        &["FIFO"][..],
    );
    let dir = d.0.join("dir");
    fs::create_dir_all(dir.join("machine.xml")).unwrap();
    add(
        "machine.xml a directory",
        dir.clone(),
        dir.join("machine.xml"),
        &["directory"][..],
    );
    let f = d.0.join("nl.xml");
    {
        use std::io::Write;
        let mut w = std::io::BufWriter::new(fs::File::create(&f).unwrap());
        let chunk = vec![b'\n'; 1 << 20];
        for _ in 0..200 {
            w.write_all(&chunk).unwrap();
        }
    }
    add(
        "200 MB of newlines",
        f.clone(),
        f,
        &["larger than the limit"][..],
    );
    // Finding 3: contents in the answer.
    let f = PathBuf::from("/etc/passwd");
    add("/etc/passwd", f.clone(), f, &["not an XML file"][..]);
    let f = d.write(
        "secret.xml",
        "<machine name=\"m\">root:x:0:0:hunter2</machine>\n",
    );
    add(
        "text in an XML file",
        f.clone(),
        f,
        &["unexpected text"][..],
    );
    v
}

#[test]
fn poisonous_models_fail_to_load_and_the_solver_keeps_stepping_the_old_one() {
    let d = TempDir::new();
    let cases = poisons(&d);
    let prefix = prefix("robust18");
    let client = Client::new(&prefix);
    let mut solver = Proc::solver(SIM, &prefix, &[]);
    let pid = solver.pid();
    let mut last = client.wait_state(
        "from the solver",
        || solver.assert_running(),
        |s| s.step_count > 100,
    );
    for p in &cases {
        let req = ControlRequest::load_model(&p.send.display().to_string()).unwrap();
        let (st, msg) = answer(&client, &req);
        println!("{}: {st:?}: {msg}", p.what);
        assert_eq!(st, ControlStatus::Failed, "{}: {msg}", p.what);
        assert!(
            msg.starts_with(&p.names.display().to_string()),
            "{}: the answer does not start with {}: {msg}",
            p.what,
            p.names.display()
        );
        for s in p.says {
            assert!(
                msg.contains(s),
                "{}: the answer does not say {s:?}: {msg}",
                p.what
            );
        }
        assert!(
            !msg.contains("root:") && !msg.contains("hunter2"),
            "{}: the answer quotes the file: {msg}",
            p.what
        );
        // The solver answers and steps on with the model it had: no reset, no fault.
        let (st, ping) = answer(&client, &ControlRequest::of(ControlKind::Ping));
        assert_eq!(st, ControlStatus::Ok, "after {}: {ping}", p.what);
        assert!(ping.starts_with("excavator"), "after {}: {ping}", p.what);
        let s = client.wait_state(
            &format!("after {}", p.what),
            || solver.assert_running(),
            |s| s.seq > last.seq + 20,
        );
        assert!(
            s.step_count > last.step_count,
            "after {}: the model was reset ({} -> {} steps)",
            p.what,
            last.step_count,
            s.step_count
        );
        assert_ne!(
            s.safety_state,
            SafetyState::Faulted as u32,
            "after {}",
            p.what
        );
        last = s;
    }
    // The control service still loads a good model, in the same process.
    let path = workspace_root().join("models/excavator");
    let (st, msg) = answer(
        &client,
        &ControlRequest::load_model(&path.display().to_string()).unwrap(),
    );
    assert_eq!(st, ControlStatus::Ok, "{msg}");
    assert_eq!(solver.pid(), pid);
    client.wait_state(
        "after the good model",
        || solver.assert_running(),
        |s| s.step_count > 10,
    );
    let stderr = solver.stderr();
    assert!(
        stderr.contains("cannot load") && !stderr.contains("hunter2"),
        "{stderr}"
    );
    assert!(solver.terminate().success(), "{}", solver.stderr());
}
