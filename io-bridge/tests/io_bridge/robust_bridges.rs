//! Replays that a recording cannot hold hostage (issue 18, finding 5): a recorded evdev
//! stream and a candump log at full deflection, then gaps of 10^6 s between their events.
//! Run as the real `io-bridge` processes, they stop on SIGINT (and SIGTERM for the log) in
//! a gap, and at `--seconds 2` by themselves (each replay would last > 30 s with its gaps
//! shortened to 1 s, and 30 years without); from the moment the gap begins a subscriber on
//! the command service over iceoryx2 receives no deflected command (the stale input goes
//! neutral, so the machine stops). A FIFO given as the recording is refused. Every wait is
//! bounded: a bridge that does not stop is killed and the test fails; no run time is
//! asserted.

use crate::support::*;
use io_bridge::can::candump::format_line;
use io_bridge::can::j1939::{FailSafeMode, ValveState, encode_aux_valve_command};
use io_bridge::joystick::events::{EV_ABS, EV_SYN, InputEvent, SYN_REPORT};
use sim_ipc::{COMMAND_FLAG_NEUTRAL, CommandMsg};
use std::path::{Path, PathBuf};
use std::process::ExitStatus;
use std::time::{Duration, Instant};

/// A bridge asked to stop must be gone within this.
const STOP_PATIENCE: Duration = Duration::from_secs(10);
/// With `--seconds 2` the bridge must end by itself within this.
const SECONDS_PATIENCE: Duration = Duration::from_secs(20);
/// Gaps of 10^6 s after the deflected part: 30 s of replay even with each cut to 1 s.
const GAPS: usize = 30;
const GAP_S: f64 = 1e6;
const ABS_X: u16 = 0;
const ABS_Y: u16 = 1;
const ABS_THROTTLE: u16 = 6;

fn temp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("io_robust_{}_{tag}", std::process::id()));
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

fn mapping() -> String {
    crate_dir()
        .join("config/logitech_extreme_3d_pro_pair.toml")
        .to_string_lossy()
        .into_owned()
}

fn ev(t_s: f64, kind: u16, code: u16, value: i32) -> [u8; 24] {
    InputEvent {
        time_us: (t_s * 1e6).round() as i64,
        kind,
        code,
        value,
    }
    .to_record()
}

/// left.bin: at rest. right.bin: pulled fully back (boom up in ISO) for 0.5 s, reporting
/// every 20 ms, then centred reports each after a gap of 10^6 s.
fn joystick_streams(dir: &Path) -> (String, String) {
    let t0 = 1_700_000_000.0;
    let mut left = Vec::new();
    for r in [
        ev(t0, EV_ABS, ABS_X, 512),
        ev(t0, EV_ABS, ABS_Y, 512),
        ev(t0, EV_ABS, ABS_THROTTLE, 0),
        ev(t0, EV_SYN, SYN_REPORT, 0),
    ] {
        left.extend_from_slice(&r);
    }
    let mut right = Vec::new();
    let mut t = t0 + 0.01;
    right.extend_from_slice(&ev(t, EV_ABS, ABS_X, 512));
    for _ in 0..25 {
        t += 0.02;
        right.extend_from_slice(&ev(t, EV_ABS, ABS_Y, 1023));
        right.extend_from_slice(&ev(t, EV_SYN, SYN_REPORT, 0));
    }
    for _ in 0..GAPS {
        t += GAP_S;
        right.extend_from_slice(&ev(t, EV_ABS, ABS_Y, 512));
        right.extend_from_slice(&ev(t, EV_SYN, SYN_REPORT, 0));
    }
    let (l, r) = (dir.join("left.bin"), dir.join("right.bin"));
    std::fs::write(&l, left).expect("write");
    std::fs::write(&r, right).expect("write");
    (
        format!("left={}", l.display()),
        format!("right={}", r.display()),
    )
}

