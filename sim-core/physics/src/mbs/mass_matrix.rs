//! The reduced mass matrix `M* = Rᵀ M R` (harvester eq. 15, excavator eq. 9), by composite
//! inertias in static coordinates.
//!
//! (body_inertia, dof_axis) => (composite, mass_matrix lower triangle)
//!
//! In static coordinates column `b_k` of `R` is shared by every body beyond joint k, so
//! `M*_kl = b_kᵀ (Σ_{bodies beyond l} M̄) b_l` for k at or before l on the same branch. The
//! backward sum is the "accumulated inertia" of the semi-recursive method; entries between
//! branches are zero.

use crate::data::Data;
use crate::model::Model;

pub fn compute(model: &Model, data: &mut Data) {
    let nv = model.nv;
    let nb = model.bodies.len();
    for i in 1..nb {
        data.composite[i] = data.body_inertia[i];
    }
    for i in (2..nb).rev() {
        let p = model.bodies[i].parent;
        if p != 0 {
            let c = data.composite[i];
            data.composite[p].add(&c);
        }
    }
    data.mass_matrix.fill(0.0);
    for i in (1..nb).rev() {
        let j = &model.bodies[i].joint;
        let n = j.kind.nv();
        for l in j.v_adr..j.v_adr + n {
            let f = data.composite[i].mul(&data.dof_axis[l]);
            let row = &mut data.mass_matrix[l * nv..l * nv + nv];
            for (x, b) in row[j.v_adr..=l].iter_mut().zip(&data.dof_axis[j.v_adr..=l]) {
                *x = b.dot(&f);
            }
            let mut a = model.bodies[i].parent;
            while a != 0 {
                let ja = &model.bodies[a].joint;
                let cols = ja.v_adr..ja.v_adr + ja.kind.nv();
                for (x, b) in row[cols.clone()].iter_mut().zip(&data.dof_axis[cols]) {
                    *x = b.dot(&f);
                }
                a = model.bodies[a].parent;
            }
        }
    }
}
