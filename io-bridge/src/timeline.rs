//! Scripted timelines (`io-bridge timeline`): a CSV of keyframes, linearly interpolated and
//! published at a fixed rate. Replays of recorded inputs go through the bridges that read
//! them: candump logs (`io-bridge can --candump`) and evdev recordings
//! (`io-bridge joystick --recorded`), each in its recorded timing.
//!
//! ```text
//! # comment lines start with '#'
//! t,boom,arm,throttle
//! 0,0,0,0.8
//! 1.0,0.5,0,0.8
//! 3.0,0.5,-0.4,0.8
//! 3.5,0,0,0.8
//! ```
//!
//! Columns: `t` (s, first, increasing), then any of `slew`, `boom`, `arm`, `bucket`
//! (channels 0-3), `chN` (channel N) and `throttle`. Values are checked: channels -1..1,
//! throttle 0..1; an error names the line and column.

use crate::publish::{CommandPublisher, CommandSample};
use sim_core::app::cli::Args;
use sim_core::app::signals;
use sim_core::ipc::{self, CommandSource, MAX_CHANNELS};
use sim_core::rt::{OverrunPolicy, PeriodicTimer};

#[derive(Debug, Clone, Copy, PartialEq)]
enum Column {
    Channel(usize),
    Throttle,
}

/// A loaded timeline.
#[derive(Debug, Clone, PartialEq)]
pub struct Timeline {
    columns: Vec<Column>,
    /// (t, values in column order).
    keys: Vec<(f64, Vec<f64>)>,
    pub default_throttle: f64,
}

impl Timeline {
    pub fn parse(text: &str, file: &str) -> Result<Timeline, String> {
        let mut columns = None;
        let mut keys: Vec<(f64, Vec<f64>)> = Vec::new();
        for (i, raw) in text.lines().enumerate() {
            let line = raw.trim();
            let n = i + 1;
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let cells: Vec<&str> = line.split(',').map(str::trim).collect();
            let Some(cols) = &columns else {
                if cells.first() != Some(&"t") {
                    return Err(format!("{file}:{n}: the header must start with 't'"));
                }
                let mut c = Vec::new();
                for name in &cells[1..] {
                    c.push(match *name {
                        "slew" => Column::Channel(0),
                        "boom" => Column::Channel(1),
                        "arm" => Column::Channel(2),
                        "bucket" => Column::Channel(3),
                        "throttle" => Column::Throttle,
                        s => match s.strip_prefix("ch").and_then(|d| d.parse::<usize>().ok()) {
                            Some(ch) if ch < MAX_CHANNELS => Column::Channel(ch),
                            _ => {
                                return Err(format!(
                                    "{file}:{n}: column '{s}' is not slew, boom, arm, bucket, ch0..ch{}, throttle",
                                    MAX_CHANNELS - 1
                                ));
                            }
                        },
                    });
                }
                columns = Some(c);
                continue;
            };
            if cells.len() != cols.len() + 1 {
                return Err(format!(
                    "{file}:{n}: {} values, the header has {}",
                    cells.len(),
                    cols.len() + 1
                ));
            }
            let num = |k: usize| -> Result<f64, String> {
                cells[k]
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| {
                        format!(
                            "{file}:{n}: column {}: '{}' is not a number",
                            k + 1,
                            cells[k]
                        )
                    })
            };
            let t = num(0)?;
            if keys.last().is_some_and(|(t0, _)| t <= *t0) || t < 0.0 {
                return Err(format!("{file}:{n}: time {t} does not increase"));
            }
            let mut vals = Vec::with_capacity(cols.len());
            for (k, c) in cols.iter().enumerate() {
                let v = num(k + 1)?;
                let ok = match c {
                    Column::Channel(_) => (-1.0..=1.0).contains(&v),
                    Column::Throttle => (0.0..=1.0).contains(&v),
                };
                if !ok {
                    return Err(format!(
                        "{file}:{n}: column {}: {v} is out of range (channels -1..1, throttle 0..1)",
                        k + 2
                    ));
                }
                vals.push(v);
            }
            keys.push((t, vals));
        }
        let columns = columns.ok_or_else(|| format!("{file}: no header line"))?;
        if keys.is_empty() {
            return Err(format!("{file}: no keyframes"));
        }
        Ok(Timeline {
            columns,
            keys,
            default_throttle: 0.8,
        })
    }

    /// Length, s.
    pub fn duration(&self) -> f64 {
        self.keys.last().map_or(0.0, |(t, _)| *t)
    }

    /// The sample at `t` s (held before the first and after the last key).
    pub fn sample(&self, t: f64) -> CommandSample {
        let k = self.keys.partition_point(|(kt, _)| *kt <= t);
        let vals: Vec<f64> = if k == 0 {
            self.keys[0].1.clone()
        } else if k >= self.keys.len() {
            self.keys[self.keys.len() - 1].1.clone()
        } else {
            let (t0, a) = &self.keys[k - 1];
            let (t1, b) = &self.keys[k];
            let w = (t - t0) / (t1 - t0);
            a.iter().zip(b).map(|(x, y)| x + w * (y - x)).collect()
        };
        let mut s = CommandSample {
            throttle: self.default_throttle,
            neutral: false,
            ..CommandSample::default()
        };
        for (c, v) in self.columns.iter().zip(vals) {
            match c {
                Column::Channel(ch) => s.channels[*ch] = v,
                Column::Throttle => s.throttle = v,
            }
        }
        s
    }
}

