//! The cross-host path (issue 20): command -> state round trip through the solver and two
//! gateways over a veth pair between two network namespaces, against a raw Zenoh
//! ping-pong between the same two namespaces in the same run; the state's throughput at
//! 1 kHz with the harvester (the largest model) and the CPU use of each gateway.
//!
//! ```sh
//! cargo build --release -p sim -p sim-gateway -p sim-benches
//! target/release/gateway_latency [--seconds 20] [--poll-us 200,20]   # as root
//! ```
//!
//! Needs root (it makes the namespaces `gwbenchNa`/`gwbenchNb` and a veth pair, removed at
//! the end); without it, it says why and runs both hosts on the loopback interface (the
//! figures are then loopback figures, and say so). Each host has its own iceoryx2 root, so
//! nothing passes through shared memory between them; the two namespaces share the
//! machine's `CLOCK_MONOTONIC`, so one-way legs are measured directly.
//!
//! In one run, with one `sim solver --model models/harvester` (core 1, `SCHED_FIFO` 80, as
//! in `rt_latency`) on host A:
//! 1. Raw Zenoh: a ping on host B puts a `CommandMsg`-sized payload, a pong on host A
//!    answers from its subscriber's callback with a `StateMsg`-sized one (as zenoh's own
//!    `z_ping` / `z_pong`), with the zenoh crate and the Zenoh configuration of the gateways
//!    (`sim_gateway::link`, peer mode, TCP, the same publisher QoS), one ping every 2 ms
//!    at a random phase, each round trip timed.
//! 2. Local: the command -> state round trip of `rt_latency` (a command every 2 ms at a
//!    random phase, busy-poll for the first state that echoes it) by a client on host A.
//! 3. Remote, for each `--poll-us`: gateways on both hosts, the same client on host B; the
//!    round trip split into the command leg (send -> the solver took it: transport and the
//!    wait for the tick) and the state leg (the solver published -> the state at the client
//!    on host B: transport only); every state the client sees counted (throughput, gaps),
//!    each gateway's CPU time from `/proc/PID/stat` over the phase.
//!
//! The goals: the gateways' added round trip (remote minus local, p50) within 1.2 x raw
//! Zenoh's p50, and the remote p99 under one solver period + raw Zenoh's p99. Nothing is
//! asserted; the figures are printed.

use sim_gateway::config::Config;
use sim_gateway::zenoh;
use sim_gateway::zenoh::Wait;
use sim_ipc::rt::{
    LatencyHistogram, OverrunPolicy, PeriodicTimer, monotonic_ns, pin_to_core, sleep_until,
};
use sim_ipc::{self as ipc, CommandMsg, CommandSource, Message, StateMsg};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const PERIOD_NS: u64 = 1_000_000;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let r = match args.first().map(String::as_str) {
        Some("--zenoh-pong") => zenoh_pong(&args[1..]),
        Some("--zenoh-ping") => zenoh_ping(&args[1..]),
        Some("--client") => client(&args[1..]),
        _ => parent(&args),
    };
    if let Err(e) = r {
        eprintln!("gateway_latency: {e}");
        std::process::exit(1);
    }
}

fn arg<'a>(a: &'a [String], i: usize, what: &str) -> Result<&'a str, String> {
    a.get(i)
        .map(String::as_str)
        .ok_or_else(|| format!("missing {what}"))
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

// ---- children -------------------------------------------------------------------------

fn open_zenoh(cfg: &Path) -> Result<zenoh::Session, String> {
    let c = Config::load(cfg).map_err(|e| e.to_string())?;
    sim_gateway::link::open(&c).map_err(|e| e.to_string())
}

fn publisher(
    z: &zenoh::Session,
    key: &str,
    priority: zenoh::qos::Priority,
) -> Result<zenoh::pubsub::Publisher<'static>, String> {
    // The gateway's publisher QoS (io-bridge/gateway/src/run.rs, `outbound`).
    z.declare_publisher(key.to_owned())
        .congestion_control(zenoh::qos::CongestionControl::Drop)
        .priority(priority)
        .express(true)
        .wait()
        .map_err(|e| e.to_string())
}

