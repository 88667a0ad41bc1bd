//! Lumped-fluid hydraulics, the diesel engine and its fuel, coupled to the multibody
//! solver (harvester paper eqs. 16-25 and Figs. 3-5, 12; excavator paper eqs. 11-13 and
//! Table 1).
//!
//! What it owns: the compiled circuit ([`Circuit`], part of the `Model`) and the circuit's
//! state ([`State`], part of `Data`): node pressures, spool positions, pump displacements,
//! engine speed and fuel, actuator strokes and forces, the oil bookkeeping, and every
//! scratch buffer of the step, sized once.
//!
//! One file per component kind: [`volume`] (nodes, hoses, the oil, eqs. 16-18), [`tank`],
//! [`restrictor`] (eq. 19), [`valve`] (4/3 valves, eq. 20, pressure compensation, load
//! sensing), [`relief`], [`check`], [`pump`] (fixed and load-sensing), [`engine`]
//! (governor, BSFC map, fuel), [`cylinder`] (Table 1, eqs. 21-25), [`motor`]; the pressure
//! solve in [`network`]; the coupling to the mechanism is the step's [`crate::step::coupling`].
//!
//! # Stages of the step
//!
//! - [`crate::step::coupling::predict`], between `mbs::forces::apply` and the mass matrix:
//!   (q, v kinematics, pressures, spools, engine speed, input) =>
//!   (spool_next, p*, ∂p/∂ẋ, actuator forces into body_force / dof_force, coupling matrix)
//! - [`crate::step::coupling::couple`], right after `mbs::dynamics::solve`: (vdot, lhs factor, coupling matrix) =>
//!   (vdot with the actuators implicit)
//! - [`crate::step::coupling::finish`], after the end-of-step kinematics and projections:
//!   (new strokes, p*, ∂p/∂ẋ) => (pressures, spools, displacements, flows, oil counters,
//!   engine speed, fuel)
//!
//! # Integration scheme, and why
//!
//! Node pressures are stiff: `Be/V · ∂Q/∂p` is 1e4-1e6 1/s for 0.1-1 L at 1.6 GPa, far
//! beyond what an explicit step of 1 ms can follow, and sub-stepping would need ~1000
//! sub-steps. The pressures therefore take one **linearly implicit Euler step**:
//!
//! `(C/h + G) p_{n+1} = C/h p_n + q + B ẋ_{n+1}`, `C = diag(V_i/Be_i)`,
//!
//! where every flow element enters as `Q = g dp + q` and the actuator chamber flows as
//! `B ẋ`. Restrictors (eq. 19) enter with their **chord** conductance `g = Q(dp_n)/dp_n`,
//! not the tangent: on a √dp law the tangent step is Newton's iteration on √x, which flips
//! sign every step without converging (a node between two orifices would ring at ±dp
//! forever), while with the chord every node relaxes monotonically toward its equilibrium
//! and the steady state is exact. The matrix is then an M-matrix (diagonally dominant), so
//! the update is unconditionally stable and needs no pivoting; the laminar region of eq.
//! (19) keeps `g` finite at `dp = 0`. Elements with a kink (relief and check valves, the
//! compensator's load check, a load-sensing pump at full or zero displacement, a node at the
//! cavitation floor) are settled by an active-set iteration inside the step (usually one
//! solve, at most [`MAX_ACTIVE_SET_ITERATIONS`]), so a relief valve opens in the step its
//! setting is reached instead of letting the pressure overshoot by `Be/V · Q h`. (The active
//! set is chosen at the start-of-step velocities; a make-up check from a tank that the
//! mechanism's step then draws past its cracking pressure opens in [`crate::step::coupling::finish`], see
//! [`check`].) One sparse LU of a ~10 × 10 matrix a step (nodes in minimum-degree order,
//! [`sparse`]) costs far less than sub-stepping.
//!
//! **Coupling to the mechanism.** The same solve gives `p_{n+1} = p* + S (ẋ_{n+1} − ẋ_n)`,
//! so the actuator forces are linear in the new actuator velocities:
//! `F_{n+1} = F* − K_c (ẋ_{n+1} − ẋ_n)`, `K_c = Bᵀ (C/h + G)⁻¹ B` scaled by friction, plus
//! the friction, viscous and end-damper slopes (`h k` for an engaged end spring). The
//! hydraulic stiffness the mechanism feels, `Be A²/V` (~1e8-1e9 N/m), becomes a damping
//! matrix `≈ h Be A²/V` on the new velocities, which [`crate::step::coupling::couple`] folds into eq. (10)'s
//! solve with the Woodbury identity on the factor the dynamics stage already has: `z̈`
//! is exactly the solution of `(A + h Jᵀ K_c J) z̈ = rhs`. Explicit coupling (forces from
//! `p_n`) is symplectic Euler on the mass-on-oil-spring and stable only for `ω h < 2`,
//! `ω² = Be A² (1/V_A + 1/V_B)/m`. With the excavator-sized masses of
//! `benches/models/excavator_hydraulic` the oil springs stay at `ω h` ≤ 0.04 (boom), 0.07
//! (arm), 0.19 (bucket) and 0.03 (slew) at 1 ms over a work cycle
//! (`tests/hydraulics/excavator.rs` reports them from [`State::actuator_stiffness`] and
//! [`State::actuator_mass`]), and that machine runs with the correction switched off too.
//! What the explicit coupling cannot take is a light body, a small dead volume at the end
//! of stroke, an end damper (8.2e7 N/m on 10 kg is `ω h` = 2.9) or the friction near zero
//! velocity (a damper of `|F_p| (1 − η)/v_s`, ~1e6-1e7 N·s/m): the 10 kg rig of the
//! stiffness test (`ω h` ≈ 1, end stops hit every second) reaches ~240 MPa and ~100 m/s
//! with it and stays at the relief pressure and ~1.4 m/s with the implicit coupling, which
//! is stable for any of them. Its price is numerical damping of the oil-spring mode,
//! damping ratio ≈ `ω h / 2` (0.03 at 10 Hz) and a frequency error ≈ `(ω h)²/3` (0.1 % at
//! 10 Hz), both far below the damping real circuits have. After the mechanical step
//! [`crate::step::coupling::finish`] takes the actuator velocity as the stroke change over the step, so the
//! chamber volumes and the flows that fill them agree exactly, and the oil counters balance
//! to round-off.
//!
//! Spools advance by the exact solution of eq. (20) for the held command; the engine speed
//! and the load-sensing displacement are linearly implicit like the pressures. The step
//! allocates nothing. The scheme requires the semi-implicit Euler integrator (the loader
//! rejects hydraulics with RK4).

