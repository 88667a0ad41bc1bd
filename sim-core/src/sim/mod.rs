//! The `step` that couples the subsystems, and the mutable [`Data`] it works on.
//!
//! `step(&Model, &mut Data, &Command)` is a pipeline of named stages, each of which says in
//! its module what it reads and writes:
//!
//! 1. command check: (Command) => (input, warnings)
//! 2. [`mbs::forces`]: applied forces; [`hydraulics::predict`]: the pressure step and the
//!    actuator forces
//! 3. [`mbs::mass_matrix`], [`mbs::bias_forces`], [`mbs::constraints`]
//! 4. [`mbs::dynamics`]: eq. (10) => joint accelerations; [`hydraulics::couple`]: the
//!    actuator forces made implicit in the new velocities
//! 5. integration (semi-implicit Euler, below)
//! 6. [`mbs::kinematics`] and [`mbs::projection`] at the new state, diagnostics;
//!    [`hydraulics::finish`]: pressures, flows, oil counters, engine and fuel
//!
//! # Integration scheme
//!
//! Semi-implicit (symplectic) Euler: `ż ← ż + h z̈(z, ż)`, then `z ← z ⊕ h ż` with the new
//! velocity, one dynamics evaluation a step. For the mechanical part it keeps the energy
//! error bounded (no secular drift on conservative systems, see the validation tests) at the
//! cost of one evaluation, where RK4 needs four. Loop stiffness does not limit the step:
//! eq. (10) puts α in the leading matrix, and the projections remove the residual drift. The
//! stiff hydraulic pressures and penalty contacts of later stages get their own treatment
//! (a linearized implicit pressure update) inside their stages, so this scheme stays the
//! mechanical integrator; it sits behind [`crate::model::IntegratorKind`] so another can be
//! added.
//!
//! # No allocation, no lock, no syscall
//!
//! `Data` is sized from the `Model` at creation. `step` only indexes into it.

use crate::contact::{self, ContactData};
use crate::hydraulics;
use crate::mbs::{self, spatial::Force, spatial::Inertia, spatial::Motion};
use crate::model::{IntegratorKind, Model};
use nalgebra::{Matrix3, Vector3};

/// Number of command channels (valve spools, joystick axes mapped to functions).
pub const MAX_CHANNELS: usize = 16;

/// Operator input for one step. Channels are normalized to [-1, 1].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    pub channels: [f64; MAX_CHANNELS],
    /// Engine throttle, [0, 1].
    pub throttle: f64,
}

impl Default for Command {
    fn default() -> Self {
        Command {
            channels: [0.0; MAX_CHANNELS],
            throttle: 0.0,
        }
    }
}

/// Counted warnings: nothing here stops the solver except a fault.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Warnings {
    /// Command values that were NaN or infinite (replaced by neutral).
    pub command_nonfinite: u64,
    /// Command values outside their range (clamped).
    pub command_clamped: u64,
    /// Steps whose position projection stopped at the iteration limit above tolerance.
    pub projection_not_converged: u64,
    /// Steps refused because the state is faulted.
    pub steps_while_faulted: u64,
    /// The initial configuration could not be assembled to the projection tolerance.
    pub assembly_not_converged: u64,
}

/// What made the state faulted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FaultKind {
    /// A joint position became NaN or infinite (index into `q`).
    NonFinitePosition(usize),
    /// A joint velocity became NaN or infinite (index into `v`).
    NonFiniteVelocity(usize),
    /// A joint acceleration became NaN or infinite (index into `v`).
    NonFiniteAcceleration(usize),
    /// The leading matrix of eq. (10) lost positive definiteness at this pivot.
    SingularSystem(usize),
    /// A joint velocity beyond [`RUNAWAY_SPEED`]: a numerical blow-up in progress.
    Runaway(usize),
    /// A hydraulic node pressure became NaN or infinite (index into the circuit's nets).
    NonFinitePressure(usize),
    /// A hydraulic node pressure beyond [`hydraulics::RUNAWAY_PRESSURE`].
    PressureRunaway(usize),
}

/// No machine joint turns or slides this fast (rad/s or m/s); beyond it the state is a
/// numerical blow-up and is faulted before it reaches any consumer.
pub const RUNAWAY_SPEED: f64 = 1e4;

/// A fault: the state stays at the last finite values and `step` does nothing until reset.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fault {
    pub time: f64,
    pub kind: FaultKind,
}

