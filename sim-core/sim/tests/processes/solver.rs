//! The solver process (`sim solver`) with a client in this test process, over real iceoryx2
//! shared memory: commands move the machine, the watchdog, bad numbers, faults, shutdown.

use crate::SIM;
use sim_ipc::{self as ipc, FaultCode, SafetyState};
use sim_testkit::process::*;
use std::time::{Duration, Instant};

#[test]
fn a_servo_command_moves_its_joint_in_the_published_state() {
    let prefix = prefix("moves");
    let (boom, _) = driven_coordinate(1);
    let mut client = Client::new(&prefix);
    let mut solver = Proc::solver(SIM, &prefix, &["--watchdog-ms", "300"]);
    let first = client.wait_state("from the solver", || solver.assert_running(), |_| true);
    assert!(first.nq as usize > boom && first.body_count >= 2);
    let q0 = first.q[boom];

    // Boom up at half speed, sent at 100 Hz until the boom has moved 0.05 rad.
    let moved = client.send_until(
        "with the boom moved",
        &[(1, 0.5)],
        0.8,
        || solver.assert_running(),
        |s| (s.q[boom] - q0).abs() > 0.05 && s.last_command_seq > 0,
    );
    assert_eq!(
        SafetyState::from_u32(moved.safety_state),
        Some(SafetyState::Ok)
    );
    assert_eq!(moved.command_source, ipc::CommandSource::Test as u32);
    assert!(moved.commands_received > 0);
    drop(client);
    assert!(solver.terminate().success(), "{}", solver.stderr());
}

#[test]
fn watchdog_puts_the_valves_to_neutral_when_commands_stop() {
    let prefix = prefix("watchdog");
    let (_, slew) = driven_coordinate(0);
    let mut client = Client::new(&prefix);
    let mut solver = Proc::solver(SIM, &prefix, &["--watchdog-ms", "200"]);
    let first = client.wait_state("from the solver", || solver.assert_running(), |_| true);
    assert_eq!(
        SafetyState::from_u32(first.safety_state),
        Some(SafetyState::WatchdogNeutral),
        "neutral before the first command"
    );
    assert_eq!(first.watchdog_trips, 0);

    // Slew at 0.8 until it turns, commands every 10 ms.
    let turning = client.send_until(
        "with the slew turning",
        &[(0, 0.8)],
        0.8,
        || solver.assert_running(),
        |s| s.safety_state == SafetyState::Ok as u32 && s.v[slew].abs() > 0.2,
    );
    assert!(turning.last_command_seq > 0);

    // Silence: the watchdog trips once, and with neutral valves the slew stops.
    let tripped = client.wait_state(
        "in watchdog neutral",
        || solver.assert_running(),
        |s| s.safety_state == SafetyState::WatchdogNeutral as u32,
    );
    assert_eq!(tripped.watchdog_trips, 1);
    assert!(
        tripped.stamp_ns - tripped.last_command_recv_ns >= 200_000_000,
        "tripped before the timeout"
    );
    let stopped = client.wait_state(
        "with the slew stopped",
        || solver.assert_running(),
        |s| s.v[slew].abs() < 0.02,
    );
    assert_eq!(stopped.safety_state, SafetyState::WatchdogNeutral as u32);
    assert_eq!(stopped.watchdog_trips, 1, "one trip per silence");

    // A fresh command clears it.
    let seq = client.send(&[(0, 0.0)], 0.5);
    client.wait_state(
        "ok again",
        || solver.assert_running(),
        |s| s.last_command_seq == seq && s.safety_state == SafetyState::Ok as u32,
    );
    assert!(solver.terminate().success(), "{}", solver.stderr());
}

#[test]
fn nan_inf_and_huge_commands_are_counted_and_the_state_stays_finite() {
    let prefix = prefix("badcmd");
    let mut client = Client::new(&prefix);
    let mut solver = Proc::solver(SIM, &prefix, &[]);
    client.wait_state("from the solver", || solver.assert_running(), |_| true);
    let bad = [
        (0, f64::NAN),
        (1, f64::INFINITY),
        (2, f64::NEG_INFINITY),
        (3, 1e300),
        (4, -7.0),
    ];
    // Each command carries 3 non-finite channels, 2 out of range and a NaN throttle.
    let seq = client.send(&bad, f64::NAN);
    let s = client.wait_state(
        "that took the bad command",
        || solver.assert_running(),
        |s| s.last_command_seq == seq,
    );
    assert_eq!((s.commands_nonfinite, s.commands_clamped), (4, 2));
    let seq = client.send(&bad, 1e9);
    let s = client.wait_state(
        "that took the second bad command",
        || solver.assert_running(),
        |s| s.last_command_seq == seq,
    );
    assert_eq!((s.commands_nonfinite, s.commands_clamped), (7, 5));
    // Held for half a second of steps: still finite (wait_state checks every state), not
    // faulted, and the values were counted once per message, not per step.
    let later = client.wait_state(
        "500 steps later",
        || solver.assert_running(),
        |x| x.step_count > s.step_count + 500,
    );
    assert_ne!(later.safety_state, SafetyState::Faulted as u32);
    assert_eq!((later.commands_nonfinite, later.commands_clamped), (7, 5));
    let d = client.wait_diagnostics("with the counts", || {}, |d| d.commands_nonfinite == 7);
    assert_eq!(d.commands_clamped, 5);
    assert!(solver.terminate().success(), "{}", solver.stderr());
}

