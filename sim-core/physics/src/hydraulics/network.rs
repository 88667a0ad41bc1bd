//! The pressure step: eq. (16) for every node at once, linearly implicit, with the active
//! set of the one-way elements (see the module doc of [`super`] for why).
//!
//! Node `i`: `C_i (p_i,n+1 − p_i,n)/h = Σ Q_in(p_n+1) + Q_chambers(ẋ)`. Every flow enters
//! linearized as `Q = g dp + q` (links) or `Q = q0 − c p_out + c p_LS` (pumps), which gives
//! the system `K p = r`, `K = C/h + G`, solved by LU without pivoting (`K` is diagonally
//! dominant) on the sparsity pattern found at load time ([`super::sparse`]). `predict`
//! solves it at the start-of-step actuator velocities, together with the sensitivities
//! `∂p/∂ẋ`; `finish` applies the actual stroke rates and does the bookkeeping.
//!
//! (pressures, spool_next, compliance inputs, x0, u0, engine speed) => (p_star, sol, links,
//! pumps) and (p_star, sol, strokes) => (pressures, flows, oil counters)

use super::pump::Control;
use super::restrictor::{chord, compensated_chord};
use super::sparse;
use super::valve::Path;
use super::{Circuit, LinkLaw, MAX_ACTIVE_SET_ITERATIONS, PumpMode, RUNAWAY_PRESSURE, State};

/// `(g, q)` of a link's flow `Q = g (p_a − p_b) + q` around a pressure difference `dp`,
/// on the branch `open` for one-way elements; `setting_factor` scales a relief's setting
/// (a [`super::Malfunction::ReliefSetting`]; 1 otherwise).
#[inline(always)]
fn linearize(
    c: &Circuit,
    law: &LinkLaw,
    cv: f64,
    dp: f64,
    open: bool,
    setting_factor: f64,
) -> (f64, f64) {
    let p_tr = c.fluid.laminar_pressure;
    match *law {
        LinkLaw::Valve { valve, path } => {
            let v = &c.valves[valve].params;
            let margin = if v.post_compensated {
                None
            } else {
                v.compensator_margin
            };
            if v.post_compensated && matches!(path, Path::PA | Path::PB) {
                // `dp` is p_P − p_LS,max here; the load check (the branch) blocks reverse flow.
                return if open && cv > 0.0 && dp > 0.0 {
                    (cv * chord(dp, p_tr), 0.0)
                } else {
                    (0.0, 0.0)
                };
            }
            match (path, margin) {
                (Path::PA | Path::PB, Some(m)) => {
                    if open && cv > 0.0 {
                        // The chord just past opening is the laminar slope.
                        (cv * compensated_chord(dp.max(1e-9), m, p_tr), 0.0)
                    } else {
                        (0.0, 0.0)
                    }
                }
                _ => (cv * chord(dp, p_tr), 0.0),
            }
        }
        LinkLaw::Orifice(o) => (o.cv * chord(dp, p_tr), 0.0),
        LinkLaw::Relief(r) => {
            if open {
                let g = r.gain();
                (g, -g * r.setting * setting_factor)
            } else {
                (0.0, 0.0)
            }
        }
        LinkLaw::Check(k) => {
            if open {
                let g = k.cv * chord((dp - k.cracking_pressure).max(0.0), p_tr);
                (g, -g * k.cracking_pressure)
            } else {
                (0.0, 0.0)
            }
        }
        LinkLaw::Counterbalance { .. } => {
            if open && cv > 0.0 {
                (cv * chord(dp, p_tr), 0.0)
            } else {
                (0.0, 0.0)
            }
        }
        LinkLaw::Leak { coefficient } => (coefficient, 0.0),
    }
}

/// `K[row][col] += coef`, or the known pressure of a tank moved to the right-hand side.
#[inline]
fn add(k: &mut [f64], r: &mut [f64], nf: usize, p: &[f64], row: usize, col: usize, coef: f64) {
    if row >= nf {
        return;
    }
    if col < nf {
        k[row * nf + col] += coef;
    } else {
        r[row] -= coef * p[col];
    }
}

