//! Standard output that a closed pipe cannot stop: `sim solver | head` must not end the
//! solver (Rust's `println!` panics on `EPIPE`, exit status 101). Rust ignores `SIGPIPE`, so a
//! write to a closed pipe fails with `EPIPE`; these helpers then stop writing to stdout and
//! carry on: the solver keeps serving until it is stopped and exits 0. Any other write error
//! is ignored the same way (the output is a report, the process's work is elsewhere).

use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};

static CLOSED: AtomicBool = AtomicBool::new(false);

/// Whether a write found stdout closed (a reader that went away).
pub fn stdout_closed() -> bool {
    CLOSED.load(Ordering::Relaxed)
}

fn emit(args: std::fmt::Arguments<'_>, newline: bool) {
    if stdout_closed() {
        return;
    }
    let mut o = std::io::stdout().lock();
    let r = o
        .write_fmt(args)
        .and_then(|()| if newline { o.write_all(b"\n") } else { Ok(()) })
        .and_then(|()| o.flush());
    if let Err(e) = r
        && e.kind() == std::io::ErrorKind::BrokenPipe
    {
        CLOSED.store(true, Ordering::Relaxed);
    }
}

/// Writes `args` and a newline to stdout (see the module docs).
pub fn line(args: std::fmt::Arguments<'_>) {
    emit(args, true);
}

/// Writes `args` to stdout and flushes (see the module docs).
pub fn text(args: std::fmt::Arguments<'_>) {
    emit(args, false);
}

/// `println!` that a closed stdout does not turn into a panic ([`crate::app::out`]).
#[macro_export]
macro_rules! outln {
    () => {
        $crate::app::out::line(format_args!(""))
    };
    ($($t:tt)*) => {
        $crate::app::out::line(format_args!($($t)*))
    };
}

/// `print!` (flushed) that a closed stdout does not turn into a panic ([`crate::app::out`]).
#[macro_export]
macro_rules! out {
    ($($t:tt)*) => {
        $crate::app::out::text(format_args!($($t)*))
    };
}
