//! The solver's command input: every received [`CommandMsg`] is checked and counted before
//! anything of it reaches physics, and a watchdog puts the machine to neutral when commands
//! stop. (CommandMsg, now) => (Command, SafetyState, counters). No allocation.
//!
//! - A message whose header is not this layout is rejected whole.
//! - A NaN or infinite channel or throttle becomes neutral (0) and is counted as non-finite;
//!   a finite value outside its range (channels -1..1, throttle 0..1) is clamped and counted.
//!   Each value is counted once, when its message is taken (`sim::step` clamps again and
//!   would count every step the command is held).
//! - Gaps in `seq` count as lost, per publisher ([`CommandMsg::publisher_id`]): the last
//!   `seq` of the [`PUBLISHER_SLOTS`] most recently heard publishers is kept in a fixed table
//!   (the least recently heard one makes room for a new one). A `seq` that does not increase,
//!   or jumps ahead by more than [`MAX_SEQ_GAP`], is a restart of that publisher and starts a
//!   new sequence, never a loss. Every counter saturates; nothing here can overflow, whatever
//!   a peer sends. Commands the solver passed over for a newer one ([`CommandGate::skip`])
//!   advance their publisher's sequence without being taken.
//! - Watchdog: with no fresh command for `timeout_ns`, every channel is neutral and the
//!   throttle idle (0), [`SafetyState::WatchdogNeutral`] is reported and a trip is counted
//!   (once per silence). Before the first command the state is neutral too, without a trip.
//! - [`COMMAND_FLAG_NEUTRAL`] gives neutral channels while set (the operator's own stop).
//! - Channel malfunctions (issue 21, [`ChannelFault`]): a frozen channel (a joystick axis or
//!   CAN valve command stuck) keeps the value it had when it froze, a lost one is neutral;
//!   they act on the operator's command only (the watchdog and the neutral flag still put
//!   every channel to neutral).

use sim_ipc::{COMMAND_FLAG_NEUTRAL, CommandMsg, Message, SafetyState};
use sim_physics::data::MAX_CHANNELS;
use sim_physics::step::Command;

/// A malfunction of one command channel.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum ChannelFault {
    #[default]
    Healthy,
    /// Holds this value whatever the operator commands.
    Frozen(f64),
    /// Lost (no message from the axis or the CAN valve command): neutral.
    Lost,
}

/// Counters of the command path (cumulative over the process).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CommandCounters {
    /// Messages taken.
    pub received: u64,
    /// Messages never seen (gaps in `seq`).
    pub lost: u64,
    /// Values that were NaN or infinite (made neutral).
    pub nonfinite: u64,
    /// Values out of range (clamped).
    pub clamped: u64,
    /// Messages rejected whole (wrong layout header).
    pub rejected: u64,
    /// Times the watchdog put the machine to neutral.
    pub watchdog_trips: u64,
}

/// The newest accepted command and what is known about it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Taken {
    /// Checked channels and throttle.
    pub command: Command,
    pub seq: u64,
    pub send_time_ns: u64,
    /// `CLOCK_MONOTONIC` ns when the solver took it.
    pub recv_ns: u64,
    pub source: u32,
    pub flags: u32,
}

/// Publishers whose sequence the gate follows at once (the command service allows 4).
pub const PUBLISHER_SLOTS: usize = 8;

/// A larger jump ahead in one publisher's `seq` is a restart (or a corrupt number), not loss.
pub const MAX_SEQ_GAP: u64 = 1 << 32;

/// One publisher's sequence.
#[derive(Debug, Clone, Copy, Default)]
struct SeqSlot {
    publisher: u32,
    seq: u64,
    /// Gate-wide count of the message that last used the slot (0: free).
    heard: u64,
}

/// Checks, counts and holds the newest command; see the module docs.
#[derive(Debug, Clone)]
pub struct CommandGate {
    timeout_ns: u64,
    last: Option<Taken>,
    tripped: bool,
    slots: [SeqSlot; PUBLISHER_SLOTS],
    heard: u64,
    pub counters: CommandCounters,
    /// Per channel: its malfunction, if any.
    pub channel_faults: [ChannelFault; MAX_CHANNELS],
}

/// `x` clamped into `lo..=hi`, NaN/inf to `neutral`; counts into `(nonfinite, clamped)`.
fn check(x: f64, lo: f64, hi: f64, neutral: f64, counts: &mut (u64, u64)) -> f64 {
    if !x.is_finite() {
        counts.0 = counts.0.saturating_add(1);
        neutral
    } else if x < lo || x > hi {
        counts.1 = counts.1.saturating_add(1);
        x.clamp(lo, hi)
    } else {
        x
    }
}

