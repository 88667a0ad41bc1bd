//! [`ViewerError`]: why the viewer could not show the window or take the screenshot.
//! `Display` is the line the process prints after `viewer: `.

use sim_ipc::IpcError;
use sim_ipc::signals::SignalError;
use std::fmt;
use std::path::PathBuf;

/// Why the window or the screenshot failed.
#[derive(Debug)]
pub enum ViewerError {
    /// No display server is named in the environment (`what`: the action that needs it).
    NoDisplay {
        what: &'static str,
    },
    Signals(SignalError),
    /// The services of the prefix.
    Ipc(IpcError),
    /// winit or glutin panicked (`what`: the action, `message`: the panic's).
    Panicked {
        what: &'static str,
        message: String,
    },
    /// The off-screen OpenGL context of `--screenshot`.
    Headless(three_d::HeadlessError),
    /// The window and its OpenGL context.
    Window(three_d::WindowError),
    /// The screenshot read back a wrong number of pixels.
    PixelCount {
        path: PathBuf,
        pixels: usize,
        size: (u32, u32),
    },
    /// The PNG file could not be created or written.
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    Png {
        path: PathBuf,
        error: png::EncodingError,
    },
}

const NO_DISPLAY: &str = "no display: neither DISPLAY nor WAYLAND_DISPLAY is set (on a \
                          machine without a screen run it under Xvfb, e.g. `Xvfb :99 &` and \
                          DISPLAY=:99)";

impl fmt::Display for ViewerError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ViewerError::NoDisplay { what } => write!(f, "{what}: {NO_DISPLAY}"),
            ViewerError::Signals(e) => write!(f, "{e}"),
            ViewerError::Ipc(e) => write!(f, "{e}"),
            ViewerError::Panicked { what, message } => write!(f, "{what}: {message}"),
            ViewerError::Headless(e) => {
                write!(f, "cannot create an off-screen OpenGL context: {e:?}")
            }
            ViewerError::Window(e) => write!(f, "cannot open a window: {e:?}"),
            ViewerError::PixelCount {
                path,
                pixels,
                size: (w, h),
            } => write!(
                f,
                "cannot write {}: {pixels} pixels read back for {w}x{h}",
                path.display()
            ),
            ViewerError::Io { path, error } => {
                write!(f, "cannot write {}: {error}", path.display())
            }
            ViewerError::Png { path, error } => {
                write!(f, "cannot write {}: {error}", path.display())
            }
        }
    }
}

impl std::error::Error for ViewerError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            ViewerError::Signals(e) => Some(e),
            ViewerError::Ipc(e) => Some(e),
            ViewerError::Headless(e) => Some(e),
            ViewerError::Window(e) => Some(e),
            ViewerError::Io { error, .. } => Some(error),
            ViewerError::Png { error, .. } => Some(error),
            ViewerError::NoDisplay { .. }
            | ViewerError::Panicked { .. }
            | ViewerError::PixelCount { .. } => None,
        }
    }
}

impl From<SignalError> for ViewerError {
    fn from(e: SignalError) -> Self {
        ViewerError::Signals(e)
    }
}

impl From<IpcError> for ViewerError {
    fn from(e: IpcError) -> Self {
        ViewerError::Ipc(e)
    }
}
