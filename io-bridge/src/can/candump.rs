//! The text formats of can-utils' `candump`: log lines (`candump -L`, also what python-can's
//! `CanutilsLogWriter` writes), `(1700000000.123456) can0 0CFE3180#FA0001FFFFFFFFFF`, and the
//! default screen format, `  can0  0CFE3180   [8]  FA 00 01 FF FF FF FF FF`.

use super::{CanFrame, hex_bytes, hex_u32};
use std::fmt;

/// One frame from a log line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoggedFrame {
    /// Seconds (`candump -L` timestamp), `None` in the screen format without `-t`.
    pub time_s: Option<f64>,
    pub frame: CanFrame,
}

/// A line that is not a frame, with the 1-based line number and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LineError {
    pub line: usize,
    pub reason: &'static str,
}

impl fmt::Display for LineError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "candump line {}: {}", self.line, self.reason)
    }
}

impl std::error::Error for LineError {}

/// Parses one line; `Ok(None)` for blank lines and `#` comments.
pub fn parse_line(text: &str, line: usize) -> Result<Option<LoggedFrame>, LineError> {
    let err = |reason| LineError { line, reason };
    let t = text.trim();
    if t.is_empty() || t.starts_with("//") || (t.starts_with('#') && !t.contains(')')) {
        return Ok(None);
    }
    let mut fields = t.split_whitespace();
    let Some(first) = fields.next() else {
        return Ok(None);
    };
    if let Some(ts) = first.strip_prefix('(') {
        let ts = ts
            .strip_suffix(')')
            .ok_or_else(|| err("timestamp without ')'"))?;
        let time_s: f64 = ts
            .parse()
            .ok()
            .filter(|x: &f64| x.is_finite())
            .ok_or_else(|| err("timestamp is not a number"))?;
        let _iface = fields.next().ok_or_else(|| err("no interface name"))?;
        let body = fields.next().ok_or_else(|| err("no ID#DATA field"))?;
        let frame = parse_compact(body.as_bytes()).map_err(err)?;
        return Ok(Some(LoggedFrame {
            time_s: Some(time_s),
            frame,
        }));
    }
    // Screen format: IFACE ID [N] B0 B1 ...
    let id_s = fields.next().ok_or_else(|| err("no identifier"))?;
    let dlc_s = fields.next().ok_or_else(|| err("no [DLC]"))?;
    let id = hex_u32(id_s.as_bytes()).ok_or_else(|| err("identifier is not hex"))?;
    let extended = id_s.len() == 8;
    if (extended && id > 0x1FFF_FFFF) || (!extended && (id_s.len() != 3 || id > 0x7FF)) {
        return Err(err(
            "identifier is neither 3 (11-bit) nor 8 (29-bit) hex digits in range",
        ));
    }
    let dlc: u8 = dlc_s
        .strip_prefix('[')
        .and_then(|s| s.strip_suffix(']'))
        .and_then(|s| s.parse().ok())
        .filter(|&n| n <= 8)
        .ok_or_else(|| err("[DLC] is not [0]..[8]"))?;
    let mut frame = CanFrame {
        id,
        extended,
        rtr: false,
        len: dlc,
        data: [0; 8],
    };
    let mut n = 0usize;
    for b in fields {
        if b.eq_ignore_ascii_case("remote") || b == "request" {
            frame.rtr = true;
            continue;
        }
        if n >= usize::from(dlc) {
            return Err(err("more data bytes than the DLC says"));
        }
        let (v, k) = hex_bytes(b.as_bytes()).ok_or_else(|| err("data byte is not hex"))?;
        if k != 1 {
            return Err(err("data bytes must be two hex digits each"));
        }
        frame.data[n] = v[0];
        n += 1;
    }
    if !frame.rtr && n != usize::from(dlc) {
        return Err(err("fewer data bytes than the DLC says"));
    }
    Ok(Some(LoggedFrame {
        time_s: None,
        frame,
    }))
}

/// `ID#DATA` / `ID#R`: 3 hex digits for 11-bit, 8 for 29-bit identifiers.
pub fn parse_compact(s: &[u8]) -> Result<CanFrame, &'static str> {
    let hash = s
        .iter()
        .position(|&c| c == b'#')
        .ok_or("no '#' between identifier and data")?;
    let (id_s, rest) = (&s[..hash], &s[hash + 1..]);
    if rest.first() == Some(&b'#') {
        return Err("CAN FD frames ('##') are not supported");
    }
    let id = hex_u32(id_s).ok_or("identifier is not hex")?;
    let extended = match id_s.len() {
        3 if id <= 0x7FF => false,
        8 if id <= 0x1FFF_FFFF => true,
        _ => return Err("identifier is neither 3 (11-bit) nor 8 (29-bit) hex digits in range"),
    };
    if let Some(r) = rest.strip_prefix(b"R") {
        let len = match r {
            [] => 0,
            [d] => super::hex_digit(*d)
                .filter(|&n| n <= 8)
                .ok_or("bad RTR length")?,
            _ => return Err("bad RTR length"),
        };
        return Ok(CanFrame {
            id,
            extended,
            rtr: true,
            len,
            data: [0; 8],
        });
    }
    let (data, len) = hex_bytes(rest).ok_or("data is not 0..8 bytes of hex pairs")?;
    Ok(CanFrame {
        id,
        extended,
        rtr: false,
        len,
        data,
    })
}

/// A log line for `frame` (`candump -L` format).
pub fn format_line(time_s: f64, iface: &str, frame: &CanFrame) -> String {
    format!("({time_s:.6}) {iface} {frame}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_formats_parse_to_the_same_frame() {
        let a = parse_line("(1700000000.250000) can0 0CFE3180#FA0001FFFFFFFFFF", 1)
            .unwrap()
            .unwrap();
        let b = parse_line("  can0  0CFE3180   [8]  FA 00 01 FF FF FF FF FF", 2)
            .unwrap()
            .unwrap();
        assert_eq!(a.frame, b.frame);
        assert_eq!(a.time_s, Some(1_700_000_000.25));
        assert_eq!(a.frame.len, 8);
        assert_eq!(
            format_line(1.5, "can0", &a.frame),
            "(1.500000) can0 0CFE3180#FA0001FFFFFFFFFF"
        );
    }

    #[test]
    fn malformed_lines_say_why() {
        for (l, why) in [
            ("(12.0) can0 0CFE3180#FA0", "hex pairs"),
            ("(x) can0 0CFE3180#FA", "timestamp"),
            ("(1.0) can0 0CFE31#FA", "neither"),
            ("(1.0) can0 0CFE3180#00112233445566778899", "0..8 bytes"),
            ("  can0  0CFE3180   [9]  FA", "[DLC]"),
            ("  can0  0CFE3180   [2]  FA", "fewer"),
            ("(1.0) can0 123##1AA", "FD"),
        ] {
            let e = parse_line(l, 7).unwrap_err();
            assert!(e.to_string().contains(why), "{l}: {e}");
            assert!(e.to_string().starts_with("candump line 7"));
        }
        assert_eq!(parse_line("   ", 1), Ok(None));
    }
}
