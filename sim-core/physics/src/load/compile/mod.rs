//! Second pass: resolve names, order the kinematic tree, check the topology and produce
//! the flat [`Model`].
//!
//! The passes, in order: unique names (`names`), the kinematic tree and its bodies
//! (`tree`), cut joints and drivers as constraint rows (`constraints`), force elements
//! (`forces`), the hydraulic circuit (`hydraulics`), contact (`contact`), then the
//! initial configuration's checks (`initial`).

use super::spec::*;
use crate::model::*;

mod constraints;
mod contact;
mod forces;
mod hydraulics;
mod initial;
mod names;
mod tree;

pub use contact::at as contact_error_at;
pub use initial::PENALTY_RATIO;
use nalgebra::Vector3;
use std::path::Path;

/// Compiles a validated description into a `Model`.
pub fn compile(spec: &MachineSpec, source: &Path) -> Result<Model, LoadError> {
    check_sizes(spec)?;
    names::check_names(spec)?;
    let names = names::Names::new(spec);
    let tree = tree::order(spec, &names)?;
    let mut mech = tree::bodies(spec, &tree)?;
    let markers = tree::markers(spec, &tree);
    let penalty = constraints::Penalties::new(spec);
    let mut rows = constraints::Rows::default();
    let loops = constraints::loops(spec, &tree, &mech.bodies, &penalty, &mut rows);
    let drivers = constraints::drivers(spec, &mech, &penalty, &mut rows)?;
    let servos = forces::servos(spec, &mech)?;
    let spring_dampers = forces::spring_dampers(spec, &names, &tree)?;
    let loads = forces::loads(spec, &names, &tree)?;

    let marker = |r: &str, src: &Source| -> Result<(usize, Vector3<f64>), LoadError> {
        let m = names.marker(r, src, "marker")?;
        Ok((tree.model_body(&m), m.pose.translation.vector))
    };
    let scalar_coordinate =
        |joint: &str, coordinate: usize, src: &Source| -> Result<(usize, usize, f64), LoadError> {
            mech.scalar_coordinate(joint, coordinate, src)
        };
    let hydraulics = hydraulics::compile_hydraulics(spec, &marker, &scalar_coordinate)?;
    tree::world_geometry(spec, &mut mech.bodies[0]);
    let contact = contact::compile(spec, &mech.bodies)?;

    let tree::Mechanism {
        bodies,
        dofs,
        q0,
        v0,
        joint_springs,
        joint_limits,
    } = mech;
    let constraints::Rows { nc, row_penalty } = rows;
    let model = Model {
        name: spec.name.clone(),
        source: source.to_path_buf(),
        timestep: spec.solver.timestep,
        integrator: spec.solver.integrator,
        projection: spec.solver.projection,
        projection_tolerance: spec.solver.projection_tolerance,
        projection_iterations: spec.solver.projection_iterations,
        gravity: spec.gravity,
        nq: q0.len(),
        nv: v0.len(),
        nc,
        bodies,
        dofs,
        markers,
        loops,
        drivers,
        joint_springs,
        joint_limits,
        spring_dampers,
        loads,
        servos,
        slots: spec
            .slots
            .iter()
            .map(|s| Slot {
                name: s.name.clone(),
                variants: s.variants.iter().map(|(n, _)| n.clone()).collect(),
                default: s.default.clone(),
                chosen: s.chosen.clone(),
            })
            .collect(),
        q0,
        v0,
        row_penalty,
        row_effective_mass: Vec::new(),
        hydraulics,
        contact,
    };
    initial::finish(model, spec, &tree.order, source)
}

/// What `Data` will allocate, checked before anything is: coordinates (`nv × nv`
/// matrices) and constraint rows (`nc × nv`), counted joint by joint so that the error
/// names the joint or driver that crosses the limit.
fn check_sizes(spec: &MachineSpec) -> Result<(), LoadError> {
    use crate::load::error::ErrorKind;
    use crate::load::limits::{MAX_CONSTRAINT_ROWS, MAX_COORDINATES};
    let (mut nq, mut nv, mut nc) = (0usize, 0usize, 0usize);
    for j in &spec.joints {
        if j.cut {
            nc += j.kind.cut_rows();
        } else {
            nq += j.kind.nq();
            nv += j.kind.nv();
        }
        if nq > MAX_COORDINATES || nv > MAX_COORDINATES {
            return Err(j.source.error(ErrorKind::Invalid(format!(
                "more than {MAX_COORDINATES} joint coordinates (the loader's MAX_COORDINATES)"
            ))));
        }
        if nc > MAX_CONSTRAINT_ROWS {
            return Err(j.source.error(ErrorKind::Invalid(format!(
                "more than {MAX_CONSTRAINT_ROWS} constraint rows (the loader's MAX_CONSTRAINT_ROWS)"
            ))));
        }
    }
    for d in &spec.drivers {
        nc += 1;
        if nc > MAX_CONSTRAINT_ROWS {
            return Err(d.source.error(ErrorKind::Invalid(format!(
                "more than {MAX_CONSTRAINT_ROWS} constraint rows (the loader's MAX_CONSTRAINT_ROWS)"
            ))));
        }
    }
    Ok(())
}
