//! The park / engage / disengage state machine with soft ramps.
//!
//! (command, state fresh and healthy, cue pose, dt) => (platform state, target pose):
//! `target = park + s(e) (neutral + s(c) cue - park)`, where `e` (engagement) and `c` (cue
//! gain) run linearly between 0 and 1 in `ramp_s` and `s(x) = x² (3 - 2x)` smooths both ends.
//! Engaging raises the platform from park to neutral with `c = 0`; cues fade in once it is
//! engaged and the solver state is fresh and healthy; a stale or faulted state fades them
//! out to neutral (state 4) and back in when it recovers; disengaging fades the cues out,
//! then lowers the platform to park.

use super::Pose;

/// Platform states as sent in the packets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlatformState {
    Parked = 0,
    Engaging = 1,
    Engaged = 2,
    Disengaging = 3,
    /// Engaged, cues faded to neutral: the solver state is stale or faulted.
    Neutral = 4,
}

/// An operator request.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlatformCommand {
    Engage,
    Disengage,
}

#[derive(Debug, Clone)]
pub struct Platform {
    pub ramp_s: f64,
    park: Pose,
    engage: f64,
    cue: f64,
    disengaging: bool,
    engaging: bool,
}

fn smooth(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

impl Platform {
    pub fn new(park: Pose, ramp_s: f64) -> Platform {
        Platform {
            ramp_s: ramp_s.max(1e-3),
            park,
            engage: 0.0,
            cue: 0.0,
            disengaging: false,
            engaging: false,
        }
    }

    pub fn command(&mut self, c: PlatformCommand) {
        match c {
            PlatformCommand::Engage => {
                self.engaging = true;
                self.disengaging = false;
            }
            PlatformCommand::Disengage => {
                self.disengaging = true;
                self.engaging = false;
            }
        }
    }

    /// One output period; `healthy`: the solver state is fresh and not faulted.
    pub fn update(&mut self, dt: f64, healthy: bool, cue: &Pose) -> (PlatformState, Pose) {
        let step = dt / self.ramp_s;
        let cue_ok = cue.is_finite();
        if self.disengaging {
            if self.cue > 0.0 {
                self.cue = (self.cue - step).max(0.0);
            } else {
                self.engage = (self.engage - step).max(0.0);
                if self.engage == 0.0 {
                    self.disengaging = false;
                }
            }
        } else if self.engaging || self.engage > 0.0 {
            if self.engage < 1.0 {
                self.engage = (self.engage + step).min(1.0);
            } else {
                self.engaging = false;
                let want = if healthy && cue_ok { 1.0 } else { 0.0 };
                self.cue += (want - self.cue).clamp(-step, step);
            }
        }
        let state = if self.disengaging {
            PlatformState::Disengaging
        } else if self.engage == 0.0 {
            PlatformState::Parked
        } else if self.engage < 1.0 {
            PlatformState::Engaging
        } else if healthy && cue_ok {
            PlatformState::Engaged
        } else {
            PlatformState::Neutral
        };
        let cue = if cue_ok {
            cue.scaled(smooth(self.cue))
        } else {
            Pose::default()
        };
        (state, self.park.lerp(&cue, smooth(self.engage)))
    }

    pub fn cue_gain(&self) -> f64 {
        self.cue
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn engage_fade_in_stale_fade_out_disengage() {
        let park = Pose {
            heave: -0.2,
            ..Pose::default()
        };
        let cue = Pose {
            surge: 0.1,
            ..Pose::default()
        };
        let mut p = Platform::new(park, 1.0);
        let dt = 0.01;
        assert_eq!(p.update(dt, true, &cue), (PlatformState::Parked, park));
        p.command(PlatformCommand::Engage);
        let mut last = park;
        fn run(
            p: &mut Platform,
            last: &mut Pose,
            cue: &Pose,
            n: usize,
            healthy: bool,
        ) -> PlatformState {
            let mut s = PlatformState::Parked;
            for _ in 0..n {
                let (st, pose) = p.update(0.01, healthy, cue);
                let jump = pose
                    .as_array()
                    .iter()
                    .zip(last.as_array())
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                assert!(jump < 0.2 * 1.5 * 0.01 + 1e-12, "soft ramps: {jump}");
                *last = pose;
                s = st;
            }
            s
        }
        assert_eq!(
            run(&mut p, &mut last, &cue, 50, true),
            PlatformState::Engaging
        );
        assert_eq!(
            run(&mut p, &mut last, &cue, 200, true),
            PlatformState::Engaged
        );
        assert!((last.surge - 0.1).abs() < 1e-9 && last.heave.abs() < 1e-9);
        assert_eq!(
            run(&mut p, &mut last, &cue, 150, false),
            PlatformState::Neutral
        );
        assert!(last.surge.abs() < 1e-9, "stale: cues faded to neutral");
        p.command(PlatformCommand::Disengage);
        assert_eq!(
            run(&mut p, &mut last, &cue, 50, true),
            PlatformState::Disengaging
        );
        assert_eq!(
            run(&mut p, &mut last, &cue, 200, true),
            PlatformState::Parked
        );
        assert_eq!(last, park);
    }
}
