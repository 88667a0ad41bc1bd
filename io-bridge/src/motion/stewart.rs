//! Inverse kinematics of a 6-6 Stewart platform, with actuator length, velocity and
//! acceleration limits.
//!
//! Leg i joins base joint `b_i` (base frame) to platform joint `p_i` (platform frame):
//! `L_i = | t + R p_i - b_i |`, with `t = (surge, sway, neutral_height + heave)` and
//! `R = Rz(yaw) Ry(pitch) Rx(roll)`.
//!
//! Limits, in this order, so that the pose sent and the lengths sent always agree:
//! 1. length: a pose whose legs leave `[length_min, length_max]` is scaled toward neutral
//!    (bisection on the scale) until every leg is inside;
//! 2. velocity and acceleration: of the step from the previous pose to that one, the
//!    largest fraction is taken whose leg length changes keep every `|dL/dt| <= v_max`,
//!    `|d²L/dt²| <= a_max`, and a speed from which the leg can still stop before its
//!    target (`sqrt(2 a_max |remaining|)`). The lengths are then computed exactly.

use super::Pose;
use nalgebra::{Rotation3, Vector3};
use serde::Deserialize;

/// Geometry and limits (the `[platform]` table of the motion config).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StewartGeometry {
    /// Radius of the base joint circle, m.
    pub base_radius: f64,
    /// Half the angle between the two base joints of a pair, deg (pairs at 0, 120, 240°).
    pub base_half_angle_deg: f64,
    pub platform_radius: f64,
    /// Half the angle between the two platform joints of a pair, deg (pairs at 60, 180, 300°).
    pub platform_half_angle_deg: f64,
    /// Height of the platform joint plane above the base joint plane at neutral, m.
    pub neutral_height: f64,
    /// Heave of the parked platform relative to neutral (negative: below), m.
    pub park_heave: f64,
    pub length_min: f64,
    pub length_max: f64,
    /// m/s.
    pub velocity_max: f64,
    /// m/s².
    pub acceleration_max: f64,
    /// Explicit joints instead of the circles (6 × [x, y, z]).
    pub base_joints: Option<Vec<[f64; 3]>>,
    pub platform_joints: Option<Vec<[f64; 3]>>,
}

impl Default for StewartGeometry {
    /// A 6-DOF platform of roughly the size of a 1-2 t payload motion system.
    fn default() -> Self {
        StewartGeometry {
            base_radius: 1.2,
            base_half_angle_deg: 12.0,
            platform_radius: 0.8,
            platform_half_angle_deg: 12.0,
            neutral_height: 1.0,
            park_heave: -0.2,
            length_min: 0.95,
            length_max: 1.55,
            velocity_max: 0.5,
            acceleration_max: 5.0,
            base_joints: None,
            platform_joints: None,
        }
    }
}

/// Which limits acted on an output (bits of the packet's `flags`).
pub const LIMIT_LENGTH: u32 = 1 << 0;
pub const LIMIT_VELOCITY: u32 = 1 << 1;
pub const LIMIT_ACCELERATION: u32 = 1 << 2;
/// The acceleration limit could not be kept (a reversal sharper than the limit allows).
pub const LIMIT_ACCELERATION_EXCEEDED: u32 = 1 << 3;

/// The platform's kinematics and its limiter state.
#[derive(Debug, Clone)]
pub struct Stewart {
    pub geometry: StewartGeometry,
    base: [Vector3<f64>; 6],
    plat: [Vector3<f64>; 6],
    pose: Pose,
    lengths: [f64; 6],
    velocities: [f64; 6],
    pose_rate: [f64; 6],
}

/// Points on a circle of `radius` at the angles `deg`, in the z = 0 plane.
fn circle(radius: f64, deg: [f64; 6]) -> [Vector3<f64>; 6] {
    std::array::from_fn(|i| {
        let a = deg[i].to_radians();
        Vector3::new(radius * a.cos(), radius * a.sin(), 0.0)
    })
}

/// A platform geometry the inverse kinematics cannot work with; `Display` names the
/// config entries.
#[derive(Debug, Clone, PartialEq)]
pub enum GeometryError {
    /// `base_joints` or `platform_joints` not 6 finite points.
    Joints { name: &'static str },
    /// A radius, height, length or limit not a positive number.
    NotPositive,
    /// `length_min >= length_max`.
    LengthOrder { min: f64, max: f64 },
    /// A leg at the neutral pose outside the length limits.
    NeutralLength { length: f64, min: f64, max: f64 },
    /// The park pose puts a leg outside its limits.
    Park,
}

impl std::fmt::Display for GeometryError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            GeometryError::Joints { name } => {
                write!(f, "platform.{name}: give 6 finite [x, y, z] points")
            }
            GeometryError::NotPositive => write!(
                f,
                "platform: radii, heights, lengths and limits must be positive numbers"
            ),
            GeometryError::LengthOrder { min, max } => write!(
                f,
                "platform: length_min {min} must be below length_max {max}"
            ),
            GeometryError::NeutralLength { length, min, max } => write!(
                f,
                "platform: a leg is {length:.3} m at neutral, outside length_min..length_max \
                 ({min}..{max})"
            ),
            GeometryError::Park => write!(
                f,
                "platform: the park pose (park_heave) puts a leg outside its length limits"
            ),
        }
    }
}