pub mod check;
pub mod counterbalance;
pub mod cylinder;
pub mod engine;
pub mod fault;
pub mod interp;
pub mod motor;
pub mod network;
pub mod pump;
pub mod relief;
pub mod restrictor;
pub mod sparse;
pub mod tank;
pub mod valve;
pub mod volume;

use nalgebra::Vector3;

pub use cylinder::{Cylinder, Linearized};
pub use engine::{Engine, EngineState};
pub use fault::{Malfunction, MalfunctionError, Malfunctions};
pub use motor::Motor;
pub use pump::Pump;
pub use tank::Tank;
pub use valve::Valve;
pub use volume::{Fluid, OilModel, Volume};

/// Active-set iterations of the pressure solve before the step takes the last solution
/// (and counts [`HydraulicWarnings::active_set_not_converged`]).
pub const MAX_ACTIVE_SET_ITERATIONS: usize = 6;

/// A pressure beyond this (Pa) is a numerical blow-up, not a machine.
pub const RUNAWAY_PRESSURE: f64 = 1e10;

/// A node of the circuit: the oil joined by connections.
#[derive(Debug, Clone, PartialEq)]
pub struct Net {
    /// The ports and volumes in it, e.g. `valve_boom.A + boom_line_a + boom_cyl_l.A`.
    pub name: String,
    /// Fixed volume: volumes, hoses and motor ports (cylinder chambers come on top), m³.
    pub volume: f64,
    /// `Σ V_k / B_k` of the walls, m³/Pa.
    pub wall_compliance: f64,
    /// Pressure at reset, Pa.
    pub initial_pressure: f64,
    /// `Some(p)`: a tank at constant pressure `p`.
    pub tank: Option<f64>,
}

