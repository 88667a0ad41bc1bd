//! The diesel engine: a speed governor, the pumps' torque as its load, and the fuel rate
//! from a brake-specific fuel consumption map (g/kWh over speed and brake torque). This is
//! what the excavator paper's fuel comparison between cylinder variants (its Fig. 10)
//! rests on.
//!
//! `J ω̇ = T_b − T_pumps − T_acc(ω) − b ω`, with the brake torque `T_b = T_i − T_f(ω)`: the
//! indicated (gross) torque `T_i` from a PI governor on the speed error, clamped to
//! `[0, T_max(ω) + T_f(ω)]` (the full-load brake curve plus friction) and, with a
//! turbocharger, to the boost-limited `T_max(ω) (f_0 + (1 − f_0) β) + T_f(ω)`. The speed
//! reference is `ω_ref = (ω_idle + throttle · (ω_rated − ω_idle)) (1 − δ T_b / T_max(ω_rated))`
//! (`δ` the governor droop). The step is linearly implicit in `ω` and `T_i` (the governor's
//! gain and its droop would otherwise bound the step), with anti-windup while the torque is
//! clamped; friction and accessories are taken at the start-of-step speed.
//!
//! - **Friction** ([`Friction`]): the friction mean effective pressure of Heywood's
//!   correlation for diesel engines (J. B. Heywood, *Internal Combustion Engine
//!   Fundamentals*, McGraw-Hill 1988, eq. 13.16, after Millington and Hartles):
//!   `fmep [kPa] = C + 48 N/1000 + 0.4 S̄p²` (`N` in rev/min, `S̄p = 2 s N / 60` the mean
//!   piston speed in m/s, `C` = 75 kPa for direct injection), and for a four-stroke engine of
//!   swept volume `V_d` the torque `T_f = fmep V_d / (4π)`.
//! - **Accessories** ([`Accessories`]): a cooling fan whose power goes with the cube of the
//!   speed (fan law), `P_fan = P_fan,rated (ω/ω_rated)³`, and a constant torque for the
//!   alternator and the pilot (charge) pump.
//! - **Turbo lag** ([`Boost`]): the boost state `β ∈ [0, 1]` follows the governor's torque
//!   demand as a first-order lag, `β̇ = (clamp(T_i,demand / T_i,max, 0, 1) − β)/τ_b`, advanced
//!   exactly over the step; the torque the engine can give is `f_0` of full load without
//!   boost.
//! - **Fuel**: `ṁ = bsfc(ω, T_b) · T_b ω` where the map covers the brake torque (at or
//!   above its lowest non-zero torque `T_1`). With friction modelled, the part load below
//!   `T_1` follows the Willans line (Heywood §13.7: fuel is linear in torque at a speed, and
//!   zero where the indicated torque is): `ṁ = ṁ(ω, T_1) (T_b + T_f)/(T_1 + T_f)` for
//!   `T_b + T_f ≥ 0`, so idling against friction and accessories burns fuel. Reported in L/h
//!   with the fuel density, and integrated into litres.

use super::interp::{Curve, Map};

/// Heywood's friction mean effective pressure (eq. 13.16) for a four-stroke engine.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Friction {
    /// Swept volume `V_d`, m³.
    pub displacement: f64,
    /// Piston stroke `s`, m.
    pub stroke: f64,
    /// `C`, Pa (75e3 for direct-injection diesels).
    pub constant: f64,
    /// Speed coefficient, Pa per 1000 rev/min (48e3).
    pub speed_coefficient: f64,
    /// Piston-speed coefficient, Pa·s²/m² (400).
    pub piston_speed_coefficient: f64,
}

impl Friction {
    /// `fmep` at crankshaft speed `w` (rad/s), Pa.
    #[inline]
    pub fn fmep(&self, w: f64) -> f64 {
        let w = w.max(0.0);
        let rpm = w * 60.0 / std::f64::consts::TAU;
        // S̄p = 2 s N / 60 = s ω / π.
        let sp = self.stroke * w / std::f64::consts::PI;
        self.constant
            + self.speed_coefficient * rpm / 1000.0
            + self.piston_speed_coefficient * sp * sp
    }

