//! Stage 4b, the soil's bounded reactions on the bucket.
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
//! to a relative change of 1e-10 or [`SWEEPS`] sweeps. Then `z̈ += A⁻¹ Jᵀ λ`.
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
//! (vdot, lhs factor, soil rows) => (vdot, soil reactions, predicted free edge velocity)

use crate::data::Data;
use crate::math::linalg::cholesky_solve;
use crate::model::Model;
use crate::terrain::bucket::{ROW_FRICTION, SOIL_ROWS};

/// Projected Gauss-Seidel sweeps at most.
pub(crate) const SWEEPS: usize = 60;

pub(crate) fn limit_soil(model: &Model, data: &mut Data) {
    let (Some(sm), Some(sd)) = (&model.contact.soil, &mut data.contact.soil) else {
        return;
    };
    let nv = model.nv;
    let h = model.timestep;
    let b = sm.bucket.body;
    // The edge midpoint, for the predicted free velocity.
    let rot = &data.body_rot[b];
    let pos = &data.body_pos[b];
    let mid = (rot * sm.bucket.edge_a + rot * sm.bucket.edge_b) * 0.5 + pos;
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

    let mut active = [false; SOIL_ROWS];
    let mut any = false;
    for (k, r) in sd.rows.iter().enumerate() {
        active[k] = r.active && r.bound > 0.0 && r.bound.is_finite();
        any |= active[k];
    }
    if !any {
        sd.lambda = [0.0; SOIL_ROWS];
        sd.apply_reactions();
        sd.power_start = 0.0;
        return;
    }
    // J rows, A⁻¹ Jᵀ, b.
    let mut rhs = [0.0; SOIL_ROWS];
    for k in 0..SOIL_ROWS {
        if !active[k] {
            continue;
        }
        let unit = sd.rows[k].unit;
        let jac = &mut data.soil_jac[k * nv..(k + 1) * nv];
        jac.fill(0.0);
        let mut i = b;
        while i != 0 {
            let j = &model.bodies[i].joint;
            for l in j.v_adr..j.v_adr + j.kind.nv() {
                jac[l] = data.dof_axis[l].dot(&unit);
            }
            i = model.bodies[i].parent;
        }
        rhs[k] = jac
            .iter()
            .zip(data.v.iter().zip(&data.vdot))
            .map(|(j, (v, a))| j * (v + h * a))
            .sum();
        let y = &mut data.soil_y[k * nv..(k + 1) * nv];
        y.copy_from_slice(jac);
        cholesky_solve(&data.lhs, nv, y);
    }
    let mut g = [[0.0; SOIL_ROWS]; SOIL_ROWS];
    for k in 0..SOIL_ROWS {
        if !active[k] {
            continue;
        }
        for j in k..SOIL_ROWS {
            if !active[j] {
                continue;
            }
            let x: f64 = data.soil_jac[k * nv..(k + 1) * nv]
                .iter()
                .zip(&data.soil_y[j * nv..(j + 1) * nv])
                .map(|(a, y)| a * y)
                .sum();
            g[k][j] = x;
            g[j][k] = x;
        }
    }
    // Projected Gauss-Seidel, warm-started.
    let lambda = &mut sd.lambda;
    let bounds = |k: usize, lambda: &[f64; SOIL_ROWS]| -> (f64, f64) {
        let r = &sd.rows[k];
        if k >= ROW_FRICTION {
            let f = r.bound * lambda[r.normal].max(0.0);
            (-f, f)
        } else {
            (0.0, r.bound)
        }
    };
    for k in 0..SOIL_ROWS {
        if active[k] {
            let (lo, hi) = bounds(k, lambda);
            lambda[k] = lambda[k].clamp(lo, hi);
        } else {
            lambda[k] = 0.0;
        }
    }
    for _ in 0..SWEEPS {
        let mut change: f64 = 0.0;
        let mut scale: f64 = 0.0;
        for k in 0..SOIL_ROWS {
            if !active[k] || !(g[k][k] > 0.0) {
                continue;
            }
            let w: f64 = rhs[k] + h * g[k].iter().zip(lambda.iter()).map(|(a, l)| a * l).sum::<f64>();
            let (lo, hi) = bounds(k, lambda);
            let new = (lambda[k] - w / (h * g[k][k])).clamp(lo, hi);
            change = change.max((new - lambda[k]).abs());
            scale = scale.max(new.abs());
            lambda[k] = new;
        }
        if change <= 1e-10 * scale.max(1.0) {
            break;
        }
    }
    for k in 0..SOIL_ROWS {
        let l = sd.lambda[k];
        if !active[k] || l == 0.0 {
            continue;
        }
        for (a, y) in data.vdot.iter_mut().zip(&data.soil_y[k * nv..(k + 1) * nv]) {
            *a += y * l;
        }
    }
    sd.apply_reactions();
    sd.power_start = data.body_twist[b].dot(&sd.resist);
}
