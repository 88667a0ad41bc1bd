//! Malfunctions as the processes handle them (issue 21 item 2): one request
//! ([`FaultRequest`]: a [`MalfunctionKind`], a target index and a parameter) routed to where
//! it acts, without allocating, so the real-time loop applies it between two steps:
//!
//! - the circuit's malfunctions (hose burst, stuck spool, pump displacement, engine derate
//!   and stall, relief setting) to `Data`'s [`sim_physics::hydraulics::Malfunctions`];
//! - a frozen or lost command channel to the [`CommandGate`] ([`ChannelFault`]);
//! - a frozen sensor (an actuator's published stroke) to [`Faults`], applied after
//!   `fill_state` by [`Faults::publish`], which also writes the malfunction fields of the
//!   state (`malfunctions`, `malfunction_events`).
//!
//! Names are resolved to indices off the real-time thread ([`resolve_target`]).

use crate::command::{ChannelFault, CommandGate};
use sim_ipc::{MAX_CYLINDERS, MalfunctionKind, StateMsg};
use sim_physics::data::MAX_CHANNELS;
use sim_physics::hydraulics::{LinkLaw, Malfunction, MalfunctionError};
use sim_physics::model::Model;
use sim_physics::step::Data;

/// One malfunction request: kind, target index, parameter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaultRequest {
    pub kind: MalfunctionKind,
    pub target: u32,
    pub value: f64,
}

impl FaultRequest {
    /// The physics' malfunction for a circuit kind, `None` for the session's own kinds.
    pub fn malfunction(&self) -> Option<Malfunction> {
        let t = self.target as usize;
        let v = self.value;
        Some(match self.kind {
            MalfunctionKind::HoseBurst => Malfunction::HoseBurst { net: t, cv: v },
            MalfunctionKind::SpoolStuck => Malfunction::SpoolStuck { valve: t },
            MalfunctionKind::PumpDisplacement => {
                Malfunction::PumpDisplacement { pump: t, factor: v }
            }
            MalfunctionKind::EngineDerate => Malfunction::EngineDerate { factor: v },
            MalfunctionKind::EngineStall => Malfunction::EngineStall,
            MalfunctionKind::ReliefSetting => Malfunction::ReliefSetting { link: t, factor: v },
            MalfunctionKind::ChannelFrozen
            | MalfunctionKind::ChannelLost
            | MalfunctionKind::SensorFrozen => return None,
        })
    }
}

/// The session's part of the malfunctions: frozen sensors and the event count.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Faults {
    /// Per actuator: the stroke its sensor froze at.
    pub frozen_stroke: [Option<f64>; MAX_CYLINDERS],
    /// Requests applied (inject and clear).
    pub events: u32,
}

impl Default for Faults {
    fn default() -> Self {
        Faults {
            frozen_stroke: [None; MAX_CYLINDERS],
            events: 0,
        }
    }
}

impl Faults {
    /// Applies `req` (inject, or clear when `clear`) to `data`, `gate` or the frozen
    /// sensors. No allocation.
    pub fn apply(
        &mut self,
        model: &Model,
        data: &mut Data,
        gate: &mut CommandGate,
        req: &FaultRequest,
        clear: bool,
    ) -> Result<(), MalfunctionError> {
        let t = req.target as usize;
        match req.kind {
            MalfunctionKind::ChannelFrozen | MalfunctionKind::ChannelLost => {
                if t >= MAX_CHANNELS {
                    return Err(MalfunctionError::NoSuchTarget);
                }
                if clear {
                    gate.set_channel_fault(t, ChannelFault::Healthy);
                } else if req.kind == MalfunctionKind::ChannelFrozen {
                    gate.freeze_channel(t);
                } else {
                    gate.set_channel_fault(t, ChannelFault::Lost);
                }
            }
            MalfunctionKind::SensorFrozen => {
                if t >= model.hydraulics.actuators().min(MAX_CYLINDERS) {
                    return Err(MalfunctionError::NoSuchTarget);
                }
                self.frozen_stroke[t] = if clear {
                    None
                } else {
                    Some(self.frozen_stroke[t].unwrap_or(data.hydraulics.stroke[t]))
                };
            }
            _ => {
                let Some(m) = req.malfunction() else {
                    return Err(MalfunctionError::NoSuchTarget);
                };
                let f = &mut data.hydraulics.faults;
                if clear {
                    f.clear(m)?;
                } else {
                    f.inject(&model.hydraulics, m)?;
                }
            }
        }
        self.events = self.events.saturating_add(1);
        Ok(())
    }

    /// Clears every malfunction (counted as one event).
    pub fn clear_all(&mut self, data: &mut Data, gate: &mut CommandGate) {
        data.hydraulics.faults.clear_all();
        gate.channel_faults = [ChannelFault::Healthy; MAX_CHANNELS];
        self.frozen_stroke = [None; MAX_CYLINDERS];
        self.events = self.events.saturating_add(1);
    }

