//! An slcan adapter that goes away: `io-bridge can --slcan` on one end of a `socat` pty pair
//! publishes the valve command written on the other end; when the pty pair disappears
//! (socat ends, as an unplugged USB adapter's tty does) it publishes neutral at once, says
//! so, and connects again when the device is back.

use crate::support::*;
use sim_ipc::COMMAND_FLAG_NEUTRAL;
use std::io::Write;
use std::time::{Duration, Instant};

fn wait_command(
    client: &Observer,
    what: &str,
    mut pred: impl FnMut(&sim_ipc::CommandMsg) -> bool,
    mut tick: impl FnMut(),
) {
    let end = Instant::now() + PATIENCE;
    loop {
        if client.drain_commands().iter().any(&mut pred) {
            return;
        }
        assert!(
            Instant::now() < end,
            "no command {what} within {PATIENCE:?}"
        );
        tick();
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn an_unplugged_slcan_adapter_gives_neutral_at_once_and_reconnects() {
    let Some(pty) = PtyPair::new("unplug") else {
        return;
    };
    let prefix = prefix("unplug");
    let client = Observer::new(&prefix);
    let a = pty.a.clone();
    let b = pty.b.clone();
    let mut bridge = spawn_bridge(
        "can",
        &[
            "can",
            "--slcan",
            a.to_str().expect("path"),
            "--prefix",
            &prefix,
            "--timeout-ms",
            "60000",
            "--status-s",
            "0",
            "--feedback-hz",
            "0",
        ],
    );
    // Valve 1 extend 50 % (0x7D = 125 * 0.4 %), written as an adapter would.
    let line = b"T0CFE31808" as &[u8];
    let frame = [line, b"7DFC31FFFFFFFFFF\r"].concat();
    let send = |path: &std::path::Path| {
        if let Ok(mut f) = std::fs::OpenOptions::new().write(true).open(path) {
            let _ = f.write_all(&frame);
        }
    };
    wait_command(
        &client,
        "at 50 %",
        |c| (c.channels[1] - 0.5).abs() < 1e-9 && c.flags & COMMAND_FLAG_NEUTRAL == 0,
        || {
            bridge.assert_running();
            send(&b);
        },
    );
    drop(pty);
    wait_command(
        &client,
        "neutral after the unplug",
        |c| c.flags & COMMAND_FLAG_NEUTRAL != 0 && c.channels[1] == 0.0,
        || bridge.assert_running(),
    );
    // Plugged in again under the same name: reconnected, commands flow again.
    let again = PtyPair::new("unplug").expect("socat again");
    assert_eq!((again.a.clone(), again.b.clone()), (a, b));
    wait_command(
        &client,
        "after the reconnect",
        |c| (c.channels[1] - 0.5).abs() < 1e-9,
        || {
            bridge.assert_running();
            send(&again.b);
        },
    );
    assert!(bridge.terminate().success());
    let err = bridge.stderr();
    assert!(
        err.contains("disconnected (") && err.contains("neutral sent, reconnecting"),
        "{err}"
    );
    assert!(
        err.matches("connected to slcan adapter").count() >= 2,
        "{err}"
    );
}
