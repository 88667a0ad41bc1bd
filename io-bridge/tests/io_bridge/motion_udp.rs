//! The motion bridge as a process between the real solver and real UDP receivers on
//! loopback: it engages, the cues of a slewing excavator arrive in both packet formats,
//! pose and leg lengths agree with the inverse kinematics and keep the limits, a stale
//! solver state ramps the platform to neutral, and SIGTERM parks it.

#![allow(clippy::needless_range_loop)]

use crate::support::*;
use io_bridge::motion::Pose;
use io_bridge::motion::config::MotionConfig;
use io_bridge::motion::packet::{MOOG_LEN, MotionSample, decode_pose};
use io_bridge::motion::stewart::Stewart;
use io_bridge::publish::{CommandPublisher, CommandSample};
use sim_ipc::CommandSource;
use std::net::UdpSocket;
use std::time::{Duration, Instant};

struct Rx {
    pose: UdpSocket,
    moog: UdpSocket,
    poses: Vec<MotionSample>,
    moogs: Vec<([f32; 6], u32)>,
}

impl Rx {
    fn poll(&mut self) {
        let mut buf = [0u8; 256];
        while let Ok(n) = self.pose.recv(&mut buf) {
            self.poses
                .push(decode_pose(&buf[..n]).expect("a pose packet of our format"));
        }
        while let Ok(n) = self.moog.recv(&mut buf) {
            assert_eq!(n, MOOG_LEN);
            let f = |i: usize| {
                f32::from_be_bytes([buf[4 * i], buf[4 * i + 1], buf[4 * i + 2], buf[4 * i + 3]])
            };
            let w = u32::from_be_bytes([buf[24], buf[25], buf[26], buf[27]]);
            self.moogs.push(([f(0), f(1), f(2), f(3), f(4), f(5)], w));
        }
    }

    fn wait(
        &mut self,
        what: &str,
        mut tick: impl FnMut(),
        mut pred: impl FnMut(&MotionSample) -> bool,
    ) -> MotionSample {
        let end = Instant::now() + PATIENCE;
        let mut seen = self.poses.len();
        loop {
            self.poll();
            if let Some(p) = self.poses[seen..].iter().find(|p| pred(p)) {
                return *p;
            }
            seen = self.poses.len();
            assert!(
                Instant::now() < end,
                "no packet {what} within {PATIENCE:?}; last {:?}",
                self.poses.last()
            );
            tick();
            std::thread::sleep(Duration::from_millis(5));
        }
    }
}

