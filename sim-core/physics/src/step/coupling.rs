//! Actuators and the mechanism: strokes and stroke velocities from the multibody
//! kinematics, forces back as equal and opposite forces along the cylinder line (into
//! `body_force`, wrenches about the world origin) or as a joint torque (into `dof_force`),
//! and the implicit treatment of the actuator stiffness in eq. (10)'s solve.
//!
//! Each actuator `k` has a velocity row `J_k` (`ẋ_k = J_k ż`: the stroke rate along the
//! line between the pins, or the motor speed `ratio · q̇`) and, from the pressure solve, a
//! force linear in the new velocities, `F = F* − K_c (ẋ_{n+1} − ẋ_n)`. Eq. (10) with those
//! forces is `(A + h Jᵀ K_c J) z̈ = rhs(F*)`, `A = M* + Φzᵀ α Φz`. `implicit_actuators`
//! solves it from the dynamics stage's `z̈* = A⁻¹ rhs(F*)` and the factor of `A` with the
//! Woodbury identity,
//!
//! `z̈ = z̈* − Y (I + h K_c J Y)⁻¹ h K_c J z̈*`, `Y = A⁻¹ Jᵀ`,
//!
//! a few back-substitutions of size `nv` and one actuator-sized solve, without touching
//! the mass matrix or its factor (which the projections reuse).
//!
//! This is the one stage that sees both the hydraulic state and the mechanism: the
//! hydraulics' own stages ([`predict`], [`couple`], [`finish`], [`reset`]) are here, and
//! [`crate::hydraulics`] only ever sees its circuit and its state.

#[cfg(test)]
use crate::math::linalg::cholesky_solve;

use crate::data::{Data, FaultKind};
use crate::hydraulics::sparse::{self, BLOCK, Block};
use crate::hydraulics::{Circuit, network};
use crate::math::spatial::Force;
use crate::model::Model;

/// The degrees of freedom actuator `k`'s velocity row `J_k` can be non-zero on.
#[inline]
fn row_dofs(c: &Circuit, k: usize) -> impl Iterator<Item = usize> + '_ {
    let nc = c.cylinders.len();
    let (b, a, m) = match c.cylinders.get(k) {
        Some(cyl) => (&cyl.dofs_b[..], &cyl.dofs_a[..], None),
        None => (&[][..], &[][..], Some(c.motors[k - nc].dof)),
    };
    b.iter().chain(a).copied().chain(m)
}

/// Strokes, velocities, line directions and pin positions of every actuator at the current
/// kinematics, into the reported state (`stroke`, `stroke_rate`) and the scratch the next
/// [`forces`] uses (`line`, `pin_a`, `pin_b`). Called after every step and at reset, so at
/// the start of a step these describe the current state and need no recomputation.
pub(crate) fn actuator_kinematics(model: &Model, data: &mut Data) {
    let c = &model.hydraulics;
    let s = &mut data.hydraulics;
    for (k, cyl) in c.cylinders.iter().enumerate() {
        let pa = data.body_pos[cyl.body_a] + data.body_rot[cyl.body_a] * cyl.point_a;
        let pb = data.body_pos[cyl.body_b] + data.body_rot[cyl.body_b] * cyl.point_b;
        let d = pb - pa;
        let len = d.norm();
        let n = if len > 1e-12 { d / len } else { d * 0.0 };
        let va = data.body_twist[cyl.body_a].point_velocity(&pa);
        let vb = data.body_twist[cyl.body_b].point_velocity(&pb);
        s.stroke[k] = len - cyl.params.attachment_length;
        s.stroke_rate[k] = n.dot(&(vb - va));
        let sc = &mut s.scratch;
        sc.line[k] = n;
        sc.pin_a[k] = pa;
        sc.pin_b[k] = pb;
    }
    let nc = c.cylinders.len();
    for (m, mot) in c.motors.iter().enumerate() {
        s.stroke[nc + m] = mot.params.ratio * data.q[mot.q_index];
        s.stroke_rate[nc + m] = mot.params.ratio * data.v[mot.dof];
    }
}

