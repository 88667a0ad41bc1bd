//! The kernel's `struct input_event` on 64-bit Linux: `timeval` (two i64: s, µs), `u16 type`,
//! `u16 code`, `i32 value`, 24 bytes, native (little-endian) byte order. A recorded stream is
//! these records back to back (what `cat /dev/input/eventN > file` writes).

/// Bytes of one record.
pub const RECORD_LEN: usize = 24;

pub const EV_SYN: u16 = 0x00;
pub const EV_KEY: u16 = 0x01;
pub const EV_ABS: u16 = 0x03;
pub const SYN_REPORT: u16 = 0;
pub const SYN_DROPPED: u16 = 3;

/// One event.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct InputEvent {
    /// Kernel timestamp, µs.
    pub time_us: i64,
    pub kind: u16,
    pub code: u16,
    pub value: i32,
}

impl InputEvent {
    pub fn from_record(r: &[u8; RECORD_LEN]) -> InputEvent {
        let i64_at = |o: usize| {
            let mut b = [0u8; 8];
            b.copy_from_slice(&r[o..o + 8]);
            i64::from_le_bytes(b)
        };
        let sec = i64_at(0);
        let usec = i64_at(8);
        InputEvent {
            time_us: sec.saturating_mul(1_000_000).saturating_add(usec),
            kind: u16::from_le_bytes([r[16], r[17]]),
            code: u16::from_le_bytes([r[18], r[19]]),
            value: i32::from_le_bytes([r[20], r[21], r[22], r[23]]),
        }
    }

    pub fn to_record(&self) -> [u8; RECORD_LEN] {
        let mut r = [0u8; RECORD_LEN];
        r[0..8].copy_from_slice(&self.time_us.div_euclid(1_000_000).to_le_bytes());
        r[8..16].copy_from_slice(&self.time_us.rem_euclid(1_000_000).to_le_bytes());
        r[16..18].copy_from_slice(&self.kind.to_le_bytes());
        r[18..20].copy_from_slice(&self.code.to_le_bytes());
        r[20..24].copy_from_slice(&self.value.to_le_bytes());
        r
    }
}

/// The records of a stream, and how many trailing bytes did not make a whole record.
pub fn parse_stream(bytes: &[u8]) -> (Vec<InputEvent>, usize) {
    let mut out = Vec::with_capacity(bytes.len() / RECORD_LEN);
    let mut chunks = bytes.chunks_exact(RECORD_LEN);
    for c in &mut chunks {
        let mut r = [0u8; RECORD_LEN];
        r.copy_from_slice(c);
        out.push(InputEvent::from_record(&r));
    }
    (out, chunks.remainder().len())
}

/// Kernel names of the axis and button codes a mapping may use (`input-event-codes.h`).
pub const ABS_CODES: &[(&str, u16)] = &[
    ("ABS_X", 0x00),
    ("ABS_Y", 0x01),
    ("ABS_Z", 0x02),
    ("ABS_RX", 0x03),
    ("ABS_RY", 0x04),
    ("ABS_RZ", 0x05),
    ("ABS_THROTTLE", 0x06),
    ("ABS_RUDDER", 0x07),
    ("ABS_WHEEL", 0x08),
    ("ABS_GAS", 0x09),
    ("ABS_BRAKE", 0x0a),
    ("ABS_HAT0X", 0x10),
    ("ABS_HAT0Y", 0x11),
    ("ABS_HAT1X", 0x12),
    ("ABS_HAT1Y", 0x13),
];

/// Button codes.
pub const KEY_CODES: &[(&str, u16)] = &[
    ("BTN_TRIGGER", 0x120),
    ("BTN_THUMB", 0x121),
    ("BTN_THUMB2", 0x122),
    ("BTN_TOP", 0x123),
    ("BTN_TOP2", 0x124),
    ("BTN_PINKIE", 0x125),
    ("BTN_BASE", 0x126),
    ("BTN_BASE2", 0x127),
    ("BTN_BASE3", 0x128),
    ("BTN_BASE4", 0x129),
    ("BTN_BASE5", 0x12a),
    ("BTN_BASE6", 0x12b),
    ("BTN_SOUTH", 0x130),
    ("BTN_EAST", 0x131),
    ("BTN_NORTH", 0x133),
    ("BTN_WEST", 0x134),
    ("BTN_TL", 0x136),
    ("BTN_TR", 0x137),
    ("BTN_SELECT", 0x13a),
    ("BTN_START", 0x13b),
];

pub fn abs_code(name: &str) -> Option<u16> {
    ABS_CODES.iter().find(|(n, _)| *n == name).map(|&(_, c)| c)
}

pub fn key_code(name: &str) -> Option<u16> {
    KEY_CODES.iter().find(|(n, _)| *n == name).map(|&(_, c)| c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_round_trip_and_partial_tails_are_counted() {
        let e = InputEvent {
            time_us: 1_700_000_000_123_456,
            kind: EV_ABS,
            code: 1,
            value: -77,
        };
        let r = e.to_record();
        assert_eq!(InputEvent::from_record(&r), e);
        let mut s = r.to_vec();
        s.extend_from_slice(&r[..10]);
        let (v, tail) = parse_stream(&s);
        assert_eq!((v.len(), tail), (1, 10));
    }
}
