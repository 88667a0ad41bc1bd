//! Reset and assembly: (Model, q0, v0) => (Data at a consistent initial state). The loops are
//! closed by the position projection, the velocities made consistent, the hydraulic strokes
//! and diagnostics refreshed (MuJoCo's `mj_resetData` + the first `mj_forward`).

use super::coupling;
use crate::data::Command;
use crate::data::Warnings;
use crate::data::{Data, Fault, FaultKind};
use crate::math::spatial::Force;
use crate::mbs;
use crate::model::Model;
use nalgebra::Vector3;

impl Data {
    /// Fresh data at the model's initial state, with loops assembled.
    pub fn new(model: &Model) -> Data {
        let mut d = Data::unassembled(model);
        d.reset(model);
        d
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
        self.projection_iterations = 0;
        self.projected_steps = 0;
        self.factor_fresh = false;
        self.contact.reset(&model.contact);
        self.contact_force.fill(Force::ZERO);
        self.assemble(model);
        coupling::reset(model, self);
        self.work = crate::data::Work {
            energy_start: self.energy(),
            ..Default::default()
        };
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

    /// Sets joint positions and velocities and refreshes kinematics and diagnostics. Loops
    /// are not re-assembled; call [`Data::reset`] for that.
    pub fn set_state(&mut self, model: &Model, q: &[f64], v: &[f64]) {
        self.q.copy_from_slice(q);
        self.v.copy_from_slice(v);
        self.factor_fresh = false;
        mbs::kinematics::positions(model, self);
        mbs::kinematics::velocities(model, self);
        self.update_diagnostics(model);
        coupling::actuator_kinematics(model, self);
    }

    /// World position of a marker's origin.
    pub fn marker_position(&self, model: &Model, marker: usize) -> Vector3<f64> {
        let m = &model.markers[marker];
        mbs::kinematics::world_point(self, m.body, &m.pose.translation.vector)
    }

    pub(crate) fn update_diagnostics(&mut self, model: &Model) {
        let (k, p) = mbs::energy::compute(model, self);
        self.kinetic_energy = k;
        self.potential_energy = p;
        if model.nc > 0 {
            mbs::constraints::evaluate(model, self, mbs::constraints::Level::Positions);
        }
    }

    /// After `step` panicked (the caller caught it with `std::panic::catch_unwind`): the
    /// state is faulted with [`FaultKind::StepPanicked`] and goes back to the positions and
    /// velocities at the start of that step, the last finite ones; `step` does nothing
    /// until a reset. The step's other buffers may hold anything.
    pub fn step_panicked(&mut self, model: &Model) {
        self.faulted(model, FaultKind::StepPanicked);
    }

    pub(crate) fn faulted(&mut self, model: &Model, kind: FaultKind) {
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
