//! The refinement step of the excavator paper's iterations: three variants span a
//! parameter (min, mid, max; e.g. bucket breadth), a study measured a metric for each, and
//! the next round tries three new values. (metrics.csv, values, metric) => three values,
//! and with `write` their variant folders and `<variant>` lines in machine.xml.
//!
//! The rule, with `d` the old spacing `(max - min) / 2`:
//! - best at the middle: zoom in around the vertex `x*` of the parabola through the three
//!   points (the middle value if the parabola does not peak inside the range):
//!   `x* - d/2, x*, x* + d/2`;
//! - best at an end: move the range past that end with the same spacing, keeping the best:
//!   `max, max + d, max + 2d` (or `min - 2d, min - d, min`);
//! - the metric equal at all three: widen, `min - d, mid, max + d`.
//!
//! Values are then held within `--min`/`--max`.

use super::FileError;
use sim_physics::load::LoadError;
use std::fmt;
use std::path::{Path, PathBuf};

/// A `--set`/`--scale` argument that is not `TAG.ATTR[INDEX]`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum AttrRefError {
    /// `[...]` that is not `[N]`.
    Index {
        arg: String,
    },
    NotTagAttr {
        arg: String,
    },
}

impl fmt::Display for AttrRefError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            AttrRefError::Index { arg } => write!(f, "'{arg}': the index must be [N]"),
            AttrRefError::NotTagAttr { arg } => write!(f, "'{arg}' is not TAG.ATTR[INDEX]"),
        }
    }
}

impl std::error::Error for AttrRefError {}

/// A `--values` argument that is not three `VARIANT=VALUE`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ValuesError {
    NotVariantValue {
        part: String,
    },
    NotANumber {
        value: String,
    },
    /// Not three values (how many).
    Count(usize),
}

impl fmt::Display for ValuesError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ValuesError::NotVariantValue { part } => {
                write!(f, "--values: '{part}' is not VARIANT=VALUE")
            }
            ValuesError::NotANumber { value } => write!(f, "--values: '{value}' is not a number"),
            ValuesError::Count(n) => write!(
                f,
                "--values needs the three variants (min, mid, max), got {n}"
            ),
        }
    }
}

impl std::error::Error for ValuesError {}

/// Why no next round could be proposed.
#[derive(Debug, Clone, PartialEq)]
pub enum ProposeError {
    /// Two of the three values are equal (sorted).
    Equal([f64; 3]),
    /// The bounds clamp the proposal to fewer than three values.
    NoRoom {
        lo: f64,
        hi: f64,
        reason: String,
        values: [f64; 3],
    },
}

impl fmt::Display for ProposeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ProposeError::Equal([x0, x1, x2]) => {
                write!(f, "the three values must differ: {x0}, {x1}, {x2}")
            }
            ProposeError::NoRoom {
                lo,
                hi,
                reason,
                values,
            } => write!(
                f,
                "the bounds {lo}..{hi} leave no room for three values ({reason}: {values:?})"
            ),
        }
    }
}

impl std::error::Error for ProposeError {}

/// What is wrong with a metrics.csv for [`metric_by_variant`]; each names the file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum MetricsCsvError {
    Empty {
        file: PathBuf,
    },
    NoColumn {
        file: PathBuf,
        name: String,
        columns: Vec<String>,
    },
    /// Not CSV (an unterminated quote, not UTF-8, ...).
    Csv {
        file: PathBuf,
        reason: String,
    },
    /// `line` counts from 1 (the header).
    TooFewCells {
        file: PathBuf,
        line: usize,
    },
    NotANumber {
        file: PathBuf,
        line: usize,
        metric: String,
        value: String,
    },
    /// No row has `slot=variant` (`seen`: the variants it has).
    NoRow {
        file: PathBuf,
        slot: String,
        variant: String,
        seen: Vec<String>,
    },
    /// No combination of the other slots ran all `variants` without a fault.
    NoCompleteCombination {
        file: PathBuf,
        variants: Vec<String>,
    },
}

impl fmt::Display for MetricsCsvError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MetricsCsvError::Empty { file } => write!(f, "{}: empty", file.display()),
            MetricsCsvError::Csv { file, reason } => write!(f, "{}: {reason}", file.display()),
            MetricsCsvError::NoColumn {
                file,
                name,
                columns,
            } => write!(
                f,
                "{}: no column '{name}' (columns: {})",
                file.display(),
                columns.join(", ")
            ),
            MetricsCsvError::TooFewCells { file, line } => {
                write!(f, "{} line {line}: too few cells", file.display())
            }
            MetricsCsvError::NotANumber {
                file,
                line,
                metric,
                value,
            } => write!(
                f,
                "{} line {line}: {metric} '{value}' is not a number",
                file.display()
            ),
            MetricsCsvError::NoRow {
                file,
                slot,
                variant,
                seen,
            } => write!(
                f,
                "{} has no row with {slot}={variant} (it has: {})",
                file.display(),
                seen.join(", ")
            ),
            MetricsCsvError::NoCompleteCombination { file, variants } => write!(
                f,
                "{}: no combination of the other slots ran without a fault for all of {}",
                file.display(),
                variants.join(", ")
            ),
        }
    }
}

