//! Auxiliary valve commands -> command channels, independent of the transport.
//!
//! (frame, now) => (valve slots, counters, the command sample to publish). Every accepted
//! frame yields a sample (so the solver hears the bus at the bus's own rate, 10 Hz by the
//! standard). A rejected frame changes nothing: the valve keeps its last good value until
//! its own timeout, so bad input never moves the command. A valve silent for longer than
//! the timeout goes to its fail-safe position (block and float are both spool 0 in the
//! model); with no valve active the sample carries the neutral flag.

use super::CanFrame;
use super::j1939::{
    AUX_VALVES, AuxValveEstimatedFlow, FailSafeMode, FrameError, LimitStatus, ValveState,
    decode_aux_valve_command,
};
use crate::publish::CommandSample;
use sim_ipc::{MAX_CHANNELS, SafetyState};

/// Settings of the valve bridge.
#[derive(Debug, Clone, PartialEq)]
pub struct ValveBridgeConfig {
    /// Command channel and gain of each auxiliary valve (`None`: frames for it are counted
    /// and ignored). Default: valve n -> channel n, gain 1.
    pub valve_channel: [Option<(usize, f64)>; AUX_VALVES as usize],
    /// A valve silent this long goes to its fail-safe position, ns.
    pub timeout_ns: u64,
    /// Engine throttle sent with every sample (valve commands carry none), 0..1.
    pub throttle: f64,
    /// Only frames from this source address, when set.
    pub accept_source: Option<u8>,
    /// Source address of the estimated-flow frames this bridge sends.
    pub source_address: u8,
}

impl Default for ValveBridgeConfig {
    fn default() -> Self {
        let mut valve_channel = [None; AUX_VALVES as usize];
        for (i, v) in valve_channel.iter_mut().enumerate() {
            if i < MAX_CHANNELS {
                *v = Some((i, 1.0));
            }
        }
        ValveBridgeConfig {
            valve_channel,
            // Three missed 100 ms frames.
            timeout_ns: 300_000_000,
            throttle: 0.8,
            accept_source: None,
            source_address: 0xF0,
        }
    }
}

/// What became of the frames, by kind.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ValveCounters {
    pub frames: u64,
    pub accepted: u64,
    pub not_extended: u64,
    pub remote: u64,
    pub unknown_pgn: u64,
    pub wrong_dlc: u64,
    pub out_of_range: u64,
    pub reserved: u64,
    /// Frames for a valve without a channel, or from another source address.
    pub ignored: u64,
    /// Valves that timed out to fail-safe.
    pub timeouts: u64,
    /// Lines or bytes the transport could not parse (slcan, candump).
    pub malformed: u64,
}

impl ValveCounters {
    /// Frames not taken.
    pub fn rejected(&self) -> u64 {
        self.not_extended
            + self.remote
            + self.unknown_pgn
            + self.wrong_dlc
            + self.out_of_range
            + self.reserved
            + self.ignored
    }
}

#[derive(Debug, Clone, Copy)]
struct ValveSlot {
    last_ns: Option<u64>,
    active: bool,
    state: ValveState,
    fail_safe: FailSafeMode,
    spool: f64,
}

/// The valve bridge's state.
#[derive(Debug, Clone)]
pub struct ValveBridge {
    pub config: ValveBridgeConfig,
    valves: [ValveSlot; AUX_VALVES as usize],
    pub counters: ValveCounters,
}

/// The outcome of one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FrameOutcome {
    /// Taken: publish this sample.
    Command(CommandSample),
    /// Valid but not for this bridge (unmapped valve, other source).
    Ignored,
    /// Rejected, with why.
    Rejected(FrameError),
}

impl ValveBridge {
    pub fn new(config: ValveBridgeConfig) -> ValveBridge {
        ValveBridge {
            config,
            valves: [ValveSlot {
                last_ns: None,
                active: false,
                state: ValveState::Block,
                fail_safe: FailSafeMode::Block,
                spool: 0.0,
            }; AUX_VALVES as usize],
            counters: ValveCounters::default(),
        }
    }

    /// Takes one frame received at `now_ns`.
    pub fn on_frame(&mut self, frame: &CanFrame, now_ns: u64) -> FrameOutcome {
        self.counters.frames += 1;
        let cmd = match decode_aux_valve_command(frame) {
            Ok(c) => c,
            Err(e) => {
                let c = &mut self.counters;
                match e {
                    FrameError::NotExtended { .. } => c.not_extended += 1,
                    FrameError::Remote { .. } => c.remote += 1,
                    FrameError::UnknownPgn { .. } => c.unknown_pgn += 1,
                    FrameError::WrongDlc { .. } => c.wrong_dlc += 1,
                    FrameError::FlowOutOfRange { .. }
                    | FrameError::ExtendedFlowOutOfRange { .. } => c.out_of_range += 1,
                    FrameError::ReservedState { .. }
                    | FrameError::ReservedFailSafe { .. }
                    | FrameError::ReservedResolution { .. } => c.reserved += 1,
                }
                return FrameOutcome::Rejected(e);
            }
        };
        let v = usize::from(cmd.valve);
        if self.config.accept_source.is_some_and(|s| s != cmd.source)
            || self.config.valve_channel[v].is_none()
        {
            self.counters.ignored += 1;
            return FrameOutcome::Ignored;
        }
        let slot = &mut self.valves[v];
        if let Some(s) = cmd.state {
            slot.state = s;
        }
        if let Some(f) = cmd.fail_safe {
            slot.fail_safe = f;
        }
        slot.spool = cmd.spool(slot.state);
        slot.last_ns = Some(now_ns);
        slot.active = true;
        self.counters.accepted += 1;
        FrameOutcome::Command(self.sample())
    }

