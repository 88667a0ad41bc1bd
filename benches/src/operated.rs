//! The full excavator under the scripted operator, as a peer engine replays it: the joint
//! path of one of our runs and the rigid MJCF of the same machine with its contact site.
//!
//! (model, scripted operator) => (per-step joint targets, carriage positions; MJCF with
//! the contact pairs and a position servo per operated joint)
//!
//! MuJoCo has no hydraulics or soil, so its machine cannot be driven by the levers. It
//! follows instead the joint path our full machine went through under the operator:
//! servos on `slew`, `boom_pin`, `arm_pin` and `bucket_pin` whose `ctrl` at step k is our
//! coordinate and velocity after step k (PD with velocity feed-forward,
//! [`PositionServo`]). The servos are critically damped at
//! [`SERVO_OMEGA`] on the joint's own inertia (the diagonal of `M*` at the start), stiff
//! enough to follow the cycle and soft enough for the explicit actuator damping at 1 ms.
//! The carriage keeps its free joint and stands on the ground through the track shoes'
//! contacts, as ours does.

use crate::export::{self, MjcfExport, MjcfOptions, PositionServo};
use nalgebra::Vector3;
use sim_physics::model::Model;
use sim_physics::sim::{Command, Data, step};
use sim_session::operator::{JOINTS, Operator};
use std::path::Path;

/// Natural frequency of the position servos, rad/s (about 5 Hz).
pub const SERVO_OMEGA: f64 = 30.0;

/// Position servos on the operator's joints, gains from the joint inertias at the start.
pub fn servo_gains(model: &Model) -> Result<Vec<PositionServo>, String> {
    let mut data = Data::new(model);
    // The step fills M*; the state it reaches does not matter here.
    step(model, &mut data, &Command::default());
    let nv = model.nv;
    JOINTS
        .iter()
        .map(|name| {
            let b = model
                .joint_body(name)
                .ok_or_else(|| format!("{}: no joint '{name}'", model.name))?;
            let v = model.bodies[b].joint.v_adr;
            let inertia = data.mass_matrix[v * nv + v];
            if !(inertia.is_finite() && inertia > 0.0) {
                return Err(format!("joint '{name}': inertia {inertia} from M*"));
            }
            Ok(PositionServo {
                joint: (*name).to_string(),
                kp: inertia * SERVO_OMEGA * SERVO_OMEGA,
                kv: 2.0 * inertia * SERVO_OMEGA,
            })
        })
        .collect()
}

/// The rigid MJCF of `model` with its contact site and the operator's joints on position
/// servos (see the module documentation).
pub fn contact_mjcf(model: &Model) -> Result<MjcfExport, String> {
    Ok(export::to_mjcf_with(
        model,
        &MjcfOptions {
            contacts: true,
            position_servos: servo_gains(model)?,
            ..MjcfOptions::default()
        },
    ))
}

/// One run of our machine under the operator.
#[derive(Debug, Clone)]
pub struct OperatedRun {
    /// Steps run.
    pub steps: usize,
    /// Our coordinates of [`JOINTS`] then their velocities after each step, step-major
    /// (`steps × 8`): the servos' `ctrl`.
    pub targets: Vec<f64>,
    /// World position of the floating base after every `sample_every` steps (the first
    /// after `sample_every` steps).
    pub base: Vec<Vector3<f64>>,
    pub sample_every: usize,
    /// Our machine faulted (the message), which makes the path worthless.
    pub fault: Option<String>,
}

/// Runs `steps` steps of `model` from its initial state under the trenching operator.
pub fn record(model: &Model, steps: usize, sample_every: usize) -> Result<OperatedRun, String> {
    let mut op = Operator::trench(model).map_err(|e| e.to_string())?;
    let index: Vec<(usize, usize)> = JOINTS
        .iter()
        .map(|n| {
            model
                .joint_body(n)
                .map(|b| (model.bodies[b].joint.q_adr, model.bodies[b].joint.v_adr))
                .ok_or_else(|| format!("{}: no joint '{n}'", model.name))
        })
        .collect::<Result<_, _>>()?;
    let base = export::floating_base(model);
    let mut data = Data::new(model);
    let mut run = OperatedRun {
        steps,
        targets: Vec::with_capacity(steps * 2 * JOINTS.len()),
        base: Vec::new(),
        sample_every: sample_every.max(1),
        fault: None,
    };
    for k in 1..=steps {
        let c = op.command(data.q(), data.time);
        step(model, &mut data, &c);
        run.targets.extend(index.iter().map(|&(q, _)| data.q()[q]));
        run.targets.extend(index.iter().map(|&(_, v)| data.v()[v]));
        if k % run.sample_every == 0 {
            run.base
                .push(base.map_or(Vector3::zeros(), |b| data.body_pos[b]));
        }
    }
    run.fault = data.fault_message(model);
    Ok(run)
}

/// Writes `values` as raw little-endian f64 (the `--ctrl` file of
/// `benches/peers/mujoco_step.py`).
pub fn write_f64(path: &Path, values: &[f64]) -> Result<(), String> {
    let bytes: Vec<u8> = values.iter().flat_map(|x| x.to_le_bytes()).collect();
    std::fs::write(path, bytes).map_err(|e| format!("cannot write {}: {e}", path.display()))
}
