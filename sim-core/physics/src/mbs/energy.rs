//! Mechanical energy of the current state, for diagnostics and validation.
//!
//! (kinematics, q, v) => (kinetic, potential)

use super::kinematics::world_point;
use crate::data::Data;
use crate::model::Model;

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
