//! Issue 18: the motion bridge's UDP socket is bound to the configured interface only (the
//! shipped config and the default: loopback), never to every interface; a config asking
//! for every interface is refused. The real `io-bridge` process; its socket is read from
//! `/proc` (Linux).

use crate::support::*;
use std::net::UdpSocket;
use std::time::{Duration, Instant};

/// `0100007F:1F90` -> `127.0.0.1:8080`; IPv6 addresses stay hex.
fn decode(hex: &str) -> String {
    let (ip, port) = hex.split_once(':').expect("ADDR:PORT");
    let port = u16::from_str_radix(port, 16).expect("port");
    if ip.len() == 8 {
        let v = u32::from_str_radix(ip, 16).expect("ip").to_le_bytes();
        format!("{}.{}.{}.{}:{port}", v[0], v[1], v[2], v[3])
    } else {
        format!("[{ip}]:{port}")
    }
}

/// The local addresses of the UDP sockets process `pid` holds.
fn udp_sockets_of(pid: u32) -> Vec<String> {
    let mut inodes = Vec::new();
    for e in std::fs::read_dir(format!("/proc/{pid}/fd"))
        .expect("fds")
        .flatten()
    {
        if let Ok(link) = std::fs::read_link(e.path()) {
            let l = link.to_string_lossy().into_owned();
            if let Some(i) = l.strip_prefix("socket:[").and_then(|r| r.strip_suffix(']')) {
                inodes.push(i.to_owned());
            }
        }
    }
    let mut out = Vec::new();
    for table in ["/proc/net/udp", "/proc/net/udp6"] {
        let Ok(text) = std::fs::read_to_string(table) else {
            continue;
        };
        for line in text.lines().skip(1) {
            let cols: Vec<&str> = line.split_whitespace().collect();
            if cols.len() > 9 && inodes.iter().any(|i| i == cols[9]) {
                out.push(decode(cols[1]));
            }
        }
    }
    out
}

#[test]
fn the_motion_bridge_sends_from_the_configured_interface_only() {
    let prefix = prefix("motion_bind");
    let rx = UdpSocket::bind("127.0.0.1:0").expect("udp bind");
    rx.set_nonblocking(true).expect("nonblocking");
    let to = rx.local_addr().expect("addr").to_string();
    let shipped = std::fs::read_to_string(crate_dir().join("config/motion.toml")).expect("config");
    assert!(
        shipped.contains("bind = \"127.0.0.1:0\""),
        "the shipped config binds loopback"
    );
    let text = shipped
        .replace("127.0.0.1:7400", &to)
        .replace("127.0.0.1:7401", &to);
    let cfg = std::env::temp_dir().join(format!("io_motion_bind_{}.toml", std::process::id()));
    std::fs::write(&cfg, &text).expect("write config");
    let mut bridge = spawn_bridge(
        "motion",
        &[
            "motion",
            "--config",
            cfg.to_str().expect("path"),
            "--prefix",
            &prefix,
            "--engage",
            "--status-s",
            "0",
        ],
    );
    // A packet arrives: the socket is bound and sending.
    let end = Instant::now() + PATIENCE;
    let mut buf = [0u8; 256];
    let from = loop {
        if let Ok((_, from)) = rx.recv_from(&mut buf) {
            break from;
        }
        bridge.assert_running();
        assert!(Instant::now() < end, "no packet from the bridge");
        std::thread::sleep(Duration::from_millis(5));
    };
    assert!(from.ip().is_loopback(), "{from}");
    let sockets = udp_sockets_of(bridge.child_mut().id());
    assert!(!sockets.is_empty(), "the bridge holds no UDP socket");
    for s in &sockets {
        assert!(
            s.starts_with("127.0.0.1:"),
            "a UDP socket on {s}: {sockets:?}"
        );
    }
    assert!(bridge.terminate().success(), "{}", bridge.stderr());

    // Every interface is refused, with the reason.
    let any = text.replace("bind = \"127.0.0.1:0\"", "bind = \"0.0.0.0:0\"");
    std::fs::write(&cfg, &any).expect("write config");
    let mut bridge = spawn_bridge(
        "motion",
        &[
            "motion",
            "--config",
            cfg.to_str().expect("path"),
            "--prefix",
            &prefix,
        ],
    );
    assert!(!bridge.wait().success(), "the bridge bound every interface");
    let err = bridge.stderr();
    assert!(
        err.contains("0.0.0.0:0") && err.contains("every interface"),
        "{err}"
    );
    let _ = std::fs::remove_file(&cfg);
}
