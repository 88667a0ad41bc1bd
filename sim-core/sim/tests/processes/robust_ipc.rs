//! Issue 18, same-user IPC: what another process on the services can no longer do to the
//! solver, with the real `sim` binary and real iceoryx2 shared memory (no mocks). Every test
//! uses its own prefix; timeouts only bound waits, no test asserts how long something took.
//!
//! - one solver per prefix: a second one (or the main job) is refused, naming the first;
//! - the state allows one publisher: fake states cannot join;
//! - a service created with other settings is named with what differs, never hangs;
//! - a service removed by force is opened again, and a new `sim script` reaches the solver;
//! - every held slot is named with its holder;
//! - command sequence numbers: extreme values and interleaved publishers count no false loss;
//! - a connection iceoryx2 cannot establish is counted, not logged on the solver thread;
//! - which shared-memory file is world-writable, and why;
//! - a solver whose stdout reader went away runs on and exits 0;
//! - the documented Python sketch opens the services, never creates them.

use crate::SIM;
use sim_ipc::iceoryx2::prelude::{MessagingPattern, PortFactory as _, ServiceName};
use sim_ipc::{self as ipc, CommandMsg, CommandSource, Message, ServiceKind, StateMsg};
use sim_testkit::process::*;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn service_name(prefix: &str, kind: ServiceKind) -> ServiceName {
    ServiceName::new(&ipc::service_name(prefix, kind)).expect("service name")
}

/// Waits for the child's exit and returns (status, stderr).
fn exit_of(sim: &mut Proc) -> (std::process::ExitStatus, String) {
    let status = sim.wait();
    (status, sim.stderr())
}

#[test]
fn a_second_solver_on_a_prefix_in_use_is_refused_naming_the_first() {
    let prefix = prefix("second");
    let client = Client::new(&prefix);
    let mut first = Proc::solver(SIM, &prefix, &[]);
    client.wait_state("from the first solver", || first.assert_running(), |_| true);

    let mut second = Proc::solver(SIM, &prefix, &[]);
    let (status, err) = exit_of(&mut second);
    assert!(!status.success(), "the second solver started: {err}");
    for needle in [
        format!("a solver already runs on prefix '{prefix}'"),
        format!("node \"sim_solver\" (pid {})", first.pid()),
        "another --prefix".to_owned(),
    ] {
        assert!(err.contains(&needle), "no {needle:?} in:\n{err}");
    }

    // The first one goes on, the only publisher of the state.
    first.assert_running();
    client.drain();
    client.wait_state("after the refusal", || first.assert_running(), |_| true);
    let state = ipc::open_state(&client.node, &prefix).expect("state");
    let publishers = ipc::publishers_of(&state);
    assert_eq!(publishers.len(), 1, "{publishers:?}");
    assert_eq!(publishers[0].pid, first.pid());
    assert!(first.terminate().success(), "{}", first.stderr());
}

#[test]
fn the_main_job_on_a_prefix_in_use_refuses_and_shows_nothing_of_the_other_solver() {
    let prefix = prefix("mainjob");
    let client = Client::new(&prefix);
    let mut solver = Proc::solver(SIM, &prefix, &[]);
    client.wait_state("from the solver", || solver.assert_running(), |_| true);

    let o = run(
        SIM,
        &["run", "--prefix", &prefix, "--no-viewer", "--no-fifo"],
    );
    let text = output_text(&o);
    assert!(!o.status.success(), "{text}");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains(&format!("a solver already runs on prefix '{prefix}'"))
            && err.contains(&format!("pid {}", solver.pid())),
        "{text}"
    );
    // No status line or summary of the other solver's figures.
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(!out.contains("simulated") && !out.contains("RTF"), "{text}");
    solver.assert_running();
    assert!(solver.terminate().success(), "{}", solver.stderr());
}

