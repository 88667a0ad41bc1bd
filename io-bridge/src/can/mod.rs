//! CAN input: one frame type for every transport (SocketCAN, slcan serial line, candump
//! logs), the ISO 11783-7 / J1939 auxiliary valve messages, and the valve-command bridge
//! that turns them into [`sim_ipc::CommandMsg`] samples and answers with estimated
//! flow.
//!
//! - [`j1939`]: 29-bit identifiers, PGN 0xFE30+n (auxiliary valve n command) decoding and
//!   PGN 0xFE10+n (auxiliary valve n estimated flow) encoding; `io-bridge/dbc/iso11783_aux_valves.dbc`
//!   describes the same bytes.
//! - [`candump`]: the two text formats of `candump` (`-L` log lines and the default screen
//!   format).
//! - [`slcan`]: the LAWICEL serial protocol of USB-CAN adapters, as the host speaks it.
//! - [`socketcan_port`]: Linux SocketCAN.
//! - [`valve_bridge`]: decoded commands -> channels, per-valve timeouts, feedback.

pub mod candump;
pub mod j1939;
pub mod run;
pub mod slcan;
pub mod socketcan_port;
pub mod valve_bridge;

use std::fmt;

/// A classical CAN frame (at most 8 data bytes), as every transport delivers it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CanFrame {
    /// 29-bit identifier when `extended`, else 11-bit.
    pub id: u32,
    pub extended: bool,
    /// Remote transmission request (no data).
    pub rtr: bool,
    /// Data length code, 0..=8.
    pub len: u8,
    pub data: [u8; 8],
}

impl CanFrame {
    /// An extended data frame; `None` when `data` is longer than 8 bytes or `id` wider than
    /// 29 bits.
    pub fn extended(id: u32, data: &[u8]) -> Option<CanFrame> {
        if data.len() > 8 || id > 0x1FFF_FFFF {
            return None;
        }
        let mut d = [0u8; 8];
        d[..data.len()].copy_from_slice(data);
        Some(CanFrame {
            id,
            extended: true,
            rtr: false,
            len: data.len() as u8,
            data: d,
        })
    }

    /// The valid data bytes.
    pub fn payload(&self) -> &[u8] {
        &self.data[..usize::from(self.len.min(8))]
    }
}

impl fmt::Display for CanFrame {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.extended {
            write!(f, "{:08X}", self.id)?;
        } else {
            write!(f, "{:03X}", self.id)?;
        }
        if self.rtr {
            return write!(f, "#R");
        }
        write!(f, "#")?;
        for b in self.payload() {
            write!(f, "{b:02X}")?;
        }
        Ok(())
    }
}

/// Parses `n` hex digits.
pub(crate) fn hex_u32(s: &[u8]) -> Option<u32> {
    if s.is_empty() || s.len() > 8 {
        return None;
    }
    let mut v = 0u32;
    for &c in s {
        v = (v << 4) | u32::from(hex_digit(c)?);
    }
    Some(v)
}

pub(crate) fn hex_digit(c: u8) -> Option<u8> {
    match c {
        b'0'..=b'9' => Some(c - b'0'),
        b'a'..=b'f' => Some(c - b'a' + 10),
        b'A'..=b'F' => Some(c - b'A' + 10),
        _ => None,
    }
}

/// Hex pairs to bytes; `None` on an odd count, a non-hex digit or more than 8 bytes.
pub(crate) fn hex_bytes(s: &[u8]) -> Option<([u8; 8], u8)> {
    if !s.len().is_multiple_of(2) || s.len() > 16 {
        return None;
    }
    let mut d = [0u8; 8];
    for (i, pair) in s.chunks(2).enumerate() {
        d[i] = (hex_digit(pair[0])? << 4) | hex_digit(pair[1])?;
    }
    Some((d, (s.len() / 2) as u8))
}
