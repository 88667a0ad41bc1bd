//! Real-time latency of the solver process and its command path, each figure next to its
//! reference measured in the same run.
//!
//! ```sh
//! apt-get install -y rt-tests                      # cyclictest
//! cargo build --release -p sim -p sim-benches
//! target/release/rt_latency [--seconds 60] [--solver-core 1] [--client-core 0]
//! ```
//!
//! 1. Machine noise: a thread spins on each core for 5 s and counts pauses over 50 µs
//!    (host steal), before and after the run.
//! 2. The local reference ([`sim_benches::local_ref`]): a counter passed through one cache
//!    line between two pinned threads (the physical floor), raw iceoryx2 with the settings
//!    and the timing of iceoryx2's own `benchmarks/publish-subscribe` (64 bytes, many round
//!    trips timed together) and at our message sizes, and our command path, state path and
//!    command -> state pair timed the same way. Ratios to the cache line and to iceoryx2.
//! 3. Raw iceoryx2 one-way latency between two processes (a `[u64; 22]`, 176 bytes, default
//!    service and port settings) against our command path (a `CommandMsg` through
//!    `sim_ipc` with its service settings, `publish` -> `receive_latest` -> the
//!    solver's command check, echoed back in a `StateMsg` loaned and written in place):
//!    interleaved blocks, the echo process busy-polls on the solver core, the sender on the
//!    client core. Ratio ours / raw at p50 and p99.
//! 4. Command -> state round trip through `sim solver` at 1 kHz for `--seconds`: a command at
//!    a random phase of each millisecond (a fixed phase would measure one point of the
//!    solver's period), busy-poll for the first state that echoes it. Split into the wait
//!    for the solver's next tick and tick -> state received. The solver's own wake-up
//!    lateness histogram comes from its diagnostics.
//! 5. `cyclictest` (rt-tests) on the solver core at the same priority and interval, for the
//!    same time, with the same busy client load on the other core: p99 ratio of the solver's
//!    lateness to cyclictest's.
//!
//! Nothing here is asserted: the figures are printed, ratios included, tails and all.

use sim_ipc::iceoryx2;
use sim_ipc::iceoryx2::prelude::*;
use sim_ipc::rt::{
    LatencyHistogram, OverrunPolicy, PeriodicTimer, allow_all_cores, current_scheduling,
    monotonic_ns, pin_to_core, set_fifo_priority, set_other_scheduling, sleep_until,
};
use sim_ipc::{self as ipc, CommandMsg, CommandSource, DiagnosticsMsg, Message, StateMsg};
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

type Raw = [u64; 22];
/// `SCHED_FIFO` (Linux).
const FIFO: i32 = 1;
/// Priority of the measuring threads: above everything else here, below the solver (80).
const CLIENT_PRIORITY: i32 = 70;
const STOP: u64 = u64::MAX;

/// rt_latency - the solver's loop latency and the IPC round trip on this machine
#[derive(clap::Parser)]
#[command(name = "rt_latency", version)]
struct Opts {
    /// Measuring time, s
    #[arg(long, value_name = "S", default_value_t = 60.0)]
    seconds: f64,
    /// The solver's core
    #[arg(long, value_name = "N", default_value_t = 1)]
    solver_core: usize,
    /// The measuring client's core
    #[arg(long, value_name = "N", default_value_t = 0)]
    client_core: usize,
    /// Ping-pong blocks
    #[arg(long = "blocks", value_name = "N", default_value_t = 10)]
    pingpong_blocks: usize,
    /// Ping-pongs per block
    #[arg(skip = 2000_usize)]
    pingpong_per_block: usize,
    /// Internal: this process is an echo child (KIND PREFIX CORE)
    #[arg(long, num_args = 3, value_names = ["KIND", "PREFIX", "CORE"], hide = true)]
    echo: Option<Vec<String>>,
}

fn us(ns: u64) -> f64 {
    ns as f64 / 1e3
}

