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

pub mod snapshot;

pub mod load;

/// The old `sim_core::sim` path: [`data`] and [`step`] together (one release of
/// compatibility).
pub mod sim {
    pub use crate::data::*;
    pub use crate::step::{coupling, step};
}

// The old crate name, for the compatibility test below: what a dependency renamed
// `sim_core = { package = "sim-physics", … }` sees.
#[cfg(test)]
extern crate self as sim_core;

#[cfg(test)]
mod compat {
    // Every path of the single `sim-core` crate that the physics kept, as users and tests
    // wrote them before the split.
    use sim_core::contact::{ContactModel, Friction, Pair};
    use sim_core::hydraulics::Circuit;
    use sim_core::mbs::constraints::mobility;
    use sim_core::mbs::spatial::{Force, Motion};
    use sim_core::model::spec::Source;
    use sim_core::model::{
        ErrorKind, IntegratorKind, JointKind, LoadError, Loader, Location, Model, Shape,
    };
    use sim_core::sim::{Command, Data, FaultKind, MAX_CHANNELS, step};
    use sim_core::terrain::heightfield::HeightGrid;
    use sim_core::terrain::lugre::LuGre;

    #[test]
    fn old_sim_core_paths_still_name_the_same_items() {
        let xml = r#"<machine name="pendulum">
            <body name="bob"><inertial mass="1" com="0 0 -0.5" inertia="0.1 0.1 0.1"/></body>
            <joint name="pivot" type="revolute" parent="world" child="bob" axis="0 1 0"/>
        </machine>"#;
        let loaded = Model::from_xml_str("compat.xml", xml);
        let model = match loaded {
            Ok(m) => m,
            Err(e) => {
                let e: LoadError = e;
                panic!("{e}")
            }
        };
        let mut data = Data::new(&model);
        step(&model, &mut data, &Command::default());
        assert_eq!(data.steps, 1);
        assert_eq!(Command::default().channels.len(), MAX_CHANNELS);
        assert_eq!(model.integrator, IntegratorKind::SemiImplicitEuler);
        assert_eq!(JointKind::from_name("revolute"), Some(JointKind::Revolute));
        let _: Loader = Loader::new("models/excavator").variant("bucket", "small");
        let _ = (
            std::mem::size_of::<ErrorKind>(),
            std::mem::size_of::<Location>(),
            std::mem::size_of::<Source>(),
            std::mem::size_of::<Shape>(),
            std::mem::size_of::<FaultKind>(),
            std::mem::size_of::<Force>(),
            std::mem::size_of::<Motion>(),
            std::mem::size_of::<ContactModel>(),
            std::mem::size_of::<Friction>(),
            std::mem::size_of::<Pair>(),
            std::mem::size_of::<Circuit>(),
            std::mem::size_of::<HeightGrid>(),
            std::mem::size_of::<LuGre>(),
        );
        let _ = mobility;
    }
}
