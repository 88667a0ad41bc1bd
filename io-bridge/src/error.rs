//! [`BridgeError`]: why a bridge process could not start or stopped, for every
//! subcommand's `main`/`run`. `Display` is the line the process prints.

use crate::joystick::mapping::MappingError;
use crate::motion::config::{ConfigFileError, DestinationError};
use crate::motion::stewart::GeometryError;
use sim_ipc::IpcError;
use sim_ipc::cli::ArgError;
use sim_ipc::rt::RtError;
use sim_ipc::signals::SignalError;
use sim_session::timeline::TimelineError;
use std::fmt;
use std::path::PathBuf;

/// Why a bridge process could not start, or stopped with an error.
#[derive(Debug)]
pub enum BridgeError {
    /// A flag's value was refused.
    Arg(ArgError),
    /// A flag this subcommand does not take (`command`: `io-bridge can`, ...; `help`: its
    /// flags).
    UnknownFlag {
        command: &'static str,
        flag: String,
        help: &'static str,
    },
    /// A required argument is missing (`what` says which).
    Missing {
        command: &'static str,
        what: &'static str,
        help: &'static str,
    },
    /// The subcommand's usage alone (a missing positional argument).
    Usage(&'static str),
    /// A flag's value is not of the form it takes (`expected`).
    BadValue {
        flag: String,
        value: String,
        expected: &'static str,
    },
    UnknownSubcommand {
        name: String,
        usage: &'static str,
    },
    Signals(SignalError),
    Ipc(IpcError),
    Timer(RtError),
    Timeline(TimelineError),
    Mapping(MappingError),
    MotionConfig(ConfigFileError),
    Geometry(GeometryError),
    Destination(DestinationError),
    /// A file the bridge reads could not be read (the mapping).
    Read {
        path: PathBuf,
        error: std::io::Error,
    },
    /// A file or device could not be opened or read.
    File {
        path: PathBuf,
        error: std::io::Error,
    },
    /// The candump log of `io-bridge can --candump` could not be read.
    CandumpLog(std::io::Error),
    /// A `--recorded`/`--device` ID the mapping does not name.
    UnknownDevice {
        id: String,
    },
    /// No evdev device of that name at that index.
    NoDevice {
        name: String,
        index: usize,
        found: usize,
    },
    /// A recorded stream gives no axis range and the mapping has none.
    NoAxisRange {
        axis: String,
        device: String,
    },
    /// The connected device lacks axes the mapping uses.
    MissingAxes {
        path: PathBuf,
        axes: Vec<String>,
    },
    /// The UDP socket could not be bound (`addr`: `output.bind`).
    Bind {
        addr: String,
        error: std::io::Error,
    },
    /// The UDP socket refused an option.
    Socket(std::io::Error),
    /// `output.bind` is not an address the bridge may bind.
    BindAddress(crate::motion::config::BindError),
}

impl fmt::Display for BridgeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BridgeError::Arg(e) => write!(f, "{e}"),
            BridgeError::UnknownFlag {
                command,
                flag,
                help,
            } => write!(f, "{command}: unknown flag '{flag}'\n{help}"),
            BridgeError::Missing {
                command,
                what,
                help,
            } => write!(f, "{command}: {what}\n{help}"),
            BridgeError::Usage(help) => write!(f, "{help}"),
            BridgeError::BadValue {
                flag,
                value,
                expected,
            } => write!(f, "{flag}: '{value}' is not {expected}"),
            BridgeError::UnknownSubcommand { name, usage } => {
                write!(f, "unknown subcommand '{name}'\n{usage}")
            }
            BridgeError::Signals(e) => write!(f, "{e}"),
            BridgeError::Ipc(e) => write!(f, "{e}"),
            BridgeError::Timer(e) => write!(f, "{e}"),
            BridgeError::Timeline(e) => write!(f, "{e}"),
            BridgeError::Mapping(e) => write!(f, "{e}"),
            BridgeError::MotionConfig(e) => write!(f, "{e}"),
            BridgeError::Geometry(e) => write!(f, "{e}"),
            BridgeError::Destination(e) => write!(f, "{e}"),
            BridgeError::Read { path, error } => {
                write!(f, "{}: cannot read: {error}", path.display())
            }
            BridgeError::File { path, error } => write!(f, "{}: {error}", path.display()),
            BridgeError::CandumpLog(e) => write!(f, "cannot read the candump log: {e}"),
            BridgeError::UnknownDevice { id } => {
                write!(f, "device '{id}' is not in the mapping")
            }
            BridgeError::NoDevice { name, index, found } => write!(
                f,
                "no evdev device named \"{name}\" (index {index}; {found} found)"
            ),
            BridgeError::NoAxisRange { axis, device } => write!(
                f,
                "axis {axis} of device '{device}': a recorded stream carries no axis range; give \
                 min and max in the mapping"
            ),
            BridgeError::MissingAxes { path, axes } => write!(
                f,
                "{}: the device has no axis {} that the mapping uses",
                path.display(),
                axes.join(", ")
            ),
            BridgeError::Bind { addr, error } => write!(f, "output.bind {addr}: {error}"),
            BridgeError::Socket(e) => write!(f, "{e}"),
            BridgeError::BindAddress(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for BridgeError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            BridgeError::Arg(e) => Some(e),
            BridgeError::Signals(e) => Some(e),
            BridgeError::Ipc(e) => Some(e),
            BridgeError::Timer(e) => Some(e),
            BridgeError::Timeline(e) => Some(e),
            BridgeError::Mapping(e) => Some(e),
            BridgeError::MotionConfig(e) => Some(e),
            BridgeError::Geometry(e) => Some(e),
            BridgeError::Destination(e) => Some(e),
            BridgeError::Read { error, .. }
            | BridgeError::File { error, .. }
            | BridgeError::Bind { error, .. } => Some(error),
            BridgeError::CandumpLog(e) | BridgeError::Socket(e) => Some(e),
            _ => None,
        }
    }
}

macro_rules! from {
    ($($t:ty => $v:ident),* $(,)?) => {
        $(impl From<$t> for BridgeError {
            fn from(e: $t) -> Self {
                BridgeError::$v(e)
            }
        })*
    };
}

from!(
    ArgError => Arg,
    SignalError => Signals,
    IpcError => Ipc,
    RtError => Timer,
    TimelineError => Timeline,
    MappingError => Mapping,
    ConfigFileError => MotionConfig,
    GeometryError => Geometry,
    DestinationError => Destination,
);

impl From<crate::motion::config::BindError> for BridgeError {
    fn from(e: crate::motion::config::BindError) -> Self {
        BridgeError::BindAddress(e)
    }
}
