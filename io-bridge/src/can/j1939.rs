//! SAE J1939 / ISO 11783 identifiers and the auxiliary valve messages of ISO 11783-7.
//!
//! Auxiliary valve n command, PGN 0xFE30 + n (65072..65087), 8 bytes, default priority 3,
//! sent every 100 ms while active (SPNs as published for ISO 11783-7):
//!
//! | byte.bit | length | field | scaling |
//! | --- | --- | --- | --- |
//! | 1 | 8 bits | port flow command | 0.4 %/bit, 0..250 = 0..100 % |
//! | 2.1 | 2 bits | resolution mode | 00 standard only, 01 extended and standard valid, 11 don't care |
//! | 3.1 | 4 bits | valve state | 0 block, 1 extend, 2 retract, 3 float, 15 don't care |
//! | 3.7 | 2 bits | fail-safe mode | 00 block, 01 float, 11 don't care |
//! | 4-5 | 16 bits | port flow, extended resolution | 0.0015625 %/bit (0..64000 = 0..100 %), LE |
//!
//! Auxiliary valve n estimated flow, PGN 0xFE10 + n (65040..65055), which this bridge sends
//! back (the layout used here; the DBC file carries the same):
//!
//! | byte.bit | length | field | scaling |
//! | --- | --- | --- | --- |
//! | 1 | 8 bits | extend port estimated flow | 1 %/bit, offset -125 |
//! | 2 | 8 bits | retract port estimated flow | 1 %/bit, offset -125 |
//! | 3.1 | 2 bits | fail-safe mode | as in the command |
//! | 3.5 | 4 bits | valve state | as in the command, 14 error |
//! | 4.6 | 3 bits | limit status | 0 not limited, 6 non-recoverable fault, 7 n/a |
//!
//! Unused bits are sent as 1 ("not available").

use super::CanFrame;
use std::fmt;

/// PGN of auxiliary valve 0 command; valve n is `+ n`.
pub const AUX_VALVE_COMMAND_PGN: u32 = 0xFE30;
/// PGN of auxiliary valve 0 estimated flow; valve n is `+ n`.
pub const AUX_VALVE_ESTIMATED_FLOW_PGN: u32 = 0xFE10;
/// Auxiliary valves (0..=15).
pub const AUX_VALVES: u8 = 16;

/// The parts of a 29-bit J1939 identifier.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct J1939Id {
    pub priority: u8,
    /// Parameter group number (PDU1: destination byte cleared).
    pub pgn: u32,
    pub source: u8,
    /// Destination address (PDU1 formats only).
    pub destination: Option<u8>,
}

impl J1939Id {
    /// Splits a 29-bit identifier.
    pub fn parse(id: u32) -> J1939Id {
        let priority = ((id >> 26) & 0x7) as u8;
        let dp = (id >> 24) & 0x3;
        let pf = (id >> 16) & 0xFF;
        let ps = (id >> 8) & 0xFF;
        let source = (id & 0xFF) as u8;
        if pf < 240 {
            J1939Id {
                priority,
                pgn: (dp << 16) | (pf << 8),
                source,
                destination: Some(ps as u8),
            }
        } else {
            J1939Id {
                priority,
                pgn: (dp << 16) | (pf << 8) | ps,
                source,
                destination: None,
            }
        }
    }

    /// The 29-bit identifier of a PDU2 (broadcast) message.
    pub fn pdu2(priority: u8, pgn: u32, source: u8) -> u32 {
        (u32::from(priority & 7) << 26) | ((pgn & 0x3FFFF) << 8) | u32::from(source)
    }
}

/// Valve state (command and feedback).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ValveState {
    Block = 0,
    Extend = 1,
    Retract = 2,
    Float = 3,
}

/// Fail-safe mode: what the valve does when commands stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FailSafeMode {
    Block = 0,
    Float = 1,
}

/// A decoded auxiliary valve command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AuxValveCommand {
    /// Valve number 0..=15.
    pub valve: u8,
    pub source: u8,
    /// Port flow, 0..100 % of full flow (extended resolution when given).
    pub flow_percent: f64,
    /// Whether the flow came from the extended-resolution field.
    pub extended_resolution: bool,
    /// `None`: "don't care", keep the present state.
    pub state: Option<ValveState>,
    /// `None`: "don't care".
    pub fail_safe: Option<FailSafeMode>,
}

