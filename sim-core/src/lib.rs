//! The simulator core: model loading, semi-recursive multibody dynamics and the `step`.
//!
//! - [`model`]: XML model tree -> validated description -> compiled [`model::Model`]
//! - [`mbs`]: semi-recursive multibody dynamics in relative joint coordinates
//! - [`hydraulics`]: lumped-fluid circuits, the diesel engine and fuel, coupled to the
//!   multibody step
//! - [`sim`]: [`sim::Data`], [`sim::Command`] and [`sim::step`]
//! - [`timeline`]: command timelines (keyframe CSV, `docs/timeline.md`) for studies and
//!   the scripted input bridge
//!
//! ```no_run
//! use sim_core::{model::Model, sim::{step, Command, Data}};
//! let model = Model::load("models/excavator")?;
//! let mut data = Data::new(&model);
//! for _ in 0..1000 {
//!     step(&model, &mut data, &Command::default());
//! }
//! # Ok::<(), sim_core::model::LoadError>(())
//! ```

#![warn(missing_docs)]
#![allow(missing_docs)]
// Load errors carry file, line, column, element path and kind; they are built once at
// set-up, never on the step path, so their size does not matter.
#![allow(clippy::result_large_err)]

pub mod app;
pub mod contact;
pub mod hydraulics;
pub mod ipc;
pub mod mbs;
pub mod model;
pub mod record;
pub mod rt;
pub mod sim;
pub mod study;
pub mod terrain;
pub mod timeline;
