//! The IPC types between two real processes over real shared memory.
//!
//! The child is this test binary re-executed with `SIM_IPC_ECHO_PREFIX` set: its test
//! `echo_child` then subscribes to `{prefix}/command` and publishes `{prefix}/state`,
//! echoing the newest command's `seq` and first channel. Each parent test uses its own
//! prefix (pid + test name) and checks at the end that no service under it is left.

use iceoryx2::prelude::PortFactory as _;
use sim_ipc::rt::{LatencyHistogram, monotonic_ns};
use sim_ipc::{self as ipc, CommandMsg, CommandSource, Message, StateMsg};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const CHILD_ENV: &str = "SIM_IPC_ECHO_PREFIX";
/// `buttons` value that tells the echo child to exit cleanly.
const STOP_BUTTONS: u32 = 0xDEAD_BEEF;
const NODE_NAME: &str = "ipc_test_echo";

/// The child's side. A no-op in a normal test run.
#[test]
fn echo_child() {
    let Ok(prefix) = std::env::var(CHILD_ENV) else {
        return;
    };
    if let Err(e) = run_echo(&prefix) {
        panic!("echo child: {e}");
    }
}

fn run_echo(prefix: &str) -> Result<(), ipc::IpcError> {
    let node = ipc::node(NODE_NAME)?;
    let commands = ipc::subscriber(&ipc::open_command(&node, prefix)?, None)?;
    let states = ipc::publisher(&ipc::open_state(&node, prefix)?)?;
    let mut last = CommandMsg::new();
    let mut seq = 0u64;
    let end = Instant::now() + Duration::from_secs(60);
    while Instant::now() < end {
        if let Some(latest) = ipc::receive_latest(&commands)? {
            last = *latest.sample;
            if last.buttons == STOP_BUTTONS {
                break;
            }
        }
        // Written in place in shared memory.
        let mut s = ipc::loan(&states)?;
        seq += 1;
        let st: &mut StateMsg = s.payload_mut();
        st.seq = seq;
        st.stamp_ns = monotonic_ns();
        st.sim_time = seq as f64 * 1e-3;
        st.last_command_seq = last.seq;
        st.last_command_send_time_ns = last.send_time_ns;
        st.command_source = last.source;
        st.nq = 1;
        st.q[0] = last.channels[0];
        ipc::send(s)?;
        std::thread::sleep(Duration::from_micros(200));
    }
    Ok(())
}

/// Kills the child if the test fails before it ends.
struct ChildGuard(Option<Child>);

impl ChildGuard {
    fn spawn(prefix: &str) -> ChildGuard {
        let exe = std::env::current_exe().expect("test binary path");
        let child = Command::new(exe)
            // The test's path in this binary (`ipc`: this file is its module `roundtrip`).
            .args([
                "roundtrip::echo_child",
                "--exact",
                "--nocapture",
                "--test-threads=1",
            ])
            .env(CHILD_ENV, prefix)
            .stdout(Stdio::null())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("spawn the echo child");
        ChildGuard(Some(child))
    }

    fn pid(&self) -> i32 {
        self.0.as_ref().expect("child").id() as i32
    }

    fn assert_running(&mut self) {
        if let Some(status) = self.0.as_mut().and_then(|c| c.try_wait().ok().flatten()) {
            panic!("echo child exited early: {status}");
        }
    }