/// Flow and slope of pump `k` in `mode`.
fn set_pump(c: &Circuit, s: &mut State, k: usize, mode: PumpMode, h: f64) {
    let sc = &mut s.scratch;
    let p = &c.pumps[k].params;
    let dw = p.displacement * sc.pump_speed[k];
    sc.pump_mode[k] = mode;
    let (q0, cc) = match mode {
        PumpMode::Full => (dw, 0.0),
        PumpMode::Empty => (0.0, 0.0),
        PumpMode::Regulating => match p.control {
            Control::LoadSensing { margin, tau, .. } => {
                let beta = h / (margin * tau);
                (
                    dw * (s.pump_displacement[k] + beta * sc.pump_target[k]),
                    dw * beta,
                )
            }
            Control::Fixed => (dw, 0.0),
        },
        PumpMode::Limited => {
            // The tangent of Q = Π/Δp at Δp_lin (the start-of-step pressure, or the corner).
            let pump = &c.pumps[k];
            let p_in = s.pressure[pump.inlet];
            let dp_n = s.pressure[pump.outlet] - p_in;
            let cap = sc.pump_power_cap[k];
            let dp_lin = dp_n.max(cap / dw.max(f64::MIN_POSITIVE));
            let qc = cap / dp_lin;
            (qc * (2.0 + p_in / dp_lin), qc / dp_lin)
        }
    };
    sc.pump_q0[k] = q0;
    sc.pump_c[k] = cc;
}

/// The displacement a regulating pump would reach at pressures `p`.
#[inline]
fn desired_displacement(c: &Circuit, s: &State, k: usize, p: &[f64], h: f64) -> f64 {
    let sc = &s.scratch;
    match c.pumps[k].params.control {
        Control::LoadSensing { margin, tau, .. } => {
            let ls = sc.pump_ls[k];
            let target = sc.pump_target[k] + if ls == usize::MAX { 0.0 } else { p[ls] };
            s.pump_displacement[k] + h / (margin * tau) * (target - p[c.pumps[k].outlet])
        }
        Control::Fixed => 1.0,
    }
}

/// The mode of pump `k` at pressures `p`: the torque limiter's hyperbola if it caps the
/// flow the displacement control asks (`eps`, clamped to [0, 1]), else `mode_for`.
fn pump_mode_at(c: &Circuit, s: &State, k: usize, p: &[f64], eps: f64) -> PumpMode {
    let sc = &s.scratch;
    let pump = &c.pumps[k];
    let cap = sc.pump_power_cap[k];
    let dw = pump.params.displacement * sc.pump_speed[k];
    let dp = p[pump.outlet] - p[pump.inlet];
    if cap.is_finite() && dw > 0.0 && dp > 0.0 && cap < eps.clamp(0.0, 1.0) * dw * dp {
        return PumpMode::Limited;
    }
    match pump.params.control {
        Control::Fixed => PumpMode::Full,
        Control::LoadSensing { .. } => {
            let current = match sc.pump_mode[k] {
                PumpMode::Limited => PumpMode::Regulating,
                m => m,
            };
            mode_for(current, eps)
        }
    }
}

fn mode_for(current: PumpMode, eps: f64) -> PumpMode {
    match current {
        PumpMode::Regulating if eps > 1.0 => PumpMode::Full,
        PumpMode::Regulating if eps < 0.0 => PumpMode::Empty,
        PumpMode::Full if eps < 1.0 => PumpMode::Regulating,
        PumpMode::Empty if eps > 0.0 => PumpMode::Regulating,
        m => m,
    }
}