impl AuxValveCommand {
    /// The spool reference -1..1: + extend, - retract, 0 block and float (the model's
    /// valves have no float position; float is reported back as such).
    pub fn spool(&self, state: ValveState) -> f64 {
        let f = self.flow_percent / 100.0;
        match state {
            ValveState::Extend => f,
            ValveState::Retract => -f,
            ValveState::Block | ValveState::Float => 0.0,
        }
    }
}

/// Why a frame was not taken. Every variant is `Copy`, so rejecting allocates nothing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameError {
    /// An 11-bit frame (J1939 uses 29-bit identifiers only).
    NotExtended { id: u32 },
    /// A remote frame.
    Remote { id: u32 },
    /// A PGN this bridge does not read.
    UnknownPgn { pgn: u32, source: u8 },
    /// Fewer or more than 8 data bytes.
    WrongDlc { pgn: u32, dlc: u8 },
    /// Port flow above 250 (100 %): 0xFE error indicator, 0xFF not available, or reserved.
    FlowOutOfRange { valve: u8, raw: u8 },
    /// Extended-resolution flow above 64000 (100 %).
    ExtendedFlowOutOfRange { valve: u8, raw: u16 },
    /// Valve state 4..=14 (reserved).
    ReservedState { valve: u8, raw: u8 },
    /// Fail-safe mode 10 (reserved).
    ReservedFailSafe { valve: u8 },
    /// Resolution mode 10 (reserved).
    ReservedResolution { valve: u8 },
}

impl fmt::Display for FrameError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            FrameError::NotExtended { id } => write!(
                f,
                "11-bit frame 0x{id:03X} ignored: ISO 11783 valve commands use 29-bit identifiers"
            ),
            FrameError::Remote { id } => write!(f, "remote frame 0x{id:08X} ignored"),
            FrameError::UnknownPgn { pgn, source } => write!(
                f,
                "PGN 0x{pgn:04X} ({pgn}) from 0x{source:02X} is not an auxiliary valve command \
                 (0xFE30..0xFE3F)"
            ),
            FrameError::WrongDlc { pgn, dlc } => write!(
                f,
                "PGN 0x{pgn:04X} with {dlc} data bytes rejected: the message has 8"
            ),
            FrameError::FlowOutOfRange { valve, raw } => write!(
                f,
                "valve {valve}: port flow byte {raw} (0x{raw:02X}) rejected: 0..250 is 0..100 % \
                 (0xFE error, 0xFF not available)"
            ),
            FrameError::ExtendedFlowOutOfRange { valve, raw } => write!(
                f,
                "valve {valve}: extended-resolution flow {raw} rejected: 0..64000 is 0..100 %"
            ),
            FrameError::ReservedState { valve, raw } => write!(
                f,
                "valve {valve}: valve state {raw} is reserved (0 block, 1 extend, 2 retract, 3 \
                 float, 15 don't care)"
            ),
            FrameError::ReservedFailSafe { valve } => {
                write!(f, "valve {valve}: fail-safe mode 10b is reserved")
            }
            FrameError::ReservedResolution { valve } => {
                write!(f, "valve {valve}: resolution mode 10b is reserved")
            }
        }
    }
}

impl std::error::Error for FrameError {}

