//! Command timelines: a keyframe CSV that drives the command channels (valve spools, the
//! functions a joystick would move) and the engine throttle over time, linearly
//! interpolated between keyframes. The one parser behind `sim study --cycle FILE.csv` and
//! `io-bridge timeline FILE`; the format is documented in `docs/timeline.md`.
//!
//! (file text) => [`Timeline`] (keyframes of [`Command`]); ([`Timeline`], t) => [`Command`]
//!
//! ```text
//! # boom up, then the arm in; '#' starts a comment
//! t, boom, arm, throttle
//! 0,   0,    0,   0.8
//! 1.0, 0.5,  0,   0.8
//! 3.0, 0.5, -0.4, 0.9
//! ```
//!
//! Setup code: errors name the file, the line and what is wrong ([`TimelineError`]), and
//! no input makes it panic. [`Timeline::sample`] does not allocate.

use sim_physics::step::{Command, MAX_CHANNELS};
use std::fmt;
use std::path::{Path, PathBuf};

/// Longest segment [`Timeline::fit`] tries, in samples: bounds its cost on a long hold.
pub const FIT_MAX_SEGMENT: usize = 2000;

/// Throttle of every keyframe when the header has no `throttle` column.
pub const DEFAULT_THROTTLE: f64 = 0.8;

/// Names of channels 0-3 (the excavator's functions, as the command convention of
/// `models/excavator/machine.xml` numbers them).
pub const CHANNEL_NAMES: [&str; 4] = ["slew", "boom", "arm", "bucket"];

/// Range of a channel value (a spool or lever position, normalized).
pub const CHANNEL_RANGE: (f64, f64) = (-1.0, 1.0);

/// Range of the throttle.
pub const THROTTLE_RANGE: (f64, f64) = (0.0, 1.0);

/// What a value column drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Column {
    /// Command channel 0..[`MAX_CHANNELS`].
    Channel(usize),
    Throttle,
}

impl Column {
    /// A header name: `throttle`, `slew`/`boom`/`arm`/`bucket`, `cN` or `chN`.
    pub fn from_name(name: &str) -> Option<Column> {
        if name == "throttle" {
            return Some(Column::Throttle);
        }
        if let Some(i) = CHANNEL_NAMES.iter().position(|c| *c == name) {
            return Some(Column::Channel(i));
        }
        let digits = name.strip_prefix("ch").or_else(|| name.strip_prefix('c'))?;
        if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
            return None;
        }
        digits
            .parse::<usize>()
            .ok()
            .filter(|&i| i < MAX_CHANNELS)
            .map(Column::Channel)
    }

    /// The range its values must lie in.
    pub fn range(self) -> (f64, f64) {
        match self {
            Column::Channel(_) => CHANNEL_RANGE,
            Column::Throttle => THROTTLE_RANGE,
        }
    }
}

/// One keyframe: the full command at time `t`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Keyframe {
    /// s from the start of the timeline.
    pub t: f64,
    pub command: Command,
}

/// A parsed timeline: keyframes with strictly increasing `t >= 0`, at least one.
#[derive(Debug, Clone, PartialEq)]
pub struct Timeline {
    columns: Vec<Column>,
    keyframes: Vec<Keyframe>,
}

/// What is wrong with a timeline file.
#[derive(Debug, Clone, PartialEq)]
pub enum TimelineErrorKind {
    /// The file could not be read.
    Io(String),
    /// Nothing but comments and blank lines.
    NoHeader,
    /// The first line is not a header starting with `t`.
    HeaderStart {
        found: String,
    },
    UnknownColumn {
        name: String,
    },
    /// Two columns drive the same input (`boom` and `c1`, say).
    DuplicateColumn {
        name: String,
        first: String,
    },
    /// A keyframe line with the wrong number of values.
    ValueCount {
        found: usize,
        expected: usize,
    },
    /// `column` counts from 1 (`t` is column 1).
    NotANumber {
        column: usize,
        name: String,
        value: String,
    },
    OutOfRange {
        column: usize,
        name: String,
        value: f64,
        range: (f64, f64),
    },
    NegativeTime {
        t: f64,
    },
    TimeNotIncreasing {
        t: f64,
        previous: f64,
    },
    /// A header and no keyframe line.
    NoKeyframes,
}