#[test]
fn the_platform_engages_follows_the_solver_goes_neutral_when_stale_and_parks() {
    let prefix = prefix("motion");
    let bind = || {
        let s = UdpSocket::bind("127.0.0.1:0").expect("udp bind");
        s.set_nonblocking(true).expect("nonblocking");
        s
    };
    let mut rx = Rx {
        pose: bind(),
        moog: bind(),
        poses: Vec::new(),
        moogs: Vec::new(),
    };
    let text = std::fs::read_to_string(crate_dir().join("config/motion.toml")).expect("config");
    let text = text
        .replace(
            "127.0.0.1:7400",
            &rx.pose.local_addr().expect("addr").to_string(),
        )
        .replace(
            "127.0.0.1:7401",
            &rx.moog.local_addr().expect("addr").to_string(),
        )
        .replace("rate_hz = 60.0", "rate_hz = 100.0")
        .replace("ramp_s = 2.0", "ramp_s = 0.5");
    let cfg_path = std::env::temp_dir().join(format!("io_motion_{}.toml", std::process::id()));
    std::fs::write(&cfg_path, &text).expect("write config");
    let cfg = MotionConfig::parse(&text).expect("config");
    let ik = Stewart::new(cfg.platform.clone()).expect("geometry");
    let g = cfg.platform.clone();

    let mut commands =
        CommandPublisher::new(&prefix, "io_motion_test", CommandSource::Test).expect("publisher");
    let mut solver = spawn_solver(&prefix, &["--watchdog-ms", "300"]);
    let mut bridge = spawn_bridge(
        "motion",
        &[
            "motion",
            "--config",
            cfg_path.to_str().expect("path"),
            "--prefix",
            &prefix,
            "--engage",
            "--status-s",
            "0",
        ],
    );
    let mut slew = CommandSample {
        throttle: 0.8,
        neutral: false,
        ..CommandSample::default()
    };
    slew.channels[0] = 0.8;
    let mut last_cmd = Instant::now() - Duration::from_secs(1);
    let mut send = |commands: &mut CommandPublisher| {
        if last_cmd.elapsed() > Duration::from_millis(10) {
            last_cmd = Instant::now();
            commands.publish(&slew).expect("publish");
        }
    };

    let first = rx.wait("at all", || bridge.assert_running(), |_| true);
    assert!(first.state <= 1, "starts parked or engaging: {first:?}");
    // Engaged with the excavator slewing: a yaw cue.
    let cued = rx.wait(
        "engaged with a yaw cue",
        || {
            solver.assert_running();
            bridge.assert_running();
            send(&mut commands);
        },
        |p| p.state == 2 && p.pose.yaw.abs() > 1e-3,
    );
    assert!(cued.state_seq > 0);
    for _ in 0..50 {
        send(&mut commands);
        std::thread::sleep(Duration::from_millis(5));
    }
    rx.poll();
    // Every packet: lengths are the IK of the pose, inside the limits, within the speed limit.
    let dt = 1.0 / cfg.output.rate_hz;
    for w in rx.poses.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        assert_eq!(b.seq, a.seq + 1, "no packet lost on loopback");
        let want = ik.lengths_of(&b.pose);
        for i in 0..6 {
            assert!(
                (b.lengths[i] - want[i]).abs() < 1e-9,
                "leg {i}: {} vs IK {}",
                b.lengths[i],
                want[i]
            );
            assert!(b.lengths[i] >= g.length_min - 1e-9 && b.lengths[i] <= g.length_max + 1e-9);
            assert!((b.lengths[i] - a.lengths[i]).abs() / dt <= g.velocity_max * 1.02);
        }
    }
    // The Moog layout carries the same pose in its own order, and the engaged word.
    let last = *rx.poses.last().expect("poses");
    let p = last.pose;
    let order = [p.roll, p.pitch, p.heave, p.surge, p.yaw, p.sway].map(|x| x as f32);
    assert!(
        rx.moogs
            .iter()
            .any(|(v, w)| *v == order && *w == cfg.output.moog.control_word_engaged),
        "{order:?}"
    );

    // The solver dies: the state goes stale, the platform ramps smoothly to neutral.
    solver.signal(libc::SIGKILL);
    let before = rx.poses.len();
    let neutral = rx.wait(
        "neutral after the stale state",
        || bridge.assert_running(),
        |p| p.state == 4 && p.pose.as_array().iter().all(|x| x.abs() < 1e-9),
    );
    let ramp = &rx.poses[before.saturating_sub(1)..];
    for w in ramp.windows(2) {
        let d = w[1]
            .pose
            .as_array()
            .iter()
            .zip(w[0].pose.as_array())
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(d < 0.02, "no jump on the way to neutral: {d}");
    }
    assert_eq!(neutral.pose, Pose::default());

    // SIGTERM: disengage to park, then exit.
    bridge.signal(libc::SIGTERM);
    let parked = rx.wait("parked", || {}, |p| p.state == 0);
    assert!((parked.pose.heave - g.park_heave).abs() < 1e-9);
    assert!(
        rx.poses.iter().any(|p| p.state == 3),
        "disengaging before parked"
    );
    assert!(bridge.wait().success(), "{}", bridge.stderr());
    assert!(
        bridge.stdout().contains("io-bridge motion: parked;"),
        "{}",
        bridge.stdout()
    );
    let _ = std::fs::remove_file(cfg_path);
}
