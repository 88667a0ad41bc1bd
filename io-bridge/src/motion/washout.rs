//! Classical washout filter (Reid and Nahon, 1985; UTIAS report 296): motion cues the
//! platform can give inside its workspace from the seat's specific force and angular rate.
//!
//! (specific force f, angular rate ω, seat frame) => (platform pose):
//! - translation: the scaled specific force minus gravity, high-passed by
//!   `s² / (s² + 2ζω s + ω²)` and `s / (s + ω_b)`, integrated twice. Three zeros at s = 0
//!   against the double integration: a sustained acceleration washes out to zero position.
//! - tilt coordination: the scaled horizontal specific force, low-passed by
//!   `ω² / (s² + 2ζω s + ω²)`, becomes roll and pitch so that gravity gives the sustained
//!   part (`pitch = -asin(f_x / g)`, `roll = asin(f_y / g)`), rate-limited below the
//!   perception threshold and bounded.
//! - rotation: the scaled angular rate, high-passed by `s² / (s² + 2ω_r s + ω_r²)`,
//!   integrated to angles (small-angle: body rates as Euler rates), added to the tilt. Two
//!   zeros against one integration: a steady turn washes out to zero angle.
//!
//! Filters are Tustin-discretized at the state rate. The seat's angular acceleration is not
//! an input of the classical algorithm; the bridge only checks it is finite.

use super::Pose;
use serde::Deserialize;

/// Standard gravity, m/s².
pub const G: f64 = 9.80665;

/// Washout parameters (the `[washout]` table of the motion config).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WashoutParams {
    /// Rate of the state samples, Hz (the solver's loop rate).
    pub sample_rate_hz: f64,
    /// Gain on the specific force (both channels).
    pub translation_scale: f64,
    /// ω of the second-order translational high-pass, rad/s.
    pub translation_hp_omega: f64,
    pub translation_hp_zeta: f64,
    /// ω_b of the first-order translational high-pass, rad/s.
    pub translation_hp_break: f64,
    /// ω of the tilt low-pass, rad/s.
    pub tilt_lp_omega: f64,
    pub tilt_lp_zeta: f64,
    /// Tilt rate limit, deg/s (below the ~3 deg/s perception threshold).
    pub tilt_rate_limit_deg_s: f64,
    /// Tilt bound, deg.
    pub tilt_max_deg: f64,
    /// Gain on the angular rate.
    pub rotation_scale: f64,
    /// ω of the second-order (critically damped) rotational high-pass, rad/s.
    pub rotation_hp_omega: f64,
}

impl Default for WashoutParams {
    fn default() -> Self {
        WashoutParams {
            sample_rate_hz: 1000.0,
            translation_scale: 0.5,
            translation_hp_omega: 2.5,
            translation_hp_zeta: 1.0,
            translation_hp_break: 0.5,
            tilt_lp_omega: 5.0,
            tilt_lp_zeta: 1.0,
            tilt_rate_limit_deg_s: 3.0,
            tilt_max_deg: 15.0,
            rotation_scale: 0.6,
            rotation_hp_omega: 1.0,
        }
    }
}

/// A washout parameter out of its range; `Display` names it as the config file does.
#[derive(Debug, Clone, PartialEq)]
pub enum WashoutError {
    /// Must be a positive number.
    NotPositive { name: &'static str, value: f64 },
    /// A scale outside 0..2.
    Scale { name: &'static str, value: f64 },
    /// `tilt_max_deg` outside 0..45.
    TiltMax(f64),
    /// The filters are too fast for the sample rate.
    FilterFrequencies,
}

impl std::fmt::Display for WashoutError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            WashoutError::NotPositive { name, value } => {
                write!(f, "washout.{name} = {value}: must be a positive number")
            }
            WashoutError::Scale { name, value } => {
                write!(f, "washout.{name} = {value}: must be in 0..2")
            }
            WashoutError::TiltMax(v) => write!(f, "washout.tilt_max_deg = {v}: must be in 0..45"),
            WashoutError::FilterFrequencies => write!(
                f,
                "washout filter frequencies must lie well below the sample rate"
            ),
        }
    }
}

impl std::error::Error for WashoutError {}

