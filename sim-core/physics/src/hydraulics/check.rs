//! Check valves: eq. (19) once the pressure difference exceeds the cracking pressure,
//! `Q = Cv s(dp − p_crack)`, no flow the other way. Like the relief valve its open or
//! closed branch is settled inside the step by the network solve's active set, so an
//! anti-cavitation check from the tank opens in the step the line pressure falls.
//!
//! The active set is chosen at the start-of-step actuator velocities. When the mechanism's
//! step then draws its line below the opening pressure of a make-up check that was closed
//! there, [`Params::make_up_flow`] opens it after the fact: the line is held where the
//! check's flow fills what the actuator took, and only a demand beyond what the check
//! passes with its line at the cavitation floor leaves vapour.

use super::restrictor::{chord, slope};

/// What the XML gives for a check valve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Params {
    /// `Cv` when open, m³/(s·√Pa).
    pub cv: f64,
    /// Opening pressure difference, Pa.
    pub cracking_pressure: f64,
}

impl Params {
    /// Flow from inlet to outlet at a pressure difference `dp`.
    pub fn flow(&self, dp: f64, laminar_pressure: f64) -> f64 {
        let d = dp - self.cracking_pressure;
        if d <= 0.0 {
            0.0
        } else {
            super::restrictor::flow(self.cv, d, laminar_pressure)
        }
    }

    /// The flow (m³/s) this check passes from a supply at `p_supply` into a line whose
    /// pressure would be `p_line` without it, when the line's own compliance over the step
    /// `c_h = C/h` (m³/(s·Pa)) takes it and every other flow into the line stays as it was:
    /// the root `p` of `c_h (p − p_line) = Q(p_supply − p)`, returned as `c_h (p − p_line)`.
    /// The line does not go below `floor`; if the check cannot hold it there, the flow at
    /// the floor is returned (the rest is vapour).
    pub fn make_up_flow(
        &self,
        p_supply: f64,
        p_line: f64,
        c_h: f64,
        floor: f64,
        laminar_pressure: f64,
    ) -> f64 {
        let p_open = p_supply - self.cracking_pressure;
        if p_line >= p_open || floor >= p_open {
            return 0.0;
        }
        let at_floor = self.flow(p_supply - floor, laminar_pressure);
        if c_h * (floor - p_line) >= at_floor {
            return at_floor;
        }
        // Newton from the opening pressure. The residual is increasing and convex in `p`
        // (the flow function is concave), so the iterates fall monotonically onto the root;
        // the first is the laminar solution.
        let mut p = p_open;
        for _ in 0..MAKE_UP_ITERATIONS {
            let d = p_open - p;
            let f = c_h * (p - p_line) - self.cv * d * chord(d, laminar_pressure);
            let df = c_h + self.cv * slope(d, laminar_pressure);
            let step = f / df;
            p -= step;
            if step.abs() <= 1e-9 * (p_open - p_line) {
                break;
            }
        }
        c_h * (p.max(floor) - p_line)
    }
}

/// Newton iterations of [`Params::make_up_flow`] at most (it converges in 2-4).
const MAKE_UP_ITERATIONS: usize = 8;

#[cfg(test)]
mod tests {
    use super::*;

    const P_TR: f64 = 1e5;
    const FLOOR: f64 = -1e5;
    const CHECK: Params = Params {
        cv: 2e-5,
        cracking_pressure: 2e4,
    };

    #[test]
    fn make_up_flow_fills_the_line_where_the_check_law_balances_it() {
        // A 1 L line at 1.6 GPa over 1 ms, drawn 0.1-2 MPa below the opening pressure.
        let c_h = 1e-3 / 1.6e9 / 1e-3;
        for p_line in [-1.2e5, -5e5, -2e6] {
            let q = CHECK.make_up_flow(0.0, p_line, c_h, FLOOR, P_TR);
            let p = p_line + q / c_h;
            let law = CHECK.flow(-p, P_TR);
            println!("line drawn to {p_line:.0} Pa: held at {p:.0} Pa by {q:.3e} m3/s");
            assert!(p < -CHECK.cracking_pressure && p > FLOOR, "{p}");
            assert!((q - law).abs() <= 1e-9 * law, "{q} vs the check law {law}");
        }
    }

    #[test]
    fn make_up_flow_is_zero_above_the_opening_and_the_floor_flow_beyond_capacity() {
        let c_h = 1e-9;
        assert_eq!(CHECK.make_up_flow(0.0, -1.9e4, c_h, FLOOR, P_TR), 0.0);
        assert_eq!(CHECK.make_up_flow(0.0, 5e6, c_h, FLOOR, P_TR), 0.0);
        // A demand of 1e-9 · 1e8 = 0.1 m³/s is far beyond what the check passes at the floor.
        let q = CHECK.make_up_flow(0.0, -1e8, c_h, FLOOR, P_TR);
        assert_eq!(q, CHECK.flow(-FLOOR, P_TR));
        // A check that opens only below the floor never does.
        let deep = Params {
            cracking_pressure: 2e5,
            ..CHECK
        };
        assert_eq!(deep.make_up_flow(0.0, -1e6, c_h, FLOOR, P_TR), 0.0);
    }
}
