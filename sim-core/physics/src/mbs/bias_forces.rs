//! The reduced force vector `Q* = Rᵀ (Q - C) - Rᵀ M (Ṙ ż)` (harvester eq. 15, excavator
//! eq. 8), by a backward sum of body wrenches in static coordinates.
//!
//! (body_force, dof_force, body_inertia, body_twist, body_bias) => (wrench_acc, bias_force)
//!
//! Each body contributes its applied wrench less its inertia wrench at zero joint
//! acceleration, `M̄ (Ṙż) + V ×* M̄ V` (the Newton-Euler form of eq. 6 in static coordinates).

use crate::data::Data;
use crate::model::Model;

pub fn compute(model: &Model, data: &mut Data) {
    let nb = model.bodies.len();
    for i in 1..nb {
        let inertia = &data.body_inertia[i];
        let v = data.body_twist[i];
        let momentum = inertia.mul(&v);
        let mut w = data.body_force[i];
        w.sub(&inertia.mul(&data.body_bias[i]));
        w.sub(&v.cross_force(&momentum));
        data.wrench_acc[i] = w;
    }
    for i in (2..nb).rev() {
        let p = model.bodies[i].parent;
        if p != 0 {
            let w = data.wrench_acc[i];
            data.wrench_acc[p].add(&w);
        }
    }
    for (k, dof) in model.dofs.iter().enumerate() {
        data.bias_force[k] = data.dof_axis[k].dot(&data.wrench_acc[dof.body]) + data.dof_force[k];
    }
}
