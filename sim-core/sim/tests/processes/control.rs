//! The control service of a running solver: ping, pause and resume, reset, select variants
//! and load a model without restarting the process, set the rate, and bad requests.

use crate::SIM;
use sim_ipc::{self as ipc, ControlKind, ControlRequest, ControlStatus, SafetyState, decode_str};
use sim_testkit::process::*;

fn answer(client: &Client, req: &ControlRequest) -> (ControlStatus, String) {
    let r = client.control(req);
    assert_eq!(r.request_kind, req.kind);
    let status = ControlStatus::from_u32(r.status).expect("known status");
    (status, decode_str(&r.message).unwrap_or("?").to_owned())
}

#[test]
fn pause_resume_reset_variants_model_and_rate_are_served_without_a_restart() {
    let prefix = prefix("control");
    let client = Client::new(&prefix);
    let mut solver = Proc::solver(SIM, &prefix, &[]);
    let pid = solver.pid();
    client.wait_state(
        "from the solver",
        || solver.assert_running(),
        |s| s.step_count > 100,
    );

    let (st, msg) = answer(&client, &ControlRequest::of(ControlKind::Ping));
    assert_eq!(st, ControlStatus::Ok);
    assert!(msg.starts_with("excavator"), "{msg}");

    // Pause: states keep coming, time stands still.
    assert_eq!(
        answer(&client, &ControlRequest::of(ControlKind::Pause)).0,
        ControlStatus::Ok
    );
    let p = client.wait_state(
        "paused",
        || solver.assert_running(),
        |s| s.safety_state == SafetyState::Paused as u32,
    );
    let q = client.wait_state(
        "paused, 50 states later",
        || solver.assert_running(),
        |s| s.seq > p.seq + 50,
    );
    assert_eq!(q.sim_time, p.sim_time);
    assert_eq!(q.safety_state, SafetyState::Paused as u32);
    assert_eq!(
        answer(&client, &ControlRequest::of(ControlKind::Resume)).0,
        ControlStatus::Ok
    );
    let r = client.wait_state(
        "running again",
        || solver.assert_running(),
        |s| s.sim_time > p.sim_time + 0.05,
    );

    // Reset: back to step 0 of the same model.
    assert_eq!(
        answer(&client, &ControlRequest::of(ControlKind::Reset)).0,
        ControlStatus::Ok
    );
    client.wait_state(
        "reset",
        || solver.assert_running(),
        |s| s.step_count < r.step_count / 2,
    );

    // Another bucket, built off the real-time thread and swapped in.
    let req = ControlRequest::select_variants(&[("bucket", "large")]).unwrap();
    let (st, msg) = answer(&client, &req);
    assert_eq!(st, ControlStatus::Ok, "{msg}");
    assert!(msg.contains("bucket=large"), "{msg}");
    let (_, msg) = answer(&client, &ControlRequest::of(ControlKind::Ping));
    assert!(msg.contains("t="), "{msg}");
    let req = ControlRequest::select_variants(&[("bucket", "golden")]).unwrap();
    let (st, msg) = answer(&client, &req);
    assert_eq!(st, ControlStatus::Failed);
    assert!(msg.contains("golden"), "{msg}");

    // Another model file.
    let path = workspace_root().join("models/excavator");
    let req = ControlRequest::load_model(&path.display().to_string()).unwrap();
    let (st, msg) = answer(&client, &req);
    assert_eq!(st, ControlStatus::Ok, "{msg}");
    assert!(msg.contains("bucket=medium"), "{msg}");
    let req = ControlRequest::load_model("/nonexistent/machine").unwrap();
    assert_eq!(answer(&client, &req).0, ControlStatus::Failed);

    // Rate.
    assert_eq!(
        answer(&client, &ControlRequest::set_rate(500.0)).0,
        ControlStatus::Ok
    );
    client.wait_diagnostics(
        "at 500 Hz",
        || solver.assert_running(),
        |d| d.period_ns == 2_000_000,
    );
    assert_eq!(
        answer(&client, &ControlRequest::set_rate(1000.0)).0,
        ControlStatus::Ok
    );

    // Still the same process, still stepping.
    assert_eq!(solver.pid(), pid);
    let last = client.wait_state(
        "after all that",
        || solver.assert_running(),
        |s| s.step_count > 50,
    );
    assert_ne!(last.safety_state, SafetyState::Faulted as u32);
    assert!(solver.terminate().success(), "{}", solver.stderr());
}