/// A timeline error: the file, the line (from 1; 0 for the file as a whole) and what.
#[derive(Debug, Clone, PartialEq)]
pub struct TimelineError {
    pub file: PathBuf,
    pub line: usize,
    pub kind: TimelineErrorKind,
}

impl fmt::Display for TimelineErrorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use TimelineErrorKind as K;
        match self {
            K::Io(e) => write!(f, "cannot read the timeline: {e}"),
            K::NoHeader => write!(f, "empty timeline (no header line)"),
            K::HeaderStart { found } => {
                write!(f, "the header must start with 't', not '{found}'")
            }
            K::UnknownColumn { name } => write!(
                f,
                "unknown column '{name}' (throttle, slew, boom, arm, bucket, c0..c{m} or \
                 ch0..ch{m})",
                m = MAX_CHANNELS - 1
            ),
            K::DuplicateColumn { name, first } => {
                write!(
                    f,
                    "column '{name}' drives the same input as column '{first}'"
                )
            }
            K::ValueCount { found, expected } => {
                write!(f, "{found} values, the header has {expected} columns")
            }
            K::NotANumber {
                column,
                name,
                value,
            } => write!(f, "column {column} '{name}': '{value}' is not a number"),
            K::OutOfRange {
                column,
                name,
                value,
                range,
            } => write!(
                f,
                "column {column} '{name}': {value} is out of range {}..{}",
                range.0, range.1
            ),
            K::NegativeTime { t } => write!(f, "t = {t} is negative"),
            K::TimeNotIncreasing { t, previous } => {
                write!(f, "t = {t} does not increase (previous {previous})")
            }
            K::NoKeyframes => write!(f, "no keyframes after the header"),
        }
    }
}

impl fmt::Display for TimelineError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line > 0 {
            write!(f, "{}:{}: {}", self.file.display(), self.line, self.kind)
        } else {
            write!(f, "{}: {}", self.file.display(), self.kind)
        }
    }
}

impl std::error::Error for TimelineError {}

impl Timeline {
    /// Reads and parses a timeline file.
    pub fn load(path: &Path) -> Result<Timeline, TimelineError> {
        let text = std::fs::read_to_string(path).map_err(|e| TimelineError {
            file: path.to_path_buf(),
            line: 0,
            kind: TimelineErrorKind::Io(e.to_string()),
        })?;
        Timeline::parse(path, &text)
    }

