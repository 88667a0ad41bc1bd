//! The LuGre friction law with the Stribeck curve, harvester paper eqs. (32)-(35).
//!
//! (bristle state z, relative velocity v, step h) => (z, normalized friction force)
//!
//! - eq. (33): `dz/dt = v - σ0 |v| z / g(v)`, the average bristle deflection
//! - eq. (34): `F = (σ0 z + σ1 dz/dt + σ2 v) Fn`
//! - eq. (35): `g(v) = Fc + (Fs - Fc) exp(-|v / vs|^(1/2))`
//!
//! `Fc` and `Fs` are normalized (friction coefficients), so `σ0` is in 1/m, `σ1` and `σ2` in
//! s/m, and the force scales with the normal force `Fn`.
//!
//! # Integrating the stiff bristle at h = 1 ms
//!
//! The bristle relaxes with rate `σ0 |v| / g(v)`: for σ0 = 1e4 1/m, v = 1 m/s and g = 0.5 that
//! is 2e4 1/s, so explicit Euler at h = 1 ms (rate·h = 20) diverges. The update is implicit
//! in `z` with `v` and `g(v)` frozen over the step:
//!
//! `z⁺ = (z + h v) / (1 + h σ0 |v| / g(v))`
//!
//! which is unconditionally stable, never overshoots (the denominator is ≥ 1), and has the
//! exact steady state of eq. (33): `z = g(v) sgn(v) / σ0`, so steady sliding gives
//! `F/Fn = g(v) sgn(v) + σ2 v` at any step size. `dz/dt` in eq. (34) is `(z⁺ - z) / h`.
//! The coupling to the body (the bristle acts as a spring `σ0 Fn` and damper `σ1 Fn` on the
//! contact point) is explicit and needs `h √(σ0 Fn / m) < 2` and `σ1 Fn h / m < 2`: with
//! σ0 = 1e4 1/m on a body loaded by its own weight that is `h √(σ0 g) = 0.31`.

use nalgebra::Vector3;

/// LuGre parameters (eqs. 33-35), normalized by the normal force.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LuGre {
    /// σ0, bristle stiffness per unit normal force, 1/m.
    pub sigma0: f64,
    /// σ1, bristle damping per unit normal force, s/m.
    pub sigma1: f64,
    /// σ2, viscous friction per unit normal force, s/m.
    pub sigma2: f64,
    /// Fc, Coulomb (kinetic) friction coefficient.
    pub mu_coulomb: f64,
    /// Fs, static friction coefficient.
    pub mu_static: f64,
    /// vs, Stribeck velocity, m/s.
    pub stribeck_velocity: f64,
}

impl LuGre {
    /// A LuGre law that behaves as Coulomb friction `mu` with stiction at the same level, a
    /// bristle stiffness of 1e4 1/m and critical bristle damping for a body loaded by its
    /// own weight.
    pub fn coulomb_like(mu: f64) -> LuGre {
        LuGre {
            sigma0: 1e4,
            sigma1: 2.0 * (1e4_f64 / 9.81).sqrt(),
            sigma2: 0.0,
            mu_coulomb: mu,
            mu_static: mu,
            stribeck_velocity: 0.01,
        }
    }

    /// Why the parameters are unusable, if they are.
    pub fn check(&self) -> Result<(), String> {
        let all = [
            ("sigma0", self.sigma0),
            ("sigma1", self.sigma1),
            ("sigma2", self.sigma2),
            ("mu_coulomb", self.mu_coulomb),
            ("mu_static", self.mu_static),
            ("stribeck_velocity", self.stribeck_velocity),
        ];
        if let Some((name, v)) = all.iter().find(|(_, v)| !v.is_finite()) {
            return Err(format!("LuGre '{name}' = {v} is not a finite number"));
        }
        if self.sigma0 <= 0.0 {
            return Err(format!("LuGre sigma0 = {} must be > 0", self.sigma0));
        }
        if self.stribeck_velocity <= 0.0 {
            return Err(format!(
                "LuGre stribeck_velocity = {} must be > 0",
                self.stribeck_velocity
            ));
        }
        if self.mu_coulomb <= 0.0 {
            return Err(format!(
                "LuGre mu_coulomb = {} must be > 0",
                self.mu_coulomb
            ));
        }
        for (name, v) in [
            ("sigma1", self.sigma1),
            ("sigma2", self.sigma2),
            ("mu_static", self.mu_static),
        ] {
            if v < 0.0 {
                return Err(format!("LuGre {name} = {v} must be >= 0"));
            }
        }
        if self.mu_static < self.mu_coulomb {
            return Err(format!(
                "LuGre mu_static = {} must be >= mu_coulomb = {}",
                self.mu_static, self.mu_coulomb
            ));
        }
        Ok(())
    }