/// Actuator forces at the predicted pressures, the coupling matrix `K_c`, the velocity
/// rows `J`, and the forces applied to the bodies and joints.
pub(crate) fn forces(model: &Model, data: &mut Data) {
    let c: &Circuit = &model.hydraulics;
    let h = model.timestep;
    let nf = c.free;
    let na = c.actuators();
    let nv = model.nv;
    let nc = c.cylinders.len();
    let hs = &mut data.hydraulics;
    let sc = &mut hs.scratch;
    for k in 0..na {
        let (a, b) = c.actuator_nets(k);
        let (aa, ab) = c.actuator_areas(k);
        let fp = aa * sc.p_star[a] - ab * sc.p_star[b];
        sc.lin[k] = match c.cylinders.get(k) {
            Some(cyl) => cyl.params.force(sc.x0[k], sc.u0[k], fp, h),
            None => c.motors[k - nc].params.torque(sc.u0[k], fp),
        };
    }
    for k in 0..na {
        let (a, b) = c.actuator_nets(k);
        let (aa, ab) = c.actuator_areas(k);
        let phi = sc.lin[k].pressure_factor;
        for j in 0..na {
            let mut dfp = 0.0;
            if a < nf {
                dfp += aa * sparse::at(&sc.sol, nf, a, 1 + j);
            }
            if b < nf {
                dfp -= ab * sparse::at(&sc.sol, nf, b, 1 + j);
            }
            sc.coupling[k * na + j] = -phi * dfp;
        }
        hs.actuator_stiffness[k] = sc.coupling[k * na + k] / h / phi.max(1e-12);
        sc.coupling[k * na + k] += sc.lin[k].damping;
    }
    sc.jac.fill(0.0);
    for (k, cyl) in c.cylinders.iter().enumerate() {
        let f = sc.line[k] * sc.lin[k].force;
        data.body_force[cyl.body_b].add(&Force::at_point(f, &sc.pin_b[k]));
        data.body_force[cyl.body_a].add(&Force::at_point(-f, &sc.pin_a[k]));
        let row = &mut sc.jac[k * nv..(k + 1) * nv];
        let n = sc.line[k];
        for (dofs, pin, sign) in [
            (&cyl.dofs_b, sc.pin_b[k], 1.0),
            (&cyl.dofs_a, sc.pin_a[k], -1.0),
        ] {
            // n · (v + ω × p) = n · v + ω · (p × n).
            let (lin, ang) = (n * sign, pin.cross(&n) * sign);
            for &l in dofs {
                let axis = &data.dof_axis[l];
                row[l] += lin.dot(&axis.lin) + ang.dot(&axis.ang);
            }
        }
    }
    for (m, mot) in c.motors.iter().enumerate() {
        let k = nc + m;
        data.dof_force[mot.dof] += mot.params.ratio * sc.lin[k].force;
        sc.jac[k * nv + mot.dof] = mot.params.ratio;
    }
}

/// Solves a small dense system `a x = b` in place by Gaussian elimination with partial
/// pivoting (row-major `n × n`; `a` is destroyed, `b` becomes `x`).
fn solve_small(a: &mut [f64], n: usize, b: &mut [f64]) {
    for k in 0..n {
        let mut best = k;
        let mut big = a[k * n + k].abs();
        for i in k + 1..n {
            let v = a[i * n + k].abs();
            if v > big {
                best = i;
                big = v;
            }
        }
        if big == 0.0 {
            continue;
        }
        if best != k {
            let (top, bottom) = a.split_at_mut(best * n);
            top[k * n..k * n + n].swap_with_slice(&mut bottom[..n]);
            b.swap(k, best);
        }
        let (top, rest) = a.split_at_mut((k + 1) * n);
        let row_k = &top[k * n + k..k * n + n];
        let inv = 1.0 / row_k[0];
        let bk = b[k];
        for (i, row_i) in rest.chunks_exact_mut(n).enumerate() {
            let f = row_i[k] * inv;
            if f != 0.0 {
                for (x, y) in row_i[k..].iter_mut().zip(row_k) {
                    *x -= f * y;
                }
                b[k + 1 + i] -= f * bk;
            }
        }
    }
    for i in (0..n).rev() {
        let row = &a[i * n..(i + 1) * n];
        let s: f64 = row[i + 1..]
            .iter()
            .zip(&b[i + 1..])
            .map(|(x, y)| x * y)
            .sum();
        b[i] = if row[i] != 0.0 {
            (b[i] - s) / row[i]
        } else {
            0.0
        };
    }
}

/// `Z ← L⁻¹ Z` for the row-major lower-triangular Cholesky factor `l` (`n × n`) and a
/// block-major panel `z` of right-hand sides (see [`Block`]), `inv` the reciprocal
/// diagonal.
///
/// Rows before `first` are zero in every right-hand side, and stay zero.
fn forward_many(l: &[f64], inv: &[f64], n: usize, z: &mut [Block], first: usize) {
    for panel in z.chunks_exact_mut(n) {
        for i in first..n {
            let (done, rest) = panel.split_at_mut(i);
            let mut acc = rest[0];
            for (lij, zj) in l[i * n + first..i * n + i].iter().zip(&done[first..]) {
                for k in 0..BLOCK {
                    acc[k] -= lij * zj[k];
                }
            }
            for x in acc.iter_mut() {
                *x *= inv[i];
            }
            rest[0] = acc;
        }
    }
}

