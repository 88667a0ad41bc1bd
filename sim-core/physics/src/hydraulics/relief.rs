//! Pressure relief valves: closed below the setting, then a flow that rises linearly with
//! the pressure above it (the pressure override), `Q = G (dp − p_set)` with
//! `G = rated_flow / override`.
//!
//! The valve opens and closes inside a step: the network solve treats it as a one-way
//! element whose branch (open or closed) is found by an active-set iteration
//! ([`super::network`]), so a dead-headed pump is caught at the setting in the same step
//! instead of overshooting by `Be/V · Q · h` (about 5 MPa for 200 L/min into 1 L).

/// What the XML gives for a relief valve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Params {
    /// Cracking pressure difference (the setting), Pa.
    pub setting: f64,
    /// Flow at `setting + override`, m³/s.
    pub rated_flow: f64,
    /// Pressure rise above the setting that passes `rated_flow`, Pa.
    pub pressure_override: f64,
}

impl Params {
    /// `G`, m³/(s·Pa).
    pub fn gain(&self) -> f64 {
        self.rated_flow / self.pressure_override
    }

    /// Flow from inlet to outlet at a pressure difference `dp`.
    pub fn flow(&self, dp: f64) -> f64 {
        self.gain() * (dp - self.setting).max(0.0)
    }
}
