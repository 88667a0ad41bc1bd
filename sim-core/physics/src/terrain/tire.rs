//! Disc tires on a heightfield with LuGre friction, harvester paper eqs. (32)-(35), Fig. 9.
//!
//! (wheel pose and twist, ground grid, bristle states) => (wrench on the wheel, states)
//!
//! As in Fig. 9(a) a tire is a row of thin rigid discs across its width, each touching the
//! ground at one point (Fig. 9(b)): the disc point nearest the ground along the ground
//! normal. At that point:
//! - the normal force is eq. (31), `F_n = K x - C ẋ` clamped at zero, with the tire's
//!   radial stiffness and damping shared equally by its discs, `x` the depth below the
//!   ground's tangent plane;
//! - the slip velocity is the velocity of the wheel's material point there (the ground is
//!   still), so rolling without slip gives none. It is split into longitudinal (along the
//!   rolling direction `axle × n`) and lateral (along the axle in the ground plane) parts;
//! - each part drives its own LuGre bristle (eqs. 33-35, [`super::lugre`], integrated
//!   implicitly in `z`), and `F_x = -μ_x F_n`, `F_y = -μ_y F_n` with `μ` from eq. (34).
//!
//! A disc that leaves the ground unloads its bristles (z = 0).

use super::heightfield::HeightGrid;
use super::lugre::LuGre;
use crate::math::spatial::{Force, Motion};
use nalgebra::{Matrix3, Vector3};

/// A tire on a wheel body. Vectors in the wheel body frame.
#[derive(Debug, Clone, PartialEq)]
pub struct TireSpec {
    pub name: String,
    pub body: usize,
    /// Wheel centre.
    pub center: Vector3<f64>,
    /// Unit axle direction.
    pub axle: Vector3<f64>,
    pub radius: f64,
    pub width: f64,
    /// Discs across the width (1 to [`MAX_DISCS`]).
    pub discs: usize,
    /// Radial stiffness of the whole tire, N/m (K of eq. 31).
    pub radial_stiffness: f64,
    /// Radial damping of the whole tire, N s/m (C of eq. 31).
    pub radial_damping: f64,
    pub longitudinal: LuGre,
    pub lateral: LuGre,
}

/// Most discs per tire.
pub const MAX_DISCS: usize = 8;

impl TireSpec {
    /// Why the tire cannot work, if it cannot.
    pub fn check(&self) -> Result<(), String> {
        let pos = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!("tire '{}': {name} = {v} must be > 0", self.name))
            }
        };
        pos("radius", self.radius)?;
        pos("width", self.width)?;
        pos("radial_stiffness", self.radial_stiffness)?;
        if !(self.radial_damping.is_finite() && self.radial_damping >= 0.0) {
            return Err(format!(
                "tire '{}': radial_damping = {} must be >= 0",
                self.name, self.radial_damping
            ));
        }
        if self.discs == 0 || self.discs > MAX_DISCS {
            return Err(format!(
                "tire '{}': discs = {} must be 1 to {MAX_DISCS}",
                self.name, self.discs
            ));
        }
        let n = self.axle.norm();
        if !(n.is_finite() && n > 1e-9) {
            return Err(format!("tire '{}': the axle has zero length", self.name));
        }
        self.longitudinal
            .check()
            .map_err(|e| format!("tire '{}' longitudinal: {e}", self.name))?;
        self.lateral
            .check()
            .map_err(|e| format!("tire '{}' lateral: {e}", self.name))
    }

    /// Axle offset of disc `k` from the centre.
    #[inline]
    fn disc_offset(&self, k: usize) -> f64 {
        if self.discs == 1 {
            0.0
        } else {
            self.width * ((k as f64 + 0.5) / self.discs as f64 - 0.5)
        }
    }
}

/// State and output of one disc.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct DiscState {
    /// Longitudinal and lateral bristle deflections z, m.
    pub z_long: f64,
    pub z_lat: f64,
    /// Normal force, N.
    pub normal_force: f64,
    /// Slip velocities, m/s.
    pub slip_long: f64,
    pub slip_lat: f64,
    /// Friction forces on the wheel, N (along the rolling direction and the axle).
    pub force_long: f64,
    pub force_lat: f64,
    /// Contact point, world.
    pub point: Vector3<f64>,
}

/// One step of one tire: updates `discs` (length `spec.discs`) and adds the wrench on the
/// wheel body to `wheel_force`.
#[allow(clippy::too_many_arguments)]
pub fn step(
    spec: &TireSpec,
    ground: &HeightGrid,
    rot: &Matrix3<f64>,
    pos: &Vector3<f64>,
    twist: &Motion,
    discs: &mut [DiscState],
    h: f64,
    wheel_force: &mut Force,
) {
    let axle = rot * spec.axle.normalize();
    let k_disc = spec.radial_stiffness / spec.discs as f64;
    let c_disc = spec.radial_damping / spec.discs as f64;
    for (k, s) in discs.iter_mut().enumerate().take(spec.discs) {
        let c = rot * (spec.center + spec.axle.normalize() * spec.disc_offset(k)) + pos;
        let (_, n0) = ground.height_normal_at(c.x, c.y);
        let mut down = n0 - axle * axle.dot(&n0);
        let dn = down.norm();
        if dn < 1e-6 {
            // Axle along the ground normal: the disc lies flat, no rolling contact.
            *s = DiscState::default();
            continue;
        }
        down /= dn;
        let p = c - down * spec.radius;
        let (hp, n) = ground.height_normal_at(p.x, p.y);
        let x = (hp - p.z) * n.z;
        if x <= 0.0 {
            *s = DiscState::default();
            continue;
        }
        let v = twist.point_velocity(&p);
        let vn = n.dot(&v);
        let fz = (k_disc * x - c_disc * vn).max(0.0);
        let mut e_long = axle.cross(&n);
        e_long /= e_long.norm();
        let e_lat = n.cross(&e_long);
        let (v_long, v_lat) = (e_long.dot(&v), e_lat.dot(&v));
        let mu_long = spec.longitudinal.step(&mut s.z_long, v_long, h);
        let mu_lat = spec.lateral.step(&mut s.z_lat, v_lat, h);
        let f_long = -mu_long * fz;
        let f_lat = -mu_lat * fz;
        let f = n * fz + e_long * f_long + e_lat * f_lat;
        wheel_force.add(&Force::at_point(f, &p));
        s.normal_force = fz;
        s.slip_long = v_long;
        s.slip_lat = v_lat;
        s.force_long = f_long;
        s.force_lat = f_lat;
        s.point = p;
    }
}
