//! Load errors: every one names the file, line, column, the element path and what is wrong.

use std::fmt;
use std::path::{Path, PathBuf};

/// Most characters of an attribute value that a message quotes.
pub const QUOTE_LEN: usize = 40;

/// An attribute value as a message quotes it: at most [`QUOTE_LEN`] characters (then `…`),
/// control characters as `?`. Only values of files that parsed as XML with this format's
/// root element are quoted at all; see `docs/limits-and-trust.md`.
pub fn shown(value: &str) -> String {
    let mut out: String = value
        .chars()
        .take(QUOTE_LEN)
        .map(|c| if c.is_control() { '?' } else { c })
        .collect();
    if value.chars().nth(QUOTE_LEN).is_some() {
        out.push('…');
    }
    out
}

/// A number as messages write it: plainly, or in exponent form when it is very large or
/// very small (1e300 is not written out in 301 digits).
fn number(v: f64) -> String {
    let plain = format!("{v}");
    if plain.len() <= 24 {
        plain
    } else {
        format!("{v:e}")
    }
}

/// Where in which file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Location {
    pub file: PathBuf,
    /// From 1; 0 when the problem is with the file as a whole.
    pub line: usize,
    /// From 1; 0 when the problem is with the file as a whole.
    pub column: usize,
}

impl Location {
    /// A location that names only a file (it could not be read, for example).
    pub fn file_only(path: &Path) -> Location {
        Location {
            file: path.to_path_buf(),
            line: 0,
            column: 0,
        }
    }
}

/// What is wrong.
#[derive(Debug, Clone, PartialEq)]
pub enum ErrorKind {
    /// The file could not be read.
    Io(String),
    /// Not well-formed XML.
    Syntax(String),
    /// An element this format does not know here.
    UnknownElement {
        found: String,
        allowed: &'static [&'static str],
    },
    /// An attribute this element does not take.
    UnknownAttribute {
        found: String,
        allowed: &'static [&'static str],
    },
    /// A required attribute is absent.
    MissingAttribute(&'static str),
    /// A required child element is absent.
    MissingElement(&'static str),
    /// A value that should be a number is not one.
    NotANumber { attribute: String, value: String },
    /// A number that is NaN or infinite.
    NonFinite { attribute: String, value: String },
    /// A vector with the wrong count of numbers.
    WrongLength {
        attribute: String,
        expected: usize,
        found: usize,
    },
    /// A number outside the range the quantity allows.
    OutOfRange {
        attribute: String,
        value: f64,
        requirement: &'static str,
    },
    /// A name that refers to nothing.
    UnknownName {
        what: &'static str,
        name: String,
        known: Vec<String>,
    },
    /// A name used twice.
    DuplicateName {
        what: &'static str,
        name: String,
        first: String,
    },
    /// A body reached twice through tree joints: the loop needs a cut joint.
    JointCycle { body: String, joints: Vec<String> },
    /// A body that no joint connects to the world.
    Unattached { body: String },
    /// The inertia tensor is not positive definite.
    InertiaNotPositiveDefinite { eigenvalues: [f64; 3] },
    /// Principal moments violate the triangle inequality (no real body has them).
    TriangleInequality { moments: [f64; 3] },
    /// A variant group choice that the machine does not declare.
    UnknownVariant {
        slot: String,
        variant: String,
        known: Vec<String>,
    },
    /// A variant chosen for a slot the machine does not have.
    UnknownSlot { slot: String, known: Vec<String> },
    /// Anything else, said in words.
    Invalid(String),
}

/// A model that could not be loaded. Nothing of it was kept.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadError {
    pub location: Location,
    /// The element path, for example `component/body[boom]/marker[foot]`.
    pub element: String,
    pub kind: ErrorKind,
}

impl fmt::Display for ErrorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ErrorKind::Io(e) => write!(f, "cannot read the file: {e}"),
            ErrorKind::Syntax(e) => write!(f, "malformed XML: {e}"),
            ErrorKind::UnknownElement { found, allowed } => {
                write!(
                    f,
                    "unknown element <{found}>; allowed here: {}",
                    allowed.join(", ")
                )
            }
            ErrorKind::UnknownAttribute { found, allowed } => {
                write!(
                    f,
                    "unknown attribute '{found}'; allowed: {}",
                    allowed.join(", ")
                )
            }
            ErrorKind::MissingAttribute(a) => write!(f, "missing attribute '{a}'"),
            ErrorKind::MissingElement(e) => write!(f, "missing element <{e}>"),
            ErrorKind::NotANumber { attribute, value } => {
                write!(
                    f,
                    "attribute '{attribute}': '{}' is not a number",
                    shown(value)
                )
            }
            ErrorKind::NonFinite { attribute, value } => {
                write!(
                    f,
                    "attribute '{attribute}': '{}' is not a finite number",
                    shown(value)
                )
            }
            ErrorKind::WrongLength {
                attribute,
                expected,
                found,
            } => write!(
                f,
                "attribute '{attribute}': expected {expected} numbers, found {found}"
            ),
            ErrorKind::OutOfRange {
                attribute,
                value,
                requirement,
            } => write!(
                f,
                "attribute '{attribute}': {} is out of range ({requirement})",
                number(*value)
            ),
            ErrorKind::UnknownName { what, name, known } => {
                write!(f, "unknown {what} '{name}'")?;
                if !known.is_empty() {
                    let shown: Vec<&str> = known.iter().take(12).map(String::as_str).collect();
                    write!(f, "; known: {}", shown.join(", "))?;
                    if known.len() > shown.len() {
                        write!(f, ", ...")?;
                    }
                }
                Ok(())
            }
            ErrorKind::DuplicateName { what, name, first } => {
                write!(
                    f,
                    "duplicate {what} name '{name}' (first defined at {first})"
                )
            }
            ErrorKind::JointCycle { body, joints } => write!(
                f,
                "body '{body}' is the child of more than one tree joint ({}): a closed loop needs one of them declared cut=\"true\"",
                joints.join(", ")
            ),
            ErrorKind::Unattached { body } => {
                write!(
                    f,
                    "body '{body}' is not connected to the world by any joint"
                )
            }
            ErrorKind::InertiaNotPositiveDefinite { eigenvalues } => write!(
                f,
                "inertia tensor is not positive definite (principal moments {:.6e}, {:.6e}, {:.6e})",
                eigenvalues[0], eigenvalues[1], eigenvalues[2]
            ),
            ErrorKind::TriangleInequality { moments } => write!(
                f,
                "principal moments {:.6e}, {:.6e}, {:.6e} violate the triangle inequality (each must be at most the sum of the other two)",
                moments[0], moments[1], moments[2]
            ),
            ErrorKind::UnknownVariant {
                slot,
                variant,
                known,
            } => write!(
                f,
                "slot '{slot}' has no variant '{variant}'; variants: {}",
                known.join(", ")
            ),
            ErrorKind::UnknownSlot { slot, known } => {
                write!(
                    f,
                    "the machine has no slot '{slot}'; slots: {}",
                    known.join(", ")
                )
            }
            ErrorKind::Invalid(s) => write!(f, "{s}"),
        }
    }
}

impl fmt::Display for LoadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let l = &self.location;
        if l.line > 0 {
            write!(f, "{}:{}:{}: ", l.file.display(), l.line, l.column)?;
        } else {
            write!(f, "{}: ", l.file.display())?;
        }
        if !self.element.is_empty() {
            write!(f, "in <{}>: ", self.element)?;
        }
        write!(f, "{}", self.kind)
    }
}

impl std::error::Error for LoadError {}