/// Decodes an auxiliary valve command frame; anything else is a [`FrameError`].
pub fn decode_aux_valve_command(frame: &CanFrame) -> Result<AuxValveCommand, FrameError> {
    if !frame.extended {
        return Err(FrameError::NotExtended { id: frame.id });
    }
    if frame.rtr {
        return Err(FrameError::Remote { id: frame.id });
    }
    let id = J1939Id::parse(frame.id);
    if !(AUX_VALVE_COMMAND_PGN..AUX_VALVE_COMMAND_PGN + u32::from(AUX_VALVES)).contains(&id.pgn) {
        return Err(FrameError::UnknownPgn {
            pgn: id.pgn,
            source: id.source,
        });
    }
    let valve = (id.pgn - AUX_VALVE_COMMAND_PGN) as u8;
    if frame.len != 8 {
        return Err(FrameError::WrongDlc {
            pgn: id.pgn,
            dlc: frame.len,
        });
    }
    let d = &frame.data;
    let raw_flow = d[0];
    if raw_flow > 250 {
        return Err(FrameError::FlowOutOfRange {
            valve,
            raw: raw_flow,
        });
    }
    let resolution = d[1] & 0x3;
    let state_raw = d[2] & 0xF;
    let fail_raw = (d[2] >> 6) & 0x3;
    let state = match state_raw {
        0 => Some(ValveState::Block),
        1 => Some(ValveState::Extend),
        2 => Some(ValveState::Retract),
        3 => Some(ValveState::Float),
        15 => None,
        raw => return Err(FrameError::ReservedState { valve, raw }),
    };
    let fail_safe = match fail_raw {
        0 => Some(FailSafeMode::Block),
        1 => Some(FailSafeMode::Float),
        3 => None,
        _ => return Err(FrameError::ReservedFailSafe { valve }),
    };
    let ext_raw = u16::from_le_bytes([d[3], d[4]]);
    let (flow_percent, extended_resolution) = match resolution {
        0 | 3 => (f64::from(raw_flow) * 0.4, false),
        1 if ext_raw == 0xFFFF => (f64::from(raw_flow) * 0.4, false),
        1 if ext_raw > 64000 => {
            return Err(FrameError::ExtendedFlowOutOfRange {
                valve,
                raw: ext_raw,
            });
        }
        1 => (f64::from(ext_raw) * 0.0015625, true),
        _ => return Err(FrameError::ReservedResolution { valve }),
    };
    Ok(AuxValveCommand {
        valve,
        source: id.source,
        flow_percent,
        extended_resolution,
        state,
        fail_safe,
    })
}

/// Limit status of the estimated-flow message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LimitStatus {
    NotLimited = 0,
    OperatorLimited = 1,
    LimitedHigh = 2,
    LimitedLow = 3,
    NonRecoverableFault = 6,
    NotAvailable = 7,
}

/// What the bridge reports for one valve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AuxValveEstimatedFlow {
    pub valve: u8,
    /// Flow through the extend port, -125..125 % (negative: returning).
    pub extend_percent: f64,
    /// Flow through the retract port, -125..125 %.
    pub retract_percent: f64,
    pub fail_safe: FailSafeMode,
    /// `None` reports the error indication (14).
    pub state: Option<ValveState>,
    pub limit: LimitStatus,
}

impl AuxValveEstimatedFlow {
    /// The estimate for a spool reference -1..1 (+ extend): the flow follows the command,
    /// the other port returns the same flow.
    pub fn from_spool(valve: u8, spool: f64, state: ValveState, fail_safe: FailSafeMode) -> Self {
        let p = (spool.clamp(-1.0, 1.0) * 100.0).round();
        AuxValveEstimatedFlow {
            valve,
            extend_percent: p,
            retract_percent: -p,
            fail_safe,
            state: Some(state),
            limit: LimitStatus::NotLimited,
        }
    }

    /// The frame from `source`, priority 3.
    pub fn encode(&self, source: u8) -> CanFrame {
        let pgn = AUX_VALVE_ESTIMATED_FLOW_PGN + u32::from(self.valve.min(AUX_VALVES - 1));
        let pct = |p: f64| (p.clamp(-125.0, 125.0).round() + 125.0) as u8;
        let state = self.state.map_or(14, |s| s as u8);
        let data = [
            pct(self.extend_percent),
            pct(self.retract_percent),
            (self.fail_safe as u8) | 0x0C | (state << 4),
            ((self.limit as u8) << 5) | 0x1F,
            0xFF,
            0xFF,
            0xFF,
            0xFF,
        ];
        CanFrame {
            id: J1939Id::pdu2(3, pgn, source),
            extended: true,
            rtr: false,
            len: 8,
            data,
        }
    }
}

