//! Operator variability: the scripted operator ([`crate::operator`]) never errs, so every
//! run of a variant is the same and the excavator paper's productivity-versus-collisions
//! trade-off (its Fig. 7, many operators) has one point per variant. This module perturbs
//! it, seeded, in three ways a human operator differs from the script:
//!
//! - **reaction delay**: at each phase change the levers hold the last phase's command for
//!   `d ~ N(μ_d, σ_d)` (clamped to [0.1, 0.6] s) before the new phase's levers are taken up
//!   (the operator keeps the previous motion while perceiving and deciding). The default
//!   `μ_d` = 0.24 s, `σ_d` = 0.06 s is the Model Human Processor's perceive-decide-act
//!   cycle (τ_P + τ_C + τ_M = 100 + 70 + 70 ms, range 105-470 ms; S. K. Card, T. P. Moran,
//!   A. Newell, *The Psychology of Human-Computer Interaction*, 1983, ch. 2);
//! - **target scatter**: each listed joint target of a phase is offset by `N(0, σ_t)`,
//!   drawn at the phase's start (default `σ_t` = 0.03 rad, about 0.2 m at the bucket of a
//!   7 m reach: where an operator aims by eye);
//! - **lever rate**: the lever moves at most `r` of full stroke per second (default 4/s,
//!   full stroke in 0.25 s, a quick hand on a pilot joystick).
//!
//! Random numbers: SplitMix64 (G. Steele, D. Lea, C. Flood, *Fast splittable pseudorandom
//! number generators*, OOPSLA 2014) and the Box-Muller transform, so the same seed gives
//! bit-identical runs on every platform. Nothing here allocates after construction.
//!
//! (Operator, seed, q, t) => Command

use crate::operator::{MAX_JOINTS, Operator};
use sim_physics::step::{Command, MAX_CHANNELS};

/// The variability of one operator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Variability {
    /// Mean and standard deviation of the reaction delay, s.
    pub reaction_mean_s: f64,
    pub reaction_sd_s: f64,
    /// Standard deviation of the target scatter, rad (or m for a prismatic joint).
    pub target_sd: f64,
    /// Highest lever rate, full strokes per second.
    pub lever_rate: f64,
}

impl Default for Variability {
    fn default() -> Self {
        Variability {
            reaction_mean_s: 0.24,
            reaction_sd_s: 0.06,
            target_sd: 0.03,
            lever_rate: 4.0,
        }
    }
}

/// SplitMix64.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in (0, 1).
    pub fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    /// Standard normal (Box-Muller, one of the pair).
    pub fn normal(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// The scripted operator with a seeded human's variability.
#[derive(Debug, Clone)]
pub struct VariedOperator {
    pub operator: Operator,
    pub variability: Variability,
    pub seed: u64,
    rng: Rng,
    phase: usize,
    /// The levers are held at `held` until this time.
    hold_until: f64,
    held: Command,
    last: Command,
    last_t: Option<f64>,
}

impl VariedOperator {
    pub fn new(operator: Operator, variability: Variability, seed: u64) -> VariedOperator {
        let mut v = VariedOperator {
            phase: operator.phase_index(),
            operator,
            variability,
            seed,
            rng: Rng::new(seed),
            hold_until: f64::NEG_INFINITY,
            held: Command::default(),
            last: Command::default(),
            last_t: None,
        };
        v.draw_scatter();
        v
    }

    fn draw_scatter(&mut self) {
        let sd = self.variability.target_sd;
        for k in 0..MAX_JOINTS {
            self.operator.scatter[k] = sd * self.rng.normal();
        }
    }

    /// What the operator sees of the bucket's lip ([`Operator::sense_lip_depth`]).
    pub fn sense_lip_depth(&mut self, depth: Option<f64>) {
        self.operator.sense_lip_depth(depth);
    }

    /// Sees the lip in `data` ([`Operator::sense`]).
    pub fn sense(&mut self, data: &sim_physics::step::Data) {
        self.operator.sense(data);
    }

    /// The levers for joint coordinates `q` at time `t`.
    pub fn command(&mut self, q: &[f64], t: f64) -> Command {
        let mut c = self.operator.command(q, t);
        let phase = self.operator.phase_index();
        if phase != self.phase {
            // A new phase: new aims, and the old levers held while the operator reacts.
            self.phase = phase;
            self.draw_scatter();
            let v = &self.variability;
            let d = (v.reaction_mean_s + v.reaction_sd_s * self.rng.normal()).clamp(0.1, 0.6);
            self.hold_until = t + d;
            self.held = self.last;
        }
        if t < self.hold_until {
            let throttle = c.throttle;
            c = self.held;
            c.throttle = throttle;
        }
        // The lever rate.
        if let Some(t0) = self.last_t {
            let du = self.variability.lever_rate * (t - t0).max(0.0);
            for k in 0..MAX_CHANNELS {
                let (a, b) = (self.last.channels[k], c.channels[k]);
                c.channels[k] = a + (b - a).clamp(-du, du);
            }
        }
        self.last_t = Some(t);
        self.last = c;
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_generator_is_deterministic_and_its_normals_have_unit_variance() {
        let (mut a, mut b) = (Rng::new(7), Rng::new(7));
        for _ in 0..100 {
            assert_eq!(a.next_u64(), b.next_u64());
        }
        let mut r = Rng::new(1);
        let n = 20000;
        let (mut s, mut s2) = (0.0, 0.0);
        for _ in 0..n {
            let x = r.normal();
            s += x;
            s2 += x * x;
        }
        let mean = s / n as f64;
        let var = s2 / n as f64 - mean * mean;
        assert!(mean.abs() < 0.03, "{mean}");
        assert!((var - 1.0).abs() < 0.03, "{var}");
        // SplitMix64's first output from seed 0 (the reference implementation's value).
        assert_eq!(Rng::new(0).next_u64(), 0xE220_A839_7B1D_CDAF);
    }
}
