//! What the hydraulic circuit adds to the step: the excavator of
//! `benches/models/excavator_hydraulic` (two boom cylinders in parallel, arm and bucket
//! cylinders, slew motor, four-section valve block, load-sensing pump, relief valves,
//! diesel engine) against the servo excavator of `benches/models/excavator_rigid`, whose bodies, joints
//! and loop are the same (without its circuit the hydraulic machine has nothing holding
//! the linkage up). One thread.
//!
//! `cargo run --release -p sim-benches --bin hydraulics_step`
//!
//! Prints the mean step time per repeat (median and best of the repeats), p50/p99 of single
//! steps, and the added cost with its ratio to the 3 µs target. The two machines' bodies,
//! joints and loop are the same, and their mechanical stages execute the same number of
//! instructions per step (checked with callgrind), so the difference is the circuit. This
//! machine is a shared VM that stalls now and then: compare the medians; the p99 shows the
//! noise.

use sim_benches::{REPEATS, STEPS, StepFigures as Figures, sweep_command, time_repeats};
use sim_physics::model::Model;
use std::path::PathBuf;

const TARGET_US: f64 = 3.0;

/// Every function moving at half command, as in `step_time`, from a reset state each repeat.
fn measure(model: &Model) -> Figures {
    time_repeats(model, true, |data| sweep_command(data.time))
}

fn row(name: &str, model: &Model, f: &Figures) {
    let c = &model.hydraulics;
    println!(
        "{name:<28} {:>3} {:>5} {:>5} {:>5} {:>9.3} {:>9.3} {:>8.3} {:>8.3}",
        model.nv,
        c.free,
        c.links.len(),
        c.actuators(),
        f.median_us,
        f.best_us,
        f.p50_us,
        f.p99_us
    );
}

fn load(path: &PathBuf) -> Model {
    match Model::load(path) {
        Ok(m) => m,
        Err(e) => panic!("{e}"),
    }
}

/// hydraulics_step - what the hydraulic circuit adds to the step (no arguments)
#[derive(clap::Parser)]
#[command(name = "hydraulics_step", version)]
struct Args {}

fn main() {
    let Args {} = <Args as clap::Parser>::parse();
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let hydraulic = load(&root.join("benches/models/excavator_hydraulic"));
    let servo = load(&root.join("benches/models/excavator_rigid"));
    println!("command: cargo run --release -p sim-benches --bin hydraulics_step");
    println!(
        "{REPEATS} repeats of {STEPS} steps after 1000 warm-up steps; times in microseconds per step"
    );
    println!(
        "{:<28} {:>3} {:>5} {:>5} {:>5} {:>9} {:>9} {:>8} {:>8}",
        "model", "nv", "nodes", "links", "act", "median", "best", "p50", "p99"
    );
    let fh = measure(&hydraulic);
    row("excavator_hydraulic", &hydraulic, &fh);
    let fs = measure(&servo);
    row("excavator (servos)", &servo, &fs);
    let added = fh.median_us - fs.median_us;
    println!(
        "added by the circuit: {added:.3} us per step (median; p50 {:.3} us), target {TARGET_US:.1} us, ratio {:.2}",
        fh.p50_us - fs.p50_us,
        added / TARGET_US
    );
}
