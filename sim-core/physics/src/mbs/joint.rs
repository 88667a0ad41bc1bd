//! Joint kinematics: the relative transform of each joint kind from its coordinates, and
//! the update of coordinates from velocities (quaternions stay unit length).
//!
//! Velocity coordinates: angle or length rates for scalar joints; for spherical joints the
//! angular velocity in the child marker frame; for free joints the translation rate in the
//! parent marker frame followed by the angular velocity in the child marker frame.

use crate::model::{JointKind, TreeJoint};
use nalgebra::{Quaternion, Rotation3, Unit, UnitQuaternion, Vector3};

/// Rotation `R_j(q)` and translation `t_j(q)` of the child marker in the parent marker frame.
#[inline]
pub fn relative_transform(j: &TreeJoint, q: &[f64]) -> (Rotation3<f64>, Vector3<f64>) {
    let a = &j.axis;
    match j.kind {
        JointKind::Fixed | JointKind::Distance => (Rotation3::identity(), Vector3::zeros()),
        JointKind::Revolute => (axis_angle(a, q[0]), Vector3::zeros()),
        JointKind::Prismatic => (Rotation3::identity(), a * q[0]),
        JointKind::Cylindrical => (axis_angle(a, q[0]), a * q[1]),
        JointKind::Universal => (
            axis_angle(a, q[0]) * axis_angle(&j.axis2, q[1]),
            Vector3::zeros(),
        ),
        JointKind::Spherical => (quat(&q[0..4]).to_rotation_matrix(), Vector3::zeros()),
        JointKind::Free => (
            quat(&q[3..7]).to_rotation_matrix(),
            Vector3::new(q[0], q[1], q[2]),
        ),
    }
}

#[inline]
fn axis_angle(a: &Vector3<f64>, angle: f64) -> Rotation3<f64> {
    Rotation3::from_axis_angle(&Unit::new_unchecked(*a), angle)
}

#[inline]
fn quat(q: &[f64]) -> UnitQuaternion<f64> {
    UnitQuaternion::new_unchecked(Quaternion::new(q[0], q[1], q[2], q[3]))
}

#[inline]
fn set_quat(q: &mut [f64], u: &UnitQuaternion<f64>) {
    q[0] = u.w;
    q[1] = u.i;
    q[2] = u.j;
    q[3] = u.k;
}

/// `q <- q ⊕ h v` for one joint: scalars add, quaternions turn by the body-frame rotation
/// vector `h ω`.
#[inline]
pub fn integrate(kind: JointKind, q: &mut [f64], v: &[f64], h: f64) {
    match kind {
        JointKind::Fixed | JointKind::Distance => {}
        JointKind::Revolute | JointKind::Prismatic => q[0] += h * v[0],
        JointKind::Cylindrical | JointKind::Universal => {
            q[0] += h * v[0];
            q[1] += h * v[1];
        }
        JointKind::Spherical => rotate(&mut q[0..4], &v[0..3], h),
        JointKind::Free => {
            q[0] += h * v[0];
            q[1] += h * v[1];
            q[2] += h * v[2];
            rotate(&mut q[3..7], &v[3..6], h);
        }
    }
}

/// `q <- q ⊕ h v` for every joint of the model.
pub fn integrate_all(model: &crate::model::Model, q: &mut [f64], v: &[f64], h: f64) {
    for b in &model.bodies[1..] {
        let j = &b.joint;
        let (nq, nv) = (j.kind.nq(), j.kind.nv());
        integrate(
            j.kind,
            &mut q[j.q_adr..j.q_adr + nq],
            &v[j.v_adr..j.v_adr + nv],
            h,
        );
    }
}

#[inline]
fn rotate(q: &mut [f64], w: &[f64], h: f64) {
    let rv = Vector3::new(w[0], w[1], w[2]) * h;
    let turned = quat(q) * UnitQuaternion::from_scaled_axis(rv);
    // Renormalize against round-off accumulated over many steps.
    let n = turned.as_ref().norm();
    let u = UnitQuaternion::new_unchecked(turned.into_inner() / n);
    set_quat(q, &u);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quaternion_integration_turns_by_rate_times_time() {
        let mut q = [1.0, 0.0, 0.0, 0.0];
        for _ in 0..1000 {
            rotate(&mut q, &[0.0, 0.0, std::f64::consts::PI], 1e-3);
        }
        // pi rad about z: w = cos(pi/2) = 0, k = sin(pi/2) = 1.
        assert!(
            q[0].abs() < 1e-12 && (q[3].abs() - 1.0).abs() < 1e-12,
            "{q:?}"
        );
    }
}
