//! Restrictors: harvester eq. (19), excavator eq. (12), `Q = Cv U √dp`, with a laminar
//! region below the transition pressure `p_tr` (about 1 bar) so that the flow has a finite
//! slope at `dp = 0`.
//!
//! Every flow path of the circuit that is a throttle (valve metering edges, fixed orifices,
//! check valves) uses [`flow`]. The network solve ([`super::network`]) needs the law as a
//! conductance `Q = g dp`: [`chord`] gives the chord slope `g = Q / dp` of the curve through
//! the origin, which is what keeps the linearized implicit pressure update monotone (see
//! the module doc of [`super`]).

/// `s(dp) / dp` for the flow function `s` of eq. (19): `1/√|dp|` above `p_tr`, and below it
/// the odd cubic `s = (dp/√p_tr)(5/4 − dp²/(4 p_tr²))` that meets `√dp` with equal value and
/// slope at `p_tr`. Finite everywhere: `5/(4√p_tr)` at `dp = 0`.
#[inline]
pub fn chord(dp: f64, p_tr: f64) -> f64 {
    let a = dp.abs();
    if a >= p_tr {
        1.0 / a.sqrt()
    } else {
        let r = a / p_tr;
        (1.25 - 0.25 * r * r) / p_tr.sqrt()
    }
}

/// `ds/d(dp)`, the tangent of eq. (19)'s flow function: `1/(2√|dp|)` above `p_tr`, below it
/// `(5/4 − 3 dp²/(4 p_tr²))/√p_tr`. Positive and finite everywhere.
#[inline]
pub fn slope(dp: f64, p_tr: f64) -> f64 {
    let a = dp.abs();
    if a >= p_tr {
        0.5 / a.sqrt()
    } else {
        let r = a / p_tr;
        (1.25 - 0.75 * r * r) / p_tr.sqrt()
    }
}

/// Eq. (19): flow `Cv U s(dp)` through an opening `cv_u = Cv · U`, signed like `dp`.
#[inline]
pub fn flow(cv_u: f64, dp: f64, p_tr: f64) -> f64 {
    cv_u * dp * chord(dp, p_tr)
}

/// `s(dp)/dp` of a pressure-compensated metering edge: the compensator holds the pressure
/// drop across the edge at `margin`, so above it the flow stays `Cv U √margin` whatever the
/// load; below it the edge is a plain restrictor. Zero for `dp ≤ 0`: the compensator's load
/// check blocks reverse flow.
#[inline]
pub fn compensated_chord(dp: f64, margin: f64, p_tr: f64) -> f64 {
    if dp <= 0.0 {
        0.0
    } else if dp <= margin {
        chord(dp, p_tr)
    } else {
        margin * chord(margin, p_tr) / dp
    }
}

/// `Cv` of a hose or pipe of `length` L and bore d as a throttle (the excavator paper:
/// "long hose lines were modeled as throttles"): Darcy-Weisbach, `Δp = λ (L/d) ρ v²/2`
/// with `v = Q/A`, is `Q = A √(2 d / (λ L ρ)) √Δp`, eq. (19) with
/// `Cv = A √(2 d / (λ L ρ))`. `λ` is held at one value (0.04 by default: Blasius'
/// `0.316 Re^-1/4` at Re ≈ 4000, the laminar-turbulent transition of mobile hydraulic lines).
pub fn line_cv(length: f64, inner_diameter: f64, friction_factor: f64, density: f64) -> f64 {
    let area = std::f64::consts::FRAC_PI_4 * inner_diameter * inner_diameter;
    area * (2.0 * inner_diameter / (friction_factor * length * density)).sqrt()
}

/// A fixed orifice between two ports: eq. (19) with `U = 1`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Orifice {
    /// `Cv`, m³/(s·√Pa).
    pub cv: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flow_is_sqrt_above_transition_and_smooth_through_it() {
        let p_tr = 1e5;
        for dp in [1e5, 2e5, 1e6, 2.5e7] {
            let q = flow(2e-6, dp, p_tr);
            assert!((q - 2e-6 * dp.sqrt()).abs() < 1e-15 * dp.sqrt().max(1.0));
            assert_eq!(flow(2e-6, -dp, p_tr), -q);
        }
        // Value and slope meet at the transition.
        let below = flow(1.0, p_tr * (1.0 - 1e-7), p_tr);
        let above = flow(1.0, p_tr * (1.0 + 1e-7), p_tr);
        assert!((below - above).abs() < 1e-6 * above);
        let d = 1.0;
        let slope_below = (flow(1.0, p_tr - d, p_tr) - flow(1.0, p_tr - 2.0 * d, p_tr)) / d;
        let slope_above = (flow(1.0, p_tr + 2.0 * d, p_tr) - flow(1.0, p_tr + d, p_tr)) / d;
        assert!((slope_below / slope_above - 1.0).abs() < 1e-4);
        // Finite slope at zero, monotone in between.
        assert!((chord(0.0, p_tr) - 1.25 / p_tr.sqrt()).abs() < 1e-15);
        for dp in [0.0, 1e3, 5e4, 0.999 * p_tr, 1.001 * p_tr, 3e5, 2e7] {
            let e = 1e-3 * dp.max(1.0);
            let numeric = (flow(1.0, dp + e, p_tr) - flow(1.0, dp - e, p_tr)) / (2.0 * e);
            assert!(
                (slope(dp, p_tr) / numeric - 1.0).abs() < 1e-4,
                "slope at {dp}"
            );
        }
        let mut last = 0.0;
        for k in 1..=1000 {
            let q = flow(1.0, p_tr * k as f64 / 1000.0, p_tr);
            assert!(q > last);
            last = q;
        }
    }

    #[test]
    fn compensated_flow_is_independent_of_load_above_the_margin() {
        let (margin, p_tr) = (1e6, 1e5);
        let q = |dp: f64| dp * compensated_chord(dp, margin, p_tr);
        assert!((q(2e6) - margin.sqrt()).abs() < 1e-9);
        assert!((q(2e7) - margin.sqrt()).abs() < 1e-9);
        assert!((q(4e5) - 4e5_f64.sqrt()).abs() < 1e-9);
        assert_eq!(q(-1e6), 0.0);
    }
}
