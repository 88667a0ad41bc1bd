//! The contact state of each pair (harvester paper Fig. 6) and the collision events it emits.
//!
//! (signed distance of the pair this step) => (phase, Begin/End events, counts)
//!
//! Fig. 6 compares the distance `d` between two bodies and its rate `ḋ`: separated, then
//! approaching (`d > 0`, `ḋ < 0`), in contact (`d ≤ 0`, where the normal and tangent forces
//! act), separating (`d > 0` after a contact) and separated again. A penalty contact
//! chatters: a bucket pressed on the hopper edge bounces in and out by fractions of a
//! millimetre. So a contact ends only when the pair has moved apart by more than the
//! release gap; a re-contact while separating (`0 < d ≤ gap`) belongs to the same event. A
//! `Begin` event (with the impact speed along the normal) is what the excavator paper counts
//! for bucket-hopper and boom/arm/bucket-pole collisions.

/// Phase of a pair, Fig. 6.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Phase {
    #[default]
    Separated,
    Approaching,
    InContact,
    Separating,
}

/// Per-pair tracking state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairTrack {
    pub phase: Phase,
    /// Signed distance this step, m; infinite when beyond the prediction distance.
    pub distance: f64,
    /// `ḋ` by finite difference, m/s; 0 when either distance is unknown.
    pub rate: f64,
    /// Time the current contact began, s.
    pub since: f64,
}

impl Default for PairTrack {
    fn default() -> Self {
        PairTrack {
            phase: Phase::Separated,
            distance: f64::INFINITY,
            rate: 0.0,
            since: 0.0,
        }
    }
}

/// What happened to a pair this step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EventKind {
    Begin,
    End,
}

/// A collision event.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactEvent {
    pub time: f64,
    /// Index of the pair in the model.
    pub pair: u32,
    pub kind: EventKind,
    /// Closing speed along the normal at the first contact step, m/s (0 for `End`).
    pub impact_speed: f64,
}

/// Advances a pair's phase from its new signed distance (`None`: beyond the prediction
/// distance). `release_gap` > 0 is the hysteresis.
pub fn advance(
    track: &mut PairTrack,
    distance: Option<f64>,
    h: f64,
    release_gap: f64,
) -> Option<EventKind> {
    let d = distance.unwrap_or(f64::INFINITY);
    track.rate = if d.is_finite() && track.distance.is_finite() {
        (d - track.distance) / h
    } else {
        0.0
    };
    track.distance = d;
    let touching = d < 0.0;
    let (phase, event) = match track.phase {
        Phase::Separated | Phase::Approaching => {
            if touching {
                (Phase::InContact, Some(EventKind::Begin))
            } else if d.is_finite() && track.rate < 0.0 {
                (Phase::Approaching, None)
            } else {
                (Phase::Separated, None)
            }
        }
        Phase::InContact | Phase::Separating => {
            if touching {
                (Phase::InContact, None)
            } else if d > release_gap {
                (Phase::Separated, Some(EventKind::End))
            } else {
                (Phase::Separating, None)
            }
        }
    };
    track.phase = phase;
    event
}

/// The most recent events, fixed capacity (a ring), plus totals.
#[derive(Debug)]
pub struct EventLog {
    pub(crate) ring: Vec<ContactEvent>,
    pub(crate) cap: usize,
    pub(crate) next: usize,
    /// Events ever recorded (including those overwritten).
    pub total: u64,
}

/// A clone keeps the capacity (a plain `Vec` clone would not, and the next push would
/// allocate).
impl Clone for EventLog {
    fn clone(&self) -> Self {
        let mut ring = Vec::with_capacity(self.cap);
        ring.extend_from_slice(&self.ring);
        EventLog {
            ring,
            cap: self.cap,
            next: self.next,
            total: self.total,
        }
    }
}

impl EventLog {
    pub fn with_capacity(n: usize) -> EventLog {
        let cap = n.max(1);
        EventLog {
            ring: Vec::with_capacity(cap),
            cap,
            next: 0,
            total: 0,
        }
    }

    #[inline]
    pub fn push(&mut self, e: ContactEvent) {
        if self.ring.len() < self.cap {
            self.ring.push(e);
        } else {
            self.ring[self.next] = e;
        }
        self.next = (self.next + 1) % self.cap;
        self.total += 1;
    }

    /// Events still held, oldest first.
    pub fn recent(&self) -> impl Iterator<Item = &ContactEvent> {
        let (a, b) = if self.ring.len() < self.cap {
            (&self.ring[..], &self.ring[..0])
        } else {
            (&self.ring[self.next..], &self.ring[..self.next])
        };
        a.iter().chain(b.iter())
    }

    pub fn clear(&mut self) {
        self.ring.clear();
        self.next = 0;
        self.total = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chatter_inside_the_release_gap_is_one_event() {
        let mut t = PairTrack::default();
        let seq = [
            0.1, 0.05, 0.01, -0.001, 0.0005, -0.0002, 0.003, -0.001, 0.02, 0.04, 0.5,
        ];
        let mut begins = 0;
        let mut ends = 0;
        let mut phases = Vec::new();
        for d in seq {
            match advance(&mut t, Some(d), 1e-3, 0.01) {
                Some(EventKind::Begin) => begins += 1,
                Some(EventKind::End) => ends += 1,
                None => {}
            }
            phases.push(t.phase);
        }
        assert_eq!((begins, ends), (1, 1));
        assert_eq!(phases[1], Phase::Approaching);
        assert_eq!(phases[4], Phase::Separating);
        assert_eq!(*phases.last().unwrap(), Phase::Separated);
    }

    #[test]
    fn ring_keeps_the_newest_events() {
        let mut log = EventLog::with_capacity(3);
        for i in 0..5 {
            log.push(ContactEvent {
                time: i as f64,
                pair: 0,
                kind: EventKind::Begin,
                impact_speed: 0.0,
            });
        }
        let t: Vec<f64> = log.recent().map(|e| e.time).collect();
        assert_eq!(t, vec![2.0, 3.0, 4.0]);
        assert_eq!(log.total, 5);
    }
}