/// How a two-terminal flow element passes oil.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LinkLaw {
    /// A metering edge of valve `valve`.
    Valve {
        valve: usize,
        path: valve::Path,
    },
    Orifice(restrictor::Orifice),
    Relief(relief::Params),
    Check(check::Params),
    /// A counterbalance valve from its load port (`a`) to its valve port (`b`), opened by
    /// the pressure of net `pilot`.
    Counterbalance {
        params: counterbalance::Params,
        pilot: usize,
    },
    /// Laminar leakage, m³/(s·Pa). Into a tank it counts as leaked oil.
    Leak {
        coefficient: f64,
    },
}

/// A two-terminal flow element; positive flow runs from `a` to `b`.
#[derive(Debug, Clone, PartialEq)]
pub struct Link {
    /// `relief`, `valve_boom.PA`, `boom_cyl_l.leak`, ...
    pub name: String,
    pub a: usize,
    pub b: usize,
    pub law: LinkLaw,
    /// `Some(dp)` for elements that pass flow only above a cracking pressure difference
    /// (relief and check valves, a compensator's load check): part of the active set.
    pub one_way: Option<f64>,
    /// +1 if only `b` is a tank, −1 if only `a` is: the flow into tanks is
    /// `tank_sign · Q`. Set by [`Circuit::finalize`].
    pub tank_sign: f64,
}

impl Link {
    /// A link; `valves` are needed to know whether a valve edge is compensated.
    pub fn new(name: String, a: usize, b: usize, law: LinkLaw, valves: &[Valve]) -> Link {
        let one_way = match law {
            LinkLaw::Relief(r) => Some(r.setting),
            LinkLaw::Check(c) => Some(c.cracking_pressure),
            LinkLaw::Counterbalance { .. } => Some(0.0),
            LinkLaw::Valve { valve, path } => {
                let v = &valves[valve].params;
                let meter_in = matches!(path, valve::Path::PA | valve::Path::PB);
                (meter_in && v.compensator_margin.is_some()).then_some(0.0)
            }
            _ => None,
        };
        Link {
            name,
            a,
            b,
            law,
            one_way,
            tank_sign: 0.0,
        }
    }
}

/// An LS signal line: the highest load pressure of its valves.
#[derive(Debug, Clone, PartialEq)]
pub struct Signal {
    pub name: String,
    /// Valves reporting on it.
    pub sources: Vec<usize>,
}

/// A named element of the circuit, for look-ups by name.
#[derive(Debug, Clone, PartialEq)]
pub struct Element {
    pub name: String,
    pub kind: &'static str,
    /// Index into the list of its kind (`links` for orifices, reliefs and checks).
    pub index: usize,
}

/// The compiled circuit: parameters in flat arrays, nodes resolved to indices. Nets
/// `0..free` have a pressure to solve for; nets `free..` are tanks.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Circuit {
    pub fluid: Fluid,
    pub nets: Vec<Net>,
    pub free: usize,
    pub volumes: Vec<(Volume, usize)>,
    pub tanks: Vec<(Tank, usize)>,
    pub signals: Vec<Signal>,
    pub valves: Vec<Valve>,
    pub links: Vec<Link>,
    pub pumps: Vec<Pump>,
    pub cylinders: Vec<Cylinder>,
    pub motors: Vec<Motor>,
    pub engine: Option<Engine>,
    pub elements: Vec<Element>,
    /// `element.port` (or a node element's name) and the net it is in.
    pub ports: Vec<(String, usize)>,
    /// Factor pattern of the pressure system (see [`sparse`]).
    pub pattern: sparse::Pattern,
    /// The lowest degree of freedom any actuator's velocity depends on: the actuator rows of
    /// the coupling are zero before it.
    pub first_dof: usize,
    /// Links `0..variable_links` are re-linearized every step; the rest (laminar leakage,
    /// constant conductance) are stamped once into `base_k` and `base_r`.
    pub variable_links: usize,
    /// The constant part of the pressure system, `free × free`, and of its right-hand side
    /// (leakage to tanks at their constant pressure).
    pub base_k: Vec<f64>,
    pub base_r: Vec<f64>,
}