    /// Parses timeline text; `file` names it in errors. See `docs/timeline.md`.
    pub fn parse(file: &Path, text: &str) -> Result<Timeline, TimelineError> {
        let err = |line: usize, kind: TimelineErrorKind| TimelineError {
            file: file.to_path_buf(),
            line,
            kind,
        };
        let mut lines = text
            .strip_prefix('\u{feff}')
            .unwrap_or(text)
            .lines()
            .enumerate()
            .map(|(i, l)| (i + 1, l.split('#').next().unwrap_or("").trim()))
            .filter(|(_, l)| !l.is_empty());
        let Some((header_line, header)) = lines.next() else {
            return Err(err(0, TimelineErrorKind::NoHeader));
        };
        let names: Vec<&str> = header.split(',').map(str::trim).collect();
        if names.first() != Some(&"t") {
            return Err(err(
                header_line,
                TimelineErrorKind::HeaderStart {
                    found: header.to_string(),
                },
            ));
        }
        let mut columns: Vec<Column> = Vec::with_capacity(names.len() - 1);
        for name in &names[1..] {
            let c = Column::from_name(name).ok_or_else(|| {
                err(
                    header_line,
                    TimelineErrorKind::UnknownColumn {
                        name: name.to_string(),
                    },
                )
            })?;
            if let Some(j) = columns.iter().position(|x| *x == c) {
                return Err(err(
                    header_line,
                    TimelineErrorKind::DuplicateColumn {
                        name: name.to_string(),
                        first: names[j + 1].to_string(),
                    },
                ));
            }
            columns.push(c);
        }
        let throttle = if columns.contains(&Column::Throttle) {
            0.0
        } else {
            DEFAULT_THROTTLE
        };
        let mut keyframes: Vec<Keyframe> = Vec::new();
        for (n, line) in lines {
            let cells: Vec<&str> = line.split(',').map(str::trim).collect();
            if cells.len() != names.len() {
                return Err(err(
                    n,
                    TimelineErrorKind::ValueCount {
                        found: cells.len(),
                        expected: names.len(),
                    },
                ));
            }
            let value = |k: usize| -> Result<f64, TimelineError> {
                cells[k]
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| {
                        err(
                            n,
                            TimelineErrorKind::NotANumber {
                                column: k + 1,
                                name: names[k].to_string(),
                                value: cells[k].to_string(),
                            },
                        )
                    })
            };
            let t = value(0)?;
            match keyframes.last() {
                None if t < 0.0 => return Err(err(n, TimelineErrorKind::NegativeTime { t })),
                Some(p) if t <= p.t => {
                    return Err(err(
                        n,
                        TimelineErrorKind::TimeNotIncreasing { t, previous: p.t },
                    ));
                }
                _ => {}
            }
            let mut command = Command {
                throttle,
                ..Command::default()
            };
            for (k, c) in columns.iter().enumerate() {
                let v = value(k + 1)?;
                let range = c.range();
                if !(range.0..=range.1).contains(&v) {
                    return Err(err(
                        n,
                        TimelineErrorKind::OutOfRange {
                            column: k + 2,
                            name: names[k + 1].to_string(),
                            value: v,
                            range,
                        },
                    ));
                }
                match c {
                    Column::Channel(i) => command.channels[*i] = v,
                    Column::Throttle => command.throttle = v,
                }
            }
            keyframes.push(Keyframe { t, command });
        }
        if keyframes.is_empty() {
            return Err(err(0, TimelineErrorKind::NoKeyframes));
        }
        Ok(Timeline { columns, keyframes })
    }

    /// The keyframes, in time order (at least one).
    pub fn keyframes(&self) -> &[Keyframe] {
        &self.keyframes
    }

    /// The value columns of the header, in file order.
    pub fn columns(&self) -> &[Column] {
        &self.columns
    }

    /// Time of the last keyframe, s.
    pub fn duration(&self) -> f64 {
        self.keyframes.last().map_or(0.0, |k| k.t)
    }

    /// The command at `t` s: linear between keyframes, the first keyframe's before it and
    /// the last one's after it.
    pub fn sample(&self, t: f64) -> Command {
        let f = &self.keyframes;
        let i = f.partition_point(|k| k.t <= t);
        if i == 0 {
            return f.first().map_or_else(Command::default, |k| k.command);
        }
        if i >= f.len() {
            return f[f.len() - 1].command;
        }
        let (a, b) = (&f[i - 1], &f[i]);
        let s = (t - a.t) / (b.t - a.t);
        let mut c = a.command;
        for (x, y) in c.channels.iter_mut().zip(&b.command.channels) {
            *x += s * (y - *x);
        }
        c.throttle += s * (b.command.throttle - c.throttle);
        c
    }
}

impl Column {
    /// The header name [`Timeline::to_csv`] writes: `throttle` or `cN`.
    pub fn csv_name(self) -> String {
        match self {
            Column::Channel(i) => format!("c{i}"),
            Column::Throttle => "throttle".to_owned(),
        }
    }

    fn value(self, c: &Command) -> f64 {
        match self {
            Column::Channel(i) => c.channels[i],
            Column::Throttle => c.throttle,
        }
    }
}

