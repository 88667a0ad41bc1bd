//! Recorded evdev streams (kernel `input_event` records written by Python's `struct`) of a
//! pair of Logitech Extreme 3D Pro sticks through the shipped mapping: in the library, and
//! as the `io-bridge joystick` process driving the real solver.

use crate::support::*;
use io_bridge::joystick::events::parse_stream;
use io_bridge::joystick::mapping::{Mapper, Mapping, Pattern};
use sim_ipc::CommandSource;

fn mapping_path() -> std::path::PathBuf {
    crate_dir().join("config/logitech_extreme_3d_pro_pair.toml")
}

fn record(tag: &str, seconds: &str) -> Option<std::path::PathBuf> {
    if !python_has("struct") {
        return None;
    }
    let dir = std::env::temp_dir().join(format!("io_evdev_{}_{tag}", std::process::id()));
    run_python(
        "evdev_record.py",
        &[dir.to_str().expect("path"), "--seconds", seconds],
    );
    Some(dir)
}

fn replay(
    pattern: Pattern,
    dir: &std::path::Path,
) -> (Vec<io_bridge::publish::CommandSample>, Mapper) {
    let text = std::fs::read_to_string(mapping_path()).expect("mapping");
    let m = Mapping::parse(&text, "logitech", Some(pattern)).expect("the shipped mapping loads");
    let mut mapper = Mapper::new(m);
    let mut all = Vec::new();
    for (dev, f) in [(0usize, "left.bin"), (1, "right.bin")] {
        let (evs, tail) = parse_stream(&std::fs::read(dir.join(f)).expect("recording"));
        assert_eq!(tail, 0);
        all.extend(evs.into_iter().map(|e| (dev, e)));
    }
    all.sort_by_key(|(_, e)| e.time_us);
    let samples = all
        .iter()
        .filter_map(|(d, e)| mapper.on_event(*d, e))
        .collect();
    (samples, mapper)
}

#[test]
fn pulling_the_right_stick_back_raises_the_boom_in_iso_and_pulls_the_arm_in_in_sae() {
    let Some(dir) = record("lib", "2.0") else {
        return;
    };
    let (iso, mapper) = replay(Pattern::Iso, &dir);
    let last = iso.last().expect("samples");
    assert!(
        (last.channels[1] - 0.998).abs() < 0.01,
        "boom up: {:?}",
        last.channels
    );
    assert_eq!(last.channels[2], 0.0, "arm stays");
    assert!(
        (last.throttle - 1.0).abs() < 1e-9,
        "slider forward = full throttle"
    );
    assert!(
        iso.iter().any(|s| s.buttons & 1 == 1),
        "left trigger is bit 0"
    );
    let c = mapper.counters;
    assert_eq!(c.out_of_range, 1);
    assert_eq!(c.dropped, 1);
    // Never a jump: the stale value after SYN_DROPPED (ABS_Y 0 = full boom down) is never used,
    // and the boom command only rises.
    assert!(iso.iter().all(|s| s.channels[1] >= 0.0), "{iso:?}");
    assert!(
        iso.windows(2)
            .all(|w| w[1].channels[1] >= w[0].channels[1] - 0.01)
    );
    let (sae, _) = replay(Pattern::Sae, &dir);
    let last = sae.last().expect("samples");
    assert!(
        (last.channels[2] - 0.998).abs() < 0.01 && last.channels[1] == 0.0,
        "{:?}",
        last.channels
    );
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_mapping_with_an_unknown_axis_is_refused_with_its_name() {
    let text = std::fs::read_to_string(mapping_path()).expect("mapping");
    let bad = text.replacen("code = \"ABS_RZ\"", "code = \"ABS_TWIST\"", 1);
    let p = std::env::temp_dir().join(format!("io_bad_mapping_{}.toml", std::process::id()));
    std::fs::write(&p, bad).expect("write");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_io-bridge"))
        .args([
            "joystick",
            "--mapping",
            p.to_str().expect("path"),
            "--recorded",
            "left=/dev/null",
        ])
        .output()
        .expect("run");
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(
            "axis 6 (right ABS_TWIST): unknown axis code 'ABS_TWIST'; known: ABS_X, ABS_Y"
        ),
        "{err}"
    );
    let _ = std::fs::remove_file(p);
}

#[test]
fn a_recorded_stick_pull_drives_the_boom_of_the_real_solver() {
    let Some(dir) = record("solver", "4.0") else {
        return;
    };
    let prefix = prefix("joystick");
    let (boom_q, _) = driven_coordinate(1);
    let client = Observer::new(&prefix);
    let mut solver = spawn_solver(&prefix, &["--watchdog-ms", "300"]);
    let first = client.wait_state("from the solver", || solver.assert_running(), |_| true);
    let q0 = first.q[boom_q];
    let left = format!("left={}", dir.join("left.bin").display());
    let right = format!("right={}", dir.join("right.bin").display());
    let mp = mapping_path();
    let mut bridge = spawn_bridge(
        "joystick",
        &[
            "joystick",
            "--mapping",
            mp.to_str().expect("path"),
            "--recorded",
            &left,
            "--recorded",
            &right,
            "--prefix",
            &prefix,
        ],
    );
    // The stick is held still for ~3.5 s with no events: the keep-alive feeds the watchdog.
    let moved = client.wait_state(
        "with the boom raised by the recorded stick",
        || solver.assert_running(),
        |s| s.command_source == CommandSource::Replay as u32 && s.q[boom_q] - q0 > 0.3,
    );
    assert_eq!(
        moved.safety_state, 0,
        "no watchdog trip while the stick is held"
    );
    assert!(bridge.wait().success(), "{}", bridge.stderr());
    let out = bridge.stdout();
    assert!(
        out.contains("1 out of range (clamped)") && out.contains("1 dropped (SYN_DROPPED)"),
        "{out}"
    );
    assert!(solver.terminate().success());
    let _ = std::fs::remove_dir_all(dir);
}
