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

/// Issue 19: the configurator's Apply (a variant reload through the control service) in the
/// middle of the main job's cycle. The scripted operator starts the cycle over on the
/// reloaded machine and the job runs its cycle to the end: the summary has both parts, the
/// part after the reload with a dump and delivered soil (before the fix the job ended with
/// 0 kg delivered: the operator kept the old cycle's phase and clock).
#[test]
fn a_variant_reload_mid_run_keeps_the_main_jobs_cycle() {
    use sim_ipc::{ControlRequest, ControlStatus, decode_str};
    let prefix = prefix("mainjob_reload");
    let mut job = Proc::spawn(
        "run",
        SIM,
        &[
            "--prefix",
            &prefix,
            "--no-pin",
            "--no-viewer",
            "--cycles",
            "1",
        ],
    );
    job.wait_stdout("and the scripted trench cycle on");
    let client = Client::new(&prefix);
    // Mid-cycle, before the first dump (the bucket is still reaching out or digging).
    let before = client.wait_state(
        "4 s into the run",
        || job.assert_running(),
        |s| s.sim_time > 4.0,
    );
    assert_eq!(before.delivered_mass, 0.0, "a dump within 4 s?");
    let r = client.control(&ControlRequest::select_variants(&[("bucket", "large")]).unwrap());
    let msg = decode_str(&r.message).unwrap_or("?").to_owned();
    assert_eq!(r.status, ControlStatus::Ok as u32, "{msg}");
    assert!(msg.contains("bucket=large"), "{msg}");
    let status = job.wait();
    let out = job.stdout();
    assert!(status.success(), "{status}\n{out}\n{}", job.stderr());
    assert!(
        out.contains("sim: the solver reloaded or reset its model: part 1 ended"),
        "{out}"
    );
    assert!(out.contains("sim: the trenching cycle is done"), "{out}");
    let part = |n: u32| -> (u32, f64) {
        let line = out
            .lines()
            .find(|l| l.starts_with(&format!("  part {n} (")))
            .unwrap_or_else(|| panic!("no part {n} in:\n{out}"));
        let num = |after: &str, before: &str| -> f64 {
            let tail = &line[line.find(after).unwrap_or_else(|| panic!("{line}")) + after.len()..];
            tail[..tail.find(before).unwrap()].trim().parse().unwrap()
        };
        (
            num("simulated, ", " dumps") as u32,
            num("delivered ", " kg"),
        )
    };
    for l in out
        .lines()
        .filter(|l| l.starts_with("  ") || l.starts_with("sim: the"))
    {
        println!("{l}");
    }
    let (dumps1, kg1) = part(1);
    let (dumps2, kg2) = part(2);
    assert_eq!((dumps1, kg1), (0, 0.0), "{out}");
    // The cycle went on after the reload: a dump and soil in the hopper.
    assert!(
        dumps2 >= 1 && kg2 > 0.0,
        "part 2: {dumps2} dumps, {kg2} kg\n{out}"
    );
    assert!(!out.contains("  part 3"), "{out}");
    drop(client);
    assert_eq!(
        sim_ipc::list_services(&prefix).unwrap(),
        Vec::<String>::new()
    );
}