impl Circuit {
    /// Renumbers the free nets into a minimum-degree elimination order and finds the
    /// factor pattern of the pressure system. Called once by the loader.
    pub fn finalize(&mut self) {
        let nf = self.free;
        let mut edges = Vec::new();
        let mut edge = |a: usize, b: usize| {
            if a < nf && b < nf && a != b {
                edges.push((a, b));
            }
        };
        for l in &self.links {
            edge(l.a, l.b);
        }
        for p in &self.pumps {
            edge(p.inlet, p.outlet);
            if let Some(s) = p.signal {
                for &v in &self.signals[s].sources {
                    let v = &self.valves[v];
                    for n in [v.a, v.b, v.t] {
                        edge(p.outlet, n);
                        edge(p.inlet, n);
                    }
                }
            }
        }
        // A post-compensated meter-in edge couples its ports to any loaded port of its signal.
        for (vi, v) in self.valves.iter().enumerate() {
            if !v.params.post_compensated {
                continue;
            }
            let Some(s) = self.signals.iter().position(|s| s.sources.contains(&vi)) else {
                continue;
            };
            for &o in &self.signals[s].sources {
                let o = &self.valves[o];
                for n in [o.a, o.b, o.t] {
                    for m in [v.p, v.a, v.b] {
                        edge(m, n);
                    }
                }
            }
        }
        let order = sparse::minimum_degree_order(nf, &edges);
        let mut new = vec![0; self.nets.len()];
        for (k, &v) in order.iter().enumerate() {
            new[v] = k;
        }
        for (i, n) in new.iter_mut().enumerate().skip(nf) {
            *n = i;
        }
        let mut nets = self.nets.clone();
        for (old, net) in self.nets.drain(..).enumerate() {
            nets[new[old]] = net;
        }
        self.nets = nets;
        let map = |x: &mut usize| *x = new[*x];
        self.volumes.iter_mut().for_each(|(_, n)| map(n));
        self.tanks.iter_mut().for_each(|(_, n)| map(n));
        self.ports.iter_mut().for_each(|(_, n)| map(n));
        for v in &mut self.valves {
            for x in [&mut v.p, &mut v.t, &mut v.a, &mut v.b] {
                map(x);
            }
        }
        for l in &mut self.links {
            map(&mut l.a);
            map(&mut l.b);
            if let LinkLaw::Counterbalance { pilot, .. } = &mut l.law {
                map(pilot);
            }
        }
        for p in &mut self.pumps {
            map(&mut p.inlet);
            map(&mut p.outlet);
        }
        for c in &mut self.cylinders {
            map(&mut c.a);
            map(&mut c.b);
        }
        for m in &mut self.motors {
            map(&mut m.a);
            map(&mut m.b);
        }
        let renamed: Vec<(usize, usize)> = edges.iter().map(|&(a, b)| (new[a], new[b])).collect();
        self.pattern = sparse::Pattern::new(nf, &renamed);
        // Constant-conductance links last, stamped once.
        let (variable, constant): (Vec<Link>, Vec<Link>) = self
            .links
            .drain(..)
            .partition(|l| !matches!(l.law, LinkLaw::Leak { .. }));
        self.variable_links = variable.len();
        self.links = variable;
        self.links.extend(constant);
        for e in &mut self.elements {
            if matches!(e.kind, "orifice" | "relief" | "check" | "counterbalance")
                && let Some(i) = self.links.iter().position(|l| l.name == e.name)
            {
                e.index = i;
            }
        }
        for l in &mut self.links {
            l.tank_sign = (l.b >= nf) as u8 as f64 - (l.a >= nf) as u8 as f64;
        }
        self.base_k = vec![0.0; nf * nf];
        self.base_r = vec![0.0; nf];
        let tank_p = |i: usize, nets: &[Net]| nets[i].tank.unwrap_or(0.0);
        for l in &self.links[self.variable_links..] {
            let LinkLaw::Leak { coefficient: g } = l.law else {
                continue;
            };
            let (a, b) = (l.a, l.b);
            for (row, col, coef) in [(a, a, g), (a, b, -g), (b, a, -g), (b, b, g)] {
                if row >= nf {
                    continue;
                }
                if col < nf {
                    self.base_k[row * nf + col] += coef;
                } else {
                    self.base_r[row] -= coef * tank_p(col, &self.nets);
                }
            }
        }
    }