impl WashoutParams {
    /// Every parameter positive and finite (scales may be 0), the tilt bound below 45°.
    pub fn check(&self) -> Result<(), WashoutError> {
        let pos = [
            ("sample_rate_hz", self.sample_rate_hz),
            ("translation_hp_omega", self.translation_hp_omega),
            ("translation_hp_zeta", self.translation_hp_zeta),
            ("translation_hp_break", self.translation_hp_break),
            ("tilt_lp_omega", self.tilt_lp_omega),
            ("tilt_lp_zeta", self.tilt_lp_zeta),
            ("tilt_rate_limit_deg_s", self.tilt_rate_limit_deg_s),
            ("rotation_hp_omega", self.rotation_hp_omega),
        ];
        for (n, v) in pos {
            if !(v.is_finite() && v > 0.0) {
                return Err(WashoutError::NotPositive { name: n, value: v });
            }
        }
        for (n, v) in [
            ("translation_scale", self.translation_scale),
            ("rotation_scale", self.rotation_scale),
        ] {
            if !(v.is_finite() && (0.0..=2.0).contains(&v)) {
                return Err(WashoutError::Scale { name: n, value: v });
            }
        }
        if !(self.tilt_max_deg.is_finite() && (0.0..45.0).contains(&self.tilt_max_deg)) {
            return Err(WashoutError::TiltMax(self.tilt_max_deg));
        }
        if 2.0 * self.translation_hp_omega.max(self.tilt_lp_omega)
            >= std::f64::consts::PI * self.sample_rate_hz
        {
            return Err(WashoutError::FilterFrequencies);
        }
        Ok(())
    }
}

/// A Tustin-discretized second-order section (direct form II transposed).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Biquad {
    b: [f64; 3],
    a: [f64; 2],
    z: [f64; 2],
}

impl Biquad {
    /// `s² / (s² + 2ζω s + ω²)`.
    pub fn high_pass2(omega: f64, zeta: f64, dt: f64) -> Biquad {
        let k = 2.0 / dt;
        let a0 = k * k + 2.0 * zeta * omega * k + omega * omega;
        Biquad {
            b: [k * k / a0, -2.0 * k * k / a0, k * k / a0],
            a: [
                (2.0 * omega * omega - 2.0 * k * k) / a0,
                (k * k - 2.0 * zeta * omega * k + omega * omega) / a0,
            ],
            z: [0.0; 2],
        }
    }

    /// `ω² / (s² + 2ζω s + ω²)`.
    pub fn low_pass2(omega: f64, zeta: f64, dt: f64) -> Biquad {
        let mut q = Biquad::high_pass2(omega, zeta, dt);
        let k = 2.0 / dt;
        let a0 = k * k + 2.0 * zeta * omega * k + omega * omega;
        let w2 = omega * omega / a0;
        q.b = [w2, 2.0 * w2, w2];
        q
    }

    /// `s / (s + ω)`.
    pub fn high_pass1(omega: f64, dt: f64) -> Biquad {
        let k = 2.0 / dt;
        let a0 = k + omega;
        Biquad {
            b: [k / a0, -k / a0, 0.0],
            a: [(omega - k) / a0, 0.0],
            z: [0.0; 2],
        }
    }

    pub fn step(&mut self, x: f64) -> f64 {
        let y = self.b[0] * x + self.z[0];
        self.z[0] = self.b[1] * x - self.a[0] * y + self.z[1];
        self.z[1] = self.b[2] * x - self.a[1] * y;
        y
    }
}

/// The filter state.
#[derive(Debug, Clone)]
pub struct Washout {
    pub params: WashoutParams,
    dt: f64,
    hp2: [Biquad; 3],
    hp1: [Biquad; 3],
    vel: [f64; 3],
    pos: [f64; 3],
    tilt_lp: [Biquad; 2],
    /// (roll, pitch) of the tilt coordination, rad.
    tilt: [f64; 2],
    rot_hp: [Biquad; 3],
    rot: [f64; 3],
    /// Samples taken.
    pub samples: u64,
    /// Samples refused (non-finite).
    pub rejected: u64,
}

impl Washout {
    pub fn new(params: WashoutParams) -> Washout {
        let dt = 1.0 / params.sample_rate_hz;
        let p = &params;
        Washout {
            dt,
            hp2: [Biquad::high_pass2(p.translation_hp_omega, p.translation_hp_zeta, dt); 3],
            hp1: [Biquad::high_pass1(p.translation_hp_break, dt); 3],
            vel: [0.0; 3],
            pos: [0.0; 3],
            tilt_lp: [Biquad::low_pass2(p.tilt_lp_omega, p.tilt_lp_zeta, dt); 2],
            tilt: [0.0; 2],
            rot_hp: [Biquad::high_pass2(p.rotation_hp_omega, 1.0, dt); 3],
            rot: [0.0; 3],
            samples: 0,
            rejected: 0,
            params,
        }
    }

