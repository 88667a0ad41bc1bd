//! Stage 4b, the soil's plastic limit on the accelerations.

use crate::data::Data;
use crate::math::linalg::cholesky_solve;
use crate::model::Model;

/// Stage 4b: the soil resists the bucket's cutting edge but never pushes it back. With the
/// resistance `F` (draft and vertical) along the unit `u` and the edge's velocity `w = J ż`
/// along `u`
/// (`J` from the joint axes on the bucket's path), the step predicts `w⁺ = J (ż + h z̈)`;
/// `w⁺ > 0` means the force would reverse the edge's motion within the step, so the draft
/// is reduced by `ΔF = min(F, w⁺ / (h J A⁻¹ Jᵀ))` and `z̈ -= A⁻¹ Jᵀ ΔF` (one
/// back-substitution with the factor of eq. 10 in `lhs`). The failure force is a reaction:
/// it can stop the tool, it does no positive work on it. This plastic limit of the
/// regularized resistance is what keeps deep cuts stable at h = 1 ms.
/// (vdot, lhs factor, soil force) => (vdot, soil_draft_relief)
pub(crate) fn limit_soil(model: &Model, data: &mut Data) {
    data.soil_draft_relief = 0.0;
    let (Some(sm), Some(sd)) = (&model.contact.soil, &data.contact.soil) else {
        return;
    };
    let f = sd.force.norm();
    if !(f > 0.0 && f.is_finite()) {
        return;
    }
    let u = sd.force / f;
    let b = sm.bucket.body;
    let mid = (sm.bucket.edge_a + sm.bucket.edge_b) * 0.5;
    let m = data.body_pos[b] + data.body_rot[b] * mid;
    let h = model.timestep;
    data.soil_jac.fill(0.0);
    let mut i = b;
    while i != 0 {
        let j = &model.bodies[i].joint;
        for l in j.v_adr..j.v_adr + j.kind.nv() {
            data.soil_jac[l] = data.dof_axis[l].point_velocity(&m).dot(&u);
        }
        i = model.bodies[i].parent;
    }
    let w_plus: f64 = data
        .soil_jac
        .iter()
        .zip(data.v.iter().zip(&data.vdot))
        .map(|(j, (v, a))| j * (v + h * a))
        .sum();
    if w_plus <= 0.0 {
        return;
    }
    data.soil_y.copy_from_slice(&data.soil_jac);
    cholesky_solve(&data.lhs, model.nv, &mut data.soil_y);
    let g: f64 = data
        .soil_jac
        .iter()
        .zip(&data.soil_y)
        .map(|(j, y)| j * y)
        .sum();
    if g.is_nan() || g <= 0.0 {
        return;
    }
    let df = (w_plus / (h * g)).min(f);
    for (a, y) in data.vdot.iter_mut().zip(&data.soil_y) {
        *a -= y * df;
    }
    data.soil_draft_relief = df;
}