fn assemble(c: &Circuit, s: &mut State, h: f64) {
    let nf = c.free;
    let p = &s.pressure;
    let sc = &mut s.scratch;
    sc.k.copy_from_slice(&c.base_k);
    for (i, &pi) in p[..nf].iter().enumerate() {
        let ch = sc.compliance[i] / h;
        sc.k[i * nf + i] += ch;
        sc.r[i] = ch * pi + sc.displacement_flow[i] + c.base_r[i];
    }
    for (l, link) in c.links[..c.variable_links].iter().enumerate() {
        let (g, q) = (sc.link_g[l], sc.link_q[l]);
        if g == 0.0 && q == 0.0 {
            continue;
        }
        let (a, b) = (link.a, link.b);
        // Q = g (p_a − p_d) + q with p_d the link's own downstream port, or the control net
        // of a post-compensated edge.
        let d = if sc.link_ctrl[l] == usize::MAX {
            b
        } else {
            sc.link_ctrl[l]
        };
        add(&mut sc.k, &mut sc.r, nf, p, a, a, g);
        add(&mut sc.k, &mut sc.r, nf, p, a, d, -g);
        add(&mut sc.k, &mut sc.r, nf, p, b, a, -g);
        add(&mut sc.k, &mut sc.r, nf, p, b, d, g);
        if a < nf {
            sc.r[a] -= q;
        }
        if b < nf {
            sc.r[b] += q;
        }
    }
    for (k, pump) in c.pumps.iter().enumerate() {
        let (q0, cc, ls) = (sc.pump_q0[k], sc.pump_c[k], sc.pump_ls[k]);
        let (i, o) = (pump.inlet, pump.outlet);
        if cc != 0.0 {
            add(&mut sc.k, &mut sc.r, nf, p, o, o, cc);
            add(&mut sc.k, &mut sc.r, nf, p, i, o, -cc);
            if ls != usize::MAX && sc.pump_mode[k] == PumpMode::Regulating {
                add(&mut sc.k, &mut sc.r, nf, p, o, ls, -cc);
                add(&mut sc.k, &mut sc.r, nf, p, i, ls, cc);
            }
        }
        if o < nf {
            sc.r[o] += q0;
        }
        if i < nf {
            sc.r[i] -= q0;
        }
    }
    // Hose bursts: an orifice to the tank, chord-linearized like any restrictor.
    let faults = &mut s.faults;
    if faults.burst_tank != usize::MAX {
        let pt = p[faults.burst_tank];
        for (i, &pi) in p[..nf].iter().enumerate() {
            let cv = faults.burst_cv[i];
            if cv > 0.0 {
                let g = cv * chord(pi - pt, c.fluid.laminar_pressure);
                faults.burst_g[i] = g;
                sc.k[i * nf + i] += g;
                sc.r[i] += g * pt;
            }
        }
    }
    for i in 0..nf {
        if sc.floored[i] {
            // The equation the floor replaces, kept for the vapour volume.
            sc.k_orig[i * nf..(i + 1) * nf].copy_from_slice(&sc.k[i * nf..(i + 1) * nf]);
            sc.r_orig[i] = sc.r[i];
            sc.k[i * nf..(i + 1) * nf].fill(0.0);
            sc.k[i * nf + i] = 1.0;
            sc.r[i] = c.fluid.min_pressure;
        }
    }
}

/// Factors `K` and solves for `p_star` (tank nets keep their pressure) and, in the same
/// solve, for the sensitivities `sens = K⁻¹ B` of the pressures to the actuator velocities.
fn solve(c: &Circuit, s: &mut State) {
    let nf = c.free;
    let na = c.actuators();
    let sc = &mut s.scratch;
    // K is diagonally dominant with a positive diagonal; a zero pivot cannot happen with
    // finite inputs, and non-finite ones surface as non-finite pressures in `finish`.
    let _ = c.pattern.factor(&mut sc.k, &mut sc.inv_pivot);
    sc.sol.fill([0.0; sparse::BLOCK]);
    for i in 0..nf {
        *sparse::at_mut(&mut sc.sol, nf, i, 0) = sc.r[i];
    }
    for k in 0..na {
        let (a, b) = c.actuator_nets(k);
        let (aa, ab) = c.actuator_areas(k);
        if a < nf && !sc.floored[a] {
            *sparse::at_mut(&mut sc.sol, nf, a, 1 + k) -= aa;
        }
        if b < nf && !sc.floored[b] {
            *sparse::at_mut(&mut sc.sol, nf, b, 1 + k) += ab;
        }
    }
    c.pattern.solve(&sc.k, &sc.inv_pivot, &mut sc.sol);
    for i in 0..nf {
        sc.p_star[i] = sparse::at(&sc.sol, nf, i, 0);
    }
    sc.p_star[nf..].copy_from_slice(&s.pressure[nf..]);
}