    /// Bit `1 << kind` for each kind in force.
    pub fn mask(&self, data: &Data, gate: &CommandGate) -> u32 {
        let f = &data.hydraulics.faults;
        let mut m = 0u32;
        let mut set = |k: MalfunctionKind, on: bool| {
            if on {
                m |= 1 << (k as u32);
            }
        };
        set(
            MalfunctionKind::HoseBurst,
            f.burst_cv.iter().any(|&c| c > 0.0),
        );
        set(
            MalfunctionKind::SpoolStuck,
            f.spool_stuck.iter().any(|&s| s),
        );
        set(
            MalfunctionKind::PumpDisplacement,
            f.pump_factor.iter().any(|&x| x != 1.0),
        );
        set(MalfunctionKind::EngineDerate, f.engine_torque_factor != 1.0);
        set(MalfunctionKind::EngineStall, f.engine_stalled);
        set(
            MalfunctionKind::ReliefSetting,
            f.relief_factor.iter().any(|&x| x != 1.0),
        );
        set(
            MalfunctionKind::ChannelFrozen,
            gate.channel_faults
                .iter()
                .any(|c| matches!(c, ChannelFault::Frozen(_))),
        );
        set(
            MalfunctionKind::ChannelLost,
            gate.channel_faults.contains(&ChannelFault::Lost),
        );
        set(
            MalfunctionKind::SensorFrozen,
            self.frozen_stroke.iter().any(Option::is_some),
        );
        m
    }

    /// After `fill_state`: frozen strokes (and a rate of 0, what a controller
    /// differentiating the frozen reading sees) and the state's malfunction fields.
    pub fn publish(&self, st: &mut StateMsg, data: &Data, gate: &CommandGate) {
        for (k, x) in self.frozen_stroke.iter().enumerate() {
            if let Some(x) = *x {
                st.cylinder_stroke[k] = x;
                st.cylinder_velocity[k] = 0.0;
            }
        }
        st.malfunctions = self.mask(data, gate);
        st.malfunction_events = self.events;
    }
}

/// The index of the element named `name` that `kind` acts on in `model` (a number is taken
/// as the index itself): a free net (a hose, volume or port such as `valve_boom.A`) for a
/// burst, a valve, a pump, a relief, a command channel (or a valve, for its channel), an
/// actuator (cylinder or motor). Engine kinds take no target (0).
pub fn resolve_target(model: &Model, kind: MalfunctionKind, name: &str) -> Result<u32, String> {
    let c = &model.hydraulics;
    if let Ok(i) = name.parse::<u32>() {
        return Ok(i);
    }
    let found = match kind {
        MalfunctionKind::HoseBurst => c.net(name).filter(|&n| n < c.free),
        MalfunctionKind::SpoolStuck => c.valve(name),
        MalfunctionKind::PumpDisplacement => c.pump(name),
        MalfunctionKind::EngineDerate | MalfunctionKind::EngineStall => Some(0),
        MalfunctionKind::ReliefSetting => c
            .link(name)
            .filter(|&l| matches!(c.links[l].law, LinkLaw::Relief(_))),
        MalfunctionKind::ChannelFrozen | MalfunctionKind::ChannelLost => {
            c.valve(name).map(|v| c.valves[v].params.channel)
        }
        MalfunctionKind::SensorFrozen => c.cylinder(name).or_else(|| c.motor(name)),
    };
    found.map(|i| i as u32).ok_or_else(|| {
        let what = match kind {
            MalfunctionKind::HoseBurst => "hose, volume or port (not a tank)",
            MalfunctionKind::SpoolStuck => "valve",
            MalfunctionKind::PumpDisplacement => "pump",
            MalfunctionKind::ReliefSetting => "relief valve",
            MalfunctionKind::ChannelFrozen | MalfunctionKind::ChannelLost => {
                "valve or channel number"
            }
            MalfunctionKind::SensorFrozen => "cylinder or motor",
            _ => "element",
        };
        format!(
            "{}: model '{}' has no {what} named '{name}'",
            kind.name(),
            model.name
        )
    })
}

/// The target's name for reports: `hose_burst on boom_a`.
pub fn describe(model: &Model, req: &FaultRequest) -> String {
    let c = &model.hydraulics;
    let t = req.target as usize;
    let target = match req.kind {
        // A hose or volume of the net by its own name (`boom_a`), else the net's full name.
        MalfunctionKind::HoseBurst => c
            .ports
            .iter()
            .find(|(n, i)| *i == t && !n.contains('.'))
            .map(|(n, _)| n.clone())
            .or_else(|| c.nets.get(t).map(|n| n.name.clone())),
        MalfunctionKind::SpoolStuck => c.valves.get(t).map(|v| v.name.clone()),
        MalfunctionKind::PumpDisplacement => c.pumps.get(t).map(|p| p.name.clone()),
        MalfunctionKind::ReliefSetting => c.links.get(t).map(|l| l.name.clone()),
        MalfunctionKind::ChannelFrozen | MalfunctionKind::ChannelLost => {
            Some(format!("channel {t}"))
        }
        MalfunctionKind::SensorFrozen => {
            if t < c.cylinders.len() {
                Some(c.cylinders[t].name.clone())
            } else {
                c.motors.get(t - c.cylinders.len()).map(|m| m.name.clone())
            }
        }
        MalfunctionKind::EngineDerate | MalfunctionKind::EngineStall => None,
    };
    let value = match req.kind {
        MalfunctionKind::HoseBurst => format!(" (Cv {:.3e} m³/(s·√Pa))", req.value),
        MalfunctionKind::PumpDisplacement
        | MalfunctionKind::EngineDerate
        | MalfunctionKind::ReliefSetting => format!(" (factor {})", req.value),
        _ => String::new(),
    };
    match target {
        Some(n) => format!("{} on {n}{value}", req.kind.name()),
        None => format!("{}{value}", req.kind.name()),
    }
}