impl std::error::Error for MetricsCsvError {}

/// Why [`edit_component`] could not set or scale a number.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum EditError {
    /// The attribute (`value`) has fewer numbers than `index + 1`.
    NoNumber {
        tag: String,
        attr: String,
        value: String,
        index: usize,
    },
    /// A number to scale is not one.
    NotANumber {
        tag: String,
        attr: String,
        value: String,
    },
    /// No such element with that attribute in the template.
    NotFound { tag: String, attr: String },
    /// The component is not well-formed XML.
    Xml { reason: String },
}

impl fmt::Display for EditError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EditError::NoNumber {
                tag,
                attr,
                value,
                index,
            } => write!(f, "<{tag} {attr}=\"{value}\"> has no number [{index}]"),
            EditError::NotANumber { tag, attr, value } => {
                write!(f, "<{tag} {attr}>: '{value}' is not a number to scale")
            }
            EditError::NotFound { tag, attr } => {
                write!(f, "no <{tag} {attr}=\"...\"> in the template component")
            }
            EditError::Xml { reason } => write!(f, "the template component: {reason}"),
        }
    }
}

impl std::error::Error for EditError {}

/// Why `sim study refine` proposed or wrote nothing.
#[derive(Debug)]
pub enum RefineError {
    /// `--values` does not give three variants.
    ValuesCount,
    /// `--metric` or `--slot` missing.
    MetricOrSlotMissing,
    /// The `--metrics` file could not be read.
    MetricsFile {
        path: PathBuf,
        error: std::io::Error,
    },
    Csv(MetricsCsvError),
    Propose(ProposeError),
    /// `--write` without `--model`.
    WriteNeedsModel,
    /// `--write` without `--set`.
    WriteNeedsSet,
    /// The machine does not load: file, line, column, element.
    Spec(LoadError),
    /// The machine declares no slot of that name.
    NoSlot {
        machine: PathBuf,
        slot: String,
    },
    /// The slot has no variant named as the template.
    NoTemplate {
        slot: String,
        template: String,
    },
    /// `--values` gives no value for the template variant.
    NoTemplateValue {
        template: String,
    },
    File(FileError),
    /// A template file could not be copied.
    Copy {
        from: PathBuf,
        to: PathBuf,
        error: std::io::Error,
    },
    /// The slot is not declared in the machine file itself.
    SlotNotInFile {
        slot: String,
        machine: PathBuf,
    },
    /// No `<variant>` line of the template in the slot (`line`: its start).
    NoTemplateLine {
        machine: PathBuf,
        line: String,
        slot: String,
    },
    /// The slot has a variant of the proposed name already.
    VariantExists {
        slot: String,
        name: String,
    },
    /// The new variant's folder exists.
    Exists {
        path: PathBuf,
    },
    Edit(EditError),
    /// The slot has no `</slot>`.
    NoSlotEnd {
        machine: PathBuf,
        slot: String,
    },
    /// A written variant does not load.
    Generated {
        name: String,
        error: LoadError,
    },
}

impl fmt::Display for RefineError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RefineError::ValuesCount => {
                write!(f, "--values needs the three variants (min, mid, max)")
            }
            RefineError::MetricOrSlotMissing => write!(
                f,
                "--metric and --slot are required (see sim study refine --help)"
            ),
            RefineError::MetricsFile { path, error } => {
                write!(f, "--metrics {}: {error}", path.display())
            }
            RefineError::Csv(e) => write!(f, "{e}"),
            RefineError::Propose(e) => write!(f, "{e}"),
            RefineError::WriteNeedsModel => write!(f, "--write needs --model"),
            RefineError::WriteNeedsSet => write!(
                f,
                "--write needs at least one --set TAG.ATTR[I] to put the value in"
            ),
            RefineError::Spec(e) => write!(f, "{e}"),
            RefineError::NoSlot { machine, slot } => {
                write!(f, "{} declares no slot '{slot}'", machine.display())
            }
            RefineError::NoTemplate { slot, template } => {
                write!(f, "slot '{slot}' has no variant '{template}'")
            }
            RefineError::NoTemplateValue { template } => {
                write!(f, "--values gives no value for the template '{template}'")
            }
            RefineError::File(e) => write!(f, "{e}"),
            RefineError::Copy { from, to, error } => {
                write!(f, "{} -> {}: {error}", from.display(), to.display())
            }
            RefineError::SlotNotInFile { slot, machine } => write!(
                f,
                "slot '{slot}' is not declared in {}: add the variants by hand",
                machine.display()
            ),
            RefineError::NoTemplateLine {
                machine,
                line,
                slot,
            } => write!(f, "{}: no {line}...\"> in slot '{slot}'", machine.display()),
            RefineError::VariantExists { slot, name } => {
                write!(f, "slot '{slot}' already has a variant '{name}'")
            }
            RefineError::Exists { path } => write!(f, "{} exists already", path.display()),
            RefineError::Edit(e) => write!(f, "{e}"),
            RefineError::NoSlotEnd { machine, slot } => {
                write!(f, "{}: slot '{slot}' has no </slot>", machine.display())
            }
            RefineError::Generated { name, error } => {
                write!(f, "the generated variant '{name}' does not load: {error}")
            }
        }
    }
}