#[test]
fn malformed_control_requests_are_rejected_and_counted() {
    let prefix = prefix("badctl");
    let client = Client::new(&prefix);
    let mut solver = Proc::solver(SIM, &prefix, &[]);
    client.wait_state("from the solver", || solver.assert_running(), |_| true);
    assert_eq!(
        answer(&client, &ControlRequest::set_rate(f64::NAN)).0,
        ControlStatus::Invalid
    );
    assert_eq!(
        answer(&client, &ControlRequest::set_rate(1e9)).0,
        ControlStatus::Invalid
    );
    let mut unknown = ControlRequest::of(ControlKind::Ping);
    unknown.kind = 99;
    assert_eq!(answer(&client, &unknown).0, ControlStatus::Invalid);
    let mut empty = ControlRequest::of(ControlKind::SelectVariants);
    empty.variant_count = 0;
    assert_eq!(answer(&client, &empty).0, ControlStatus::Invalid);
    let mut bad_utf8 = ControlRequest::of(ControlKind::LoadModel);
    bad_utf8.path[0] = 0xff;
    assert_eq!(answer(&client, &bad_utf8).0, ControlStatus::Invalid);
    let mut old = ControlRequest::of(ControlKind::Reset);
    old.layout_version = 0;
    assert_eq!(answer(&client, &old).0, ControlStatus::VersionMismatch);
    let d = client.wait_diagnostics(
        "with the rejections",
        || solver.assert_running(),
        |d| d.control_rejected >= 5,
    );
    assert_eq!(d.control_rejected, 5);
    let _ = ipc::DEFAULT_PREFIX;
    assert!(solver.terminate().success(), "{}", solver.stderr());
}

/// `sim ctl ARGS --prefix P` as a process: (exit code, stdout + stderr).
fn ctl(prefix: &str, args: &[&str]) -> (Option<i32>, String) {
    let mut a = vec!["ctl"];
    a.extend_from_slice(args);
    a.extend_from_slice(&["--prefix", prefix]);
    let o = run(SIM, &a);
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    (o.status.code(), text)
}

#[test]
fn sim_ctl_pauses_resumes_resets_and_pings_a_running_solver() {
    let prefix = prefix("ctl_cli");
    let client = Client::new(&prefix);
    let mut solver = Proc::solver(SIM, &prefix, &[]);
    client.wait_state(
        "from the solver",
        || solver.assert_running(),
        |s| s.sim_time > 0.5,
    );

    let (code, text) = ctl(&prefix, &["ping"]);
    assert_eq!(code, Some(0), "{text}");
    assert!(text.contains("ok") && text.contains("excavator"), "{text}");

    // Pause: the time stops while states keep coming.
    let (code, text) = ctl(&prefix, &["pause"]);
    assert_eq!(code, Some(0), "{text}");
    let p = client.wait_state(
        "paused",
        || solver.assert_running(),
        |s| s.safety_state == SafetyState::Paused as u32,
    );
    let q = client.wait_state(
        "paused, 50 states later",
        || solver.assert_running(),
        |s| s.seq > p.seq + 50,
    );
    assert_eq!(q.sim_time, p.sim_time, "the time moved while paused");

    let (code, text) = ctl(&prefix, &["resume"]);
    assert_eq!(code, Some(0), "{text}");
    let r = client.wait_state(
        "running again",
        || solver.assert_running(),
        |s| s.sim_time > p.sim_time + 0.2,
    );

    // Reset: the time comes back near zero.
    let (code, text) = ctl(&prefix, &["reset"]);
    assert_eq!(code, Some(0), "{text}");
    let z = client.wait_state("reset", || solver.assert_running(), |s| s.sim_time < 0.1);
    assert!(z.sim_time < r.sim_time, "{} !< {}", z.sim_time, r.sim_time);

    // A rate outside the range is a usage error; a variant the solver's model lacks is the
    // solver's refusal (exit 1, its message).
    let (code, text) = ctl(&prefix, &["rate", "0"]);
    assert_eq!(code, Some(2), "{text}");
    let (code, text) = ctl(&prefix, &["variant", "bucket=golden"]);
    assert_eq!(code, Some(1), "{text}");
    assert!(text.contains("golden"), "{text}");
    assert!(solver.terminate().success(), "{}", solver.stderr());
}