/// `x ← L⁻ᵀ x`, by rows of `L` (contiguous), `inv` the reciprocal diagonal.
fn backward(l: &[f64], inv: &[f64], n: usize, x: &mut [f64]) {
    for i in (0..n).rev() {
        let row = &l[i * n..i * n + i + 1];
        let (before, rest) = x.split_at_mut(i);
        let xi = rest[0] * inv[i];
        rest[0] = xi;
        for (b, lij) in before.iter_mut().zip(&row[..i]) {
            *b -= lij * xi;
        }
    }
}

/// The Woodbury correction of `vdot` (see the module doc); also predicts the actuator
/// velocities at the end of the step. Needs `lhs` to hold the factor `L Lᵀ` of eq. (10)'s
/// leading matrix at the current positions, as `mbs::dynamics::solve` leaves it.
///
/// With `Z = L⁻¹ Jᵀ`: `J A⁻¹ Jᵀ = Zᵀ Z` and `Y w = L⁻ᵀ (Z w)`, so the correction needs one
/// forward substitution per actuator and a single back substitution.
pub(crate) fn implicit_actuators(model: &Model, data: &mut Data) {
    let c = &model.hydraulics;
    let na = c.actuators();
    if na == 0 {
        return;
    }
    let nv = model.nv;
    let h = model.timestep;
    let hs = &mut data.hydraulics;
    let sc = &mut hs.scratch;
    for (i, d) in sc.inv_diag.iter_mut().enumerate() {
        *d = 1.0 / data.lhs[i * nv + i];
    }
    let first = c.first_dof.min(nv);
    for panel in sc.y.chunks_exact_mut(nv) {
        panel[first..].fill([0.0; BLOCK]);
    }
    for k in 0..na {
        let (p, ck) = (k / BLOCK, k % BLOCK);
        for l in row_dofs(c, k) {
            sc.y[p * nv + l][ck] = sc.jac[k * nv + l];
        }
    }
    forward_many(&data.lhs, &sc.inv_diag, nv, &mut sc.y, first);
    // gram = Zᵀ Z = J A⁻¹ Jᵀ, a block of outer products per pair of panels.
    let panels = sparse::blocks(na);
    for pk in 0..panels {
        for pj in pk..panels {
            let mut g = [[0.0; BLOCK]; BLOCK];
            for (a, b) in sc.y[pk * nv + first..(pk + 1) * nv]
                .iter()
                .zip(&sc.y[pj * nv + first..(pj + 1) * nv])
            {
                for (gr, ar) in g.iter_mut().zip(a) {
                    for (x, bs) in gr.iter_mut().zip(b) {
                        *x += ar * bs;
                    }
                }
            }
            for (r, gr) in g.iter().enumerate() {
                let k = pk * BLOCK + r;
                for (s, &x) in gr.iter().enumerate() {
                    let j = pj * BLOCK + s;
                    if k < na && j < na {
                        sc.gram[k * na + j] = x;
                        sc.gram[j * na + k] = x;
                    }
                }
            }
        }
    }
    for (k, m) in hs.actuator_mass.iter_mut().enumerate() {
        let g = sc.gram[k * na + k];
        *m = if g > 0.0 { 1.0 / g } else { f64::INFINITY };
    }
    // d = J z̈*; small = I + h K_c G, small_rhs = h K_c d.
    for k in 0..na {
        sc.u_pred[k] = row_dofs(c, k)
            .map(|l| sc.jac[k * nv + l] * data.vdot[l])
            .sum();
    }
    for k in 0..na {
        let kc = &sc.coupling[k * na..(k + 1) * na];
        let mk = &mut sc.small[k * na..(k + 1) * na];
        mk.fill(0.0);
        for (&x, gm) in kc.iter().zip(sc.gram.chunks_exact(na)) {
            if x != 0.0 {
                for (y, g) in mk.iter_mut().zip(gm) {
                    *y += h * x * g;
                }
            }
        }
        mk[k] += 1.0;
        sc.small_rhs[k] = h * kc.iter().zip(&sc.u_pred).map(|(x, d)| x * d).sum::<f64>();
    }
    solve_small(&mut sc.small, na, &mut sc.small_rhs);
    // z̈ −= L⁻ᵀ (Z w).
    let corr = &mut sc.corr;
    corr.fill(0.0);
    for (k, &w) in sc.small_rhs[..na].iter().enumerate() {
        let (p, ck) = (k / BLOCK, k % BLOCK);
        for (x, z) in corr[first..]
            .iter_mut()
            .zip(&sc.y[p * nv + first..(p + 1) * nv])
        {
            *x += w * z[ck];
        }
    }
    backward(&data.lhs, &sc.inv_diag, nv, corr);
    for (a, x) in data.vdot.iter_mut().zip(corr.iter()) {
        *a -= x;
    }
    for k in 0..na {
        sc.u_pred[k] = row_dofs(c, k)
            .map(|l| sc.jac[k * nv + l] * (data.v[l] + h * data.vdot[l]))
            .sum();
    }
}