/// Valve 1 (channel 1) extending at 80 % every 20 ms for 0.5 s, then blocked (flow 0)
/// frames each after a gap of 10^6 s, as `candump -L` lines.
fn candump_log(dir: &Path) -> String {
    let mut t = 1_700_000_000.0;
    let mut text = String::new();
    let open = encode_aux_valve_command(
        1,
        0x80,
        80.0,
        ValveState::Extend,
        FailSafeMode::Block,
        false,
    );
    let shut =
        encode_aux_valve_command(1, 0x80, 0.0, ValveState::Block, FailSafeMode::Block, false);
    for _ in 0..25 {
        t += 0.02;
        text.push_str(&format_line(t, "can0", &open));
        text.push('\n');
    }
    for _ in 0..GAPS {
        t += GAP_S;
        text.push_str(&format_line(t, "can0", &shut));
        text.push('\n');
    }
    let p = dir.join("gap.log");
    std::fs::write(&p, text).expect("write");
    p.to_string_lossy().into_owned()
}

fn deflected(c: &CommandMsg) -> bool {
    c.channels.iter().any(|x| x.abs() > 0.5)
}

fn still(c: &CommandMsg) -> bool {
    c.channels.iter().all(|&x| x == 0.0)
}

/// The index of the first neutral command after a deflected one: the gap has begun.
fn gap_start(cmds: &[CommandMsg]) -> Option<usize> {
    let first = cmds.iter().position(deflected)?;
    cmds[first..]
        .iter()
        .position(|c| still(c) && c.flags & COMMAND_FLAG_NEUTRAL != 0)
        .map(|i| first + i)
}

enum Stop {
    /// This signal once the gap has begun.
    Signal(i32),
    /// Nothing: `--seconds` must end it.
    Seconds,
}

