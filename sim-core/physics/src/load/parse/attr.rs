//! [`El`], the typed view of one element: its path and location for errors, its child
//! elements, and its attributes read as names, numbers, vectors, poses and flags.

use crate::load::error::{ErrorKind, LoadError, Location, shown};
use crate::load::limits::{MAX_LENGTH, MAX_LIST_LEN};
use crate::load::spec::Source;
use crate::load::xml::{Attr, Document, Element};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

/// A view of one element with its path, for typed access.
pub(crate) struct El<'a> {
    pub doc: &'a Document,
    pub el: &'a Element,
    pub path: String,
}

use crate::load::xml::path_segment;

impl<'a> El<'a> {
    pub fn root(doc: &'a Document) -> El<'a> {
        El {
            doc,
            el: &doc.root,
            path: path_segment(&doc.root),
        }
    }

    pub fn name(&self) -> &str {
        &self.el.name
    }

    pub fn source(&self) -> Source {
        Source {
            location: Location {
                file: self.doc.file.to_path_buf(),
                line: self.el.line,
                column: self.el.column,
            },
            element: self.path.clone(),
        }
    }

    pub fn err(&self, kind: ErrorKind) -> LoadError {
        self.doc.error_at_element(self.el, &self.path, kind)
    }

    fn attr_err(&self, a: &Attr, kind: ErrorKind) -> LoadError {
        self.doc.error_at(a.offset, &self.path, kind)
    }

    /// Rejects attributes and child elements that are not in the lists.
    pub fn check(
        &self,
        attrs: &'static [&'static str],
        children: &'static [&'static str],
    ) -> Result<(), LoadError> {
        for a in &self.el.attrs {
            if !attrs.contains(&a.name.as_str()) {
                return Err(self.attr_err(
                    a,
                    ErrorKind::UnknownAttribute {
                        found: a.name.clone(),
                        allowed: attrs,
                    },
                ));
            }
        }
        for c in &self.el.children {
            if !children.contains(&c.name.as_str()) {
                let child = self.child_view(c);
                return Err(child.err(ErrorKind::UnknownElement {
                    found: c.name.clone(),
                    allowed: children,
                }));
            }
        }
        Ok(())
    }

    fn child_view(&self, c: &'a Element) -> El<'a> {
        El {
            doc: self.doc,
            el: c,
            path: format!("{}/{}", self.path, path_segment(c)),
        }
    }

    pub fn children(&self) -> impl Iterator<Item = El<'a>> + '_ {
        self.el.children.iter().map(move |c| self.child_view(c))
    }

    pub fn children_named(&self, name: &'static str) -> impl Iterator<Item = El<'a>> + '_ {
        self.el
            .children
            .iter()
            .filter(move |c| c.name == name)
            .map(move |c| self.child_view(c))
    }

    /// At most one child of this name.
    pub fn optional_child(&self, name: &'static str) -> Result<Option<El<'a>>, LoadError> {
        let mut it = self.children_named(name);
        let first = it.next();
        if let Some(second) = it.next() {
            return Err(second.err(ErrorKind::Invalid(format!(
                "<{name}> may appear only once here"
            ))));
        }
        Ok(first)
    }

    fn attr(&self, name: &str) -> Option<&'a Attr> {
        self.el.attrs.iter().find(|a| a.name == name)
    }

    pub fn has(&self, name: &str) -> bool {
        self.attr(name).is_some()
    }

    pub fn opt_str(&self, name: &str) -> Option<&'a str> {
        self.attr(name).map(|a| a.value.as_str())
    }

    pub fn str(&self, name: &'static str) -> Result<&'a str, LoadError> {
        self.opt_str(name)
            .ok_or_else(|| self.err(ErrorKind::MissingAttribute(name)))
    }

    /// A name: non-empty, letters, digits, `_` and `-` only (a `.` separates body and marker).
    pub fn ident(&self, name: &'static str) -> Result<String, LoadError> {
        let a = self
            .attr(name)
            .ok_or_else(|| self.err(ErrorKind::MissingAttribute(name)))?;
        let v = a.value.trim();
        if v.is_empty()
            || v.len() > crate::load::limits::MAX_NAME_LEN
            || !v
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            return Err(self.attr_err(
                a,
                ErrorKind::Invalid(format!(
                    "attribute '{name}': '{}' is not a valid name (letters, digits, '_' and '-' only, at most {} characters)",
                    shown(&a.value),
                    crate::load::limits::MAX_NAME_LEN
                )),
            ));
        }
        Ok(v.to_string())
    }

    fn numbers(&self, a: &Attr) -> Result<Vec<f64>, LoadError> {
        let mut out = Vec::new();
        for tok in a.value.split_whitespace() {
            if out.len() >= MAX_LIST_LEN {
                return Err(self.attr_err(
                    a,
                    ErrorKind::Invalid(format!(
                        "attribute '{}': more than {MAX_LIST_LEN} numbers (the loader's limit)",
                        a.name
                    )),
                ));
            }
            let x: f64 = tok.parse().map_err(|_| {
                self.attr_err(
                    a,
                    ErrorKind::NotANumber {
                        attribute: a.name.clone(),
                        value: tok.to_string(),
                    },
                )
            })?;
            if !x.is_finite() {
                return Err(self.attr_err(
                    a,
                    ErrorKind::NonFinite {
                        attribute: a.name.clone(),
                        value: tok.to_string(),
                    },
                ));
            }
            out.push(x);
        }
        Ok(out)
    }

    /// A list of numbers of any length (possibly empty if absent).
    pub fn list(&self, name: &str) -> Result<Option<Vec<f64>>, LoadError> {
        match self.attr(name) {
            None => Ok(None),
            Some(a) => self.numbers(a).map(Some),
        }
    }

    /// A list whose length must be one of `lengths`.
    pub fn list_of(&self, name: &str, lengths: &[usize]) -> Result<Option<Vec<f64>>, LoadError> {
        match self.attr(name) {
            None => Ok(None),
            Some(a) => {
                let v = self.numbers(a)?;
                if !lengths.contains(&v.len()) {
                    return Err(self.attr_err(
                        a,
                        ErrorKind::WrongLength {
                            attribute: a.name.clone(),
                            expected: lengths[0],
                            found: v.len(),
                        },
                    ));
                }
                Ok(Some(v))
            }
        }
    }

    pub fn opt_f64(&self, name: &str) -> Result<Option<f64>, LoadError> {
        Ok(self.list_of(name, &[1])?.map(|v| v[0]))
    }

    pub fn f64(&self, name: &'static str) -> Result<f64, LoadError> {
        self.opt_f64(name)?
            .ok_or_else(|| self.err(ErrorKind::MissingAttribute(name)))
    }

    pub fn f64_or(&self, name: &str, default: f64) -> Result<f64, LoadError> {
        Ok(self.opt_f64(name)?.unwrap_or(default))
    }

    pub(super) fn range_err(&self, name: &str, value: f64, requirement: &'static str) -> LoadError {
        let kind = ErrorKind::OutOfRange {
            attribute: name.to_string(),
            value,
            requirement,
        };
        match self.attr(name) {
            Some(a) => self.attr_err(a, kind),
            None => self.err(kind),
        }
    }

    /// Checks an optional number against a predicate.
    pub fn check_opt(
        &self,
        name: &str,
        v: Option<f64>,
        ok: fn(f64) -> bool,
        requirement: &'static str,
    ) -> Result<Option<f64>, LoadError> {
        match v {
            Some(x) if !ok(x) => Err(self.range_err(name, x, requirement)),
            other => Ok(other),
        }
    }

    pub fn positive(&self, name: &'static str) -> Result<f64, LoadError> {
        let v = self.f64(name)?;
        if v > 0.0 {
            Ok(v)
        } else {
            Err(self.range_err(name, v, "must be > 0"))
        }
    }

    pub fn opt_positive(&self, name: &str) -> Result<Option<f64>, LoadError> {
        let v = self.opt_f64(name)?;
        self.check_opt(name, v, |x| x > 0.0, "must be > 0")
    }

    pub fn nonneg_or(&self, name: &str, default: f64) -> Result<f64, LoadError> {
        let v = self.f64_or(name, default)?;
        if v >= 0.0 {
            Ok(v)
        } else {
            Err(self.range_err(name, v, "must be >= 0"))
        }
    }

    pub fn vec3(&self, name: &str) -> Result<Option<Vector3<f64>>, LoadError> {
        Ok(self
            .list_of(name, &[3])?
            .map(|v| Vector3::new(v[0], v[1], v[2])))
    }

    pub fn vec3_or(&self, name: &str, default: Vector3<f64>) -> Result<Vector3<f64>, LoadError> {
        Ok(self.vec3(name)?.unwrap_or(default))
    }

    /// A position, m: each coordinate within ±[`MAX_LENGTH`] (issue 18: far beyond it the
    /// collision library fails).
    pub fn position_or(
        &self,
        name: &str,
        default: Vector3<f64>,
    ) -> Result<Vector3<f64>, LoadError> {
        let v = self.vec3_or(name, default)?;
        if let Some(&x) = v.iter().find(|x| x.abs() > MAX_LENGTH) {
            return Err(self.range_err(
                name,
                x,
                "each coordinate must lie within ±1e4 m (the loader's MAX_LENGTH)",
            ));
        }
        Ok(v)
    }

    /// A required length, m: > 0 and at most [`MAX_LENGTH`].
    pub fn positive_length(&self, name: &'static str) -> Result<f64, LoadError> {
        let v = self.positive(name)?;
        if v > MAX_LENGTH {
            return Err(self.range_err(name, v, "must be at most 1e4 m (the loader's MAX_LENGTH)"));
        }
        Ok(v)
    }

    /// A unit direction (normalized; zero length rejected).
    pub fn axis_or(&self, name: &str, default: Vector3<f64>) -> Result<Vector3<f64>, LoadError> {
        let v = self.vec3_or(name, default)?;
        // Scaled by the largest component first: the norm of huge components overflows.
        let n = v.amax();
        if n < 1e-12 {
            let a = self.attr(name);
            let kind = ErrorKind::Invalid(format!("attribute '{name}': the axis has zero length"));
            return Err(match a {
                Some(a) => self.attr_err(a, kind),
                None => self.err(kind),
            });
        }
        let u = v / n;
        Ok(u / u.norm())
    }

    pub fn bool_or(&self, name: &str, default: bool) -> Result<bool, LoadError> {
        match self.attr(name) {
            None => Ok(default),
            Some(a) => match a.value.trim() {
                "true" | "1" | "yes" => Ok(true),
                "false" | "0" | "no" => Ok(false),
                other => Err(self.attr_err(
                    a,
                    ErrorKind::Invalid(format!(
                        "attribute '{name}': '{}' is not true or false",
                        shown(other)
                    )),
                )),
            },
        }
    }

    pub fn usize_or(&self, name: &str, default: usize) -> Result<usize, LoadError> {
        match self.attr(name) {
            None => Ok(default),
            Some(a) => a.value.trim().parse::<usize>().map_err(|_| {
                self.attr_err(
                    a,
                    ErrorKind::Invalid(format!(
                        "attribute '{name}': '{}' is not a non-negative integer",
                        shown(&a.value)
                    )),
                )
            }),
        }
    }

    /// `xyz` plus `rpy` (roll about x, pitch about y, yaw about z, fixed axes, as URDF)
    /// or `quat` (w x y z).
    pub fn pose(&self) -> Result<Isometry3<f64>, LoadError> {
        let xyz = self.position_or("xyz", Vector3::zeros())?;
        let rot = match (self.vec3("rpy")?, self.list_of("quat", &[4])?) {
            (Some(_), Some(_)) => {
                return Err(self.err(ErrorKind::Invalid(
                    "give either 'rpy' or 'quat', not both".into(),
                )));
            }
            (Some(r), None) => UnitQuaternion::from_euler_angles(r.x, r.y, r.z),
            (None, Some(q)) => {
                // Scaled by the largest component first: the norm of huge components
                // overflows.
                let n = q.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
                if n < 1e-9 {
                    return Err(self.err(ErrorKind::Invalid(
                        "attribute 'quat': zero quaternion".into(),
                    )));
                }
                let quat = nalgebra::Quaternion::new(q[0] / n, q[1] / n, q[2] / n, q[3] / n);
                UnitQuaternion::from_quaternion(quat)
            }
            (None, None) => UnitQuaternion::identity(),
        };
        Ok(Isometry3::from_parts(Translation3::from(xyz), rot))
    }
}

