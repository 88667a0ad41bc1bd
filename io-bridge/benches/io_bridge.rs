//! io-bridge benchmarks (not tests; figures go to BENCHMARKS.md):
//!
//! 1. CAN frame in -> command published: an slcan line written to a real pseudo-terminal,
//!    read, parsed and decoded by the bridge thread (slcan port + valve bridge + command
//!    publisher, as in `io-bridge can`), published on iceoryx2 and taken by a subscriber in
//!    this thread. Reported: write -> publish stamp, write -> received by the subscriber.
//! 2. Joystick report in -> command published: recorded events through the mapping and the
//!    publisher, in process (no device on this machine).
//! 3. Washout + inverse kinematics per state sample.
//!
//! `cargo bench -p io-bridge --bench io_bridge` (add `-- --quick` for fewer samples).

use io_bridge::can::CanFrame;
use io_bridge::can::j1939::{FailSafeMode, ValveState, encode_aux_valve_command};
use io_bridge::can::slcan;
use io_bridge::can::socketcan_port::{CanPort, PortEvent, SlcanPort};
use io_bridge::can::valve_bridge::{FrameOutcome, ValveBridge, ValveBridgeConfig};
use io_bridge::joystick::events::{EV_ABS, EV_SYN, InputEvent, SYN_REPORT};
use io_bridge::joystick::mapping::{Mapper, Mapping};
use io_bridge::motion::stewart::{Stewart, StewartGeometry};
use io_bridge::motion::washout::{G, Washout, WashoutParams};
use io_bridge::publish::CommandPublisher;
use sim_ipc::{self as ipc, CommandSource};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

fn pct(v: &mut [u64], q: f64) -> f64 {
    v.sort_unstable();
    let i = ((v.len() as f64 - 1.0) * q).round() as usize;
    v[i] as f64 / 1000.0
}

fn summary(name: &str, v: &mut [u64]) {
    let mean = v.iter().sum::<u64>() as f64 / v.len() as f64 / 1000.0;
    println!(
        "{name:<48} n {:>6}  p50 {:>8.2} us  p99 {:>8.2} us  mean {:>8.2} us",
        v.len(),
        pct(v, 0.5),
        pct(v, 0.99),
        mean
    );
}

/// A pty pair: (master fd, slave path).
fn pty() -> (i32, std::path::PathBuf) {
    // SAFETY: plain libc calls; the name buffer is large enough.
    unsafe {
        let m = libc::posix_openpt(libc::O_RDWR | libc::O_NOCTTY);
        assert!(m >= 0, "posix_openpt");
        assert_eq!(libc::grantpt(m), 0);
        assert_eq!(libc::unlockpt(m), 0);
        let mut name = [0 as libc::c_char; 128];
        assert_eq!(libc::ptsname_r(m, name.as_mut_ptr(), name.len()), 0);
        let s = std::ffi::CStr::from_ptr(name.as_ptr())
            .to_string_lossy()
            .into_owned();
        (m, s.into())
    }
}

