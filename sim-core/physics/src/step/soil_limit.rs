//! Stage 4b, the soil's bounded reactions on the bucket and the contact forces made
//! implicit.
//!
//! The soil stage ([`crate::terrain::bucket`]) sets, at the start of the step, up to
//! [`SOIL_ROWS`] reactions on the bucket body: a unit force `U_k` at a point (about the
//! world origin) and its bound: the cutting edge's `λ ∈ [0, F_cut]` (the earthmoving
//! equation's force at this cut), each patch's normal `λ ∈ [0, Q_bearing]`, and two
//! friction directions per patch, `λ ∈ [-μ λ_n, μ λ_n]`. None is a prescribed force: the
//! soil is rigid-plastic, it gives whatever stops the tool along a row up to its strength,
//! and its strength when the machine pushes harder.
//!
//! With `J_k,l = s_l · U_k` over the joint axes `s_l` on the bucket's path, the reactions
//! change the accelerations by `A⁻¹ Jᵀ λ` (`A` = eq. 10's leading matrix, already factored
//! in `lhs`), so the velocity along row `k` at the end of the step is
//! `w_k = b_k + h (G λ)_k` with `b = J (ż + h z̈)` (z̈ without the soil) and the Delassus
//! matrix `G = J A⁻¹ Jᵀ`. The reactions solve the bounded linear complementarity problem
//! `w_k = 0` inside the bounds, `w_k ≥ 0` at the lower and `≤ 0` at the upper bound
//! (a friction row's bounds move with its normal's `λ`), by projected Gauss-Seidel:
//! `λ_k ← clamp(λ_k − w_k / (h G_kk), lo_k, hi_k)`, warm-started with the last step's `λ`,
//! to a relative change of 1e-10 or [`SWEEPS`] sweeps. Then `z̈ += A⁻¹ Jᵀ λ`. Friction
//! sticks exactly below its bound (a bucket resting in the trench does not creep).
//!
//! Cost: one back-substitution per active row for `A⁻¹ Jᵀ` (at most ten), the ≤ 10 × 10
//! `G`, and the sweeps. Nothing depends on the speed, so a stalled bucket is held exactly,
//! and nothing switches on and off between steps (the chatter of the earlier explicit,
//! speed-regularized resistance with a limit after the fact).
//!
//! The actuators' implicit stiffness (the Woodbury step of [`super::coupling`]) is not in
//! `A` here: within the step the cylinders push with the force of their implicit solve,
//! and the pressures the soil's stop builds up follow at the step's end
//! ([`super::coupling::finish`] takes the actual stroke rates).
//!
//! # Contact forces made implicit
//!
//! The contact stage applies its penalty and friction forces at the start velocities
//! (held over the step) and lists, per responding pair, a normal and two tangent rows
//! ([`crate::contact::penalty::DampRow`]) with the slope `c` of the force law in the
//! velocity (normal: `C + h K`; LuGre: `F_n ((σ0 h + σ1) / d + σ2)`, the bristle's step;
//! regularized Coulomb below `v_ε`: `μ F_n / v_ε`). Here each row's force becomes
//! `f0 + Δ` with `Δ = -c (w⁺ - w0)`, solved together with the soil's rows in the same
//! sweeps (`Δ_k ← clamp(Δ_k − (Δ_k / c_k + w_k − w0_k) / (1 / c_k + h G_kk))` within the
//! row's bounds on the total): backward Euler on the contact's stiffness and damping, so
//! the physical track and bristle values stay stable when the bucket pins the machine
//! to the soil (the explicit forces then act on a far lighter mode than the free
//! carriage's). The bristle moves with the end velocity.
//!
//! (vdot, lhs factor, soil rows, contact rows) => (vdot, soil reactions, contact
//! corrections and bristles, predicted free edge velocity, the rows' work)

use crate::data::Data;
use crate::math::linalg::cholesky_solve;
use crate::math::spatial::Force;
use crate::model::Model;
use crate::terrain::bucket::{ROW_FRICTION, SOIL_ROWS};