#[test]
fn sigterm_stops_the_solver_cleanly_and_its_services_go() {
    let prefix = prefix("sigterm");
    let mut solver = Proc::solver(SIM, &prefix, &[]);
    {
        let client = Client::new(&prefix);
        client.wait_state("from the solver", || solver.assert_running(), |_| true);
        // The control service is up too.
        let r = client.control(&ipc::ControlRequest::of(ipc::ControlKind::Ping));
        assert_eq!(r.status, ipc::ControlStatus::Ok as u32);
        let status = solver.terminate();
        assert!(status.success(), "{status}: {}", solver.stderr());
        let out = solver.stdout();
        assert!(out.contains("stopped by SIGTERM"), "{out}");
        // The solver's ports are gone from the services this client still holds.
        let state = ipc::open_state(&client.node, &prefix).unwrap();
        use sim_ipc::iceoryx2::prelude::PortFactory as _;
        assert_eq!(state.dynamic_config().number_of_publishers(), 0);
    }
    // With the client gone too, nothing of this instance is left.
    assert_eq!(ipc::list_services(&prefix).unwrap(), Vec::<String>::new());
}

/// A light body on a spring far too stiff for h = 1 ms: the explicit step diverges.
const UNSTABLE: &str = r#"<machine name="unstable">
  <body name="bob"><inertial mass="0.01" com="0 0 -0.5" inertia="1e-4 1e-4 1e-4"/>
    <marker name="end" xyz="0 0 -0.5"/></body>
  <joint name="swing" type="revolute" parent="world" child="bob" axis="0 1 0" q0="0.1"/>
  <environment><marker name="anchor" xyz="0.5 0 -0.5"/></environment>
  <spring_damper name="too_stiff" a="world.anchor" b="bob.end" stiffness="1e9" rest_length="0.3"/>
</machine>"#;

#[test]
fn a_numerical_blow_up_is_published_as_faulted_never_as_nan_and_named() {
    let prefix = prefix("fault");
    let dir = std::env::temp_dir().join(format!("{prefix}_model"));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("machine.xml");
    std::fs::write(&file, UNSTABLE).unwrap();
    let client = Client::new(&prefix);
    let path = file.display().to_string();
    let mut solver = Proc::solver(SIM, &prefix, &["--model", &path]);
    // wait_state checks that every state it sees is finite.
    let f = client.wait_state(
        "faulted",
        || solver.assert_running(),
        |s| s.safety_state == SafetyState::Faulted as u32,
    );
    assert!(
        [
            FaultCode::Runaway as u32,
            FaultCode::NonFiniteVelocity as u32,
            FaultCode::NonFinitePosition as u32,
            FaultCode::NonFiniteAcceleration as u32
        ]
        .contains(&f.fault_code),
        "{}",
        f.fault_code
    );
    // The state is frozen at the last finite values.
    let later = client.wait_state(
        "100 states later",
        || solver.assert_running(),
        |s| s.seq > f.seq + 100,
    );
    assert_eq!(later.q[..later.nq as usize], f.q[..f.nq as usize]);
    // The diagnostic names the joint, on stderr and in the control answer.
    let end = Instant::now() + PATIENCE;
    while !solver.stderr().contains("joint 'swing'") {
        assert!(Instant::now() < end, "stderr: {}", solver.stderr());
        std::thread::sleep(Duration::from_millis(20));
    }
    let r = client.control(&ipc::ControlRequest::of(ipc::ControlKind::Ping));
    let msg = ipc::decode_str(&r.message).unwrap().to_owned();
    assert!(msg.contains("FAULTED") && msg.contains("swing"), "{msg}");
    // A reset clears it (paused first: this model faults again in its first step).
    for kind in [ipc::ControlKind::Pause, ipc::ControlKind::Reset] {
        let r = client.control(&ipc::ControlRequest::of(kind));
        assert_eq!(r.status, ipc::ControlStatus::Ok as u32, "{kind:?}");
    }
    client.wait_state(
        "reset",
        || solver.assert_running(),
        |s| s.safety_state == SafetyState::Paused as u32 && s.fault_code == 0,
    );
    assert!(solver.terminate().success(), "{}", solver.stderr());
    let _ = std::fs::remove_dir_all(&dir);
}