fn can_bench(n: usize) {
    let prefix = format!("iobench_{}", std::process::id());
    let (master, slave) = pty();
    let stop = Arc::new(AtomicBool::new(false));
    let stop2 = stop.clone();
    let p2 = prefix.clone();
    let bridge = std::thread::spawn(move || {
        let mut port = SlcanPort::open(&slave, 115_200, 250_000).expect("slcan on the pty");
        let mut b = ValveBridge::new(ValveBridgeConfig::default());
        let mut publisher =
            CommandPublisher::new(&p2, "iobench_bridge", CommandSource::Can).expect("publisher");
        while !stop2.load(Ordering::Relaxed) {
            if let Ok(Some(PortEvent::Frame(f))) = port.recv(Duration::from_millis(5))
                && let FrameOutcome::Command(s) = b.on_frame(&f, ipc::monotonic_ns())
            {
                let _ = publisher.publish(&s);
            }
        }
    });
    let node = ipc::node("iobench_rx").expect("node");
    let sub =
        ipc::subscriber(&ipc::open_command(&node, &prefix).expect("service"), None).expect("sub");
    std::thread::sleep(Duration::from_millis(300));
    // Drain the bridge's C/S/O from the master side.
    let mut junk = [0u8; 256];
    // SAFETY: non-blocking read on our fd.
    unsafe {
        libc::fcntl(master, libc::F_SETFL, libc::O_NONBLOCK);
        while libc::read(master, junk.as_mut_ptr().cast(), junk.len()) > 0 {}
    }
    let (mut to_pub, mut to_rx) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for k in 0..n + 50 {
        let flow = (k % 250) as f64 * 0.4;
        let f: CanFrame = encode_aux_valve_command(
            1,
            0x80,
            flow,
            ValveState::Extend,
            FailSafeMode::Block,
            false,
        );
        let mut line = [0u8; 28];
        let len = slcan::encode(&f, &mut line);
        let t0 = ipc::monotonic_ns();
        // SAFETY: a valid buffer.
        let w = unsafe { libc::write(master, line.as_ptr().cast(), len) };
        assert_eq!(w as usize, len);
        let deadline = t0 + 1_000_000_000;
        loop {
            if let Ok(Some(s)) = sub.receive() {
                let t1 = ipc::monotonic_ns();
                if k >= 50 {
                    to_pub.push(s.send_time_ns.saturating_sub(t0));
                    to_rx.push(t1 - t0);
                }
                break;
            }
            if ipc::monotonic_ns() > deadline {
                break;
            }
            std::hint::spin_loop();
        }
        std::thread::sleep(Duration::from_micros(300));
    }
    stop.store(true, Ordering::Relaxed);
    let _ = bridge.join();
    summary("CAN slcan line in -> command published", &mut to_pub);
    summary("CAN slcan line in -> command at a subscriber", &mut to_rx);
}

fn joystick_bench(n: usize) {
    let prefix = format!("iobench_js_{}", std::process::id());
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/config/logitech_extreme_3d_pro_pair.toml"
    ))
    .expect("mapping");
    let mut mapper = Mapper::new(Mapping::parse(&text, "logitech", None).expect("mapping"));
    let mut publisher =
        CommandPublisher::new(&prefix, "iobench_js", CommandSource::Joystick).expect("publisher");
    // A subscriber on the service, as the solver would be, so the publish delivers.
    let node = ipc::node("iobench_js_rx").expect("node");
    let sub =
        ipc::subscriber(&ipc::open_command(&node, &prefix).expect("service"), None).expect("sub");
    let mut v = Vec::with_capacity(n);
    for k in 0..n {
        let y = (k % 1024) as i32;
        let t0 = ipc::monotonic_ns();
        mapper.on_event(
            1,
            &InputEvent {
                time_us: 0,
                kind: EV_ABS,
                code: 1,
                value: y,
            },
        );
        if let Some(s) = mapper.on_event(
            1,
            &InputEvent {
                time_us: 0,
                kind: EV_SYN,
                code: SYN_REPORT,
                value: 0,
            },
        ) {
            let _ = publisher.publish(&s);
        }
        v.push(ipc::monotonic_ns() - t0);
        while let Ok(Some(_)) = sub.receive() {}
    }
    summary("joystick report -> command published (in process)", &mut v);
}

fn motion_bench(n: usize) {
    let mut w = Washout::new(WashoutParams::default());
    let mut s = Stewart::new(StewartGeometry::default()).expect("geometry");
    let dt = 1e-3;
    let (mut wo, mut both) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for k in 0..n {
        let t = k as f64 * dt;
        let f = [
            2.0 * (0.7 * t).sin(),
            1.0 * (1.3 * t).cos(),
            G + 0.5 * (2.0 * t).sin(),
        ];
        let om = [0.1 * (0.9 * t).sin(), 0.05 * t.cos(), 0.4 * (0.3 * t).sin()];
        let t0 = ipc::monotonic_ns();
        let pose = w.step(f, om);
        let t1 = ipc::monotonic_ns();
        let r = s.step(&pose, dt);
        let t2 = ipc::monotonic_ns();
        std::hint::black_box(r);
        wo.push(t1 - t0);
        both.push(t2 - t0);
    }
    summary("washout per sample", &mut wo);
    summary("washout + IK with limits per sample", &mut both);
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let n = if quick { 2_000 } else { 20_000 };
    println!("io-bridge benchmarks ({n} samples each; times from CLOCK_MONOTONIC)");
    can_bench(n / 4);
    joystick_bench(n);
    motion_bench(n * 5);
}