#[test]
fn a_fake_state_publisher_cannot_join_a_running_solver() {
    let prefix = prefix("fake");
    let client = Client::new(&prefix);
    let mut solver = Proc::solver(SIM, &prefix, &[]);
    client.wait_state("from the solver", || solver.assert_running(), |_| true);

    // Through sim_ipc: refused, naming the solver.
    let state = ipc::open_state(&client.node, &prefix).expect("state");
    let e = ipc::publisher(&state).expect_err("a second state publisher");
    let e = e.to_string();
    assert!(
        e.contains("its 1 publisher slot(s) are held by")
            && e.contains(&format!("node \"sim_solver\" (pid {})", solver.pid())),
        "{e}"
    );
    // With iceoryx2 directly, opening what exists: refused too.
    let raw = client
        .node
        .service_builder(&service_name(&prefix, ServiceKind::State))
        .publish_subscribe::<StateMsg>()
        .open()
        .expect("open the state");
    assert!(raw.publisher_builder().create().is_err());
    // Diagnostics too.
    let diag = ipc::open_diagnostics(&client.node, &prefix).expect("diagnostics");
    assert!(ipc::publisher(&diag).is_err());

    // Every state comes from the solver: one strictly increasing sequence.
    client.drain();
    let mut last = 0;
    let mut n = 0;
    client.wait_state(
        "200 in sequence",
        || solver.assert_running(),
        |s| {
            assert!(s.seq > last, "state seq {} after {last}", s.seq);
            last = s.seq;
            n += 1;
            n >= 200
        },
    );
    assert!(solver.terminate().success(), "{}", solver.stderr());
}

#[test]
fn services_created_with_other_settings_are_named_and_nothing_hangs() {
    // The command service created first with smaller limits (what `open_or_create` with
    // iceoryx2's defaults or a few settings of its own does).
    let smaller = prefix("smaller");
    let larger = prefix("larger");
    let prefix = smaller;
    let node = ipc::node("robust_other_settings").expect("node");
    let _command = node
        .service_builder(&service_name(&prefix, ServiceKind::Command))
        .publish_subscribe::<CommandMsg>()
        .max_publishers(1)
        .max_subscribers(1)
        .max_nodes(2)
        .open_or_create()
        .expect("create the command service");
    let me = format!(
        "node \"robust_other_settings\" (pid {})",
        std::process::id()
    );

    let mut solver = Proc::solver(SIM, &prefix, &[]);
    let (status, err) = exit_of(&mut solver);
    assert!(!status.success(), "{err}");
    for needle in [
        format!("service \"{prefix}/command\" exists with settings other than the documented"),
        "max_publishers 1 (documented 4)".to_owned(),
        "max_subscribers 1 (documented 4)".to_owned(),
        me.clone(),
    ] {
        assert!(err.contains(&needle), "no {needle:?} in:\n{err}");
    }
    // A client through sim_ipc says the same (and does not use the service).
    let o = run(
        SIM,
        &[
            "script",
            "--prefix",
            &prefix,
            "--set",
            "0=0.1",
            "--seconds",
            "1",
            "--quiet",
        ],
    );
    assert!(!o.status.success(), "{}", output_text(&o));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("max_publishers 1 (documented 4)"),
        "{}",
        output_text(&o)
    );

    // The state created first with more publisher slots, so that fakes could join: refused.
    let prefix = larger;
    let _state = node
        .service_builder(&service_name(&prefix, ServiceKind::State))
        .publish_subscribe::<StateMsg>()
        .enable_safe_overflow(true)
        .history_size(1)
        .subscriber_max_buffer_size(16)
        .subscriber_max_borrowed_samples(2)
        .max_publishers(4)
        .max_subscribers(16)
        .max_nodes(32)
        .open_or_create()
        .expect("create the state service");
    let mut solver = Proc::solver(SIM, &prefix, &[]);
    let (status, err) = exit_of(&mut solver);
    assert!(!status.success(), "{err}");
    assert!(
        err.contains("max_publishers 4 (documented 1)") && err.contains(&me),
        "{err}"
    );
}

