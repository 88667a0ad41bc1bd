//! The transports behind one trait: Linux SocketCAN, an slcan serial line, a candump log.

use super::CanFrame;
use super::candump;
use super::slcan::{self, Line, LineParser, SlcanError};
use std::collections::VecDeque;
use std::io;
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd, RawFd};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// What a transport delivered besides frames.
#[derive(Debug, Clone, PartialEq)]
pub enum PortEvent {
    Frame(CanFrame),
    /// Input the transport could not parse (counted; the text says why).
    Malformed(String),
    /// The adapter refused a command.
    AdapterError,
    /// A recorded log ended.
    End,
    /// A recorded log's gap longer than its cap (see [`crate::gaps`]): replayed shorter.
    StaleGap(crate::gaps::StaleGap),
}

/// A CAN transport.
pub trait CanPort {
    /// The next event, waiting at most `timeout`; `Ok(None)` when nothing arrived.
    fn recv(&mut self, timeout: Duration) -> io::Result<Option<PortEvent>>;
    /// Sends one frame.
    fn send(&mut self, frame: &CanFrame) -> io::Result<()>;
    /// What it is, for messages.
    fn describe(&self) -> String;
}

/// `poll` for input on `fd`, at most `timeout`.
fn wait_readable(fd: RawFd, timeout: Duration) -> io::Result<bool> {
    let mut p = libc::pollfd {
        fd,
        events: libc::POLLIN,
        revents: 0,
    };
    let ms = timeout.as_millis().min(i32::MAX as u128) as i32;
    // SAFETY: one valid pollfd.
    let r = unsafe { libc::poll(&mut p, 1, ms) };
    if r < 0 {
        let e = io::Error::last_os_error();
        return if e.kind() == io::ErrorKind::Interrupted {
            Ok(false)
        } else {
            Err(e)
        };
    }
    if r > 0 && p.revents & (libc::POLLERR | libc::POLLNVAL) != 0 {
        return Err(io::Error::other("the device reported an error (POLLERR)"));
    }
    if r > 0 && p.revents & libc::POLLHUP != 0 && p.revents & libc::POLLIN == 0 {
        return Err(io::Error::new(
            io::ErrorKind::BrokenPipe,
            "the device hung up (adapter unplugged or the other end closed)",
        ));
    }
    Ok(r > 0)
}

/// A serial line in raw mode at `baud`.
pub fn open_serial(path: &Path, baud: u32) -> io::Result<OwnedFd> {
    let c = std::ffi::CString::new(path.as_os_str().as_encoded_bytes())
        .map_err(|_| io::Error::new(io::ErrorKind::InvalidInput, "path contains a NUL byte"))?;
    // SAFETY: a valid C string; the fd is owned below.
    let fd = unsafe { libc::open(c.as_ptr(), libc::O_RDWR | libc::O_NOCTTY | libc::O_NONBLOCK) };
    if fd < 0 {
        return Err(io::Error::last_os_error());
    }
    // SAFETY: fd is a fresh descriptor we own.
    let owned = unsafe { OwnedFd::from_raw_fd(fd) };
    let speed = match baud {
        9600 => libc::B9600,
        19200 => libc::B19200,
        38400 => libc::B38400,
        57600 => libc::B57600,
        115_200 => libc::B115200,
        230_400 => libc::B230400,
        460_800 => libc::B460800,
        921_600 => libc::B921600,
        1_000_000 => libc::B1000000,
        2_000_000 => libc::B2000000,
        3_000_000 => libc::B3000000,
        _ => {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!("serial speed {baud} is not a standard rate"),
            ));
        }
    };
    // SAFETY: termios is plain data; the calls get a valid fd and pointer.
    unsafe {
        let mut t: libc::termios = std::mem::zeroed();
        if libc::tcgetattr(fd, &mut t) != 0 {
            return Err(io::Error::last_os_error());
        }
        libc::cfmakeraw(&mut t);
        t.c_cflag |= libc::CLOCAL | libc::CREAD;
        libc::cfsetispeed(&mut t, speed);
        libc::cfsetospeed(&mut t, speed);
        if libc::tcsetattr(fd, libc::TCSANOW, &t) != 0 {
            return Err(io::Error::last_os_error());
        }
    }
    Ok(owned)
}

fn write_all(fd: RawFd, mut b: &[u8]) -> io::Result<()> {
    let mut spins = 0;
    while !b.is_empty() {
        // SAFETY: a valid buffer.
        let n = unsafe { libc::write(fd, b.as_ptr().cast(), b.len()) };
        if n < 0 {
            let e = io::Error::last_os_error();
            if e.kind() == io::ErrorKind::WouldBlock && spins < 100 {
                spins += 1;
                std::thread::sleep(Duration::from_micros(200));
                continue;
            }
            return Err(e);
        }
        b = &b[n as usize..];
    }
    Ok(())
}

