//! `sim offline` as a user runs it: the summary of a model, and `--write-cycle` writing the
//! operator's first cycle as a command timeline that reads back; bad arguments answered
//! with a message and a failing exit status.

use sim_session::timeline::{Column, Timeline};

use crate::SIM;
use sim_testkit::process::output_text as text;

/// `sim ARGS...` run to its end in the workspace root, its output captured.
fn sim(args: &[&str]) -> std::process::Output {
    sim_testkit::process::run(SIM, args)
}

#[test]
fn write_cycle_writes_the_trenching_cycle_as_a_timeline_that_reads_back() {
    let dir = std::env::temp_dir().join(format!("offline_cli_{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let file = dir.join("trench.csv");
    let f = file.to_string_lossy();
    let o = sim(&[
        "offline",
        "--model",
        "models/excavator",
        "--variant",
        "bucket=large",
        "--seconds",
        "25",
        "--write-cycle",
        &f,
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("operator: 1 trench cycles"), "{}", text(&o));
    // The work-energy balance (issue 17 item 6): the actuators did work, and the numerics'
    // share of ΔE is small beside it (measured on 5 s: ΔE −17365 J, actuators −13578 J,
    // contact −3798 J, numerical 10.9 J).
    let balance = out
        .lines()
        .find(|l| l.starts_with("work-energy: dE "))
        .unwrap_or_else(|| panic!("no work-energy line: {}", text(&o)));
    let numbers: Vec<f64> = balance
        .split_whitespace()
        .filter_map(|w| w.parse::<f64>().ok())
        .collect();
    assert_eq!(numbers.len(), 5, "{balance}");
    let (de, actuators, numerical) = (numbers[0], numbers[2], numbers[4]);
    assert!(actuators.abs() > 1e3, "{balance}");
    assert!(
        numerical.abs() < 0.05 * de.abs().max(actuators.abs()),
        "{balance}"
    );
    assert!(
        out.contains("wrote ") && out.contains("keyframes"),
        "{}",
        text(&o)
    );
    let body = std::fs::read_to_string(&file).expect("the file");
    // The header comment says what made it and what the channels drive.
    assert!(body.contains("bucket=large"), "{body}");
    assert!(
        body.contains("--variant bucket=large --seconds 25 --write-cycle"),
        "{body}"
    );
    assert!(body.contains("c2 valve_arm"), "{body}");
    let t = Timeline::load(&file).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        t.columns(),
        &[
            Column::Channel(0),
            Column::Channel(1),
            Column::Channel(2),
            Column::Channel(3),
            Column::Throttle
        ]
    );
    // One cycle: longer than the lowering alone, shorter than the 25 s run.
    assert!((10.0..25.0).contains(&t.duration()), "{}", t.duration());
    assert!(t.keyframes().len() > 50);
    // The operator moves every function in a trenching cycle.
    for ch in 0..4 {
        let moved = t
            .keyframes()
            .iter()
            .any(|k| k.command.channels[ch].abs() > 0.3);
        assert!(moved, "channel {ch} never moved");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn write_cycle_refuses_a_run_too_short_for_a_cycle_and_a_bad_place() {
    let o = sim(&[
        "offline",
        "--model",
        "models/excavator",
        "--seconds",
        "2",
        "--write-cycle",
        "/tmp/never_written_offline_cli.csv",
    ]);
    assert!(!o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("did not complete in the simulated time"),
        "{}",
        text(&o)
    );
    assert!(!std::path::Path::new("/tmp/never_written_offline_cli.csv").exists());
    let o = sim(&[
        "offline",
        "--model",
        "models/excavator",
        "--seconds",
        "25",
        "--write-cycle",
        "/nonexistent_dir/x.csv",
    ]);
    assert!(!o.status.success(), "{}", text(&o));
    // Said before the run, not after it.
    assert!(
        text(&o).contains("/nonexistent_dir/x.csv: the folder /nonexistent_dir does not exist"),
        "{}",
        text(&o)
    );
    assert!(!text(&o).contains("ran "), "{}", text(&o));
    // A usage error (clap's message, exit status 2 as in every binary).
    let o = sim(&["offline", "--write-cycle"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("a value is required"), "{}", text(&o));
}

/// `sim completions bash | head -1`: the reader closes the pipe after one line; sim ends
/// with success and no panic (clap_complete panicked on the failed write before). The
/// script (67 KB) is larger than a pipe's 64 KiB buffer, so the write meets the closed pipe.
#[test]
fn completions_into_a_pipe_closed_early_end_without_a_panic() {
    use std::io::Read;
    let mut child = std::process::Command::new(SIM)
        .args(["completions", "bash"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("run sim");
    let mut first = [0u8; 8];
    let mut out = child.stdout.take().expect("stdout");
    out.read_exact(&mut first).expect("the first bytes");
    drop(out);
    let o = child.wait_with_output().expect("sim ends");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(&first, b"_sim() {");
    let all = std::process::Command::new(SIM)
        .args(["completions", "bash"])
        .output()
        .expect("run sim");
    assert!(all.stdout.len() > 64 * 1024, "{} bytes", all.stdout.len());
    assert!(o.status.success(), "{:?}: {err}", o.status);
    assert!(!err.contains("panicked"), "{err}");
}