impl std::error::Error for RefineError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            RefineError::MetricsFile { error, .. } | RefineError::Copy { error, .. } => Some(error),
            RefineError::Csv(e) => Some(e),
            RefineError::Propose(e) => Some(e),
            RefineError::Spec(e) | RefineError::Generated { error: e, .. } => Some(e),
            RefineError::File(e) => Some(e),
            RefineError::Edit(e) => Some(e),
            _ => None,
        }
    }
}

impl From<MetricsCsvError> for RefineError {
    fn from(e: MetricsCsvError) -> Self {
        RefineError::Csv(e)
    }
}

impl From<ProposeError> for RefineError {
    fn from(e: ProposeError) -> Self {
        RefineError::Propose(e)
    }
}

impl From<FileError> for RefineError {
    fn from(e: FileError) -> Self {
        RefineError::File(e)
    }
}

impl From<EditError> for RefineError {
    fn from(e: EditError) -> Self {
        RefineError::Edit(e)
    }
}

/// `path: error` for a file operation.
fn file_error(path: &Path) -> impl FnOnce(std::io::Error) -> FileError + '_ {
    move |error| FileError {
        path: path.to_path_buf(),
        error,
    }
}

/// What `sim study refine` is asked to do.
#[derive(Debug, Clone, Default)]
pub struct RefineConfig {
    pub metrics: PathBuf,
    pub metric: String,
    pub maximize: bool,
    pub slot: String,
    /// `(variant, parameter value)` of the three variants.
    pub values: Vec<(String, f64)>,
    pub model: Option<PathBuf>,
    pub template: Option<String>,
    pub set: Vec<AttrRef>,
    pub scale: Vec<AttrRef>,
    pub lower: Option<f64>,
    pub upper: Option<f64>,
    pub write: bool,
}

/// `TAG.ATTR[I]` (the I-th number of an attribute) or `TAG.ATTR` (every number).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AttrRef {
    pub tag: String,
    pub attr: String,
    pub index: Option<usize>,
}

impl AttrRef {
    pub fn parse(s: &str, needs_index: bool) -> Result<AttrRef, AttrRefError> {
        let (path, index) = match s.split_once('[') {
            Some((p, rest)) => {
                let i = rest
                    .strip_suffix(']')
                    .and_then(|n| n.parse::<usize>().ok())
                    .ok_or_else(|| AttrRefError::Index { arg: s.to_owned() })?;
                (p, Some(i))
            }
            None => (s, None),
        };
        let (tag, attr) = path
            .split_once('.')
            .filter(|(t, a)| !t.is_empty() && !a.is_empty())
            .ok_or_else(|| AttrRefError::NotTagAttr { arg: s.to_owned() })?;
        if needs_index && index.is_none() {
            // A scalar attribute: its only number.
            return Ok(AttrRef {
                tag: tag.to_owned(),
                attr: attr.to_owned(),
                index: Some(0),
            });
        }
        Ok(AttrRef {
            tag: tag.to_owned(),
            attr: attr.to_owned(),
            index,
        })
    }
}

/// `small=0.7,medium=0.9,large=1.1`.
pub fn parse_values(s: &str) -> Result<Vec<(String, f64)>, ValuesError> {
    let mut v = Vec::new();
    for part in s.split(',') {
        let (n, x) = part
            .split_once('=')
            .ok_or_else(|| ValuesError::NotVariantValue {
                part: part.to_owned(),
            })?;
        let x: f64 = x
            .trim()
            .parse()
            .ok()
            .filter(|x: &f64| x.is_finite())
            .ok_or_else(|| ValuesError::NotANumber {
                value: x.trim().to_owned(),
            })?;
        v.push((n.trim().to_owned(), x));
    }
    if v.len() != 3 {
        return Err(ValuesError::Count(v.len()));
    }
    Ok(v)
}

/// The next round.
#[derive(Debug, Clone, PartialEq)]
pub struct Proposal {
    pub values: [f64; 3],
    pub reason: String,
}