/// Runs `io-bridge ARGS --prefix P`, receiving its commands; stops it as `stop` says and
/// fails if it is not gone within the bound. Returns the commands, the exit status and the
/// bridge's stderr.
fn run(name: &str, args: &[&str], stop: Stop) -> (Vec<CommandMsg>, ExitStatus, String) {
    let prefix = prefix(name);
    let client = Observer::new(&prefix);
    let mut a = args.to_vec();
    a.extend_from_slice(&["--prefix", &prefix, "--status-s", "0"]);
    let mut bridge = spawn_bridge(name, &a);
    let started = Instant::now();
    let mut cmds = Vec::new();
    let mut exited = None;
    let bound = match stop {
        Stop::Signal(sig) => {
            // Into the gap (bounded), then the signal.
            while gap_start(&cmds).is_none() {
                cmds.extend(client.drain_commands());
                if let Some(s) = bridge.child_mut().try_wait().expect("try_wait") {
                    panic!(
                        "`io-bridge {name}` ended ({s}) before its gap: {} commands\n{}",
                        cmds.len(),
                        bridge.stderr()
                    );
                }
                assert!(
                    started.elapsed() < PATIENCE,
                    "`io-bridge {name}`: no neutral command after the deflected ones within \
                     {PATIENCE:?} ({} commands, {} deflected, last {:?})\n{}",
                    cmds.len(),
                    cmds.iter().filter(|c| deflected(c)).count(),
                    cmds.last().map(|c| (c.flags, c.channels[1])),
                    bridge.stderr()
                );
                std::thread::sleep(Duration::from_millis(2));
            }
            bridge.signal(sig);
            Instant::now() + STOP_PATIENCE
        }
        Stop::Seconds => started + SECONDS_PATIENCE,
    };
    while exited.is_none() {
        cmds.extend(client.drain_commands());
        exited = bridge.child_mut().try_wait().expect("try_wait");
        if exited.is_none() && Instant::now() > bound {
            bridge.signal(libc::SIGKILL);
            let _ = bridge.child_mut().wait();
            panic!(
                "`io-bridge {}` did not stop ({}): killed\n{}",
                args.join(" "),
                match stop {
                    Stop::Signal(s) => format!("signal {s}, {STOP_PATIENCE:?} waited"),
                    Stop::Seconds => format!("--seconds 2, {SECONDS_PATIENCE:?} waited"),
                },
                bridge.stderr()
            );
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    cmds.extend(client.drain_commands());
    (cmds, exited.expect("exited"), bridge.stderr())
}

/// Deflected commands first; from the first neutral one on, none deflected (nor any channel
/// away from 0) however long the bridge ran in its gaps.
fn assert_neutral_in_the_gap(what: &str, cmds: &[CommandMsg], stderr: &str) {
    let gap = gap_start(cmds).unwrap_or_else(|| {
        panic!(
            "{what}: no deflected command followed by a neutral one ({} commands)\n{stderr}",
            cmds.len()
        )
    });
    let moving: Vec<_> = cmds[gap..]
        .iter()
        .filter(|c| !still(c))
        .map(|c| (c.seq, c.channels[1]))
        .collect();
    assert!(
        moving.is_empty(),
        "{what}: commands with a channel away from 0 after the gap began (seq, boom): \
         {moving:?}\n{stderr}"
    );
    println!(
        "{what}: {} commands, {} deflected before the gap, {} neutral or still after",
        cmds.len(),
        cmds[..gap].iter().filter(|c| deflected(c)).count(),
        cmds.len() - gap
    );
}

#[test]
fn a_joystick_recording_with_a_huge_gap_goes_neutral_and_stops_on_sigint_and_at_seconds() {
    let dir = temp("joystick");
    let (left, right) = joystick_streams(&dir);
    let m = mapping();
    let args = [
        "joystick",
        "--mapping",
        &m,
        "--recorded",
        &left,
        "--recorded",
        &right,
    ];
    let (cmds, status, err) = run("joystick_int", &args, Stop::Signal(libc::SIGINT));
    assert!(status.success(), "{status}\n{err}");
    assert_neutral_in_the_gap("joystick, SIGINT", &cmds, &err);
    assert!(
        err.contains("s without events in the recording") && err.contains("replayed as 1 s"),
        "{err}"
    );

    let mut a = args.to_vec();
    a.extend_from_slice(&["--seconds", "2"]);
    let (cmds, status, err) = run("joystick_secs", &a, Stop::Seconds);
    assert!(status.success(), "{status}\n{err}");
    assert_neutral_in_the_gap("joystick, --seconds 2", &cmds, &err);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_candump_log_with_a_huge_gap_goes_neutral_and_stops_on_sigint_sigterm_and_at_seconds() {
    let dir = temp("candump");
    let log = candump_log(&dir);
    let args = ["can", "--candump", &log, "--linger-s", "30"];
    for (sig, what) in [(libc::SIGINT, "SIGINT"), (libc::SIGTERM, "SIGTERM")] {
        let (cmds, status, err) = run(&format!("can_{what}"), &args, Stop::Signal(sig));
        assert!(status.success(), "{status}\n{err}");
        assert_neutral_in_the_gap(&format!("candump, {what}"), &cmds, &err);
        assert!(
            err.contains("s without frames in the log") && err.contains("replayed as 1 s"),
            "{err}"
        );
    }
    let mut a = args.to_vec();
    a.extend_from_slice(&["--seconds", "2", "--linger-s", "0"]);
    let (cmds, status, err) = run("can_secs", &a, Stop::Seconds);
    assert!(status.success(), "{status}\n{err}");
    assert_neutral_in_the_gap("candump, --seconds 2", &cmds, &err);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_fifo_as_the_recording_is_refused_not_read() {
    let dir = temp("fifo");
    let fifo = dir.join("stream");
    let c = std::ffi::CString::new(fifo.to_str().expect("utf-8")).expect("no NUL");
    // SAFETY: a valid NUL-terminated path.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
    let f = fifo.to_string_lossy().into_owned();
    let m = mapping();
    let right = format!("right={f}");
    for (name, args) in [
        (
            "joystick",
            vec!["joystick", "--mapping", m.as_str(), "--recorded", &right],
        ),
        ("can", vec!["can", "--candump", f.as_str()]),
    ] {
        // Nobody writes to the FIFO: reading it would block for ever (Proc::wait bounds it).
        let mut p = spawn_bridge(name, &args);
        assert!(!p.wait().success(), "`io-bridge {name}` took a FIFO");
        let err = p.stderr();
        assert!(
            err.contains("is a FIFO (named pipe), not a regular file"),
            "{name}: {err}"
        );
    }
    let _ = std::fs::remove_dir_all(dir);
}
