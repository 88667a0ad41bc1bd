//! Closed loops and drivers: the constraint vector `Φ`, its Jacobian `Φz`, its rate `Φ̇`
//! and the velocity-product term `γ = Φ̇z ż + Φtt` of excavator eq. (10).
//!
//! (kinematics, time) => (phi, phi_z, phi_dot, gamma, loop violations)
//!
//! A cut joint is a set of primitive equations between a marker on body a and one on
//! body b: coincident points, perpendicular unit vectors, a point on a line, a fixed
//! distance. Each primitive gives a covector per body on the static twists; a row of `Φz`
//! is that covector dotted with the `R` columns of each joint on the body's path to the
//! world.

use crate::data::Data;
use crate::math::spatial::{Force, Motion};
use crate::model::{JointKind, LoopConstraint, Model};
use nalgebra::Vector3;

/// One constraint equation in terms of the two bodies' twists.
struct Row {
    phi: f64,
    ga: Force,
    gb: Force,
    /// The part of `Φ̈` that depends on velocities only, beyond the bodies' bias accelerations.
    quad: f64,
    /// A length (m) rather than an angle-like quantity.
    length: bool,
}

/// Frame of a marker in world coordinates, with its point velocity.
struct MarkerState {
    origin: Vector3<f64>,
    rot: nalgebra::Matrix3<f64>,
    omega: Vector3<f64>,
    point_velocity: Vector3<f64>,
}

fn marker_state(
    data: &Data,
    body: usize,
    frame: &nalgebra::Isometry3<f64>,
    frame_rot: &nalgebra::Matrix3<f64>,
) -> MarkerState {
    let r = data.body_rot[body];
    let origin = data.body_pos[body] + r * frame.translation.vector;
    let rot = r * frame_rot;
    let twist = &data.body_twist[body];
    MarkerState {
        origin,
        rot,
        omega: twist.ang,
        point_velocity: twist.point_velocity(&origin),
    }
}

fn point_row(a: &MarkerState, b: &MarkerState, e: Vector3<f64>) -> Row {
    Row {
        phi: e.dot(&(b.origin - a.origin)),
        ga: Force::point_along(&a.origin, &e).neg(),
        gb: Force::point_along(&b.origin, &e),
        quad: e.dot(&(b.omega.cross(&b.point_velocity) - a.omega.cross(&a.point_velocity))),
        length: true,
    }
}

/// `u · w = 0` with `u` fixed on a and `w` fixed on b.
fn perpendicular_row(a: &MarkerState, b: &MarkerState, u: Vector3<f64>, w: Vector3<f64>) -> Row {
    let uxw = u.cross(&w);
    let du = a.omega.cross(&u);
    let dw = b.omega.cross(&w);
    Row {
        phi: u.dot(&w),
        ga: Force::torque(uxw),
        gb: Force::torque(-uxw),
        quad: (a.omega - b.omega).dot(&(du.cross(&w) + u.cross(&dw))),
        length: false,
    }
}

/// `u · (p_b - p_a) = 0` with `u` fixed on a: b's point stays in a plane of a.
fn in_plane_row(a: &MarkerState, b: &MarkerState, u: Vector3<f64>) -> Row {
    let d = b.origin - a.origin;
    let gb = Force::point_along(&b.origin, &u);
    let du = a.omega.cross(&u);
    let dv = b.point_velocity - a.point_velocity;
    Row {
        phi: u.dot(&d),
        ga: gb.neg(),
        gb,
        quad: a.omega.cross(&du).dot(&d)
            + 2.0 * du.dot(&dv)
            + u.dot(&(b.omega.cross(&b.point_velocity) - a.omega.cross(&a.point_velocity))),
        length: true,
    }
}

/// `|p_b - p_a| - L = 0`.
fn distance_row(a: &MarkerState, b: &MarkerState, length: f64) -> Row {
    let d = b.origin - a.origin;
    let len = d.norm().max(1e-12);
    let n = d / len;
    let dv = b.point_velocity - a.point_velocity;
    let nv = n.dot(&dv);
    Row {
        phi: len - length,
        ga: Force::point_along(&a.origin, &n).neg(),
        gb: Force::point_along(&b.origin, &n),
        quad: (dv.dot(&dv) - nv * nv) / len
            + n.dot(&(b.omega.cross(&b.point_velocity) - a.omega.cross(&a.point_velocity))),
        length: true,
    }
}

fn loop_rows(c: &LoopConstraint, a: &MarkerState, b: &MarkerState, out: &mut [Row; 6]) -> usize {
    let u = a.rot * c.axis;
    let pa1 = a.rot * c.perp1;
    let pa2 = a.rot * c.perp2;
    let pb1 = b.rot * c.perp1;
    let pb2 = b.rot * c.perp2;
    let x = Vector3::x();
    let y = Vector3::y();
    let z = Vector3::z();
    match c.kind {
        JointKind::Spherical => {
            out[0] = point_row(a, b, x);
            out[1] = point_row(a, b, y);
            out[2] = point_row(a, b, z);
            3
        }
        JointKind::Revolute => {
            out[0] = point_row(a, b, x);
            out[1] = point_row(a, b, y);
            out[2] = point_row(a, b, z);
            out[3] = perpendicular_row(a, b, u, pb1);
            out[4] = perpendicular_row(a, b, u, pb2);
            5
        }
        JointKind::Universal => {
            out[0] = point_row(a, b, x);
            out[1] = point_row(a, b, y);
            out[2] = point_row(a, b, z);
            out[3] = perpendicular_row(a, b, u, b.rot * c.axis2);
            4
        }
        JointKind::Cylindrical => {
            out[0] = in_plane_row(a, b, pa1);
            out[1] = in_plane_row(a, b, pa2);
            out[2] = perpendicular_row(a, b, u, pb1);
            out[3] = perpendicular_row(a, b, u, pb2);
            4
        }
        JointKind::Prismatic => {
            out[0] = in_plane_row(a, b, pa1);
            out[1] = in_plane_row(a, b, pa2);
            out[2] = perpendicular_row(a, b, u, pb1);
            out[3] = perpendicular_row(a, b, u, pb2);
            out[4] = perpendicular_row(a, b, pa1, pb2);
            5
        }
        JointKind::Fixed => {
            out[0] = point_row(a, b, x);
            out[1] = point_row(a, b, y);
            out[2] = point_row(a, b, z);
            out[3] = perpendicular_row(a, b, u, pb1);
            out[4] = perpendicular_row(a, b, u, pb2);
            out[5] = perpendicular_row(a, b, pa1, pb2);
            6
        }
        JointKind::Distance => {
            out[0] = distance_row(a, b, c.length);
            1
        }
        JointKind::Free => 0,
    }
}