/// The channels and throttle of a message as the physics' [`Command`], unchecked (the
/// step's command check clamps and counts; [`sanitize`] checks here).
pub fn command_of(msg: &CommandMsg) -> Command {
    Command {
        channels: msg.channels,
        throttle: msg.throttle,
    }
}

/// The checked command of a message and its (non-finite, clamped) counts.
pub fn sanitize(msg: &CommandMsg) -> (Command, u64, u64) {
    let mut counts = (0, 0);
    let mut c = Command::default();
    for (dst, &src) in c.channels.iter_mut().zip(&msg.channels) {
        *dst = check(src, -1.0, 1.0, 0.0, &mut counts);
    }
    c.throttle = check(msg.throttle, 0.0, 1.0, 0.0, &mut counts);
    (c, counts.0, counts.1)
}

impl CommandGate {
    /// A gate whose watchdog trips after `timeout_ns` without a command.
    pub fn new(timeout_ns: u64) -> CommandGate {
        CommandGate {
            timeout_ns,
            last: None,
            tripped: false,
            slots: [SeqSlot::default(); PUBLISHER_SLOTS],
            heard: 0,
            counters: CommandCounters::default(),
            channel_faults: [ChannelFault::Healthy; MAX_CHANNELS],
        }
    }

    /// Follows `publisher`'s sequence to `seq`: counts the gap since its last message as
    /// lost, unless it is a restart (see the module docs).
    fn follow(&mut self, publisher: u32, seq: u64) {
        self.heard = self.heard.wrapping_add(1).max(1);
        let slot = match self
            .slots
            .iter()
            .position(|s| s.heard != 0 && s.publisher == publisher)
        {
            Some(i) => {
                let prev = self.slots[i].seq;
                if seq > prev {
                    let gap = seq - prev - 1;
                    if gap <= MAX_SEQ_GAP {
                        self.counters.lost = self.counters.lost.saturating_add(gap);
                    }
                }
                i
            }
            None => {
                // A publisher not heard before (or forgotten): its first message starts the
                // sequence. It takes a free slot, else the least recently heard one's.
                let (i, _) = self
                    .slots
                    .iter()
                    .enumerate()
                    .min_by_key(|(_, s)| s.heard)
                    .unwrap_or((0, &self.slots[0]));
                i
            }
        };
        self.slots[slot] = SeqSlot {
            publisher,
            seq,
            heard: self.heard,
        };
    }

    /// A message the solver received but passed over for a newer one: its publisher's
    /// sequence advances (so the next message of that publisher is no false loss), nothing
    /// else changes. A message of another layout is ignored here (it is counted when taken).
    pub fn skip(&mut self, msg: &CommandMsg) {
        if msg.layout_matches() {
            self.follow(msg.publisher_id, msg.seq);
        }
    }

    /// The watchdog timeout, ns.
    pub fn timeout_ns(&self) -> u64 {
        self.timeout_ns
    }

    /// Takes a received message at `now_ns`.
    pub fn take(&mut self, msg: &CommandMsg, now_ns: u64) {
        if !msg.layout_matches() {
            self.counters.rejected = self.counters.rejected.saturating_add(1);
            return;
        }
        self.follow(msg.publisher_id, msg.seq);
        let (command, nonfinite, clamped) = sanitize(msg);
        let c = &mut self.counters;
        c.received = c.received.saturating_add(1);
        c.nonfinite = c.nonfinite.saturating_add(nonfinite);
        c.clamped = c.clamped.saturating_add(clamped);
        self.tripped = false;
        self.last = Some(Taken {
            command,
            seq: msg.seq,
            send_time_ns: msg.send_time_ns,
            recv_ns: now_ns,
            source: msg.source,
            flags: msg.flags,
        });
    }

    /// The newest accepted command, if any (also while the watchdog holds neutral).
    pub fn last(&self) -> Option<&Taken> {
        self.last.as_ref()
    }

