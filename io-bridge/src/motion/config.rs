//! The motion config file (TOML): `[washout]`, `[platform]`, `[output]` with its
//! destinations. Unknown keys are errors; every value is checked.

use super::stewart::StewartGeometry;
use super::washout::{WashoutError, WashoutParams};
use serde::Deserialize;
use std::fmt;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};

/// An `[[output.destination]]` the bridge will not send to; `index` counts from 1.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum DestinationError {
    /// Not `IP:PORT` (names are not resolved).
    NotIpPort {
        index: usize,
        address: String,
    },
    /// A broadcast address without `output.allow_broadcast`.
    Broadcast {
        index: usize,
        address: SocketAddr,
    },
    PortZero {
        index: usize,
    },
}

impl fmt::Display for DestinationError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DestinationError::NotIpPort { index, address } => write!(
                f,
                "output.destination {index}: '{address}' is not IP:PORT (names are not resolved)"
            ),
            DestinationError::Broadcast { index, address } => write!(
                f,
                "output.destination {index}: {address} is a broadcast address; set \
                 output.allow_broadcast = true to send there"
            ),
            DestinationError::PortZero { index } => {
                write!(f, "output.destination {index}: port 0")
            }
        }
    }
}

impl std::error::Error for DestinationError {}

/// What is wrong with the text of a motion config.
/// Why `output.bind` cannot be used: the bridge binds one configured interface, never all.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum BindError {
    /// Not `IP:PORT` (names are not resolved).
    NotIpPort(String),
    /// `0.0.0.0` or `::`.
    EveryInterface(SocketAddr),
    /// The bind address and a destination are of different IP versions.
    IpVersions { bind: SocketAddr, dest: SocketAddr },
    /// A loopback bind cannot reach a destination on another host.
    LoopbackToRemote { bind: SocketAddr, dest: SocketAddr },
}

impl fmt::Display for BindError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BindError::NotIpPort(b) => {
                write!(
                    f,
                    "output.bind '{b}' is not IP:PORT (names are not resolved)"
                )
            }
            BindError::EveryInterface(a) => write!(
                f,
                "output.bind {a} would bind every interface: give the address of the interface \
                 that reaches the platform (127.0.0.1:0 for one on this machine)"
            ),
            BindError::IpVersions { bind, dest } => write!(
                f,
                "output.bind {bind} and destination {dest} are of different IP versions"
            ),
            BindError::LoopbackToRemote { bind, dest } => write!(
                f,
                "output.bind {bind} is a loopback address and cannot reach destination {dest}: \
                 set output.bind to the address of the interface on that network"
            ),
        }
    }
}

impl std::error::Error for BindError {}

impl From<BindError> for ConfigError {
    fn from(e: BindError) -> Self {
        ConfigError::Bind(e)
    }
}

#[derive(Debug, Clone, PartialEq)]
pub enum ConfigError {
    /// `output.bind` is not an address the bridge may bind.
    Bind(BindError),
    /// Not TOML, or an unknown key or a value of the wrong type.
    Toml(toml::de::Error),
    Washout(WashoutError),
    /// `output.rate_hz` outside 1..2000.
    Rate(f64),
    /// `output.stale_ms` or `output.ramp_s` not positive.
    StaleOrRamp,
    Destination(DestinationError),
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ConfigError::Bind(e) => write!(f, "{e}"),
            ConfigError::Toml(e) => write!(f, "{}", e.to_string().trim()),
            ConfigError::Washout(e) => write!(f, "{e}"),
            ConfigError::Rate(r) => write!(f, "output.rate_hz = {r}: must be in 1..2000"),
            ConfigError::StaleOrRamp => {
                write!(f, "output.stale_ms and output.ramp_s must be positive")
            }
            ConfigError::Destination(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for ConfigError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            ConfigError::Bind(e) => Some(e),
            ConfigError::Toml(e) => Some(e),
            ConfigError::Washout(e) => Some(e),
            ConfigError::Destination(e) => Some(e),
            ConfigError::Rate(_) | ConfigError::StaleOrRamp => None,
        }
    }
}

