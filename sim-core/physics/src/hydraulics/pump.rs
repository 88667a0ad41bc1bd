//! Pumps: a fixed-displacement pump, `Q = D ω`, and a load-sensing variable-displacement
//! pump, `Q = ε D ω` with the displacement fraction `ε` in [0, 1] set by its LS controller.
//! The shaft turns with the engine (times a drive ratio) or at a fixed speed (an electric
//! drive or a test stand). Internal leakage runs from outlet to inlet in proportion to the
//! pressure difference (the volumetric loss); the shaft torque is `ε D Δp / η` while
//! pumping (η the hydromechanical efficiency), `ε D Δp η` when driven backwards.
//!
//! Load sensing: the compensator strokes the pump while the outlet is below the target
//! `p_LS + margin` (the highest load pressure any open section reports plus the margin, or
//! the cut-off `max_pressure` if lower) and destrokes it above, at a rate that swings the
//! full displacement in `τ` for an error of one margin:
//! `ε̇ = (p_target − p_out) / (margin · τ)`. The network solve advances `ε` implicitly with
//! the pressures (`ε_{n+1} = ε_n + h (p_target − p_out,n+1)/(margin τ)`), which makes the
//! regulating pump a pressure-dependent flow source in the same linear system; its
//! saturation at `ε = 0` and `ε = 1` is part of the active set. With no section open the LS
//! line is vented and the pump holds the stand-by pressure `p_tank + margin`.

/// What turns the pump.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Drive {
    /// The engine's shaft, pump speed = `ratio` × engine speed.
    Engine { ratio: f64 },
    /// A constant shaft speed, rad/s.
    Fixed { speed: f64 },
}

/// How the displacement is set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Control {
    /// Full displacement always.
    Fixed,
    LoadSensing {
        /// Pressure margin over the LS signal, Pa.
        margin: f64,
        /// Time for a full displacement swing at an error of one margin, s.
        tau: f64,
        /// Pressure cut-off, Pa.
        max_pressure: f64,
    },
}

/// Torque (horsepower) control: the regulator destrokes the pump so that its torque on the
/// engine stays below a limit, whatever the LS controller asks.
///
/// With the pump torque on the crankshaft `T = ε D Δp r / η` (r the drive ratio) and the
/// pump speed `r ω`, a torque limit `T_lim` is the hydraulic power limit
/// `Q Δp ≤ Π = T_lim η ω` (a hyperbola in the `Q`-`Δp` plane, the "horsepower curve").
/// `T_lim` is the fixed `torque_limit` and, with `speed_sensing`, also the engine's
/// available brake torque at its current speed and boost (full load less accessories,
/// shared equally between the speed-sensing pumps): the anti-stall limiter of electronic
/// pump controllers. In the pressure solve the limited flow is the hyperbola's tangent at
/// the start-of-step pressure (or at its corner `Π / (D r ω)` if that is higher),
/// `Q = Q_c (2 − Δp / Δp_lin)`, which lies under the hyperbola at every pressure, so the
/// torque the engine sees never exceeds the limit.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TorqueControl {
    /// `T_lim` at the crankshaft, N·m; `None`: no fixed limit.
    pub torque_limit: Option<f64>,
    /// Also limit to the engine's available torque at its current speed.
    pub speed_sensing: bool,
}

impl TorqueControl {
    pub fn is_active(&self) -> bool {
        self.torque_limit.is_some() || self.speed_sensing
    }
}

/// What the XML gives for a pump.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Params {
    /// `D`, m³/rad (cm³/rev × 1e-6 / 2π).
    pub displacement: f64,
    pub drive: Drive,
    pub control: Control,
    /// Laminar leakage coefficient outlet → inlet, m³/(s·Pa).
    pub leakage: f64,
    /// Hydromechanical efficiency, (0, 1].
    pub efficiency: f64,
    /// Torque (horsepower) limiting.
    pub torque_control: TorqueControl,
}

/// A compiled pump.
#[derive(Debug, Clone, PartialEq)]
pub struct Pump {
    pub name: String,
    pub params: Params,
    pub inlet: usize,
    pub outlet: usize,
    /// The LS signal net a load-sensing pump reads.
    pub signal: Option<usize>,
}

impl Params {
    /// Shaft speed for an engine speed, rad/s.
    #[inline]
    pub fn shaft_speed(&self, engine_speed: f64) -> f64 {
        match self.drive {
            Drive::Engine { ratio } => ratio * engine_speed.max(0.0),
            Drive::Fixed { speed } => speed,
        }
    }

    /// Torque on the shaft at displacement fraction `eps` and pressure rise `dp`, N·m.
    #[inline]
    pub fn shaft_torque(&self, eps: f64, dp: f64) -> f64 {
        let t = eps * self.displacement * dp;
        if t >= 0.0 {
            t / self.efficiency
        } else {
            t * self.efficiency
        }
    }

    /// Torque the pump puts on the engine (through the drive ratio), N·m.
    #[inline]
    pub fn engine_torque(&self, eps: f64, dp: f64) -> f64 {
        match self.drive {
            Drive::Engine { ratio } => ratio * self.shaft_torque(eps, dp),
            Drive::Fixed { .. } => 0.0,
        }
    }
}