/// The rule of the module docs on three `(x, metric)` points.
pub fn propose(
    points: &[(f64, f64); 3],
    maximize: bool,
    lower: Option<f64>,
    upper: Option<f64>,
) -> Result<Proposal, ProposeError> {
    let mut p = *points;
    p.sort_by(|a, b| a.0.total_cmp(&b.0));
    let [(x0, y0), (x1, y1), (x2, y2)] = p;
    if !(x0 < x1 && x1 < x2) {
        return Err(ProposeError::Equal([x0, x1, x2]));
    }
    let sign = if maximize { 1.0 } else { -1.0 };
    let s = [sign * y0, sign * y1, sign * y2];
    let d = (x2 - x0) / 2.0;
    let scale = s.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-300);
    let (values, reason) =
        if (s[0] - s[1]).abs() <= 1e-12 * scale && (s[1] - s[2]).abs() <= 1e-12 * scale {
            (
                [x0 - d, x1, x2 + d],
                "the metric is the same at all three values: widen the range".to_owned(),
            )
        } else if s[1] >= s[0] && s[1] >= s[2] {
            // Vertex of the parabola through the three points.
            let num = (x1 - x0).powi(2) * (s[1] - s[2]) - (x1 - x2).powi(2) * (s[1] - s[0]);
            let den = (x1 - x0) * (s[1] - s[2]) - (x1 - x2) * (s[1] - s[0]);
            let v = x1 - 0.5 * num / den;
            let xs = if den.abs() > 0.0 && v.is_finite() && v > x0 && v < x2 {
                v
            } else {
                x1
            };
            (
                [xs - d / 2.0, xs, xs + d / 2.0],
                format!("best inside the range: zoom in around {xs:.6} with half the spacing"),
            )
        } else if s[2] > s[0] {
            (
                [x2, x2 + d, x2 + 2.0 * d],
                "best at the largest value: move the range up".to_owned(),
            )
        } else {
            (
                [x0 - 2.0 * d, x0 - d, x0],
                "best at the smallest value: move the range down".to_owned(),
            )
        };
    let lo = lower.unwrap_or(f64::NEG_INFINITY);
    let hi = upper.unwrap_or(f64::INFINITY);
    // Rounded to 1e-9 so that 0.9 + 0.2 is written 1.1, not 1.1000000000000001.
    let mut v = values.map(|x| ((x * 1e9).round() / 1e9).clamp(lo, hi));
    v.sort_by(f64::total_cmp);
    if v[0] == v[1] || v[1] == v[2] {
        return Err(ProposeError::NoRoom {
            lo,
            hi,
            reason,
            values,
        });
    }
    Ok(Proposal { values: v, reason })
}

/// The metric of each of `variants` of `slot` in a metrics.csv: the mean over the
/// combinations of the other swept slots that all of them ran without a fault (a run that
/// faulted stopped early, and a mean over different partners would compare unlike rows).
/// Returns `(variant, mean, rows)`.
pub fn metric_by_variant(
    csv: &str,
    file: &Path,
    slot: &str,
    metric: &str,
    variants: &[&str],
) -> Result<Vec<(String, f64, usize)>, MetricsCsvError> {
    // Read by the `csv` crate (quoted cells with commas, doubled quotes); rows may differ in
    // length (a short row is reported by its line).
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(csv.as_bytes());
    let mut records = reader.records();
    let header: Vec<String> = match records.next() {
        Some(Ok(h)) if !(h.len() == 1 && h[0].trim().is_empty()) => {
            h.iter().map(str::to_owned).collect()
        }
        Some(Err(e)) => {
            return Err(MetricsCsvError::Csv {
                file: file.to_path_buf(),
                reason: e.to_string(),
            });
        }
        _ => {
            return Err(MetricsCsvError::Empty {
                file: file.to_path_buf(),
            });
        }
    };
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .ok_or_else(|| MetricsCsvError::NoColumn {
                file: file.to_path_buf(),
                name: name.to_owned(),
                columns: header.iter().map(|h| h.to_string()).collect(),
            })
    };
    let (cs, cm) = (col(slot)?, col(metric)?);
    let fault = header.iter().position(|h| *h == "fault");
    // The slot columns sit between `variant` and the first metric.
    let first_metric = header
        .iter()
        .position(|h| *h == "sim_time_s")
        .unwrap_or(header.len());
    let others: Vec<usize> = (1..first_metric).filter(|&c| c != cs && c != cm).collect();
    // (variant, partners key, value)
    let mut rows: Vec<(String, Vec<String>, f64)> = Vec::new();
    let mut seen: Vec<String> = Vec::new();
    for (i, record) in records.enumerate() {
        let record = record.map_err(|e| MetricsCsvError::Csv {
            file: file.to_path_buf(),
            reason: e.to_string(),
        })?;
        let cells: Vec<String> = record.iter().map(str::to_owned).collect();
        let (Some(v), Some(x)) = (cells.get(cs), cells.get(cm)) else {
            return Err(MetricsCsvError::TooFewCells {
                file: file.to_path_buf(),
                line: i + 2,
            });
        };
        if !seen.contains(v) {
            seen.push(v.clone());
        }
        if fault
            .and_then(|f| cells.get(f))
            .is_some_and(|f| !f.is_empty())
        {
            continue;
        }
        let x: f64 = x.parse().map_err(|_| MetricsCsvError::NotANumber {
            file: file.to_path_buf(),
            line: i + 2,
            metric: metric.to_owned(),
            value: x.clone(),
        })?;
        let key = others
            .iter()
            .map(|&c| cells.get(c).cloned().unwrap_or_default())
            .collect();
        rows.push((v.clone(), key, x));
    }
    for v in variants {
        if !seen.iter().any(|s| s == v) {
            return Err(MetricsCsvError::NoRow {
                file: file.to_path_buf(),
                slot: slot.to_owned(),
                variant: v.to_string(),
                seen,
            });
        }
    }
    let complete = |key: &Vec<String>| {
        variants
            .iter()
            .all(|v| rows.iter().any(|(n, k, _)| n == v && k == key))
    };
    let mut out = Vec::new();
    for v in variants {
        let xs: Vec<f64> = rows
            .iter()
            .filter(|(n, k, _)| n == v && complete(k))
            .map(|r| r.2)
            .collect();
        if xs.is_empty() {
            return Err(MetricsCsvError::NoCompleteCombination {
                file: file.to_path_buf(),
                variants: variants.iter().map(|v| v.to_string()).collect(),
            });
        }
        out.push((
            v.to_string(),
            xs.iter().sum::<f64>() / xs.len() as f64,
            xs.len(),
        ));
    }
    Ok(out)
}

