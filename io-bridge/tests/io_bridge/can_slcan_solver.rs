//! The whole CAN path with independent software on the other end: python-can's slcan
//! interface on one end of a `socat` pty pair sends cantools-encoded valve commands from
//! our DBC; `io-bridge can --slcan` on the other end publishes them to the real solver
//! process; the solver's published state shows the boom moving; the bridge's estimated
//! flow comes back over the same line and cantools decodes it.

use crate::support::*;
use sim_ipc::{CommandSource, SafetyState};

#[test]
fn a_can_valve_command_over_slcan_moves_the_boom_in_the_solver_and_flow_comes_back() {
    if !python_has("can, cantools, serial") {
        return;
    }
    let Some(pty) = PtyPair::new("solver") else {
        return;
    };
    let prefix = prefix("slcan");
    let (boom_q, boom_v) = driven_coordinate(1);
    let client = Observer::new(&prefix);
    let mut solver = spawn_solver(&prefix, &["--watchdog-ms", "300"]);
    let first = client.wait_state("from the solver", || solver.assert_running(), |_| true);
    let q0 = first.q[boom_q];
    let mut bridge = spawn_bridge(
        "can",
        &[
            "can",
            "--slcan",
            pty.a.to_str().expect("path"),
            "--prefix",
            &prefix,
            "--valve",
            "1=1",
            "--timeout-ms",
            "300",
            "--status-s",
            "1",
        ],
    );
    // The python peer runs in the background: 60 % extend on valve 1 every 100 ms for 6 s.
    let peer = std::process::Command::new("python3")
        .arg(python_script("can_peer.py"))
        .args([
            "slcan",
            pty.b.to_str().expect("path"),
            "--seconds",
            "6",
            "--flow",
            "60",
        ])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("python peer");
    let moved = client.wait_state(
        "with the boom raised by the CAN command",
        || {
            solver.assert_running();
            bridge.assert_running();
        },
        |s| s.command_source == CommandSource::Can as u32 && s.q[boom_q] - q0 > 0.05,
    );
    assert_eq!(
        SafetyState::from_u32(moved.safety_state),
        Some(SafetyState::Ok)
    );
    assert!(
        moved.v[boom_v] > 0.05,
        "boom up at 60 %: v {}",
        moved.v[boom_v]
    );

    let out = peer.wait_with_output().expect("python peer");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let j: serde_json::Value = serde_json::from_str(
        String::from_utf8_lossy(&out.stdout)
            .lines()
            .last()
            .unwrap_or(""),
    )
    .expect("peer JSON");
    let fb = j["feedback"].as_array().expect("feedback");
    assert!(
        !fb.is_empty(),
        "no estimated-flow frame came back: {j}\n{}",
        bridge.stderr()
    );
    assert!(fb.iter().all(|f| f["valve"] == 1 && f["source"] == 0xF0));
    let running: Vec<_> = fb
        .iter()
        .filter(|f| f["ExtendPortEstimatedFlow"] == 60)
        .collect();
    assert!(!running.is_empty(), "no feedback at 60 %: {fb:?}");
    assert!(
        running
            .iter()
            .all(|f| f["RetractPortEstimatedFlow"] == -60 && f["ValveState"] == 1)
    );

    // The peer is gone: the valve times out to neutral and the boom stops.
    let stopped = client.wait_state(
        "with the boom stopped after the CAN silence",
        || solver.assert_running(),
        |s| s.v[boom_v].abs() < 0.01 && s.stamp_ns > moved.stamp_ns,
    );
    assert!(stopped.q[boom_q] > q0 + 0.05);
    assert!(bridge.terminate().success(), "{}", bridge.stderr());
    let summary = bridge.stdout();
    assert!(
        !summary.contains("wrong DLC 0,"),
        "the bad frames were counted: {summary}"
    );
    assert!(!summary.contains("unknown PGN 0,"), "{summary}");
    assert!(solver.terminate().success());
}
