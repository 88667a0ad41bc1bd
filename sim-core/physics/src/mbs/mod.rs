//! Semi-recursive multibody dynamics in relative joint coordinates (excavator paper eqs.
//! 1-10, harvester paper eqs. 1-15).
//!
//! One file per stage: [`kinematics`] (forward recursion), [`forces`] (applied forces),
//! [`mass_matrix`] (`M* = Rᵀ M R`), [`bias_forces`] (`Q*`), [`constraints`] (cut joints and
//! drivers), [`dynamics`] (eq. 10), [`projection`] (loop-closure projections), with
//! [`joint`] transforms and [`energy`] diagnostics; the spatial algebra and dense linear
//! algebra are [`crate::math`] (re-exported here as `spatial` and `linalg`, the old paths).

pub mod bias_forces;
pub mod constraints;
pub mod dynamics;
pub mod energy;
pub mod forces;
pub mod joint;
pub mod kinematics;
pub mod mass_matrix;
pub mod projection;

pub use crate::math::{linalg, spatial};
