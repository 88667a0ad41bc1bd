//! A scripted operator: the trenching cycle as joint-space waypoints, followed in closed
//! loop on the joint angles, as an operator steers by what the machine does.
//!
//! (waypoints, joint angles q, time) => Command (channels 0-3: slew, boom, arm, bucket)
//!
//! An open-loop timeline of lever positions only repeats its path on the machine it was
//! tuned for: a variant with a smaller arm cylinder moves faster at the same spool opening
//! and ends up elsewhere (the excavator paper's operators adapted by eye). The operator
//! drives each listed joint towards its target with a lever proportional to the error and
//! eased by the joint's speed, `u = clamp(k (q* - q) - d q̇, -1, 1)` (`q̇` from the angles it
//! sees), holds the others where the phase found them, and moves
//! on when every listed joint is within its tolerance (and a phase's dwell has passed) or
//! when the phase times out (a bucket stalled in the soil). Every variant so runs the same
//! path at its own speed, and the cycle time differs as it should.
//!
//! The joints are found by name (`slew`, `boom_pin`, `arm_pin`, `bucket_pin`); `q` is
//! `Data::q()` offline, or the state's `q` over iceoryx2 (`sim script` subscribes to it).

use crate::model::Model;
use crate::sim::Command;

/// Joint names of channels 0-3.
pub const JOINTS: [&str; 4] = ["slew", "boom_pin", "arm_pin", "bucket_pin"];

/// One phase: targets for some of the four joints (rad), a dwell once there, a time limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Waypoint {
    pub name: &'static str,
    pub target: [Option<f64>; 4],
    /// Seconds to stay once the targets are reached (pouring, say).
    pub dwell: f64,
    /// Seconds after which the phase ends wherever the machine is.
    pub timeout: f64,
    /// Added to the boom target per completed cycle (rad): each pass cuts deeper into the
    /// trench instead of sweeping the hole the last one left.
    pub boom_per_cycle: f64,
}

const fn wp(name: &'static str, target: [Option<f64>; 4], dwell: f64, timeout: f64) -> Waypoint {
    Waypoint {
        name,
        target,
        dwell,
        timeout,
        boom_per_cycle: 0.0,
    }
}

const fn dig(name: &'static str, target: [Option<f64>; 4], timeout: f64) -> Waypoint {
    Waypoint {
        boom_per_cycle: -0.03,
        ..wp(name, target, 0.0, timeout)
    }
}

/// Passes that cut deeper; later ones repeat the deepest.
const DEEPEST_PASS: u32 = 5;

/// The trenching cycle of `models/excavator` (the excavator paper's Fig. 9b movement):
/// penetrate the sand pit in front, fill by curling the bucket, lift out, swing left to the
/// hopper, dump, clear the rim, swing back, lower to the start pose. Each of the first
/// passes digs a little deeper (`boom_per_cycle`).
pub const TRENCH: [Waypoint; 8] = [
    dig("penetrate", [None, Some(0.30), Some(-1.62), Some(0.0)], 3.0),
    dig("fill", [None, Some(0.30), Some(-1.45), Some(-0.93)], 3.0),
    wp("lift", [None, Some(0.55), None, None], 0.0, 2.5),
    wp("swing", [Some(0.87), Some(0.62), None, None], 0.0, 4.0),
    wp("dump", [None, None, None, Some(0.0)], 1.0, 3.5),
    wp("clear", [None, Some(0.68), None, None], 0.0, 1.5),
    wp("return", [Some(0.0), None, None, None], 0.0, 4.0),
    wp(
        "lower",
        [Some(0.0), Some(0.6), Some(-2.0), Some(0.0)],
        0.0,
        3.0,
    ),
];

/// Lever gain per joint, 1/rad (full lever beyond 1/k of error); the slew is gentler, its
/// upper structure has the most inertia.
const GAIN: [f64; 4] = [2.0, 5.0, 4.0, 4.0];
/// Lever per joint speed, s/rad: the operator eases off as the joint closes in (the slew
/// most, its upper structure coasts).
const DAMPING: [f64; 4] = [1.0, 0.3, 0.3, 0.2];
/// Position tolerance per joint, rad.
const TOLERANCE: [f64; 4] = [0.05, 0.05, 0.05, 0.05];

/// Follows a list of waypoints, cycle after cycle.
#[derive(Debug, Clone)]
pub struct Operator {
    waypoints: Vec<Waypoint>,
    /// `q` index of each of the four joints.
    q_index: [usize; 4],
    phase: usize,
    entered: f64,
    reached: Option<f64>,
    hold: [f64; 4],
    last: Option<(f64, [f64; 4])>,
    speed: [f64; 4],
    /// Cycles completed.
    pub cycles: u32,
    /// Phases that ended by their time limit.
    pub timeouts: u32,
    pub throttle: f64,
    started: bool,
}

impl Operator {
    /// The operator for `model` with the trenching waypoints.
    pub fn trench(model: &Model) -> Result<Operator, String> {
        Operator::new(model, TRENCH.to_vec())
    }