#[test]
fn force_removed_services_are_opened_again_and_a_new_script_reaches_the_solver() {
    let prefix = prefix("removed");
    let old_client = Client::new(&prefix);
    let mut solver = Proc::solver(SIM, &prefix, &[]);
    old_client.wait_state("from the solver", || solver.assert_running(), |_| true);

    // Another process removes the command and state services under the running solver.
    for kind in [ServiceKind::Command, ServiceKind::State] {
        // SAFETY: that the service is in use is the point of the test; nothing of it is
        // touched here afterwards.
        let removed = unsafe {
            old_client.node.force_remove_service(
                &service_name(&prefix, kind),
                MessagingPattern::PublishSubscribe,
            )
        };
        assert_eq!(removed.ok(), Some(true), "{kind:?}");
    }
    // A new script and a new client find (or create) new services; the solver notices,
    // opens its services again and hears the script.
    let mut script = Proc::script(SIM, &prefix, &["--set", "2=0.4", "--rate", "100"]);
    let client = Client::new(&prefix);
    let st = client.wait_state(
        "echoing the new script",
        || {
            solver.assert_running();
            script.assert_running();
        },
        |s| s.command_source == CommandSource::Scripted as u32 && s.last_command_seq > 0,
    );
    assert!(st.commands_received > 0);
    let err = solver.stderr();
    assert!(
        err.contains(&format!("'{prefix}/"))
            && err.contains("was removed or replaced by another process"),
        "{err}"
    );
    // The control service still answers.
    let r = client.control(&ipc::ControlRequest::of(ipc::ControlKind::Ping));
    assert_eq!(r.status, ipc::ControlStatus::Ok as u32);
    script.terminate();
    let status = solver.terminate();
    assert!(status.success(), "{status}: {}", solver.stderr());
    assert!(
        solver.stdout().contains("services opened again"),
        "{}",
        solver.stdout()
    );
    drop(old_client);
}

#[test]
fn every_slot_held_is_named_with_its_holder() {
    let prefix = prefix("slots");
    let node = ipc::node("robust_slot_holder").expect("node");
    let me = format!("node \"robust_slot_holder\" (pid {})", std::process::id());
    let command = ipc::open_command(&node, &prefix).expect("command");
    let publishers: Vec<_> = (0..ipc::COMMAND_QOS.max_publishers)
        .map(|_| ipc::publisher(&command).expect("publisher"))
        .collect();
    let e = ipc::publisher(&command).expect_err("a fifth publisher");
    let e = e.to_string();
    assert!(
        e.contains(&format!("its 4 publisher slot(s) are held by {me} x4")),
        "{e}"
    );
    // A new client says who holds them.
    let o = run(
        SIM,
        &[
            "script",
            "--prefix",
            &prefix,
            "--set",
            "0=0.1",
            "--seconds",
            "1",
            "--quiet",
        ],
    );
    assert!(!o.status.success(), "{}", output_text(&o));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains(&me),
        "{}",
        output_text(&o)
    );
    drop(publishers);

    // Every subscriber slot held: the solver cannot subscribe and says who holds them.
    let subscribers: Vec<_> = (0..ipc::COMMAND_QOS.max_subscribers)
        .map(|_| ipc::subscriber(&command, None).expect("subscriber"))
        .collect();
    let mut solver = Proc::solver(SIM, &prefix, &[]);
    let (status, err) = exit_of(&mut solver);
    assert!(!status.success(), "{err}");
    assert!(
        err.contains(&format!("its 4 subscriber slot(s) are held by {me} x4")),
        "{err}"
    );
    drop(subscribers);
}