fn fmt_hist(h: &LatencyHistogram) -> String {
    let s = h.summary();
    format!(
        "n {:>6}  p50 {:>8.1}  p99 {:>8.1}  p99.9 {:>9.1}  max {:>9.1} us",
        s.count,
        us(s.p50),
        us(s.p99),
        us(s.p999),
        us(s.max)
    )
}

/// Pauses over 50 µs seen by a thread spinning on `core` for `secs`.
fn noise(core: usize, secs: f64) -> (u64, u64, u64) {
    let h = std::thread::spawn(move || {
        let _ = allow_all_cores();
        if let Err(e) = pin_to_core(core) {
            eprintln!("noise probe: {e}");
        }
        let end = monotonic_ns() + (secs * 1e9) as u64;
        let (mut count, mut longest, mut total) = (0u64, 0u64, 0u64);
        let mut last = monotonic_ns();
        while last < end {
            let now = monotonic_ns();
            let gap = now - last;
            if gap > 50_000 {
                count += 1;
                total += gap;
                longest = longest.max(gap);
            }
            last = now;
        }
        (count, longest, total)
    });
    h.join().unwrap_or((0, 0, 0))
}

fn print_noise(label: &str, cores: &[usize]) {
    for &c in cores {
        let (n, longest, total) = noise(c, 5.0);
        println!(
            "noise {label}, core {c}: {n} pauses > 50 us in 5 s, longest {:.2} ms, {:.2} % of the time lost",
            longest as f64 / 1e6,
            total as f64 / 5e9 * 100.0
        );
    }
}

/// The echo process of the ping-pong: busy-polls and answers every message.
fn run_echo(kind: &str, prefix: &str, core: usize) -> Result<(), String> {
    pin_to_core(core).map_err(|e| e.to_string())?;
    if let Err(e) = set_fifo_priority(CLIENT_PRIORITY) {
        eprintln!("rt_latency echo: {e}; measuring at SCHED_OTHER");
    }
    // Busy-polls while messages come; after 2 ms without one it naps 20 ms, so that a
    // SCHED_FIFO poller never runs into the kernel's real-time throttling between blocks.
    let mut idle_since = monotonic_ns();
    let mut nap = move |got: bool| {
        let now = monotonic_ns();
        if got {
            idle_since = now;
        } else if now - idle_since > 2_000_000 {
            let _ = sleep_until(now + 20_000_000);
            idle_since = monotonic_ns();
        }
    };
    let node = ipc::node("rt_latency_echo").map_err(|e| e.to_string())?;
    let deadline = Instant::now() + Duration::from_secs(300);
    match kind {
        "raw" => {
            let ping = node
                .service_builder(
                    &format!("{prefix}/raw_ping")
                        .as_str()
                        .try_into()
                        .map_err(|e| format!("{e:?}"))?,
                )
                .publish_subscribe::<Raw>()
                .open_or_create()
                .map_err(|e| format!("{e:?}"))?;
            let pong = node
                .service_builder(
                    &format!("{prefix}/raw_pong")
                        .as_str()
                        .try_into()
                        .map_err(|e| format!("{e:?}"))?,
                )
                .publish_subscribe::<Raw>()
                .open_or_create()
                .map_err(|e| format!("{e:?}"))?;
            let sub = ping
                .subscriber_builder()
                .create()
                .map_err(|e| format!("{e:?}"))?;
            let publ = pong
                .publisher_builder()
                .create()
                .map_err(|e| format!("{e:?}"))?;
            while Instant::now() < deadline {
                let got = sub.receive().map_err(|e| format!("{e:?}"))?;
                nap(got.is_some());
                if let Some(s) = got {
                    let now = monotonic_ns();
                    let mut m = *s;
                    drop(s);
                    if m[0] == STOP {
                        return Ok(());
                    }
                    m[2] = now;
                    let sample = publ.loan_uninit().map_err(|e| format!("{e:?}"))?;
                    sample
                        .write_payload(m)
                        .send()
                        .map_err(|e| format!("{e:?}"))?;
                }
            }
        }
        _ => {
            let commands = ipc::subscriber(
                &ipc::open_command(&node, prefix).map_err(|e| e.to_string())?,
                None,
            )
            .map_err(|e| e.to_string())?;
            let states =
                ipc::publisher(&ipc::open_state(&node, prefix).map_err(|e| e.to_string())?)
                    .map_err(|e| e.to_string())?;
            let mut gate = sim_session::command::CommandGate::new(u64::MAX);
            while Instant::now() < deadline {
                let got = ipc::receive_latest(&commands).map_err(|e| e.to_string())?;
                nap(got.is_some());
                if let Some(latest) = got {
                    let now = monotonic_ns();
                    gate.take(&latest.sample, now);
                    drop(latest);
                    let Some(t) = gate.last().copied() else {
                        continue;
                    };
                    if t.seq == STOP {
                        return Ok(());
                    }
                    let mut s = ipc::loan(&states).map_err(|e| e.to_string())?;
                    let st: &mut StateMsg = s.payload_mut();
                    st.seq = t.seq;
                    st.last_command_seq = t.seq;
                    st.last_command_send_time_ns = t.send_time_ns;
                    st.last_command_recv_ns = t.recv_ns;
                    st.stamp_ns = monotonic_ns();
                    ipc::send(s).map_err(|e| e.to_string())?;
                }
            }
        }
    }
    Err("echo: no stop message within 300 s".to_owned())
}

