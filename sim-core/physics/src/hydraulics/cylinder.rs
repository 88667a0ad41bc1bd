//! Double-acting hydraulic cylinders with every property of excavator-paper Table 1, and
//! harvester eqs. (21)-(25).
//!
//! The cylinder lies between a marker on one body (`a`, the barrel's pin) and a marker on
//! another (`b`, the rod eye). Its stroke is `x = |p_b − p_a| − L_attach` (the attachment
//! length is the pin-to-pin length at zero stroke) and its stroke velocity the rate of
//! that distance from the multibody kinematics. The force acts along the line, pushing the
//! pins apart when positive, equal and opposite on the two bodies.
//!
//! - Chamber volumes, eq. (21): `V_A = A_A x + V_A0`, `V_B = A_B (l − x) + V_B0`, with `l`
//!   the maximum stroke. The dead volumes `V_0` (ports, end caps) keep a chamber from
//!   vanishing at the end of stroke; a chamber never goes below a tenth of its dead volume
//!   while an end damper is compressed.
//! - Chamber flows, eq. (22): `Q_A = −ẋ A_A` into the A node, `Q_B = ẋ A_B` into the B
//!   node.
//! - Compliance: each chamber adds `V (1/B_oil + 1/B_cyl)` to its node (eq. 17), with the
//!   cylinder's own oil modulus if it gives one.
//! - Leakage between the chambers, laminar: `Q = (Q_rated / dp_rated) (p_A − p_B)`.
//! - Force, eq. (23): `F = p_A A_A − p_B A_B − F_μ − c_v ẋ − F_end`.
//! - Friction, eq. (24): `F_μ = |p_A A_A − p_B A_B| (1 − η) f(|ẋ|) sgn(ẋ)`. The paper writes
//!   the driving case `(p₁A₁ − p₂A₂)(1 − η) f(ẋ)`; taking the sign from the velocity makes
//!   the friction oppose the motion also when the load drives the cylinder. `f` is the
//!   velocity-dependent coefficient of Fig. 5 as a monotone cubic spline over `|ẋ|`
//!   (falling to its minimum, then rising: a Stribeck curve), and `sgn` is smoothed as
//!   `ẋ / √(ẋ² + v_s²)` with the stick velocity `v_s`.
//! - End dampers, eq. (25): below the minimum stroke
//!   `F_Imin = k (x − x_min) + c ẋ STEP(ẋ, −1e−3, 0, 1, 0)`, above the maximum
//!   `F_Imax = k (x − x_max) + c ẋ STEP(ẋ, 0, 1e−3, 0, 1)` (the paper's argument order, see
//!   [`step`]): damping only while moving further into the stop. A second STEP over the
//!   first `end_ramp` of penetration brings the damping in, so the force is continuous in
//!   position as well as in velocity.
//!
//! For the implicit coupling to the mechanism ([`crate::step::coupling`]) the force comes as a
//! [`Linearized`]: its value at the start-of-step velocity and its sensitivities.

use super::interp::{MonotoneSpline, step};
use nalgebra::Vector3;

/// Every Table 1 property, SI.
#[derive(Debug, Clone, PartialEq)]
pub struct Params {
    pub piston_diameter: f64,
    pub rod_diameter: f64,
    /// Axial length of the piston (Table 1 "piston length"), m; with the attachment length
    /// it describes the cylinder's build (checked: shorter than the attachment length).
    pub piston_length: f64,
    /// Pin-to-pin length at zero stroke, m.
    pub attachment_length: f64,
    /// End damper positions (Table 1 minimum and maximum stroke), m.
    pub stroke_min: f64,
    pub stroke_max: f64,
    /// `B_j` of the barrel, Pa.
    pub cylinder_bulk_modulus: f64,
    /// Oil modulus in the chambers, Pa; `None`: the circuit's fluid.
    pub oil_bulk_modulus: Option<f64>,
    /// Cylinder coefficient η of eq. (24), (0, 1].
    pub efficiency: f64,
    /// Leak between the chambers at `leakage_pressure`, m³/s.
    pub leakage: f64,
    pub leakage_pressure: f64,
    /// End damper spring `k`, N/m, and damping `c`, N·s/m, of eq. (25).
    pub end_stiffness: f64,
    pub end_damping: f64,
    /// Penetration over which the end damping comes in, m.
    pub end_ramp: f64,
    /// `c_v`, N·s/m.
    pub viscous_damping: f64,
    /// `f(|ẋ|)` of eq. (24).
    pub friction: MonotoneSpline,
    /// `v_s`, m/s.
    pub stick_velocity: f64,
    /// `V_A0`, `V_B0`, m³.
    pub dead_volume_a: f64,
    pub dead_volume_b: f64,
}