/// Re-decides the one-way branches, pump modes and floors at `p_star`; true if any changed.
fn update_active_set(c: &Circuit, s: &mut State, h: f64) -> bool {
    let nf = c.free;
    let mut changed = false;
    for (l, link) in c.links[..c.variable_links].iter().enumerate() {
        let Some(crack) = link.one_way else {
            continue;
        };
        let factor = s.faults.relief_factor[l];
        let crack = crack * factor;
        let sc = &mut s.scratch;
        let dp = sc.p_star[link.a] - sc.p_star[link.b];
        let open = dp > crack;
        if open != sc.link_open[l] {
            sc.link_open[l] = open;
            let dp = match sc.link_ctrl[l] {
                usize::MAX => dp,
                d => sc.p_star[link.a] - sc.p_star[d],
            };
            let (g, q) = linearize(c, &link.law, sc.link_cv[l], dp, open, factor);
            sc.link_g[l] = g;
            sc.link_q[l] = q;
            changed = true;
        }
    }
    for k in 0..c.pumps.len() {
        let fixed = matches!(c.pumps[k].params.control, Control::Fixed);
        if fixed && !s.scratch.pump_power_cap[k].is_finite() {
            continue;
        }
        let eps = if fixed {
            1.0
        } else {
            desired_displacement(c, s, k, &s.scratch.p_star, h)
        };
        let mut mode = pump_mode_at(c, s, k, &s.scratch.p_star, eps);
        // Near the torque limiter's corner the regulator's flow and the limiter's hyperbola
        // differ by less than their linearizations do, and the two modes can each be wrong at
        // the other's solution (a two-cycle seen at 0.2 % of the cap). After two changes the
        // pump keeps the limited mode: the flow is the lesser of the two laws (Q = min(Q_reg,
        // Π/Δp)), which are equal at the corner, and the engine is never asked for more
        // than the limiter's torque.
        if s.scratch.pump_flips[k] >= 2 && s.scratch.pump_power_cap[k].is_finite() {
            mode = PumpMode::Limited;
        }
        if mode != s.scratch.pump_mode[k] {
            s.scratch.pump_flips[k] = s.scratch.pump_flips[k].saturating_add(1);
            set_pump(c, s, k, mode, h);
            changed = true;
        }
    }
    let sc = &mut s.scratch;
    for i in 0..nf {
        if sc.floored[i] {
            let row = &sc.k_orig[i * nf..(i + 1) * nf];
            let lhs: f64 = row.iter().zip(&sc.p_star[..nf]).map(|(a, b)| a * b).sum();
            if lhs - sc.r_orig[i] < 0.0 {
                sc.floored[i] = false;
                changed = true;
            }
        } else if sc.p_star[i] < c.fluid.min_pressure {
            sc.floored[i] = true;
            changed = true;
        }
    }
    changed
}