impl std::error::Error for GeometryError {}

impl Stewart {
    pub fn new(geometry: StewartGeometry) -> Result<Stewart, GeometryError> {
        let g = &geometry;
        let (ab, ap) = (g.base_half_angle_deg, g.platform_half_angle_deg);
        // Leg order: base joint pairs around 0/120/240°, each leg to the nearer joint of
        // the platform pairs around 60/180/300°.
        let base_deg = [-ab, ab, 120.0 - ab, 120.0 + ab, 240.0 - ab, 240.0 + ab];
        let plat_deg = [
            -60.0 + ap,
            60.0 - ap,
            60.0 + ap,
            180.0 - ap,
            180.0 + ap,
            300.0 - ap,
        ];
        let mut base = circle(g.base_radius, base_deg);
        let mut plat = circle(g.platform_radius, plat_deg);
        for (name, given, out) in [
            ("base_joints", &g.base_joints, &mut base),
            ("platform_joints", &g.platform_joints, &mut plat),
        ] {
            if let Some(v) = given {
                if v.len() != 6 || v.iter().flatten().any(|x| !x.is_finite()) {
                    return Err(GeometryError::Joints { name });
                }
                for (o, p) in out.iter_mut().zip(v) {
                    *o = Vector3::new(p[0], p[1], p[2]);
                }
            }
        }
        let nums = [
            g.base_radius,
            g.platform_radius,
            g.neutral_height,
            g.length_min,
            g.length_max,
            g.velocity_max,
            g.acceleration_max,
        ];
        if nums.iter().any(|x| !(x.is_finite() && *x > 0.0)) || !g.park_heave.is_finite() {
            return Err(GeometryError::NotPositive);
        }
        if g.length_min >= g.length_max {
            return Err(GeometryError::LengthOrder {
                min: g.length_min,
                max: g.length_max,
            });
        }
        let mut s = Stewart {
            geometry,
            base,
            plat,
            pose: Pose::default(),
            lengths: [0.0; 6],
            velocities: [0.0; 6],
            pose_rate: [0.0; 6],
        };
        let neutral = s.lengths_of(&Pose::default());
        if let Some(l) = neutral
            .iter()
            .find(|&&l| l <= s.geometry.length_min || l >= s.geometry.length_max)
        {
            return Err(GeometryError::NeutralLength {
                length: *l,
                min: s.geometry.length_min,
                max: s.geometry.length_max,
            });
        }
        let park = s.lengths_of(&s.park_pose());
        if park
            .iter()
            .any(|&l| l < s.geometry.length_min || l > s.geometry.length_max)
        {
            return Err(GeometryError::Park);
        }
        s.pose = s.park_pose();
        s.lengths = park;
        Ok(s)
    }

    pub fn park_pose(&self) -> Pose {
        Pose {
            heave: self.geometry.park_heave,
            ..Pose::default()
        }
    }

    /// Leg lengths of `pose`, m (no limits).
    pub fn lengths_of(&self, pose: &Pose) -> [f64; 6] {
        let r = Rotation3::from_euler_angles(pose.roll, pose.pitch, pose.yaw);
        let t = Vector3::new(
            pose.surge,
            pose.sway,
            self.geometry.neutral_height + pose.heave,
        );
        std::array::from_fn(|i| (t + r * self.plat[i] - self.base[i]).norm())
    }

    fn inside(&self, l: &[f64; 6]) -> bool {
        l.iter()
            .all(|&x| x >= self.geometry.length_min && x <= self.geometry.length_max)
    }