/// The command frame for `valve` (for tools and tests): flow in %, priority 3.
pub fn encode_aux_valve_command(
    valve: u8,
    source: u8,
    flow_percent: f64,
    state: ValveState,
    fail_safe: FailSafeMode,
    extended: bool,
) -> CanFrame {
    let f = flow_percent.clamp(0.0, 100.0);
    let ext = if extended {
        ((f / 0.0015625).round() as u16).to_le_bytes()
    } else {
        [0xFF, 0xFF]
    };
    let data = [
        (f / 0.4).round() as u8,
        0xFC | u8::from(extended),
        (state as u8) | 0x30 | ((fail_safe as u8) << 6),
        ext[0],
        ext[1],
        0xFF,
        0xFF,
        0xFF,
    ];
    CanFrame {
        id: J1939Id::pdu2(
            3,
            AUX_VALVE_COMMAND_PGN + u32::from(valve % AUX_VALVES),
            source,
        ),
        extended: true,
        rtr: false,
        len: 8,
        data,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identifiers_split_into_priority_pgn_and_source() {
        let id = J1939Id::parse(0x0CFE_3180);
        assert_eq!((id.priority, id.pgn, id.source), (3, 0xFE31, 0x80));
        assert_eq!(id.destination, None);
        let pdu1 = J1939Id::parse(0x18EA_0080);
        assert_eq!((pdu1.pgn, pdu1.destination), (0xEA00, Some(0x00)));
        assert_eq!(J1939Id::pdu2(3, 0xFE31, 0x80), 0x0CFE_3180);
    }

    #[test]
    fn command_round_trips_in_both_resolutions() {
        for (ext, flow) in [(false, 60.0), (true, 37.5)] {
            let f = encode_aux_valve_command(
                2,
                0x21,
                flow,
                ValveState::Retract,
                FailSafeMode::Float,
                ext,
            );
            let c = decode_aux_valve_command(&f).unwrap();
            assert_eq!(c.valve, 2);
            assert_eq!(c.source, 0x21);
            assert_eq!(c.extended_resolution, ext);
            assert!((c.flow_percent - flow).abs() < 0.21, "{c:?}");
            assert_eq!(c.state, Some(ValveState::Retract));
            assert_eq!(c.fail_safe, Some(FailSafeMode::Float));
            assert!((c.spool(ValveState::Retract) + flow / 100.0).abs() < 0.003);
        }
    }

    #[test]
    fn bad_frames_are_named_errors() {
        let good = encode_aux_valve_command(
            1,
            0x80,
            50.0,
            ValveState::Extend,
            FailSafeMode::Block,
            false,
        );
        let mut f = good;
        f.len = 5;
        assert!(matches!(
            decode_aux_valve_command(&f),
            Err(FrameError::WrongDlc { dlc: 5, .. })
        ));
        let mut f = good;
        f.data[0] = 0xFE;
        let e = decode_aux_valve_command(&f).unwrap_err();
        assert!(e.to_string().contains("0..250"), "{e}");
        let mut f = good;
        f.data[2] = (f.data[2] & 0xF0) | 7;
        assert!(matches!(
            decode_aux_valve_command(&f),
            Err(FrameError::ReservedState { raw: 7, .. })
        ));
        let mut f = good;
        f.id = J1939Id::pdu2(3, 0xFEF1, 0x00);
        assert!(matches!(
            decode_aux_valve_command(&f),
            Err(FrameError::UnknownPgn { pgn: 0xFEF1, .. })
        ));
        let mut f = good;
        f.extended = false;
        assert!(matches!(
            decode_aux_valve_command(&f),
            Err(FrameError::NotExtended { .. })
        ));
        let mut f = good;
        f.data[1] = 0xFD;
        f.data[3] = 0x01;
        f.data[4] = 0xFB; // 64257 > 64000
        assert!(matches!(
            decode_aux_valve_command(&f),
            Err(FrameError::ExtendedFlowOutOfRange { .. })
        ));
    }

    #[test]
    fn estimated_flow_encodes_ports_with_offset() {
        let e = AuxValveEstimatedFlow::from_spool(3, 0.6, ValveState::Extend, FailSafeMode::Block);
        let f = e.encode(0x90);
        assert_eq!(J1939Id::parse(f.id).pgn, 0xFE13);
        assert_eq!(f.data[0], 185);
        assert_eq!(f.data[1], 65);
        assert_eq!(f.data[2] >> 4, 1);
        assert_eq!(f.data[3] >> 5, 0);
    }
}