    pub fn new(model: &Model, waypoints: Vec<Waypoint>) -> Result<Operator, String> {
        if waypoints.is_empty() {
            return Err("the operator needs at least one waypoint".into());
        }
        let mut q_index = [0; 4];
        for (k, name) in JOINTS.iter().enumerate() {
            let b = model.joint_body(name).ok_or_else(|| {
                format!(
                    "the operator drives joints {JOINTS:?}; model '{}' has no joint '{name}'",
                    model.name
                )
            })?;
            let j = &model.bodies[b].joint;
            if j.kind.nq() != 1 {
                return Err(format!("joint '{name}' is not a one-coordinate joint"));
            }
            q_index[k] = j.q_adr;
        }
        Ok(Operator {
            waypoints,
            q_index,
            phase: 0,
            entered: 0.0,
            reached: None,
            hold: [0.0; 4],
            last: None,
            speed: [0.0; 4],
            cycles: 0,
            timeouts: 0,
            throttle: 0.8,
            started: false,
        })
    }

    /// The phase now.
    pub fn phase(&self) -> &Waypoint {
        &self.waypoints[self.phase]
    }

    fn enter(&mut self, q: &[f64], t: f64) {
        self.entered = t;
        self.reached = None;
        for (h, &i) in self.hold.iter_mut().zip(&self.q_index) {
            *h = q.get(i).copied().unwrap_or(0.0);
        }
    }

    /// The levers for joint angles `q` at time `t` (s, non-decreasing).
    pub fn command(&mut self, q: &[f64], t: f64) -> Command {
        if !self.started {
            self.started = true;
            self.enter(q, t);
        }
        let mut c = Command {
            throttle: self.throttle,
            ..Command::default()
        };
        let wp = self.waypoints[self.phase];
        let mut now = [0.0; 4];
        for (k, x) in now.iter_mut().enumerate() {
            let Some(&qk) = q.get(self.q_index[k]) else {
                return Command::default();
            };
            *x = qk;
        }
        // Joint speeds from the angles seen, lightly smoothed.
        if let Some((t0, q0)) = self.last
            && t > t0
        {
            for k in 0..4 {
                let v = (now[k] - q0[k]) / (t - t0);
                self.speed[k] = 0.5 * self.speed[k] + 0.5 * v;
            }
        }
        self.last = Some((t, now));
        let mut there = true;
        for (k, &qk) in now.iter().enumerate() {
            let (target, listed) = match wp.target[k] {
                Some(x) if k == 1 => (
                    x + wp.boom_per_cycle * f64::from(self.cycles.min(DEEPEST_PASS)),
                    true,
                ),
                Some(x) => (x, true),
                None => (self.hold[k], false),
            };
            let e = target - qk;
            if listed && e.abs() > TOLERANCE[k] {
                there = false;
            }
            let u = (GAIN[k] * e - DAMPING[k] * self.speed[k]).clamp(-1.0, 1.0);
            c.channels[k] = if u.is_finite() { u } else { 0.0 };
        }
        if there && self.reached.is_none() {
            self.reached = Some(t);
        }
        let done_dwell = self.reached.is_some_and(|r| t - r >= wp.dwell);
        let timed_out = t - self.entered >= wp.timeout;
        if done_dwell || timed_out {
            if timed_out && !done_dwell {
                self.timeouts += 1;
            }
            self.phase += 1;
            if self.phase == self.waypoints.len() {
                self.phase = 0;
                self.cycles += 1;
            }
            self.enter(q, t);
        }
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_trench_waypoints_stay_within_the_joint_limits_of_the_excavator() {
        let m =
            crate::model::Model::load(concat!(env!("CARGO_MANIFEST_DIR"), "/../models/excavator"))
                .unwrap();
        for (k, name) in JOINTS.iter().enumerate() {
            let dof = m.bodies[m.joint_body(name).unwrap()].joint.v_adr;
            if let Some(l) = m.joint_limits.iter().find(|l| l.dof == dof) {
                for w in &TRENCH {
                    if let Some(x) = w.target[k] {
                        assert!(x > l.lower && x < l.upper, "{} {name} {x}", w.name);
                    }
                }
            }
        }
    }

    #[test]
    fn levers_point_at_the_target_and_the_phase_advances_when_there() {
        let m =
            crate::model::Model::load(concat!(env!("CARGO_MANIFEST_DIR"), "/../models/excavator"))
                .unwrap();
        let mut op = Operator::trench(&m).unwrap();
        let mut q = m.q0.clone();
        let c = op.command(&q, 0.0);
        // Penetrate: boom down (0.6 -> 0.30), arm in (-2.0 -> -1.62).
        assert!(
            c.channels[1] < -0.9 && c.channels[2] > 0.9,
            "{:?}",
            c.channels
        );
        assert_eq!(op.phase().name, "penetrate");
        for (k, x) in [(1, 0.30), (2, -1.62), (3, 0.0)] {
            q[op.q_index[k]] = x;
        }
        op.command(&q, 0.5);
        assert_eq!(op.phase().name, "fill");
        // Time limit.
        op.command(&q, 10.0);
        assert_eq!(op.phase().name, "lift");
        assert_eq!(op.timeouts, 1);
    }
}