    /// Finds the degrees of freedom each cylinder's stroke depends on, given each body's
    /// parent and its joint's first dof and dof count (bodies in topological order).
    pub fn resolve_paths(&mut self, parent: &[usize], dofs: &[(usize, usize)]) {
        let path = |mut x: usize| {
            let mut p = vec![x];
            while x != 0 {
                x = parent[x];
                p.push(x);
            }
            p
        };
        let mut first = usize::MAX;
        for c in &mut self.cylinders {
            let (pa, pb) = (path(c.body_a), path(c.body_b));
            let common = pb.iter().copied().find(|x| pa.contains(x)).unwrap_or(0);
            let below = |p: &[usize]| -> Vec<usize> {
                p.iter()
                    .take_while(|&&x| x != common)
                    .flat_map(|&x| dofs[x].0..dofs[x].0 + dofs[x].1)
                    .collect()
            };
            c.dofs_a = below(&pa);
            c.dofs_b = below(&pb);
            for &d in c.dofs_a.iter().chain(&c.dofs_b) {
                first = first.min(d);
            }
        }
        for m in &self.motors {
            first = first.min(m.dof);
        }
        self.first_dof = if first == usize::MAX { 0 } else { first };
    }

    /// No hydraulic element at all: the stages are skipped.
    pub fn is_empty(&self) -> bool {
        self.nets.is_empty() && self.engine.is_none()
    }

    /// Actuators: cylinders, then motors.
    pub fn actuators(&self) -> usize {
        self.cylinders.len() + self.motors.len()
    }

    /// The net of a port (`valve_boom.A`) or of a node element (`boom_line_a`).
    pub fn net(&self, port: &str) -> Option<usize> {
        self.ports.iter().find(|(n, _)| n == port).map(|(_, i)| *i)
    }

    /// An element's kind and index by name.
    pub fn element(&self, name: &str) -> Option<&Element> {
        self.elements.iter().find(|e| e.name == name)
    }

    /// Index of a cylinder by name (also its actuator index).
    pub fn cylinder(&self, name: &str) -> Option<usize> {
        self.cylinders.iter().position(|c| c.name == name)
    }

    /// Actuator index of a motor by name.
    pub fn motor(&self, name: &str) -> Option<usize> {
        self.motors
            .iter()
            .position(|c| c.name == name)
            .map(|i| i + self.cylinders.len())
    }

    pub fn pump(&self, name: &str) -> Option<usize> {
        self.pumps.iter().position(|c| c.name == name)
    }

    /// The signal line valve `v` reports on.
    pub fn valve_signal(&self, v: usize) -> Option<usize> {
        self.signals.iter().position(|s| s.sources.contains(&v))
    }

    pub fn valve(&self, name: &str) -> Option<usize> {
        self.valves.iter().position(|c| c.name == name)
    }

    /// Index into `links` of a named link (`relief`, `valve_boom.PA`).
    pub fn link(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|c| c.name == name)
    }

    /// Actuator areas `(a_A, a_B)`: piston and annulus areas (m²) of a cylinder, the
    /// displacement (m³/rad) twice for a motor.
    pub fn actuator_areas(&self, k: usize) -> (f64, f64) {
        match self.cylinders.get(k) {
            Some(c) => (c.params.area_a(), c.params.area_b()),
            None => {
                let d = self.motors[k - self.cylinders.len()].params.displacement;
                (d, d)
            }
        }
    }

    /// Nodes `(A, B)` of actuator `k`.
    pub fn actuator_nets(&self, k: usize) -> (usize, usize) {
        match self.cylinders.get(k) {
            Some(c) => (c.a, c.b),
            None => {
                let m = &self.motors[k - self.cylinders.len()];
                (m.a, m.b)
            }
        }
    }
}

/// Oil volumes since reset, m³. With no cavitation,
/// `pumped = returned + leaked + stored + displaced` holds to round-off
/// ([`OilBalance::residual`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OilBalance {
    /// Drawn from tanks by pumps.
    pub pumped: f64,
    /// Into tanks through valves, reliefs, checks, orifices and vented chambers.
    pub returned: f64,
    /// Into tanks through leakage paths (pump case leakage to a tank inlet).
    pub leaked: f64,
    /// Held by compression: `Σ V Δp / Be`.
    pub stored: f64,
    /// Taken up by actuator chambers: `Σ ΔV_chamber`.
    pub displaced: f64,
    /// Vapour volume made where a node reached the cavitation floor.
    pub cavitation: f64,
    /// Moved between chambers by internal leakage (cylinders, motors; not a loss).
    pub leaked_internal: f64,
}