    /// The command to step with at `now_ns` and whether the watchdog holds neutral.
    pub fn effective(&mut self, now_ns: u64) -> (Command, SafetyState) {
        let Some(last) = &self.last else {
            return (Command::default(), SafetyState::WatchdogNeutral);
        };
        if now_ns.saturating_sub(last.recv_ns) > self.timeout_ns {
            if !self.tripped {
                self.tripped = true;
                self.counters.watchdog_trips = self.counters.watchdog_trips.saturating_add(1);
            }
            return (Command::default(), SafetyState::WatchdogNeutral);
        }
        if last.flags & COMMAND_FLAG_NEUTRAL != 0 {
            return (Command::default(), SafetyState::Ok);
        }
        let mut c = last.command;
        for (x, f) in c.channels.iter_mut().zip(&self.channel_faults) {
            match *f {
                ChannelFault::Healthy => {}
                ChannelFault::Frozen(v) => *x = v,
                ChannelFault::Lost => *x = 0.0,
            }
        }
        (c, SafetyState::Ok)
    }

    /// Freezes `channel` at the value the operator commands now (0 before any command);
    /// false if there is no such channel.
    pub fn freeze_channel(&mut self, channel: usize) -> bool {
        let Some(f) = self.channel_faults.get_mut(channel) else {
            return false;
        };
        let now = match (&self.last, *f) {
            (_, ChannelFault::Frozen(v)) => v,
            (Some(t), _) if t.flags & COMMAND_FLAG_NEUTRAL == 0 => t.command.channels[channel],
            _ => 0.0,
        };
        *f = ChannelFault::Frozen(now);
        true
    }