    /// Eq. (35): the Stribeck curve `g(v)`.
    #[inline]
    pub fn stribeck(&self, v: f64) -> f64 {
        self.mu_coulomb
            + (self.mu_static - self.mu_coulomb)
                * (-(v.abs() / self.stribeck_velocity).sqrt()).exp()
    }

    /// One step of eqs. (33)-(34) in one direction: updates `z` implicitly and returns the
    /// friction force per unit normal force, in the direction of `v` (the force on the body
    /// that slides with `v` is minus this times `Fn`).
    #[inline]
    pub fn step(&self, z: &mut f64, v: f64, h: f64) -> f64 {
        let g = self.stribeck(v);
        let z_new = (*z + h * v) / (1.0 + h * self.sigma0 * v.abs() / g);
        let zdot = (z_new - *z) / h;
        *z = z_new;
        self.sigma0 * z_new + self.sigma1 * zdot + self.sigma2 * v
    }

    /// The same in a plane: `z` and `v` are tangent vectors, `|v|` enters `g` and the
    /// relaxation rate (isotropic LuGre).
    #[inline]
    pub fn step_vector(&self, z: &mut Vector3<f64>, v: &Vector3<f64>, h: f64) -> Vector3<f64> {
        let speed = v.norm();
        let g = self.stribeck(speed);
        let z_new = (*z + v * h) / (1.0 + h * self.sigma0 * speed / g);
        let zdot = (z_new - *z) / h;
        *z = z_new;
        z_new * self.sigma0 + zdot * self.sigma1 + v * self.sigma2
    }

    /// Steady sliding force per unit normal force at constant `v`: `g(v) sgn(v) + σ2 v`.
    pub fn steady_sliding(&self, v: f64) -> f64 {
        self.stribeck(v) * v.signum() + self.sigma2 * v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tire_like() -> LuGre {
        LuGre {
            sigma0: 1e4,
            sigma1: 30.0,
            sigma2: 0.002,
            mu_coulomb: 0.6,
            mu_static: 0.9,
            stribeck_velocity: 0.1,
        }
    }

    #[test]
    fn implicit_bristle_reaches_steady_sliding_force_within_1_percent_at_1_ms() {
        let l = tire_like();
        for v in [-3.0, -0.05, 0.01, 0.2, 1.0, 5.0] {
            let mut z = 0.0;
            let mut f = 0.0;
            for _ in 0..5000 {
                f = l.step(&mut z, v, 1e-3);
            }
            let expect = l.steady_sliding(v);
            assert!(
                ((f - expect) / expect).abs() < 0.01,
                "v = {v}: {f} vs g(v) + σ2 v = {expect}"
            );
        }
    }

    #[test]
    fn stribeck_curve_runs_from_static_to_coulomb() {
        let l = tire_like();
        assert!((l.stribeck(0.0) - 0.9).abs() < 1e-12);
        assert!((l.stribeck(1e3) - 0.6).abs() < 1e-6);
        assert!(l.stribeck(0.05) > l.stribeck(0.5));
    }

    #[test]
    fn bad_parameters_are_named() {
        let mut l = tire_like();
        l.mu_static = 0.1;
        assert!(l.check().unwrap_err().contains("mu_static"));
        l = tire_like();
        l.sigma0 = -1.0;
        assert!(l.check().unwrap_err().contains("sigma0"));
    }
}