impl From<WashoutError> for ConfigError {
    fn from(e: WashoutError) -> Self {
        ConfigError::Washout(e)
    }
}

impl From<DestinationError> for ConfigError {
    fn from(e: DestinationError) -> Self {
        ConfigError::Destination(e)
    }
}

/// Why a motion config file was not loaded; `Display` starts with the path.
#[derive(Debug)]
pub enum ConfigFileError {
    Read {
        path: PathBuf,
        error: std::io::Error,
    },
    Invalid {
        path: PathBuf,
        error: ConfigError,
    },
}

impl fmt::Display for ConfigFileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ConfigFileError::Read { path, error } => {
                write!(f, "{}: cannot read: {error}", path.display())
            }
            ConfigFileError::Invalid { path, error } => write!(f, "{}: {error}", path.display()),
        }
    }
}

impl std::error::Error for ConfigFileError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            ConfigFileError::Read { error, .. } => Some(error),
            ConfigFileError::Invalid { error, .. } => Some(error),
        }
    }
}

/// A packet format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Format {
    Pose,
    MoogDof,
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Destination {
    /// `host:port`, an IP address (no names: the bridge sends only where it is told).
    pub address: String,
    pub format: Format,
}

/// Control words of the Moog DOF-mode packet, per platform state.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MoogWords {
    pub control_word_parked: u32,
    pub control_word_engaging: u32,
    pub control_word_engaged: u32,
    pub control_word_disengaging: u32,
}