/// Malfunctions through the control service (issue 21 item 2): injected by name, seen in
/// the state (`malfunctions` bits, `malfunction_events`, the physical effect), refused for
/// an unknown target, cleared one by one and all at once, and by a reset.
#[test]
fn malfunctions_are_injected_seen_in_the_state_and_cleared_through_the_control_service() {
    use sim_ipc::MalfunctionKind as K;
    let prefix = prefix("control_faults");
    let mut client = Client::new(&prefix);
    let path = workspace_root()
        .join("benches/models/excavator_hydraulic")
        .to_string_lossy()
        .into_owned();
    let mut solver = Proc::solver(SIM, &prefix, &["--model", &path]);
    // Throttle up and hold the boom; 1.5 s to settle.
    let s0 = client.send_until(
        "settled",
        &[],
        0.9,
        || solver.assert_running(),
        |s| s.sim_time > 1.5,
    );
    // The boom piston line: net index from the answer's name (boom_a).
    let burst = ControlRequest::fault_on(K::HoseBurst, "boom_a", 2.07e-7, false).unwrap();
    let (st, msg) = answer(&client, &burst);
    assert_eq!(st, ControlStatus::Ok, "{msg}");
    assert!(msg.contains("hose_burst on boom_a"), "{msg}");
    let bit = |k: K| 1u32 << (k as u32);
    let s1 = client.send_until(
        "burst in force",
        &[],
        0.9,
        || solver.assert_running(),
        |s| s.malfunctions & bit(K::HoseBurst) != 0,
    );
    assert_eq!(s1.malfunction_events, 1);
    // The boom sinks: its cylinder strokes shorten by ~20 mm/s (tests/hydraulics/faults.rs).
    let s2 = client.send_until(
        "boom sinking",
        &[],
        0.9,
        || solver.assert_running(),
        |s| s.sim_time > s1.sim_time + 0.5,
    );
    let sunk = s1.cylinder_stroke[0] - s2.cylinder_stroke[0];
    assert!(
        sunk > 5e-3,
        "boom sank {sunk} m in 0.5 s (before: {:?})",
        s0.cylinder_stroke[0]
    );

    // Unknown target and kind: Invalid, nothing changes.
    let bad = ControlRequest::fault_on(K::SpoolStuck, "valve_nowhere", 0.0, false).unwrap();
    let (st, msg) = answer(&client, &bad);
    assert_eq!(st, ControlStatus::Invalid);
    assert!(msg.contains("valve_nowhere"), "{msg}");
    let mut unknown = ControlRequest::inject_fault(K::SpoolStuck, 0, 0.0);
    unknown.fault = 77;
    assert_eq!(answer(&client, &unknown).0, ControlStatus::Invalid);
    let bad_value = ControlRequest::fault_on(K::EngineDerate, "", 3.0, false).unwrap();
    assert_eq!(answer(&client, &bad_value).0, ControlStatus::Invalid);

    // A frozen sensor: the published boom stroke stops while the boom keeps sinking.
    let freeze = ControlRequest::fault_on(K::SensorFrozen, "boom_cyl_left", 0.0, false).unwrap();
    assert_eq!(answer(&client, &freeze).0, ControlStatus::Ok);
    let f1 = client.send_until(
        "sensor frozen",
        &[],
        0.9,
        || solver.assert_running(),
        |s| s.malfunctions & bit(K::SensorFrozen) != 0,
    );
    let f2 = client.send_until(
        "0.3 s later",
        &[],
        0.9,
        || solver.assert_running(),
        |s| s.sim_time > f1.sim_time + 0.3,
    );
    assert_eq!(
        f2.cylinder_stroke[0], f1.cylinder_stroke[0],
        "frozen reading"
    );
    assert!(
        f1.cylinder_stroke[1] - f2.cylinder_stroke[1] > 3e-3,
        "the right boom cylinder (not frozen) still sinks"
    );

    // Clear the burst by name; then everything at once.
    let clear = ControlRequest::fault_on(K::HoseBurst, "boom_a", 0.0, true).unwrap();
    let (st, msg) = answer(&client, &clear);
    assert_eq!(st, ControlStatus::Ok, "{msg}");
    client.send_until(
        "burst cleared",
        &[],
        0.9,
        || solver.assert_running(),
        |s| s.malfunctions == bit(K::SensorFrozen),
    );
    assert_eq!(
        answer(&client, &ControlRequest::clear_fault(None, 0)).0,
        ControlStatus::Ok
    );
    let done = client.send_until(
        "all cleared",
        &[],
        0.9,
        || solver.assert_running(),
        |s| s.malfunctions == 0,
    );
    assert_eq!(
        done.malfunction_events, 4,
        "burst, freeze, clear, clear all"
    );

    // A lost channel, then a reset clears it.
    let lost = ControlRequest::inject_fault(K::ChannelLost, 1, 0.0);
    assert_eq!(answer(&client, &lost).0, ControlStatus::Ok);
    client.send_until(
        "channel lost",
        &[],
        0.9,
        || solver.assert_running(),
        |s| s.malfunctions == bit(K::ChannelLost),
    );
    assert_eq!(
        answer(&client, &ControlRequest::of(ControlKind::Reset)).0,
        ControlStatus::Ok
    );
    client.send_until(
        "reset clears it",
        &[],
        0.9,
        || solver.assert_running(),
        |s| s.malfunctions == 0 && s.step_count < 100,
    );
    solver.terminate();
}