    /// Sets `channel`'s malfunction; false if there is no such channel.
    pub fn set_channel_fault(&mut self, channel: usize, fault: ChannelFault) -> bool {
        match self.channel_faults.get_mut(channel) {
            Some(f) => {
                *f = fault;
                true
            }
            None => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn msg(seq: u64, ch0: f64) -> CommandMsg {
        let mut m = CommandMsg::new();
        m.seq = seq;
        m.channels[0] = ch0;
        m.throttle = 0.5;
        m
    }

    #[test]
    fn a_frozen_channel_holds_its_value_and_a_lost_one_is_neutral_until_cleared() {
        let mut g = CommandGate::new(100);
        let mut m = msg(1, 0.6);
        m.channels[1] = -0.4;
        g.take(&m, 0);
        assert!(g.freeze_channel(0));
        assert!(g.set_channel_fault(1, ChannelFault::Lost));
        assert!(!g.freeze_channel(MAX_CHANNELS));
        let mut m = msg(2, -0.9);
        m.channels[1] = 0.8;
        m.channels[2] = 0.3;
        g.take(&m, 10);
        let (c, s) = g.effective(20);
        assert_eq!(s, SafetyState::Ok);
        assert_eq!(
            &c.channels[..3],
            &[0.6, 0.0, 0.3],
            "frozen at 0.6, lost, healthy"
        );
        // The watchdog still wins.
        assert_eq!(g.effective(500).0, Command::default());
        g.take(&msg(3, -0.9), 600);
        g.set_channel_fault(0, ChannelFault::Healthy);
        g.set_channel_fault(1, ChannelFault::Healthy);
        assert_eq!(g.effective(601).0.channels[0], -0.9);
    }

    #[test]
    fn bad_values_are_counted_once_and_never_pass() {
        let mut g = CommandGate::new(100);
        let mut m = msg(1, f64::NAN);
        m.channels[1] = f64::INFINITY;
        m.channels[2] = 1e300;
        m.channels[3] = -7.0;
        m.throttle = f64::NEG_INFINITY;
        g.take(&m, 0);
        for t in 0..5 {
            let (c, s) = g.effective(t);
            assert_eq!(s, SafetyState::Ok);
            assert_eq!(&c.channels[..4], &[0.0, 0.0, 1.0, -1.0]);
            assert_eq!(c.throttle, 0.0);
        }
        assert_eq!((g.counters.nonfinite, g.counters.clamped), (3, 2));
    }

    #[test]
    fn watchdog_trips_once_per_silence_and_recovers() {
        let mut g = CommandGate::new(100);
        assert_eq!(g.effective(0).1, SafetyState::WatchdogNeutral);
        assert_eq!(
            g.counters.watchdog_trips, 0,
            "no trip before the first command"
        );
        g.take(&msg(1, 0.5), 10);
        assert_eq!(
            g.effective(110),
            (command_of(&msg(1, 0.5)), SafetyState::Ok)
        );
        let (c, s) = g.effective(111);
        assert_eq!((c, s), (Command::default(), SafetyState::WatchdogNeutral));
        g.effective(500);
        assert_eq!(g.counters.watchdog_trips, 1);
        g.take(&msg(2, 0.5), 600);
        assert_eq!(g.effective(601).1, SafetyState::Ok);
        g.effective(1000);
        assert_eq!(g.counters.watchdog_trips, 2);
    }

    #[test]
    fn gaps_are_lost_and_a_restarted_client_is_not() {
        let mut g = CommandGate::new(100);
        g.take(&msg(1, 0.0), 0);
        g.take(&msg(5, 0.0), 1);
        assert_eq!(g.counters.lost, 3);
        g.take(&msg(1, 0.0), 2);
        g.take(&msg(2, 0.0), 3);
        assert_eq!((g.counters.lost, g.counters.received), (3, 4));
        let mut bad = msg(3, 0.0);
        bad.layout_version = 99;
        g.take(&bad, 4);
        assert_eq!((g.counters.rejected, g.last().map(|t| t.seq)), (1, Some(2)));
        let mut neutral = msg(4, 0.9);
        neutral.flags = COMMAND_FLAG_NEUTRAL;
        g.take(&neutral, 5);
        assert_eq!(g.effective(6), (Command::default(), SafetyState::Ok));
    }

    fn from(publisher: u32, seq: u64) -> CommandMsg {
        let mut m = msg(seq, 0.1);
        m.publisher_id = publisher;
        m
    }

    #[test]
    fn a_seq_of_2_pow_64_minus_1_after_1_is_a_restart_not_a_loss() {
        let mut g = CommandGate::new(100);
        g.take(&msg(1, 0.0), 0);
        g.take(&msg(u64::MAX, 0.0), 1);
        assert_eq!(g.counters.lost, 0, "a jump of 2^64 - 2 is no loss");
        // Back to small numbers and up to the top again, many times: no overflow (this is
        // built with overflow checks), no loss.
        for i in 0..1000 {
            g.take(&msg(1, 0.0), 2 + 2 * i);
            g.take(&msg(u64::MAX, 0.0), 3 + 2 * i);
        }
        g.take(&msg(u64::MAX, 0.0), 3000);
        g.take(&msg(1, 0.0), 3001);
        g.take(&msg(3, 0.0), 3002);
        assert_eq!((g.counters.lost, g.counters.received), (1, 2005));
        // A real gap just under the bound still counts.
        g.take(&msg(3 + MAX_SEQ_GAP + 1, 0.0), 3003);
        assert_eq!(g.counters.lost, 1 + MAX_SEQ_GAP);
    }

    #[test]
    fn four_interleaved_publishers_each_keep_their_own_sequence() {
        let mut g = CommandGate::new(100);
        // Four publishers at very different seq, interleaved message by message.
        let base = [1u64, 1_000_000, 5, 40_000_000_000];
        for round in 0..1000u64 {
            for (p, b) in base.iter().enumerate() {
                g.take(&from(p as u32 + 1, b + round), round);
            }
        }
        assert_eq!((g.counters.lost, g.counters.received), (0, 4000));
        // A real gap in one of them is counted, once.
        g.take(&from(3, base[2] + 1000 + 7), 2000);
        assert_eq!(g.counters.lost, 7);
        // Passed-over messages advance their publisher without being taken.
        g.skip(&from(1, base[0] + 1000));
        g.take(&from(1, base[0] + 1001), 2001);
        assert_eq!((g.counters.lost, g.counters.received), (7, 4002));
    }

    #[test]
    fn more_publishers_than_slots_forget_the_least_recently_heard() {
        let mut g = CommandGate::new(100);
        for p in 0..(PUBLISHER_SLOTS as u32 + 3) {
            g.take(&from(p + 1, 100), u64::from(p));
        }
        // Publisher 1 was forgotten: its next message starts a new sequence.
        g.take(&from(1, 200), 50);
        // The newest one is still followed.
        let newest = PUBLISHER_SLOTS as u32 + 3;
        g.take(&from(newest, 105), 51);
        assert_eq!(g.counters.lost, 4);
    }

    #[test]
    fn a_seq_going_backwards_is_a_restart_of_that_publisher_only() {
        let mut g = CommandGate::new(100);
        g.take(&from(7, 500), 0);
        g.take(&from(8, 10), 1);
        g.take(&from(7, 3), 2); // 7 restarted
        g.take(&from(7, 4), 3);
        g.take(&from(8, 11), 4);
        g.take(&from(7, 4), 5); // a duplicate: no loss either
        assert_eq!((g.counters.lost, g.counters.received), (0, 6));
        g.take(&from(8, 14), 6);
        assert_eq!(g.counters.lost, 2);
    }
}
