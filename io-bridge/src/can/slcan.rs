//! The LAWICEL (slcan) serial protocol of USB-CAN adapters, spoken as the host: commands
//! `C` (close), `S0`..`S8` (bit rate 10k..1M), `O` (open) are sent at start, frames arrive
//! as `tIIILDD..\r` (11-bit), `TIIIIIIIILDD..\r` (29-bit), `r`/`R` for remote frames, and
//! are sent the same way. The adapter answers `\r` (OK), `\x07` (error), `z\r`/`Z\r`
//! (transmitted).
//!
//! [`LineParser`] cuts a byte stream into lines and frames without allocating; bytes of a
//! line longer than any valid one are dropped with the line.

use super::{CanFrame, hex_bytes, hex_u32};
use std::fmt;

/// The longest valid line without its `\r`: `T` + 8 id + 1 dlc + 16 data.
pub const MAX_LINE: usize = 26;

/// What one line was.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Line {
    Frame(CanFrame),
    /// `\r` alone, or `z`/`Z`: an acknowledgement.
    Ack,
    /// `\x07`: the adapter refused the last command.
    AdapterError,
    /// Another command or answer (`V1013`, `N...`, a peer host's `S6`/`O`/`C`), ignored.
    Other,
}

/// A line that is not valid LAWICEL.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SlcanError {
    TooLong,
    BadIdentifier,
    BadLength,
    BadData,
}

impl fmt::Display for SlcanError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            SlcanError::TooLong => "slcan line longer than any frame (26 characters), dropped",
            SlcanError::BadIdentifier => "slcan frame with a non-hex or out-of-range identifier",
            SlcanError::BadLength => "slcan frame whose length digit is not 0..8",
            SlcanError::BadData => {
                "slcan frame whose data is not the number of hex pairs its length digit says"
            }
        })
    }
}

impl std::error::Error for SlcanError {}

/// Parses one line (without its `\r`).
pub fn parse_line(l: &[u8]) -> Result<Line, SlcanError> {
    let Some((&kind, rest)) = l.split_first() else {
        return Ok(Line::Ack);
    };
    let (id_len, extended, rtr) = match kind {
        b't' => (3, false, false),
        b'T' => (8, true, false),
        b'r' => (3, false, true),
        b'R' => (8, true, true),
        b'z' | b'Z' if rest.is_empty() => return Ok(Line::Ack),
        _ => return Ok(Line::Other),
    };
    if rest.len() < id_len + 1 {
        return Err(SlcanError::BadIdentifier);
    }
    let id = hex_u32(&rest[..id_len]).ok_or(SlcanError::BadIdentifier)?;
    if (extended && id > 0x1FFF_FFFF) || (!extended && id > 0x7FF) {
        return Err(SlcanError::BadIdentifier);
    }
    let len = super::hex_digit(rest[id_len])
        .filter(|&n| n <= 8)
        .ok_or(SlcanError::BadLength)?;
    let data_s = &rest[id_len + 1..];
    let mut frame = CanFrame {
        id,
        extended,
        rtr,
        len,
        data: [0; 8],
    };
    if rtr {
        if !data_s.is_empty() {
            return Err(SlcanError::BadData);
        }
        return Ok(Line::Frame(frame));
    }
    if data_s.len() != usize::from(len) * 2 {
        return Err(SlcanError::BadData);
    }
    let (d, _) = hex_bytes(data_s).ok_or(SlcanError::BadData)?;
    frame.data = d;
    Ok(Line::Frame(frame))
}

/// Cuts a byte stream into lines.
#[derive(Debug, Default)]
pub struct LineParser {
    buf: [u8; MAX_LINE],
    len: usize,
    overflow: bool,
}

impl LineParser {
    pub fn new() -> LineParser {
        LineParser::default()
    }