impl Default for MoogWords {
    fn default() -> Self {
        MoogWords {
            control_word_parked: 0,
            control_word_engaging: 1,
            control_word_engaged: 2,
            control_word_disengaging: 3,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Output {
    /// Packets per second.
    pub rate_hz: f64,
    /// A solver state older than this counts as stale, ms.
    pub stale_ms: f64,
    /// Engage, disengage and fade ramps, s.
    pub ramp_s: f64,
    /// Local address to send from, `IP:PORT`: the address of the interface that reaches the
    /// platform (port 0: any free port). Default `127.0.0.1:0` (a platform, or its
    /// simulator, on this machine). An unspecified address (`0.0.0.0`, `::`) is refused: the
    /// socket would be reachable on every interface.
    pub bind: String,
    /// Allow broadcast destinations.
    pub allow_broadcast: bool,
    pub destination: Vec<Destination>,
    pub moog: MoogWords,
}

impl Default for Output {
    fn default() -> Self {
        Output {
            rate_hz: 60.0,
            stale_ms: 100.0,
            ramp_s: 2.0,
            bind: "127.0.0.1:0".into(),
            allow_broadcast: false,
            destination: Vec::new(),
            moog: MoogWords::default(),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct MotionConfig {
    pub washout: WashoutParams,
    pub platform: StewartGeometry,
    pub output: Output,
}

impl MotionConfig {
    pub fn load(path: &Path) -> Result<MotionConfig, ConfigFileError> {
        let text = crate::gaps::check_regular(path)
            .and_then(|()| std::fs::read_to_string(path))
            .map_err(|error| ConfigFileError::Read {
                path: path.to_path_buf(),
                error,
            })?;
        MotionConfig::parse(&text).map_err(|error| ConfigFileError::Invalid {
            path: path.to_path_buf(),
            error,
        })
    }

    pub fn parse(text: &str) -> Result<MotionConfig, ConfigError> {
        let c: MotionConfig = toml::from_str(text).map_err(ConfigError::Toml)?;
        c.washout.check()?;
        let o = &c.output;
        if !(o.rate_hz.is_finite() && (1.0..=2000.0).contains(&o.rate_hz)) {
            return Err(ConfigError::Rate(o.rate_hz));
        }
        let positive = |x: f64| x.is_finite() && x > 0.0;
        if !positive(o.stale_ms) || !positive(o.ramp_s) {
            return Err(ConfigError::StaleOrRamp);
        }
        let dests = c.destinations()?;
        c.bind_address(&dests)?;
        Ok(c)
    }

    /// `output.bind` as a socket address, checked against the destinations.
    pub fn bind_address(&self, dests: &[(SocketAddr, Format)]) -> Result<SocketAddr, BindError> {
        let b = &self.output.bind;
        let a: SocketAddr = b.parse().map_err(|_| BindError::NotIpPort(b.clone()))?;
        if a.ip().is_unspecified() {
            return Err(BindError::EveryInterface(a));
        }
        for (d, _) in dests {
            if d.is_ipv4() != a.is_ipv4() {
                return Err(BindError::IpVersions { bind: a, dest: *d });
            }
            if a.ip().is_loopback() && !d.ip().is_loopback() {
                return Err(BindError::LoopbackToRemote { bind: a, dest: *d });
            }
        }
        Ok(a)
    }

    /// The destinations as socket addresses, checked.
    pub fn destinations(&self) -> Result<Vec<(SocketAddr, Format)>, DestinationError> {
        let mut v = Vec::new();
        for (i, d) in self.output.destination.iter().enumerate() {
            let a: SocketAddr = d.address.parse().map_err(|_| DestinationError::NotIpPort {
                index: i + 1,
                address: d.address.clone(),
            })?;
            let broadcast = match a.ip() {
                std::net::IpAddr::V4(ip) => ip.is_broadcast() || ip.octets()[3] == 255,
                std::net::IpAddr::V6(_) => false,
            };
            if broadcast && !self.output.allow_broadcast {
                return Err(DestinationError::Broadcast {
                    index: i + 1,
                    address: a,
                });
            }
            if a.port() == 0 {
                return Err(DestinationError::PortZero { index: i + 1 });
            }
            v.push((a, d.format));
        }
        Ok(v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_config_loads_and_bad_values_are_named() {
        let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/motion.toml");
        let c = MotionConfig::load(&p).unwrap();
        assert!(!c.output.destination.is_empty());
        // The shipped config and the default send from loopback only.
        let loopback = "127.0.0.1:0".parse::<SocketAddr>().unwrap();
        assert_eq!(c.bind_address(&c.destinations().unwrap()), Ok(loopback));
        assert_eq!(Output::default().bind, "127.0.0.1:0");
        let lan = MotionConfig::parse(
            "[output]\nbind = \"192.168.1.10:0\"\n[[output.destination]]\naddress = \"192.168.1.20:7400\"\nformat = \"pose\"\n",
        )
        .unwrap();
        assert_eq!(lan.output.bind, "192.168.1.10:0");
        for (t, why) in [
            ("[washout]\ntilt_max_deg = 80\n", "tilt_max_deg"),
            ("[platform]\nlength_min = 2.0\n", "length_min"),
            ("[output]\nrate_hz = 0\n", "rate_hz"),
            (
                "[[output.destination]]\naddress = \"sim.local:9\"\nformat = \"pose\"\n",
                "not IP:PORT",
            ),
            (
                "[[output.destination]]\naddress = \"10.0.0.255:9\"\nformat = \"pose\"\n",
                "broadcast",
            ),
            ("[output]\nspeed = 3\n", "unknown field"),
            ("[output]\nbind = \"0.0.0.0:0\"\n", "every interface"),
            ("[output]\nbind = \"[::]:0\"\n", "every interface"),
            ("[output]\nbind = \"localhost:0\"\n", "not IP:PORT"),
            (
                "[output]\nbind = \"127.0.0.1:0\"\n[[output.destination]]\naddress = \"192.168.1.20:7400\"\nformat = \"pose\"\n",
                "cannot reach",
            ),
        ] {
            let e = MotionConfig::parse(t)
                .map_err(|e| e.to_string())
                .and_then(|c| {
                    super::super::stewart::Stewart::new(c.platform.clone())
                        .map(|_| c)
                        .map_err(|e| e.to_string())
                });
            assert!(e.as_ref().is_err_and(|e| e.contains(why)), "{t}: {e:?}");
        }
    }
}
