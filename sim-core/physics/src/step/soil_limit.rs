//! Stage 4b, the soil's plastic limit on the accelerations.

use crate::data::Data;
use crate::math::linalg::cholesky_solve;
use crate::model::Model;

/// Stage 4b: the soil resists the bucket but never pushes it back. The soil's resistive
/// wrench `W` on the bucket (cutting edge and body bearing, about the world origin; not the
/// payload's weight) has the magnitude `F = |W.force|` (or `|W.torque|` for a pure couple)
/// and the unit `Ŵ = W / F`; with `J_l = s_l · Ŵ` over the joint axes `s_l` on the bucket's
/// path, `w = J ż` is the rate at which `Ŵ` does work. The step predicts `w⁺ = J (ż + h z̈)`;
/// `w⁺ > 0` means the wrench would drive the bucket along itself within the step (reverse
/// its motion), so it is reduced by `ΔF = min(F, w⁺ / (h J A⁻¹ Jᵀ))` and
/// `z̈ -= A⁻¹ Jᵀ ΔF` (one back-substitution with the factor of eq. 10 in `lhs`). The
/// failure and bearing forces are reactions: they can stop the tool, they do no positive
/// work on it. This plastic limit of the regularized resistance is what keeps deep cuts and
/// MN-scale bearing stable at h = 1 ms. For a single force at a point this is the point's
/// velocity along the force, as before. The body's sliding friction is then limited the same
/// way on its own.
/// (vdot, lhs factor, soil wrench) => (vdot, soil_draft_relief)
pub(crate) fn limit_soil(model: &Model, data: &mut Data) {
    data.soil_draft_relief = 0.0;
    let (Some(_), Some(sd)) = (&model.contact.soil, &data.contact.soil) else {
        return;
    };
    let (resist, friction) = (sd.resist, sd.friction);
    // The whole resistive wrench first, then its sliding friction on its own: the body's
    // friction acts across the bearing direction (sideways along a trench wall, say), where
    // the first limit does not reach, and at MN-scale bearing its regularized slope would
    // reverse the slew or the carriage within a step.
    let relief = limit_along(model, data, &resist);
    limit_along(model, data, &friction);
    data.soil_draft_relief = relief;
}

/// The plastic limit along one resistive wrench `w` on the bucket (module doc); returns the
/// magnitude taken off, N.
fn limit_along(model: &Model, data: &mut Data, w: &crate::math::spatial::Force) -> f64 {
    let Some(sm) = &model.contact.soil else {
        return 0.0;
    };
    let mut f = w.lin.norm();
    if f.is_nan() || f <= 1e-12 {
        f = w.ang.norm();
    }
    if !(f > 0.0 && f.is_finite()) {
        return 0.0;
    }
    let unit = crate::math::spatial::Force {
        ang: w.ang / f,
        lin: w.lin / f,
    };
    let b = sm.bucket.body;
    let h = model.timestep;
    data.soil_jac.fill(0.0);
    let mut i = b;
    while i != 0 {
        let j = &model.bodies[i].joint;
        for l in j.v_adr..j.v_adr + j.kind.nv() {
            data.soil_jac[l] = data.dof_axis[l].dot(&unit);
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
        return 0.0;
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
        return 0.0;
    }
    let df = (w_plus / (h * g)).min(f);
    for (a, y) in data.vdot.iter_mut().zip(&data.soil_y) {
        *a -= y * df;
    }
    df
}