/// `--zenoh-pong CONFIG KEY SECONDS`: answers every ping with a state-sized payload.
fn zenoh_pong(a: &[String]) -> Result<(), String> {
    let z = open_zenoh(Path::new(arg(a, 0, "config")?))?;
    let key = arg(a, 1, "key")?.to_owned();
    let secs: f64 = arg(a, 2, "seconds")?.parse().map_err(|_| "seconds")?;
    let publ = publisher(&z, &format!("{key}/pong"), zenoh::qos::Priority::RealTime)?;
    let reply = vec![0u8; size_of::<StateMsg>()];
    let _sub = z
        .declare_subscriber(format!("{key}/ping"))
        .callback(move |s: zenoh::sample::Sample| {
            let mut r = reply.clone();
            let p = s.payload().to_bytes();
            r[..8].copy_from_slice(&p[..8]);
            let _ = publ.put(r).wait();
        })
        .wait()
        .map_err(|e| e.to_string())?;
    println!("pong: ready");
    std::thread::sleep(Duration::from_secs_f64(secs));
    Ok(())
}

/// `--zenoh-ping CONFIG KEY N OUT`: `N` pings, one every 2 ms at a random phase; writes
/// each round trip (ns) to OUT.
fn zenoh_ping(a: &[String]) -> Result<(), String> {
    let z = open_zenoh(Path::new(arg(a, 0, "config")?))?;
    let key = arg(a, 1, "key")?.to_owned();
    let n: u64 = arg(a, 2, "count")?.parse().map_err(|_| "count")?;
    let out = PathBuf::from(arg(a, 3, "output")?);
    let _ = pin_to_core(0);
    let publ = publisher(
        &z,
        &format!("{key}/ping"),
        zenoh::qos::Priority::InteractiveHigh,
    )?;
    let sub = z
        .declare_subscriber(format!("{key}/pong"))
        .wait()
        .map_err(|e| e.to_string())?;
    let mut payload = vec![0u8; size_of::<CommandMsg>()];
    let round = |seq: u64, payload: &mut Vec<u8>| -> Option<u64> {
        payload[..8].copy_from_slice(&seq.to_le_bytes());
        let t0 = monotonic_ns();
        publ.put(payload.clone()).wait().ok()?;
        loop {
            let s = sub.recv_timeout(Duration::from_millis(200)).ok()??;
            let p = s.payload().to_bytes();
            if p.len() >= 8 && u64::from_le_bytes(p[..8].try_into().ok()?) == seq {
                return Some(monotonic_ns() - t0);
            }
        }
    };
    // Until the pong answers (the link is up and the subscriptions are known).
    let start = Instant::now();
    let mut seq = 1u64;
    while round(seq, &mut payload).is_none() {
        seq += 1;
        if start.elapsed() > Duration::from_secs(30) {
            return Err("no pong within 30 s".to_owned());
        }
    }
    for _ in 0..100 {
        seq += 1;
        round(seq, &mut payload);
    }
    let mut timer =
        PeriodicTimer::new(2 * PERIOD_NS, 0, OverrunPolicy::Skip).map_err(|e| e.to_string())?;
    timer.start().map_err(|e| e.to_string())?;
    let mut rng = 0x2545_f491_4f6c_dd1du64;
    let mut text = String::new();
    let mut lost = 0;
    for _ in 0..n {
        let tick = timer.wait().map_err(|e| e.to_string())?;
        rng = rng
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        sleep_until(tick.deadline_ns + (rng >> 33) % 950_000).map_err(|e| e.to_string())?;
        seq += 1;
        match round(seq, &mut payload) {
            Some(rtt) => text.push_str(&format!("{rtt}\n")),
            None => lost += 1,
        }
    }
    text.push_str(&format!("lost {lost}\n"));
    std::fs::write(&out, text).map_err(|e| format!("{}: {e}", out.display()))
}

