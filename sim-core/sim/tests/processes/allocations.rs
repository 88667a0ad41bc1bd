//! The solver thread makes no call into the system allocator once it loops: over 5 s of
//! running with a client process publishing commands, a late one connecting, state and
//! diagnostics consumers, a terrain subscriber joining and leaving, and models swapped in through the control service, the count it
//! publishes (`DiagnosticsMsg::solver_allocations`) stays 0 and its summary says 0 system
//! allocations and 0 system frees, while the pool served the one allocation iceoryx2 makes
//! per published sample. The full state snapshots (`{prefix}/snapshot`, one a second,
//! written in place on the solver thread) are on, with a subscriber that joins and leaves,
//! and every one is sent.

use crate::SIM;
use sim_ipc::{ControlKind, ControlRequest, ControlStatus};
use sim_testkit::process::*;
use std::time::{Duration, Instant};

fn number_before(text: &str, what: &str) -> Option<u64> {
    let i = text.find(what)?;
    text[..i].split_whitespace().last()?.parse().ok()
}

#[test]
fn the_solver_thread_makes_no_system_allocation_over_5_s_of_running() {
    let prefix = prefix("alloc");
    let mut client = Client::new(&prefix);
    let mut solver = Proc::solver(SIM, &prefix, &[]);
    client.wait_state("from the solver", || solver.assert_running(), |_| true);
    let mut script = Proc::script(SIM, &prefix, &["--rate", "200"]);

    let start = Instant::now();
    let mut step = 0;
    let requests = [
        ControlRequest::of(ControlKind::Ping),
        ControlRequest::of(ControlKind::Pause),
        ControlRequest::of(ControlKind::Resume),
        ControlRequest::of(ControlKind::Reset),
        ControlRequest::select_variants(&[("bucket", "large")]).unwrap(),
        ControlRequest::set_rate(800.0),
        ControlRequest::set_rate(1000.0),
    ];
    let mut late: Option<Proc> = None;
    // A terrain subscriber that comes and goes: the solver thread connects to it and drops
    // the connection while it publishes the bed.
    let mut terrain: Option<TerrainWatcher> = None;
    let mut terrain_complete = false;
    // A snapshot subscriber (what `sim record` has) from 1 s to 4 s.
    let snap_node = sim_ipc::node("sim_snapshot_test").expect("node");
    let snap_service = sim_ipc::open_snapshot(&snap_node, &prefix).expect("snapshot service");
    let mut snap_sub = None;
    let mut snapshots_received = 0;
    while start.elapsed() < Duration::from_secs(6) {
        let t = start.elapsed();
        if t > Duration::from_secs(1) && t < Duration::from_secs(4) {
            let sub = snap_sub.get_or_insert_with(|| {
                sim_ipc::snapshot_subscriber(&snap_service).expect("snapshot subscriber")
            });
            while let Ok(Some(s)) = sub.receive() {
                assert!(sim_physics::snapshot::read_header(s.payload()).is_ok());
                snapshots_received += 1;
            }
        } else {
            snap_sub = None;
        }
        solver.assert_running();
        script.assert_running();
        client.send(&[(0, 0.2)], 0.5);
        client.drain();
        if start.elapsed() > Duration::from_millis(500 * (step as u64 + 1)) && step < requests.len()
        {
            let r = client.control(&requests[step]);
            assert_eq!(
                r.status,
                ControlStatus::Ok as u32,
                "{:?}",
                requests[step].kind
            );
            step += 1;
        }
        let t = start.elapsed();
        if terrain.is_none() && !terrain_complete && t > Duration::from_secs(1) {
            terrain = Some(TerrainWatcher::new(&prefix));
        }
        if let Some(w) = terrain.as_mut() {
            w.poll();
            if w.view.complete() && t > Duration::from_secs(3) {
                terrain_complete = true;
                terrain = None;
            }
        }
        if late.is_none() && start.elapsed() > Duration::from_secs(2) {
            late = Some(Proc::script(
                SIM,
                &prefix,
                &["--set", "1=0.1", "--seconds", "1"],
            ));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    assert_eq!(step, requests.len());
    assert!(
        snapshots_received >= 1,
        "no snapshot reached the subscriber"
    );
    assert!(
        terrain_complete,
        "the terrain subscriber never had the whole bed"
    );
    let d = client.wait_diagnostics(
        "5 s into the run",
        || solver.assert_running(),
        |d| d.stamp_ns.saturating_sub(d.stats_since_ns) >= 5_000_000_000,
    );
    assert!(d.steps > 1000, "{}", d.steps);
    assert_eq!(
        d.solver_allocations, 0,
        "system allocator calls on the solver thread"
    );

    script.terminate();
    assert!(solver.terminate().success(), "{}", solver.stderr());
    let out = solver.stdout();
    assert_eq!(number_before(&out, "system allocations"), Some(0), "{out}");
    assert_eq!(number_before(&out, "system frees"), Some(0), "{out}");
    let sent = number_before(&out, "sent (0 failed)").expect("the snapshots line");
    assert!(sent >= 4, "snapshots sent: {out}");
    let pooled = number_before(&out, "pool allocations").expect("the heap line");
    assert!(
        pooled >= d.steps,
        "the pool served every published sample: {out}"
    );
}
