//! The main job (`sim` with no subcommand): solver and the scripted operator as child
//! processes, a status line, and the summary after one cycle or on Ctrl-C; the excavator
//! and the harvester.

use crate::SIM;
use sim_testkit::process::*;

#[test]
fn the_main_job_runs_one_trenching_cycle_and_prints_a_summary() {
    let prefix = prefix("mainjob");
    let mut job = Proc::spawn(
        "run",
        SIM,
        &["--prefix", &prefix, "--no-pin", "--cycles", "1"],
    );
    let status = job.wait();
    let out = job.stdout();
    assert!(status.success(), "{status}\n{out}\n{}", job.stderr());
    for expected in [
        "viewer: none started",
        "RTF",
        "step p50",
        "and the scripted trench cycle on",
        "| payload ",
        "sim: the trenching cycle is done",
        ", delivered ",
        "wake-up lateness",
        "system allocator calls after start-up: 0",
    ] {
        assert!(out.contains(expected), "'{expected}' missing in:\n{out}");
    }
    // Every child is gone and nothing of the instance is left.
    assert_eq!(
        sim_ipc::list_services(&prefix).unwrap(),
        Vec::<String>::new()
    );
}

/// The harvester under the main job: the crane cycle, and no soil figures in its status
/// (it does not dig); Ctrl-C ends it with the summary.
#[test]
fn the_main_job_runs_the_harvester_crane_cycle_until_ctrl_c() {
    let prefix = prefix("mainjob_harvester");
    let mut job = Proc::spawn(
        "run",
        SIM,
        &[
            "--prefix",
            &prefix,
            "--no-pin",
            "--no-viewer",
            "--model",
            "models/harvester",
        ],
    );
    job.wait_stdout("and the scripted crane cycle on");
    // Two status lines: the machine is running.
    let end = std::time::Instant::now() + PATIENCE;
    while job.stdout().matches("RTF").count() < 2 {
        job.assert_running();
        assert!(
            std::time::Instant::now() < end,
            "no status:\n{}",
            job.stdout()
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    job.signal(libc::SIGINT);
    let status = job.wait();
    let out = job.stdout();
    assert!(status.success(), "{status}\n{out}\n{}", job.stderr());
    for expected in [
        "sim: stopped by SIGINT",
        "warnings 0",
        "| fuel ",
        "system allocator calls after start-up: 0",
    ] {
        assert!(out.contains(expected), "'{expected}' missing in:\n{out}");
    }
    assert!(
        !out.contains("payload"),
        "soil figures for the harvester:\n{out}"
    );
    assert_eq!(
        sim_ipc::list_services(&prefix).unwrap(),
        Vec::<String>::new()
    );
}
