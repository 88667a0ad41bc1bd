//! The motion bridge: solver state -> classical washout ([`washout`]) -> 6-DOF Stewart
//! platform inverse kinematics with actuator limits ([`stewart`]) -> UDP packets
//! ([`packet`]), under a park / engage / disengage state machine with soft ramps
//! ([`platform`]); configuration in [`config`], the process in [`run`].
//!
//! Axes everywhere: x forward (surge), y left (sway), z up (heave); roll, pitch, yaw are
//! right-handed rotations about x, y, z (pitch positive = nose down), applied as
//! `R = Rz(yaw) Ry(pitch) Rx(roll)`. The seat frame of the solver's state is taken as the
//! platform frame.

pub mod config;
pub mod packet;
pub mod platform;
pub mod run;
pub mod stewart;
pub mod washout;

/// A platform pose relative to its neutral position: surge, sway, heave (m), roll, pitch,
/// yaw (rad).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose {
    pub surge: f64,
    pub sway: f64,
    pub heave: f64,
    pub roll: f64,
    pub pitch: f64,
    pub yaw: f64,
}

impl Pose {
    pub fn as_array(&self) -> [f64; 6] {
        [
            self.surge, self.sway, self.heave, self.roll, self.pitch, self.yaw,
        ]
    }

    pub fn from_array(a: [f64; 6]) -> Pose {
        Pose {
            surge: a[0],
            sway: a[1],
            heave: a[2],
            roll: a[3],
            pitch: a[4],
            yaw: a[5],
        }
    }

    /// `self + w (other - self)`.
    pub fn lerp(&self, other: &Pose, w: f64) -> Pose {
        let (a, b) = (self.as_array(), other.as_array());
        Pose::from_array(std::array::from_fn(|i| a[i] + w * (b[i] - a[i])))
    }

    pub fn scaled(&self, s: f64) -> Pose {
        Pose::from_array(self.as_array().map(|x| x * s))
    }

    pub fn is_finite(&self) -> bool {
        self.as_array().iter().all(|x| x.is_finite())
    }
}