impl OilBalance {
    /// `pumped + cavitation − returned − leaked − stored − displaced`, m³.
    pub fn residual(&self) -> f64 {
        self.pumped + self.cavitation - self.returned - self.leaked - self.stored - self.displaced
    }
}

/// Counted hydraulic warnings.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct HydraulicWarnings {
    /// Steps whose active set had not settled after [`MAX_ACTIVE_SET_ITERATIONS`].
    pub active_set_not_converged: u64,
    /// Steps in which some node sat at the cavitation floor.
    pub cavitating_steps: u64,
    /// Pressure solves done by the active-set iterations (one per step when no element
    /// changes branch): a statistic, not a warning.
    pub pressure_solves: u64,
    /// Steps in which a make-up check from a tank, closed in the active set, opened after
    /// the mechanism's step to hold its line (see [`check`]): a statistic, not a warning.
    pub make_up_steps: u64,
}

/// Where and how one net cavitated: steps counted in [`HydraulicWarnings::cavitating_steps`]
/// broken down by net, to find the line that lacks oil.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct NetCavitation {
    /// Steps in which the pressure solve's active set held the net at the floor.
    pub floored_steps: u64,
    /// Steps in which the stroke-rate correction after the mechanism's step drew the net
    /// below the floor and it was lifted to it: it has no make-up check from a tank, or the
    /// demand exceeded what the check passes at the floor.
    pub lifted_steps: u64,
}

/// Operating mode of a pump in the pressure solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub(crate) enum PumpMode {
    /// Fixed displacement, or a load-sensing pump at `ε = 1`.
    #[default]
    Full,
    /// A load-sensing pump at `ε = 0`.
    Empty,
    /// A load-sensing pump regulating.
    Regulating,
    /// Held by its torque limiter on the power hyperbola (see [`pump::TorqueControl`]).
    Limited,
}

/// Scratch of the step, sized once.
#[derive(Debug, Clone, Default)]
pub(crate) struct Scratch {
    pub spool_next: Vec<f64>,
    /// `Cv · U` of each valve's paths at `spool_next` (see [`valve::Params::openings`]).
    pub valve_open: Vec<[f64; 5]>,
    /// `C_i = V_i / Be_i` of the free nodes.
    pub compliance: Vec<f64>,
    /// The pressure system (factored after a solve), row-major `free × free`.
    pub k: Vec<f64>,
    pub r: Vec<f64>,
    /// The system as assembled, before the floor rows replace equations.
    pub k_orig: Vec<f64>,
    pub r_orig: Vec<f64>,
    /// Chamber flows at the start-of-step velocities, per free node.
    pub displacement_flow: Vec<f64>,
    /// Predicted pressures of every net.
    pub p_star: Vec<f64>,
    /// The pressure solve's columns, a block-major panel (see [`sparse::Block`]) of `free`
    /// rows: column 0 the pressures `p*`, column `1 + k` the sensitivities `∂p_i/∂ẋ_k`.
    pub sol: Vec<sparse::Block>,
    /// The stroke-rate changes laid out like `sol`'s columns, one block per panel.
    pub du_cols: Vec<sparse::Block>,
    pub floored: Vec<bool>,
    pub link_cv: Vec<f64>,
    pub link_g: Vec<f64>,
    pub link_q: Vec<f64>,
    pub link_open: Vec<bool>,
    /// The net whose pressure drives a post-compensated meter-in edge instead of its own
    /// downstream port (the LS net of its signal; `usize::MAX`: none).
    pub link_ctrl: Vec<usize>,
    /// Per signal line, the net of the highest loaded work port at the start of the step
    /// (the vented line when no section is open; `usize::MAX`: none).
    pub signal_ls: Vec<usize>,
    pub pump_mode: Vec<PumpMode>,
    /// Mode changes of each pump within this step's active-set iterations (see
    /// `network::update_active_set`: after two the pump stays torque-limited).
    pub pump_flips: Vec<u8>,
    /// Pump flow `q0 − c p_out + c p_ls` as linearized.
    pub pump_q0: Vec<f64>,
    pub pump_c: Vec<f64>,
    /// The net whose pressure is the LS signal (`usize::MAX`: none).
    pub pump_ls: Vec<usize>,
    pub pump_target: Vec<f64>,
    pub pump_speed: Vec<f64>,
    /// The torque limiter's hydraulic power limit `Π` of each pump, W (infinite: none).
    pub pump_power_cap: Vec<f64>,
    /// Actuators at the start of the step: stroke, velocity, line direction, pins.
    pub x0: Vec<f64>,
    pub u0: Vec<f64>,
    pub line: Vec<Vector3<f64>>,
    pub pin_a: Vec<Vector3<f64>>,
    pub pin_b: Vec<Vector3<f64>>,
    pub lin: Vec<Linearized>,
    /// `K_c`, actuator × actuator, row-major.
    pub coupling: Vec<f64>,
    /// Actuator velocity rows `J`, actuator × nv.
    pub jac: Vec<f64>,
    /// `Z = L⁻¹ Jᵀ` (L the Cholesky factor of eq. 10's leading matrix), a block-major
    /// panel of `nv` rows, one column per actuator.
    pub y: Vec<sparse::Block>,
    /// `J A⁻¹ Jᵀ`, actuator × actuator.
    pub gram: Vec<f64>,
    /// The velocity correction, nv.
    pub corr: Vec<f64>,
    /// Reciprocal diagonal of the Cholesky factor, nv.
    pub inv_diag: Vec<f64>,
    /// Reciprocal pivots of the pressure system's LU factor, free.
    pub inv_pivot: Vec<f64>,
    pub small: Vec<f64>,
    pub small_rhs: Vec<f64>,
    /// Actuator velocities the mechanism's step predicts.
    pub u_pred: Vec<f64>,
    /// Pressures at the end of the step, before they are committed.
    pub p_new: Vec<f64>,
    /// `p_star` and `sens` are valid for this step.
    pub predicted: bool,
}