/// Publishes `msg` with its own seq until a state echoes that seq (so the solver took it).
fn send_until_taken(client: &Client, solver: &mut Proc, msg: &CommandMsg) -> StateMsg {
    let end = Instant::now() + PATIENCE;
    loop {
        ipc::publish(&client.commands, msg).expect("publish");
        let t = Instant::now() + Duration::from_millis(20);
        while Instant::now() < t {
            while let Some(s) = client.states.receive().expect("receive") {
                if s.last_command_seq == msg.seq {
                    return *s;
                }
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        solver.assert_running();
        assert!(Instant::now() < end, "seq {} never taken", msg.seq);
    }
}

#[test]
fn extreme_and_interleaved_command_seqs_count_no_false_loss() {
    let prefix = prefix("seqs");
    let client = Client::new(&prefix);
    let mut solver = Proc::solver(SIM, &prefix, &[]);
    client.wait_state("from the solver", || solver.assert_running(), |_| true);

    // 1, 2^64 - 1, back to 1, up again...: restarts, never 1.8e19 lost (and the counter
    // arithmetic, built with overflow checks, never panics the solver thread).
    let mut m = CommandMsg::new();
    m.source = CommandSource::Test as u32;
    m.throttle = 0.5;
    let mut st = StateMsg::new();
    for seq in [1, u64::MAX, 1, u64::MAX, 5, u64::MAX - 1, 2] {
        m.seq = seq;
        m.send_time_ns = ipc::monotonic_ns();
        st = send_until_taken(&client, &mut solver, &m);
    }
    assert_eq!(st.commands_lost, 0, "after the extreme seqs");

    // Four publishers (this client's and three more) far apart in seq, interleaved.
    let nodes: Vec<_> = (0..3)
        .map(|i| ipc::node(&format!("robust_seq_{i}")).expect("node"))
        .collect();
    let services: Vec<_> = nodes
        .iter()
        .map(|n| ipc::open_command(n, &prefix).expect("command"))
        .collect();
    let others: Vec<_> = services
        .iter()
        .map(|s| ipc::publisher(s).expect("publisher"))
        .collect();
    let base = [1u64, 1_000_000, 5, 40_000_000_000];
    let rounds = 200u64;
    for round in 0..rounds {
        for (p, b) in base.iter().enumerate() {
            m.seq = b + round;
            m.send_time_ns = ipc::monotonic_ns();
            let publisher = if p == 0 {
                &client.commands
            } else {
                &others[p - 1]
            };
            ipc::publish(publisher, &m).expect("publish");
        }
        std::thread::sleep(Duration::from_millis(5));
        solver.assert_running();
    }
    // The last one sent (publisher 3's) was taken.
    m.seq = base[3] + rounds;
    let end = Instant::now() + PATIENCE;
    let st = loop {
        m.send_time_ns = ipc::monotonic_ns();
        ipc::publish(&others[2], &m).expect("publish");
        std::thread::sleep(Duration::from_millis(10));
        let s = client.drain();
        if let Some(s) = s.iter().rev().find(|s| s.last_command_seq == m.seq) {
            break *s;
        }
        solver.assert_running();
        assert!(Instant::now() < end, "the last command was never taken");
    };
    let sent = 4 * rounds + 1;
    // Real losses (a queue overwritten while this machine stalled) are possible, but never
    // more than were sent; shared or unbounded sequences counted billions here.
    assert!(
        st.commands_lost <= sent,
        "{} lost of {sent} sent",
        st.commands_lost
    );
    println!(
        "{} received, {} lost of {sent} sent",
        st.commands_received, st.commands_lost
    );
    let status = solver.terminate();
    assert!(status.success(), "{status}: {}", solver.stderr());
}

#[test]
fn a_connection_that_cannot_be_established_is_counted_not_logged() {
    let prefix = prefix("degraded");
    let client = Client::new(&prefix);
    let mut solver = Proc::solver(SIM, &prefix, &[]);
    client.wait_state("from the solver", || solver.assert_running(), |_| true);
    let command = ipc::open_command(&client.node, &prefix).expect("command");
    let mut solver_subscriber = None;
    command.dynamic_config().list_subscribers(|s| {
        solver_subscriber = Some(s.subscriber_id.value());
        sim_ipc::iceoryx2::prelude::CallbackProgression::Stop
    });
    let solver_subscriber = solver_subscriber.expect("the solver's command subscriber");

    // While the solver is stopped, a new publisher connects to its subscriber, and the
    // connection's shared memory is replaced by garbage before the solver opens it.
    solver.signal(libc::SIGSTOP);
    let node = ipc::node("robust_degraded").expect("node");
    let service = ipc::open_command(&node, &prefix).expect("command");
    let publisher = ipc::publisher(&service).expect("publisher");
    // `/dev/shm/iox2_<domain hash>_<publisher port>_<subscriber port>.connection`.
    let suffix = format!(
        "_{}_{}.connection",
        publisher.id().value(),
        solver_subscriber
    );
    let find = || {
        std::fs::read_dir("/dev/shm").ok()?.flatten().find_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            (name.starts_with("iox2_") && name.ends_with(&suffix)).then(|| e.path())
        })
    };
    if find().is_none() {
        // Connected on the first send rather than at creation: the stopped solver cannot
        // open its side in between.
        ipc::publish(&publisher, &CommandMsg::new()).expect("publish");
    }
    let file = find().unwrap_or_else(|| std::path::PathBuf::from(format!("/dev/shm/*{suffix}")));
    let replaced = file.is_file();
    if replaced {
        std::fs::remove_file(&file).expect("remove the connection");
        std::fs::write(&file, [0xA5u8; 64]).expect("write garbage");
    }
    solver.signal(libc::SIGCONT);
    assert!(
        replaced,
        "no connection at {} (iceoryx2 names changed?)",
        file.display()
    );

    let mut m = CommandMsg::new();
    m.seq = 1;
    for _ in 0..50 {
        ipc::publish(&publisher, &m).expect("publish");
        std::thread::sleep(Duration::from_millis(10));
    }
    client.drain();
    client.wait_state(
        "after the failed connection",
        || solver.assert_running(),
        |_| true,
    );
    let status = solver.terminate();
    let (out, err) = (solver.stdout(), solver.stderr());
    assert!(status.success(), "{status}: {err}");
    println!("{out}");
    // Counted (so the failure did happen) ...
    assert!(
        out.contains("connection(s) to peers could not be established"),
        "{out}"
    );
    // ... and nothing of iceoryx2's warning (which formats the whole port, ~9 KB, with
    // system allocations on the solver thread).
    assert!(
        out.contains(", 0 system allocations, 0 system frees"),
        "{out}"
    );
    assert!(
        !err.contains("Unable to establish connection") && err.len() < 2000,
        "{} bytes on stderr:\n{err}",
        err.len()
    );
    let _ = std::fs::remove_file(&file);
}