/// Every piece of mutable state and scratch, sized from the `Model` once.
#[derive(Debug, Clone)]
pub struct Data {
    /// Simulation time, s.
    pub time: f64,
    pub(crate) q: Vec<f64>,
    pub(crate) v: Vec<f64>,
    /// Joint accelerations of the last step.
    pub vdot: Vec<f64>,
    /// The command as accepted (after clamping).
    pub input: Command,

    pub body_rot: Vec<Matrix3<f64>>,
    pub body_pos: Vec<Vector3<f64>>,
    pub com_world: Vec<Vector3<f64>>,
    pub body_inertia: Vec<Inertia>,
    pub body_twist: Vec<Motion>,
    pub body_bias: Vec<Motion>,
    pub dof_axis: Vec<Motion>,
    /// Applied wrench per body (about the world origin), rebuilt every step.
    pub body_force: Vec<mbs::spatial::Force>,
    /// Applied generalized force per degree of freedom, rebuilt every step.
    pub dof_force: Vec<f64>,
    pub composite: Vec<Inertia>,
    pub wrench_acc: Vec<mbs::spatial::Force>,
    /// `M*`, row-major, lower triangle.
    pub mass_matrix: Vec<f64>,
    /// `Q*`.
    pub bias_force: Vec<f64>,
    /// Leading matrix of eq. (10), factored.
    pub lhs: Vec<f64>,
    pub rhs: Vec<f64>,
    pub phi: Vec<f64>,
    pub phi_dot: Vec<f64>,
    /// `Φz`, row-major `nc × nv`.
    pub phi_z: Vec<f64>,
    pub gamma: Vec<f64>,
    pub(crate) scratch: Vec<f64>,
    pub(crate) row_scratch: Vec<f64>,
    rk_acc: Vec<f64>,
    rk_vel: Vec<f64>,
    q_prev: Vec<f64>,
    v_prev: Vec<f64>,
    /// `lhs` holds the factor of eq. (10)'s leading matrix at the current positions.
    factor_fresh: bool,

    pub kinetic_energy: f64,
    pub potential_energy: f64,
    /// Largest loop-closure error of a length-type equation, m.
    pub loop_violation_length: f64,
    /// Largest loop-closure error of an orientation equation (dimensionless, ≈ rad).
    pub loop_violation_angle: f64,
    pub warnings: Warnings,
    pub fault: Option<Fault>,
    pub steps: u64,
    /// The hydraulic circuit's state: pressures, spools, engine, fuel, oil counters.
    pub hydraulics: hydraulics::State,
    /// Contact, tire and soil state ([`crate::contact`]).
    pub contact: ContactData,
    /// The contact stage's wrenches for this step, about the world origin, per body.
    pub contact_force: Vec<Force>,
    /// Resistance taken off the soil force this step so that it does not push the bucket
    /// back (see [`limit_soil`]), N.
    pub soil_draft_relief: f64,
    soil_jac: Vec<f64>,
    soil_y: Vec<f64>,
}

impl Data {
    /// Fresh data at the model's initial state, with loops assembled.
    pub fn new(model: &Model) -> Data {
        let mut d = Data::unassembled(model);
        d.reset(model);
        d
    }

    /// Buffers at the initial coordinates, loops not yet closed (used while compiling).
    pub(crate) fn unassembled(model: &Model) -> Data {
        let nb = model.bodies.len();
        let (nv, nc) = (model.nv, model.nc);
        Data {
            time: 0.0,
            q: model.q0.clone(),
            v: model.v0.clone(),
            vdot: vec![0.0; nv],
            input: Command::default(),
            body_rot: vec![Matrix3::identity(); nb],
            body_pos: vec![Vector3::zeros(); nb],
            com_world: vec![Vector3::zeros(); nb],
            body_inertia: vec![Inertia::ZERO; nb],
            body_twist: vec![Motion::ZERO; nb],
            body_bias: vec![Motion::ZERO; nb],
            dof_axis: vec![Motion::ZERO; nv],
            body_force: vec![mbs::spatial::Force::ZERO; nb],
            dof_force: vec![0.0; nv],
            composite: vec![Inertia::ZERO; nb],
            wrench_acc: vec![mbs::spatial::Force::ZERO; nb],
            mass_matrix: vec![0.0; nv * nv],
            bias_force: vec![0.0; nv],
            lhs: vec![0.0; nv * nv],
            rhs: vec![0.0; nv],
            phi: vec![0.0; nc],
            phi_dot: vec![0.0; nc],
            phi_z: vec![0.0; nc * nv],
            gamma: vec![0.0; nc],
            scratch: vec![0.0; nv],
            row_scratch: vec![0.0; nc],
            rk_acc: vec![0.0; nv],
            rk_vel: vec![0.0; nv],
            q_prev: model.q0.clone(),
            v_prev: model.v0.clone(),
            factor_fresh: false,
            kinetic_energy: 0.0,
            potential_energy: 0.0,
            loop_violation_length: 0.0,
            loop_violation_angle: 0.0,
            warnings: Warnings::default(),
            fault: None,
            steps: 0,
            hydraulics: hydraulics::State::new(model),
            contact: ContactData::new(&model.contact),
            contact_force: vec![Force::ZERO; nb],
            soil_draft_relief: 0.0,
            soil_jac: vec![0.0; nv],
            soil_y: vec![0.0; nv],
        }
    }