/// The circuit's part of `Data`.
#[derive(Debug, Clone, Default)]
pub struct State {
    /// Pressure of every net (tanks at their constant pressure), Pa.
    pub pressure: Vec<f64>,
    /// Spool positions `U` in [−1, 1].
    pub spool: Vec<f64>,
    /// Pump displacement fractions `ε`.
    pub pump_displacement: Vec<f64>,
    /// Pump outlet flows of the last step, m³/s.
    pub pump_flow: Vec<f64>,
    /// Link flows of the last step (from `a` to `b`), m³/s.
    pub link_flow: Vec<f64>,
    /// Actuator strokes (m; motors: shaft angle, rad), rates (m/s, rad/s) and forces (N;
    /// motors: shaft torque, N·m), cylinders then motors.
    pub stroke: Vec<f64>,
    pub stroke_rate: Vec<f64>,
    pub force: Vec<f64>,
    /// Per actuator, from the last step's coupling: the oil-spring stiffness
    /// `≈ Σ Be A²/V` it feels (N/m; motors N·m/rad at the shaft) and the effective mass of
    /// the mechanism along it, `1 / (J A⁻¹ Jᵀ)` (kg; motors kg·m²). Their ratio is the
    /// square of the oil-spring frequency `ω` that the explicit coupling would need
    /// `ω h < 2` for (see the module doc).
    pub actuator_stiffness: Vec<f64>,
    pub actuator_mass: Vec<f64>,
    pub engine: EngineState,
    pub oil: OilBalance,
    pub warnings: HydraulicWarnings,
    /// Per net (free nets first, as [`Circuit::nets`]; tanks stay zero): the cavitating
    /// steps of [`HydraulicWarnings::cavitating_steps`] it took part in, since reset.
    pub net_cavitation: Vec<NetCavitation>,
    /// Malfunctions in force ([`fault`]); cleared by [`State::reset`].
    pub faults: Malfunctions,
    pub(crate) scratch: Scratch,
}

impl State {
    /// `ω h` of actuator `k`'s oil spring on the mechanism at the last step.
    pub fn oil_spring_omega_h(&self, k: usize, h: f64) -> f64 {
        (self.actuator_stiffness[k] / self.actuator_mass[k]).sqrt() * h
    }