/// A compiled cylinder.
#[derive(Debug, Clone, PartialEq)]
pub struct Cylinder {
    pub name: String,
    pub params: Params,
    pub body_a: usize,
    pub point_a: Vector3<f64>,
    pub body_b: usize,
    pub point_b: Vector3<f64>,
    /// Nodes of ports A (piston side) and B (rod side).
    pub a: usize,
    pub b: usize,
    /// Degrees of freedom between each pin and the pins' common ancestor body: only these
    /// change the stroke (joints both pins ride on move the cylinder rigidly). Filled by
    /// the loader.
    pub dofs_a: Vec<usize>,
    pub dofs_b: Vec<usize>,
}

/// An actuator force around the start-of-step state, for the implicit coupling:
/// `F(ẋ_{n+1}) ≈ force + pressure_factor · ΔF_p − damping · (ẋ_{n+1} − ẋ_n)`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Linearized {
    /// N (N·m for motors).
    pub force: f64,
    /// `∂F/∂F_p`: 1 − the friction's share of the pressure force.
    pub pressure_factor: f64,
    /// `−∂F/∂ẋ`, including `h k` of an engaged end spring, N·s/m.
    pub damping: f64,
}

/// The default Fig. 5-like friction curve: coefficient 1 at rest, the minimum 0.2 at
/// 0.1 m/s (harvester paper), rising to 1 at the 1 m/s maximum speed.
pub fn default_friction() -> MonotoneSpline {
    MonotoneSpline::new(vec![0.0, 0.1, 1.0], vec![1.0, 0.2, 1.0])
}

/// Friction part shared with motors: `(force, pressure_factor, damping)` of
/// `|F_p| (1 − η) f sgn_s(u)`.
#[inline]
pub(crate) fn friction(fp: f64, u: f64, efficiency: f64, f: f64, stick: f64) -> (f64, f64, f64) {
    let mu = (1.0 - efficiency) * f;
    if mu == 0.0 {
        return (0.0, 0.0, 0.0);
    }
    let den = (u * u + stick * stick).sqrt();
    let c = fp.abs() * mu / den;
    let share = mu * u / den * fp.signum();
    (c * u, share, c)
}

impl Params {
    /// `A_A`, m².
    pub fn area_a(&self) -> f64 {
        std::f64::consts::FRAC_PI_4 * self.piston_diameter.powi(2)
    }

    /// `A_B`, m².
    pub fn area_b(&self) -> f64 {
        std::f64::consts::FRAC_PI_4 * (self.piston_diameter.powi(2) - self.rod_diameter.powi(2))
    }

    /// Laminar leakage coefficient between the chambers, m³/(s·Pa).
    pub fn leakage_coefficient(&self) -> f64 {
        if self.leakage > 0.0 {
            self.leakage / self.leakage_pressure
        } else {
            0.0
        }
    }

    /// Eq. (21): `(V_A, V_B)` at stroke `x`.
    #[inline]
    pub fn chamber_volumes(&self, x: f64) -> (f64, f64) {
        let va = self.dead_volume_a + self.area_a() * x;
        let vb = self.dead_volume_b + self.area_b() * (self.stroke_max - x);
        (
            va.max(0.1 * self.dead_volume_a),
            vb.max(0.1 * self.dead_volume_b),
        )
    }