/// Adds `g · b_k` into the row for every joint on `body`'s path towards the world, stopping
/// at `stop` (exclusive; 0 walks to the world).
fn add_chain(
    model: &Model,
    dof_axis: &[Motion],
    row: &mut [f64],
    mut body: usize,
    stop: usize,
    g: &Force,
) {
    while body != stop {
        let j = &model.bodies[body].joint;
        for k in j.v_adr..j.v_adr + j.kind.nv() {
            row[k] += dof_axis[k].dot(g);
        }
        body = model.bodies[body].parent;
    }
}

const EMPTY_ROW: Row = Row {
    phi: 0.0,
    ga: Force::ZERO,
    gb: Force::ZERO,
    quad: 0.0,
    length: true,
};

/// What [`evaluate`] computes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Level {
    /// `phi`, `phi_z` and the violations: enough for the position projection.
    Positions,
    /// Everything: `phi`, `phi_z`, `phi_dot`, `gamma`.
    Full,
    /// `phi_dot` and `gamma` only; `phi` and `phi_z` are already current at these positions.
    Rates,
}

/// Evaluates every constraint row at the level asked for.
pub fn evaluate(model: &Model, data: &mut Data, level: Level) {
    let positions = level != Level::Rates;
    let velocity_level = level != Level::Positions;
    let nv = model.nv;
    let mut max_len: f64 = 0.0;
    let mut max_ang: f64 = 0.0;
    let mut rows = [
        EMPTY_ROW, EMPTY_ROW, EMPTY_ROW, EMPTY_ROW, EMPTY_ROW, EMPTY_ROW,
    ];
    for c in &model.loops {
        let a = marker_state(data, c.body_a, &c.frame_a, &c.rot_a);
        let b = marker_state(data, c.body_b, &c.frame_b, &c.rot_b);
        let n = loop_rows(c, &a, &b, &mut rows);
        for (i, r) in rows.iter().take(n).enumerate() {
            let ri = c.first_row + i;
            if velocity_level {
                let (va, vb) = (data.body_twist[c.body_a], data.body_twist[c.body_b]);
                let (aa, ab) = (data.body_bias[c.body_a], data.body_bias[c.body_b]);
                data.phi_dot[ri] = va.dot(&r.ga) + vb.dot(&r.gb);
                data.gamma[ri] = aa.dot(&r.ga) + ab.dot(&r.gb) + r.quad;
            }
            if !positions {
                continue;
            }
            data.phi[ri] = r.phi;
            if r.length {
                max_len = max_len.max(r.phi.abs());
            } else {
                max_ang = max_ang.max(r.phi.abs());
            }
            let row = &mut data.phi_z[ri * nv..ri * nv + nv];
            row.fill(0.0);
            // Joints shared by both paths see the sum of the two covectors once.
            let mut shared = r.ga;
            shared.add(&r.gb);
            add_chain(
                model,
                &data.dof_axis,
                row,
                c.body_a,
                c.common_ancestor,
                &r.ga,
            );
            add_chain(
                model,
                &data.dof_axis,
                row,
                c.body_b,
                c.common_ancestor,
                &r.gb,
            );
            add_chain(model, &data.dof_axis, row, c.common_ancestor, 0, &shared);
        }
    }
    let t = data.time;
    for d in &model.drivers {
        if positions {
            data.phi[d.row] = data.q[d.q_index] - (d.start + d.speed * t);
            let row = &mut data.phi_z[d.row * nv..d.row * nv + nv];
            row.fill(0.0);
            row[d.dof] = 1.0;
        }
        if velocity_level {
            data.phi_dot[d.row] = data.v[d.dof] - d.speed;
            data.gamma[d.row] = 0.0;
        }
    }
    if positions {
        data.loop_violation_length = max_len;
        data.loop_violation_angle = max_ang;
    }
}

/// Degrees of freedom of the mechanism at the current configuration: tree coordinates less
/// the rank of the loop-closure Jacobian (drivers not counted). Set-up time only: it
/// allocates.
pub fn mobility(model: &Model, data: &mut Data) -> usize {
    let nloop: usize = model.loops.iter().map(|c| c.rows).sum();
    if nloop == 0 {
        return model.nv;
    }
    evaluate(model, data, Level::Positions);
    let nv = model.nv;
    let jac = nalgebra::DMatrix::from_row_slice(nloop, nv, &data.phi_z[..nloop * nv]);
    let rank = jac.rank(1e-9 * jac.norm().max(1.0));
    nv - rank
}