    /// Buffers sized for `model`, at the circuit's initial state.
    /// `nv`: the mechanism's degrees of freedom (the coupling's Jacobian rows).
    pub fn new(c: &Circuit, nv: usize) -> State {
        let (nn, nf, nl, np, na) = (
            c.nets.len(),
            c.free,
            c.links.len(),
            c.pumps.len(),
            c.actuators(),
        );
        let nc = c.cylinders.len();
        let scratch = Scratch {
            spool_next: vec![0.0; c.valves.len()],
            valve_open: vec![[0.0; 5]; c.valves.len()],
            compliance: vec![0.0; nf],
            k: vec![0.0; nf * nf],
            r: vec![0.0; nf],
            k_orig: vec![0.0; nf * nf],
            r_orig: vec![0.0; nf],
            displacement_flow: vec![0.0; nf],
            p_star: vec![0.0; nn],
            sol: vec![[0.0; sparse::BLOCK]; sparse::blocks(na + 1) * nf],
            du_cols: vec![[0.0; sparse::BLOCK]; sparse::blocks(na + 1)],
            floored: vec![false; nf],
            link_cv: vec![0.0; nl],
            link_g: c
                .links
                .iter()
                .map(|l| match l.law {
                    LinkLaw::Leak { coefficient } => coefficient,
                    _ => 0.0,
                })
                .collect(),
            link_q: vec![0.0; nl],
            link_open: vec![false; nl],
            link_ctrl: vec![usize::MAX; nl],
            signal_ls: vec![usize::MAX; c.signals.len()],
            pump_mode: vec![PumpMode::Full; np],
            pump_flips: vec![0; np],
            pump_q0: vec![0.0; np],
            pump_c: vec![0.0; np],
            pump_ls: vec![usize::MAX; np],
            pump_target: vec![0.0; np],
            pump_speed: vec![0.0; np],
            pump_power_cap: vec![f64::INFINITY; np],
            x0: vec![0.0; na],
            u0: vec![0.0; na],
            line: vec![Vector3::zeros(); nc],
            pin_a: vec![Vector3::zeros(); nc],
            pin_b: vec![Vector3::zeros(); nc],
            lin: vec![Linearized::default(); na],
            coupling: vec![0.0; na * na],
            jac: vec![0.0; na * nv],
            y: vec![[0.0; sparse::BLOCK]; sparse::blocks(na) * nv],
            gram: vec![0.0; na * na],
            corr: vec![0.0; nv],
            inv_diag: vec![0.0; nv],
            inv_pivot: vec![0.0; nf],
            small: vec![0.0; na * na],
            small_rhs: vec![0.0; na],
            u_pred: vec![0.0; na],
            p_new: vec![0.0; nn],
            predicted: false,
        };
        let mut s = State {
            pressure: vec![0.0; nn],
            spool: vec![0.0; c.valves.len()],
            pump_displacement: vec![0.0; np],
            pump_flow: vec![0.0; np],
            link_flow: vec![0.0; nl],
            stroke: vec![0.0; na],
            stroke_rate: vec![0.0; na],
            force: vec![0.0; na],
            actuator_stiffness: vec![0.0; na],
            actuator_mass: vec![0.0; na],
            engine: EngineState::default(),
            oil: OilBalance::default(),
            warnings: HydraulicWarnings::default(),
            net_cavitation: vec![NetCavitation::default(); nn],
            faults: Malfunctions::new(c),
            scratch,
        };
        s.reset(c);
        s
    }

    /// Back to the initial state of the circuit (strokes are refreshed by [`crate::step::coupling::reset`]).
    pub fn reset(&mut self, c: &Circuit) {
        for (p, n) in self.pressure.iter_mut().zip(&c.nets) {
            *p = n.tank.unwrap_or(n.initial_pressure);
        }
        self.spool.fill(0.0);
        for (e, p) in self.pump_displacement.iter_mut().zip(&c.pumps) {
            *e = match p.params.control {
                pump::Control::Fixed => 1.0,
                pump::Control::LoadSensing { .. } => 0.0,
            };
        }
        self.pump_flow.fill(0.0);
        self.link_flow.fill(0.0);
        self.stroke_rate.fill(0.0);
        self.force.fill(0.0);
        self.engine = c
            .engine
            .as_ref()
            .map_or_else(EngineState::default, Engine::initial_state);
        self.oil = OilBalance::default();
        self.warnings = HydraulicWarnings::default();
        self.net_cavitation.fill(NetCavitation::default());
        self.faults.clear_all();
        self.scratch.predicted = false;
    }

    /// Pressure of the net of a port, by name.
    pub fn pressure_at(&self, c: &Circuit, port: &str) -> Option<f64> {
        c.net(port).map(|i| self.pressure[i])
    }
}
