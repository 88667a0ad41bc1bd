//! The simulator's physics library: model loading, semi-recursive multibody dynamics,
//! hydraulics, contact and soil, and the `step` that couples them. No IPC, no processes.
//!
//! Bottom up (each module imports only those above it in this list):
//! - [`math`]: spatial algebra (6-D motions, forces, inertias) and dense Cholesky
//! - [`hydraulics`]: lumped-fluid circuits, the diesel engine and fuel ([`hydraulics::Circuit`]
//!   compiled, [`hydraulics::State`] mutable)
//! - [`terrain`]: soil cutting (Reece/McKyes), LuGre friction and tires, heightfields
//! - [`contact`]: collision shapes, the narrow phase, penalty response, the contact stage
//! - [`model`]: the compiled [`model::Model`] (MuJoCo's `mjmodel.h`)
//! - [`data`]: [`data::Data`], [`data::Command`], warnings and faults (`mjdata.h`)
//! - [`mbs`]: the multibody stages in relative joint coordinates (kinematics, `M*`, `Q*`,
//!   constraints, eq. 10, projections)
//! - [`step`]: the pipeline: one stage table, the integrators, the actuator coupling, reset and
//!   assembly
//! - [`load`]: XML model tree -> validated description -> compiled `Model`; OBJ/glTF meshes
//!
//! ```no_run
//! use sim_physics::{model::Model, step::{step, Command, Data}};
//! let model = Model::load("models/excavator")?;
//! let mut data = Data::new(&model);
//! for _ in 0..1000 {
//!     step(&model, &mut data, &Command::default());
//! }
//! # Ok::<(), sim_physics::load::LoadError>(())
//! ```
//!
//! The paths of the single `sim-core` crate this library came from keep working for one
//! release: `sim_physics::sim::{step, Data, Command}` and
//! `sim_physics::model::{Loader, LoadError, …}` are re-exports, so a dependency renamed
//! `sim_core = { package = "sim-physics", … }` compiles unchanged.

#![warn(missing_docs)]
#![allow(missing_docs)]
// Load errors carry file, line, column, element path and kind; they are built once at
// set-up, never on the step path, so their size does not matter.
#![allow(clippy::result_large_err)]

pub mod math;

pub mod hydraulics;
pub mod terrain;

pub mod contact;

pub mod model;

pub mod data;

pub mod mbs;

pub mod step;

pub mod load;

/// The old `sim_core::sim` path: [`data`] and [`step`] together (one release of
/// compatibility).
pub mod sim {
    pub use crate::data::*;
    pub use crate::step::{coupling, step};
}