    /// Back to the initial state: time zero, loops assembled, warnings and fault cleared.
    pub fn reset(&mut self, model: &Model) {
        self.time = 0.0;
        self.q.copy_from_slice(&model.q0);
        self.v.copy_from_slice(&model.v0);
        self.vdot.fill(0.0);
        self.input = Command::default();
        self.warnings = Warnings::default();
        self.fault = None;
        self.steps = 0;
        self.factor_fresh = false;
        self.contact.reset(&model.contact);
        self.contact_force.fill(Force::ZERO);
        self.assemble(model);
        hydraulics::reset(model, self);
    }

    /// Closes the loops from the current coordinates and makes velocities consistent.
    fn assemble(&mut self, model: &Model) {
        mbs::kinematics::positions(model, self);
        mbs::kinematics::velocities(model, self);
        if model.nc > 0 {
            let mut converged = false;
            for _ in 0..50 {
                if mbs::projection::factor_at_current(model, self).is_err() {
                    break;
                }
                mbs::projection::positions(model, self);
                if self
                    .phi
                    .iter()
                    .all(|p| p.abs() <= model.projection_tolerance)
                {
                    converged = true;
                    break;
                }
            }
            if mbs::projection::factor_at_current(model, self).is_ok() {
                mbs::projection::velocities(model, self);
                self.factor_fresh = true;
            }
            if !converged {
                self.warnings.assembly_not_converged += 1;
            }
        }
        self.update_diagnostics(model);
    }

    /// Joint positions (quaternions as w x y z for spherical and free joints).
    pub fn q(&self) -> &[f64] {
        &self.q
    }

    /// Joint velocities.
    pub fn v(&self) -> &[f64] {
        &self.v
    }

    /// Sets joint positions and velocities and refreshes kinematics and diagnostics. Loops
    /// are not re-assembled; call [`Data::reset`] for that.
    pub fn set_state(&mut self, model: &Model, q: &[f64], v: &[f64]) {
        self.q.copy_from_slice(q);
        self.v.copy_from_slice(v);
        self.factor_fresh = false;
        mbs::kinematics::positions(model, self);
        mbs::kinematics::velocities(model, self);
        self.update_diagnostics(model);
        hydraulics::coupling::actuator_kinematics(model, self);
    }

    /// Total mechanical energy, J.
    pub fn energy(&self) -> f64 {
        self.kinetic_energy + self.potential_energy
    }

    /// World position of a marker's origin.
    pub fn marker_position(&self, model: &Model, marker: usize) -> Vector3<f64> {
        let m = &model.markers[marker];
        mbs::kinematics::world_point(self, m.body, &m.pose.translation.vector)
    }

