//! The `step` that couples the subsystems: the pipeline over [`Data`].
//!
//! `step(&Model, &mut Data, &Command)` is a pipeline of named stages, each of which says in
//! its module what it reads and writes:
//!
//! 1. command check: (Command) => (input, warnings)
//! 2. [`crate::mbs::forces`]: applied forces; [`coupling::predict`]: the pressure step and the
//!    actuator forces
//! 3. [`crate::mbs::mass_matrix`], [`crate::mbs::bias_forces`], [`crate::mbs::constraints`]
//! 4. [`crate::mbs::dynamics`]: eq. (10) => joint accelerations; [`coupling::couple`]: the
//!    actuator forces made implicit in the new velocities
//! 5. integration (semi-implicit Euler, below)
//! 6. [`crate::mbs::kinematics`] and [`crate::mbs::projection`] at the new state, diagnostics;
//!    [`coupling::finish`]: pressures, flows, oil counters, engine and fuel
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

pub mod coupling;
mod integrate;
mod reset;
mod soil_limit;

pub use crate::data::{Command, Data, Fault, FaultKind, MAX_CHANNELS, RUNAWAY_SPEED, Warnings};

use crate::contact;
use crate::data::Warnings as W;
use crate::math::spatial::Force;
use crate::mbs;
use crate::model::{IntegratorKind, Model};
use integrate::{first_nonfinite, runge_kutta4, semi_implicit_euler};

/// Clamps `x` into `[lo, hi]`; NaN and infinities become `neutral`. Counts both.
fn accept(x: f64, lo: f64, hi: f64, neutral: f64, w: &mut W) -> f64 {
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

/// [`step`], with a panic turned into a fault (issue 18's last line: whatever a model or a
/// restored snapshot holds, the caller stays up with the fault and waits for a reset). The
/// solver's loop and the replay of a recording step through it. `catch_unwind` costs
/// nothing while nothing panics: no allocation, no syscall on the normal path (the
/// allocation tests count the loop's heap calls). After a panic the state goes back to the
/// start of that step ([`Data::step_panicked`]); should even that panic, the fault is
/// recorded without it.
pub fn step_guarded(model: &Model, data: &mut Data, command: &Command) {
    guarded(model, data, |m, d| step(m, d, command));
}

/// Runs `f` (a step) with a panic turned into [`FaultKind::StepPanicked`].
pub fn guarded(model: &Model, data: &mut Data, f: impl FnOnce(&Model, &mut Data)) {
    use std::panic::{AssertUnwindSafe, catch_unwind};
    if catch_unwind(AssertUnwindSafe(|| f(model, data))).is_ok() {
        return;
    }
    if catch_unwind(AssertUnwindSafe(|| data.step_panicked(model))).is_err() {
        data.fault = Some(Fault {
            time: data.time,
            kind: FaultKind::StepPanicked,
        });
    }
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

    // The work balance: the powers at the start state (this step's contact wrenches).
    data.work.power_start = mbs::energy::powers(model, data);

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
        data.projection_iterations += used as u64;
        data.projected_steps += u64::from(used > 0);
        if used == model.projection_iterations
            && data
                .phi
                .iter()
                .any(|p| p.abs() > model.projection_tolerance)
        {
            data.warnings.projection_not_converged += 1;
        }
        // The position projection moved the joints: factor again at the projected positions,
        // so the velocity projection and the next step's solve use the matrix of the
        // positions they work at (a stale factor's error is amplified by α/m).
        if used > 0
            && let Err(pivot) = mbs::projection::factor_at_current(model, data)
        {
            data.faulted(model, FaultKind::SingularSystem(pivot));
            return;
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
        && let Err(kind) = coupling::finish(model, data)
    {
        data.faulted(model, kind);
        return;
    }
    let (k, p) = mbs::energy::compute(model, data);
    data.kinetic_energy = k;
    data.potential_energy = p;
    let end = mbs::energy::powers(model, data);
    let start = data.work.power_start;
    data.work.applied += 0.5 * h * (start[0] + end[0]);
    data.work.actuators += 0.5 * h * (start[1] + end[1]);
    data.work.contact += 0.5 * h * (start[2] + end[2]);
    // The soil's reactions and the implicit part of the contact forces, found inside the
    // step.
    data.work.contact += data.imp_work;
}