// Checks first written for the hydraulic elements, shared with the contact elements.
impl El<'_> {
    /// A number in `(0, 1]` (efficiencies), with a default.
    pub(super) fn fraction_or(&self, name: &'static str, default: f64) -> Result<f64, LoadError> {
        let v = self.f64_or(name, default)?;
        if v > 0.0 && v <= 1.0 {
            Ok(v)
        } else {
            Err(self.range_err(name, v, "must be in (0, 1]"))
        }
    }

    /// A positive number with a default.
    pub(super) fn positive_or(&self, name: &'static str, default: f64) -> Result<f64, LoadError> {
        Ok(self.opt_positive(name)?.unwrap_or(default))
    }

    /// A command channel index.
    pub(super) fn channel(&self) -> Result<usize, LoadError> {
        let channel = self.usize_or("channel", usize::MAX)?;
        if channel == usize::MAX {
            return Err(self.err(ErrorKind::MissingAttribute("channel")));
        }
        if channel >= crate::data::MAX_CHANNELS {
            return Err(self.err(ErrorKind::OutOfRange {
                attribute: "channel".into(),
                value: channel as f64,
                requirement: "must be below MAX_CHANNELS (16)",
            }));
        }
        Ok(channel)
    }

    /// An invalid-attribute error pointing at the attribute (or the element without it).
    pub(super) fn attr_invalid(&self, name: &str, message: String) -> LoadError {
        match self.attr(name) {
            Some(a) => self.attr_err(a, ErrorKind::Invalid(message)),
            None => self.err(ErrorKind::Invalid(message)),
        }
    }
}