/// Resets the circuit state and the actuator strokes (kinematics must be current).
pub fn reset(model: &Model, data: &mut Data) {
    data.hydraulics.reset(&model.hydraulics);
    actuator_kinematics(model, data);
}

/// Stage: prepares the pressure step and applies the actuator forces.
/// (kinematics, pressures, spools, input) => (p*, sens, coupling, body_force, dof_force)
pub fn predict(model: &Model, data: &mut Data) {
    let c = &model.hydraulics;
    let h = model.timestep;
    {
        let s = &mut data.hydraulics;
        for (k, v) in c.valves.iter().enumerate() {
            let command = data.input.channels[v.params.channel];
            // A stuck spool (a malfunction) keeps its position.
            let u = if s.faults.spool_stuck[k] {
                s.spool[k]
            } else {
                v.advance_spool(s.spool[k], command)
            };
            s.scratch.spool_next[k] = u;
            s.scratch.valve_open[k] = v.params.openings(u);
        }
    }
    let s = &mut data.hydraulics;
    // The strokes of the last `finish` (or reset) are this step's start.
    s.scratch.x0.copy_from_slice(&s.stroke);
    s.scratch.u0.copy_from_slice(&s.stroke_rate);
    let converged = network::predict(c, s, h);
    if !converged {
        s.warnings.active_set_not_converged += 1;
    }
    forces(model, data);
}

/// Stage: makes the actuator forces implicit in the new velocities (see the module doc).
/// (vdot, lhs factor, coupling) => (vdot)
pub fn couple(model: &Model, data: &mut Data) {
    implicit_actuators(model, data);
}

/// Stage: the pressures at the new state, flows, oil counters, engine and fuel.
/// (kinematics at the new state, p*, sens) => (hydraulic state)
pub fn finish(model: &Model, data: &mut Data) -> Result<(), FaultKind> {
    let c = &model.hydraulics;
    let h = model.timestep;
    actuator_kinematics(model, data);
    let s = &mut data.hydraulics;
    network::finish(c, s, h).map_err(|e| match e {
        network::PressureFault::NonFinite(i) => FaultKind::NonFinitePressure(i),
        network::PressureFault::Runaway(i) => FaultKind::PressureRunaway(i),
    })?;
    let na = c.actuators();
    let sc = &s.scratch;
    for k in 0..na {
        let row = &sc.coupling[k * na..(k + 1) * na];
        let dv: f64 = row
            .iter()
            .zip(sc.u_pred.iter().zip(&sc.u0))
            .map(|(kc, (u, u0))| kc * (u - u0))
            .sum();
        s.force[k] = sc.lin[k].force - dv;
    }
    // Engine: the pumps' torque at the new pressures.
    if let Some(e) = &c.engine {
        let mut load = 0.0;
        for (k, p) in c.pumps.iter().enumerate() {
            let dp = s.pressure[p.outlet] - s.pressure[p.inlet];
            let eps = s.pump_displacement[k] * s.faults.pump_factor[k];
            load += p.params.engine_torque(eps, dp);
        }
        let f = &s.faults;
        e.advance_faulted(
            &mut s.engine,
            data.input.throttle,
            load,
            h,
            f.engine_torque_factor,
            f.engine_stalled,
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn forward_and_backward_substitution_invert_the_cholesky_factor() {
        let n = 3;
        let a = [4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0];
        let mut l = a;
        crate::math::linalg::cholesky_in_place(&mut l, n).unwrap();
        let b = [0.0, 2.0, -1.0];
        let inv: Vec<f64> = (0..n).map(|i| 1.0 / l[i * n + i]).collect();
        // b in column 1 of a one-block panel.
        let mut x: Vec<Block> = b
            .iter()
            .map(|v| {
                let mut blk = [0.0; BLOCK];
                blk[1] = *v;
                blk
            })
            .collect();
        forward_many(&l, &inv, n, &mut x, 0);
        let x: Vec<f64> = x.iter().map(|c| c[1]).collect();
        let mut x = x;
        backward(&l, &inv, n, &mut x);
        let mut y = b;
        cholesky_solve(&l, n, &mut y);
        for i in 0..n {
            assert!((x[i] - y[i]).abs() < 1e-14);
        }
    }
}
