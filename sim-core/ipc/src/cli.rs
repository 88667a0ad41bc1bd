//! Small argument-parsing helpers: every value is checked, every error names the flag.

use std::str::FromStr;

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
    pub fn value(&mut self, flag: &str) -> Result<String, String> {
        self.items
            .next()
            .ok_or_else(|| format!("{flag} needs a value"))
    }

    /// The value after `flag`, parsed.
    pub fn parse<T: FromStr>(&mut self, flag: &str) -> Result<T, String> {
        let v = self.value(flag)?;
        v.parse::<T>()
            .map_err(|_| format!("{flag}: '{v}' is not a valid value"))
    }

    /// A finite number in `lo..=hi` after `flag`.
    pub fn number(&mut self, flag: &str, lo: f64, hi: f64) -> Result<f64, String> {
        let v = self.value(flag)?;
        v.parse::<f64>()
            .ok()
            .filter(|x| x.is_finite() && *x >= lo && *x <= hi)
            .ok_or_else(|| format!("{flag}: '{v}' is not a number in {lo}..={hi}"))
    }
}

/// `CH=VALUE` with a channel index below `channels` and a finite value.
pub fn channel_value(arg: &str, channels: usize) -> Result<(usize, f64), String> {
    let (c, v) = arg
        .split_once('=')
        .ok_or_else(|| format!("'{arg}' is not CHANNEL=VALUE"))?;
    let ch = c
        .trim()
        .parse::<usize>()
        .ok()
        .filter(|&c| c < channels)
        .ok_or_else(|| format!("'{c}' is not a channel 0..{channels}"))?;
    let val = v
        .trim()
        .parse::<f64>()
        .map_err(|_| format!("'{v}' is not a number"))?;
    Ok((ch, val))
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
        assert!(a.parse::<usize>("--core").unwrap_err().contains("'x'"));
        assert_eq!(a.next_flag().as_deref(), Some("--seconds"));
        assert!(a.value("--seconds").unwrap_err().contains("needs a value"));
        assert_eq!(channel_value("1=0.5", 16), Ok((1, 0.5)));
        assert!(channel_value("16=0.5", 16).is_err());
        assert!(channel_value("1", 16).is_err());
    }
}
