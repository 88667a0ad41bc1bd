//! Hydraulic volumes, hoses and the oil: harvester eqs. (16)-(18), excavator eq. (11).
//!
//! A node of the circuit (a lumped volume `i`) has one pressure. Its pressure rate is
//! eq. (16) `ṗ_i = Be_i / V_i · Σ Q_ij` (eq. 11 writes the chamber motion as `−V̇_i`), with
//! the volume the sum of everything connected to it, eq. (18) `V_i = Σ V_j + Σ V_k`, and
//! the effective bulk modulus eq. (17)
//!
//! `1/Be_i = 1/B_oil + Σ_j (V_j/V_i)/B_j + Σ_k (V_k/V_i)/B_k`.
//!
//! The solver uses the node's compliance `C_i = V_i / Be_i = Σ V_j (1/B_oil,j + 1/B_j)`:
//! multiplying eq. (17) by `V_i` shows it is the same thing, and it lets a component bring
//! its own oil modulus (excavator Table 1 gives the cylinder an oil modulus of its own).
//! Pipes and hoses are `<hose>` elements: volumes with a wall modulus `B_k`.
//!
//! The oil modulus may depend on pressure through entrained air (harvester paper: "a
//! function of pressure and the maximum value is typically 1.6e9 Pa"): [`OilModel`].

/// How the oil bulk modulus depends on pressure.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum OilModel {
    /// `B_oil` is the given modulus at every pressure.
    Constant,
    /// Entrained air: `B_oil(p) = B_max · ½ log10(90 p / p_ref + 3)`, clamped to
    /// `[0.05, 1] · B_max` (p is gauge pressure). At `p = 0` this is 0.24 `B_max`; it
    /// reaches `B_max` near `p_ref`. This logarithmic curve is the one used in the
    /// Lappeenranta lumped-fluid literature behind both seed papers' hydraulics.
    EntrainedAir {
        /// `p_ref`, Pa: the pressure by which the air is dissolved.
        reference_pressure: f64,
    },
}

/// The oil and the solver settings that belong to it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fluid {
    /// `B_oil` (the maximum, with entrained air), Pa.
    pub bulk_modulus: f64,
    pub model: OilModel,
    /// `p_tr` of eq. (19), Pa: below it restrictor flow is laminar.
    pub laminar_pressure: f64,
    /// No node pressure goes below this (gauge, Pa): the oil cavitates instead, and the
    /// volume of vapour made is counted ([`super::OilBalance::cavitation`]).
    pub min_pressure: f64,
}

impl Default for Fluid {
    fn default() -> Self {
        Fluid {
            bulk_modulus: 1.6e9,
            model: OilModel::Constant,
            laminar_pressure: 1e5,
            min_pressure: -1e5,
        }
    }
}

impl Fluid {
    /// `B_oil(p)`, Pa.
    #[inline]
    pub fn oil_bulk_modulus(&self, p: f64) -> f64 {
        match self.model {
            OilModel::Constant => self.bulk_modulus,
            OilModel::EntrainedAir { reference_pressure } => {
                let x = 90.0 * p.max(0.0) / reference_pressure + 3.0;
                let f = (0.5 * x.log10()).clamp(0.05, 1.0);
                self.bulk_modulus * f
            }
        }
    }
}

/// A volume (`<volume>`) or a hose (`<hose>`): a node's fixed volume `V_k` with its wall
/// modulus `B_k`.
#[derive(Debug, Clone, PartialEq)]
pub struct Volume {
    pub name: String,
    /// `V_k`, m³.
    pub volume: f64,
    /// `B_k` of the wall (hose or block), Pa; `None`: rigid.
    pub wall_bulk_modulus: Option<f64>,
    /// Pressure at reset, Pa (gauge); `None`: the circuit's default.
    pub initial_pressure: Option<f64>,
}

impl Volume {
    /// `V_k / B_k`: the wall's share of the node compliance, m³/Pa.
    pub fn wall_compliance(&self) -> f64 {
        self.wall_bulk_modulus.map_or(0.0, |b| self.volume / b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn entrained_air_modulus_rises_to_the_maximum_with_pressure() {
        let f = Fluid {
            model: OilModel::EntrainedAir {
                reference_pressure: 28e6,
            },
            ..Fluid::default()
        };
        let b0 = f.oil_bulk_modulus(0.0) / f.bulk_modulus;
        assert!((b0 - 0.5 * 3f64.log10()).abs() < 1e-12);
        let mut last = 0.0;
        for k in 0..=40 {
            let b = f.oil_bulk_modulus(k as f64 * 1e6);
            assert!(b >= last && b <= f.bulk_modulus);
            last = b;
        }
        assert!(f.oil_bulk_modulus(30e6) > 0.99 * f.bulk_modulus);
    }
}
