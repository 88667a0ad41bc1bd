//! Malfunctions an instructor injects at run time (issue 21 item 2): a hose burst, a stuck
//! spool, a pump losing displacement, an engine derate or stall, a relief set wrong.
//!
//! The state is [`Malfunctions`], part of the circuit's [`super::State`] (so of `Data`),
//! sized from the circuit once: injecting and clearing only write numbers, so the
//! real-time thread can take them between two steps without allocating. Each one acts in
//! the stage it belongs to:
//!
//! | malfunction | where it acts | effect |
//! | --- | --- | --- |
//! | [`Malfunction::HoseBurst`] | the pressure solve ([`super::network`]) | an orifice `Q = Cv √Δp` (eq. 19, with its laminar region) from the net to the tank, in the implicit pressure step like any restrictor; its oil counts as returned |
//! | [`Malfunction::SpoolStuck`] | the spool stage ([`crate::step::coupling::predict`]) | the spool keeps its position whatever the command |
//! | [`Malfunction::PumpDisplacement`] | the pump flow and torque | `Q = factor ε D ω`, torque `factor ε D Δp / η` |
//! | [`Malfunction::EngineDerate`] | [`super::Engine::advance_faulted`] | full-load torque (and what a speed-sensing regulator sees) times `factor` |
//! | [`Malfunction::EngineStall`] | [`super::Engine::advance_faulted`] | no combustion torque: the engine runs down under its load and friction and burns no fuel |
//! | [`Malfunction::ReliefSetting`] | the relief's branch and flow | cracking pressure `factor × setting` |
//!
//! Every malfunction clears on command ([`Malfunctions::clear`]) and on reset.

use super::{Circuit, LinkLaw};

/// One malfunction with its target (an index into the circuit's lists) and parameter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Malfunction {
    /// A burst on net `net` (a free net: a hose, a volume, a line): an orifice of
    /// coefficient `cv` (m³/(s·√Pa), as the model's `orifice cv`; for a hole of area `A`,
    /// `Cv = Cd A √(2/ρ)`) to the circuit's first tank.
    HoseBurst { net: usize, cv: f64 },
    /// Valve `valve`'s spool stays where it is.
    SpoolStuck { valve: usize },
    /// Pump `pump` delivers `factor` (0..=1) of its displacement.
    PumpDisplacement { pump: usize, factor: f64 },
    /// The engine gives `factor` (0..=1) of its full-load torque.
    EngineDerate { factor: f64 },
    /// The engine stalls.
    EngineStall,
    /// Relief valve `link` (an index into the circuit's links) cracks at `factor` times its
    /// setting.
    ReliefSetting { link: usize, factor: f64 },
}

/// Why a malfunction was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MalfunctionError {
    /// The target index is not an element of that kind in this circuit (or the circuit has
    /// no tank / no engine for it).
    NoSuchTarget,
    /// The parameter is not finite or out of its range.
    BadValue,
}

impl std::fmt::Display for MalfunctionError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            MalfunctionError::NoSuchTarget => "no such element in the circuit",
            MalfunctionError::BadValue => "parameter not finite or out of range",
        })
    }
}

impl std::error::Error for MalfunctionError {}

/// The malfunctions in force, sized from the circuit.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Malfunctions {
    /// Burst orifice coefficient per free net, m³/(s·√Pa) (0: none).
    pub burst_cv: Vec<f64>,
    /// Flow out of each free net through its burst in the last step, m³/s.
    pub burst_flow: Vec<f64>,
    /// The tank net bursts drain into (`usize::MAX`: the circuit has no tank).
    pub burst_tank: usize,
    /// Per valve: the spool is stuck.
    pub spool_stuck: Vec<bool>,
    /// Per pump: the fraction of its displacement it still has (1: healthy).
    pub pump_factor: Vec<f64>,
    /// Per link: the factor on a relief's setting (1: healthy; only reliefs are set).
    pub relief_factor: Vec<f64>,
    /// The fraction of the engine's full-load torque (1: healthy).
    pub engine_torque_factor: f64,
    pub engine_stalled: bool,
    /// Conductance of each burst as linearized in this step (scratch).
    pub(crate) burst_g: Vec<f64>,
}

impl Malfunctions {
    /// None in force, sized for `c`.
    pub fn new(c: &Circuit) -> Malfunctions {
        Malfunctions {
            burst_cv: vec![0.0; c.free],
            burst_flow: vec![0.0; c.free],
            burst_tank: c.tanks.first().map_or(usize::MAX, |(_, n)| *n),
            spool_stuck: vec![false; c.valves.len()],
            pump_factor: vec![1.0; c.pumps.len()],
            relief_factor: vec![1.0; c.links.len()],
            engine_torque_factor: 1.0,
            engine_stalled: false,
            burst_g: vec![0.0; c.free],
        }
    }

