//! SocketCAN: on `vcan0` (created by .ci/run where the kernel has vcan) a test socket sends
//! a valve command, the `io-bridge can --socketcan vcan0` process publishes it, and its
//! estimated flow comes back on the bus. Where vcan0 cannot be opened the test prints why
//! and passes: this build machine's kernel has no CAN.

use crate::support::*;
use io_bridge::can::CanFrame;
use io_bridge::can::j1939::{FailSafeMode, J1939Id, ValveState, encode_aux_valve_command};
use io_bridge::can::socketcan_port::{CanPort, PortEvent, SocketCanPort};
use std::time::{Duration, Instant};

#[test]
fn a_valve_command_on_vcan0_is_published_and_answered() {
    let mut port = match SocketCanPort::open("vcan0") {
        Ok(p) => p,
        Err(e) => {
            eprintln!(
                "SKIP: cannot open SocketCAN interface vcan0 ({e}); this kernel has no vcan/AF_CAN \
                 (create it with `modprobe vcan; ip link add dev vcan0 type vcan; ip link set up vcan0`)"
            );
            return;
        }
    };
    let prefix = prefix("socketcan");
    let client = Observer::new(&prefix);
    let mut bridge = spawn_bridge(
        "can",
        &[
            "can",
            "--socketcan",
            "vcan0",
            "--prefix",
            &prefix,
            "--status-s",
            "0",
        ],
    );
    let cmd: CanFrame = encode_aux_valve_command(
        3,
        0x80,
        40.0,
        ValveState::Retract,
        FailSafeMode::Block,
        false,
    );
    let end = Instant::now() + PATIENCE;
    let mut published = None;
    let mut feedback = None;
    let mut next_send = Instant::now();
    while published.is_none() || feedback.is_none() {
        assert!(
            Instant::now() < end,
            "no command or no feedback within {PATIENCE:?}: {}",
            bridge.stderr()
        );
        bridge.assert_running();
        if Instant::now() >= next_send {
            port.send(&cmd).expect("send on vcan0");
            next_send = Instant::now() + Duration::from_millis(100);
        }
        if let Some(c) = client.drain_commands().into_iter().last() {
            published = Some(c);
        }
        if let Ok(Some(PortEvent::Frame(f))) = port.recv(Duration::from_millis(5))
            && J1939Id::parse(f.id).pgn == 0xFE13
        {
            feedback = Some(f);
        }
    }
    let c = published.expect("command");
    assert!((c.channels[3] + 0.4).abs() < 1e-9);
    let f = feedback.expect("feedback");
    assert_eq!((f.data[0], f.data[1]), (125 - 40, 125 + 40));
    assert!(bridge.terminate().success());
}