impl Timeline {
    /// The timeline through commands sampled in time order (`samples`: strictly increasing
    /// `t >= 0`): few keyframes, chosen greedily (each segment as long as it fits, at most
    /// [`FIT_MAX_SEGMENT`] samples), such that on every `column` the interpolated command
    /// is within `tol` of every sample, with the first and the last sample as keyframes.
    /// Values outside their column's range are clamped to it; columns not given are 0 (the
    /// throttle [`DEFAULT_THROTTLE`]), as when the file is read back. `None` without
    /// samples, with a `t` that does not increase, with a non-finite value, or with a
    /// column a file cannot have (a channel past [`MAX_CHANNELS`], a column twice).
    /// Set-up code: it allocates.
    pub fn fit(columns: &[Column], samples: &[(f64, Command)], tol: f64) -> Option<Timeline> {
        let ok_t = samples.first().is_some_and(|s| s.0 >= 0.0)
            && samples.windows(2).all(|w| w[1].0 > w[0].0);
        let ok_columns = columns.iter().enumerate().all(|(i, c)| {
            !matches!(c, Column::Channel(ch) if *ch >= MAX_CHANNELS) && !columns[..i].contains(c)
        });
        if !ok_t || !ok_columns || !tol.is_finite() {
            return None;
        }
        let clamp = |(t, c): &(f64, Command)| -> Option<(f64, Command)> {
            let mut out = Command {
                throttle: DEFAULT_THROTTLE,
                ..Command::default()
            };
            for &col in columns {
                let v = col.value(c);
                if !v.is_finite() {
                    return None;
                }
                let (lo, hi) = col.range();
                match col {
                    Column::Channel(i) => out.channels[i] = v.clamp(lo, hi),
                    Column::Throttle => out.throttle = v.clamp(lo, hi),
                }
            }
            Some((*t, out))
        };
        let s: Vec<(f64, Command)> = samples.iter().map(clamp).collect::<Option<_>>()?;
        let fits = |a: usize, b: usize| {
            let ((ta, ca), (tb, cb)) = (&s[a], &s[b]);
            s[a + 1..b].iter().all(|(t, c)| {
                let f = (t - ta) / (tb - ta);
                columns.iter().all(|col| {
                    let (va, vb) = (col.value(ca), col.value(cb));
                    (va + f * (vb - va) - col.value(c)).abs() <= tol
                })
            })
        };
        let key = |i: usize| Keyframe {
            t: s[i].0,
            command: s[i].1,
        };
        let mut keyframes = vec![key(0)];
        let mut anchor = 0;
        for j in 2..s.len() {
            if j - anchor > FIT_MAX_SEGMENT || !fits(anchor, j) {
                anchor = j - 1;
                keyframes.push(key(anchor));
            }
        }
        if s.len() > 1 {
            keyframes.push(key(s.len() - 1));
        }
        Some(Timeline {
            columns: columns.to_vec(),
            keyframes,
        })
    }

    /// The timeline as the text of a file that [`Timeline::parse`] reads back: `comment`
    /// lines first (each prefixed with `# `), then the header (`t` and the columns by
    /// [`Column::csv_name`]) and a line a keyframe, `t` to 1 µs (in full where it is not a
    /// whole µs) and values to 1e-6.
    pub fn to_csv(&self, comment: &str) -> String {
        let mut out = String::new();
        for line in comment.lines() {
            out += "# ";
            out += line;
            out.push('\n');
        }
        out += "t";
        for c in &self.columns {
            out += ", ";
            out += &c.csv_name();
        }
        out.push('\n');
        let mut last_t: Option<f64> = None;
        for k in &self.keyframes {
            // To 1 µs where that is exact enough to keep the times increasing, else in full.
            let t6 = (k.t * 1e6).round() / 1e6;
            if (t6 - k.t).abs() < 1e-9 && last_t.is_none_or(|l| t6 > l) {
                out += &trim(format!("{t6:.6}"));
                last_t = Some(t6);
            } else {
                out += &format!("{}", k.t);
                last_t = Some(k.t);
            }
            for c in &self.columns {
                // Rounded values stay in range: the range ends are round numbers.
                let v = (c.value(&k.command) * 1e6).round() / 1e6;
                out += ", ";
                out += &trim(format!("{:.6}", v + 0.0));
            }
            out.push('\n');
        }
        out
    }
}

