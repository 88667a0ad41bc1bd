//! A counterbalance (load-holding, over-centre) valve: between a cylinder's load-holding
//! chamber (`load`) and its line to the directional valve (`valve`), it blocks the load's
//! flow back until the load pressure plus the pilot pressure times the pilot ratio reaches
//! its setting, then meters it:
//!
//! `U = clamp((p_load + k p_pilot − p_set) / Δp_open, 0, 1)`, `Q = Cv U s(p_load − p_valve)`
//! (eq. 19, load → valve only),
//!
//! with `k` the pilot (area) ratio and `Δp_open` the pressure rise from cracking to full
//! opening. The pilot is the opposite chamber's line: lowering the boom pressurises the rod
//! side, which opens the valve at `p_pilot = (p_set − p_load)/k`; with the spool in neutral
//! and the line burst (`p_valve` = 0, `p_pilot` = 0) the valve holds the load as long as
//! `p_load < p_set`. Flow into the cylinder passes its integral check, modelled as a
//! `<check>` from `valve` to `load` beside it. The opening is taken at the start-of-step
//! pressures (explicit), the flow in the pressure solve like a valve edge.

/// What the XML gives for a counterbalance valve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Params {
    /// `Cv` at full opening, m³/(s·√Pa).
    pub cv: f64,
    /// `p_set`, Pa.
    pub setting: f64,
    /// `k`, the pilot ratio.
    pub pilot_ratio: f64,
    /// `Δp_open`, Pa.
    pub opening_range: f64,
}

impl Params {
    /// The opening `U` in [0, 1] at load and pilot pressures.
    #[inline]
    pub fn opening(&self, p_load: f64, p_pilot: f64) -> f64 {
        ((p_load + self.pilot_ratio * p_pilot - self.setting) / self.opening_range).clamp(0.0, 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn it_opens_at_the_pilot_ratio() {
        let p = Params {
            cv: 1e-6,
            setting: 25e6,
            pilot_ratio: 4.0,
            opening_range: 2e6,
        };
        assert_eq!(p.opening(10e6, 0.0), 0.0);
        // Cracks at (25 − 10)/4 = 3.75 MPa of pilot, full open 0.5 MPa later.
        assert_eq!(p.opening(10e6, 3.75e6), 0.0);
        assert!((p.opening(10e6, 4.0e6) - 0.5).abs() < 1e-12);
        assert_eq!(p.opening(10e6, 5e6), 1.0);
    }
}