struct Kid(Option<Child>);

impl Kid {
    /// Spawns with every core allowed (a child inherits the spawning thread's affinity), then
    /// pins this thread back to `repin`.
    /// Also spawns as `SCHED_OTHER` (a child inherits the policy too) and restores this
    /// thread's policy afterwards.
    fn spawn(cmd: &mut Command, repin: usize) -> Result<Kid, String> {
        let (policy, prio) = current_scheduling().map_err(|e| e.to_string())?;
        allow_all_cores().map_err(|e| e.to_string())?;
        let _ = set_other_scheduling();
        let kid = cmd
            .spawn()
            .map(|c| Kid(Some(c)))
            .map_err(|e| format!("spawn: {e}"));
        pin_to_core(repin).map_err(|e| e.to_string())?;
        if policy == FIFO {
            let _ = set_fifo_priority(prio);
        }
        kid
    }
    fn pid(&self) -> i32 {
        self.0.as_ref().map_or(-1, |c| c.id() as i32)
    }
    fn wait(&mut self, grace: Duration) {
        if let Some(mut c) = self.0.take() {
            let end = Instant::now() + grace;
            while Instant::now() < end {
                if let Ok(Some(_)) = c.try_wait() {
                    return;
                }
                std::thread::sleep(Duration::from_millis(10));
            }
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

impl Drop for Kid {
    fn drop(&mut self) {
        if let Some(mut c) = self.0.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

fn echo_child(kind: &str, prefix: &str, core: usize, repin: usize) -> Result<Kid, String> {
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    Kid::spawn(
        Command::new(exe)
            .args(["--echo", kind, prefix, &core.to_string()])
            .stdout(Stdio::inherit())
            .stderr(Stdio::inherit()),
        repin,
    )
}

/// One ping-pong block; returns one-way latencies (sender -> echo's receive).
fn pingpong_raw(
    publ: &iceoryx2::port::publisher::Publisher<ipc::Ipc, Raw, ()>,
    sub: &iceoryx2::port::subscriber::Subscriber<ipc::Ipc, Raw, ()>,
    seq0: u64,
    n: usize,
    h: &mut LatencyHistogram,
) -> Result<(), String> {
    for i in 0..n as u64 {
        let seq = seq0 + i;
        let mut m: Raw = [0; 22];
        m[0] = seq;
        m[1] = monotonic_ns();
        let s = publ.loan_uninit().map_err(|e| format!("{e:?}"))?;
        s.write_payload(m).send().map_err(|e| format!("{e:?}"))?;
        let end = Instant::now() + Duration::from_secs(5);
        loop {
            if let Some(r) = sub.receive().map_err(|e| format!("{e:?}"))?
                && r[0] == seq
            {
                h.record(r[2].saturating_sub(r[1]));
                break;
            }
            if Instant::now() > end {
                return Err(format!("raw echo of {seq} lost"));
            }
        }
        // ~20 µs between messages so each one finds the echo polling.
        let until = monotonic_ns() + 20_000;
        while monotonic_ns() < until {
            std::hint::spin_loop();
        }
    }
    Ok(())
}

fn pingpong_ours(
    publ: &iceoryx2::port::publisher::Publisher<ipc::Ipc, CommandMsg, ()>,
    sub: &iceoryx2::port::subscriber::Subscriber<ipc::Ipc, StateMsg, ()>,
    seq0: u64,
    n: usize,
    h: &mut LatencyHistogram,
) -> Result<(), String> {
    let mut c = CommandMsg::new();
    c.source = CommandSource::Test as u32;
    for i in 0..n as u64 {
        c.seq = seq0 + i;
        c.channels[0] = 0.1;
        c.send_time_ns = monotonic_ns();
        ipc::publish(publ, &c).map_err(|e| e.to_string())?;
        let end = Instant::now() + Duration::from_secs(5);
        loop {
            if let Some(r) = sub.receive().map_err(|e| format!("{e:?}"))?
                && r.last_command_seq == c.seq
            {
                h.record(
                    r.last_command_recv_ns
                        .saturating_sub(r.last_command_send_time_ns),
                );
                break;
            }
            if Instant::now() > end {
                return Err(format!("echo of command {} lost", c.seq));
            }
        }
        let until = monotonic_ns() + 20_000;
        while monotonic_ns() < until {
            std::hint::spin_loop();
        }
    }
    Ok(())
}

fn ipc_reference(o: &Opts) -> Result<(LatencyHistogram, LatencyHistogram), String> {
    let pid = std::process::id();
    let raw_prefix = format!("rtlat_{pid}_raw");
    let our_prefix = format!("rtlat_{pid}_ours");
    let node = ipc::node("rt_latency").map_err(|e| e.to_string())?;
    let name = |s: String| -> Result<ServiceName, String> {
        s.as_str().try_into().map_err(|e| format!("{e:?}"))
    };
    let ping = node
        .service_builder(&name(format!("{raw_prefix}/raw_ping"))?)
        .publish_subscribe::<Raw>()
        .open_or_create()
        .map_err(|e| format!("{e:?}"))?;
    let pong = node
        .service_builder(&name(format!("{raw_prefix}/raw_pong"))?)
        .publish_subscribe::<Raw>()
        .open_or_create()
        .map_err(|e| format!("{e:?}"))?;
    let raw_pub = ping
        .publisher_builder()
        .create()
        .map_err(|e| format!("{e:?}"))?;
    let raw_sub = pong
        .subscriber_builder()
        .create()
        .map_err(|e| format!("{e:?}"))?;
    let our_pub =
        ipc::publisher(&ipc::open_command(&node, &our_prefix).map_err(|e| e.to_string())?)
            .map_err(|e| e.to_string())?;
    let our_sub = ipc::subscriber(
        &ipc::open_state(&node, &our_prefix).map_err(|e| e.to_string())?,
        None,
    )
    .map_err(|e| e.to_string())?;
    let mut raw_kid = echo_child("raw", &raw_prefix, o.solver_core, o.client_core)?;
    let mut our_kid = echo_child("ours", &our_prefix, o.solver_core, o.client_core)?;
    // Wait until both echoes answer (connections are made on first use).
    let (mut raw_h, mut our_h) = (LatencyHistogram::new(), LatencyHistogram::new());
    let mut warm = LatencyHistogram::new();
    let start = Instant::now();
    loop {
        let a = pingpong_raw(&raw_pub, &raw_sub, 1, 1, &mut warm);
        let b = pingpong_ours(&our_pub, &our_sub, 1, 1, &mut warm);
        if a.is_ok() && b.is_ok() {
            break;
        }
        if start.elapsed() > Duration::from_secs(30) {
            return Err("the echo processes did not answer".to_owned());
        }
    }
    let mut seq = 10;
    if let Err(e) = set_fifo_priority(CLIENT_PRIORITY) {
        println!("(sender at SCHED_OTHER: {e})");
    }
    // Blocks alternate so that drifts of the machine hit both alike; each starts with 50
    // unrecorded messages (the echo may be napping) and is followed by a 100 ms pause.
    let n = o.pingpong_per_block;
    for _ in 0..o.pingpong_blocks {
        pingpong_raw(&raw_pub, &raw_sub, seq, 50, &mut warm)?;
        pingpong_raw(&raw_pub, &raw_sub, seq + 50, n, &mut raw_h)?;
        seq += n as u64 + 50;
        std::thread::sleep(Duration::from_millis(100));
        pingpong_ours(&our_pub, &our_sub, seq, 50, &mut warm)?;
        pingpong_ours(&our_pub, &our_sub, seq + 50, n, &mut our_h)?;
        seq += n as u64 + 50;
        std::thread::sleep(Duration::from_millis(100));
    }
    let _ = set_other_scheduling();
    let mut stop: Raw = [0; 22];
    stop[0] = STOP;
    for _ in 0..10 {
        if let Ok(s) = raw_pub.loan_uninit() {
            let _ = s.write_payload(stop).send();
        }
        let mut c = CommandMsg::new();
        c.seq = STOP;
        let _ = ipc::publish(&our_pub, &c);
        std::thread::sleep(Duration::from_millis(5));
    }
    raw_kid.wait(Duration::from_secs(5));
    our_kid.wait(Duration::from_secs(5));
    Ok((raw_h, our_h))
}

struct RoundTrip {
    total: LatencyHistogram,
    wait_for_tick: LatencyHistogram,
    tick_to_client: LatencyHistogram,
    lost: u64,
    /// Periods whose send time had passed when the client got to it.
    late_sends: u64,
    diag: DiagnosticsMsg,
}

fn sim_round_trip(o: &Opts) -> Result<RoundTrip, String> {
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let sim = exe.with_file_name("sim");
    if !sim.is_file() {
        return Err(format!(
            "{} not found: cargo build --release -p sim",
            sim.display()
        ));
    }
    let prefix = format!("rtlat_{}_sim", std::process::id());
    let node = ipc::node("rt_latency_client").map_err(|e| e.to_string())?;
    let commands = ipc::publisher(&ipc::open_command(&node, &prefix).map_err(|e| e.to_string())?)
        .map_err(|e| e.to_string())?;
    let states = ipc::subscriber(
        &ipc::open_state(&node, &prefix).map_err(|e| e.to_string())?,
        None,
    )
    .map_err(|e| e.to_string())?;
    let diags = ipc::subscriber(
        &ipc::open_diagnostics(&node, &prefix).map_err(|e| e.to_string())?,
        None,
    )
    .map_err(|e| e.to_string())?;
    let root = exe
        .parent()
        .and_then(|p| p.parent())
        .and_then(|p| p.parent())
        .map(std::path::Path::to_path_buf)
        .unwrap_or_else(|| ".".into());
    let mut solver = Kid::spawn(
        Command::new(&sim)
            .args([
                "solver",
                "--prefix",
                &prefix,
                "--core",
                &o.solver_core.to_string(),
                "--priority",
                "80",
                "--rate",
                "1000",
                "--watchdog-ms",
                "1000",
            ])
            .current_dir(&root)
            .stdout(Stdio::inherit())
            .stderr(Stdio::inherit()),
        o.client_core,
    )?;
    let _ = solver.pid();
    let start = Instant::now();
    while states.receive().map_err(|e| format!("{e:?}"))?.is_none() {
        if start.elapsed() > Duration::from_secs(60) {
            return Err("the solver published nothing within 60 s".to_owned());
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    // Warm-up: connections, caches.
    std::thread::sleep(Duration::from_millis(500));
    while ipc::receive_latest(&states)
        .map_err(|e| e.to_string())?
        .is_some()
    {}

    // One command every 2 ms at a random phase in the first 0.95 ms: its echo (at most one
    // solver period later) is in before the next one, and the phase is independent of the
    // solver's tick grid.
    if let Err(e) = set_fifo_priority(CLIENT_PRIORITY) {
        println!("(client at SCHED_OTHER: {e})");
    }
    let mut timer =
        PeriodicTimer::new(2_000_000, 0, OverrunPolicy::Skip).map_err(|e| e.to_string())?;
    timer.start().map_err(|e| e.to_string())?;
    let n = (o.seconds * 500.0) as u64;
    let mut rng = 0x9e37_79b9_7f4a_7c15u64;
    let mut r = RoundTrip {
        total: LatencyHistogram::new(),
        wait_for_tick: LatencyHistogram::new(),
        tick_to_client: LatencyHistogram::new(),
        lost: 0,
        late_sends: 0,
        diag: DiagnosticsMsg::new(),
    };
    let mut cmd = CommandMsg::new();
    cmd.source = CommandSource::Test as u32;
    for seq in 1..=n {
        let tick = timer.wait().map_err(|e| e.to_string())?;
        rng = rng
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let at = tick.deadline_ns + (rng >> 33) % 950_000;
        if monotonic_ns() >= at {
            r.late_sends += 1;
        }
        sleep_until(at).map_err(|e| e.to_string())?;
        cmd.seq = seq;
        cmd.channels[0] = 0.2 * ((seq as f64) * 2e-3).sin();
        cmd.send_time_ns = monotonic_ns();
        ipc::publish(&commands, &cmd).map_err(|e| e.to_string())?;
        let give_up = cmd.send_time_ns + 50_000_000;
        loop {
            if let Some(s) = states.receive().map_err(|e| format!("{e:?}"))?
                && s.last_command_seq >= seq
            {
                let now = monotonic_ns();
                if s.last_command_seq == seq {
                    r.total.record(now - cmd.send_time_ns);
                    r.wait_for_tick
                        .record(s.last_command_recv_ns.saturating_sub(cmd.send_time_ns));
                    r.tick_to_client
                        .record(now.saturating_sub(s.last_command_recv_ns));
                } else {
                    r.lost += 1;
                }
                break;
            }
            if monotonic_ns() > give_up {
                r.lost += 1;
                break;
            }
        }
    }
    let _ = set_other_scheduling();
    // The diagnostics over the measured span: the newest minus the one at its start is not
    // available from cumulative histograms, so the solver's whole run is reported (warm-up
    // included, 0.5 s of 60).
    while let Ok(Some(d)) = diags.receive() {
        r.diag = *d;
    }
    let _ = Command::new("kill")
        .args(["-TERM", &solver.pid().to_string()])
        .status();
    solver.wait(Duration::from_secs(10));
    while let Ok(Some(d)) = diags.receive() {
        r.diag = *d;
    }
    Ok(r)
}

/// cyclictest's wake-up latency histogram (µs bins) over `seconds` on `core`.
fn cyclictest(o: &Opts) -> Result<(LatencyHistogram, String), String> {
    let stop = Arc::new(AtomicBool::new(false));
    // The same busy client load on the other core as during the solver run.
    let load = {
        let stop = Arc::clone(&stop);
        let core = o.client_core;
        std::thread::spawn(move || {
            let _ = pin_to_core(core);
            while !stop.load(Ordering::Relaxed) {
                std::hint::black_box(monotonic_ns());
            }
        })
    };
    let secs = o.seconds.round().max(1.0) as u64;
    let args = [
        "-m".to_owned(),
        "-p".to_owned(),
        "80".to_owned(),
        "-a".to_owned(),
        o.solver_core.to_string(),
        "-t".to_owned(),
        "1".to_owned(),
        "-i".to_owned(),
        "1000".to_owned(),
        "-D".to_owned(),
        format!("{secs}s"),
        "-h".to_owned(),
        "100000".to_owned(),
        "-q".to_owned(),
    ];
    let _ = allow_all_cores();
    let out = Command::new("cyclictest").args(&args).output();
    let _ = pin_to_core(o.client_core);
    stop.store(true, Ordering::Relaxed);
    let _ = load.join();
    let out = out.map_err(|e| format!("cyclictest: {e} (apt-get install -y rt-tests)"))?;
    if !out.status.success() {
        return Err(format!(
            "cyclictest failed: {}",
            String::from_utf8_lossy(&out.stderr)
        ));
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let mut h = LatencyHistogram::new();
    let mut overflow = 0u64;
    let mut max_us = 0u64;
    for line in text.lines() {
        if let Some(rest) = line.strip_prefix("# Histogram Overflows:") {
            overflow = rest
                .split_whitespace()
                .next()
                .and_then(|v| v.parse().ok())
                .unwrap_or(0);
        }
        if let Some(rest) = line.strip_prefix("# Max Latencies:") {
            max_us = rest
                .split_whitespace()
                .next()
                .and_then(|v| v.parse().ok())
                .unwrap_or(0);
        }
        if line.starts_with('#') {
            continue;
        }
        let mut f = line.split_whitespace();
        if let (Some(a), Some(b)) = (f.next(), f.next())
            && let (Ok(lat), Ok(count)) = (a.parse::<u64>(), b.parse::<u64>())
        {
            // Bin `lat` µs holds [lat, lat + 1) µs: recorded at its middle.
            for _ in 0..count {
                h.record(lat * 1000 + 500);
            }
        }
    }
    for _ in 0..overflow {
        h.record(max_us * 1000);
    }
    Ok((h, format!("cyclictest {}", args.join(" "))))
}

fn main() {
    let o = <Opts as clap::Parser>::parse();
    if let Some(echo) = &o.echo {
        let (kind, prefix) = (&echo[0], &echo[1]);
        let Ok(core) = echo[2].parse::<usize>() else {
            eprintln!(
                "rt_latency: --echo KIND PREFIX CORE: '{}' is not a core",
                echo[2]
            );
            std::process::exit(2);
        };
        if let Err(e) = run_echo(kind, prefix, core) {
            eprintln!("rt_latency echo: {e}");
            std::process::exit(1);
        }
        return;
    }
    if let Err(e) = run(&o) {
        eprintln!("rt_latency: {e}");
        std::process::exit(1);
    }
}

/// Section 2: the local reference ([`sim_benches::local_ref`]): the cache-line floor, raw
/// iceoryx2 timed as iceoryx2's own benchmark times it, and our paths timed the same way.
fn local_reference(o: &Opts) {
    let s = sim_benches::local_ref::Setup {
        core_a: o.client_core,
        core_b: o.solver_core,
        n: 50_000,
        blocks: 5,
        priority: CLIENT_PRIORITY,
    };
    println!(
        "\n== the local reference: one-way = time of {} round trips / 2n (no clock read per \
         message), two threads pinned to cores {} and {}, SCHED_FIFO {}, {} interleaved blocks",
        s.n, s.core_a, s.core_b, s.priority, s.blocks
    );
    let figs = sim_benches::local_ref::measure(&s);
    for f in &figs {
        println!(
            "{:<44} one-way median {:>7.3} us  fastest {:>7.3} us",
            f.label,
            f.median_ns() / 1e3,
            f.best_ns() / 1e3
        );
    }
    let line = figs[0].median_ns();
    let raw64 = figs[1].median_ns();
    for f in &figs[4..] {
        println!(
            "{:<44} / cache line {:>5.2} (goal <= 4), / raw iceoryx2 64 B {:>5.2}",
            f.label,
            f.median_ns() / line,
            f.median_ns() / raw64
        );
    }
}

fn run(o: &Opts) -> Result<(), String> {
    println!(
        "rt_latency: solver core {}, client core {}, {} s at 1 kHz; {} cores",
        o.solver_core,
        o.client_core,
        o.seconds,
        std::thread::available_parallelism().map_or(0, |n| n.get())
    );
    pin_to_core(o.client_core).map_err(|e| e.to_string())?;
    print_noise("before", &[o.client_core, o.solver_core]);

    local_reference(o);

    println!(
        "\n== one-way latency between two processes, busy-polled, {} interleaved blocks of {}",
        o.pingpong_blocks, o.pingpong_per_block
    );
    let (raw, ours) = ipc_reference(o)?;
    println!("raw iceoryx2 [u64; 22], defaults  {}", fmt_hist(&raw));
    println!("our command path (CommandMsg)     {}", fmt_hist(&ours));
    let (rs, os) = (raw.summary(), ours.summary());
    println!(
        "ratio ours / raw: p50 {:.2}, p99 {:.2} (goal <= 1.2)",
        os.p50 as f64 / rs.p50.max(1) as f64,
        os.p99 as f64 / rs.p99.max(1) as f64
    );

    println!(
        "\n== command -> state round trip through `sim solver` at 1 kHz, {} s: one command every 2 ms at a random phase",
        o.seconds
    );
    let rt = sim_round_trip(o)?;
    println!(
        "round trip (send -> echoing state received)  {}",
        fmt_hist(&rt.total)
    );
    println!(
        "  of which waiting for the next tick        {}",
        fmt_hist(&rt.wait_for_tick)
    );
    println!(
        "  of which tick -> state at the client      {}",
        fmt_hist(&rt.tick_to_client)
    );
    let t = rt.total.summary();
    println!(
        "round trip p99 {:.1} us vs goal one period + 50 us = 1050 us: {}; commands without echo within 50 ms: {}; sends past their time: {}",
        us(t.p99),
        if t.p99 <= 1_050_000 { "met" } else { "NOT met" },
        rt.lost,
        rt.late_sends
    );
    let d = &rt.diag;
    println!(
        "solver over its run: {} steps, overruns {}, missed deadlines {}, system allocator calls {}",
        d.steps, d.overruns, d.missed_deadlines, d.solver_allocations
    );
    println!(
        "solver step time (wake-up -> state sent)    {}",
        fmt_hist(&d.step_time)
    );
    println!(
        "solver wake-up lateness                     {}",
        fmt_hist(&d.lateness)
    );

    println!(
        "\n== cyclictest on core {}, same priority, interval and load",
        o.solver_core
    );
    let (cyc, cmdline) = cyclictest(o)?;
    println!("{cmdline}");
    println!(
        "cyclictest wake-up latency (1 us bins)      {}",
        fmt_hist(&cyc)
    );
    let (sl, cl) = (d.lateness.summary(), cyc.summary());
    println!(
        "ratio solver lateness / cyclictest: p50 {:.2}, p99 {:.2} (goal <= 1.2), max {:.2}",
        sl.p50 as f64 / cl.p50.max(1) as f64,
        sl.p99 as f64 / cl.p99.max(1) as f64,
        sl.max as f64 / cl.max.max(1) as f64
    );
    println!();
    print_noise("after", &[o.client_core, o.solver_core]);
    Ok(())
}