#[test]
fn sim_ctl_injects_and_clears_malfunctions_by_name() {
    let prefix = prefix("ctl_faults");
    let client = Client::new(&prefix);
    let mut solver = Proc::solver(SIM, &prefix, &[]);
    client.wait_state(
        "from the solver",
        || solver.assert_running(),
        |s| s.sim_time > 0.2,
    );
    let (code, text) = ctl(&prefix, &["fault", "hose_burst", "boom_a", "2.07e-7"]);
    assert_eq!(code, Some(0), "{text}");
    assert!(text.contains("injected hose_burst on boom_a"), "{text}");
    let (code, text) = ctl(&prefix, &["fault", "engine_derate", "-", "0.5"]);
    assert_eq!(code, Some(0), "{text}");
    let both = (1 << 1) | (1 << 4);
    client.wait_state(
        "burst and derate in force",
        || solver.assert_running(),
        |s| s.malfunctions == both,
    );
    // A misspelt kind is a usage error; an unknown target the solver's refusal.
    let (code, text) = ctl(&prefix, &["fault", "hose_brust", "boom_a"]);
    assert_eq!(code, Some(2), "{text}");
    assert!(text.contains("unknown malfunction 'hose_brust'"), "{text}");
    let (code, text) = ctl(&prefix, &["fault", "spool_stuck", "valve_nowhere"]);
    assert_eq!(code, Some(1), "{text}");
    assert!(
        text.contains("Invalid") && text.contains("valve_nowhere"),
        "{text}"
    );
    let (code, text) = ctl(&prefix, &["clear", "hose_burst", "boom_a"]);
    assert_eq!(code, Some(0), "{text}");
    client.wait_state(
        "burst cleared",
        || solver.assert_running(),
        |s| s.malfunctions == 1 << 4,
    );
    let (code, text) = ctl(&prefix, &["clear", "all"]);
    assert_eq!(code, Some(0), "{text}");
    let s = client.wait_state(
        "all cleared",
        || solver.assert_running(),
        |s| s.malfunctions == 0,
    );
    assert_eq!(s.malfunction_events, 4);
    assert!(solver.terminate().success(), "{}", solver.stderr());
}
