//! The harvester-like benchmark model: its counts and a 10 s run.

use sim_physics::mbs::constraints::mobility;
use sim_physics::model::Model;
use sim_physics::sim::{Command, Data, step};
use std::path::PathBuf;

fn model_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("models/harvester_like")
}

fn load() -> Model {
    Model::load(model_path()).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn counts_match_the_design() {
    let model = load();
    assert_eq!(model.body_count(), 25, "bodies (world excluded)");
    assert_eq!(model.nv, 31, "tree velocity coordinates");
    // Free joint: 7 position coordinates for 6 velocities.
    assert_eq!(model.nq, 32);
    let loop_rows: usize = model.loops.iter().map(|c| c.rows).sum();
    assert_eq!(loop_rows, 7, "loop-closure equations");
    assert!(model.drivers.is_empty());
    assert_eq!(model.nc, 7);
    assert_eq!(model.loops.len(), 3, "cut joints");
    let mut data = Data::new(&model);
    assert_eq!(data.warnings.assembly_not_converged, 0);
    // All seven equations independent: 31 - 7.
    assert_eq!(mobility(&model, &mut data), 24);
    let total: f64 = model.bodies.iter().map(|b| b.mass).sum();
    assert!((19_000.0..21_000.0).contains(&total), "mass {total} kg");
}

fn run(seconds: f64, command: &Command) -> (Model, Data) {
    let model = load();
    let mut data = Data::new(&model);
    assert_eq!(data.warnings.assembly_not_converged, 0);
    let n = (seconds / model.timestep).round() as usize;
    let mut worst: f64 = 0.0;
    for _ in 0..n {
        step(&model, &mut data, command);
        assert!(
            data.fault.is_none(),
            "{}",
            data.fault_message(&model).unwrap_or_default()
        );
        worst = worst.max(data.loop_violation_length);
    }
    assert!(worst <= 1e-6, "loop violation {worst} m");
    assert!(
        data.loop_violation_angle <= 1e-6,
        "angle violation {}",
        data.loop_violation_angle
    );
    (model, data)
}

#[test]
fn ten_seconds_at_rest() {
    let (model, data) = run(10.0, &Command::default());
    assert!(data.q().iter().all(|x| x.is_finite()));
    // The machine settles on its ground springs: it has not run away.
    let z = data.body_pos[model.body_index("rear_frame").unwrap()].z;
    assert!((0.9..1.05).contains(&z), "rear frame at z = {z}");
}

#[test]
fn ten_seconds_working() {
    let mut command = Command::default();
    // Slew, lift, fold, telescope out, rotate, tilt.
    command.channels[..6].copy_from_slice(&[0.5, 0.3, -0.3, 0.5, 0.5, -0.3]);
    let (model, data) = run(10.0, &command);
    let slew = model.joint_body("slew").unwrap();
    let q_slew = data.q()[model.bodies[slew].joint.q_adr];
    assert!(q_slew > 1.0, "slew angle {q_slew}");
    assert_eq!(data.warnings.projection_not_converged, 0);
}