    /// `T_f = fmep V_d / (4π)`, N·m.
    #[inline]
    pub fn torque(&self, w: f64) -> f64 {
        self.fmep(w) * self.displacement / (4.0 * std::f64::consts::PI)
    }
}

/// Loads on the crankshaft besides the pumps.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Accessories {
    /// Fan power at the rated speed, W (the fan law: cube of the speed).
    pub fan_power: f64,
    /// Constant torque of the alternator and the pilot pump, N·m.
    pub torque: f64,
}

/// The turbocharger's lag.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Boost {
    /// `f_0`: the fraction of full-load torque the engine gives without boost, (0, 1].
    pub base_fraction: f64,
    /// `τ_b`, s.
    pub time_constant: f64,
}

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
    /// `δ`: the speed drop at the rated torque as a fraction of the set speed.
    pub droop: f64,
    /// Viscous loss not in the map, N·m·s/rad.
    pub damping: f64,
    pub friction: Option<Friction>,
    pub accessories: Accessories,
    pub boost: Option<Boost>,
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
    /// Brake torque of the last step (at the flywheel, before accessories), N·m.
    pub torque: f64,
    /// The pumps' torque of the last step, N·m.
    pub load_torque: f64,
    /// Friction and accessory torque of the last step, N·m.
    pub friction_torque: f64,
    pub accessory_torque: f64,
    /// Boost state `β` in [0, 1] (1 without a turbocharger model).
    pub boost: f64,
    /// The brake torque the pumps may take at the current speed and boost (full load less
    /// the accessories), N·m: what a speed-sensing pump regulator limits to.
    pub available_torque: f64,
    /// Brake power, W.
    pub power: f64,
    pub fuel_rate_kg_per_s: f64,
    pub fuel_rate_l_per_h: f64,
    /// Fuel used since reset.
    pub fuel_used_kg: f64,
    pub fuel_used_l: f64,
}

impl Params {
    /// The governor's speed reference for a throttle in [0, 1] with no load.
    #[inline]
    pub fn reference_speed(&self, throttle: f64) -> f64 {
        self.idle_speed + throttle * (self.rated_speed - self.idle_speed)
    }

    /// `T_f(ω)`, N·m (0 without a friction model).
    #[inline]
    pub fn friction_torque(&self, w: f64) -> f64 {
        self.friction.map_or(0.0, |f| f.torque(w))
    }

    /// Fan, alternator and pilot pump at speed `w`, N·m.
    #[inline]
    pub fn accessory_torque(&self, w: f64) -> f64 {
        let a = &self.accessories;
        let r = w.max(0.0) / self.rated_speed;
        // P = P_r r³ at ω = r ω_r: T = P/ω = P_r r² / ω_r.
        a.torque + a.fan_power * r * r / self.rated_speed
    }

    /// Full-load brake torque at speed `w` and boost `beta`, N·m.
    #[inline]
    pub fn full_load_torque(&self, w: f64, beta: f64) -> f64 {
        let t = self.max_torque.at(w).max(0.0);
        match self.boost {
            Some(b) => t * (b.base_fraction + (1.0 - b.base_fraction) * beta.clamp(0.0, 1.0)),
            None => t,
        }
    }

    /// The brake torque left for the pumps at speed `w` and boost `beta`, N·m.
    #[inline]
    pub fn available_torque(&self, w: f64, beta: f64) -> f64 {
        (self.full_load_torque(w, beta) - self.accessory_torque(w)).max(0.0)
    }

    /// Fuel mass rate at speed `w` and brake torque `t`, kg/s.
    #[inline]
    pub fn fuel_rate(&self, w: f64, t: f64) -> f64 {
        // g/kWh times W is g/h / 1000; in kg/s that is a factor 1 / 3.6e9.
        let map = |t: f64| self.bsfc.at(w, t) * (t * w).max(0.0) / 3.6e9;
        let Some(f) = self.friction else {
            return map(t);
        };
        // The Willans line below the map's first non-zero torque.
        let t1 = self
            .bsfc
            .y
            .iter()
            .copied()
            .find(|&y| y > 0.0)
            .unwrap_or(0.0);
        if t >= t1 || t1 == 0.0 {
            return map(t);
        }
        let tf = f.torque(w);
        map(t1) * ((t + tf) / (t1 + tf)).max(0.0)
    }
}

