//! The diesel engine: a speed governor, the pumps' torque as its load, and the fuel rate
//! from a brake-specific fuel consumption map (g/kWh over speed and brake torque). This is
//! what the excavator paper's fuel comparison between cylinder variants (its Fig. 10)
//! rests on.
//!
//! `J ω̇ = T − T_pumps − b ω`, with the brake torque `T` from a PI governor on the speed
//! error, clamped to `[0, T_max(ω)]` (the full-load curve), and the speed reference
//! `ω_ref = ω_idle + throttle · (ω_rated − ω_idle)`. The step is linearly implicit in `ω`
//! (the governor's gain would otherwise bound the step), with anti-windup while the torque
//! is clamped. Fuel: `ṁ = bsfc(ω, T) · T ω`, reported in L/h with the fuel density, and
//! integrated into litres.

use super::interp::{Curve, Map};

/// What the XML gives for an engine.
#[derive(Debug, Clone, PartialEq)]
pub struct Params {
    /// Rotating inertia (engine, flywheel, pumps), kg·m².
    pub inertia: f64,
    /// Speeds at throttle 0 and 1, rad/s.
    pub idle_speed: f64,
    pub rated_speed: f64,
    /// Full-load brake torque over speed, N·m.
    pub max_torque: Curve,
    /// Governor proportional gain, N·m·s/rad.
    pub governor_gain: f64,
    /// Governor integral gain, N·m/rad.
    pub governor_integral_gain: f64,
    /// Viscous loss not in the map, N·m·s/rad.
    pub damping: f64,
    /// kg/m³.
    pub fuel_density: f64,
    /// Brake-specific fuel consumption, g/kWh, over speed (rad/s) and brake torque (N·m).
    pub bsfc: Map,
}

/// A compiled engine.
#[derive(Debug, Clone, PartialEq)]
pub struct Engine {
    pub name: String,
    pub params: Params,
}

/// The engine's part of the state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EngineState {
    /// rad/s.
    pub speed: f64,
    /// Governor integral of the speed error, rad.
    pub integral: f64,
    /// Brake torque of the last step, N·m.
    pub torque: f64,
    /// The pumps' torque of the last step, N·m.
    pub load_torque: f64,
    /// Brake power, W.
    pub power: f64,
    pub fuel_rate_kg_per_s: f64,
    pub fuel_rate_l_per_h: f64,
    /// Fuel used since reset.
    pub fuel_used_kg: f64,
    pub fuel_used_l: f64,
}

impl Params {
    /// The governor's speed reference for a throttle in [0, 1].
    #[inline]
    pub fn reference_speed(&self, throttle: f64) -> f64 {
        self.idle_speed + throttle * (self.rated_speed - self.idle_speed)
    }

    /// Fuel mass rate at speed `w` and brake torque `t`, kg/s.
    #[inline]
    pub fn fuel_rate(&self, w: f64, t: f64) -> f64 {
        let power = (t * w).max(0.0);
        // g/kWh times W is g/h / 1000; in kg/s that is a factor 1 / 3.6e9.
        self.bsfc.at(w, t) * power / 3.6e9
    }
}

impl Engine {
    /// One step of length `h` with the pumps' torque `load` (N·m at the crankshaft).
    pub fn advance(&self, s: &mut EngineState, throttle: f64, load: f64, h: f64) {
        let p = &self.params;
        let w_ref = p.reference_speed(throttle);
        let g = p.governor_gain + h * p.governor_integral_gain;
        let jh = p.inertia / h;
        let t_max = p.max_torque.at(s.speed).max(0.0);
        let mut w = (jh * s.speed + g * w_ref + p.governor_integral_gain * s.integral - load)
            / (jh + g + p.damping);
        let mut t = g * (w_ref - w) + p.governor_integral_gain * s.integral;
        if t > t_max || t < 0.0 {
            t = t.clamp(0.0, t_max);
            w = (jh * s.speed + t - load) / (jh + p.damping);
        } else {
            s.integral += h * (w_ref - w);
        }
        s.speed = w.max(0.0);
        s.torque = t;
        s.load_torque = load;
        s.power = t * s.speed;
        s.fuel_rate_kg_per_s = p.fuel_rate(s.speed, t);
        s.fuel_rate_l_per_h = s.fuel_rate_kg_per_s / p.fuel_density * 1e3 * 3600.0;
        s.fuel_used_kg += h * s.fuel_rate_kg_per_s;
        s.fuel_used_l += h * s.fuel_rate_kg_per_s / p.fuel_density * 1e3;
    }
}