/// `p0_95` (`m` for a minus sign): a variant name (letters, digits, `_`, `-`) for a value.
pub fn variant_name(x: f64) -> String {
    let s = format!("{x:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    format!("p{}", s.replace('.', "_").replace('-', "m"))
}

/// Sets the chosen numbers of `text` (a component file) for `value`; `ratio` scales. The
/// file goes through quick-xml's reader and writer (the loader's XML library): the chosen
/// attributes of the chosen elements are rewritten, every other event (comments, layout,
/// other elements and attributes) is written back as it was read.
pub fn edit_component(
    text: &str,
    set: &[AttrRef],
    scale: &[AttrRef],
    value: f64,
    ratio: f64,
) -> Result<String, EditError> {
    use quick_xml::events::{BytesStart, Event};
    let refs: Vec<(&AttrRef, bool)> = set
        .iter()
        .map(|r| (r, true))
        .chain(scale.iter().map(|r| (r, false)))
        .collect();
    let mut hits = vec![0usize; refs.len()];
    let mut reader = quick_xml::Reader::from_str(text);
    let mut writer = quick_xml::Writer::new(Vec::new());
    let xml_error = |e: &dyn std::fmt::Display| EditError::Xml {
        reason: e.to_string(),
    };
    let edit = |e: &BytesStart<'_>,
                hits: &mut [usize]|
     -> Result<Option<BytesStart<'static>>, EditError> {
        let tag = AsRef::<str>::as_ref(&e.name()).to_owned();
        if !refs.iter().any(|(r, _)| r.tag == tag) {
            return Ok(None);
        }
        let mut out = BytesStart::new(tag.clone());
        for a in e.attributes() {
            let a = a.map_err(|e| xml_error(&e))?;
            let key = AsRef::<str>::as_ref(&a.key).to_owned();
            let hit = refs.iter().position(|(r, _)| r.tag == tag && r.attr == key);
            let Some(k) = hit else {
                out.push_attribute(a);
                continue;
            };
            let (r, is_set) = refs[k];
            let old = a.value.to_string();
            let mut new: Vec<String> = old.split_whitespace().map(str::to_owned).collect();
            if is_set {
                let i = r.index.unwrap_or(0);
                if i >= new.len() {
                    return Err(EditError::NoNumber {
                        tag: r.tag.clone(),
                        attr: r.attr.clone(),
                        value: old,
                        index: i,
                    });
                }
                new[i] = format!("{value}");
            } else {
                for n in new.iter_mut() {
                    let x: f64 = n.parse().map_err(|_| EditError::NotANumber {
                        tag: r.tag.clone(),
                        attr: r.attr.clone(),
                        value: n.clone(),
                    })?;
                    *n = format!("{}", x * ratio);
                }
            }
            out.push_attribute((key.as_str(), new.join(" ").as_str()));
            hits[k] += 1;
        }
        Ok(Some(out))
    };
    loop {
        let ev = reader.read_event().map_err(|e| xml_error(&e))?;
        let ev = match ev {
            Event::Eof => break,
            Event::Start(e) => match edit(&e, &mut hits)? {
                Some(n) => Event::Start(n),
                None => Event::Start(e),
            },
            Event::Empty(e) => match edit(&e, &mut hits)? {
                Some(n) => Event::Empty(n),
                None => Event::Empty(e),
            },
            other => other,
        };
        writer.write_event(ev).map_err(|e| xml_error(&e))?;
    }
    if let Some(k) = hits.iter().position(|&h| h == 0) {
        return Err(EditError::NotFound {
            tag: refs[k].0.tag.clone(),
            attr: refs[k].0.attr.clone(),
        });
    }
    String::from_utf8(writer.into_inner()).map_err(|e| xml_error(&e))
}

/// The `path` of `<variant name="variant">` in `<slot name="slot">` of a machine file, read
/// with quick-xml: `Err(true)` when the file has no such slot, `Err(false)` when the slot has
/// no such variant.
pub fn slot_variant_path(xml: &str, slot: &str, variant: &str) -> Result<String, bool> {
    use quick_xml::events::Event;
    let mut reader = quick_xml::Reader::from_str(xml);
    let (mut in_slot, mut seen_slot) = (false, false);
    loop {
        match reader.read_event() {
            Err(_) | Ok(Event::Eof) => return Err(!seen_slot),
            Ok(Event::Start(e)) if AsRef::<str>::as_ref(&e.name()) == "slot" => {
                in_slot = attr(&e, "name").as_deref() == Some(slot);
                seen_slot |= in_slot;
            }
            Ok(Event::End(e)) if AsRef::<str>::as_ref(&e.name()) == "slot" => in_slot = false,
            Ok(Event::Empty(e) | Event::Start(e))
                if in_slot
                    && AsRef::<str>::as_ref(&e.name()) == "variant"
                    && attr(&e, "name").as_deref() == Some(variant) =>
            {
                return attr(&e, "path").ok_or(false);
            }
            Ok(_) => {}
        }
    }
}

