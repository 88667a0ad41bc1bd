//! Forward recursion from the base out (harvester eqs. 1-5, excavator eqs. 1-4).
//!
//! `positions`: (q) => (body_rot, body_pos, com_world, body_inertia, dof_axis)
//! `velocities`: (v, dof_axis) => (body_twist, body_bias)
//!
//! `dof_axis[k]` is column k of the velocity transformation `R` in static coordinates (see
//! [`crate::math::spatial`]); `body_bias` is the velocity-dependent acceleration `Ṙ ż` of each body
//! (eq. 13's `Ṙż + ḃ` with scleronomic joints).

use super::joint::relative_transform;
use crate::data::Data;
use crate::math::spatial::{Inertia, Motion};
use crate::model::{JointKind, Model};
use nalgebra::{Matrix3, Unit, Vector3};

/// Body poses, centres of mass, world inertias and the joint columns of `R`.
pub fn positions(model: &Model, data: &mut Data) {
    data.body_rot[0] = Matrix3::identity();
    data.body_pos[0] = Vector3::zeros();
    for i in 1..model.bodies.len() {
        let b = &model.bodies[i];
        let j = &b.joint;
        let p = b.parent;
        let rp = data.body_rot[p];
        let pp = data.body_pos[p];
        let r_pm = if j.parent_rot_identity {
            rp
        } else {
            rp * j.parent_rot
        };
        let o_pm = pp + rp * j.parent_frame.translation.vector;
        let q = &data.q[j.q_adr..j.q_adr + j.kind.nq()];
        let (rj, tj) = relative_transform(j, q);
        let r_m = r_pm * rj.matrix();
        let o_m = o_pm + r_pm * tj;
        let r_b = if j.child_rot_identity {
            r_m
        } else {
            r_m * j.child_inv_rot
        };
        let p_b = o_m + r_m * j.child_frame_inv.translation.vector;
        data.body_rot[i] = r_b;
        data.body_pos[i] = p_b;
        let c = p_b + r_b * b.com;
        data.com_world[i] = c;
        let jw = r_b * b.inertia * r_b.transpose();
        data.body_inertia[i] = Inertia::from_com(b.mass, &c, &jw);

        let k = j.v_adr;
        match j.kind {
            JointKind::Fixed | JointKind::Distance => {}
            JointKind::Revolute => {
                data.dof_axis[k] = Motion::rotation(r_pm * j.axis, &o_pm);
            }
            JointKind::Prismatic => {
                data.dof_axis[k] = Motion::translation(r_pm * j.axis);
            }
            JointKind::Cylindrical => {
                let u = r_pm * j.axis;
                data.dof_axis[k] = Motion::rotation(u, &o_pm);
                data.dof_axis[k + 1] = Motion::translation(u);
            }
            JointKind::Universal => {
                let u1 = r_pm * j.axis;
                let first =
                    nalgebra::Rotation3::from_axis_angle(&Unit::new_unchecked(j.axis), q[0]);
                let u2 = r_pm * (first * j.axis2);
                data.dof_axis[k] = Motion::rotation(u1, &o_pm);
                data.dof_axis[k + 1] = Motion::rotation(u2, &o_pm);
            }
            JointKind::Spherical => {
                for a in 0..3 {
                    data.dof_axis[k + a] = Motion::rotation(r_m.column(a).into_owned(), &o_m);
                }
            }
            JointKind::Free => {
                for a in 0..3 {
                    data.dof_axis[k + a] = Motion::translation(r_pm.column(a).into_owned());
                    data.dof_axis[k + 3 + a] = Motion::rotation(r_m.column(a).into_owned(), &o_m);
                }
            }
        }
    }
    add_payload(model, data);
}

/// The soil in the bucket, as a point mass at its centre of mass on the bucket body: its
/// inertia joins the bucket's (its weight is applied by the soil stage).
#[inline]
fn add_payload(model: &Model, data: &mut Data) {
    if let (Some(sm), Some(sd)) = (&model.contact.soil, &data.contact.soil)
        && sd.payload_mass > 0.0
    {
        let b = sm.bucket.body;
        let c = data.body_pos[b] + data.body_rot[b] * sm.bucket.payload_com;
        data.body_inertia[b].add(&Inertia::from_com(sd.payload_mass, &c, &Matrix3::zeros()));
    }
}

/// Body twists and velocity-product accelerations; needs [`positions`] first.
pub fn velocities(model: &Model, data: &mut Data) {
    data.body_twist[0] = Motion::ZERO;
    data.body_bias[0] = Motion::ZERO;
    for i in 1..model.bodies.len() {
        let j = &model.bodies[i].joint;
        let p = model.bodies[i].parent;
        let vp = data.body_twist[p];
        let mut v = vp;
        let nv = j.kind.nv();
        for k in j.v_adr..j.v_adr + nv {
            v.add_scaled(&data.dof_axis[k], data.v[k]);
        }
        let mut bias = data.body_bias[p];
        for k in j.v_adr..j.v_adr + nv {
            let fixed_in = if model.dofs[k].child_fixed { &v } else { &vp };
            bias.add_scaled(&fixed_in.cross_motion(&data.dof_axis[k]), data.v[k]);
        }
        data.body_twist[i] = v;
        data.body_bias[i] = bias;
    }
}

/// World position of a point given in body `b`'s frame.
#[inline]
pub fn world_point(data: &Data, b: usize, p: &Vector3<f64>) -> Vector3<f64> {
    data.body_pos[b] + data.body_rot[b] * p
}
