//! The viewer killed with SIGKILL and started again while the solver runs: the solver keeps
//! stepping on the same services, its step time and overruns over that stretch compare with
//! an equally long stretch without a viewer, and the new viewer window shows the machine.
//!
//! Step time and overruns are compared as a ratio and a difference against the stretch
//! without the viewer measured in the same run; no duration is asserted.

use crate::support::*;

use sim_ipc::DiagnosticsMsg;
use sim_ipc::rt::LatencyHistogram;
use std::time::{Duration, Instant};

/// Step-time histogram and counters between two diagnostics of one solver.
struct Stretch {
    steps: u64,
    overruns: u64,
    missed: u64,
    step_time: LatencyHistogram,
}

fn stretch(a: &DiagnosticsMsg, b: &DiagnosticsMsg) -> Stretch {
    let mut h = b.step_time;
    for (x, y) in h.bins.iter_mut().zip(a.step_time.bins.iter()) {
        *x -= y;
    }
    h.count -= a.step_time.count;
    h.sum_ns -= a.step_time.sum_ns;
    Stretch {
        steps: b.steps - a.steps,
        overruns: b.overruns - a.overruns,
        missed: b.missed_deadlines - a.missed_deadlines,
        step_time: h,
    }
}

fn describe(name: &str, s: &Stretch) -> String {
    let q = s.step_time.summary();
    format!(
        "{name}: {} steps, step time p50 {:.1} us p99 {:.1} us, overruns {}, missed deadlines {}",
        s.steps,
        q.p50 as f64 / 1e3,
        q.p99 as f64 / 1e3,
        s.overruns,
        s.missed
    )
}

#[test]
fn killing_and_restarting_the_viewer_leaves_the_solver_step_time_and_overruns_alone() {
    let Some(x) = display_or_skip(
        "killing_and_restarting_the_viewer_leaves_the_solver_step_time_and_overruns_alone",
    ) else {
        return;
    };
    let prefix = prefix("restart");
    let client = Client::new(&prefix);
    // The solver as the main job runs it: pinned to the last core, SCHED_FIFO.
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let core = (cores - 1).to_string();
    let mut args = vec!["--diagnostics-hz", "20"];
    if cores > 1 {
        args.extend(["--core", core.as_str()]);
    }
    let mut solver = spawn_solver(&prefix, &args);
    let sim = sim_binary();
    let mut script = Proc::spawn_on(
        "script",
        &sim,
        &["script", "--prefix", &prefix, "--forever", "--quiet"],
        None,
    );
    client.wait_state(
        "driven by the script",
        || solver.assert_running(),
        |s| s.commands_received > 50,
    );
    let pid = solver.pid();
    let mut alive = || {
        solver.assert_running();
        script.assert_running();
    };
    let stretch_len = Duration::from_secs(4);
    let diag_after = |t: Duration, alive: &mut dyn FnMut()| {
        let end = Instant::now() + t;
        let mut last = client.wait_diagnostics("now", &mut *alive, |_| true);
        while Instant::now() < end {
            last = client.wait_diagnostics("next", &mut *alive, |d| d.seq > last.seq);
        }
        last
    };

    // Without a viewer.
    let d0 = diag_after(Duration::ZERO, &mut alive);
    let d1 = diag_after(stretch_len, &mut alive);

    // With a viewer, killed half way and started again.
    let mut first = spawn_viewer(&prefix, &["--quiet"], &x.display);
    let d2 = diag_after(stretch_len / 2, &mut alive);
    first.assert_running();
    first.kill();
    let mut second = spawn_viewer(&prefix, &["--seconds", "30"], &x.display);
    let d3 = diag_after(stretch_len / 2, &mut alive);
    second.assert_running();

    let without = stretch(&d0, &d1);
    let with = stretch(&d2, &d3);
    let around_kill = stretch(&d1, &d3);
    for line in [
        describe("without a viewer", &without),
        describe("viewer killed and restarted", &with),
        describe("from the first viewer to the second", &around_kill),
    ] {
        println!("{line}");
    }

    // The same solver kept stepping through it all, without publish failures or system
    // allocations on its thread.
    assert_eq!(solver.pid(), pid);
    assert!(with.steps > 0 && around_kill.steps > with.steps);
    assert_eq!(d3.publish_failures, d0.publish_failures, "publishes failed");
    assert_eq!(
        d3.solver_allocations, d0.solver_allocations,
        "solver thread allocated"
    );
    // Step time and overruns: compared with the stretch without a viewer (a VM whose host
    // steals the CPU adds a few overruns at random, hence the slack).
    let (p50_with, p50_without) = (
        with.step_time.summary().p50 as f64,
        without.step_time.summary().p50 as f64,
    );
    assert!(
        p50_with <= 2.0 * p50_without + 2_000.0,
        "median step time {p50_with} ns with the viewer vs {p50_without} ns without"
    );
    let per_step = |s: &Stretch| s.overruns as f64 / s.steps.max(1) as f64;
    assert!(
        per_step(&around_kill) <= 2.0 * per_step(&without) + 0.005,
        "overruns per step {} with the viewer vs {} without",
        per_step(&around_kill),
        per_step(&without)
    );

    // The second viewer is a working viewer: it closes on SIGTERM and reports its frames.
    let status = second.terminate();
    assert!(status.success(), "{}", second.output());
    assert!(second.stdout().contains("frames in"), "{}", second.output());
    script.kill();
    assert!(solver.terminate().success(), "{}", solver.output());
}
