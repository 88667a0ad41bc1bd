//! A candump log written by python-can's `CanutilsLogWriter` with frames that cantools
//! encoded from our DBC: decoded by the library and by the `io-bridge can` process, whose
//! commands a test subscriber receives over iceoryx2.

use crate::support::*;
use io_bridge::can::candump;
use io_bridge::can::valve_bridge::{FrameOutcome, ValveBridge, ValveBridgeConfig};
use sim_ipc::{COMMAND_FLAG_NEUTRAL, CommandSource};

fn expected(json: &serde_json::Value) -> Vec<Vec<(usize, f64)>> {
    json["expected"]
        .as_array()
        .expect("expected")
        .iter()
        .map(|m| {
            m.as_object()
                .expect("map")
                .iter()
                .map(|(k, v)| (k.parse().expect("channel"), v.as_f64().expect("value")))
                .collect()
        })
        .collect()
}

fn make_log(tag: &str) -> Option<(std::path::PathBuf, serde_json::Value)> {
    if !python_has("can, cantools") {
        return None;
    }
    let log = std::env::temp_dir().join(format!("io_candump_{}_{tag}.log", std::process::id()));
    let j = run_python("can_peer.py", &["log", log.to_str().expect("utf-8 path")]);
    Some((log, j))
}

#[test]
fn cantools_frames_in_a_python_can_log_decode_to_the_expected_channels() {
    let Some((log, j)) = make_log("lib") else {
        return;
    };
    let text = std::fs::read_to_string(&log).expect("log");
    let mut b = ValveBridge::new(ValveBridgeConfig::default());
    let mut samples = Vec::new();
    let mut rejected = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let lf = candump::parse_line(line, i + 1)
            .expect("python-can writes valid lines")
            .expect("a frame");
        match b.on_frame(&lf.frame, i as u64) {
            FrameOutcome::Command(s) => samples.push(s),
            FrameOutcome::Rejected(e) => rejected.push(e.to_string()),
            FrameOutcome::Ignored => panic!("nothing is ignored here"),
        }
    }
    let exp = expected(&j);
    assert_eq!(samples.len(), exp.len());
    for (s, e) in samples.iter().zip(&exp) {
        for &(ch, v) in e {
            assert!(
                (s.channels[ch] - v).abs() < 1e-9,
                "channel {ch}: {} vs {v}",
                s.channels[ch]
            );
        }
    }
    let c = b.counters;
    assert_eq!(
        (
            c.wrong_dlc,
            c.unknown_pgn,
            c.out_of_range,
            c.reserved,
            c.not_extended
        ),
        (1, 1, 1, 1, 1),
        "{rejected:?}"
    );
    // The bad frames came right after valve 1 = 0.6: the command held.
    assert!((samples[1].channels[1] - 0.6).abs() < 1e-9);
    let _ = std::fs::remove_file(log);
}

