//! Replay that can resume (issue 21 item 5): a real 20 s session (`sim solver` on the
//! default excavator driven by `sim script`, `sim record` next to it) with a hose burst
//! injected through the control service at 4 s; the recording carries the solver's full
//! state snapshots once a second. Then:
//! - `sim replay --at 10` opens the recorded state at 10 s from the snapshot at 10 s, the
//!   burst in force, and every state from there to the end compares bit for bit;
//! - resumed offline at 10 s with the recorded commands, the states of 10-20 s are the
//!   recorded ones bit for bit; with other commands from 13 s on, bit-identical up to that
//!   branch point and different after it;
//! - a corrupt snapshot is a clear error;
//! - `sim replay --at 10 --resume` starts a live solver whose states continue from step
//!   10 000 (time and step count), its `q` the offline resume's bit for bit.

use crate::SIM;
use sim::record::{self, replay};
use sim_testkit::process::output_text as text;
use sim_testkit::process::*;
use std::path::PathBuf;
use std::time::Duration;

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("resume_test_{}_{tag}", std::process::id()));
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

fn ctl(prefix: &str, args: &[&str]) -> String {
    let mut a = vec!["ctl"];
    a.extend_from_slice(args);
    a.extend_from_slice(&["--prefix", prefix]);
    let o = run(SIM, &a);
    assert!(o.status.success(), "{}", text(&o));
    text(&o)
}

