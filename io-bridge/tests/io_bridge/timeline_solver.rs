//! A scripted timeline as the `io-bridge timeline` process drives the real solver, and a
//! bad timeline is refused with its line.

use crate::support::*;
use sim_ipc::CommandSource;

#[test]
fn a_timeline_raises_the_boom_of_the_real_solver() {
    let prefix = prefix("timeline");
    let csv = std::env::temp_dir().join(format!("io_timeline_{}.csv", std::process::id()));
    std::fs::write(
        &csv,
        "# boom up, then stop\nt,boom,throttle\n0,0,0.8\n0.5,0.6,0.8\n4,0.6,0.8\n4.5,0,0.8\n",
    )
    .expect("csv");
    let (boom_q, _) = driven_coordinate(1);
    let client = Observer::new(&prefix);
    let mut solver = spawn_solver(&prefix, &["--watchdog-ms", "300"]);
    let first = client.wait_state("from the solver", || solver.assert_running(), |_| true);
    let mut tl = spawn_bridge(
        "timeline",
        &["timeline", csv.to_str().expect("path"), "--prefix", &prefix],
    );
    let moved = client.wait_state(
        "with the boom raised by the timeline",
        || solver.assert_running(),
        |s| {
            s.command_source == CommandSource::Scripted as u32
                && s.q[boom_q] - first.q[boom_q] > 0.2
        },
    );
    assert_eq!(moved.safety_state, 0);
    assert!(tl.wait().success(), "{}", tl.stderr());
    assert!(tl.stdout().contains("commands published"));
    assert!(solver.terminate().success());

    std::fs::write(&csv, "t,boom\n0,0\n1,1.5\n").expect("csv");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_io-bridge"))
        .args(["timeline", csv.to_str().expect("path"), "--prefix", &prefix])
        .output()
        .expect("run");
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(":3: column 2 'boom': 1.5 is out of range -1..1"),
        "{err}"
    );
    let _ = std::fs::remove_file(csv);
}
