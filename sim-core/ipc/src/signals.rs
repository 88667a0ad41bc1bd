//! SIGINT and SIGTERM set a flag that every loop of the process polls; nothing else happens
//! in the handler (it only stores two atomics, which is async-signal-safe).

use std::fmt;
use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};

/// The handler for `signal` could not be installed.
#[derive(Debug)]
pub struct SignalError {
    pub signal: i32,
    pub error: std::io::Error,
}

impl fmt::Display for SignalError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "sigaction({}) failed: {}", self.signal, self.error)
    }
}

impl std::error::Error for SignalError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        Some(&self.error)
    }
}

static STOP: AtomicBool = AtomicBool::new(false);
static SIGNAL: AtomicI32 = AtomicI32::new(0);

extern "C" fn on_signal(sig: libc::c_int) {
    SIGNAL.store(sig, Ordering::Relaxed);
    STOP.store(true, Ordering::Release);
}

/// Installs the handler for SIGINT and SIGTERM. Interrupted sleeps are resumed by their
/// callers (the timer retries `clock_nanosleep` after `EINTR`), so the loops notice the flag
/// at their next iteration.
pub fn install() -> Result<(), SignalError> {
    for sig in [libc::SIGINT, libc::SIGTERM] {
        // SAFETY: a zeroed sigaction with a valid handler and an empty mask is well formed;
        // the handler only touches atomics.
        let rc = unsafe {
            let mut sa: libc::sigaction = std::mem::zeroed();
            sa.sa_sigaction = on_signal as *const () as libc::sighandler_t;
            libc::sigemptyset(&mut sa.sa_mask);
            sa.sa_flags = libc::SA_RESTART;
            libc::sigaction(sig, &sa, std::ptr::null_mut())
        };
        if rc != 0 {
            return Err(SignalError {
                signal: sig,
                error: std::io::Error::last_os_error(),
            });
        }
    }
    Ok(())
}

/// A signal arrived or [`request_stop`] was called.
pub fn stop_requested() -> bool {
    STOP.load(Ordering::Acquire)
}

/// Asks every loop of the process to stop, as a signal would.
pub fn request_stop() {
    STOP.store(true, Ordering::Release);
}

/// The signal that asked to stop, if one did.
pub fn received() -> Option<i32> {
    match SIGNAL.load(Ordering::Relaxed) {
        0 => None,
        s => Some(s),
    }
}

/// `SIGINT`, `SIGTERM` or the number.
pub fn name(sig: i32) -> String {
    match sig {
        libc::SIGINT => "SIGINT".to_owned(),
        libc::SIGTERM => "SIGTERM".to_owned(),
        s => format!("signal {s}"),
    }
}
