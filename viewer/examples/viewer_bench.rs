//! Viewer benchmark: frames per second of the excavator scene under Xvfb, and the solver's
//! step time and overruns over equally long stretches without a viewer, with an uncapped
//! viewer and with the default (60 fps) viewer, all in one run against the same solver.
//!
//! ```sh
//! cargo build --release -p sim -p viewer --examples
//! Xvfb :99 -screen 0 1600x1000x24 &
//! target/release/examples/viewer_bench --display :99 --seconds 20
//! ```
//!
//! The solver runs as the main job runs it (pinned to the last core, SCHED_FIFO 80) with the
//! scripted trenching input repeating; the figures are printed as a Markdown table.

use sim_ipc::{self as ipc, DiagnosticsMsg, Message};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

struct Kid(Child);

impl Drop for Kid {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn spawn(exe: &Path, args: &[&str], display: &str, out: Option<&Path>) -> Result<Kid, String> {
    let mut c = Command::new(exe);
    c.args(args).stdin(Stdio::null()).env("DISPLAY", display);
    match out {
        Some(p) => {
            let f = std::fs::File::create(p).map_err(|e| format!("{}: {e}", p.display()))?;
            c.stdout(f);
        }
        None => {
            c.stdout(Stdio::null());
        }
    }
    c.spawn()
        .map(Kid)
        .map_err(|e| format!("cannot start {}: {e}", exe.display()))
}

struct Stretch {
    steps: u64,
    overruns: u64,
    p50_us: f64,
    p99_us: f64,
    p999_us: f64,
}

fn stretch(a: &DiagnosticsMsg, b: &DiagnosticsMsg) -> Stretch {
    let mut h = b.step_time;
    for (x, y) in h.bins.iter_mut().zip(a.step_time.bins.iter()) {
        *x = x.saturating_sub(*y);
    }
    h.count = h.count.saturating_sub(a.step_time.count);
    let us = |q: Option<u64>| q.unwrap_or(0) as f64 / 1e3;
    Stretch {
        steps: b.steps - a.steps,
        overruns: b.overruns - a.overruns,
        p50_us: us(h.p50()),
        p99_us: us(h.p99()),
        p999_us: us(h.p999()),
    }
}

fn newest(
    sub: &iceoryx2::port::subscriber::Subscriber<ipc::Ipc, DiagnosticsMsg, ()>,
) -> Option<DiagnosticsMsg> {
    let mut last = None;
    while let Ok(Some(d)) = sub.receive() {
        if d.layout_matches() {
            last = Some(*d);
        }
    }
    last
}
use sim_ipc::iceoryx2;

fn measure(
    sub: &iceoryx2::port::subscriber::Subscriber<ipc::Ipc, DiagnosticsMsg, ()>,
    seconds: f64,
) -> Result<Stretch, String> {
    std::thread::sleep(Duration::from_millis(200));
    let a = newest(sub).ok_or("no diagnostics from the solver")?;
    std::thread::sleep(Duration::from_secs_f64(seconds));
    let b = newest(sub).ok_or("no diagnostics from the solver")?;
    Ok(stretch(&a, &b))
}

fn fps_of(out: &Path) -> String {
    let text = std::fs::read_to_string(out).unwrap_or_default();
    text.lines()
        .find_map(|l| {
            l.split('(')
                .nth(1)?
                .strip_suffix(" fps)")
                .map(str::to_owned)
        })
        .unwrap_or_else(|| "?".to_owned())
}

fn run() -> Result<(), String> {
    let mut display = std::env::var("DISPLAY").unwrap_or_default();
    let mut seconds = 20.0;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--display" => display = args.next().ok_or("--display needs a value")?,
            "--seconds" => {
                seconds = args
                    .next()
                    .and_then(|s| s.parse().ok())
                    .filter(|s: &f64| s.is_finite() && *s > 0.0)
                    .ok_or("--seconds needs a positive number")?
            }
            other => return Err(format!("unknown argument '{other}'")),
        }
    }
    if display.is_empty() {
        return Err("no display: pass --display :99 (with Xvfb :99 running)".to_owned());
    }
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let bin: PathBuf = exe
        .parent()
        .and_then(Path::parent)
        .ok_or("no target folder")?
        .to_path_buf();
    let (sim, viewer) = (bin.join("sim"), bin.join("viewer"));
    for b in [&sim, &viewer] {
        if !b.is_file() {
            return Err(format!(
                "{} missing: cargo build --release -p sim -p viewer",
                b.display()
            ));
        }
    }
    let prefix = format!("vbench_{}", std::process::id());
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let core = (cores - 1).to_string();
    let mut solver_args = vec![
        "solver",
        "--quiet",
        "--prefix",
        &prefix,
        "--diagnostics-hz",
        "20",
    ];
    if cores > 1 {
        solver_args.extend(["--core", core.as_str()]);
    }
    let _solver = spawn(&sim, &solver_args, &display, None)?;
    let node = ipc::node("viewer_bench").map_err(|e| e.to_string())?;
    let diags = ipc::subscriber(
        &ipc::open_diagnostics(&node, &prefix).map_err(|e| e.to_string())?,
        None,
    )
    .map_err(|e| e.to_string())?;
    let start = Instant::now();
    while newest(&diags).is_none() {
        if start.elapsed() > Duration::from_secs(30) {
            return Err("the solver published no diagnostics within 30 s".to_owned());
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let _script = spawn(
        &sim,
        &["script", "--quiet", "--prefix", &prefix, "--forever"],
        &display,
        None,
    )?;
    std::thread::sleep(Duration::from_secs(2));

    let without = measure(&diags, seconds)?;
    let total = format!("{}", seconds + 3.0);
    let mut rows = vec![("no viewer".to_owned(), without, "-".to_owned())];
    for (name, extra) in [
        (
            "viewer, uncapped (--max-fps 0 --no-vsync)",
            vec!["--max-fps", "0", "--no-vsync"],
        ),
        ("viewer, default cap (60 fps)", vec![]),
    ] {
        let out = std::env::temp_dir().join(format!("viewer_bench_{}.out", std::process::id()));
        let mut a = vec!["--prefix", prefix.as_str(), "--seconds", total.as_str()];
        a.extend(extra);
        let mut v = spawn(&viewer, &a, &display, Some(&out))?;
        std::thread::sleep(Duration::from_secs(2));
        let s = measure(&diags, seconds)?;
        let _ = v.0.wait();
        rows.push((name.to_owned(), s, fps_of(&out)));
        let _ = std::fs::remove_file(&out);
    }
    println!(
        "| run ({seconds} s each) | viewer fps | solver steps | step p50 us | p99 us | p99.9 us | overruns |"
    );
    println!("| --- | --- | --- | --- | --- | --- | --- |");
    let base = rows[0].1.p50_us;
    for (name, s, fps) in &rows {
        println!(
            "| {name} | {fps} | {} | {:.1} ({:.2}x) | {:.1} | {:.1} | {} |",
            s.steps,
            s.p50_us,
            s.p50_us / base.max(1e-9),
            s.p99_us,
            s.p999_us,
            s.overruns
        );
    }
    Ok(())
}

fn main() -> std::process::ExitCode {
    match run() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("viewer_bench: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}
