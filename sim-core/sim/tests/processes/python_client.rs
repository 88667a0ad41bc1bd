//! A Python client (PyPI `iceoryx2` 0.10, `tests/python/sim_client.py`) subscribes to the
//! state of a running solver, decodes it with ctypes structures built from
//! `docs/ipc-layout.md`, and publishes a command the solver echoes. What it decoded must
//! equal what this Rust client received for the same state.
//!
//! Skipped, with the reason printed, when `python3 -c "import iceoryx2"` fails (`.ci/run`
//! installs the package).

use crate::SIM;
use sim_ipc::StateMsg;
use sim_testkit::process::*;
use std::collections::HashMap;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn python_with_iceoryx2() -> Result<(), String> {
    match Command::new("python3")
        .args(["-c", "import iceoryx2"])
        .output()
    {
        Ok(o) if o.status.success() => Ok(()),
        Ok(o) => Err(String::from_utf8_lossy(&o.stderr).trim().to_owned()),
        Err(e) => Err(format!("python3: {e}")),
    }
}

/// The numbers after `"key": [` up to the closing bracket, flattened.
fn numbers(json: &str, key: &str) -> Vec<f64> {
    let start = json
        .find(&format!("\"{key}\": "))
        .unwrap_or_else(|| panic!("{key} missing in {json}"))
        + key.len()
        + 4;
    let mut depth = 0;
    let mut end = start;
    for (i, c) in json[start..].char_indices() {
        match c {
            '[' => depth += 1,
            ']' => {
                depth -= 1;
                if depth == 0 {
                    end = start + i + 1;
                    break;
                }
            }
            _ => {}
        }
    }
    json[start..end]
        .split(['[', ']', ','])
        .filter(|s| !s.trim().is_empty())
        .map(|s| s.trim().parse().expect("a number"))
        .collect()
}

fn integer(json: &str, key: &str) -> u64 {
    let start = json.find(&format!("\"{key}\": ")).expect(key) + key.len() + 4;
    json[start..]
        .split(|c: char| !c.is_ascii_digit())
        .next()
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("{key} in {json}"))
}

#[test]
fn a_python_client_decodes_the_state_from_the_documented_layout() {
    if let Err(why) = python_with_iceoryx2() {
        println!("SKIPPED: python3 cannot import iceoryx2 ({why}); `pip install iceoryx2==0.10.0`");
        return;
    }
    let prefix = prefix("python");
    let client = Client::new(&prefix);
    let mut solver = Proc::solver(SIM, &prefix, &[]);
    client.wait_state("from the solver", || solver.assert_running(), |_| true);

    let root = workspace_root();
    let mut py = Command::new("python3")
        .args([
            "tests/python/sim_client.py",
            "--prefix",
            &prefix,
            "--states",
            "50",
        ])
        .current_dir(&root)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start python3");
    // Keep every state this side sees, to compare with what Python decoded.
    let mut seen: HashMap<u64, StateMsg> = HashMap::new();
    let end = Instant::now() + PATIENCE * 2;
    while py.try_wait().expect("try_wait").is_none() {
        for s in client.drain() {
            seen.insert(s.seq, s);
        }
        solver.assert_running();
        assert!(Instant::now() < end, "the python client did not finish");
        std::thread::sleep(Duration::from_millis(1));
    }
    let out = py.wait_with_output().expect("python output");
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(
        out.status.success(),
        "python client failed: {}\n{stdout}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    let json = stdout.lines().last().expect("a JSON line");
    assert_eq!(integer(json, "states_checked"), 50);
    let seq = integer(json, "seq");
    let rust = seen
        .get(&seq)
        .unwrap_or_else(|| panic!("state {seq} not seen on the Rust side"));
    assert_eq!(integer(json, "body_count"), u64::from(rust.body_count));
    assert_eq!(integer(json, "nq"), u64::from(rust.nq));
    assert_eq!(integer(json, "step_count"), rust.step_count);
    assert_eq!(numbers(json, "q"), rust.q[..rust.nq as usize].to_vec());
    let nb = rust.body_count as usize;
    assert_eq!(
        numbers(json, "body_position"),
        rust.body_position[..nb].as_flattened().to_vec()
    );
    assert_eq!(
        numbers(json, "body_quaternion"),
        rust.body_quaternion[..nb].as_flattened().to_vec()
    );
    assert_eq!(
        numbers(json, "seat_specific_force"),
        rust.seat_specific_force.to_vec()
    );
    // The command Python published came back in a state.
    assert!(json.contains("\"echo\": {\"seq\""), "{json}");
    assert_eq!(
        integer(json, "last_command_send_time_ns"),
        integer(json, "command_send_time_ns")
    );
    assert!(solver.terminate().success(), "{}", solver.stderr());
}
