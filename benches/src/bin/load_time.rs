//! Loader time against file size (issue 18): a one-body machine whose environment holds N
//! world markers, for N = 1k, 10k, 100k and 200k, written to a temporary folder and loaded
//! with `Model::load` (read, parse, check, compile). Before issue 18 the loader searched the
//! markers already read for every new one (a duplicate-name check by linear search) and
//! kept a table of every line start: 200 000 markers took minutes.
//!
//! `cargo run --release -p sim-benches --bin load_time [N ...]`
//!
//! Prints, per N: the file size, the best of the repeats (3 below 100k markers, else 1) and
//! the time per marker and per MB. Linear growth means a flat per-marker figure.

use sim_physics::model::Model;
use std::time::Instant;

fn machine(n: usize) -> String {
    let mut s = String::with_capacity(40 * n + 512);
    s.push_str("<machine name=\"markers\">\n  <environment>\n");
    for k in 0..n {
        let x = (k % 1000) as f64 * 0.01;
        let y = (k / 1000) as f64 * 0.01;
        s.push_str(&format!(
            "    <marker name=\"m{k}\" xyz=\"{x:.2} {y:.2} 0\"/>\n"
        ));
    }
    s.push_str(
        "  </environment>\n  <body name=\"b\">\n    <inertial mass=\"1\" inertia=\"0.1 0.1 0.1\"/>\n  </body>\n  <joint name=\"j\" type=\"revolute\" parent=\"world.m0\" child=\"b\"/>\n</machine>\n",
    );
    s
}

/// load_time - the loader's time for machines of N bodies
#[derive(clap::Parser)]
#[command(name = "load_time", version)]
struct Args {
    /// Body counts [default: 1000 10000 100000 200000]
    counts: Vec<usize>,
}

fn main() {
    let counts: Vec<usize> = {
        let args = <Args as clap::Parser>::parse().counts;
        if args.is_empty() {
            vec![1_000, 10_000, 100_000, 200_000]
        } else {
            args
        }
    };
    let dir = std::env::temp_dir().join(format!("sim_load_time_{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    println!(
        "{:>8} {:>10} {:>10} {:>12} {:>10}",
        "markers", "file MB", "load ms", "us/marker", "ms/MB"
    );
    for &n in &counts {
        let path = dir.join(format!("markers_{n}.xml"));
        let text = machine(n);
        std::fs::write(&path, &text).expect("write the machine");
        let mb = text.len() as f64 / 1e6;
        let repeats = if n < 100_000 { 3 } else { 1 };
        let mut best = f64::INFINITY;
        for _ in 0..repeats {
            let t = Instant::now();
            let model = Model::load(&path).unwrap_or_else(|e| panic!("{e}"));
            let s = t.elapsed().as_secs_f64();
            assert_eq!(model.markers.len(), n);
            best = best.min(s);
        }
        println!(
            "{n:>8} {mb:>10.2} {:>10.1} {:>12.3} {:>10.1}",
            best * 1e3,
            best * 1e6 / n as f64,
            best * 1e3 / mb
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