/// Prepares and solves the pressure step at the start-of-step actuator velocities; fills
/// `p_star` and `sens`. Returns false if the active set did not settle.
pub(crate) fn predict(c: &Circuit, s: &mut State, h: f64) -> bool {
    let nf = c.free;
    let fluid = &c.fluid;
    {
        let p = &s.pressure;
        let faults = &s.faults;
        let sc = &mut s.scratch;
        for (i, (n, &pi)) in c.nets[..nf].iter().zip(&p[..nf]).enumerate() {
            sc.compliance[i] = n.volume / fluid.oil_bulk_modulus(pi) + n.wall_compliance;
            sc.displacement_flow[i] = 0.0;
            sc.floored[i] = pi <= fluid.min_pressure;
        }
        for (k, cyl) in c.cylinders.iter().enumerate() {
            let par = &cyl.params;
            let (va, vb) = par.chamber_volumes(sc.x0[k]);
            let u = sc.u0[k];
            for (net, v, q) in [
                (cyl.a, va, -par.area_a() * u),
                (cyl.b, vb, par.area_b() * u),
            ] {
                if net < nf {
                    let b_oil = par
                        .oil_bulk_modulus
                        .unwrap_or_else(|| fluid.oil_bulk_modulus(p[net]));
                    sc.compliance[net] += v / b_oil + v / par.cylinder_bulk_modulus;
                    sc.displacement_flow[net] += q;
                }
            }
        }
        let nc = c.cylinders.len();
        for (m, mot) in c.motors.iter().enumerate() {
            let q = mot.params.displacement * sc.u0[nc + m];
            if mot.a < nf {
                sc.displacement_flow[mot.a] -= q;
            }
            if mot.b < nf {
                sc.displacement_flow[mot.b] += q;
            }
        }
        // The LS signal of each line: the highest loaded work port of its valves, or the
        // vented line (the first valve's tank port) when none is open.
        for (si, sig) in c.signals.iter().enumerate() {
            let mut ls = usize::MAX;
            for &v in &sig.sources {
                let valve = &c.valves[v];
                let port = match valve.params.loaded_port(sc.spool_next[v]) {
                    Some(true) => valve.a,
                    Some(false) => valve.b,
                    None => continue,
                };
                if ls == usize::MAX || p[port] > p[ls] {
                    ls = port;
                }
            }
            if ls == usize::MAX {
                ls = sig.sources.first().map_or(usize::MAX, |&v| c.valves[v].t);
            }
            sc.signal_ls[si] = ls;
        }
        for (l, link) in c.links[..c.variable_links].iter().enumerate() {
            let cv = match link.law {
                LinkLaw::Valve { valve, path } => sc.valve_open[valve][path as usize],
                LinkLaw::Counterbalance { params, pilot } => {
                    params.cv * params.opening(p[link.a], p[pilot])
                }
                _ => 0.0,
            };
            sc.link_cv[l] = cv;
            sc.link_ctrl[l] = match link.law {
                LinkLaw::Valve {
                    valve,
                    path: Path::PA | Path::PB,
                } if c.valves[valve].params.post_compensated => c
                    .valve_signal(valve)
                    .map_or(usize::MAX, |s| sc.signal_ls[s]),
                _ => usize::MAX,
            };
            let dp = p[link.a] - p[link.b];
            let factor = faults.relief_factor[l];
            let open = link.one_way.is_none_or(|crack| dp > crack * factor);
            sc.link_open[l] = open;
            let dp = match sc.link_ctrl[l] {
                usize::MAX => dp,
                d => p[link.a] - p[d],
            };
            let closed_edge = matches!(
                link.law,
                LinkLaw::Valve { .. } | LinkLaw::Counterbalance { .. }
            ) && cv == 0.0;
            let (g, q) = if closed_edge {
                (0.0, 0.0)
            } else {
                linearize(c, &link.law, cv, dp, open, factor)
            };
            sc.link_g[l] = g;
            sc.link_q[l] = q;
        }
    }
    let sensing = c
        .pumps
        .iter()
        .filter(|p| {
            p.params.torque_control.speed_sensing
                && matches!(p.params.drive, super::pump::Drive::Engine { .. })
        })
        .count()
        .max(1) as f64;
    for k in 0..c.pumps.len() {
        let pump = &c.pumps[k];
        let sc = &mut s.scratch;
        // A pump that lost displacement (a malfunction) acts as one turning that much slower.
        sc.pump_speed[k] = pump.params.shaft_speed(s.engine.speed) * s.faults.pump_factor[k];
        let tc = pump.params.torque_control;
        sc.pump_power_cap[k] = match pump.params.drive {
            super::pump::Drive::Engine { .. } if tc.is_active() && c.engine.is_some() => {
                let mut t_lim = tc.torque_limit.unwrap_or(f64::INFINITY);
                if tc.speed_sensing {
                    t_lim = t_lim.min(s.engine.available_torque / sensing);
                }
                t_lim * pump.params.efficiency * s.engine.speed.max(0.0)
            }
            _ => f64::INFINITY,
        };
        match pump.params.control {
            Control::Fixed => {
                sc.pump_ls[k] = usize::MAX;
                sc.pump_mode[k] = PumpMode::Full;
                let mode = pump_mode_at(c, s, k, &s.pressure, 1.0);
                set_pump(c, s, k, mode, h);
            }
            Control::LoadSensing {
                margin,
                max_pressure,
                ..
            } => {
                // The LS signal: the highest loaded work port of the signal's valves, or the
                // vented line (the first valve's tank port) when none is open.
                let p = &s.pressure;
                let ls = pump.signal.map_or(usize::MAX, |sig| sc.signal_ls[sig]);
                let p_ls = if ls == usize::MAX { 0.0 } else { p[ls] };
                if p_ls + margin > max_pressure || ls == usize::MAX {
                    sc.pump_ls[k] = usize::MAX;
                    sc.pump_target[k] = max_pressure.min(p_ls + margin);
                } else {
                    sc.pump_ls[k] = ls;
                    sc.pump_target[k] = margin;
                }
                let eps = desired_displacement(c, s, k, &s.pressure, h);
                s.scratch.pump_mode[k] = PumpMode::Regulating;
                let mode = pump_mode_at(c, s, k, &s.pressure, eps);
                set_pump(c, s, k, mode, h);
            }
        }
    }
    s.scratch.pump_flips.fill(0);
    let mut converged = false;
    for it in 0..MAX_ACTIVE_SET_ITERATIONS {
        assemble(c, s, h);
        solve(c, s);
        s.warnings.pressure_solves += 1;
        if it + 1 == MAX_ACTIVE_SET_ITERATIONS {
            break;
        }
        if !update_active_set(c, s, h) {
            converged = true;
            break;
        }
    }
    s.scratch.predicted = true;
    converged
}