/// Projected Gauss-Seidel sweeps at most.
pub(crate) const SWEEPS: usize = 60;

/// `J` of a unit force on body `b` (and its opposite on body `a`, 0 for none) over the
/// joint axes on their paths into `jac`.
fn row_jacobian(
    model: &Model,
    dof_axis: &[crate::math::spatial::Motion],
    a: usize,
    b: usize,
    unit: &Force,
    jac: &mut [f64],
) {
    jac.fill(0.0);
    for (body, sign) in [(b, 1.0), (a, -1.0)] {
        let mut i = body;
        while i != 0 {
            let j = &model.bodies[i].joint;
            for l in j.v_adr..j.v_adr + j.kind.nv() {
                jac[l] += sign * dof_axis[l].dot(unit);
            }
            i = model.bodies[i].parent;
        }
    }
}

pub(crate) fn limit_soil(model: &Model, data: &mut Data) {
    data.imp_work = 0.0;
    let nv = model.nv;
    let h = model.timestep;
    let soil_rows = if model.contact.soil.is_some() {
        SOIL_ROWS
    } else {
        0
    };
    // RK4 evaluates this stage four times a step: the contact forces stay explicit there.
    let nd = match model.integrator {
        crate::model::IntegratorKind::SemiImplicitEuler => data.contact.damp_rows.len(),
        crate::model::IntegratorKind::RungeKutta4 => 0,
    };
    let n = soil_rows + nd;
    if n == 0 || data.imp_rhs.len() < n {
        return;
    }
    // The edge midpoint's predicted velocity without the soil.
    if let (Some(sm), Some(sd)) = (&model.contact.soil, &mut data.contact.soil) {
        let b = sm.bucket.body;
        let rot = &data.body_rot[b];
        let mid = (rot * sm.bucket.edge_a + rot * sm.bucket.edge_b) * 0.5 + data.body_pos[b];
        let mut free = nalgebra::Vector3::zeros();
        let mut i = b;
        while i != 0 {
            let j = &model.bodies[i].joint;
            for l in j.v_adr..j.v_adr + j.kind.nv() {
                free += data.dof_axis[l].point_velocity(&mid) * (data.v[l] + h * data.vdot[l]);
            }
            i = model.bodies[i].parent;
        }
        sd.free_edge_velocity = free;
    }
    // Rows: J, b, A⁻¹ Jᵀ.
    let mut any = false;
    for k in 0..n {
        let jac = &mut data.imp_jac[k * nv..(k + 1) * nv];
        let active = if k < soil_rows {
            let (Some(sm), Some(sd)) = (&model.contact.soil, &data.contact.soil) else {
                return;
            };
            let r = &sd.rows[k];
            let on = r.active && r.bound > 0.0 && r.bound.is_finite();
            if on {
                row_jacobian(model, &data.dof_axis, 0, sm.bucket.body, &r.unit, jac);
            }
            on
        } else {
            let r = &data.contact.damp_rows[k - soil_rows];
            row_jacobian(model, &data.dof_axis, r.body_a, r.body_b, &r.unit, jac);
            true
        };
        if !active {
            data.imp_rhs[k] = f64::NAN;
            continue;
        }
        any = true;
        let (mut w0, mut rhs) = (0.0, 0.0);
        for (j, (v, a)) in jac.iter().zip(data.v.iter().zip(&data.vdot)) {
            w0 += j * v;
            rhs += j * (v + h * a);
        }
        data.imp_w0[k] = w0;
        data.imp_rhs[k] = rhs;
        let y = &mut data.imp_y[k * nv..(k + 1) * nv];
        y.copy_from_slice(jac);
        cholesky_solve(&data.lhs, nv, y);
    }
    if !any {
        if let Some(sd) = data.contact.soil.as_mut() {
            sd.lambda = [0.0; SOIL_ROWS];
            sd.apply_reactions();
        }
        return;
    }
    let active = |k: usize, rhs: &[f64]| !rhs[k].is_nan();
    for k in 0..n {
        if !active(k, &data.imp_rhs) {
            continue;
        }
        for j in k..n {
            if !active(j, &data.imp_rhs) {
                continue;
            }
            let x: f64 = data.imp_jac[k * nv..(k + 1) * nv]
                .iter()
                .zip(&data.imp_y[j * nv..(j + 1) * nv])
                .map(|(a, y)| a * y)
                .sum();
            data.imp_g[k * n + j] = x;
            data.imp_g[j * n + k] = x;
        }
    }
    // Start values: the soil's last reactions (warm start), no contact correction.
    let x = &mut data.imp_x;
    x[..n].fill(0.0);
    let sd_rows = data.contact.soil.as_ref().map(|sd| (sd.rows, sd.lambda));
    if let Some((_, lambda)) = &sd_rows {
        x[..SOIL_ROWS].copy_from_slice(lambda);
    }
    let rows = &data.contact.damp_rows;
    // Bounds of unknown k given the others.
    let bounds = |k: usize, x: &[f64]| -> (f64, f64) {
        if k < soil_rows {
            let Some((srows, _)) = &sd_rows else {
                return (0.0, 0.0);
            };
            let r = &srows[k];
            if k >= ROW_FRICTION {
                let f = r.bound * x[r.normal].max(0.0);
                (-f, f)
            } else {
                (0.0, r.bound)
            }
        } else {
            let r = &rows[k - soil_rows];
            (r.lo - r.f0, r.hi - r.f0)
        }
    };
    for k in 0..n {
        if active(k, &data.imp_rhs) {
            let (lo, hi) = bounds(k, x);
            x[k] = x[k].clamp(lo, hi);
        } else {
            x[k] = 0.0;
        }
    }
    for _ in 0..SWEEPS {
        let mut change: f64 = 0.0;
        let mut scale: f64 = 0.0;
        for k in 0..n {
            let gkk = data.imp_g[k * n + k];
            if !active(k, &data.imp_rhs) || gkk.is_nan() || gkk <= 0.0 {
                continue;
            }
            let w = data.imp_rhs[k]
                + h * data.imp_g[k * n..k * n + n]
                    .iter()
                    .zip(x.iter())
                    .map(|(a, l)| a * l)
                    .sum::<f64>();
            let (lo, hi) = bounds(k, x);
            let new = if k < soil_rows {
                x[k] - w / (h * gkk)
            } else {
                let r = &rows[k - soil_rows];
                let inv_c = 1.0 / r.c;
                x[k] - (x[k] * inv_c + w - data.imp_w0[k]) / (inv_c + h * gkk)
            };
            let new = new.clamp(lo, hi);
            change = change.max((new - x[k]).abs());
            scale = scale.max(new.abs());
            x[k] = new;
        }
        if change <= 1e-10 * scale.max(1.0) {
            break;
        }
    }
    // Apply; the rows' end velocities for the bristles and the work.
    let mut work = 0.0;
    for k in 0..n {
        if !active(k, &data.imp_rhs) {
            continue;
        }
        let xk = x[k];
        let w_end = data.imp_rhs[k]
            + h * data.imp_g[k * n..k * n + n]
                .iter()
                .zip(x.iter())
                .map(|(a, l)| a * l)
                .sum::<f64>();
        work += 0.5 * h * xk * (data.imp_w0[k] + w_end);
        if k >= soil_rows {
            let r = &rows[k - soil_rows];
            if r.z_gain > 0.0 {
                data.contact.bristle[r.pair] += r.unit.lin * (r.z_gain * (w_end - r.w0));
            }
        }
        if xk == 0.0 {
            continue;
        }
        for (a, y) in data.vdot.iter_mut().zip(&data.imp_y[k * nv..(k + 1) * nv]) {
            *a += y * xk;
        }
    }
    data.imp_work = work;
    if let Some(sd) = data.contact.soil.as_mut() {
        sd.lambda.copy_from_slice(&x[..SOIL_ROWS]);
        sd.apply_reactions();
    }
}
