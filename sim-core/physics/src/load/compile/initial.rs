//! The compiled model in its initial configuration: at least one degree of freedom, lengths
//! left open measured, the cylinders' dof paths resolved and their strokes checked at `q0`.

use crate::load::error::{ErrorKind, LoadError, Location};
use crate::load::spec::*;
use crate::mbs;
use crate::model::Model;
use nalgebra::Vector3;
use std::path::Path;

/// Checks and completes the assembled model; `order` is the spec bodies in tree order.
pub(super) fn finish(
    mut model: Model,
    spec: &MachineSpec,
    order: &[usize],
    source: &Path,
) -> Result<Model, LoadError> {
    if model.nv == 0 {
        // Every body is welded by a fixed joint; parse rejects a machine with no body.
        let kind = ErrorKind::Invalid(
            "the machine has no degree of freedom (every body hangs on a fixed joint)".into(),
        );
        return Err(match order.first() {
            Some(&b) => spec.bodies[b].source.error(kind),
            None => LoadError {
                location: Location::file_only(source),
                element: "machine".into(),
                kind,
            },
        });
    }
    fill_initial_lengths(&mut model);
    derive_penalties(&mut model);
    let parent: Vec<usize> = model.bodies.iter().map(|b| b.parent).collect();
    let dofs: Vec<(usize, usize)> = model
        .bodies
        .iter()
        .map(|b| (b.joint.v_adr, b.joint.kind.nv()))
        .collect();
    model.hydraulics.resolve_paths(&parent, &dofs);
    check_cylinder_strokes(&model, spec)?;
    Ok(model)
}

/// The default penalty α from the mechanism at `q0` (issue 17 item 2): for each cut joint
/// (and each driver) `α = κ · m̄`, [`PENALTY_RATIO`] κ, `m̄` the mean over its rows of the
/// row effective mass `m_r = 1 / (Φz M⁻¹ Φzᵀ)_rr` (kg for a length row, kg·m² for an angle
/// row): what the constraint's direction weighs. A row the mechanism's motion does not reach
/// (a planar loop's out-of-plane rows: `Φz` zero up to round-off) has no `m_r` of its own
/// and takes its joint's `m̄` (a joint with none the mechanism's mean). Rows with an α from
/// the file keep it; every row's `m_r` is kept in `Model::row_effective_mass`.
fn derive_penalties(model: &mut Model) {
    let nv = model.nv;
    model.row_effective_mass = vec![0.0; model.nc];
    if model.nc == 0 {
        return;
    }
    let mut data = crate::data::Data::unassembled(model);
    mbs::kinematics::positions(model, &mut data);
    mbs::mass_matrix::compute(model, &mut data);
    mbs::constraints::evaluate(model, &mut data, mbs::constraints::Level::Positions);
    let m = nalgebra::DMatrix::from_fn(nv, nv, |i, j| {
        let (a, b) = if i >= j { (i, j) } else { (j, i) };
        data.mass_matrix[a * nv + b]
    });
    // w_r = (Φz M⁻¹ Φzᵀ)_rr, the row's inverse effective mass.
    let mut w = vec![0.0; model.nc];
    if let Some(chol) = m.cholesky() {
        for (r, wr) in w.iter_mut().enumerate() {
            let g = nalgebra::DVector::from_column_slice(&data.phi_z[r * nv..r * nv + nv]);
            let x = g.dot(&chol.solve(&g));
            if x.is_finite() && x > 0.0 {
                *wr = x;
            }
        }
    }
    // A row whose w is round-off beside the mechanism's largest (an equation the
    // mechanism's motion does not reach: a planar loop's out-of-plane rows, whose Jacobian is
    // zero up to round-off) has no effective mass of its own.
    let most = w.iter().copied().fold(0.0, f64::max);
    let eff: Vec<f64> = w
        .iter()
        .map(|&x| if x > 1e-9 * most { 1.0 / x } else { 0.0 })
        .collect();
    // Rows grouped by constraint: a loop's rows, then each driver's.
    let mut groups: Vec<std::ops::Range<usize>> = model
        .loops
        .iter()
        .map(|l| l.first_row..l.first_row + l.rows)
        .collect();
    groups.extend(model.drivers.iter().map(|d| d.row..d.row + 1));
    let mean = |v: &[f64]| {
        let own: Vec<f64> = v.iter().copied().filter(|&e| e > 0.0).collect();
        (!own.is_empty()).then(|| own.iter().sum::<f64>() / own.len() as f64)
    };
    let overall = mean(&eff).unwrap_or(1.0);
    for g in groups {
        let group_mean = mean(&eff[g.clone()]).unwrap_or(overall);
        for r in g {
            model.row_effective_mass[r] = if eff[r] > 0.0 { eff[r] } else { group_mean };
            if model.row_penalty[r].alpha.is_nan() {
                model.row_penalty[r].alpha = PENALTY_RATIO * group_mean;
            }
        }
    }
    // The loops' and drivers' own copies: their first row's α.
    for l in &mut model.loops {
        if l.penalty.alpha.is_nan() {
            l.penalty.alpha = model.row_penalty[l.first_row].alpha;
        }
    }
    for d in &mut model.drivers {
        if d.penalty.alpha.is_nan() {
            d.penalty.alpha = model.row_penalty[d.row].alpha;
        }
    }
}

