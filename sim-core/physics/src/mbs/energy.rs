//! Mechanical energy of the current state, for diagnostics and validation.
//!
//! (kinematics, q, v) => (kinetic, potential)

use super::kinematics::world_point;
use crate::data::Data;
use crate::math::spatial::Force;
use crate::model::Model;
use nalgebra::Vector3;

/// Kinetic energy `½ Σ Vᵀ M̄ V` and potential energy of gravity and all springs.
pub fn compute(model: &Model, data: &Data) -> (f64, f64) {
    let mut kinetic = 0.0;
    let mut potential = 0.0;
    for i in 1..model.bodies.len() {
        let v = &data.body_twist[i];
        kinetic += 0.5 * v.dot(&data.body_inertia[i].mul(v));
        potential -= model.bodies[i].mass * model.gravity.dot(&data.com_world[i]);
    }
    for s in &model.spring_dampers {
        let pa = world_point(data, s.body_a, &s.point_a);
        let pb = world_point(data, s.body_b, &s.point_b);
        let x = (pb - pa).norm() - s.rest_length;
        potential += 0.5 * s.stiffness * x * x;
    }
    for s in &model.joint_springs {
        let x = data.q[s.q_index] - s.rest;
        potential += 0.5 * s.stiffness * x * x;
    }
    for l in &model.joint_limits {
        let x = data.q[l.q_index];
        let pen = if x < l.lower {
            l.lower - x
        } else if x > l.upper {
            x - l.upper
        } else {
            0.0
        };
        potential += 0.5 * l.stiffness * pen * pen;
    }
    (kinetic, potential)
}

/// Powers (W) of the non-conservative forces at the current state, the same force laws as
/// [`super::forces::apply`] less what the potential energy holds: `[applied, actuators,
/// contact]`. Applied: marker loads, servos, and the damping of spring-dampers, joint
/// springs and stops. Actuators: the hydraulic forces (torques) times their stroke rates.
/// Contact: the contact stage's wrenches of this step on the current twists.
pub fn powers(model: &Model, data: &Data) -> [f64; 3] {
    let mut applied = 0.0;
    for s in &model.spring_dampers {
        let pa = world_point(data, s.body_a, &s.point_a);
        let pb = world_point(data, s.body_b, &s.point_b);
        let d = pb - pa;
        let len = d.norm();
        if len < 1e-12 {
            continue;
        }
        let n = d / len;
        let va = data.body_twist[s.body_a].point_velocity(&pa);
        let vb = data.body_twist[s.body_b].point_velocity(&pb);
        let rate = n.dot(&(vb - va));
        applied -= s.damping * rate * rate;
    }
    for l in &model.loads {
        let scale = l.schedule.as_ref().map_or(1.0, |s| s.at(data.time));
        let rot = data.body_rot[l.body];
        let v: Vector3<f64> = if l.local {
            rot * (l.frame.rotation * l.value)
        } else {
            l.value
        } * scale;
        let w = if l.torque {
            Force::torque(v)
        } else {
            let p = world_point(data, l.body, &l.frame.translation.vector);
            Force::at_point(v, &p)
        };
        applied += data.body_twist[l.body].dot(&w);
    }
    for s in &model.joint_springs {
        let v = data.v[s.dof];
        applied -= s.damping * v * v;
    }
    for l in &model.joint_limits {
        let x = data.q[l.q_index];
        let v = data.v[l.dof];
        if (x < l.lower && v < 0.0) || (x > l.upper && v > 0.0) {
            applied -= l.damping * v * v;
        }
    }
    for s in &model.servos {
        let reference = data.input.channels[s.channel] * s.max_speed;
        let effort = (s.gain * (reference - data.v[s.dof])).clamp(-s.max_effort, s.max_effort);
        applied += effort * data.v[s.dof];
    }
    let h = &data.hydraulics;
    let actuators: f64 = h.force.iter().zip(&h.stroke_rate).map(|(f, r)| f * r).sum();
    let contact: f64 = data
        .contact_force
        .iter()
        .zip(&data.body_twist)
        .skip(1)
        .map(|(f, t)| t.dot(f))
        .sum();
    [applied, actuators, contact]
}