    /// Eqs. (23)-(25) at stroke `x`, stroke velocity `u` and pressure force `fp`, for a step
    /// `h` (an engaged end spring is taken at `x + h ẋ_{n+1}`).
    #[inline]
    pub fn force(&self, x: f64, u: f64, fp: f64, h: f64) -> Linearized {
        let f = self.friction.at(u.abs());
        let (fr, share, c_fr) = friction(fp, u, self.efficiency, f, self.stick_velocity);
        let mut force = fp - fr - self.viscous_damping * u;
        let mut damping = c_fr + self.viscous_damping;
        let (k, c) = (self.end_stiffness, self.end_damping);
        if x < self.stroke_min {
            let sv = step(u, -1e-3, 0.0, 1.0, 0.0);
            let sp = step(self.stroke_min - x, 0.0, self.end_ramp, 0.0, 1.0);
            let cd = c * sv * sp;
            force -= k * (x + h * u - self.stroke_min) + cd * u;
            damping += k * h + cd;
        } else if x > self.stroke_max {
            let sv = step(u, 0.0, 1e-3, 0.0, 1.0);
            let sp = step(x - self.stroke_max, 0.0, self.end_ramp, 0.0, 1.0);
            let cd = c * sv * sp;
            force -= k * (x + h * u - self.stroke_max) + cd * u;
            damping += k * h + cd;
        }
        Linearized {
            force,
            pressure_factor: 1.0 - share,
            damping,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table1() -> Params {
        Params {
            piston_diameter: 0.19,
            rod_diameter: 0.095,
            piston_length: 0.15,
            attachment_length: 2.15,
            stroke_min: 0.1,
            stroke_max: 1.6,
            cylinder_bulk_modulus: 210e9,
            oil_bulk_modulus: Some(1.3e9),
            efficiency: 0.95,
            leakage: 0.01e-3 / 60.0,
            leakage_pressure: 130e6,
            end_stiffness: 8.2e7,
            end_damping: 3e5,
            end_ramp: 1e-3,
            viscous_damping: 0.0,
            friction: default_friction(),
            stick_velocity: 1e-3,
            dead_volume_a: 3e-4,
            dead_volume_b: 2e-4,
        }
    }

    #[test]
    fn areas_volumes_and_leakage_follow_table_1() {
        let p = table1();
        assert!((p.area_a() - 0.028_352_87).abs() < 1e-7);
        assert!((p.area_b() - 0.021_264_65).abs() < 1e-7);
        let (va, vb) = p.chamber_volumes(0.5);
        assert!((va - (3e-4 + 0.5 * p.area_a())).abs() < 1e-15);
        assert!((vb - (2e-4 + 1.1 * p.area_b())).abs() < 1e-15);
        assert!((p.leakage_coefficient() - 0.01e-3 / 60.0 / 130e6).abs() < 1e-25);
    }

    #[test]
    fn friction_takes_its_share_of_the_pressure_force_against_the_motion() {
        let p = table1();
        let fp = 1e5;
        // At 0.1 m/s the coefficient is 0.2: the friction is 0.2 · 5 % of the force.
        let up = p.force(0.5, 0.1, fp, 1e-3);
        let fr = fp * 0.05 * 0.2 * 0.1 / (0.01f64 + 1e-6).sqrt();
        assert!((up.force - (fp - fr)).abs() < 1e-9, "{}", up.force);
        let down = p.force(0.5, -0.1, fp, 1e-3);
        assert!((down.force - (fp + fr)).abs() < 1e-9, "{}", down.force);
        assert!(up.pressure_factor < 1.0 && down.pressure_factor > 1.0);
    }

    #[test]
    fn end_damper_force_is_continuous_through_the_stop() {
        let p = table1();
        let before = p.force(p.stroke_min + 1e-9, -0.2, 0.0, 0.0);
        let after = p.force(p.stroke_min - 1e-9, -0.2, 0.0, 0.0);
        assert!(
            (before.force - after.force).abs() < 1.0,
            "{before:?} {after:?}"
        );
        // Pressed in, it pushes out; it does not pull while the piston leaves the stop.
        let pressed = p.force(p.stroke_min - 0.01, -0.2, 0.0, 0.0);
        assert!(pressed.force > 8.2e5);
        let leaving = p.force(p.stroke_min - 0.01, 0.2, 0.0, 0.0);
        assert!((leaving.force - 8.2e5).abs() < 1e-6);
    }
}