    /// Every warning the step counts, by name: the solver's, the hydraulics' and the
    /// contact stage's.
    pub fn warning_counts(&self) -> [(&'static str, u64); 9] {
        let Warnings {
            command_nonfinite,
            command_clamped,
            projection_not_converged,
            steps_while_faulted,
            assembly_not_converged,
        } = self.warnings;
        let hw = &self.hydraulics.warnings;
        let cw = &self.contact.warnings;
        [
            ("command_nonfinite", command_nonfinite),
            ("command_clamped", command_clamped),
            ("projection_not_converged", projection_not_converged),
            ("assembly_not_converged", assembly_not_converged),
            ("steps_while_faulted", steps_while_faulted),
            ("active_set_not_converged", hw.active_set_not_converged),
            ("cavitating_steps", hw.cavitating_steps),
            ("contact_bodies_missing", cw.bodies_missing),
            ("contact_nonfinite_pose", cw.nonfinite_pose),
        ]
    }

    /// The warnings counted so far as `name=count`, the zero ones left out.
    pub fn nonzero_warnings(&self) -> Vec<String> {
        self.warning_counts()
            .iter()
            .filter(|(_, n)| *n > 0)
            .map(|(k, n)| format!("{k}={n}"))
            .collect()
    }

    /// A sentence naming what faulted, if anything did.
    pub fn fault_message(&self, model: &Model) -> Option<String> {
        let f = self.fault?;
        let coord = |i: usize, velocity: bool| {
            let b = model.bodies[1..].iter().find(|b| {
                let j = &b.joint;
                let (start, n) = if velocity {
                    (j.v_adr, j.kind.nv())
                } else {
                    (j.q_adr, j.kind.nq())
                };
                (start..start + n).contains(&i)
            });
            b.map(|b| format!("joint '{}'", b.joint.name))
                .unwrap_or_else(|| format!("coordinate {i}"))
        };
        Some(match f.kind {
            FaultKind::NonFinitePosition(i) => {
                format!(
                    "t = {:.4} s: position of {} is not finite",
                    f.time,
                    coord(i, false)
                )
            }
            FaultKind::NonFiniteVelocity(i) => {
                format!(
                    "t = {:.4} s: velocity of {} is not finite",
                    f.time,
                    coord(i, true)
                )
            }
            FaultKind::NonFiniteAcceleration(i) => format!(
                "t = {:.4} s: acceleration of {} is not finite",
                f.time,
                coord(i, true)
            ),
            FaultKind::Runaway(i) => format!(
                "t = {:.4} s: velocity of {} ran away (beyond {RUNAWAY_SPEED:e})",
                f.time,
                coord(i, true)
            ),
            FaultKind::SingularSystem(i) => format!(
                "t = {:.4} s: the system matrix is singular at {}",
                f.time,
                coord(i, true)
            ),
            FaultKind::NonFinitePressure(i) => format!(
                "t = {:.4} s: the pressure of hydraulic node '{}' is not finite",
                f.time, model.hydraulics.nets[i].name
            ),
            FaultKind::PressureRunaway(i) => format!(
                "t = {:.4} s: the pressure of hydraulic node '{}' ran away (beyond {:e} Pa)",
                f.time,
                model.hydraulics.nets[i].name,
                hydraulics::RUNAWAY_PRESSURE
            ),
        })
    }

    fn update_diagnostics(&mut self, model: &Model) {
        let (k, p) = mbs::energy::compute(model, self);
        self.kinetic_energy = k;
        self.potential_energy = p;
        if model.nc > 0 {
            mbs::constraints::evaluate(model, self, mbs::constraints::Level::Positions);
        }
    }

    fn faulted(&mut self, model: &Model, kind: FaultKind) {
        self.fault = Some(Fault {
            time: self.time,
            kind,
        });
        self.q.copy_from_slice(&self.q_prev);
        self.v.copy_from_slice(&self.v_prev);
        self.factor_fresh = false;
        mbs::kinematics::positions(model, self);
        mbs::kinematics::velocities(model, self);
    }
}

/// Clamps `x` into `[lo, hi]`; NaN and infinities become `neutral`. Counts both.
fn accept(x: f64, lo: f64, hi: f64, neutral: f64, w: &mut Warnings) -> f64 {
    if !x.is_finite() {
        w.command_nonfinite += 1;
        neutral
    } else if x < lo || x > hi {
        w.command_clamped += 1;
        x.clamp(lo, hi)
    } else {
        x
    }
}

fn first_nonfinite(x: &[f64]) -> Option<usize> {
    x.iter().position(|v| !v.is_finite())
}

/// Stages 2-4 at the current (t, z, ż), kinematics already current: applied forces,
/// `M*`, `Q*`, constraints and eq. (10). (q, v, t, input) => (vdot)
fn accelerations(model: &Model, data: &mut Data) -> Result<(), FaultKind> {
    let reuse = data.factor_fresh;
    data.factor_fresh = false;
    let hydraulic = !model.hydraulics.is_empty();
    mbs::forces::apply(model, data);
    if !model.contact.is_empty() {
        for (f, c) in data.body_force.iter_mut().zip(&data.contact_force) {
            f.add(c);
        }
    }
    if hydraulic {
        hydraulics::predict(model, data);
    }
    if !reuse {
        mbs::mass_matrix::compute(model, data);
    }
    mbs::bias_forces::compute(model, data);
    if model.nc > 0 {
        // After the end-of-step projection `phi` and `phi_z` are current here.
        let level = if reuse {
            mbs::constraints::Level::Rates
        } else {
            mbs::constraints::Level::Full
        };
        mbs::constraints::evaluate(model, data, level);
    }
    mbs::dynamics::solve(model, data, reuse).map_err(FaultKind::SingularSystem)?;
    if hydraulic {
        hydraulics::couple(model, data);
    }
    limit_soil(model, data);
    match first_nonfinite(&data.vdot) {
        Some(i) => Err(FaultKind::NonFiniteAcceleration(i)),
        None => Ok(()),
    }
}

/// Stage 4b: the soil resists the bucket's cutting edge but never pushes it back. With the
/// resistance `F` (draft and vertical) along the unit `u` and the edge's velocity `w = J ż`
/// along `u`
/// (`J` from the joint axes on the bucket's path), the step predicts `w⁺ = J (ż + h z̈)`;
/// `w⁺ > 0` means the force would reverse the edge's motion within the step, so the draft
/// is reduced by `ΔF = min(F, w⁺ / (h J A⁻¹ Jᵀ))` and `z̈ -= A⁻¹ Jᵀ ΔF` (one
/// back-substitution with the factor of eq. 10 in `lhs`). The failure force is a reaction:
/// it can stop the tool, it does no positive work on it. This plastic limit of the
/// regularized resistance is what keeps deep cuts stable at h = 1 ms.
/// (vdot, lhs factor, soil force) => (vdot, soil_draft_relief)
fn limit_soil(model: &Model, data: &mut Data) {
    data.soil_draft_relief = 0.0;
    let (Some(sm), Some(sd)) = (&model.contact.soil, &data.contact.soil) else {
        return;
    };
    let f = sd.force.norm();
    if !(f > 0.0 && f.is_finite()) {
        return;
    }
    let u = sd.force / f;
    let b = sm.bucket.body;
    let mid = (sm.bucket.edge_a + sm.bucket.edge_b) * 0.5;
    let m = data.body_pos[b] + data.body_rot[b] * mid;
    let h = model.timestep;
    data.soil_jac.fill(0.0);
    let mut i = b;
    while i != 0 {
        let j = &model.bodies[i].joint;
        for l in j.v_adr..j.v_adr + j.kind.nv() {
            data.soil_jac[l] = data.dof_axis[l].point_velocity(&m).dot(&u);
        }
        i = model.bodies[i].parent;
    }
    let w_plus: f64 = data
        .soil_jac
        .iter()
        .zip(data.v.iter().zip(&data.vdot))
        .map(|(j, (v, a))| j * (v + h * a))
        .sum();
    if w_plus <= 0.0 {
        return;
    }
    data.soil_y.copy_from_slice(&data.soil_jac);
    mbs::linalg::cholesky_solve(&data.lhs, model.nv, &mut data.soil_y);
    let g: f64 = data
        .soil_jac
        .iter()
        .zip(&data.soil_y)
        .map(|(j, y)| j * y)
        .sum();
    if g.is_nan() || g <= 0.0 {
        return;
    }
    let df = (w_plus / (h * g)).min(f);
    for (a, y) in data.vdot.iter_mut().zip(&data.soil_y) {
        *a -= y * df;
    }
    data.soil_draft_relief = df;
}

/// `q <- base ⊕ h v` joint by joint.
fn advance_positions(model: &Model, q: &mut [f64], base: &[f64], v: &[f64], h: f64) {
    q.copy_from_slice(base);
    mbs::joint::integrate_all(model, q, v, h);
}

fn semi_implicit_euler(model: &Model, data: &mut Data, h: f64) -> Result<(), FaultKind> {
    accelerations(model, data)?;
    for (v, a) in data.v.iter_mut().zip(&data.vdot) {
        *v += h * a;
    }
    advance_positions(model, &mut data.q, &data.q_prev, &data.v, h);
    Ok(())
}

/// Classical RK4 on (z, ż); rotations advance by the weighted body-rate average.
fn runge_kutta4(model: &Model, data: &mut Data, h: f64, t0: f64) -> Result<(), FaultKind> {
    // Stage 1 at the start state.
    accelerations(model, data)?;
    data.rk_acc.copy_from_slice(&data.vdot);
    data.rk_vel.copy_from_slice(&data.v_prev);
    for (stage, (c, weight)) in [(0.5, 2.0), (0.5, 2.0), (1.0, 1.0)].into_iter().enumerate() {
        // The previous stage's velocity and acceleration define this stage's state.
        if stage == 0 {
            data.scratch.copy_from_slice(&data.v_prev);
        } else {
            data.scratch.copy_from_slice(&data.v);
        }
        advance_positions(model, &mut data.q, &data.q_prev, &data.scratch, c * h);
        for ((v, v0), a) in data.v.iter_mut().zip(&data.v_prev).zip(&data.vdot) {
            *v = v0 + c * h * a;
        }
        data.time = t0 + c * h;
        mbs::kinematics::positions(model, data);
        mbs::kinematics::velocities(model, data);
        accelerations(model, data)?;
        for ((sa, a), (sv, v)) in data
            .rk_acc
            .iter_mut()
            .zip(&data.vdot)
            .zip(data.rk_vel.iter_mut().zip(&data.v))
        {
            *sa += weight * a;
            *sv += weight * v;
        }
    }
    for ((v, v0), a) in data.v.iter_mut().zip(&data.v_prev).zip(&data.rk_acc) {
        *v = v0 + h / 6.0 * a;
    }
    advance_positions(model, &mut data.q, &data.q_prev, &data.rk_vel, h / 6.0);
    Ok(())
}

/// Advances the state by one time step of `model.timestep`.
pub fn step(model: &Model, data: &mut Data, command: &Command) {
    if data.fault.is_some() {
        data.warnings.steps_while_faulted += 1;
        return;
    }
    // Stage 1: the command, checked. (command) => (input)
    for (dst, &src) in data.input.channels.iter_mut().zip(&command.channels) {
        *dst = accept(src, -1.0, 1.0, 0.0, &mut data.warnings);
    }
    data.input.throttle = accept(command.throttle, 0.0, 1.0, 0.0, &mut data.warnings);

    data.q_prev.copy_from_slice(&data.q);
    data.v_prev.copy_from_slice(&data.v);

    // Stage 2a: contact, tires and soil, once a step at the start state; the wrenches
    // are held over the step. (kinematics) => (contact_force, contact state)
    let h = model.timestep;
    let t0 = data.time;
    if !model.contact.is_empty() {
        data.contact_force.fill(Force::ZERO);
        let bodies = contact::Bodies {
            rot: &data.body_rot,
            pos: &data.body_pos,
            twist: &data.body_twist,
        };
        contact::step(
            &model.contact,
            &mut data.contact,
            &bodies,
            t0,
            h,
            &mut data.contact_force,
        );
    }

    // Stages 2-5. Kinematics are current from the previous step or from reset.
    let integrated = match model.integrator {
        IntegratorKind::SemiImplicitEuler => semi_implicit_euler(model, data, h),
        IntegratorKind::RungeKutta4 => runge_kutta4(model, data, h, t0),
    };
    if let Err(kind) = integrated {
        data.time = t0;
        data.faulted(model, kind);
        return;
    }
    data.time = t0 + h;
    data.steps += 1;

    // Stage 6: kinematics at the new state, projections, diagnostics.
    mbs::kinematics::positions(model, data);
    if model.nc > 0 && model.projection {
        if let Err(pivot) = mbs::projection::factor_at_current(model, data) {
            data.faulted(model, FaultKind::SingularSystem(pivot));
            return;
        }
        let used = mbs::projection::positions(model, data);
        if used == model.projection_iterations
            && data
                .phi
                .iter()
                .any(|p| p.abs() > model.projection_tolerance)
        {
            data.warnings.projection_not_converged += 1;
        }
        // The velocity projection needs only `phi_z` and `v`; it refreshes the twists.
        mbs::projection::velocities(model, data);
        data.factor_fresh = true;
    } else {
        mbs::kinematics::velocities(model, data);
        if model.nc > 0 {
            mbs::constraints::evaluate(model, data, mbs::constraints::Level::Positions);
        }
    }
    if let Some(i) = first_nonfinite(&data.q) {
        data.faulted(model, FaultKind::NonFinitePosition(i));
        return;
    }
    if let Some(i) = first_nonfinite(&data.v) {
        data.faulted(model, FaultKind::NonFiniteVelocity(i));
        return;
    }
    if let Some(i) = data.v.iter().position(|v| v.abs() > RUNAWAY_SPEED) {
        data.faulted(model, FaultKind::Runaway(i));
        return;
    }
    if !model.hydraulics.is_empty()
        && let Err(kind) = hydraulics::finish(model, data)
    {
        data.faulted(model, kind);
        return;
    }
    let (k, p) = mbs::energy::compute(model, data);
    data.kinetic_energy = k;
    data.potential_energy = p;
}