fn attr(e: &quick_xml::events::BytesStart<'_>, key: &str) -> Option<String> {
    e.attributes().flatten().find_map(|a| {
        (AsRef::<str>::as_ref(&a.key) == key).then(|| {
            a.normalized_value(quick_xml::XmlVersion::Implicit1_0)
                .map(|v| v.into_owned())
                .unwrap_or_default()
        })
    })
}

/// `xml` with `<variant name=".." path=".."/>` elements added at the end of
/// `<slot name="slot">`, each on its own line indented as the slot's last variant; every
/// other event written back as read (quick-xml). `None` when the slot is not in the file.
pub fn insert_variants(xml: &str, slot: &str, new: &[(String, String)]) -> Option<String> {
    use quick_xml::events::{BytesStart, BytesText, Event};
    let mut reader = quick_xml::Reader::from_str(xml);
    let mut writer = quick_xml::Writer::new(Vec::new());
    let mut in_slot = false;
    let mut done = false;
    // Whitespace is held back one event: the space before `</slot>` must follow the new lines.
    let mut pending: Option<Event<'_>> = None;
    let mut sep = String::from("\n    ");
    loop {
        let ev = reader.read_event().ok()?;
        if matches!(ev, Event::Eof) {
            break;
        }
        if matches!(ev, Event::Text(_)) {
            if let Some(p) = pending.take() {
                writer.write_event(p).ok()?;
            }
            pending = Some(ev);
            continue;
        }
        match &ev {
            Event::Start(e) if AsRef::<str>::as_ref(&e.name()) == "slot" => {
                in_slot = attr(e, "name").as_deref() == Some(slot);
            }
            Event::Empty(e) | Event::Start(e)
                if in_slot && AsRef::<str>::as_ref(&e.name()) == "variant" =>
            {
                if let Some(Event::Text(t)) = &pending {
                    sep = AsRef::<str>::as_ref(t).to_owned();
                }
            }
            Event::End(e) if in_slot && AsRef::<str>::as_ref(&e.name()) == "slot" => {
                for (name, path) in new {
                    writer
                        .write_event(Event::Text(BytesText::from_escaped(sep.as_str())))
                        .ok()?;
                    let mut v = BytesStart::new("variant");
                    v.push_attribute(("name", name.as_str()));
                    v.push_attribute(("path", path.as_str()));
                    writer.write_event(Event::Empty(v)).ok()?;
                }
                in_slot = false;
                done = true;
            }
            _ => {}
        }
        if let Some(p) = pending.take() {
            writer.write_event(p).ok()?;
        }
        writer.write_event(ev).ok()?;
    }
    if let Some(p) = pending.take() {
        writer.write_event(p).ok()?;
    }
    if !done {
        return None;
    }
    String::from_utf8(writer.into_inner()).ok()
}

fn copy_dir(from: &Path, to: &Path) -> Result<(), RefineError> {
    std::fs::create_dir_all(to).map_err(file_error(to))?;
    let rd = std::fs::read_dir(from).map_err(file_error(from))?;
    for entry in rd {
        let entry = entry.map_err(file_error(from))?;
        let p = entry.path();
        let q = to.join(entry.file_name());
        if p.is_dir() {
            copy_dir(&p, &q)?;
        } else {
            std::fs::copy(&p, &q).map_err(|error| RefineError::Copy {
                from: p.clone(),
                to: q.clone(),
                error,
            })?;
        }
    }
    Ok(())
}

/// What `refine` did.
#[derive(Debug, Clone)]
pub struct RefineOutcome {
    pub proposal: Proposal,
    /// `(variant, metric, rows)` read from the metrics.
    pub measured: Vec<(String, f64, usize)>,
    /// `(variant name, value, folder)` written.
    pub written: Vec<(String, f64, PathBuf)>,
}

/// Reads the metrics, proposes, and with `write` generates the variants.
pub fn run(cfg: &RefineConfig) -> Result<RefineOutcome, RefineError> {
    if cfg.values.len() != 3 {
        return Err(RefineError::ValuesCount);
    }
    if cfg.metric.is_empty() || cfg.slot.is_empty() {
        return Err(RefineError::MetricOrSlotMissing);
    }
    let csv = std::fs::read_to_string(&cfg.metrics).map_err(|error| RefineError::MetricsFile {
        path: cfg.metrics.clone(),
        error,
    })?;
    let names: Vec<&str> = cfg.values.iter().map(|(n, _)| n.as_str()).collect();
    let measured = metric_by_variant(&csv, &cfg.metrics, &cfg.slot, &cfg.metric, &names)?;
    let mut pts = [(0.0, 0.0); 3];
    for (i, (name, x)) in cfg.values.iter().enumerate() {
        let m =
            measured
                .iter()
                .find(|(n, _, _)| n == name)
                .ok_or_else(|| MetricsCsvError::NoRow {
                    file: cfg.metrics.clone(),
                    slot: cfg.slot.clone(),
                    variant: name.clone(),
                    seen: measured.iter().map(|m| m.0.clone()).collect(),
                })?;
        pts[i] = (*x, m.1);
    }
    let proposal = propose(&pts, cfg.maximize, cfg.lower, cfg.upper)?;
    let mut written = Vec::new();
    if cfg.write {
        written = write_variants(cfg, &proposal)?;
    }
    Ok(RefineOutcome {
        proposal,
        measured,
        written,
    })
}