#[test]
fn only_the_node_counter_segment_is_world_writable() {
    use std::os::unix::fs::PermissionsExt;
    let prefix = prefix("modes");
    let client = Client::new(&prefix);
    let mut solver = Proc::solver(SIM, &prefix, &[]);
    client.wait_state("from the solver", || solver.assert_running(), |_| true);
    let mut open_to_others = Vec::new();
    let mut seen = 0;
    for dir in ["/dev/shm", "/tmp/iceoryx2"] {
        let mut stack = vec![std::path::PathBuf::from(dir)];
        while let Some(d) = stack.pop() {
            let Ok(entries) = std::fs::read_dir(&d) else {
                continue;
            };
            for e in entries.flatten() {
                let p = e.path();
                let Ok(meta) = std::fs::symlink_metadata(&p) else {
                    continue;
                };
                if meta.is_dir() {
                    stack.push(p);
                    continue;
                }
                let name = p.display().to_string();
                if !name.contains("iox2") {
                    continue;
                }
                seen += 1;
                let mode = meta.permissions().mode() & 0o777;
                if mode & 0o022 != 0 {
                    open_to_others.push((name, format!("{mode:o}")));
                }
            }
        }
    }
    assert!(seen > 0, "no iceoryx2 files found");
    // iceoryx2 0.10 creates its node counter (the global management segment) 0666 on
    // purpose and offers no setting for it (docs/ipc-layout.md); nothing else may be. Other
    // iceoryx2 roots on the machine (the gateway tests give each side its own prefix,
    // `iox2<root>_…`) have their own node counter, left behind after they end.
    assert!(
        open_to_others
            .iter()
            .all(|(n, _)| n.starts_with("/dev/shm/iox2")
                && n.contains("_node.")
                && n.ends_with(".global_mgmt")),
        "writable by others: {open_to_others:?}"
    );
    assert!(solver.terminate().success(), "{}", solver.stderr());
}

#[test]
fn a_solver_whose_stdout_reader_went_away_runs_on_and_exits_0() {
    let prefix = prefix("epipe");
    let mut child = Command::new(env!("CARGO_BIN_EXE_sim"))
        .args(["solver", "--prefix", &prefix, "--offline", "--seconds", "2"])
        .current_dir(workspace_root())
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start sim solver");
    // `sim solver | head -0`: the reader goes away before anything is written.
    drop(child.stdout.take());
    let out = child.wait_with_output().expect("wait");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{}: {err}", out.status);
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn the_documented_python_sketch_and_client_open_and_never_create() {
    let doc = std::fs::read_to_string(workspace_root().join("docs/ipc-layout.md")).expect("doc");
    let sketch = doc
        .split("### Python sketch")
        .nth(1)
        .and_then(|s| s.split("```python").nth(1))
        .and_then(|s| s.split("```").next())
        .expect("the Python sketch");
    assert!(
        sketch.contains(".publish_subscribe(CommandMsg).open())"),
        "{sketch}"
    );
    assert!(!sketch.contains("open_or_create"), "{sketch}");
    assert!(sketch.contains("publisher_id"), "{sketch}");
    let client =
        std::fs::read_to_string(workspace_root().join("tests/python/sim_client.py")).expect("py");
    assert!(!client.contains("open_or_create"));
    assert!(client.contains("publisher_id"));
    // The section on what a same-user process can still do exists.
    assert!(doc.contains("## What a same-user process can and cannot do"));
}