/// An slcan (LAWICEL) adapter on a serial line.
pub struct SlcanPort {
    path: PathBuf,
    fd: OwnedFd,
    parser: LineParser,
    pending: VecDeque<PortEvent>,
}

impl SlcanPort {
    /// Opens the line and sends `C`, `S<code>`, `O` (close, bit rate, open).
    pub fn open(path: &Path, baud: u32, bitrate: u32) -> io::Result<SlcanPort> {
        let code = slcan::bitrate_code(bitrate).ok_or_else(|| {
            io::Error::new(
                io::ErrorKind::InvalidInput,
                format!("CAN bit rate {bitrate} has no slcan code (10k, 20k, 50k, 100k, 125k, 250k, 500k, 800k, 1M)"),
            )
        })?;
        let fd = open_serial(path, baud)?;
        write_all(fd.as_raw_fd(), format!("C\rS{code}\rO\r").as_bytes())?;
        Ok(SlcanPort {
            path: path.to_owned(),
            fd,
            parser: LineParser::new(),
            pending: VecDeque::new(),
        })
    }
}

impl CanPort for SlcanPort {
    fn recv(&mut self, timeout: Duration) -> io::Result<Option<PortEvent>> {
        loop {
            if let Some(e) = self.pending.pop_front() {
                return Ok(Some(e));
            }
            if !wait_readable(self.fd.as_raw_fd(), timeout)? {
                return Ok(None);
            }
            let mut buf = [0u8; 512];
            // SAFETY: a valid buffer.
            let n = unsafe { libc::read(self.fd.as_raw_fd(), buf.as_mut_ptr().cast(), buf.len()) };
            if n < 0 {
                let e = io::Error::last_os_error();
                if e.kind() == io::ErrorKind::WouldBlock {
                    return Ok(None);
                }
                return Err(e);
            }
            if n == 0 {
                return Err(io::Error::new(
                    io::ErrorKind::UnexpectedEof,
                    "the serial line closed",
                ));
            }
            let pending = &mut self.pending;
            self.parser.feed(&buf[..n as usize], |r| match r {
                Ok(Line::Frame(f)) => pending.push_back(PortEvent::Frame(f)),
                Ok(Line::AdapterError) => pending.push_back(PortEvent::AdapterError),
                Ok(Line::Ack) | Ok(Line::Other) => {}
                Err(e @ SlcanError::TooLong)
                | Err(e @ SlcanError::BadIdentifier)
                | Err(e @ SlcanError::BadLength)
                | Err(e @ SlcanError::BadData) => {
                    pending.push_back(PortEvent::Malformed(e.to_string()))
                }
            });
        }
    }

    fn send(&mut self, frame: &CanFrame) -> io::Result<()> {
        let mut buf = [0u8; 28];
        let n = slcan::encode(frame, &mut buf);
        write_all(self.fd.as_raw_fd(), &buf[..n])
    }

    fn describe(&self) -> String {
        format!("slcan adapter on {}", self.path.display())
    }
}

/// A candump log played back in its own timing (or as fast as possible).
pub struct CandumpPort {
    path: PathBuf,
    lines: std::vec::IntoIter<(usize, String)>,
    realtime: bool,
    /// Replay times of the log's timestamps, gaps capped.
    clock: crate::gaps::GapClock,
    /// When the first timed frame was replayed.
    start: Option<std::time::Instant>,
    /// The next frame and when it is due, not yet handed out.
    pending: Option<(std::time::Instant, CanFrame)>,
    /// Frames "sent" (feedback), written to this log when given.
    out: Option<std::fs::File>,
}

impl CandumpPort {
    /// Reads the log at `path`; `realtime` replays it in its timing with gaps longer than
    /// `max_gap_s` shortened ([`crate::gaps`]).
    pub fn open(
        path: &Path,
        realtime: bool,
        max_gap_s: f64,
        out: Option<&Path>,
    ) -> io::Result<CandumpPort> {
        crate::gaps::check_regular(path)
            .map_err(|e| io::Error::new(e.kind(), format!("{}: {e}", path.display())))?;
        let text = std::fs::read_to_string(path)?;
        let lines: Vec<(usize, String)> = text
            .lines()
            .enumerate()
            .map(|(i, l)| (i + 1, l.to_owned()))
            .collect();
        let out = match out {
            Some(p) => Some(std::fs::File::create(p)?),
            None => None,
        };
        Ok(CandumpPort {
            path: path.to_owned(),
            lines: lines.into_iter(),
            realtime,
            clock: crate::gaps::GapClock::new(max_gap_s),
            start: None,
            pending: None,
            out,
        })
    }
}