#[test]
fn a_recorded_session_resumes_bit_for_bit_from_its_snapshots() {
    let prefix = prefix("resume");
    let dir = temp_dir("live");
    let file = dir.join("session.mcap");
    let f = file.to_string_lossy().into_owned();
    let mut recorder = Proc::spawn(
        "record",
        SIM,
        &[
            "record",
            "--prefix",
            &prefix,
            "--out",
            &f,
            "--model",
            "models/excavator",
            "--core",
            "1",
            "--priority",
            "60",
        ],
    );
    recorder.wait_stdout("recording");
    let mut solver = Proc::solver(SIM, &prefix, &["--core", "1"]);
    let client = Client::new(&prefix);
    client.wait_state("from the solver", || solver.assert_running(), |_| true);
    let mut script = Proc::script(SIM, &prefix, &["--seconds", "21"]);
    client.wait_state(
        "4 s simulated",
        || solver.assert_running(),
        |s| s.sim_time > 4.0,
    );
    // The instructor's 3 mm hole on the boom's valve hose (docs/instructor.md).
    let out = ctl(&prefix, &["fault", "hose_burst", "boom_a", "2.07e-7"]);
    assert!(out.contains("injected hose_burst on boom_a"), "{out}");
    assert!(script.wait().success(), "{}", script.stderr());
    std::thread::sleep(Duration::from_millis(300));
    assert!(recorder.terminate().success(), "{}", recorder.stderr());
    println!("{}", recorder.stdout());
    solver.terminate();
    println!("{}", solver.stdout());
    assert!(
        solver.stdout().contains("snapshots: "),
        "{}",
        solver.stdout()
    );

    let rec = record::read(&file).expect("read the recording");
    let model = replay::recording_model(&rec, None, None).expect("model");
    let infos = replay::snapshots(&rec).expect("snapshot headers");
    let last = rec.states.last().expect("states").1;
    println!(
        "recorded {} states to t = {:.3} s, {} commands, {} snapshots of {} bytes",
        rec.states.len(),
        last.sim_time,
        rec.commands.len(),
        infos.len(),
        infos.first().map_or(0, |i| i.header.len)
    );
    assert!(last.sim_time > 20.0, "t = {}", last.sim_time);
    assert!(infos.len() >= 19, "{} snapshots", infos.len());
    // One a second of sim time, at whole seconds.
    for i in &infos {
        assert_eq!(i.header.steps % 1000, 0, "{:?}", i.header);
        assert_eq!(i.header.model_name, model.name);
    }

    // --at 10: from the snapshot at step 10 000, the burst in force, every later state
    // reproduced.
    let at = replay::open_at(&rec, &model, 10.0).expect("open at 10 s");
    let snap = at.snapshot.clone().expect("a snapshot at or before 10 s");
    assert_eq!(snap.header.steps, 10_000);
    assert_eq!(at.machine.data.steps, 10_000);
    let hose = model.hydraulics.net("boom_a").expect("boom_a");
    assert!(
        at.machine.data.hydraulics.faults.burst_cv[hose] > 0.0,
        "the burst is in the snapshot"
    );
    assert!(at.machine.faults.events >= 1);
    let r = &at.report;
    println!("from the snapshot at 10 s: {r:?}");
    assert!(r.first_mismatch.is_none(), "{r:?}");
    assert_eq!(r.states_identical, r.states_compared);
    assert!(
        r.states_compared > 9000,
        "states 10-20 s compared: {}",
        r.states_compared
    );
    if r.stopped_early.is_none() {
        assert_eq!(r.states_compared, r.states_recorded);
    }

    // Resumed offline with the recorded commands: 10-20 s bit for bit.
    let timeline = replay::command_timeline(&rec).expect("timeline");
    let start = at.machine.data.steps as usize;
    let end = (start + 10_000).min(timeline.len());
    let same = replay::resume_offline(&rec, &model, &at, &timeline[start..end]);
    println!("resumed with the recorded commands: {same:?}");
    assert_eq!(same.first_difference, None);
    assert!(same.compared > 9000, "{}", same.compared);
    assert_eq!(same.identical_from_start, same.compared);

    // Other commands from 13 s on (boom down, bucket open): identical to the branch
    // point, different after it.
    let branch = 3000;
    let mut other = timeline[start..end].to_vec();
    for c in &mut other[branch..] {
        c.channels[0] = -0.8;
        c.channels[3] = -1.0;
    }
    let diverged = replay::resume_offline(&rec, &model, &at, &other);
    println!(
        "resumed with other commands from step {}: {diverged:?}",
        start + branch
    );
    let (step, what) = diverged.first_difference.clone().expect("it diverges");
    assert!(
        step > (start + branch) as u64 && step <= (start + branch + 50) as u64,
        "first difference at step {step} ({what}), the branch after step {}",
        start + branch
    );
    let before: u64 = rec
        .states
        .iter()
        .filter(|(_, s)| s.step_count > start as u64 && s.step_count <= (start + branch) as u64)
        .count() as u64;
    assert_eq!(diverged.identical_from_start, before);

    // A corrupt snapshot: a clear error naming it.
    let mut bad = rec.clone();
    let k = snap.index;
    let mid = bad.snapshots[k].1.len() / 2;
    bad.snapshots[k].1[mid] ^= 0x40;
    let e = match replay::open_at(&bad, &model, 10.0) {
        Ok(_) => panic!("a corrupt snapshot opened"),
        Err(e) => e.to_string(),
    };
    println!("corrupt: {e}");
    assert!(e.contains("snapshot") && e.contains("corrupt"), "{e}");
    let mut cut = rec.clone();
    cut.snapshots[k].1.truncate(mid);
    let e = match replay::open_at(&cut, &model, 10.0) {
        Ok(_) => panic!("a truncated snapshot opened"),
        Err(e) => e.to_string(),
    };
    assert!(e.contains("truncated"), "{e}");

    // The command line: --at with --out.
    let json = dir.join("at10.json");
    let o = run(
        SIM,
        &["replay", &f, "--at", "10", "--out", &json.to_string_lossy()],
    );
    println!("{}", text(&o));
    assert!(o.status.success(), "{}", text(&o));
    assert!(!text(&o).contains("MISMATCH"), "{}", text(&o));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).expect("json")).expect("JSON");
    assert_eq!(v["step"], 10_000);
    assert_eq!(v["snapshot_step"], 10_000);
    assert!(v["malfunctions"]["burst_cv"][hose].as_f64().unwrap() > 0.0);

    // --resume: a live solver continuing from step 10 000.
    let live = format!("{prefix}_live");
    let mut resumed = Proc::spawn(
        "resume",
        SIM,
        &[
            "replay",
            &f,
            "--at",
            "10",
            "--resume",
            "--prefix",
            &live,
            "--core",
            "1",
            "--seconds",
            "3",
        ],
    );
    let lc = Client::new(&live);
    let s = lc.wait_state(
        "from the resumed solver",
        || resumed.assert_running(),
        |s| s.step_count > 10_100,
    );
    println!(
        "resumed live: state seq {} at step {}, t = {:.3} s",
        s.seq, s.step_count, s.sim_time
    );
    assert!(s.sim_time > 10.1 && s.sim_time < 13.5, "{}", s.sim_time);
    // No command reaches it: every step neutral, as the offline resume with neutral
    // commands.
    let n = (s.step_count - 10_000) as usize;
    let neutral = vec![sim_physics::step::Command::default(); n];
    let off = replay::resume_offline(&rec, &model, &at, &neutral);
    let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert_eq!(
        bits(&s.q[..model.nq]),
        bits(&off.final_q),
        "the live resume's q at step {}",
        s.step_count
    );
    assert!(s.malfunctions & (1 << 1) != 0, "the burst is in force live");
    assert!(resumed.wait().success(), "{}", resumed.stderr());
    println!("{}", resumed.stdout());
    let _ = std::fs::remove_dir_all(&dir);
}