const HELP: &str = "io-bridge timeline FILE: a keyframe CSV -> {prefix}/command
  --prefix P     service prefix (sim)
  --rate HZ      publish rate (100)
  --loops N      play N times (1; 0 forever)
  --quiet";

pub fn main(mut a: Args) -> Result<(), String> {
    let mut file = None;
    let mut prefix = ipc::DEFAULT_PREFIX.to_owned();
    let mut rate = 100.0;
    let mut loops = 1u32;
    let mut quiet = false;
    while let Some(flag) = a.next_flag() {
        match flag.as_str() {
            "--help" | "-h" => {
                println!("{HELP}");
                return Ok(());
            }
            "--prefix" => prefix = a.value(&flag)?,
            "--rate" => rate = a.number(&flag, 1.0, 10_000.0)?,
            "--loops" => loops = a.parse(&flag)?,
            "--quiet" => quiet = true,
            f if !f.starts_with("--") && file.is_none() => file = Some(f.to_owned()),
            other => {
                return Err(format!(
                    "io-bridge timeline: unknown flag '{other}'\n{HELP}"
                ));
            }
        }
    }
    let file = file.ok_or_else(|| HELP.to_owned())?;
    let text = std::fs::read_to_string(&file).map_err(|e| format!("{file}: {e}"))?;
    let tl = Timeline::parse(&text, &file)?;
    signals::install()?;
    let mut publisher =
        CommandPublisher::new(&prefix, "io_bridge_timeline", CommandSource::Scripted)
            .map_err(|e| e.to_string())?;
    let mut timer =
        PeriodicTimer::with_rate(rate, 0, OverrunPolicy::Skip).map_err(|e| e.to_string())?;
    let start = ipc::monotonic_ns();
    timer.start_at(start);
    let total = if loops == 0 {
        f64::INFINITY
    } else {
        tl.duration() * f64::from(loops)
    };
    loop {
        timer.wait().map_err(|e| e.to_string())?;
        let t = (ipc::monotonic_ns() - start) as f64 * 1e-9;
        if signals::stop_requested() || t > total {
            break;
        }
        let local = if tl.duration() > 0.0 {
            t % tl.duration()
        } else {
            0.0
        };
        if let Err(e) = publisher.publish(&tl.sample(local)) {
            eprintln!("io-bridge timeline: {e}");
        }
    }
    let _ = publisher.publish(&CommandSample::neutral(tl.default_throttle));
    if !quiet {
        println!(
            "io-bridge timeline: {} commands published",
            publisher.published()
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keyframes_interpolate_and_bad_lines_are_named() {
        let tl =
            Timeline::parse("# x\nt,boom,ch5,throttle\n0,0,0,0.5\n2,1,-1,1\n", "a.csv").unwrap();
        let s = tl.sample(1.0);
        assert!((s.channels[1] - 0.5).abs() < 1e-12 && (s.channels[5] + 0.5).abs() < 1e-12);
        assert!((s.throttle - 0.75).abs() < 1e-12);
        assert_eq!(tl.sample(5.0).channels[1], 1.0);
        for (t, why) in [
            ("t,boom\n0,2\n", "a.csv:2: column 2: 2 is out of range"),
            ("t,boom\n0,0\n0,0\n", "a.csv:3: time 0 does not increase"),
            ("t,wrist\n", "a.csv:1: column 'wrist'"),
            ("t,boom\n0\n", "a.csv:2: 1 values"),
            ("t,boom\n0,x\n", "'x' is not a number"),
        ] {
            let e = Timeline::parse(t, "a.csv").unwrap_err();
            assert!(e.contains(why), "{e}");
        }
    }
}