impl CanPort for CandumpPort {
    /// Never waits longer than `timeout` (a frame not yet due stays pending), so that the
    /// bridge's loop sees its stop flag and deadline however long the log's gaps are.
    fn recv(&mut self, timeout: Duration) -> io::Result<Option<PortEvent>> {
        if let Some((due, frame)) = self.pending {
            let now = std::time::Instant::now();
            if now < due {
                std::thread::sleep((due - now).min(timeout));
                if std::time::Instant::now() < due {
                    return Ok(None);
                }
            }
            self.pending = None;
            return Ok(Some(PortEvent::Frame(frame)));
        }
        let Some((n, line)) = self.lines.next() else {
            return Ok(Some(PortEvent::End));
        };
        match candump::parse_line(&line, n) {
            Ok(None) => Ok(None),
            Err(e) => Ok(Some(PortEvent::Malformed(format!(
                "{}: {e}",
                self.path.display()
            )))),
            Ok(Some(lf)) => {
                if let (true, Some(t)) = (self.realtime, lf.time_s) {
                    // `as` saturates: any finite timestamp is a valid µs count.
                    let (offset, stale) = self.clock.at((t * 1e6) as i64);
                    let start = *self.start.get_or_insert_with(std::time::Instant::now);
                    let due = start.checked_add(offset).unwrap_or(start);
                    self.pending = Some((due, lf.frame));
                    if let Some(g) = stale {
                        return Ok(Some(PortEvent::StaleGap(g)));
                    }
                    return self.recv(timeout);
                }
                Ok(Some(PortEvent::Frame(lf.frame)))
            }
        }
    }

    fn send(&mut self, frame: &CanFrame) -> io::Result<()> {
        if let Some(f) = &mut self.out {
            use std::io::Write;
            let t = sim_ipc::monotonic_ns() as f64 * 1e-9;
            writeln!(f, "{}", candump::format_line(t, "feedback", frame))?;
        }
        Ok(())
    }

    fn describe(&self) -> String {
        format!("candump log {}", self.path.display())
    }
}

/// A SocketCAN interface (`can0`, `vcan0`).
pub struct SocketCanPort {
    iface: String,
    socket: socketcan::CanSocket,
}

impl SocketCanPort {
    pub fn open(iface: &str) -> io::Result<SocketCanPort> {
        use socketcan::Socket;
        let socket = socketcan::CanSocket::open(iface)?;
        socket.set_nonblocking(true)?;
        Ok(SocketCanPort {
            iface: iface.to_owned(),
            socket,
        })
    }
}

impl CanPort for SocketCanPort {
    fn recv(&mut self, timeout: Duration) -> io::Result<Option<PortEvent>> {
        use socketcan::{EmbeddedFrame, Frame, Socket};
        if !wait_readable(self.socket.as_raw_fd(), timeout)? {
            return Ok(None);
        }
        let f = match self.socket.read_frame() {
            Ok(f) => f,
            Err(e) if e.kind() == io::ErrorKind::WouldBlock => return Ok(None),
            Err(e) => return Err(e),
        };
        if f.is_error_frame() {
            return Ok(Some(PortEvent::AdapterError));
        }
        let (id, extended) = match f.id() {
            socketcan::Id::Standard(s) => (u32::from(s.as_raw()), false),
            socketcan::Id::Extended(e) => (e.as_raw(), true),
        };
        let mut frame = CanFrame {
            id,
            extended,
            rtr: f.is_remote_frame(),
            len: f.dlc().min(8) as u8,
            data: [0; 8],
        };
        let d = f.data();
        let n = d.len().min(8);
        frame.data[..n].copy_from_slice(&d[..n]);
        Ok(Some(PortEvent::Frame(frame)))
    }

    fn send(&mut self, frame: &CanFrame) -> io::Result<()> {
        use socketcan::{EmbeddedFrame, ExtendedId, Socket, StandardId};
        let bad = || {
            io::Error::new(
                io::ErrorKind::InvalidInput,
                "frame id or length out of range",
            )
        };
        let f = if frame.extended {
            socketcan::CanFrame::new(ExtendedId::new(frame.id).ok_or_else(bad)?, frame.payload())
        } else {
            socketcan::CanFrame::new(
                StandardId::new(frame.id as u16).ok_or_else(bad)?,
                frame.payload(),
            )
        }
        .ok_or_else(bad)?;
        self.socket.write_frame(&f)
    }

    fn describe(&self) -> String {
        format!("SocketCAN interface {}", self.iface)
    }
}