    /// Moves toward `target` for one output period `dt`, within the limits; returns the pose
    /// reached, its leg lengths and the `LIMIT_*` bits that acted.
    pub fn step(&mut self, target: &Pose, dt: f64) -> (Pose, [f64; 6], u32) {
        let mut flags = 0;
        let mut goal = if target.is_finite() {
            *target
        } else {
            self.pose
        };
        let mut gl = self.lengths_of(&goal);
        if !self.inside(&gl) {
            flags |= LIMIT_LENGTH;
            let (mut lo, mut hi) = (0.0, 1.0);
            for _ in 0..30 {
                let mid = 0.5 * (lo + hi);
                if self.inside(&self.lengths_of(&goal.scaled(mid))) {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            // Scaled toward neutral; the park pose (below neutral) is inside by construction.
            goal = goal.scaled(lo);
            gl = self.lengths_of(&goal);
        }
        let (mut pose, f) = self.limited_step(&goal, &gl, dt);
        flags |= f;
        // The velocity limit is hard: what the secants missed is scaled back here.
        for _ in 0..4 {
            let l = self.lengths_of(&pose);
            let worst = (0..6)
                .map(|i| (l[i] - self.lengths[i]).abs() / dt / self.geometry.velocity_max)
                .fold(0.0, f64::max);
            if worst <= 1.0 {
                break;
            }
            flags |= LIMIT_VELOCITY;
            pose = self.pose.lerp(&pose, 0.999 / worst);
        }
        let lengths = self.lengths_of(&pose);
        for i in 0..6 {
            let v = (lengths[i] - self.lengths[i]) / dt;
            if ((v - self.velocities[i]) / dt).abs() > self.geometry.acceleration_max * 1.001 {
                flags |= LIMIT_ACCELERATION_EXCEEDED;
            }
            self.velocities[i] = v;
        }
        let (a, b) = (self.pose.as_array(), pose.as_array());
        self.pose_rate = std::array::from_fn(|k| (b[k] - a[k]) / dt);
        self.pose = pose;
        self.lengths = lengths;
        (pose, lengths, flags)
    }

    /// The step toward `goal` within the velocity and acceleration limits: along the
    /// segment from the coasting pose (the previous pose moved on at its velocity, zero
    /// acceleration) to `goal`, the largest fraction whose leg changes keep the limits and
    /// a speed from which each leg can still stop at the goal. Where braking cannot meet the
    /// goal in time the stop rule gives way to the acceleration limit (a small overshoot);
    /// a coasting pose outside the length limits falls back to the segment from the
    /// previous pose.
    fn limited_step(&self, goal: &Pose, gl: &[f64; 6], dt: f64) -> (Pose, u32) {
        let g = &self.geometry;
        let (vmax, amax) = (g.velocity_max, g.acceleration_max);
        let pv = self.pose_velocity();
        let coast = Pose::from_array(std::array::from_fn(|k| {
            self.pose.as_array()[k] + pv[k] * dt
        }));
        let from = if self.inside(&self.lengths_of(&coast)) {
            coast
        } else {
            self.pose
        };
        let mut flags = 0;
        for use_stop in [true, false] {
            let mut alpha: f64 = 1.0;
            let mut feasible = true;
            for _ in 0..4 {
                let probe = alpha.max(1e-6);
                let base = self.lengths_of(&from);
                let pl = self.lengths_of(&from.lerp(goal, probe));
                let (mut alpha_lo, mut alpha_hi) = (0.0f64, 1.0f64);
                feasible = true;
                for i in 0..6 {
                    let d = (pl[i] - base[i]) / probe;
                    let off = base[i] - self.lengths[i];
                    let v = self.velocities[i];
                    let adt = amax * dt;
                    let vcap = if use_stop {
                        let rem = (gl[i] - self.lengths[i]).abs();
                        vmax.min(adt * ((0.25 + 2.0 * rem / (adt * dt)).sqrt() - 0.5))
                    } else {
                        vmax
                    };
                    // Allowed change of this leg in this period, less what coasting gives.
                    let lo = (-vcap * dt).max(v * dt - amax * dt * dt) - off;
                    let hi = (vcap * dt).min(v * dt + amax * dt * dt) - off;
                    if lo > hi + 1e-15 {
                        feasible = false;
                        continue;
                    }
                    if d.abs() < 1e-12 {
                        feasible &= lo <= 1e-12 && hi >= -1e-12;
                        continue;
                    }
                    let (a, b) = if d > 0.0 {
                        (lo / d, hi / d)
                    } else {
                        (hi / d, lo / d)
                    };
                    alpha_lo = alpha_lo.max(a);
                    alpha_hi = alpha_hi.min(b);
                }
                feasible &= alpha_lo <= alpha_hi + 1e-12 && alpha_hi >= 0.0;
                let next = alpha_hi.clamp(0.0, 1.0);
                let done = (next - alpha).abs() <= 1e-3 * alpha.max(1e-3);
                alpha = next;
                if done {
                    break;
                }
            }
            if feasible || !use_stop {
                if !feasible {
                    flags |= LIMIT_ACCELERATION;
                }
                if alpha < 1.0 {
                    flags |= LIMIT_VELOCITY;
                }
                let pose = from.lerp(goal, alpha);
                if self.inside(&self.lengths_of(&pose)) {
                    return (pose, flags);
                }
                // Never leave the length limits: toward the goal from the previous pose.
                let mut a = alpha;
                while a > 1e-6 && !self.inside(&self.lengths_of(&self.pose.lerp(goal, a))) {
                    a *= 0.5;
                }
                return (self.pose.lerp(goal, a), flags | LIMIT_LENGTH);
            }
        }
        (self.pose, flags)
    }

    /// The pose velocity of the last step (per second).
    fn pose_velocity(&self) -> [f64; 6] {
        self.pose_rate
    }

    /// Where the limiter is.
    pub fn state(&self) -> (Pose, [f64; 6], [f64; 6]) {
        (self.pose, self.lengths, self.velocities)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn neutral_legs_are_equal_and_heave_lengthens_them() {
        let s = Stewart::new(StewartGeometry::default()).unwrap();
        let n = s.lengths_of(&Pose::default());
        assert!(n.iter().all(|&l| (l - n[0]).abs() < 1e-12), "{n:?}");
        let up = s.lengths_of(&Pose {
            heave: 0.1,
            ..Pose::default()
        });
        assert!(up.iter().all(|&l| l > n[0]));
        let yaw = s.lengths_of(&Pose {
            yaw: 0.1,
            ..Pose::default()
        });
        // A yaw lengthens alternate legs and shortens the others.
        assert!((yaw[0] - n[0]) * (yaw[1] - n[0]) < 0.0);
    }

    #[test]
    fn a_step_to_an_unreachable_pose_keeps_every_limit() {
        let mut s = Stewart::new(StewartGeometry::default()).unwrap();
        let g = s.geometry.clone();
        let dt = 1.0 / 500.0;
        let far = Pose {
            surge: 2.0,
            heave: 1.0,
            roll: 0.8,
            ..Pose::default()
        };
        let mut prev_v = [0.0; 6];
        let mut prev_l = s.state().1;
        let mut worst_a: f64 = 0.0;
        for k in 0..4000 {
            let target = if k < 2000 { far } else { Pose::default() };
            let (_, l, f) = s.step(&target, dt);
            for i in 0..6 {
                assert!(
                    l[i] >= g.length_min - 1e-9 && l[i] <= g.length_max + 1e-9,
                    "length {}",
                    l[i]
                );
                let v = (l[i] - prev_l[i]) / dt;
                assert!(v.abs() <= g.velocity_max * 1.02, "step {k} leg {i}: v {v}");
                let a = (v - prev_v[i]) / dt;
                worst_a = worst_a.max(a.abs());
                assert!(
                    a.abs() <= g.acceleration_max * 1.05 || f & LIMIT_ACCELERATION_EXCEEDED != 0,
                    "step {k} leg {i}: a {a} unflagged, flags {f}"
                );
                prev_v[i] = v;
            }
            prev_l = l;
        }
        assert!(
            worst_a > 0.5 * g.acceleration_max,
            "the limit was reached: {worst_a}"
        );
        let (p, _, _) = s.state();
        assert!(
            p.as_array().iter().all(|x| x.abs() < 1e-3),
            "back at neutral: {p:?}"
        );
    }

    #[test]
    fn a_cue_faster_than_the_legs_is_followed_within_velocity_and_acceleration_limits() {
        let mut s = Stewart::new(StewartGeometry::default()).unwrap();
        let g = s.geometry.clone();
        let dt = 1.0 / 500.0;
        for _ in 0..200 {
            s.step(&Pose::default(), dt);
        }
        let (mut prev_l, mut prev_v) = (s.state().1, s.state().2);
        for k in 0..5000 {
            let t = k as f64 * dt;
            let w = 2.0 * std::f64::consts::PI * 1.5;
            let target = Pose {
                heave: 0.1 * (w * t).sin(),
                pitch: 0.08 * (0.7 * w * t).cos() - 0.08,
                surge: 0.1 * (0.5 * w * t).sin(),
                ..Pose::default()
            };
            let (_, l, f) = s.step(&target, dt);
            for i in 0..6 {
                let v = (l[i] - prev_l[i]) / dt;
                let a = (v - prev_v[i]) / dt;
                assert!(v.abs() <= g.velocity_max * 1.02, "step {k} leg {i}: v {v}");
                assert!(
                    a.abs() <= g.acceleration_max * 1.05,
                    "step {k} leg {i}: a {a}, flags {f}"
                );
                prev_v[i] = v;
            }
            prev_l = l;
        }
    }
}
