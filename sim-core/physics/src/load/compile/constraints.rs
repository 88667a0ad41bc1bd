//! Constraint rows: cut joints become loop constraints, drivers take one row each, and
//! every row its penalty parameters (the element's, else the solver's, else the defaults).

use super::names::MarkerRef;
use super::tree::{Mechanism, Tree};
use crate::load::error::LoadError;
use crate::load::spec::*;
use crate::model::{Body, Driver, LoopConstraint, Penalty};
use nalgebra::Vector3;

/// α left open on the joint and the solver: a placeholder that
/// [`super::initial::derive_penalties`] replaces, joint by joint, with the α derived from
/// the mechanism at `q0` before the model leaves the loader.
pub(super) const ALPHA_DERIVED: f64 = f64::NAN;

/// Penalty parameters left open take the solver's, else the defaults (α derived from the
/// mechanism, see [`super::initial::derive_penalties`]).
pub(super) struct Penalties<'a> {
    solver: &'a PenaltySpec,
}

impl<'a> Penalties<'a> {
    pub(super) fn new(spec: &'a MachineSpec) -> Penalties<'a> {
        Penalties {
            solver: &spec.solver.penalty,
        }
    }

    pub(super) fn of(&self, p: &PenaltySpec) -> Penalty {
        Penalty {
            alpha: p.alpha.or(self.solver.alpha).unwrap_or(ALPHA_DERIVED),
            xi: p.xi.or(self.solver.xi).unwrap_or(1.0),
            omega: p.omega.or(self.solver.omega).unwrap_or(10.0),
        }
    }
}

/// The constraint rows so far: their count and each row's penalty.
#[derive(Default)]
pub(super) struct Rows {
    pub(super) nc: usize,
    pub(super) row_penalty: Vec<Penalty>,
}

/// Cut joints become loop constraints.
pub(super) fn loops(
    spec: &MachineSpec,
    tree: &Tree,
    bodies: &[Body],
    penalty: &Penalties<'_>,
    table: &mut Rows,
) -> Vec<LoopConstraint> {
    let model_body = |r: &MarkerRef| tree.model_body(r);
    let mut loops = Vec::new();
    for (ji, j) in spec.joints.iter().enumerate() {
        if !j.cut {
            continue;
        }
        let (p, c) = tree.resolved[ji];
        let rows = j.kind.cut_rows();
        let (perp1, perp2) = perpendiculars(&j.axis);
        let pen = penalty.of(&j.penalty);
        let (ba, bb) = (model_body(&p), model_body(&c));
        loops.push(LoopConstraint {
            common_ancestor: common_ancestor(bodies, ba, bb),
            name: j.name.clone(),
            kind: j.kind,
            body_a: model_body(&p),
            frame_a: p.pose,
            rot_a: *p.pose.rotation.to_rotation_matrix().matrix(),
            rot_b: *c.pose.rotation.to_rotation_matrix().matrix(),
            body_b: model_body(&c),
            frame_b: c.pose,
            axis: j.axis,
            perp1,
            perp2,
            axis2: j.axis2,
            length: j.length.unwrap_or(-1.0),
            first_row: table.nc,
            rows,
            penalty: pen,
        });
        table.row_penalty.extend(std::iter::repeat_n(pen, rows));
        table.nc += rows;
    }
    loops
}

/// Drivers: one row each, on a tree joint's scalar coordinate.
pub(super) fn drivers(
    spec: &MachineSpec,
    mech: &Mechanism,
    penalty: &Penalties<'_>,
    table: &mut Rows,
) -> Result<Vec<Driver>, LoadError> {
    let mut drivers = Vec::new();
    for d in &spec.drivers {
        let (dof, q_index, start) = mech.scalar_coordinate(&d.joint, d.coordinate, &d.source)?;
        let pen = penalty.of(&d.penalty);
        drivers.push(Driver {
            name: d.name.clone(),
            dof,
            q_index,
            start,
            speed: d.speed,
            row: table.nc,
            penalty: pen,
        });
        table.row_penalty.push(pen);
        table.nc += 1;
    }
    Ok(drivers)
}

fn perpendiculars(axis: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let trial = if axis.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let p1 = axis.cross(&trial).normalize();
    let p2 = axis.cross(&p1);
    (p1, p2)
}

/// The deepest body on both paths to the world.
fn common_ancestor(bodies: &[Body], a: usize, b: usize) -> usize {
    let path = |mut x: usize| {
        let mut p = vec![x];
        while x != 0 {
            x = bodies[x].parent;
            p.push(x);
        }
        p
    };
    let pa = path(a);
    path(b).into_iter().find(|x| pa.contains(x)).unwrap_or(0)
}