    /// Takes one sample: specific force (m/s², at rest (0, 0, +g)) and angular rate
    /// (rad/s), seat frame. A non-finite sample is refused and counted; the pose holds.
    pub fn step(&mut self, specific_force: [f64; 3], angular_velocity: [f64; 3]) -> Pose {
        if !specific_force
            .iter()
            .chain(&angular_velocity)
            .all(|x| x.is_finite())
        {
            self.rejected += 1;
            return self.pose();
        }
        self.samples += 1;
        let p = self.params;
        let dt = self.dt;
        let f = specific_force.map(|x| x * p.translation_scale);
        let gz = G * p.translation_scale;
        let dyn_f = [f[0], f[1], f[2] - gz];
        for i in 0..3 {
            let a = self.hp1[i].step(self.hp2[i].step(dyn_f[i]));
            self.vel[i] += a * dt;
            self.pos[i] += self.vel[i] * dt;
        }
        let lim = p.tilt_rate_limit_deg_s.to_radians() * dt;
        let max = p.tilt_max_deg.to_radians();
        let fx = self.tilt_lp[0].step(f[0]);
        let fy = self.tilt_lp[1].step(f[1]);
        let want = [
            (fy / G).clamp(-1.0, 1.0).asin(),
            -(fx / G).clamp(-1.0, 1.0).asin(),
        ];
        for (t, w) in self.tilt.iter_mut().zip(want) {
            let w = w.clamp(-max, max);
            *t += (w - *t).clamp(-lim, lim);
        }
        for i in 0..3 {
            let r = self.rot_hp[i].step(angular_velocity[i] * p.rotation_scale);
            self.rot[i] += r * dt;
        }
        self.pose()
    }

    /// The present cue pose.
    pub fn pose(&self) -> Pose {
        Pose {
            surge: self.pos[0],
            sway: self.pos[1],
            heave: self.pos[2],
            roll: self.rot[0] + self.tilt[0],
            pitch: self.rot[1] + self.tilt[1],
            yaw: self.rot[2],
        }
    }

    /// Roll and pitch of the tilt coordination alone, rad.
    pub fn tilt(&self) -> [f64; 2] {
        self.tilt
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(w: &mut Washout, seconds: f64, f: [f64; 3], om: [f64; 3]) -> Vec<Pose> {
        (0..(seconds * w.params.sample_rate_hz) as usize)
            .map(|_| w.step(f, om))
            .collect()
    }

    #[test]
    fn at_rest_nothing_moves() {
        let mut w = Washout::new(WashoutParams::default());
        let p = run(&mut w, 2.0, [0.0, 0.0, G], [0.0; 3]);
        assert!(p.last().unwrap().as_array().iter().all(|x| x.abs() < 1e-12));
    }

    #[test]
    fn a_sustained_forward_acceleration_surges_then_washes_out_into_a_rate_limited_tilt() {
        let mut w = Washout::new(WashoutParams::default());
        let poses = run(&mut w, 20.0, [2.0, 0.0, G], [0.0; 3]);
        let peak = poses.iter().map(|p| p.surge).fold(0.0, f64::max);
        assert!(peak > 0.02, "onset cue: surge peak {peak}");
        let end = poses.last().unwrap();
        assert!(
            end.surge.abs() < 0.02 * peak.max(1e-3) + 1e-3,
            "washed out: {}",
            end.surge
        );
        // Sustained cue: nose up (negative pitch) by asin(scale * 2 / g).
        let want = -(0.5 * 2.0 / G).asin();
        assert!((end.pitch - want).abs() < 1e-3, "{} vs {want}", end.pitch);
        let rate = poses
            .windows(2)
            .map(|p| (p[1].pitch - p[0].pitch).abs() * 1000.0)
            .fold(0.0, f64::max);
        assert!(rate <= 3f64.to_radians() + 1e-9, "tilt rate {rate} rad/s");
    }

    #[test]
    fn a_steady_turn_washes_out_and_bad_samples_are_refused() {
        let mut w = Washout::new(WashoutParams::default());
        let poses = run(&mut w, 15.0, [0.0, 0.0, G], [0.0, 0.0, 0.5]);
        let peak = poses.iter().map(|p| p.yaw).fold(0.0, f64::max);
        assert!(peak > 0.1 && poses.last().unwrap().yaw < 0.01 * 0.5 + 1e-3);
        let before = w.pose();
        let after = w.step([f64::NAN, 0.0, G], [0.0; 3]);
        assert_eq!(before, after);
        assert_eq!(w.rejected, 1);
    }
}
