//! Shared benchmark helpers: model paths, step timing, the exports for peer engines
//! ([`export`]) and the operated full excavator as a peer replays it ([`operated`]).

pub mod export;
pub mod local_ref;
pub mod operated;

use sim_physics::model::Model;
use sim_physics::sim::{Command, Data, step};
use std::path::PathBuf;
use std::time::Instant;

/// The workspace root (the folder holding `models/`).
pub fn workspace_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(".."))
}

/// The rigid-body excavator (servos, no hydraulics, contact or soil): the multibody
/// benchmarks' and the peer comparisons' model.
pub fn excavator_path() -> PathBuf {
    workspace_root().join("benches/models/excavator_rigid")
}

/// The full excavator of `models/excavator` (hydraulics, contact, soil).
pub fn excavator_full_path() -> PathBuf {
    workspace_root().join("models/excavator")
}

/// The harvester-like benchmark model folder.
pub fn harvester_like_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("models/harvester_like")
}

/// Median of a non-empty sample (mean of the middle two for an even count).
pub fn median(xs: &[f64]) -> f64 {
    let mut v = xs.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Wall-clock cost of [`step`] on one model.
#[derive(Debug, Clone)]
pub struct StepTiming {
    /// µs per step of each repeat.
    pub us_per_step: Vec<f64>,
    pub median_us: f64,
    pub min_us: f64,
    /// Every step stayed unfaulted and finite.
    pub ok: bool,
    /// What faulted, if something did.
    pub fault: Option<String>,
    /// Largest length-type loop violation at the end of a repeat, m.
    pub max_loop_violation: f64,
}

/// Runs `warmup` steps from [`Data::new`], then `repeats` times `steps` steps, each repeat
/// from the warmed-up state (so all repeats follow the same trajectory), under a constant
/// `command`.
pub fn time_steps(
    model: &Model,
    command: &Command,
    warmup: usize,
    steps: usize,
    repeats: usize,
) -> StepTiming {
    let mut data = Data::new(model);
    for _ in 0..warmup {
        step(model, &mut data, command);
    }
    let start = data.clone();
    let mut times = Vec::with_capacity(repeats);
    let mut fault = data.fault_message(model);
    let mut worst: f64 = 0.0;
    for _ in 0..repeats.max(1) {
        let mut d = start.clone();
        let t0 = Instant::now();
        for _ in 0..steps {
            step(model, &mut d, command);
        }
        let dt = t0.elapsed().as_secs_f64();
        times.push(dt * 1e6 / steps.max(1) as f64);
        worst = worst.max(d.loop_violation_length);
        if fault.is_none() {
            fault = d.fault_message(model);
        }
        if fault.is_none() && !d.q().iter().chain(d.v()).all(|x| x.is_finite()) {
            fault = Some("non-finite state".into());
        }
    }
    StepTiming {
        median_us: median(&times),
        min_us: times.iter().copied().fold(f64::INFINITY, f64::min),
        us_per_step: times,
        ok: fault.is_none(),
        fault,
        max_loop_violation: worst,
    }
}

/// Repeats and steps per repeat of the `step_time` and `hydraulics_step` benches.
pub const REPEATS: usize = 7;
pub const STEPS: usize = 20_000;

/// Mean step time per repeat (median and best of the repeats) and percentiles of single
/// steps, µs.
#[derive(Debug, Clone, Copy)]
pub struct StepFigures {
    pub median_us: f64,
    pub best_us: f64,
    pub p50_us: f64,
    pub p99_us: f64,
}

/// Every function moving at half command, throttle 0.8: the benches' sweeping input.
pub fn sweep_command(t: f64) -> Command {
    let mut c = Command::default();
    c.channels[0] = 0.5 * (0.7 * t).sin();
    c.channels[1] = 0.5 * (0.5 * t).sin();
    c.channels[2] = 0.5 * (0.9 * t).cos();
    c.channels[3] = 0.5 * (1.1 * t).sin();
    c.throttle = 0.8;
    c
}

/// 1000 warm-up steps, then [`REPEATS`] × [`STEPS`] timed steps with the commands of
/// `input`; `reset` starts each repeat from the initial state (else it runs on). Panics if
/// the model faults: a bench of a faulted run measures nothing.
pub fn time_repeats(
    model: &Model,
    reset: bool,
    mut input: impl FnMut(&Data) -> Command,
) -> StepFigures {
    let mut data = Data::new(model);
    for _ in 0..1000 {
        let c = input(&data);
        step(model, &mut data, &c);
    }
    let mut means = Vec::with_capacity(REPEATS);
    let mut singles = Vec::with_capacity(REPEATS * STEPS);
    for _ in 0..REPEATS {
        if reset {
            // Long enough to settle, short enough to stay in the model's working range.
            data.reset(model);
        }
        let start = Instant::now();
        for _ in 0..STEPS {
            let c = input(&data);
            let t0 = Instant::now();
            step(model, &mut data, &c);
            singles.push(t0.elapsed().as_secs_f64());
        }
        means.push(start.elapsed().as_secs_f64() / STEPS as f64);
        assert!(data.fault.is_none(), "{:?}", data.fault_message(model));
    }
    means.sort_by(f64::total_cmp);
    singles.sort_by(f64::total_cmp);
    let pct = |p: f64| singles[((singles.len() as f64 - 1.0) * p) as usize] * 1e6;
    StepFigures {
        median_us: means[REPEATS / 2] * 1e6,
        best_us: means[0] * 1e6,
        p50_us: pct(0.5),
        p99_us: pct(0.99),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_odd_and_even_samples() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
        assert!(median(&[]).is_nan());
    }

    #[test]
    fn model_paths_exist() {
        assert!(excavator_path().join("machine.xml").is_file());
        assert!(harvester_like_path().join("machine.xml").is_file());
    }

    #[test]
    fn timing_a_few_steps_of_the_excavator() {
        let m = Model::load(excavator_path()).unwrap();
        let t = time_steps(&m, &Command::default(), 10, 20, 3);
        assert!(t.ok, "{:?}", t.fault);
        assert_eq!(t.us_per_step.len(), 3);
        assert!(t.median_us > 0.0 && t.min_us <= t.median_us);
    }
}