/// `1.500000` -> `1.5`, `2.000000` -> `2`, `-0.000000` -> `0`.
fn trim(s: String) -> String {
    let t = s.trim_end_matches('0').trim_end_matches('.');
    if t == "-0" || t.is_empty() {
        "0".to_owned()
    } else {
        t.to_owned()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Timeline, TimelineError> {
        Timeline::parse(Path::new("a.csv"), text)
    }

    fn error(text: &str) -> String {
        match parse(text) {
            Ok(t) => panic!("parsed {t:?}, expected an error:\n{text}"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn a_good_file_with_names_indices_comments_and_throttle_interpolates() {
        let tl = parse(
            "\u{feff}# a cycle\n\n t , boom, c5, ch7, throttle # header\n0, 0, 0, 1, 0.5\n\
             2, 1, -1, 0, 1 # boom up\r\n4,1,-1,0,1\n",
        )
        .unwrap();
        assert_eq!(
            tl.columns(),
            &[
                Column::Channel(1),
                Column::Channel(5),
                Column::Channel(7),
                Column::Throttle
            ]
        );
        assert_eq!(tl.keyframes().len(), 3);
        assert_eq!(tl.duration(), 4.0);
        let c = tl.sample(1.0);
        assert_eq!(
            (c.channels[1], c.channels[5], c.channels[7], c.throttle),
            (0.5, -0.5, 0.5, 0.75)
        );
        assert_eq!(c.channels[0], 0.0, "channels not in the header stay 0");
        // Held before the first and after the last keyframe.
        assert_eq!(tl.sample(-1.0), tl.keyframes()[0].command);
        assert_eq!(tl.sample(9.0).channels[1], 1.0);
    }

    #[test]
    fn a_missing_throttle_column_is_the_default_and_one_keyframe_is_a_constant() {
        let tl = parse("t,slew,arm,bucket\n0.5,0.2,-0.3,1\n").unwrap();
        let c = tl.sample(0.0);
        assert_eq!(c.throttle, DEFAULT_THROTTLE);
        assert_eq!(&c.channels[..4], &[0.2, 0.0, -0.3, 1.0]);
        assert_eq!(tl.sample(100.0), c);
        assert_eq!(tl.duration(), 0.5);
    }

    #[test]
    fn each_bad_input_names_its_file_line_and_fault() {
        for (text, want) in [
            ("", "a.csv: empty timeline (no header line)"),
            ("# only a comment\n\n", "a.csv: empty timeline"),
            (
                "time,boom\n0,0\n",
                "a.csv:1: the header must start with 't', not 'time,boom'",
            ),
            ("# c\nt,elbow\n0,0\n", "a.csv:2: unknown column 'elbow'"),
            ("t,c16\n0,0\n", "a.csv:1: unknown column 'c16'"),
            ("t,ch\n0,0\n", "a.csv:1: unknown column 'ch'"),
            ("t,c-1\n0,0\n", "a.csv:1: unknown column 'c-1'"),
            (
                "t,boom,c1\n0,0,0\n",
                "a.csv:1: column 'c1' drives the same input as column 'boom'",
            ),
            (
                "t,throttle,throttle\n",
                "a.csv:1: column 'throttle' drives the same input",
            ),
            ("t,boom\n", "a.csv: no keyframes after the header"),
            ("t,boom\n0\n", "a.csv:2: 1 values, the header has 2 columns"),
            (
                "t,boom\n0,0,\n",
                "a.csv:2: 3 values, the header has 2 columns",
            ),
            (
                "t,arm\n0,0\n1,fast\n",
                "a.csv:3: column 2 'arm': 'fast' is not a number",
            ),
            ("t,arm\n0,\n", "a.csv:2: column 2 'arm': '' is not a number"),
            (
                "t,arm\nnan,0\n",
                "a.csv:2: column 1 't': 'nan' is not a number",
            ),
            (
                "t,arm\n0,inf\n",
                "a.csv:2: column 2 'arm': 'inf' is not a number",
            ),
            (
                "t,boom\n0,1.5\n",
                "a.csv:2: column 2 'boom': 1.5 is out of range -1..1",
            ),
            (
                "t,boom,throttle\n0,0,1.2\n",
                "a.csv:2: column 3 'throttle': 1.2 is out of range 0..1",
            ),
            (
                "t,throttle\n0,-0.1\n",
                "column 2 'throttle': -0.1 is out of range 0..1",
            ),
            ("t,boom\n-1,0\n", "a.csv:2: t = -1 is negative"),
            (
                "t,boom\n0,0\n0,1\n",
                "a.csv:3: t = 0 does not increase (previous 0)",
            ),
            (
                "t,boom\n0,0\n2,0\n1,0\n",
                "a.csv:4: t = 1 does not increase (previous 2)",
            ),
        ] {
            let e = error(text);
            assert!(e.contains(want), "{text:?}: want {want:?}, got {e:?}");
        }
    }

    #[test]
    fn an_unreadable_file_is_an_error_with_its_path() {
        let e = Timeline::load(Path::new("/nonexistent/cycle.csv")).unwrap_err();
        assert_eq!(e.line, 0);
        assert!(matches!(e.kind, TimelineErrorKind::Io(_)));
        assert!(
            e.to_string()
                .starts_with("/nonexistent/cycle.csv: cannot read"),
            "{e}"
        );
    }

    #[test]
    fn column_names() {
        assert_eq!(Column::from_name("bucket"), Some(Column::Channel(3)));
        assert_eq!(Column::from_name("c0"), Some(Column::Channel(0)));
        assert_eq!(Column::from_name("ch15"), Some(Column::Channel(15)));
        assert_eq!(Column::from_name("c+1"), None);
        assert_eq!(Column::from_name("Boom"), None);
    }

    #[test]
    fn a_fit_reproduces_its_samples_within_the_tolerance_and_reads_back() {
        // A ramp, a hold, a sine and a step on two channels and the throttle, at 1 kHz.
        let samples: Vec<(f64, Command)> = (0..5000)
            .map(|i| {
                let t = i as f64 * 1e-3;
                let mut c = Command::default();
                c.channels[1] = (t / 2.0).min(1.0);
                c.channels[6] = if t < 3.0 { (2.0 * t).sin() * 0.5 } else { -0.3 };
                c.throttle = if t < 1.0 { 0.5 } else { 0.9 };
                (t, c)
            })
            .collect();
        let cols = [Column::Channel(1), Column::Channel(6), Column::Throttle];
        let tol = 1e-3;
        let fit = Timeline::fit(&cols, &samples, tol).expect("fits");
        let n = fit.keyframes().len();
        assert!(n < 200, "{n} keyframes for a smooth 5 s signal");
        assert_eq!(fit.keyframes()[0].t, 0.0);
        assert_eq!(fit.duration(), 4.999);
        let text = fit.to_csv("made by a test\nsecond line");
        assert!(text.starts_with("# made by a test\n# second line\nt, c1, c6, throttle\n"));
        let back = parse(&text).expect("reads back");
        assert_eq!(back.keyframes().len(), n);
        assert_eq!(back.columns(), &cols);
        let worst = samples.iter().fold(0.0f64, |w, (t, c)| {
            let b = back.sample(*t);
            let d = (b.channels[1] - c.channels[1])
                .abs()
                .max((b.channels[6] - c.channels[6]).abs())
                .max((b.throttle - c.throttle).abs());
            w.max(d)
        });
        // The tolerance of the fit plus the 1e-6 rounding of the file.
        assert!(worst <= tol + 2e-6, "worst {worst}");
        // A step in the throttle is kept as two keyframes 1 ms apart.
        let k = back.keyframes();
        assert!(
            k.windows(2).any(|w| w[0].t == 0.999 && w[1].t == 1.0),
            "the step"
        );
    }

    #[test]
    fn a_fit_rejects_what_no_file_could_hold() {
        let c = Command::default();
        let cols = [Column::Channel(0)];
        assert!(Timeline::fit(&cols, &[], 1e-3).is_none());
        let both = [Column::Channel(0), Column::Channel(0)];
        assert!(Timeline::fit(&both, &[(0.0, c)], 1e-3).is_none());
        let past = [Column::Channel(MAX_CHANNELS)];
        assert!(Timeline::fit(&past, &[(0.0, c)], 1e-3).is_none());
        assert!(Timeline::fit(&cols, &[(1.0, c), (1.0, c)], 1e-3).is_none());
        assert!(Timeline::fit(&cols, &[(-1.0, c)], 1e-3).is_none());
        let mut bad = c;
        bad.channels[0] = f64::NAN;
        assert!(Timeline::fit(&cols, &[(0.0, bad)], 1e-3).is_none());
        // Out of range: clamped, as a file must be.
        let mut big = c;
        big.channels[0] = 3.0;
        let one = Timeline::fit(&cols, &[(0.0, big)], 1e-3).expect("one keyframe");
        assert_eq!(one.keyframes()[0].command.channels[0], 1.0);
        assert!(parse(&one.to_csv("")).is_ok());
        // Times closer than 1 µs, or not whole µs, are written in full and read back.
        let mut step = c;
        step.channels[0] = 1.0;
        let odd = [
            (0.0, c),
            (1.0 / 1500.0, c),
            (1.0 / 1500.0 + 1e-8, step),
            (0.01, step),
        ];
        let fit = Timeline::fit(&cols, &odd, 1e-4).expect("fits");
        let back = parse(&fit.to_csv("")).expect("reads back");
        assert_eq!(back.keyframes(), fit.keyframes());
    }
}
