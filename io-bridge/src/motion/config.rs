//! The motion config file (TOML): `[washout]`, `[platform]`, `[output]` with its
//! destinations. Unknown keys are errors; every value is checked.

use super::stewart::StewartGeometry;
use super::washout::WashoutParams;
use serde::Deserialize;
use std::net::SocketAddr;
use std::path::Path;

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
    pub fn load(path: &Path) -> Result<MotionConfig, String> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
        MotionConfig::parse(&text).map_err(|e| format!("{}: {e}", path.display()))
    }

    pub fn parse(text: &str) -> Result<MotionConfig, String> {
        let c: MotionConfig = toml::from_str(text).map_err(|e| e.to_string().trim().to_owned())?;
        c.washout.check()?;
        let o = &c.output;
        if !(o.rate_hz.is_finite() && (1.0..=2000.0).contains(&o.rate_hz)) {
            return Err(format!(
                "output.rate_hz = {}: must be in 1..2000",
                o.rate_hz
            ));
        }
        let positive = |x: f64| x.is_finite() && x > 0.0;
        if !positive(o.stale_ms) || !positive(o.ramp_s) {
            return Err("output.stale_ms and output.ramp_s must be positive".into());
        }
        let dests = c.destinations()?;
        c.bind_address(&dests)?;
        Ok(c)
    }

    /// `output.bind` as a socket address, checked against the destinations.
    pub fn bind_address(&self, dests: &[(SocketAddr, Format)]) -> Result<SocketAddr, String> {
        let b = &self.output.bind;
        let a: SocketAddr = b
            .parse()
            .map_err(|_| format!("output.bind '{b}' is not IP:PORT (names are not resolved)"))?;
        if a.ip().is_unspecified() {
            return Err(format!(
                "output.bind {a} would bind every interface: give the address of the interface \
                 that reaches the platform (127.0.0.1:0 for one on this machine)"
            ));
        }
        for (d, _) in dests {
            if d.is_ipv4() != a.is_ipv4() {
                return Err(format!(
                    "output.bind {a} and destination {d} are of different IP versions"
                ));
            }
            if a.ip().is_loopback() && !d.ip().is_loopback() {
                return Err(format!(
                    "output.bind {a} is a loopback address and cannot reach destination {d}: \
                     set output.bind to the address of the interface on that network"
                ));
            }
        }
        Ok(a)
    }

    /// The destinations as socket addresses, checked.
    pub fn destinations(&self) -> Result<Vec<(SocketAddr, Format)>, String> {
        let mut v = Vec::new();
        for (i, d) in self.output.destination.iter().enumerate() {
            let a: SocketAddr = d.address.parse().map_err(|_| {
                format!(
                    "output.destination {}: '{}' is not IP:PORT (names are not resolved)",
                    i + 1,
                    d.address
                )
            })?;
            let broadcast = match a.ip() {
                std::net::IpAddr::V4(ip) => ip.is_broadcast() || ip.octets()[3] == 255,
                std::net::IpAddr::V6(_) => false,
            };
            if broadcast && !self.output.allow_broadcast {
                return Err(format!(
                    "output.destination {}: {a} is a broadcast address; set output.allow_broadcast = true to send there",
                    i + 1
                ));
            }
            if a.port() == 0 {
                return Err(format!("output.destination {}: port 0", i + 1));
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
                .and_then(|c| super::super::stewart::Stewart::new(c.platform.clone()).map(|_| c));
            assert!(e.as_ref().is_err_and(|e| e.contains(why)), "{t}: {e:?}");
        }
    }
}
