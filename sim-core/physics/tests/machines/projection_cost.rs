//! What the derived default α (issue 17 item 2) does to the projection's cost on the two
//! machines: the steps in which the position projection iterated (each costs one more
//! factorization of the leading matrix) and the iterations, with the derived α and with the
//! former default `1e7 × max(1, mean body mass)`, the same model and input otherwise.

use sim_physics::model::{Loader, Model};
use sim_physics::sim::{Command, Data, step};
use sim_session::operator::Operator;

fn models(name: &str) -> String {
    format!("{}/../../models/{name}", env!("CARGO_MANIFEST_DIR"))
}

/// The model with every row's α set to the former default.
fn with_former_alpha(m: &Model) -> Model {
    let bodies = &m.bodies[1..];
    let mean = bodies.iter().map(|b| b.mass).sum::<f64>() / bodies.len() as f64;
    let mut old = m.clone();
    for p in &mut old.row_penalty {
        p.alpha = 1e7 * mean.max(1.0);
    }
    old
}

/// (steps, steps that projected, iterations) over `seconds` under `command`.
fn count(m: &Model, seconds: f64, mut command: impl FnMut(&Data) -> Command) -> (u64, u64, u64) {
    let mut d = Data::new(m);
    while d.time < seconds {
        let c = command(&d);
        step(m, &mut d, &c);
        assert!(d.fault.is_none(), "{:?}", d.fault_message(m));
    }
    (d.steps, d.projected_steps, d.projection_iterations)
}

fn compare(name: &str, derived: (u64, u64, u64), former: (u64, u64, u64)) {
    println!(
        "{name}: {} steps; projected in {} (derived α) / {} (former α) steps, {} / {} iterations",
        derived.0, derived.1, former.1, derived.2, former.2
    );
    // Not costlier than the former default: at most 5 % more projecting steps (and 50).
    assert!(
        derived.1 as f64 <= former.1 as f64 * 1.05 + 50.0,
        "{name}: {derived:?} against {former:?}"
    );
}

#[test]
fn the_derived_alpha_projects_no_more_often_than_the_former_default() {
    let ex = Loader::new(models("excavator")).load().unwrap();
    let ex_old = with_former_alpha(&ex);
    let run_ex = |m: &Model| {
        let mut op = Operator::trench(m).unwrap();
        count(m, 15.0, |d| op.command(d.q(), d.time))
    };
    compare("excavator trench, 15 s", run_ex(&ex), run_ex(&ex_old));

    let hv = Loader::new(models("harvester"))
        .variant("log", "spruce")
        .load()
        .unwrap();
    let hv_old = with_former_alpha(&hv);
    let file = models("harvester/cycles/crane.csv");
    let cycle = sim_session::timeline::Timeline::load(std::path::Path::new(&file)).unwrap();
    let run_hv = |m: &Model| count(m, 20.0, |d| cycle.sample(d.time));
    compare("harvester crane cycle, 20 s", run_hv(&hv), run_hv(&hv_old));
}
