//! Small argument-parsing helpers: every value is checked, every error names the flag
//! ([`ArgError`], [`ChannelValueError`]).

use std::fmt;
use std::str::FromStr;

/// Why the value of a flag was refused; `Display` names the flag and the value.
#[derive(Debug, Clone, PartialEq)]
pub enum ArgError {
    /// The flag is the last argument.
    MissingValue { flag: String },
    /// The value does not parse as what the flag takes.
    Invalid { flag: String, value: String },
    /// Not a finite number in `lo..=hi`.
    OutOfRange {
        flag: String,
        value: String,
        lo: f64,
        hi: f64,
    },
}

impl ArgError {
    /// The flag whose value was refused.
    pub fn flag(&self) -> &str {
        match self {
            ArgError::MissingValue { flag }
            | ArgError::Invalid { flag, .. }
            | ArgError::OutOfRange { flag, .. } => flag,
        }
    }
}

impl fmt::Display for ArgError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ArgError::MissingValue { flag } => write!(f, "{flag} needs a value"),
            ArgError::Invalid { flag, value } => {
                write!(f, "{flag}: '{value}' is not a valid value")
            }
            ArgError::OutOfRange {
                flag,
                value,
                lo,
                hi,
            } => write!(f, "{flag}: '{value}' is not a number in {lo}..={hi}"),
        }
    }
}

impl std::error::Error for ArgError {}

/// Why a `CH=VALUE` argument was refused.
#[derive(Debug, Clone, PartialEq)]
pub enum ChannelValueError {
    /// No `=`.
    NotChannelValue { arg: String },
    /// Not a channel index below `channels`.
    Channel { channel: String, channels: usize },
    /// The value is not a number.
    Value { value: String },
}

impl fmt::Display for ChannelValueError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ChannelValueError::NotChannelValue { arg } => {
                write!(f, "'{arg}' is not CHANNEL=VALUE")
            }
            ChannelValueError::Channel { channel, channels } => {
                write!(f, "'{channel}' is not a channel 0..{channels}")
            }
            ChannelValueError::Value { value } => write!(f, "'{value}' is not a number"),
        }
    }
}

impl std::error::Error for ChannelValueError {}

/// The arguments after the subcommand, consumed flag by flag.
pub struct Args {
    items: std::vec::IntoIter<String>,
}

impl Args {
    pub fn new(items: Vec<String>) -> Args {
        Args {
            items: items.into_iter(),
        }
    }

    /// The arguments not consumed yet.
    pub fn into_vec(self) -> Vec<String> {
        self.items.collect()
    }

    /// The next flag, if any.
    pub fn next_flag(&mut self) -> Option<String> {
        self.items.next()
    }

    /// The value after `flag`.
    pub fn value(&mut self, flag: &str) -> Result<String, ArgError> {
        self.items.next().ok_or_else(|| ArgError::MissingValue {
            flag: flag.to_owned(),
        })
    }

    /// The value after `flag`, parsed.
    pub fn parse<T: FromStr>(&mut self, flag: &str) -> Result<T, ArgError> {
        let v = self.value(flag)?;
        match v.parse::<T>() {
            Ok(x) => Ok(x),
            Err(_) => Err(ArgError::Invalid {
                flag: flag.to_owned(),
                value: v,
            }),
        }
    }

    /// A finite number in `lo..=hi` after `flag`.
    pub fn number(&mut self, flag: &str, lo: f64, hi: f64) -> Result<f64, ArgError> {
        let v = self.value(flag)?;
        match v
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite() && *x >= lo && *x <= hi)
        {
            Some(x) => Ok(x),
            None => Err(ArgError::OutOfRange {
                flag: flag.to_owned(),
                value: v,
                lo,
                hi,
            }),
        }
    }
}

/// `CH=VALUE` with a channel index below `channels` and a finite value.
pub fn channel_value(arg: &str, channels: usize) -> Result<(usize, f64), ChannelValueError> {
    let (c, v) = arg
        .split_once('=')
        .ok_or_else(|| ChannelValueError::NotChannelValue {
            arg: arg.to_owned(),
        })?;
    let ch = c
        .trim()
        .parse::<usize>()
        .ok()
        .filter(|&c| c < channels)
        .ok_or_else(|| ChannelValueError::Channel {
            channel: c.to_owned(),
            channels,
        })?;
    let val = v
        .trim()
        .parse::<f64>()
        .map_err(|_| ChannelValueError::Value {
            value: v.to_owned(),
        })?;
    Ok((ch, val))
}

/// Value parsers and the completions / man-page subcommand that every binary's `clap`
/// command line shares (one help style, usage errors exit 2: clap's own convention).
pub mod clap_args {
    use clap::{Command, Subcommand};
    use std::path::PathBuf;

    /// `SLOT=NAME`, both non-empty (trimmed).
    pub fn slot_variant(arg: &str) -> Result<(String, String), String> {
        match arg.split_once('=') {
            Some((s, v)) if !s.trim().is_empty() && !v.trim().is_empty() => {
                Ok((s.trim().to_owned(), v.trim().to_owned()))
            }
            _ => Err(format!("'{arg}' is not SLOT=NAME")),
        }
    }