#[test]
fn the_can_process_replays_a_log_into_commands_and_counts_the_bad_frames() {
    let Some((log, j)) = make_log("proc") else {
        return;
    };
    let prefix = prefix("candump");
    let client = Observer::new(&prefix);
    let fb = log.with_extension("feedback.log");
    let mut bridge = spawn_bridge(
        "can",
        &[
            "can",
            "--candump",
            log.to_str().expect("path"),
            "--fast",
            "--prefix",
            &prefix,
            "--status-s",
            "0",
            "--feedback-log",
            fb.to_str().expect("path"),
            "--linger-s",
            "1",
        ],
    );
    // Samples live in the publisher's memory: read them while the bridge is up.
    let mut cmds = Vec::new();
    while bridge.child_mut().try_wait().expect("try_wait").is_none() {
        cmds.extend(client.drain_commands());
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
    assert!(
        bridge.wait().success(),
        "io-bridge can failed: {}",
        bridge.stderr()
    );
    let exp = expected(&j);
    // Four accepted frames, then the neutral command at the end of the log.
    assert_eq!(cmds.len(), exp.len() + 1, "{cmds:?}\n{}", bridge.stderr());
    for (i, (c, e)) in cmds.iter().zip(&exp).enumerate() {
        assert_eq!(c.seq, i as u64 + 1);
        assert_eq!(c.source, CommandSource::Can as u32);
        assert_eq!(c.flags & COMMAND_FLAG_NEUTRAL, 0);
        assert!(c.send_time_ns > 0);
        for &(ch, v) in e {
            assert!(
                (c.channels[ch] - v).abs() < 1e-9,
                "command {i} channel {ch}"
            );
        }
    }
    let last = cmds.last().expect("neutral");
    assert_ne!(last.flags & COMMAND_FLAG_NEUTRAL, 0);
    assert!(last.channels.iter().all(|&x| x == 0.0));
    let out = bridge.stdout();
    assert!(out.contains("5 rejected (not extended 1, remote 0, unknown PGN 1, wrong DLC 1, out of range 1, reserved 1"), "{out}");
    let err = bridge.stderr();
    assert!(
        err.contains("with 5 data bytes rejected: the message has 8"),
        "{err}"
    );
    assert!(err.contains("is not an auxiliary valve command"), "{err}");
    let _ = std::fs::remove_file(log);
    let _ = std::fs::remove_file(fb);
}

/// Issue 19: the DBC and the bridge agree. Every signal of every message of the shipped DBC,
/// at its minimum, middle, maximum and each named value, encoded by cantools with strict
/// range checks (a DBC range the bridge does not share, or a "not available" value the DBC
/// cannot name, makes cantools raise); each command frame through the bridge's decoder:
/// taken exactly when the DBC says it is a command, with the flow the DBC decodes.
#[test]
fn every_signal_of_the_dbc_encoded_by_strict_cantools_is_read_as_the_dbc_says() {
    use io_bridge::can::CanFrame;
    use io_bridge::can::j1939::{FailSafeMode, ValveState, decode_aux_valve_command};
    if !python_has("can, cantools") {
        return;
    }
    let j = run_python("can_peer.py", &["every"]);
    // 16 command and 16 estimated-flow messages, every one of their signals encodable.
    assert_eq!(j["messages"].as_u64(), Some(32), "{j}");
    let cases = j["cases"].as_array().expect("cases");
    assert!(
        j["encoded"].as_u64().unwrap_or(0) > cases.len() as u64,
        "{j}"
    );
    assert_eq!(cases.len(), 16 * 29, "16 command messages x 29 values");
    let (mut taken, mut refused) = (0, 0);
    for c in cases {
        let hex = c["data"].as_str().expect("data");
        let mut data = [0u8; 8];
        for (i, b) in data.iter_mut().enumerate() {
            *b = u8::from_str_radix(&hex[2 * i..2 * i + 2], 16).expect("hex");
        }
        let frame = CanFrame {
            id: c["id"].as_u64().expect("id") as u32,
            extended: true,
            rtr: false,
            len: 8,
            data,
        };
        let what = format!("{} {}={}", c["message"], c["signal"], c["value"]);
        match decode_aux_valve_command(&frame) {
            Ok(cmd) => {
                assert!(c["accepted"].as_bool().expect("accepted"), "{what}: taken");
                let flow = c["flow"].as_f64().expect("flow");
                assert!(
                    (cmd.flow_percent - flow).abs() < 1e-9,
                    "{what}: {cmd:?} vs {flow}"
                );
                assert_eq!(
                    cmd.extended_resolution,
                    c["extended"].as_bool().unwrap(),
                    "{what}"
                );
                let state = match c["state"].as_u64() {
                    Some(0) => Some(ValveState::Block),
                    Some(1) => Some(ValveState::Extend),
                    Some(2) => Some(ValveState::Retract),
                    Some(3) => Some(ValveState::Float),
                    _ => None,
                };
                assert_eq!(cmd.state, state, "{what}");
                let fail = match c["fail_safe"].as_u64() {
                    Some(0) => Some(FailSafeMode::Block),
                    Some(1) => Some(FailSafeMode::Float),
                    _ => None,
                };
                assert_eq!(cmd.fail_safe, fail, "{what}");
                taken += 1;
            }
            Err(e) => {
                assert!(
                    !c["accepted"].as_bool().expect("accepted"),
                    "{what}: refused: {e}"
                );
                refused += 1;
            }
        }
    }
    // Per message: the flow byte's error and not-available values and one reserved value of
    // each enumerated field are refused; the rest are commands.
    assert_eq!((taken, refused), (16 * 24, 16 * 5));
}