/// The lines `sim study refine` prints.
pub fn report_lines(cfg: &RefineConfig, o: &RefineOutcome) -> Vec<String> {
    let mut out = vec![format!(
        "sim study refine: {} of slot {} ({}):",
        cfg.metric,
        cfg.slot,
        if cfg.maximize { "maximize" } else { "minimize" }
    )];
    for (name, x) in &cfg.values {
        if let Some((_, m, n)) = o.measured.iter().find(|(v, _, _)| v == name) {
            out.push(format!(
                "  {name} = {x}: {m:.6} (mean of {n} rows: the partners all three ran without a fault)"
            ));
        }
    }
    let v = o.proposal.values;
    out.push(format!(
        "  next values: {}, {}, {} ({})",
        v[0], v[1], v[2], o.proposal.reason
    ));
    for (name, x, dir) in &o.written {
        out.push(format!("  wrote variant {name} = {x}: {}", dir.display()));
    }
    out
}

fn write_variants(
    cfg: &RefineConfig,
    p: &Proposal,
) -> Result<Vec<(String, f64, PathBuf)>, RefineError> {
    let model = cfg.model.as_ref().ok_or(RefineError::WriteNeedsModel)?;
    if cfg.set.is_empty() {
        return Err(RefineError::WriteNeedsSet);
    }
    let machine = if model.is_dir() {
        model.join("machine.xml")
    } else {
        model.clone()
    };
    let root = machine
        .parent()
        .map_or_else(|| PathBuf::from("."), Path::to_path_buf);
    let spec = sim_physics::load::Loader::new(model)
        .load_spec()
        .map_err(RefineError::Spec)?;
    let slot = spec
        .slots
        .iter()
        .find(|s| s.name == cfg.slot)
        .ok_or_else(|| RefineError::NoSlot {
            machine: machine.clone(),
            slot: cfg.slot.clone(),
        })?;
    let template = cfg.template.clone().unwrap_or_else(|| {
        let mut v = cfg.values.clone();
        v.sort_by(|a, b| a.1.total_cmp(&b.1));
        v[1].0.clone()
    });
    let (_, tpath) = slot
        .variants
        .iter()
        .find(|(n, _)| *n == template)
        .ok_or_else(|| RefineError::NoTemplate {
            slot: cfg.slot.clone(),
            template: template.clone(),
        })?;
    let tvalue = cfg
        .values
        .iter()
        .find(|(n, _)| *n == template)
        .map(|v| v.1)
        .ok_or_else(|| RefineError::NoTemplateValue {
            template: template.clone(),
        })?;
    let xml = std::fs::read_to_string(&machine).map_err(file_error(&machine))?;
    let trel = slot_variant_path(&xml, &cfg.slot, &template).map_err(|no_slot| {
        if no_slot {
            RefineError::SlotNotInFile {
                slot: cfg.slot.clone(),
                machine: machine.clone(),
            }
        } else {
            RefineError::NoTemplateLine {
                machine: machine.clone(),
                line: format!("<variant name=\"{template}\" path=\""),
                slot: cfg.slot.clone(),
            }
        }
    })?;
    let rel_parent = Path::new(&trel)
        .parent()
        .map_or_else(PathBuf::new, Path::to_path_buf);
    let mut written = Vec::new();
    let mut lines: Vec<(String, String)> = Vec::new();
    for &x in &p.values {
        if cfg.values.iter().any(|(_, v)| *v == x) {
            continue; // measured already
        }
        let name = variant_name(x);
        if slot.variants.iter().any(|(n, _)| *n == name) {
            return Err(RefineError::VariantExists {
                slot: cfg.slot.clone(),
                name,
            });
        }
        let rel = rel_parent.join(&name);
        let dest = root.join(&rel);
        if dest.exists() {
            return Err(RefineError::Exists { path: dest });
        }
        let ratio = if tvalue != 0.0 { x / tvalue } else { 1.0 };
        let component = if tpath.is_dir() {
            copy_dir(tpath, &dest)?;
            dest.join("component.xml")
        } else {
            std::fs::create_dir_all(&dest).map_err(file_error(&dest))?;
            let c = dest.join("component.xml");
            std::fs::copy(tpath, &c).map_err(file_error(&c))?;
            c
        };
        let text = std::fs::read_to_string(&component).map_err(file_error(&component))?;
        let edited = edit_component(&text, &cfg.set, &cfg.scale, x, ratio)?;
        let note = format!(
            "<!-- Generated by `sim study refine` from variant \"{template}\": {} = {x} ({}). -->\n",
            cfg.set
                .iter()
                .map(|r| format!("{}.{}[{}]", r.tag, r.attr, r.index.unwrap_or(0)))
                .collect::<Vec<_>>()
                .join(", "),
            p.reason
        );
        std::fs::write(&component, format!("{note}{edited}")).map_err(file_error(&component))?;
        lines.push((name.clone(), rel.display().to_string()));
        written.push((name, x, dest));
    }
    let xml = insert_variants(&xml, &cfg.slot, &lines).ok_or_else(|| RefineError::NoSlotEnd {
        machine: machine.clone(),
        slot: cfg.slot.clone(),
    })?;
    std::fs::write(&machine, xml).map_err(file_error(&machine))?;
    for (name, _, _) in &written {
        sim_physics::load::Loader::new(model)
            .variant(&cfg.slot, name)
            .load()
            .map_err(|error| RefineError::Generated {
                name: name.clone(),
                error,
            })?;
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_proposal_zooms_in_moves_or_widens() {
        let p = propose(&[(0.7, 10.0), (0.9, 14.0), (1.1, 12.0)], true, None, None).unwrap();
        assert!(p.reason.contains("zoom"), "{p:?}");
        assert!(p.values[1] > 0.9 && p.values[1] < 1.1, "{p:?}");
        assert!((p.values[2] - p.values[0] - 0.2).abs() < 1e-12);
        let p = propose(&[(0.7, 10.0), (0.9, 12.0), (1.1, 14.0)], true, None, None).unwrap();
        assert_eq!(p.values, [1.1, 1.3, 1.5]);
        let p = propose(
            &[(0.7, 10.0), (0.9, 12.0), (1.1, 14.0)],
            false,
            Some(0.4),
            None,
        )
        .unwrap();
        assert!(
            (p.values[0] - 0.4).abs() < 1e-12 && p.values[2] == 0.7,
            "{p:?}"
        );
        let p = propose(&[(1.0, 5.0), (2.0, 5.0), (3.0, 5.0)], true, None, None).unwrap();
        assert_eq!(p.values, [0.0, 2.0, 4.0]);
        assert!(propose(&[(1.0, 5.0), (1.0, 6.0), (3.0, 5.0)], true, None, None).is_err());
    }

    #[test]
    fn the_metric_is_compared_over_partners_every_variant_ran_without_a_fault() {
        let csv = "variant,bucket,arm,sim_time_s,fuel_l,fault\n\
                   x,a,s,1,10,\nx,a,l,1,1,\nx,b,s,1,0.5,\"boom\"\nx,b,l,1,2,\nx,c,s,1,30,\nx,c,l,1,3,\n";
        let m = metric_by_variant(
            csv,
            Path::new("m.csv"),
            "bucket",
            "fuel_l",
            &["a", "b", "c"],
        )
        .unwrap();
        assert_eq!(
            m,
            [
                ("a".into(), 1.0, 1),
                ("b".into(), 2.0, 1),
                ("c".into(), 3.0, 1)
            ]
        );
        let e = metric_by_variant(
            csv,
            Path::new("m.csv"),
            "bucket",
            "fuel_l",
            &["a", "z", "c"],
        )
        .unwrap_err();
        assert!(e.to_string().contains("no row with bucket=z"), "{e}");
    }

    #[test]
    fn component_numbers_are_set_and_scaled() {
        let t = r#"<body><inertial mass="700" com="0 0 0"/><visual shape="box" size="1.2 0.9 0.9"/><visualx size="1 1 1"/></body>"#;
        let set = [AttrRef::parse("visual.size[1]", true).unwrap()];
        let scale = [AttrRef::parse("inertial.mass", false).unwrap()];
        let out = edit_component(t, &set, &scale, 1.2, 2.0).unwrap();
        assert!(out.contains(r#"size="1.2 1.2 0.9""#), "{out}");
        assert!(out.contains(r#"mass="1400""#), "{out}");
        assert!(out.contains(r#"<visualx size="1 1 1"/>"#), "{out}");
        assert!(
            edit_component(
                t,
                &[AttrRef::parse("joint.axis[0]", true).unwrap()],
                &[],
                1.0,
                1.0
            )
            .is_err()
        );
        let m = "<machine>\n  <!-- buckets -->\n  <slot name=\"bucket\" default=\"a\">\n    <variant name=\"a\" path=\"b/a\"/>\n  </slot>\n  <slot name=\"arm\" default=\"x\"><variant name=\"a\" path=\"q\"/></slot>\n</machine>\n";
        assert_eq!(slot_variant_path(m, "bucket", "a").unwrap(), "b/a");
        assert_eq!(slot_variant_path(m, "arm", "a").unwrap(), "q");
        assert_eq!(slot_variant_path(m, "bucket", "z"), Err(false));
        assert_eq!(slot_variant_path(m, "boom", "a"), Err(true));
        let out = insert_variants(m, "bucket", &[("p1".into(), "b/p1".into())]).unwrap();
        assert_eq!(
            out,
            m.replace(
                "b/a\"/>\n  </slot>",
                "b/a\"/>\n    <variant name=\"p1\" path=\"b/p1\"/>\n  </slot>"
            )
        );
        assert!(insert_variants(m, "boom", &[]).is_none());
        assert_eq!(variant_name(0.95), "p0_95");
        assert_eq!(variant_name(-1.5), "pm1_5");
        assert_eq!(variant_name(2.0), "p2");
    }
}