    /// Puts `m` in force (replacing the same malfunction on the same target).
    pub fn inject(&mut self, c: &Circuit, m: Malfunction) -> Result<(), MalfunctionError> {
        let fraction = |f: f64| {
            if f.is_finite() && (0.0..=1.0).contains(&f) {
                Ok(f)
            } else {
                Err(MalfunctionError::BadValue)
            }
        };
        match m {
            Malfunction::HoseBurst { net, cv } => {
                if net >= c.free || self.burst_tank == usize::MAX {
                    return Err(MalfunctionError::NoSuchTarget);
                }
                if !(cv.is_finite() && cv > 0.0) {
                    return Err(MalfunctionError::BadValue);
                }
                self.burst_cv[net] = cv;
            }
            Malfunction::SpoolStuck { valve } => {
                *self
                    .spool_stuck
                    .get_mut(valve)
                    .ok_or(MalfunctionError::NoSuchTarget)? = true;
            }
            Malfunction::PumpDisplacement { pump, factor } => {
                let f = fraction(factor)?;
                *self
                    .pump_factor
                    .get_mut(pump)
                    .ok_or(MalfunctionError::NoSuchTarget)? = f;
            }
            Malfunction::EngineDerate { factor } => {
                let f = fraction(factor)?;
                if c.engine.is_none() {
                    return Err(MalfunctionError::NoSuchTarget);
                }
                self.engine_torque_factor = f;
            }
            Malfunction::EngineStall => {
                if c.engine.is_none() {
                    return Err(MalfunctionError::NoSuchTarget);
                }
                self.engine_stalled = true;
            }
            Malfunction::ReliefSetting { link, factor } => {
                let is_relief = c
                    .links
                    .get(link)
                    .is_some_and(|l| matches!(l.law, LinkLaw::Relief(_)));
                if !is_relief {
                    return Err(MalfunctionError::NoSuchTarget);
                }
                if !(factor.is_finite() && factor > 0.0 && factor <= 10.0) {
                    return Err(MalfunctionError::BadValue);
                }
                self.relief_factor[link] = factor;
            }
        }
        Ok(())
    }

    /// Clears `m`'s kind on `m`'s target (the parameter is ignored).
    pub fn clear(&mut self, m: Malfunction) -> Result<(), MalfunctionError> {
        let slot = |v: Option<&mut f64>, healthy: f64| {
            v.map(|x| *x = healthy)
                .ok_or(MalfunctionError::NoSuchTarget)
        };
        match m {
            Malfunction::HoseBurst { net, .. } => {
                slot(self.burst_cv.get_mut(net), 0.0)?;
                self.burst_flow[net] = 0.0;
                self.burst_g[net] = 0.0;
            }
            Malfunction::SpoolStuck { valve } => {
                *self
                    .spool_stuck
                    .get_mut(valve)
                    .ok_or(MalfunctionError::NoSuchTarget)? = false;
            }
            Malfunction::PumpDisplacement { pump, .. } => {
                slot(self.pump_factor.get_mut(pump), 1.0)?
            }
            Malfunction::EngineDerate { .. } => self.engine_torque_factor = 1.0,
            Malfunction::EngineStall => self.engine_stalled = false,
            Malfunction::ReliefSetting { link, .. } => slot(self.relief_factor.get_mut(link), 1.0)?,
        }
        Ok(())
    }

    /// Clears every malfunction.
    pub fn clear_all(&mut self) {
        self.burst_cv.fill(0.0);
        self.burst_flow.fill(0.0);
        self.burst_g.fill(0.0);
        self.spool_stuck.fill(false);
        self.pump_factor.fill(1.0);
        self.relief_factor.fill(1.0);
        self.engine_torque_factor = 1.0;
        self.engine_stalled = false;
    }

    /// Some malfunction is in force.
    pub fn any(&self) -> bool {
        self.burst_cv.iter().any(|&c| c > 0.0)
            || self.spool_stuck.iter().any(|&s| s)
            || self.pump_factor.iter().any(|&f| f != 1.0)
            || self.relief_factor.iter().any(|&f| f != 1.0)
            || self.engine_torque_factor != 1.0
            || self.engine_stalled
    }

    /// Total burst flow of the last step, m³/s.
    pub fn burst_flow_total(&self) -> f64 {
        self.burst_flow.iter().sum()
    }
}
