//! Hydraulic motors driving a scalar joint coordinate through a gear ratio (the
//! excavator's slew drive). Motor speed `ω_m = ratio · q̇`; flows `Q_A = −D ω_m` into the A
//! node and `Q_B = D ω_m` into the B node; shaft torque
//! `T = D (p_A − p_B) − |D (p_A − p_B)| (1 − η) sgn_s(ω_m) − c_v ω_m` (the cylinder's eq. 24
//! friction with a constant coefficient), and `ratio · T` on the joint. Internal leakage
//! runs from A to B. The ports' internal volumes join their nodes.

use super::cylinder::{Linearized, friction};

/// What the XML gives for a motor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Params {
    /// `D`, m³/rad (cm³/rev × 1e-6 / 2π).
    pub displacement: f64,
    /// Motor turns per joint turn (gearbox and slew ring).
    pub ratio: f64,
    /// Hydromechanical efficiency, (0, 1].
    pub efficiency: f64,
    /// Laminar leakage A → B, m³/(s·Pa).
    pub leakage: f64,
    /// N·m·s/rad at the motor shaft.
    pub viscous_damping: f64,
    /// `v_s` of the smoothed sign, rad/s at the motor shaft.
    pub stick_speed: f64,
    /// Oil volume inside each port, m³.
    pub port_volume: f64,
}

/// A compiled motor.
#[derive(Debug, Clone, PartialEq)]
pub struct Motor {
    pub name: String,
    pub params: Params,
    /// Degree of freedom it drives, and its position coordinate.
    pub dof: usize,
    pub q_index: usize,
    pub a: usize,
    pub b: usize,
}

impl Params {
    /// Torque at the motor shaft for speed `u` and pressure torque `fp = D (p_A − p_B)`.
    pub fn torque(&self, u: f64, fp: f64) -> Linearized {
        let (fr, share, c) = friction(fp, u, self.efficiency, 1.0, self.stick_speed);
        Linearized {
            force: fp - fr - self.viscous_damping * u,
            pressure_factor: 1.0 - share,
            damping: c + self.viscous_damping,
        }
    }
}
