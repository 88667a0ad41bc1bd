//! Heap allocations of the per-step IPC calls the solver makes, once the ports exist, seen by
//! a counting global allocator over 10 000 iterations with a subscriber on every service:
//!
//! - taking the newest command ([`ipc::receive_latest`]) allocates nothing;
//! - every loaned sample costs exactly one small allocation inside iceoryx2 0.10.0
//!   (`SampleMutUninit::new` -> `ChunkMutSharedState::new` -> `Rc::new`, in
//!   `iceoryx2/src/port/details/chunk_mut_shared_state.rs`), freed when the sample is sent.
//!   `publish`/`send_copy` go through the same loan. The test pins "at most one per loan" so
//!   a regression (or an upgrade that removes it) shows; the solver must account for it (see
//!   the report in issue 6).

use sim_ipc::rt::monotonic_ns;
use sim_ipc::{self as ipc, CommandMsg, DiagnosticsMsg, Message};
use sim_testkit::alloc::watched;

#[test]
fn solver_side_ipc_allocations_are_known() {
    let prefix = format!("ipc_test_{}_alloc", std::process::id());
    let node = ipc::node("ipc_test_alloc").unwrap();
    let command_service = ipc::open_command(&node, &prefix).unwrap();
    let state_service = ipc::open_state(&node, &prefix).unwrap();
    let diag_service = ipc::open_diagnostics(&node, &prefix).unwrap();
    // The bridge's and the consumers' ends.
    let bridge = ipc::publisher(&command_service).unwrap();
    let viewer = ipc::subscriber(&state_service, None).unwrap();
    let monitor = ipc::subscriber(&diag_service, None).unwrap();
    // The solver's ends.
    let commands = ipc::subscriber(&command_service, Some(4)).unwrap();
    let states = ipc::publisher(&state_service).unwrap();
    let diagnostics = ipc::publisher(&diag_service).unwrap();

    let (_, seen) = watched(|| std::hint::black_box(vec![1u8; 16]));
    assert!(seen >= 1, "the counting allocator does not count");

    let mut diag = DiagnosticsMsg::new();
    // One solver step's IPC: take the newest command, publish the state in place, and every
    // 100 steps copy out the diagnostics. Returns (allocations in receive, in publishing).
    let mut solver = |i: u64| -> (u64, u64) {
        let (latest, in_receive) = watched(|| {
            ipc::receive_latest(&commands)
                .unwrap()
                .map(|l| l.sample.seq)
        });
        let ((), in_publish) = watched(|| {
            let mut s = ipc::loan(&states).unwrap();
            let st = s.payload_mut();
            st.seq = i + 1;
            st.stamp_ns = monotonic_ns();
            st.last_command_seq = latest.unwrap_or(0);
            ipc::send(s).unwrap();
            diag.step_time.record(i * 1000);
            if i.is_multiple_of(100) {
                diag.seq += 1;
                diag.stamp_ns = monotonic_ns();
                ipc::publish(&diagnostics, &diag).unwrap();
            }
        });
        (in_receive, in_publish)
    };
    let peers = |i: u64| {
        let mut cmd = CommandMsg::new();
        cmd.seq = i + 1;
        cmd.send_time_ns = monotonic_ns();
        ipc::publish(&bridge, &cmd).unwrap();
        if i.is_multiple_of(3) {
            while viewer.receive().unwrap().is_some() {}
            while monitor.receive().unwrap().is_some() {}
        }
    };
    // Warm-up: connections are made on the first sends and receives.
    for i in 0..100 {
        peers(i);
        solver(i);
    }
    let (mut in_receive, mut in_publish, mut loans) = (0, 0, 0);
    for i in 100..10_100 {
        peers(i);
        let (r, p) = solver(i);
        in_receive += r;
        in_publish += p;
        loans += 1 + u64::from(i.is_multiple_of(100));
    }
    println!(
        "solver-side IPC over 10 000 steps: {in_receive} allocations taking commands, \
         {in_publish} publishing {loans} samples"
    );
    assert_eq!(in_receive, 0, "taking the newest command allocated");
    assert!(
        in_publish <= loans,
        "more than one allocation per loaned sample: {in_publish} for {loans} loans"
    );
}