/// `--client PREFIX N OUT`: the command -> state round trip of `rt_latency` against the
/// state and command services of this host; writes `total wait state_leg` (ns) per command
/// and, at the end, `states SEEN GAPS FIRST_NS LAST_NS`.
fn client(a: &[String]) -> Result<(), String> {
    let prefix = arg(a, 0, "prefix")?;
    let n: u64 = arg(a, 1, "count")?.parse().map_err(|_| "count")?;
    let out = PathBuf::from(arg(a, 2, "output")?);
    let _ = pin_to_core(0);
    let e = |e: ipc::IpcError| e.to_string();
    let node = ipc::node("gateway_latency_client").map_err(e)?;
    let commands = ipc::publisher(&ipc::open_command(&node, prefix).map_err(e)?).map_err(e)?;
    let states = ipc::subscriber(&ipc::open_state(&node, prefix).map_err(e)?, None).map_err(e)?;
    let start = Instant::now();
    while states.receive().map_err(|e| format!("{e:?}"))?.is_none() {
        if start.elapsed() > Duration::from_secs(60) {
            return Err(format!("no state on '{prefix}' within 60 s"));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    std::thread::sleep(Duration::from_millis(500));
    while states.receive().map_err(|e| format!("{e:?}"))?.is_some() {}
    let mut timer =
        PeriodicTimer::new(2 * PERIOD_NS, 0, OverrunPolicy::Skip).map_err(|e| e.to_string())?;
    timer.start().map_err(|e| e.to_string())?;
    let mut rng = 0x9e37_79b9_7f4a_7c15u64;
    let mut cmd = CommandMsg::new();
    cmd.source = CommandSource::Test as u32;
    let mut text = String::new();
    let (mut seen, mut gaps, mut last_seq) = (0u64, 0u64, 0u64);
    let (mut first_ns, mut last_ns) = (0u64, 0u64);
    let mut lost = 0u64;
    let mut note = |s: &StateMsg, now: u64| {
        if last_seq != 0 && s.seq > last_seq + 1 {
            gaps += s.seq - last_seq - 1;
        }
        if s.seq > last_seq {
            last_seq = s.seq;
        }
        if seen == 0 {
            first_ns = now;
        }
        last_ns = now;
        seen += 1;
    };
    for seq in 1..=n {
        let tick = timer.wait().map_err(|e| e.to_string())?;
        rng = rng
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let at = tick.deadline_ns + (rng >> 33) % 950_000;
        // Every state of the wait is counted (throughput).
        while monotonic_ns() < at {
            if let Some(s) = states.receive().map_err(|e| format!("{e:?}"))? {
                note(s.payload(), monotonic_ns());
            }
            std::thread::yield_now();
        }
        cmd.seq = seq;
        cmd.channels[0] = 0.2 * ((seq as f64) * 2e-3).sin();
        cmd.send_time_ns = monotonic_ns();
        ipc::publish(&commands, &cmd).map_err(|e| e.to_string())?;
        let give_up = cmd.send_time_ns + 50_000_000;
        loop {
            if let Some(s) = states.receive().map_err(|e| format!("{e:?}"))? {
                let now = monotonic_ns();
                note(s.payload(), now);
                if s.last_command_seq >= seq {
                    if s.last_command_seq == seq {
                        text.push_str(&format!(
                            "{} {} {}\n",
                            now - cmd.send_time_ns,
                            s.last_command_recv_ns.saturating_sub(cmd.send_time_ns),
                            now.saturating_sub(s.stamp_ns)
                        ));
                    } else {
                        lost += 1;
                    }
                    break;
                }
            }
            if monotonic_ns() > give_up {
                lost += 1;
                break;
            }
            std::thread::yield_now();
        }
    }
    text.push_str(&format!(
        "states {seen} {gaps} {first_ns} {last_ns}\nlost {lost}\n"
    ));
    std::fs::write(&out, text).map_err(|e| format!("{}: {e}", out.display()))
}

// ---- the parent --------------------------------------------------------------------------

struct Opts {
    seconds: f64,
    poll_us: Vec<u64>,
}

fn parse(a: &[String]) -> Result<Opts, String> {
    let mut o = Opts {
        seconds: 20.0,
        poll_us: vec![200, 20],
    };
    let mut it = a.iter();
    while let Some(x) = it.next() {
        let mut val = || it.next().ok_or_else(|| format!("{x} needs a value"));
        match x.as_str() {
            "--seconds" => o.seconds = val()?.parse().map_err(|_| "--seconds: a number")?,
            "--poll-us" => {
                o.poll_us = val()?
                    .split(',')
                    .map(|v| v.parse().map_err(|_| "--poll-us: numbers, comma separated"))
                    .collect::<Result<_, _>>()?
            }
            other => return Err(format!("unknown argument {other}")),
        }
    }
    Ok(o)
}

fn ip(args: &[&str]) -> Result<(), String> {
    let out = Command::new("ip")
        .args(args)
        .output()
        .map_err(|e| format!("ip {}: {e}", args.join(" ")))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(format!(
            "ip {}: {}",
            args.join(" "),
            String::from_utf8_lossy(&out.stderr).trim()
        ))
    }
}

/// Two namespaces joined by a veth pair (10.214.N.1 and .2), or the loopback interface.
struct Net {
    ns: Option<(String, String)>,
    addr_a: String,
}

impl Net {
    fn new() -> Net {
        let id = std::process::id() % 10000;
        let (na, nb) = (format!("gwbench{id}a"), format!("gwbench{id}b"));
        let (va, vb) = (format!("gwb{id}a"), format!("gwb{id}b"));
        let subnet = 1 + id % 250;
        let (addr_a, addr_b) = (format!("10.214.{subnet}.1"), format!("10.214.{subnet}.2"));
        let made = (|| {
            ip(&["netns", "add", &na])?;
            ip(&["netns", "add", &nb])?;
            ip(&["link", "add", &va, "type", "veth", "peer", "name", &vb])?;
            ip(&["link", "set", &va, "netns", &na])?;
            ip(&["link", "set", &vb, "netns", &nb])?;
            ip(&[
                "-n",
                &na,
                "addr",
                "add",
                &format!("{addr_a}/24"),
                "dev",
                &va,
            ])?;
            ip(&[
                "-n",
                &nb,
                "addr",
                "add",
                &format!("{addr_b}/24"),
                "dev",
                &vb,
            ])?;
            for (n, v) in [(&na, &va), (&nb, &vb)] {
                ip(&["-n", n, "link", "set", "lo", "up"])?;
                ip(&["-n", n, "link", "set", v, "up"])?;
            }
            Ok::<(), String>(())
        })();
        match made {
            Ok(()) => {
                println!(
                    "hosts: network namespaces {na} ({addr_a}) and {nb} ({addr_b}), a veth pair"
                );
                Net {
                    ns: Some((na, nb)),
                    addr_a,
                }
            }
            Err(why) => {
                let _ = ip(&["netns", "del", &na]);
                let _ = ip(&["netns", "del", &nb]);
                println!(
                    "hosts: NO network namespaces ({why}; this needs root): both hosts on the \
                     loopback interface, separate iceoryx2 roots. These are loopback figures."
                );
                Net {
                    ns: None,
                    addr_a: "127.0.0.1".to_owned(),
                }
            }
        }
    }

    fn command(&self, side_a: bool, exe: &Path, args: &[String], iox: &Path) -> Command {
        let mut c = match &self.ns {
            Some((a, b)) => {
                let mut c = Command::new("ip");
                c.args(["netns", "exec", if side_a { a } else { b }]);
                c.arg(exe);
                c
            }
            None => Command::new(exe),
        };
        c.args(args).env("SIM_IOX2_CONFIG", iox);
        c
    }
}

impl Drop for Net {
    fn drop(&mut self) {
        if let Some((a, b)) = &self.ns {
            let _ = ip(&["netns", "del", a]);
            let _ = ip(&["netns", "del", b]);
        }
    }
}

struct Kid(Child, &'static str);

impl Kid {
    fn spawn(what: &'static str, mut c: Command) -> Result<Kid, String> {
        c.stdin(Stdio::null());
        c.spawn()
            .map(|k| Kid(k, what))
            .map_err(|e| format!("{what}: {e}"))
    }
    fn pid(&self) -> u32 {
        self.0.id()
    }
    /// SIGTERM, then up to 10 s.
    fn stop(&mut self) {
        let _ = Command::new("kill")
            .args(["-TERM", &self.pid().to_string()])
            .status();
        let end = Instant::now() + Duration::from_secs(10);
        while Instant::now() < end {
            if let Ok(Some(_)) = self.0.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
    fn wait_ok(&mut self, limit: Duration) -> Result<(), String> {
        let end = Instant::now() + limit;
        loop {
            if let Some(s) = self.0.try_wait().map_err(|e| e.to_string())? {
                return if s.success() {
                    Ok(())
                } else {
                    Err(format!("{} failed: {s}", self.1))
                };
            }
            if Instant::now() > end {
                let _ = self.0.kill();
                return Err(format!("{} did not finish within {limit:?}", self.1));
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

impl Drop for Kid {
    fn drop(&mut self) {
        if let Ok(None) = self.0.try_wait() {
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
}

/// utime + stime of `pid`, s.
fn cpu_seconds(pid: u32) -> Option<f64> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // Fields after the command name in parentheses: state is field 3, utime 14, stime 15.
    let rest = &text[text.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let utime: f64 = f.get(11)?.parse().ok()?;
    let stime: f64 = f.get(12)?.parse().ok()?;
    // SAFETY: sysconf has no preconditions.
    let hz = unsafe { libc_sysconf_clk_tck() };
    Some((utime + stime) / hz)
}

unsafe extern "C" {
    fn sysconf(name: i32) -> i64;
}

/// `sysconf(_SC_CLK_TCK)` (Linux: `_SC_CLK_TCK` is 2).
unsafe fn libc_sysconf_clk_tck() -> f64 {
    let v = unsafe { sysconf(2) };
    if v > 0 { v as f64 } else { 100.0 }
}

fn iox_config(dir: &Path, tag: &str) -> Result<PathBuf, String> {
    let base = std::fs::read_to_string(sim_benches::workspace_root().join("config/iceoryx2.toml"))
        .map_err(|e| format!("config/iceoryx2.toml: {e}"))?;
    let root = dir.join(format!("iceoryx2_{tag}/"));
    let text = base
        .replacen(
            "root-path = \"/tmp/iceoryx2/\"",
            &format!("root-path = \"{}\"", root.display()),
            1,
        )
        .replacen(
            "prefix = \"iox2_\"",
            &format!("prefix = \"gwb{tag}{}_\"", std::process::id()),
            1,
        );
    if text == base {
        return Err("config/iceoryx2.toml changed its root-path/prefix lines".to_owned());
    }
    let p = dir.join(format!("iox_{tag}.toml"));
    std::fs::write(&p, text).map_err(|e| e.to_string())?;
    Ok(p)
}

fn gateway_config(
    dir: &Path,
    name: &str,
    solver_side: bool,
    endpoint: &str,
    prefix: &str,
    poll_us: u64,
) -> Result<PathBuf, String> {
    let text = if solver_side {
        format!(
            "role = \"solver\"\nprefix = \"{prefix}\"\nkey_prefix = \"bench\"\npoll_us = {poll_us}\n\
             [zenoh]\nlisten = [\"{endpoint}\"]\n[state]\nstreams = [{{ name = \"full\" }}]\n"
        )
    } else {
        format!(
            "role = \"remote\"\nprefix = \"{prefix}\"\nkey_prefix = \"bench\"\npoll_us = {poll_us}\n\
             [zenoh]\nconnect = [\"{endpoint}\"]\n[state]\nstream = \"full\"\n[control]\nenabled = false\n"
        )
    };
    let p = dir.join(name);
    std::fs::write(&p, text).map_err(|e| e.to_string())?;
    Ok(p)
}

/// Reads a client's output: (total, command leg, state leg) histograms, states seen, gaps,
/// span (ns), lost.
struct ClientResult {
    total: LatencyHistogram,
    command_leg: LatencyHistogram,
    state_leg: LatencyHistogram,
    states: u64,
    gaps: u64,
    span_ns: u64,
    lost: u64,
}

fn read_client(p: &Path) -> Result<ClientResult, String> {
    let text = std::fs::read_to_string(p).map_err(|e| format!("{}: {e}", p.display()))?;
    let mut r = ClientResult {
        total: LatencyHistogram::new(),
        command_leg: LatencyHistogram::new(),
        state_leg: LatencyHistogram::new(),
        states: 0,
        gaps: 0,
        span_ns: 0,
        lost: 0,
    };
    for line in text.lines() {
        let f: Vec<u64> = line
            .split_whitespace()
            .filter_map(|v| v.parse().ok())
            .collect();
        if line.starts_with("states") && f.len() == 4 {
            r.states = f[0];
            r.gaps = f[1];
            r.span_ns = f[3].saturating_sub(f[2]);
        } else if line.starts_with("lost") && f.len() == 1 {
            r.lost = f[0];
        } else if f.len() == 3 {
            r.total.record(f[0]);
            r.command_leg.record(f[1]);
            r.state_leg.record(f[2]);
        }
    }
    Ok(r)
}

fn parent(a: &[String]) -> Result<(), String> {
    let o = parse(a)?;
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let bin = exe.parent().map(Path::to_path_buf).unwrap_or_default();
    let (sim, gateway) = (bin.join("sim"), bin.join("gateway"));
    for b in [&sim, &gateway] {
        if !b.is_file() {
            return Err(format!(
                "{} not found: cargo build --release -p sim -p sim-gateway",
                b.display()
            ));
        }
    }
    let root = sim_benches::workspace_root();
    let dir = std::env::temp_dir().join(format!("gateway_latency_{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
    println!(
        "gateway_latency: {} s per phase, poll_us {:?}, {} cores",
        o.seconds,
        o.poll_us,
        std::thread::available_parallelism().map_or(0, |n| n.get())
    );
    let net = Net::new();
    let (iox_a, iox_b) = (iox_config(&dir, "a")?, iox_config(&dir, "b")?);
    let prefix = format!("gwb_{}", std::process::id());
    let n = (o.seconds * 500.0) as u64;
    let s = |x: &str| x.to_owned();

    // The solver on host A for the whole run.
    let mut solver = Kid::spawn(
        "sim solver",
        net.command(
            true,
            &sim,
            &[
                s("solver"),
                s("--model"),
                root.join("models/harvester").display().to_string(),
                s("--prefix"),
                prefix.clone(),
                s("--core"),
                s("1"),
                s("--priority"),
                s("80"),
                s("--rate"),
                s("1000"),
                s("--watchdog-ms"),
                s("1000"),
                s("--quiet"),
            ],
            &iox_a,
        ),
    )?;
    std::thread::sleep(Duration::from_secs(2));

    // 1. Raw Zenoh between the two hosts.
    let zport = 17447 + (std::process::id() % 1000) as u16;
    let zpong = gateway_config(
        &dir,
        "zpong.toml",
        true,
        &format!("tcp/{}:{zport}", net.addr_a),
        &prefix,
        200,
    )?;
    let zping = gateway_config(
        &dir,
        "zping.toml",
        false,
        &format!("tcp/{}:{zport}", net.addr_a),
        &prefix,
        200,
    )?;
    let mut pong = Kid::spawn(
        "zenoh pong",
        net.command(
            true,
            &exe,
            &[
                s("--zenoh-pong"),
                zpong.display().to_string(),
                s("zbench"),
                format!("{}", o.seconds + 60.0),
            ],
            &iox_a,
        ),
    )?;
    std::thread::sleep(Duration::from_millis(500));
    let zout = dir.join("zenoh.txt");
    let mut ping = Kid::spawn(
        "zenoh ping",
        net.command(
            false,
            &exe,
            &[
                s("--zenoh-ping"),
                zping.display().to_string(),
                s("zbench"),
                n.to_string(),
                zout.display().to_string(),
            ],
            &iox_b,
        ),
    )?;
    ping.wait_ok(Duration::from_secs_f64(o.seconds * 3.0 + 60.0))?;
    pong.stop();
    let mut raw = LatencyHistogram::new();
    let mut zlost = 0;
    for line in std::fs::read_to_string(&zout)
        .map_err(|e| e.to_string())?
        .lines()
    {
        if let Some(l) = line.strip_prefix("lost ") {
            zlost = l.parse().unwrap_or(0);
        } else if let Ok(v) = line.parse() {
            raw.record(v);
        }
    }

    // 2. Local: the client on host A, no gateway.
    let lout = dir.join("local.txt");
    let mut local = Kid::spawn(
        "local client",
        net.command(
            true,
            &exe,
            &[
                s("--client"),
                prefix.clone(),
                n.to_string(),
                lout.display().to_string(),
            ],
            &iox_a,
        ),
    )?;
    local.wait_ok(Duration::from_secs_f64(o.seconds * 3.0 + 90.0))?;
    let local = read_client(&lout)?;

    println!(
        "\n== raw Zenoh ping-pong between the two hosts (CommandMsg-sized ping, StateMsg-sized pong, one every 2 ms)"
    );
    println!(
        "raw Zenoh round trip                        {}  lost {zlost}",
        fmt_hist(&raw)
    );
    println!(
        "\n== command -> state round trip at 1 kHz, harvester, local client on host A (no gateway)"
    );
    println!(
        "local round trip                            {}  lost {}",
        fmt_hist(&local.total),
        local.lost
    );
    println!(
        "  command leg (send -> solver took it)      {}",
        fmt_hist(&local.command_leg)
    );
    println!(
        "  state leg (solver sent -> client)         {}",
        fmt_hist(&local.state_leg)
    );

    // 3. Remote, through two gateways, for each poll period.
    for &poll in &o.poll_us {
        let port = zport + 1;
        let endpoint = format!("tcp/{}:{port}", net.addr_a);
        let ga = gateway_config(&dir, "gw_a.toml", true, &endpoint, &prefix, poll)?;
        let gb = gateway_config(&dir, "gw_b.toml", false, &endpoint, &prefix, poll)?;
        let log = |name: &str| -> Result<Stdio, String> {
            std::fs::File::create(dir.join(name))
                .map(Stdio::from)
                .map_err(|e| e.to_string())
        };
        let mut c = net.command(
            true,
            &gateway,
            &[s("--config"), ga.display().to_string()],
            &iox_a,
        );
        c.stdout(log("gw_a.log")?);
        let mut gw_a = Kid::spawn("gateway A", c)?;
        let mut c = net.command(
            false,
            &gateway,
            &[s("--config"), gb.display().to_string()],
            &iox_b,
        );
        c.stdout(log("gw_b.log")?);
        let mut gw_b = Kid::spawn("gateway B", c)?;
        std::thread::sleep(Duration::from_secs(2));
        let rout = dir.join(format!("remote_{poll}.txt"));
        let (ca0, cb0) = (cpu_seconds(gw_a.pid()), cpu_seconds(gw_b.pid()));
        let t0 = Instant::now();
        let mut remote = Kid::spawn(
            "remote client",
            net.command(
                false,
                &exe,
                &[
                    s("--client"),
                    prefix.clone(),
                    n.to_string(),
                    rout.display().to_string(),
                ],
                &iox_b,
            ),
        )?;
        remote.wait_ok(Duration::from_secs_f64(o.seconds * 3.0 + 90.0))?;
        let wall = t0.elapsed().as_secs_f64();
        let (ca1, cb1) = (cpu_seconds(gw_a.pid()), cpu_seconds(gw_b.pid()));
        gw_b.stop();
        gw_a.stop();
        let r = read_client(&rout)?;
        let cpu = |a: Option<f64>, b: Option<f64>| match (a, b) {
            (Some(a), Some(b)) => format!("{:.1} %", (b - a) / wall * 100.0),
            _ => "n/a".to_owned(),
        };
        println!("\n== through two gateways (poll_us {poll}), client on host B");
        println!(
            "remote round trip                           {}  lost {}",
            fmt_hist(&r.total),
            r.lost
        );
        println!(
            "  command leg (send -> solver took it)      {}",
            fmt_hist(&r.command_leg)
        );
        println!(
            "  state leg (solver sent -> client on B)    {}",
            fmt_hist(&r.state_leg)
        );
        let (rs, ls, zs) = (r.total.summary(), local.total.summary(), raw.summary());
        let added = rs.p50 as f64 - ls.p50 as f64;
        println!(
            "added by the gateways and the link, p50: {:.1} us = {:.2} x raw Zenoh's p50 {:.1} us (goal <= 1.2)",
            added / 1e3,
            added / zs.p50.max(1) as f64,
            us(zs.p50)
        );
        println!(
            "remote p99 {:.1} us vs one period + raw Zenoh p99 = {:.1} us: {}",
            us(rs.p99),
            us(PERIOD_NS + zs.p99),
            if rs.p99 <= PERIOD_NS + zs.p99 {
                "met"
            } else {
                "NOT met"
            }
        );
        println!(
            "state throughput on host B: {} states in {:.2} s = {:.1} Hz ({:.2} MB/s of StateMsg), {} seq gaps",
            r.states,
            r.span_ns as f64 / 1e9,
            r.states as f64 / (r.span_ns.max(1) as f64 / 1e9),
            r.states as f64 * size_of::<StateMsg>() as f64 / (r.span_ns.max(1) as f64 / 1e9) / 1e6,
            r.gaps
        );
        println!(
            "CPU over {wall:.1} s: gateway A {}, gateway B {} (of one core)",
            cpu(ca0, ca1),
            cpu(cb0, cb1)
        );
        for name in ["gw_a.log", "gw_b.log"] {
            if let Ok(t) = std::fs::read_to_string(dir.join(name))
                && let Some(l) = t.lines().rev().find(|l| l.contains("stopped"))
            {
                println!("  {name}: {l}");
            }
        }
    }
    solver.stop();
    drop(net);
    let _ = std::fs::remove_dir_all(&dir);
    Ok(())
}