/// κ = α / m̄ of the derived default: the constraint error dynamics of eq. (10) hold to a
/// relative residual `1 / (1 + κ)`, the solve's relative round-off grows as `ε κ`; they
/// balance at `1/√ε = 6.7e7`. The measured floor (free four-bar, RK4; measured with α per
/// row, κ m_r) is flat from 1e7 to 3e7, and at 3e7 RK4 diverged at that mechanism's largest
/// step (h = 4e-2 s); the per-joint α at 2e7 runs it (4.2e-3 rad): κ = 2e7,
/// a third of the balance point (residual 5e-8, round-off 4e-9). `docs/model-format.md`
/// gives the derivation.
pub const PENALTY_RATIO: f64 = 2e7;

/// Rest lengths and rod lengths left open take the distance in the initial configuration.
fn fill_initial_lengths(model: &mut Model) {
    let mut data = crate::data::Data::unassembled(model);
    mbs::kinematics::positions(model, &mut data);
    let world_point = |data: &crate::data::Data, body: usize, p: &Vector3<f64>| {
        data.body_pos[body] + data.body_rot[body] * p
    };
    for l in &mut model.loops {
        if l.kind == JointKind::Distance && l.length < 0.0 {
            let a = world_point(&data, l.body_a, &l.frame_a.translation.vector);
            let b = world_point(&data, l.body_b, &l.frame_b.translation.vector);
            l.length = (b - a).norm();
        }
    }
    for s in &mut model.spring_dampers {
        if s.rest_length < 0.0 {
            let a = world_point(&data, s.body_a, &s.point_a);
            let b = world_point(&data, s.body_b, &s.point_b);
            s.rest_length = (b - a).norm();
        }
    }
}

/// Every cylinder must start inside its stroke (pins at `q0`, loops not yet closed, so a
/// little slack): outside it the end springs would throw the machine apart.
fn check_cylinder_strokes(model: &Model, spec: &MachineSpec) -> Result<(), LoadError> {
    if model.hydraulics.cylinders.is_empty() {
        return Ok(());
    }
    let mut data = crate::data::Data::unassembled(model);
    mbs::kinematics::positions(model, &mut data);
    for cyl in &model.hydraulics.cylinders {
        let pa = data.body_pos[cyl.body_a] + data.body_rot[cyl.body_a] * cyl.point_a;
        let pb = data.body_pos[cyl.body_b] + data.body_rot[cyl.body_b] * cyl.point_b;
        let len = (pb - pa).norm();
        let p = &cyl.params;
        let x = len - p.attachment_length;
        let slack = 0.05 * p.stroke_max;
        if x < -slack || x > p.stroke_max + slack {
            let src = spec
                .hydraulics
                .elements
                .iter()
                .find(|e| e.name == cyl.name)
                .map(|e| e.source.clone());
            let kind = ErrorKind::Invalid(format!(
                "cylinder '{}': its pins are {len:.4} m apart at q0, a stroke of {x:.4} m outside [0, {}] (attachment_length {} m)",
                cyl.name, p.stroke_max, p.attachment_length
            ));
            return Err(match src {
                Some(s) => s.error(kind),
                None => LoadError {
                    location: Location::file_only(&model.source),
                    element: "hydraulics".into(),
                    kind,
                },
            });
        }
    }
    Ok(())
}