    /// Feeds bytes; `out` is called with every complete line's result.
    pub fn feed(&mut self, bytes: &[u8], mut out: impl FnMut(Result<Line, SlcanError>)) {
        for &b in bytes {
            match b {
                b'\r' | b'\n' => {
                    if self.overflow {
                        out(Err(SlcanError::TooLong));
                    } else if self.len > 0 || b == b'\r' {
                        out(parse_line(&self.buf[..self.len]));
                    }
                    self.len = 0;
                    self.overflow = false;
                }
                0x07 => {
                    self.len = 0;
                    self.overflow = false;
                    out(Ok(Line::AdapterError));
                }
                _ if self.len < MAX_LINE => {
                    self.buf[self.len] = b;
                    self.len += 1;
                }
                _ => self.overflow = true,
            }
        }
    }
}

/// The line that transmits `frame`, with its `\r`, into `out`; returns its length.
pub fn encode(frame: &CanFrame, out: &mut [u8; 28]) -> usize {
    const HEX: &[u8; 16] = b"0123456789ABCDEF";
    let mut n = 0;
    let mut put = |b: u8, n: &mut usize| {
        out[*n] = b;
        *n += 1;
    };
    let (kind, digits) = match (frame.extended, frame.rtr) {
        (true, false) => (b'T', 8),
        (true, true) => (b'R', 8),
        (false, false) => (b't', 3),
        (false, true) => (b'r', 3),
    };
    put(kind, &mut n);
    for i in (0..digits).rev() {
        put(HEX[((frame.id >> (4 * i)) & 0xF) as usize], &mut n);
    }
    let len = frame.len.min(8);
    put(HEX[usize::from(len)], &mut n);
    if !frame.rtr {
        for &b in &frame.data[..usize::from(len)] {
            put(HEX[usize::from(b >> 4)], &mut n);
            put(HEX[usize::from(b & 0xF)], &mut n);
        }
    }
    put(b'\r', &mut n);
    n
}

/// The `S` command digit for a bit rate, `None` for rates LAWICEL does not name.
pub fn bitrate_code(bitrate: u32) -> Option<u8> {
    Some(match bitrate {
        10_000 => 0,
        20_000 => 1,
        50_000 => 2,
        100_000 => 3,
        125_000 => 4,
        250_000 => 5,
        500_000 => 6,
        800_000 => 7,
        1_000_000 => 8,
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_round_trip_through_lines() {
        let f =
            CanFrame::extended(0x0CFE_3180, &[0xFA, 0, 1, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF]).unwrap();
        let mut buf = [0u8; 28];
        let n = encode(&f, &mut buf);
        assert_eq!(&buf[..n], b"T0CFE31808FA0001FFFFFFFFFF\r");
        let mut p = LineParser::new();
        let mut got = Vec::new();
        p.feed(&buf[..n], |r| got.push(r));
        assert_eq!(got, [Ok(Line::Frame(f))]);
    }

    #[test]
    fn a_stream_split_anywhere_gives_the_same_lines() {
        let s = b"C\rS5\rO\r\rt1232AABB\rz\r\x07T0CFE3180800\rTXYZ\rT0CFE31808FA\r";
        let mut whole = Vec::new();
        LineParser::new().feed(s, |r| whole.push(r));
        for cut in 1..s.len() {
            let mut parts = Vec::new();
            let mut p = LineParser::new();
            p.feed(&s[..cut], |r| parts.push(r));
            p.feed(&s[cut..], |r| parts.push(r));
            assert_eq!(parts, whole, "cut at {cut}");
        }
        assert_eq!(whole[0], Ok(Line::Other));
        assert_eq!(whole[3], Ok(Line::Ack));
        assert!(matches!(
            whole[4],
            Ok(Line::Frame(CanFrame {
                id: 0x123,
                len: 2,
                ..
            }))
        ));
        assert_eq!(whole[6], Ok(Line::AdapterError));
        assert_eq!(whole[7], Err(SlcanError::BadData));
        assert_eq!(whole[8], Err(SlcanError::BadIdentifier));
        assert_eq!(whole[9], Err(SlcanError::BadData));
    }

    #[test]
    fn overlong_lines_are_dropped_whole() {
        let mut got = Vec::new();
        let mut p = LineParser::new();
        p.feed(&[b'T'; 100], |r| got.push(r));
        p.feed(b"\rt1230\r", |r| got.push(r));
        assert_eq!(got.len(), 2);
        assert_eq!(got[0], Err(SlcanError::TooLong));
        assert!(matches!(got[1], Ok(Line::Frame(_))));
    }
}