    fn wait_exit(&mut self, timeout: Duration) -> std::process::ExitStatus {
        let mut child = self.0.take().expect("child");
        let end = Instant::now() + timeout;
        loop {
            if let Some(status) = child.try_wait().expect("try_wait") {
                return status;
            }
            if Instant::now() > end {
                let _ = child.kill();
                let _ = child.wait();
                panic!("echo child did not exit within {timeout:?}");
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    fn kill(&mut self) {
        let mut child = self.0.take().expect("child");
        child.kill().expect("SIGKILL the child");
        child.wait().expect("reap the child");
    }
}

impl Drop for ChildGuard {
    fn drop(&mut self) {
        if let Some(mut c) = self.0.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

fn prefix(test: &str) -> String {
    format!("ipc_test_{}_{test}", std::process::id())
}

/// Waits (polling) for a state that satisfies `pred`, panicking after `timeout`.
fn wait_state(
    states: &iceoryx2::port::subscriber::Subscriber<ipc::Ipc, StateMsg, ()>,
    child: &mut ChildGuard,
    timeout: Duration,
    mut pred: impl FnMut(&StateMsg) -> bool,
) -> StateMsg {
    let end = Instant::now() + timeout;
    loop {
        while let Some(s) = states.receive().expect("receive state") {
            if pred(&s) {
                return *s;
            }
        }
        child.assert_running();
        assert!(Instant::now() < end, "no matching state within {timeout:?}");
        std::thread::sleep(Duration::from_micros(100));
    }
}

#[test]
fn command_seq_is_echoed_in_state_by_another_process() {
    let prefix = prefix("echo");
    let node = ipc::node("ipc_test_parent").expect("node");
    let commands = ipc::publisher(&ipc::open_command(&node, &prefix).unwrap()).unwrap();
    let state_service = ipc::open_state(&node, &prefix).unwrap();
    let states = ipc::subscriber(&state_service, None).unwrap();
    let mut child = ChildGuard::spawn(&prefix);

    // The child is up once it publishes.
    let first = wait_state(&states, &mut child, Duration::from_secs(20), |_| true);
    assert!(
        first.layout_matches(),
        "{:?}",
        (first.layout_version, first.msg_size)
    );

    let mut rtt = LatencyHistogram::new();
    let mut last_state_seq = first.seq;
    for seq in 1..=200u64 {
        let mut cmd = CommandMsg::new();
        cmd.seq = seq;
        cmd.source = CommandSource::Test as u32;
        cmd.channels[0] = seq as f64 / 1000.0;
        cmd.throttle = 1.0;
        // Resent until echoed: the first sends may precede the connection.
        // A resend carries a new send time; the echo may answer any of them.
        let end = Instant::now() + Duration::from_secs(5);
        let mut sent = Vec::new();
        let echo = loop {
            cmd.send_time_ns = monotonic_ns();
            sent.push(cmd.send_time_ns);
            ipc::publish(&commands, &cmd).expect("publish command");
            let until = Instant::now() + Duration::from_millis(20);
            let mut found = None;
            while found.is_none() && Instant::now() < until {
                while let Some(s) = states.receive().expect("receive state") {
                    assert!(s.seq > last_state_seq, "state seq went back");
                    last_state_seq = s.seq;
                    if s.last_command_seq == seq {
                        found = Some(*s);
                        break;
                    }
                }
                std::hint::spin_loop();
            }
            if let Some(s) = found {
                break s;
            }
            child.assert_running();
            assert!(Instant::now() < end, "command {seq} not echoed within 5 s");
        };
        assert_eq!(echo.q[0], cmd.channels[0], "payload of command {seq}");
        assert_eq!(echo.command_source, CommandSource::Test as u32);
        assert!(
            sent.contains(&echo.last_command_send_time_ns),
            "echoed send time {} is none of the {} sent for command {seq}",
            echo.last_command_send_time_ns,
            sent.len()
        );
        assert!(
            echo.stamp_ns >= echo.last_command_send_time_ns,
            "CLOCK_MONOTONIC is shared"
        );
        rtt.record(echo.stamp_ns - echo.last_command_send_time_ns);
    }
    let s = rtt.summary();
    println!(
        "command -> state round trip over {} commands (child polls every 200 µs): \
         p50 {} µs, p99 {} µs, max {} µs",
        s.count,
        s.p50 / 1000,
        s.p99 / 1000,
        s.max / 1000
    );

    let mut stop = CommandMsg::new();
    stop.seq = 1_000;
    stop.buttons = STOP_BUTTONS;
    // Sent until the child is gone.
    let end = Instant::now() + Duration::from_secs(10);
    let status = loop {
        ipc::publish(&commands, &stop).expect("publish stop");
        if let Some(st) = child.0.as_mut().and_then(|c| c.try_wait().ok().flatten()) {
            child.0 = None;
            break st;
        }
        assert!(Instant::now() < end, "child did not stop");
        std::thread::sleep(Duration::from_millis(2));
    };
    assert!(status.success(), "echo child failed: {status}");
    assert_eq!(state_service.dynamic_config().number_of_publishers(), 0);

    drop((commands, states, state_service, node));
    assert_eq!(ipc::list_services(&prefix).unwrap(), Vec::<String>::new());
}

#[test]
fn a_killed_process_is_cleaned_up_and_a_successor_connects() {
    let prefix = prefix("kill");
    let node = ipc::node("ipc_test_parent").expect("node");
    let state_service = ipc::open_state(&node, &prefix).unwrap();
    let states = ipc::subscriber(&state_service, None).unwrap();

    let mut child = ChildGuard::spawn(&prefix);
    let pid = child.pid();
    wait_state(&states, &mut child, Duration::from_secs(20), |_| true);
    assert_eq!(state_service.dynamic_config().number_of_publishers(), 1);

    // SIGKILL: the child's node, ports and shared memory are left behind.
    child.kill();
    let report = ipc::cleanup_dead_nodes().expect("cleanup");
    println!("cleanup after SIGKILL: {report:?}");
    assert!(
        !report.failed.iter().any(|(_, p, _)| *p == pid),
        "{report:?}"
    );
    // Another test process may have cleaned it first; either way it is gone now.
    if let Some((name, _)) = report.cleaned.iter().find(|(_, p)| *p == pid) {
        assert_eq!(name, NODE_NAME);
    }
    let mut still_listed = false;
    iceoryx2::node::Node::<ipc::Ipc>::list(ipc::config().unwrap(), |n| {
        use iceoryx2::node::NodeView;
        let details = match &n {
            iceoryx2::node::NodeState::Alive(v) => v.details().clone(),
            iceoryx2::node::NodeState::Dead(v) => v.details().clone(),
            _ => None,
        };
        if details.is_some_and(|d| d.process_id().value() == pid) {
            still_listed = true;
        }
        iceoryx2::prelude::CallbackProgression::Continue
    })
    .unwrap();
    assert!(!still_listed, "the killed child's node is still listed");
    assert_eq!(
        state_service.dynamic_config().number_of_publishers(),
        0,
        "the dead publisher still holds its slot"
    );

    // A successor comes up on the same services and is heard.
    let mut successor = ChildGuard::spawn(&prefix);
    let s = wait_state(&states, &mut successor, Duration::from_secs(20), |s| {
        s.seq == 1
    });
    assert_eq!(s.last_command_seq, 0);
    let commands = ipc::publisher(&ipc::open_command(&node, &prefix).unwrap()).unwrap();
    let mut stop = CommandMsg::new();
    stop.seq = 1;
    stop.buttons = STOP_BUTTONS;
    let end = Instant::now() + Duration::from_secs(10);
    while successor
        .0
        .as_mut()
        .is_some_and(|c| c.try_wait().ok().flatten().is_none())
    {
        ipc::publish(&commands, &stop).unwrap();
        assert!(Instant::now() < end, "successor did not stop");
        std::thread::sleep(Duration::from_millis(2));
    }
    let status = successor.wait_exit(Duration::from_secs(5));
    assert!(status.success(), "{status}");

    drop((commands, states, state_service, node));
    assert_eq!(ipc::list_services(&prefix).unwrap(), Vec::<String>::new());
}