    /// Puts valves silent past the timeout to fail-safe; returns the sample to publish when
    /// one did.
    pub fn poll(&mut self, now_ns: u64) -> Option<CommandSample> {
        let mut changed = false;
        for slot in &mut self.valves {
            if slot.active
                && slot
                    .last_ns
                    .is_some_and(|t| now_ns.saturating_sub(t) > self.config.timeout_ns)
            {
                slot.active = false;
                slot.spool = 0.0;
                slot.state = match slot.fail_safe {
                    FailSafeMode::Block => ValveState::Block,
                    FailSafeMode::Float => ValveState::Float,
                };
                self.counters.timeouts += 1;
                changed = true;
            }
        }
        changed.then(|| self.sample())
    }

    /// Every valve to fail-safe at once (the transport went away).
    pub fn all_to_fail_safe(&mut self) -> CommandSample {
        for slot in &mut self.valves {
            if slot.active {
                slot.active = false;
                slot.spool = 0.0;
                self.counters.timeouts += 1;
            }
        }
        self.sample()
    }

    /// The command from the active valves; neutral when none is active.
    pub fn sample(&self) -> CommandSample {
        let mut s = CommandSample::neutral(self.config.throttle);
        for (slot, map) in self.valves.iter().zip(&self.config.valve_channel) {
            if let (true, Some((ch, gain))) = (slot.active, map) {
                s.channels[*ch] = (slot.spool * gain).clamp(-1.0, 1.0);
                s.neutral = false;
            }
        }
        s
    }

    /// Valves that received a command (they get feedback).
    pub fn seen_valves(&self) -> impl Iterator<Item = u8> + '_ {
        (0..AUX_VALVES).filter(|&v| self.valves[usize::from(v)].last_ns.is_some())
    }

    /// The estimated-flow frame for `valve`: the commanded flow while the solver runs on
    /// fresh commands; zero flow when it is in watchdog neutral or paused, and zero with the
    /// non-recoverable-fault limit status when it is faulted (or no state is known and
    /// `safety` is `None`: then the estimate is the command alone).
    pub fn feedback(&self, valve: u8, safety: Option<SafetyState>) -> CanFrame {
        let slot = &self.valves[usize::from(valve.min(AUX_VALVES - 1))];
        let mut e =
            AuxValveEstimatedFlow::from_spool(valve, slot.spool, slot.state, slot.fail_safe);
        match safety {
            None | Some(SafetyState::Ok) => {}
            Some(SafetyState::WatchdogNeutral) | Some(SafetyState::Paused) => {
                e.extend_percent = 0.0;
                e.retract_percent = 0.0;
            }
            Some(SafetyState::Faulted) => {
                e.extend_percent = 0.0;
                e.retract_percent = 0.0;
                e.limit = LimitStatus::NonRecoverableFault;
            }
        }
        e.encode(self.config.source_address)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::can::j1939::encode_aux_valve_command;

    #[test]
    fn commands_hold_through_bad_frames_and_time_out_to_neutral() {
        let mut b = ValveBridge::new(ValveBridgeConfig::default());
        let f = encode_aux_valve_command(
            1,
            0x80,
            50.0,
            ValveState::Extend,
            FailSafeMode::Block,
            false,
        );
        let FrameOutcome::Command(s) = b.on_frame(&f, 0) else {
            panic!()
        };
        assert!((s.channels[1] - 0.5).abs() < 1e-12 && !s.neutral);
        let mut bad = f;
        bad.data[0] = 0xFF;
        assert!(matches!(b.on_frame(&bad, 10), FrameOutcome::Rejected(_)));
        assert_eq!(
            b.sample().channels[1],
            0.5,
            "a bad frame never moves the command"
        );
        assert_eq!(b.poll(200_000_000), None);
        let s = b.poll(400_000_000).expect("timed out");
        assert!(s.neutral && s.channels[1] == 0.0);
        assert_eq!(b.counters.timeouts, 1);
        assert_eq!(b.counters.out_of_range, 1);
    }

    #[test]
    fn dont_care_keeps_the_state_and_float_is_zero_flow() {
        let mut b = ValveBridge::new(ValveBridgeConfig::default());
        let f = encode_aux_valve_command(
            0,
            0x80,
            40.0,
            ValveState::Retract,
            FailSafeMode::Float,
            false,
        );
        b.on_frame(&f, 0);
        let mut dc = f;
        dc.data[2] |= 0x0F;
        let FrameOutcome::Command(s) = b.on_frame(&dc, 1) else {
            panic!()
        };
        assert!((s.channels[0] + 0.4).abs() < 1e-12);
        let fl =
            encode_aux_valve_command(0, 0x80, 40.0, ValveState::Float, FailSafeMode::Float, false);
        let FrameOutcome::Command(s) = b.on_frame(&fl, 2) else {
            panic!()
        };
        assert_eq!(s.channels[0], 0.0);
    }
}