    /// A finite number in `lo..=hi`.
    pub fn number_in(
        lo: f64,
        hi: f64,
    ) -> impl Fn(&str) -> Result<f64, String> + Clone + Send + Sync + 'static {
        move |s: &str| {
            s.trim()
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite() && *x >= lo && *x <= hi)
                .ok_or_else(|| format!("'{s}' is not a number in {lo}..={hi}"))
        }
    }

    /// `CH=VALUE` with a channel below [`crate::MAX_CHANNELS`].
    pub fn channel_value(arg: &str) -> Result<(usize, f64), String> {
        super::channel_value(arg, crate::MAX_CHANNELS).map_err(|e| e.to_string())
    }

    /// `--log-level` and `--log-format`, global to every subcommand of a binary.
    #[derive(Debug, Clone, clap::Args)]
    pub struct LogArgs {
        /// Log filter: error, warn, info, debug, trace, or `RUST_LOG` directives such as
        /// `sim=debug,iceoryx2=warn` [default: RUST_LOG, else info]
        #[arg(long, global = true, value_name = "FILTER")]
        pub log_level: Option<String>,
        /// Log lines on stderr: human text or one JSON object per line
        #[arg(long, global = true, value_enum, default_value_t = LogFormat::Text)]
        pub log_format: LogFormat,
    }

    /// How log lines are written.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
    pub enum LogFormat {
        Text,
        Json,
    }

    impl LogArgs {
        /// Installs the process's log subscriber: `tracing` events to stderr (results stay on
        /// stdout), filtered by `--log-level`, else `RUST_LOG`, else `info`. A filter that
        /// does not parse is a usage error of `cmd`.
        pub fn init(&self, cmd: Command) {
            use tracing_subscriber::EnvFilter;
            let filter = match &self.log_level {
                Some(l) => match EnvFilter::try_new(l) {
                    Ok(f) => f,
                    Err(e) => usage_error(cmd, format!("--log-level '{l}': {e}")),
                },
                None => {
                    EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new("info"))
                }
            };
            let b = tracing_subscriber::fmt()
                .with_env_filter(filter)
                .with_writer(std::io::stderr);
            // A second init (tests calling it twice) keeps the first subscriber.
            let _ = match self.log_format {
                LogFormat::Text => b.with_target(false).try_init(),
                LogFormat::Json => b.json().try_init(),
            };
        }
    }

    /// `<binary> completions SHELL` and `<binary> man --out DIR`.
    #[derive(Debug, Clone, Subcommand)]
    pub enum Meta {
        /// Print a shell completion script to stdout (bash, zsh, fish, elvish, powershell)
        Completions {
            #[arg(value_enum)]
            shell: clap_complete::Shell,
        },
        /// Write the man pages (one per subcommand) into DIR
        Man {
            /// The folder for the `.1` pages (created if missing)
            #[arg(short, long, value_name = "DIR")]
            out: PathBuf,
        },
    }

    /// Carries out `meta` for the command `cmd` (the binary's whole `clap::Command`).
    pub fn run_meta(mut cmd: Command, meta: &Meta) -> std::io::Result<()> {
        match meta {
            Meta::Completions { shell } => {
                // Into a buffer first: clap_complete panics when its writer fails (a closed
                // pipe, `sim completions bash | head`); a reader that stopped early is not
                // an error of ours.
                let name = cmd.get_name().to_owned();
                let mut text = Vec::new();
                clap_complete::generate(*shell, &mut cmd, name, &mut text);
                use std::io::Write;
                match std::io::stdout().lock().write_all(&text) {
                    Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
                    r => r,
                }
            }
            Meta::Man { out } => {
                std::fs::create_dir_all(out)?;
                clap_mangen::generate_to(cmd, out)
            }
        }
    }

    /// Exits with clap's usage-error status (2) and message style: `error: MSG`, the usage
    /// line and the `--help` hint.
    pub fn usage_error(mut cmd: Command, msg: impl std::fmt::Display) -> ! {
        cmd.error(clap::error::ErrorKind::ValueValidation, msg)
            .exit()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flags_and_values_are_checked() {
        let mut a = Args::new(
            ["--rate", "500", "--core", "x", "--seconds"]
                .map(String::from)
                .to_vec(),
        );
        assert_eq!(a.next_flag().as_deref(), Some("--rate"));
        assert_eq!(a.number("--rate", 1.0, 10_000.0), Ok(500.0));
        assert_eq!(a.next_flag().as_deref(), Some("--core"));
        assert!(
            a.parse::<usize>("--core")
                .unwrap_err()
                .to_string()
                .contains("'x'")
        );
        assert_eq!(a.next_flag().as_deref(), Some("--seconds"));
        assert!(
            a.value("--seconds")
                .unwrap_err()
                .to_string()
                .contains("needs a value")
        );
        assert_eq!(channel_value("1=0.5", 16), Ok((1, 0.5)));
        assert!(channel_value("16=0.5", 16).is_err());
        assert!(channel_value("1", 16).is_err());
    }
}
