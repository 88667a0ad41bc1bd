//! The integrators over the stages 2-4 (applied forces, hydraulic prediction, `M*`, `Q*`,
//! constraints, eq. 10, the implicit actuator coupling and the soil limit):
//! semi-implicit Euler and classical RK4. (q, v, t, input) => (q, v, vdot)

use super::{coupling, soil_limit};
use crate::data::{Data, FaultKind};
use crate::mbs;
use crate::model::Model;

pub(crate) fn first_nonfinite(x: &[f64]) -> Option<usize> {
    x.iter().position(|v| !v.is_finite())
}

/// Stages 2-4 at the current (t, z, ż), kinematics already current: applied forces,
/// `M*`, `Q*`, constraints and eq. (10). (q, v, t, input) => (vdot)
fn accelerations(model: &Model, data: &mut Data) -> Result<(), FaultKind> {
    let reuse = data.factor_fresh;
    data.factor_fresh = false;
    let hydraulic = !model.hydraulics.is_empty();
    mbs::forces::apply(model, data);
    if !model.contact.is_empty() {
        for (f, c) in data.body_force.iter_mut().zip(&data.contact_force) {
            f.add(c);
        }
    }
    if hydraulic {
        coupling::predict(model, data);
    }
    if !reuse {
        mbs::mass_matrix::compute(model, data);
    }
    mbs::bias_forces::compute(model, data);
    if model.nc > 0 {
        // After the end-of-step projection `phi` and `phi_z` are current here.
        let level = if reuse {
            mbs::constraints::Level::Rates
        } else {
            mbs::constraints::Level::Full
        };
        mbs::constraints::evaluate(model, data, level);
    }
    mbs::dynamics::solve(model, data, reuse).map_err(FaultKind::SingularSystem)?;
    if hydraulic {
        coupling::couple(model, data);
    }
    soil_limit::limit_soil(model, data);
    match first_nonfinite(&data.vdot) {
        Some(i) => Err(FaultKind::NonFiniteAcceleration(i)),
        None => Ok(()),
    }
}

/// `q <- base ⊕ h v` joint by joint.
fn advance_positions(model: &Model, q: &mut [f64], base: &[f64], v: &[f64], h: f64) {
    q.copy_from_slice(base);
    mbs::joint::integrate_all(model, q, v, h);
}

pub(crate) fn semi_implicit_euler(model: &Model, data: &mut Data, h: f64) -> Result<(), FaultKind> {
    accelerations(model, data)?;
    for (v, a) in data.v.iter_mut().zip(&data.vdot) {
        *v += h * a;
    }
    advance_positions(model, &mut data.q, &data.q_prev, &data.v, h);
    Ok(())
}

/// Classical RK4 on (z, ż); rotations advance by the weighted body-rate average.
pub(crate) fn runge_kutta4(
    model: &Model,
    data: &mut Data,
    h: f64,
    t0: f64,
) -> Result<(), FaultKind> {
    // Stage 1 at the start state.
    accelerations(model, data)?;
    data.rk_acc.copy_from_slice(&data.vdot);
    data.rk_vel.copy_from_slice(&data.v_prev);
    for (stage, (c, weight)) in [(0.5, 2.0), (0.5, 2.0), (1.0, 1.0)].into_iter().enumerate() {
        // The previous stage's velocity and acceleration define this stage's state.
        if stage == 0 {
            data.scratch.copy_from_slice(&data.v_prev);
        } else {
            data.scratch.copy_from_slice(&data.v);
        }
        advance_positions(model, &mut data.q, &data.q_prev, &data.scratch, c * h);
        for ((v, v0), a) in data.v.iter_mut().zip(&data.v_prev).zip(&data.vdot) {
            *v = v0 + c * h * a;
        }
        data.time = t0 + c * h;
        mbs::kinematics::positions(model, data);
        mbs::kinematics::velocities(model, data);
        accelerations(model, data)?;
        for ((sa, a), (sv, v)) in data
            .rk_acc
            .iter_mut()
            .zip(&data.vdot)
            .zip(data.rk_vel.iter_mut().zip(&data.v))
        {
            *sa += weight * a;
            *sv += weight * v;
        }
    }
    for ((v, v0), a) in data.v.iter_mut().zip(&data.v_prev).zip(&data.rk_acc) {
        *v = v0 + h / 6.0 * a;
    }
    advance_positions(model, &mut data.q, &data.q_prev, &data.rk_vel, h / 6.0);
    Ok(())
}
