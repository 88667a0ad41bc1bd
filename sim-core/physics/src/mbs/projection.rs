//! Mass-orthogonal projections onto the constraint manifold after an integration step, the
//! companion of eq. (10) in the augmented-Lagrangian family of semi-recursive solvers
//! (Bayo and Ledesma; Cuadrado, Dopico et al.):
//!
//! positions:  `(M* + Φzᵀ α Φz) Δz = −Φzᵀ α Φ`, iterated until `|Φ|` is below tolerance
//! velocities: `(M* + Φzᵀ α Φz) Δż = −Φzᵀ α (Φz ż + Φt)`
//!
//! (q, v, lhs factor) => (q, v, phi, phi_z)
//!
//! The leading matrix is factored afresh at the new positions ([`factor_at_current`]). Reusing
//! the factor from the start of the step is not enough: α is ~1e10 times the smallest link
//! inertia, so the small part of the new `Φzᵀ` outside the range of the old one is amplified
//! by α/m and the iteration diverges once the linkage moves quickly (seen on the excavator
//! bucket linkage). With the fresh factor and the Jacobian of the same positions, each
//! iteration is a simplified Newton step (see [`positions`]); the projections keep
//! the loop-closure error at round-off level instead of the Baumgarte-bounded drift of
//! eq. (10) alone.

use super::constraints;
use super::joint::integrate_all;
use super::kinematics;
use super::{dynamics, mass_matrix};
use crate::data::Data;
use crate::math::linalg::{self, cholesky_solve};
use crate::model::Model;

fn max_abs(x: &[f64]) -> f64 {
    x.iter().fold(0.0, |m, v| m.max(v.abs()))
}

/// `scratch = −A⁻¹ Φzᵀ α c`, with `c` taken from `data.row_scratch` and `Φz` from `phi_z`,
/// or from `phi_z_start` with `start`.
fn correction(model: &Model, data: &mut Data, start: bool) {
    let nv = model.nv;
    data.scratch.fill(0.0);
    let jac = if start {
        &data.phi_z_start
    } else {
        &data.phi_z
    };
    for r in 0..model.nc {
        let a = model.row_penalty[r].alpha * data.row_scratch[r];
        if a == 0.0 {
            continue;
        }
        let row = &jac[r * nv..r * nv + nv];
        for (s, g) in data.scratch.iter_mut().zip(row) {
            *s -= g * a;
        }
    }
    cholesky_solve(&data.lhs, nv, &mut data.scratch);
}

/// Factors `M* + Φzᵀ α Φz` at the current positions into `lhs` (positions current), with
/// `phi` and `phi_z` evaluated there.
pub fn factor_at_current(model: &Model, data: &mut Data) -> Result<(), usize> {
    mass_matrix::compute(model, data);
    constraints::evaluate(model, data, constraints::Level::Positions);
    dynamics::assemble_lhs(model, data);
    linalg::cholesky_in_place(&mut data.lhs, model.nv)
}

/// Positions onto `Φ = 0`. Expects [`factor_at_current`] just before (fresh kinematics, `phi`,
/// `phi_z` and the factor); leaves kinematics, `phi` and `phi_z` fresh at the final
/// positions. Returns the iterations used.
///
/// Every iteration solves with the factor of the start positions and the Jacobian `Φz₀` of
/// those positions (a simplified Newton iteration, `Δz = −A₀⁻¹ Φz₀ᵀ α Φ(z_k)`). Taking the
/// current `Φz_kᵀ` with the old factor instead would amplify the part of `Φz_k − Φz₀` outside
/// the range of `Φz₀ᵀ` by α/m: on a light four-bar at a 1e-10 tolerance that stalled the
/// iteration at the limit in most steps and let the loop open to 4e-2 m (issue 17).
pub fn positions(model: &Model, data: &mut Data) -> usize {
    let mut used = 0;
    while used < model.projection_iterations && max_abs(&data.phi) > model.projection_tolerance {
        if used == 0 && model.projection_iterations > 1 {
            data.phi_z_start.copy_from_slice(&data.phi_z);
        }
        data.row_scratch.copy_from_slice(&data.phi);
        correction(model, data, used > 0);
        integrate_all(model, &mut data.q, &data.scratch, 1.0);
        kinematics::positions(model, data);
        constraints::evaluate(model, data, constraints::Level::Positions);
        used += 1;
    }
    used
}

/// Velocities onto `Φ̇ = 0`. Expects `phi_z` at the current positions; refreshes the twists.
pub fn velocities(model: &Model, data: &mut Data) {
    let nv = model.nv;
    for r in 0..model.nc {
        let row = &data.phi_z[r * nv..r * nv + nv];
        data.row_scratch[r] = row.iter().zip(&data.v).map(|(g, v)| g * v).sum();
    }
    for d in &model.drivers {
        data.row_scratch[d.row] -= d.speed;
    }
    correction(model, data, false);
    for (v, dv) in data.v.iter_mut().zip(&data.scratch) {
        *v += dv;
    }
    kinematics::velocities(model, data);
}