impl Engine {
    /// The state at reset: idle speed, full boost credit withheld (`β = 0` with a turbo).
    pub fn initial_state(&self) -> EngineState {
        let p = &self.params;
        let boost = if p.boost.is_some() { 0.0 } else { 1.0 };
        EngineState {
            speed: p.idle_speed,
            boost,
            available_torque: p.available_torque(p.idle_speed, boost),
            ..EngineState::default()
        }
    }

    /// One step of length `h` with the pumps' torque `load` (N·m at the crankshaft).
    pub fn advance(&self, s: &mut EngineState, throttle: f64, load: f64, h: f64) {
        self.advance_faulted(s, throttle, load, h, 1.0, false);
    }

    /// [`Engine::advance`] with a malfunction ([`super::fault`]): the full-load torque times
    /// `torque_factor` (a derate; 1 healthy), or no combustion torque at all when `stalled`
    /// (the engine runs down under its load, friction and accessories and burns no fuel).
    pub fn advance_faulted(
        &self,
        s: &mut EngineState,
        throttle: f64,
        load: f64,
        h: f64,
        torque_factor: f64,
        stalled: bool,
    ) {
        let p = &self.params;
        let factor = if stalled { 0.0 } else { torque_factor };
        let w_set = p.reference_speed(throttle);
        let g = p.governor_gain + h * p.governor_integral_gain;
        let jh = p.inertia / h;
        let w0 = s.speed;
        let tf = p.friction_torque(w0);
        let ta = p.accessory_torque(w0);
        let t_full = p.max_torque.at(w0).max(0.0);
        // Indicated torque limit; a stalled engine has none (not even its own friction).
        let t_max = if stalled {
            0.0
        } else {
            factor * p.full_load_torque(w0, s.boost) + tf
        };
        // Droop: ω_ref = w_set (1 − δ (T_i − T_f)/T_rated) = r0 − k T_i.
        let t_rated = p.max_torque.at(p.rated_speed).max(1.0);
        let k = w_set * p.droop / t_rated;
        let r0 = w_set + k * tf;
        let rest = load + ta + tf;
        // T_i = g (r0 − k T_i − w) + Ki I  =>  T_i = g' (r0 − w) + c.
        let gp = g / (1.0 + g * k);
        let c = p.governor_integral_gain * s.integral / (1.0 + g * k);
        let mut w = (jh * w0 + gp * r0 + c - rest) / (jh + gp + p.damping);
        let demand = gp * (r0 - w) + c;
        let mut t = demand;
        if t > t_max || t < 0.0 {
            t = t.clamp(0.0, t_max);
            w = (jh * w0 + t - rest) / (jh + p.damping);
        } else {
            s.integral += h * (r0 - k * t - w);
        }
        if let Some(b) = p.boost {
            let full = t_full + tf;
            let target = if full > 0.0 {
                (demand / full).clamp(0.0, 1.0)
            } else {
                0.0
            };
            s.boost = target + (s.boost - target) * (-h / b.time_constant).exp();
        }
        s.speed = w.max(0.0);
        let tb = t - tf;
        s.torque = tb;
        s.load_torque = load;
        s.friction_torque = tf;
        s.accessory_torque = ta;
        s.available_torque = if factor == 1.0 {
            p.available_torque(s.speed, s.boost)
        } else {
            (factor * p.full_load_torque(s.speed, s.boost) - p.accessory_torque(s.speed)).max(0.0)
        };
        s.power = tb * s.speed;
        s.fuel_rate_kg_per_s = p.fuel_rate(s.speed, tb);
        s.fuel_rate_l_per_h = s.fuel_rate_kg_per_s / p.fuel_density * 1e3 * 3600.0;
        s.fuel_used_kg += h * s.fuel_rate_kg_per_s;
        s.fuel_used_l += h * s.fuel_rate_kg_per_s / p.fuel_density * 1e3;
    }
}