/// The pressures at the actual stroke rates, the cavitation floor, flows and oil
/// counters; commits pressures, spools and displacements. `s.stroke` holds the new strokes.
/// A node pressure the pressure solve cannot continue from (index into the circuit's nets).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PressureFault {
    /// NaN or infinite.
    NonFinite(usize),
    /// Beyond [`RUNAWAY_PRESSURE`].
    Runaway(usize),
}

pub(crate) fn finish(c: &Circuit, s: &mut State, h: f64) -> Result<(), PressureFault> {
    let nf = c.free;
    let na = c.actuators();
    let sc = &mut s.scratch;
    if !sc.predicted {
        return Ok(());
    }
    sc.predicted = false;
    // Stroke-rate change over the prediction: secant of the strokes minus start velocity.
    for k in 0..na {
        sc.small_rhs[k] = (s.stroke[k] - sc.x0[k]) / h - sc.u0[k];
    }
    sc.p_new.copy_from_slice(&sc.p_star);
    // Δp = S Δẋ, as dots of the solution panels' rows with Δẋ laid out like their
    // columns (column 0, the pressures themselves, weighted 0).
    for (k, du) in sc.du_cols.iter_mut().enumerate() {
        *du = [0.0; sparse::BLOCK];
        for (c, x) in du.iter_mut().enumerate() {
            let col = k * sparse::BLOCK + c;
            if (1..=na).contains(&col) {
                *x = sc.small_rhs[col - 1];
            }
        }
    }
    for (panel, du) in sc.sol.chunks_exact(nf.max(1)).zip(&sc.du_cols) {
        for (p, row) in sc.p_new[..nf].iter_mut().zip(panel) {
            *p += row.iter().zip(du).map(|(a, b)| a * b).sum::<f64>();
        }
    }
    for i in 0..nf {
        let p = sc.p_new[i];
        if !p.is_finite() {
            return Err(PressureFault::NonFinite(i));
        }
        if p.abs() > RUNAWAY_PRESSURE {
            return Err(PressureFault::Runaway(i));
        }
    }
    let oil = &mut s.oil;
    // Vapour: floored nodes take what their equation lacks; nodes the correction pushed
    // below the floor are lifted to it.
    let mut void = 0.0;
    for i in 0..nf {
        if sc.floored[i] {
            let row = &sc.k_orig[i * nf..(i + 1) * nf];
            let mut lhs: f64 = row.iter().zip(&sc.p_new[..nf]).map(|(a, b)| a * b).sum();
            lhs -= sc.r_orig[i];
            for k in 0..na {
                let (a, b) = c.actuator_nets(k);
                let (aa, ab) = c.actuator_areas(k);
                if a == i {
                    lhs += aa * sc.small_rhs[k];
                }
                if b == i {
                    lhs -= ab * sc.small_rhs[k];
                }
            }
            void += h * lhs;
            s.net_cavitation[i].floored_steps += 1;
        }
    }
    for i in 0..nf {
        oil.stored += sc.compliance[i] * (sc.p_new[i] - s.pressure[i]);
    }
    // Flows at the solution of the linear system, so that every node balances exactly.
    let nvar = c.variable_links;
    for (l, link) in c.links.iter().enumerate() {
        let d = match sc.link_ctrl.get(l) {
            Some(&d) if d != usize::MAX => d,
            _ => link.b,
        };
        let q = sc.link_g[l] * (sc.p_new[link.a] - sc.p_new[d]) + sc.link_q[l];
        s.link_flow[l] = q;
        let into_tank = h * q * link.tank_sign;
        if l < nvar {
            oil.returned += into_tank;
        } else if link.tank_sign == 0.0 {
            oil.leaked_internal += h * q.abs();
        } else {
            oil.leaked += into_tank;
        }
    }
    let faults = &mut s.faults;
    if faults.burst_tank != usize::MAX {
        let pt = sc.p_new[faults.burst_tank];
        for i in 0..nf {
            if faults.burst_cv[i] > 0.0 {
                let q = faults.burst_g[i] * (sc.p_new[i] - pt);
                faults.burst_flow[i] = q;
                oil.returned += h * q;
            }
        }
    }
    for (k, pump) in c.pumps.iter().enumerate() {
        let ls = sc.pump_ls[k];
        let p_ls = if ls == usize::MAX || sc.pump_mode[k] != PumpMode::Regulating {
            0.0
        } else {
            sc.p_new[ls]
        };
        let q = sc.pump_q0[k] - sc.pump_c[k] * (sc.p_new[pump.outlet] - p_ls);
        s.pump_flow[k] = q;
        if pump.inlet >= nf {
            oil.pumped += h * q;
        }
        if pump.outlet >= nf {
            oil.returned += h * q;
        }
        s.pump_displacement[k] = match sc.pump_mode[k] {
            PumpMode::Full => 1.0,
            PumpMode::Empty => 0.0,
            PumpMode::Regulating | PumpMode::Limited => {
                let dw = pump.params.displacement * sc.pump_speed[k];
                if dw > 0.0 {
                    (q / dw).clamp(0.0, 1.0)
                } else {
                    s.pump_displacement[k]
                }
            }
        };
    }
    for k in 0..na {
        let (a, b) = c.actuator_nets(k);
        let (aa, ab) = c.actuator_areas(k);
        let u = sc.small_rhs[k] + sc.u0[k];
        let (dva, dvb) = (aa * u * h, -ab * u * h);
        oil.displaced += dva + dvb;
        if a >= nf {
            oil.returned -= dva;
        }
        if b >= nf {
            oil.returned -= dvb;
        }
    }
    // Make-up from a tank: the correction is linear on the active set chosen at the
    // start-of-step velocities. A check from a tank that was closed there, but whose line
    // the correction drew below its opening pressure, opens now and holds the line with the
    // other flows into it as solved; its oil is drawn from the tank.
    let floor = c.fluid.min_pressure;
    let mut made_up = false;
    for (l, link) in c.links[..nvar].iter().enumerate() {
        let LinkLaw::Check(check) = link.law else {
            continue;
        };
        let (t, i) = (link.a, link.b);
        if t < nf || i >= nf || sc.link_open[l] || sc.floored[i] {
            continue;
        }
        let c_h = sc.compliance[i] / h;
        let q = check.make_up_flow(
            sc.p_new[t],
            sc.p_new[i],
            c_h,
            floor,
            c.fluid.laminar_pressure,
        );
        if q > 0.0 {
            s.link_flow[l] = q;
            oil.returned += h * q * link.tank_sign;
            oil.stored += h * q;
            sc.p_new[i] += q / c_h;
            made_up = true;
        }
    }
    if made_up {
        s.warnings.make_up_steps += 1;
    }
    for i in 0..nf {
        if !sc.floored[i] && sc.p_new[i] < floor {
            let lift = sc.compliance[i] * (floor - sc.p_new[i]);
            void += lift;
            oil.stored += lift;
            sc.p_new[i] = floor;
            s.net_cavitation[i].lifted_steps += 1;
        }
    }
    if void != 0.0 {
        oil.cavitation += void;
        s.warnings.cavitating_steps += 1;
    }
    s.pressure[..nf].copy_from_slice(&sc.p_new[..nf]);
    s.spool.copy_from_slice(&sc.spool_next);
    Ok(())
}
