//! First pass: each XML file into spec items, checking every element and attribute.
//!
//! Nothing here resolves names across files; that is [`super::compile`]'s job. Every
//! rejection carries the file, line, column and element path.

use super::error::{ErrorKind, LoadError, Location};
use super::spec::*;
use super::xml::{Attr, Document, Element};
use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};
use std::path::{Path, PathBuf};

mod contact;

/// A view of one element with its path, for typed access.
pub(crate) struct El<'a> {
    pub doc: &'a Document,
    pub el: &'a Element,
    pub path: String,
}

fn path_segment(el: &Element) -> String {
    match el.attrs.iter().find(|a| a.name == "name") {
        Some(a) => format!("{}[{}]", el.name, a.value),
        None => el.name.clone(),
    }
}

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
        let (line, column) = self.doc.line_col(self.el.offset);
        Source {
            location: Location {
                file: self.doc.file.to_path_buf(),
                line,
                column,
            },
            element: self.path.clone(),
        }
    }

    pub fn err(&self, kind: ErrorKind) -> LoadError {
        self.doc.error_at(self.el.offset, &self.path, kind)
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
            || !v
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            return Err(self.attr_err(
                a,
                ErrorKind::Invalid(format!(
                    "attribute '{name}': '{}' is not a valid name (letters, digits, '_' and '-' only)",
                    a.value
                )),
            ));
        }
        Ok(v.to_string())
    }

    fn numbers(&self, a: &Attr) -> Result<Vec<f64>, LoadError> {
        let mut out = Vec::new();
        for tok in a.value.split_whitespace() {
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

    fn range_err(&self, name: &str, value: f64, requirement: &'static str) -> LoadError {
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
                        "attribute '{name}': '{other}' is not true or false"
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
                        a.value
                    )),
                )
            }),
        }
    }

    /// `xyz` plus `rpy` (roll about x, pitch about y, yaw about z, fixed axes, as URDF)
    /// or `quat` (w x y z).
    pub fn pose(&self) -> Result<Isometry3<f64>, LoadError> {
        let xyz = self.vec3_or("xyz", Vector3::zeros())?;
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

const MACHINE_CHILDREN: &[&str] = &[
    "solver",
    "environment",
    "component",
    "slot",
    "body",
    "joint",
    "spring_damper",
    "force",
    "torque",
    "servo",
    "driver",
    "hydraulics",
    "contact",
    "bucket",
    "tire",
];
const COMPONENT_CHILDREN: &[&str] = &[
    "body",
    "joint",
    "spring_damper",
    "force",
    "torque",
    "servo",
    "driver",
    "hydraulics",
    "contact",
    "bucket",
    "tire",
];
const ENVIRONMENT_CHILDREN: &[&str] = &[
    "gravity",
    "marker",
    "visual",
    "collision",
    "terrain",
    "soil",
    "contact",
];

/// Reads a machine: `path` is a folder holding `machine.xml`, or the file itself.
/// `choices` picks variants by slot name; the rest take their defaults.
pub fn read_machine(path: &Path, choices: &[(String, String)]) -> Result<MachineSpec, LoadError> {
    let file = if path.is_dir() {
        path.join("machine.xml")
    } else {
        path.to_path_buf()
    };
    let doc = Document::load(&file)?;
    read_machine_doc(&doc, choices)
}

/// Reads a machine from text (single-file machines; components are looked up beside `path`).
pub fn read_machine_str(
    path: &Path,
    text: &str,
    choices: &[(String, String)],
) -> Result<MachineSpec, LoadError> {
    let doc = Document::parse(path, text)?;
    read_machine_doc(&doc, choices)
}

fn read_machine_doc(
    doc: &Document,
    choices: &[(String, String)],
) -> Result<MachineSpec, LoadError> {
    let root = El::root(doc);
    if root.name() != "machine" {
        return Err(root.err(ErrorKind::Invalid(format!(
            "the root element is <{}>; a machine file starts with <machine>",
            root.name()
        ))));
    }
    root.check(&["name"], MACHINE_CHILDREN)?;
    let root_dir = doc
        .file
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."));
    let mut spec = MachineSpec {
        name: root.ident("name")?,
        root_dir: root_dir.clone(),
        solver: SolverSpec::default(),
        gravity: Vector3::new(0.0, 0.0, -9.81),
        world_markers: Vec::new(),
        bodies: Vec::new(),
        joints: Vec::new(),
        spring_dampers: Vec::new(),
        loads: Vec::new(),
        servos: Vec::new(),
        drivers: Vec::new(),
        slots: Vec::new(),
        hydraulics: HydraulicsSpec::default(),
        world_visuals: Vec::new(),
        world_collisions: Vec::new(),
        contact: ContactSpec::default(),
    };
    if let Some(s) = root.optional_child("solver")? {
        spec.solver = read_solver(&s)?;
    }
    if let Some(env) = root.optional_child("environment")? {
        env.check(&["file", "name"], ENVIRONMENT_CHILDREN)?;
        match env.opt_str("file") {
            Some(f) => {
                if !env.el.children.is_empty() {
                    return Err(env.err(ErrorKind::Invalid(
                        "an <environment> with a 'file' takes no child elements".into(),
                    )));
                }
                let env_doc = Document::load(&root_dir.join(f))?;
                let env_root = El::root(&env_doc);
                if env_root.name() != "environment" {
                    return Err(env_root.err(ErrorKind::Invalid(format!(
                        "the root element is <{}>; an environment file starts with <environment>",
                        env_root.name()
                    ))));
                }
                env_root.check(&["name"], ENVIRONMENT_CHILDREN)?;
                read_environment(&env_root, &mut spec)?;
            }
            None => read_environment(&env, &mut spec)?,
        }
    }
    // Which slots were asked for must exist.
    let slot_names: Vec<String> = root
        .children_named("slot")
        .filter_map(|s| s.opt_str("name").map(str::to_string))
        .collect();
    for (slot, _) in choices {
        if !slot_names.contains(slot) {
            return Err(root.err(ErrorKind::UnknownSlot {
                slot: slot.clone(),
                known: slot_names.clone(),
            }));
        }
    }
    for child in root.children() {
        match child.name() {
            "component" => {
                child.check(&["name", "path"], &[])?;
                let name = child.ident("name")?;
                let dir = root_dir.join(child.str("path")?);
                read_component_file(&dir, &name, &mut spec)?;
            }
            "slot" => {
                child.check(&["name", "default"], &["variant"])?;
                let name = child.ident("name")?;
                let default = child.ident("default")?;
                let mut variants = Vec::new();
                for v in child.children_named("variant") {
                    v.check(&["name", "path"], &[])?;
                    let vname = v.ident("name")?;
                    if variants.iter().any(|(n, _)| *n == vname) {
                        return Err(v.err(ErrorKind::DuplicateName {
                            what: "variant",
                            name: vname,
                            first: child.source().at(),
                        }));
                    }
                    variants.push((vname, root_dir.join(v.str("path")?)));
                }
                if variants.is_empty() {
                    return Err(child.err(ErrorKind::MissingElement("variant")));
                }
                let known: Vec<String> = variants.iter().map(|(n, _)| n.clone()).collect();
                if !known.contains(&default) {
                    return Err(child.err(ErrorKind::UnknownVariant {
                        slot: name,
                        variant: default,
                        known,
                    }));
                }
                let chosen = choices
                    .iter()
                    .rev()
                    .find(|(s, _)| *s == name)
                    .map(|(_, v)| v.clone())
                    .unwrap_or_else(|| default.clone());
                let Some((_, dir)) = variants.iter().find(|(n, _)| *n == chosen) else {
                    return Err(child.err(ErrorKind::UnknownVariant {
                        slot: name,
                        variant: chosen,
                        known,
                    }));
                };
                read_component_file(dir, &name, &mut spec)?;
                if let Some(first) = spec.slots.iter().find(|s| s.name == name) {
                    return Err(child.err(ErrorKind::DuplicateName {
                        what: "slot",
                        name,
                        first: first.source.at(),
                    }));
                }
                spec.slots.push(SlotSpec {
                    name,
                    variants,
                    default,
                    chosen,
                    source: child.source(),
                });
            }
            "solver" | "environment" => {}
            _ => read_item(&child, "machine", &mut spec)?,
        }
    }
    if spec.bodies.is_empty() {
        // Said here, where the <machine> element's line is known.
        return Err(root.err(ErrorKind::Invalid(
            "the machine has no body (and so no degree of freedom)".into(),
        )));
    }
    Ok(spec)
}

fn read_solver(s: &El<'_>) -> Result<SolverSpec, LoadError> {
    s.check(
        &[
            "timestep",
            "integrator",
            "projection",
            "projection_tolerance",
            "projection_iterations",
            "alpha",
            "xi",
            "omega",
        ],
        &[],
    )?;
    let d = SolverSpec::default();
    let integrator = match s.opt_str("integrator") {
        None => d.integrator,
        Some("semi_implicit_euler") => IntegratorKind::SemiImplicitEuler,
        Some("rk4") => IntegratorKind::RungeKutta4,
        Some(other) => {
            return Err(s.err(ErrorKind::Invalid(format!(
                "integrator '{other}' is not one of semi_implicit_euler, rk4"
            ))));
        }
    };
    let timestep = s.opt_positive("timestep")?.unwrap_or(d.timestep);
    Ok(SolverSpec {
        timestep,
        integrator,
        projection: s.bool_or("projection", d.projection)?,
        projection_tolerance: s
            .opt_positive("projection_tolerance")?
            .unwrap_or(d.projection_tolerance),
        projection_iterations: s.usize_or("projection_iterations", d.projection_iterations)?,
        penalty: read_penalty(s)?,
    })
}

fn read_penalty(s: &El<'_>) -> Result<PenaltySpec, LoadError> {
    let xi = s.opt_f64("xi")?;
    Ok(PenaltySpec {
        alpha: s.opt_positive("alpha")?,
        xi: s.check_opt("xi", xi, |x| x >= 0.0, "must be >= 0")?,
        omega: s.opt_positive("omega")?,
    })
}

fn read_environment(env: &El<'_>, spec: &mut MachineSpec) -> Result<(), LoadError> {
    if let Some(g) = env.optional_child("gravity")? {
        g.check(&["value"], &[])?;
        spec.gravity = g
            .vec3("value")?
            .ok_or_else(|| g.err(ErrorKind::MissingAttribute("value")))?;
    }
    for m in env.children_named("marker") {
        let marker = read_marker(&m)?;
        if let Some(first) = spec.world_markers.iter().find(|x| x.name == marker.name) {
            return Err(m.err(ErrorKind::DuplicateName {
                what: "world marker",
                name: marker.name,
                first: first.source.at(),
            }));
        }
        spec.world_markers.push(marker);
    }
    for c in env.children() {
        match c.name() {
            "visual" => spec.world_visuals.push(read_geometry(&c, true)?),
            "collision" => {
                let g = read_geometry(&c, false)?;
                unique_geometry_name(&c, &spec.world_collisions, &g)?;
                spec.world_collisions.push(g);
            }
            "terrain" => contact::read_terrain(&c, spec)?,
            "soil" => contact::read_soil(&c, spec)?,
            "contact" => contact::read_contact(&c, spec)?,
            _ => {}
        }
    }
    Ok(())
}

/// Collision geometry names are unique per body (the world included).
fn unique_geometry_name(
    c: &El<'_>,
    existing: &[GeometrySpec],
    g: &GeometrySpec,
) -> Result<(), LoadError> {
    if let Some(name) = &g.name
        && let Some(first) = existing.iter().find(|x| x.name.as_ref() == Some(name))
    {
        return Err(c.err(ErrorKind::DuplicateName {
            what: "collision geometry",
            name: name.clone(),
            first: first.source.at(),
        }));
    }
    Ok(())
}

fn read_component_file(
    dir: &Path,
    component: &str,
    spec: &mut MachineSpec,
) -> Result<(), LoadError> {
    let file = if dir.extension().is_some_and(|e| e == "xml") {
        dir.to_path_buf()
    } else {
        dir.join("component.xml")
    };
    let doc = Document::load(&file)?;
    let root = El::root(&doc);
    if root.name() != "component" {
        return Err(root.err(ErrorKind::Invalid(format!(
            "the root element is <{}>; a component file starts with <component>",
            root.name()
        ))));
    }
    root.check(&["name"], COMPONENT_CHILDREN)?;
    for child in root.children() {
        read_item(&child, component, spec)?;
    }
    Ok(())
}

/// Bodies, joints and force elements: the same in machine and component files.
fn read_item(child: &El<'_>, component: &str, spec: &mut MachineSpec) -> Result<(), LoadError> {
    match child.name() {
        "body" => spec.bodies.push(read_body(child, component)?),
        "hydraulics" => read_hydraulics(child, spec)?,
        "contact" => contact::read_contact(child, spec)?,
        "bucket" => contact::read_bucket(child, spec)?,
        "tire" => contact::read_tire(child, spec)?,
        "joint" => spec.joints.push(read_joint(child)?),
        "spring_damper" => {
            child.check(
                &["name", "a", "b", "stiffness", "damping", "rest_length"],
                &[],
            )?;
            spec.spring_dampers.push(SpringDamperSpec {
                name: child.ident("name")?,
                a: child.str("a")?.trim().to_string(),
                b: child.str("b")?.trim().to_string(),
                stiffness: child.nonneg_or("stiffness", 0.0)?,
                damping: child.nonneg_or("damping", 0.0)?,
                rest_length: {
                    let v = child.opt_f64("rest_length")?;
                    child.check_opt("rest_length", v, |x| x >= 0.0, "must be >= 0")?
                },
                source: child.source(),
            });
        }
        "force" | "torque" => {
            child.check(&["name", "marker", "value", "frame"], &["schedule"])?;
            let local = match child.opt_str("frame").unwrap_or("world") {
                "world" => false,
                "local" => true,
                other => {
                    return Err(child.err(ErrorKind::Invalid(format!(
                        "frame '{other}' is not world or local"
                    ))));
                }
            };
            let schedule = match child.optional_child("schedule")? {
                None => None,
                Some(s) => Some(read_schedule(&s)?),
            };
            spec.loads.push(LoadSpec {
                name: child.ident("name")?,
                marker: child.str("marker")?.trim().to_string(),
                torque: child.name() == "torque",
                value: child
                    .vec3("value")?
                    .ok_or_else(|| child.err(ErrorKind::MissingAttribute("value")))?,
                local,
                schedule,
                source: child.source(),
            });
        }
        "servo" => {
            child.check(
                &[
                    "name",
                    "joint",
                    "coordinate",
                    "channel",
                    "max_speed",
                    "gain",
                    "max_effort",
                ],
                &[],
            )?;
            let channel = child.usize_or("channel", 0)?;
            if channel >= crate::data::MAX_CHANNELS {
                return Err(child.err(ErrorKind::OutOfRange {
                    attribute: "channel".into(),
                    value: channel as f64,
                    requirement: "must be below MAX_CHANNELS (16)",
                }));
            }
            spec.servos.push(ServoSpec {
                name: child.ident("name")?,
                joint: child.ident("joint")?,
                coordinate: child.usize_or("coordinate", 0)?,
                channel,
                max_speed: child.positive("max_speed")?,
                gain: child.positive("gain")?,
                max_effort: child.positive("max_effort")?,
                source: child.source(),
            });
        }
        "driver" => {
            child.check(
                &[
                    "name",
                    "joint",
                    "coordinate",
                    "speed",
                    "alpha",
                    "xi",
                    "omega",
                ],
                &[],
            )?;
            spec.drivers.push(DriverSpec {
                name: child.ident("name")?,
                joint: child.ident("joint")?,
                coordinate: child.usize_or("coordinate", 0)?,
                speed: child.f64_or("speed", 0.0)?,
                penalty: read_penalty(child)?,
                source: child.source(),
            });
        }
        _ => {
            return Err(child.err(ErrorKind::UnknownElement {
                found: child.name().to_string(),
                allowed: COMPONENT_CHILDREN,
            }));
        }
    }
    Ok(())
}

fn read_schedule(s: &El<'_>) -> Result<ScheduleSpec, LoadError> {
    s.check(&["times", "values"], &[])?;
    let times = s
        .list("times")?
        .ok_or_else(|| s.err(ErrorKind::MissingAttribute("times")))?;
    let values = s
        .list("values")?
        .ok_or_else(|| s.err(ErrorKind::MissingAttribute("values")))?;
    if times.is_empty() {
        return Err(s.err(ErrorKind::Invalid("'times' is empty".into())));
    }
    if times.len() != values.len() {
        return Err(s.err(ErrorKind::WrongLength {
            attribute: "values".into(),
            expected: times.len(),
            found: values.len(),
        }));
    }
    if times.windows(2).any(|w| w[1] <= w[0]) {
        return Err(s.err(ErrorKind::Invalid(
            "'times' must be strictly increasing".into(),
        )));
    }
    Ok(ScheduleSpec { times, values })
}

fn read_marker(m: &El<'_>) -> Result<MarkerSpec, LoadError> {
    m.check(&["name", "xyz", "rpy", "quat"], &[])?;
    Ok(MarkerSpec {
        name: m.ident("name")?,
        pose: m.pose()?,
        source: m.source(),
    })
}

fn read_geometry(g: &El<'_>, visual: bool) -> Result<GeometrySpec, LoadError> {
    g.check(
        &[
            "name", "shape", "size", "radius", "length", "file", "scale", "xyz", "rpy", "quat",
            "rgba",
        ],
        &[],
    )?;
    let shape = match g.str("shape")? {
        "box" => {
            let size = g
                .vec3("size")?
                .ok_or_else(|| g.err(ErrorKind::MissingAttribute("size")))?;
            if size.iter().any(|&x| x <= 0.0) {
                return Err(g.err(ErrorKind::Invalid(
                    "attribute 'size': every extent must be > 0".into(),
                )));
            }
            Shape::Box {
                half_extents: size * 0.5,
            }
        }
        "sphere" => Shape::Sphere {
            radius: g.positive("radius")?,
        },
        "cylinder" => Shape::Cylinder {
            radius: g.positive("radius")?,
            length: g.positive("length")?,
        },
        "capsule" => Shape::Capsule {
            radius: g.positive("radius")?,
            length: g.positive("length")?,
        },
        "mesh" => {
            let rel = g.str("file")?;
            let dir = g.doc.file.parent().unwrap_or(Path::new("."));
            let file = dir.join(rel);
            if !file.is_file() {
                return Err(g.err(ErrorKind::Invalid(format!(
                    "mesh file '{}' does not exist",
                    file.display()
                ))));
            }
            let scale = g.vec3_or("scale", Vector3::new(1.0, 1.0, 1.0))?;
            if scale.iter().any(|&x| x <= 0.0) {
                return Err(g.err(ErrorKind::Invalid(
                    "attribute 'scale': every factor must be > 0".into(),
                )));
            }
            Shape::Mesh { file, scale }
        }
        other => {
            return Err(g.err(ErrorKind::Invalid(format!(
                "shape '{other}' is not one of box, sphere, cylinder, capsule, mesh"
            ))));
        }
    };
    let rgba = match g.list_of("rgba", &[4])? {
        Some(v) if !visual => {
            let _ = v;
            return Err(g.err(ErrorKind::Invalid(
                "'rgba' belongs on <visual>, not <collision>".into(),
            )));
        }
        Some(v) => {
            if v.iter().any(|x| !(0.0..=1.0).contains(x)) {
                return Err(g.err(ErrorKind::Invalid(
                    "attribute 'rgba': components must lie in [0, 1]".into(),
                )));
            }
            [v[0] as f32, v[1] as f32, v[2] as f32, v[3] as f32]
        }
        None => [0.7, 0.7, 0.7, 1.0],
    };
    let name = match g.opt_str("name") {
        Some(_) => Some(g.ident("name")?),
        None => None,
    };
    Ok(GeometrySpec {
        name,
        shape,
        pose: g.pose()?,
        rgba,
        source: g.source(),
    })
}

fn read_body(b: &El<'_>, component: &str) -> Result<BodySpec, LoadError> {
    b.check(&["name"], &["inertial", "marker", "visual", "collision"])?;
    let name = b.ident("name")?;
    let inertial = b
        .optional_child("inertial")?
        .ok_or_else(|| b.err(ErrorKind::MissingElement("inertial")))?;
    inertial.check(&["mass", "com", "inertia"], &[])?;
    let mass = inertial.f64("mass")?;
    if mass <= 0.0 {
        return Err(inertial.err(ErrorKind::OutOfRange {
            attribute: "mass".into(),
            value: mass,
            requirement: "must be > 0",
        }));
    }
    let com = inertial.vec3_or("com", Vector3::zeros())?;
    let iv = inertial
        .list_of("inertia", &[6, 3])?
        .ok_or_else(|| inertial.err(ErrorKind::MissingAttribute("inertia")))?;
    let inertia = if iv.len() == 3 {
        Matrix3::from_diagonal(&Vector3::new(iv[0], iv[1], iv[2]))
    } else {
        // ixx iyy izz ixy ixz iyz: the tensor's own off-diagonal entries.
        Matrix3::new(
            iv[0], iv[3], iv[4], iv[3], iv[1], iv[5], iv[4], iv[5], iv[2],
        )
    };
    check_inertia(&inertial, &inertia)?;
    let mut markers: Vec<MarkerSpec> = Vec::new();
    let mut visuals = Vec::new();
    let mut collisions = Vec::new();
    for c in b.children() {
        match c.name() {
            "marker" => {
                let m = read_marker(&c)?;
                if let Some(first) = markers.iter().find(|x| x.name == m.name) {
                    return Err(c.err(ErrorKind::DuplicateName {
                        what: "marker",
                        name: m.name,
                        first: first.source.at(),
                    }));
                }
                markers.push(m);
            }
            "visual" => visuals.push(read_geometry(&c, true)?),
            "collision" => {
                let g = read_geometry(&c, false)?;
                unique_geometry_name(&c, &collisions, &g)?;
                collisions.push(g);
            }
            _ => {}
        }
    }
    Ok(BodySpec {
        name,
        component: component.to_string(),
        mass,
        com,
        inertia,
        markers,
        visuals,
        collisions,
        source: b.source(),
    })
}

/// Positive definite, and principal moments that a real mass distribution can have.
fn check_inertia(el: &El<'_>, inertia: &Matrix3<f64>) -> Result<(), LoadError> {
    let eig = inertia.symmetric_eigen();
    let mut ev = [eig.eigenvalues[0], eig.eigenvalues[1], eig.eigenvalues[2]];
    ev.sort_by(|a, b| a.total_cmp(b));
    if ev[0] <= 0.0 {
        return Err(el.err(ErrorKind::InertiaNotPositiveDefinite { eigenvalues: ev }));
    }
    let tol = 1e-9 * ev[2];
    if ev[2] > ev[0] + ev[1] + tol {
        return Err(el.err(ErrorKind::TriangleInequality { moments: ev }));
    }
    Ok(())
}

fn read_joint(j: &El<'_>) -> Result<JointSpec, LoadError> {
    j.check(
        &[
            "name", "type", "parent", "child", "axis", "axis2", "q0", "v0", "cut", "alpha", "xi",
            "omega", "length",
        ],
        &["limit", "spring"],
    )?;
    let name = j.ident("name")?;
    let type_name = j.str("type")?;
    let kind = JointKind::from_name(type_name).ok_or_else(|| {
        j.err(ErrorKind::Invalid(format!(
            "joint type '{type_name}' is not one of {}",
            JointKind::NAMES.join(", ")
        )))
    })?;
    let cut = j.bool_or("cut", false)?;
    if cut && kind == JointKind::Free {
        return Err(j.err(ErrorKind::Invalid(
            "a free joint constrains nothing and cannot be a cut joint".into(),
        )));
    }
    if !cut && kind == JointKind::Distance {
        return Err(j.err(ErrorKind::Invalid(
            "a distance joint exists only as a cut joint (cut=\"true\")".into(),
        )));
    }
    if !cut && (j.has("alpha") || j.has("xi") || j.has("omega") || j.has("length")) {
        return Err(j.err(ErrorKind::Invalid(
            "'alpha', 'xi', 'omega' and 'length' belong to cut joints only".into(),
        )));
    }
    let axis = j.axis_or("axis", Vector3::z())?;
    let axis2_default = if kind == JointKind::Universal {
        Vector3::y()
    } else {
        Vector3::x()
    };
    let axis2 = j.axis_or("axis2", axis2_default)?;
    if kind == JointKind::Universal && axis.cross(&axis2).norm() < 1e-6 {
        return Err(j.err(ErrorKind::Invalid(
            "a universal joint's 'axis' and 'axis2' must not be parallel".into(),
        )));
    }
    let nq = if cut { 0 } else { kind.nq() };
    let nv = if cut { 0 } else { kind.nv() };
    let q0 = match j.list("q0")? {
        None => Vec::new(),
        Some(v) if v.len() == nq => v,
        Some(v) => {
            return Err(j.err(ErrorKind::WrongLength {
                attribute: "q0".into(),
                expected: nq,
                found: v.len(),
            }));
        }
    };
    let v0 = match j.list("v0")? {
        None => Vec::new(),
        Some(v) if v.len() == nv => v,
        Some(v) => {
            return Err(j.err(ErrorKind::WrongLength {
                attribute: "v0".into(),
                expected: nv,
                found: v.len(),
            }));
        }
    };
    let scalar = !cut && kind.scalar_coordinates();
    let ncoord = if scalar { nv } else { 0 };
    let mut limits = vec![None; ncoord];
    let mut springs = vec![None; ncoord];
    for c in j.children() {
        if !scalar {
            return Err(c.err(ErrorKind::Invalid(format!(
                "<{}> needs a tree joint with scalar coordinates (revolute, prismatic, cylindrical, universal)",
                c.name()
            ))));
        }
        let coord = c.usize_or("coordinate", 0)?;
        if coord >= ncoord {
            return Err(c.err(ErrorKind::OutOfRange {
                attribute: "coordinate".into(),
                value: coord as f64,
                requirement: "must name one of the joint's coordinates (from 0)",
            }));
        }
        match c.name() {
            "limit" => {
                c.check(
                    &["coordinate", "lower", "upper", "stiffness", "damping"],
                    &[],
                )?;
                let lower = c.f64("lower")?;
                let upper = c.f64("upper")?;
                if lower >= upper {
                    return Err(c.err(ErrorKind::Invalid(format!(
                        "lower limit {lower} is not below upper limit {upper}"
                    ))));
                }
                if limits[coord].is_some() {
                    return Err(c.err(ErrorKind::Invalid(
                        "a second <limit> for the same coordinate".into(),
                    )));
                }
                limits[coord] = Some(LimitSpec {
                    lower,
                    upper,
                    stiffness: c.positive("stiffness")?,
                    damping: c.nonneg_or("damping", 0.0)?,
                });
            }
            _ => {
                c.check(&["coordinate", "stiffness", "damping", "rest"], &[])?;
                if springs[coord].is_some() {
                    return Err(c.err(ErrorKind::Invalid(
                        "a second <spring> for the same coordinate".into(),
                    )));
                }
                springs[coord] = Some(JointSpringSpec {
                    stiffness: c.nonneg_or("stiffness", 0.0)?,
                    damping: c.nonneg_or("damping", 0.0)?,
                    rest: c.f64_or("rest", 0.0)?,
                });
            }
        }
    }
    let length = j.opt_f64("length")?;
    Ok(JointSpec {
        name,
        kind,
        parent: j.str("parent")?.trim().to_string(),
        child: j.str("child")?.trim().to_string(),
        axis,
        axis2,
        q0,
        v0,
        cut,
        penalty: read_penalty(j)?,
        length: j.check_opt("length", length, |x| x > 0.0, "must be > 0")?,
        limits,
        springs,
        source: j.source(),
    })
}

const HYDRAULICS_CHILDREN: &[&str] = &[
    "fluid", "volume", "hose", "tank", "signal", "valve", "orifice", "relief", "check", "pump",
    "engine", "cylinder", "motor", "connect",
];

impl El<'_> {
    /// A number in `(0, 1]` (efficiencies), with a default.
    fn fraction_or(&self, name: &'static str, default: f64) -> Result<f64, LoadError> {
        let v = self.f64_or(name, default)?;
        if v > 0.0 && v <= 1.0 {
            Ok(v)
        } else {
            Err(self.range_err(name, v, "must be in (0, 1]"))
        }
    }

    /// A positive number with a default.
    fn positive_or(&self, name: &'static str, default: f64) -> Result<f64, LoadError> {
        Ok(self.opt_positive(name)?.unwrap_or(default))
    }

    /// A command channel index.
    fn channel(&self) -> Result<usize, LoadError> {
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
    fn attr_invalid(&self, name: &str, message: String) -> LoadError {
        match self.attr(name) {
            Some(a) => self.attr_err(a, ErrorKind::Invalid(message)),
            None => self.err(ErrorKind::Invalid(message)),
        }
    }
}

/// `<hydraulics>`: the circuit's elements and connections, merged into `spec.hydraulics`.
fn read_hydraulics(el: &El<'_>, spec: &mut MachineSpec) -> Result<(), LoadError> {
    use crate::hydraulics::{self as hy, OilModel};
    el.check(&["name"], HYDRAULICS_CHILDREN)?;
    let hs = &mut spec.hydraulics;
    if hs.source.is_none() {
        hs.source = Some(el.source());
    }
    for c in el.children() {
        let kind = match c.name() {
            "connect" => {
                c.check(&["from", "to"], &[])?;
                hs.connects.push(ConnectSpec {
                    from: c.str("from")?.trim().to_string(),
                    to: c.str("to")?.trim().to_string(),
                    source: c.source(),
                });
                continue;
            }
            "fluid" => {
                c.check(
                    &[
                        "bulk_modulus",
                        "model",
                        "reference_pressure",
                        "laminar_pressure",
                        "min_pressure",
                    ],
                    &[],
                )?;
                if let Some((_, first)) = &hs.fluid {
                    return Err(c.err(ErrorKind::Invalid(format!(
                        "<fluid> may appear only once in a machine (first at {})",
                        first.at()
                    ))));
                }
                let d = hy::Fluid::default();
                let model = match c.opt_str("model").unwrap_or("constant") {
                    "constant" => OilModel::Constant,
                    "entrained_air" => OilModel::EntrainedAir {
                        reference_pressure: c.positive_or("reference_pressure", 28e6)?,
                    },
                    other => {
                        return Err(c.attr_invalid(
                            "model",
                            format!("oil model '{other}' is not one of constant, entrained_air"),
                        ));
                    }
                };
                if model == OilModel::Constant && c.has("reference_pressure") {
                    return Err(c.attr_invalid(
                        "reference_pressure",
                        "'reference_pressure' belongs to model=\"entrained_air\"".into(),
                    ));
                }
                let fluid = hy::Fluid {
                    bulk_modulus: c.positive_or("bulk_modulus", d.bulk_modulus)?,
                    model,
                    laminar_pressure: c.positive_or("laminar_pressure", d.laminar_pressure)?,
                    min_pressure: c.f64_or("min_pressure", d.min_pressure)?,
                };
                hs.fluid = Some((fluid, c.source()));
                continue;
            }
            "volume" | "hose" => read_volume(&c)?,
            "tank" => {
                c.check(&["name", "pressure"], &[])?;
                HydraulicKind::Tank(c.f64_or("pressure", 0.0)?)
            }
            "signal" => {
                c.check(&["name"], &[])?;
                HydraulicKind::Signal
            }
            "valve" => read_valve(&c)?,
            "orifice" => {
                c.check(&["name", "cv"], &[])?;
                HydraulicKind::Orifice(hy::restrictor::Orifice {
                    cv: c.positive("cv")?,
                })
            }
            "relief" => {
                c.check(&["name", "setting", "rated_flow", "override"], &[])?;
                HydraulicKind::Relief(hy::relief::Params {
                    setting: c.positive("setting")?,
                    rated_flow: c.positive("rated_flow")?,
                    pressure_override: c.positive("override")?,
                })
            }
            "check" => {
                c.check(&["name", "cv", "cracking_pressure"], &[])?;
                HydraulicKind::Check(hy::check::Params {
                    cv: c.positive("cv")?,
                    cracking_pressure: c.nonneg_or("cracking_pressure", 0.0)?,
                })
            }
            "pump" => read_pump(&c)?,
            "engine" => read_engine(&c)?,
            "cylinder" => read_cylinder(&c)?,
            "motor" => {
                c.check(
                    &[
                        "name",
                        "joint",
                        "coordinate",
                        "displacement",
                        "ratio",
                        "efficiency",
                        "leakage",
                        "viscous_damping",
                        "stick_speed",
                        "port_volume",
                    ],
                    &[],
                )?;
                HydraulicKind::Motor {
                    joint: c.ident("joint")?,
                    coordinate: c.usize_or("coordinate", 0)?,
                    params: hy::motor::Params {
                        displacement: c.positive("displacement")?,
                        ratio: c.positive_or("ratio", 1.0)?,
                        efficiency: c.fraction_or("efficiency", 1.0)?,
                        leakage: c.nonneg_or("leakage", 0.0)?,
                        viscous_damping: c.nonneg_or("viscous_damping", 0.0)?,
                        stick_speed: c.positive_or("stick_speed", 0.1)?,
                        port_volume: c.nonneg_or("port_volume", 0.0)?,
                    },
                }
            }
            other => {
                return Err(c.err(ErrorKind::UnknownElement {
                    found: other.to_string(),
                    allowed: HYDRAULICS_CHILDREN,
                }));
            }
        };
        hs.elements.push(HydraulicElementSpec {
            name: c.ident("name")?,
            kind,
            source: c.source(),
        });
    }
    Ok(())
}

fn read_volume(c: &El<'_>) -> Result<HydraulicKind, LoadError> {
    let hose = c.name() == "hose";
    if hose {
        c.check(
            &[
                "name",
                "volume",
                "length",
                "inner_diameter",
                "wall_bulk_modulus",
                "initial_pressure",
            ],
            &[],
        )?;
    } else {
        c.check(
            &["name", "volume", "wall_bulk_modulus", "initial_pressure"],
            &[],
        )?;
    }
    let volume = if hose && (c.has("length") || c.has("inner_diameter")) {
        if c.has("volume") {
            return Err(c.err(ErrorKind::Invalid(
                "give a hose either 'volume' or 'length' and 'inner_diameter', not both".into(),
            )));
        }
        let l = c.positive("length")?;
        let d = c.positive("inner_diameter")?;
        std::f64::consts::FRAC_PI_4 * d * d * l
    } else {
        c.positive("volume")?
    };
    Ok(HydraulicKind::Volume(crate::hydraulics::Volume {
        name: c.ident("name")?,
        volume,
        wall_bulk_modulus: c.opt_positive("wall_bulk_modulus")?,
        initial_pressure: c.opt_f64("initial_pressure")?,
    }))
}

fn read_valve(c: &El<'_>) -> Result<HydraulicKind, LoadError> {
    use crate::hydraulics::valve::{Centre, Params};
    c.check(
        &[
            "name",
            "type",
            "spool",
            "channel",
            "tau",
            "cv",
            "cv_pa",
            "cv_pb",
            "cv_at",
            "cv_bt",
            "cv_centre",
            "deadband",
            "compensated",
            "margin",
            "ls",
        ],
        &[],
    )?;
    let ty = c.opt_str("type").unwrap_or("4/3");
    if ty != "4/3" {
        return Err(c.attr_invalid(
            "type",
            format!("valve type '{ty}' is not supported (only 4/3)"),
        ));
    }
    let spool = c.opt_str("spool").unwrap_or("closed_centre");
    let centre = Centre::from_name(spool).ok_or_else(|| {
        c.attr_invalid(
            "spool",
            format!("spool '{spool}' is not one of {}", Centre::NAMES.join(", ")),
        )
    })?;
    let all = c.opt_positive("cv")?;
    let path_cv = |name: &'static str| -> Result<f64, LoadError> {
        match (c.opt_positive(name)?, all) {
            (Some(v), _) | (None, Some(v)) => Ok(v),
            (None, None) => Err(c.err(ErrorKind::Invalid(format!(
                "missing '{name}' (or 'cv' for every metering edge)"
            )))),
        }
    };
    let cv_centre = match (centre, c.opt_positive("cv_centre")?) {
        (Centre::Closed, Some(_)) => {
            return Err(c.attr_invalid(
                "cv_centre",
                "'cv_centre' belongs to open_centre and tandem_centre spools".into(),
            ));
        }
        (Centre::Closed, None) => 0.0,
        (_, Some(v)) => v,
        (_, None) => all.ok_or_else(|| {
            c.err(ErrorKind::Invalid(format!(
                "missing 'cv_centre' (or 'cv') for the centre passage of a {spool} spool"
            )))
        })?,
    };
    let deadband = c.f64_or("deadband", 0.0)?;
    if !(0.0..1.0).contains(&deadband) {
        return Err(c.range_err("deadband", deadband, "must be in [0, 1)"));
    }
    let compensated = c.bool_or("compensated", false)?;
    let margin = c.opt_positive("margin")?;
    let compensator_margin = match (compensated, margin) {
        (true, Some(m)) => Some(m),
        (true, None) => return Err(c.err(ErrorKind::MissingAttribute("margin"))),
        (false, Some(_)) => {
            return Err(c.attr_invalid(
                "margin",
                "'margin' belongs to compensated=\"true\" valves".into(),
            ));
        }
        (false, None) => None,
    };
    Ok(HydraulicKind::Valve(Params {
        channel: c.channel()?,
        tau: c.positive("tau")?,
        centre,
        cv_pa: path_cv("cv_pa")?,
        cv_pb: path_cv("cv_pb")?,
        cv_at: path_cv("cv_at")?,
        cv_bt: path_cv("cv_bt")?,
        cv_centre,
        deadband,
        compensator_margin,
        load_sensing: c.bool_or("ls", false)?,
    }))
}

fn read_pump(c: &El<'_>) -> Result<HydraulicKind, LoadError> {
    use crate::hydraulics::pump::{Control, Drive, Params};
    c.check(
        &[
            "name",
            "type",
            "displacement",
            "speed",
            "ratio",
            "leakage",
            "efficiency",
            "margin",
            "tau",
            "max_pressure",
        ],
        &[],
    )?;
    let control = match c.opt_str("type").unwrap_or("fixed") {
        "fixed" => {
            for a in ["margin", "tau", "max_pressure"] {
                if c.has(a) {
                    return Err(
                        c.attr_invalid(a, format!("'{a}' belongs to type=\"load_sensing\" pumps"))
                    );
                }
            }
            Control::Fixed
        }
        "load_sensing" => Control::LoadSensing {
            margin: c.positive("margin")?,
            tau: c.positive_or("tau", 0.05)?,
            max_pressure: c.positive("max_pressure")?,
        },
        other => {
            return Err(c.attr_invalid(
                "type",
                format!("pump type '{other}' is not one of fixed, load_sensing"),
            ));
        }
    };
    let drive = match c.opt_positive("speed")? {
        Some(speed) => {
            if c.has("ratio") {
                return Err(c.attr_invalid(
                    "ratio",
                    "a pump with a fixed 'speed' has no engine drive 'ratio'".into(),
                ));
            }
            Drive::Fixed { speed }
        }
        None => Drive::Engine {
            ratio: c.positive_or("ratio", 1.0)?,
        },
    };
    Ok(HydraulicKind::Pump(Params {
        displacement: c.positive("displacement")?,
        drive,
        control,
        leakage: c.nonneg_or("leakage", 0.0)?,
        efficiency: c.fraction_or("efficiency", 1.0)?,
    }))
}

/// Strictly increasing numbers from one attribute.
fn increasing(c: &El<'_>, name: &'static str) -> Result<Vec<f64>, LoadError> {
    let v = c
        .list(name)?
        .ok_or_else(|| c.err(ErrorKind::MissingAttribute(name)))?;
    if v.is_empty() {
        return Err(c.attr_invalid(name, format!("'{name}' is empty")));
    }
    if v.windows(2).any(|w| w[1] <= w[0]) {
        return Err(c.attr_invalid(name, format!("'{name}' must be strictly increasing")));
    }
    Ok(v)
}

fn read_engine(c: &El<'_>) -> Result<HydraulicKind, LoadError> {
    use crate::hydraulics::interp::{Curve, Map};
    c.check(
        &[
            "name",
            "inertia",
            "idle_speed",
            "rated_speed",
            "max_torque",
            "governor_gain",
            "governor_integral_gain",
            "damping",
            "fuel_density",
        ],
        &["torque_curve", "fuel_map"],
    )?;
    let idle = c.positive("idle_speed")?;
    let rated = c.positive("rated_speed")?;
    if rated <= idle {
        return Err(c.err(ErrorKind::Invalid(format!(
            "rated_speed {rated} is not above idle_speed {idle}"
        ))));
    }
    let max_torque = match (
        c.optional_child("torque_curve")?,
        c.opt_positive("max_torque")?,
    ) {
        (Some(_), Some(_)) => {
            return Err(c.err(ErrorKind::Invalid(
                "give either 'max_torque' or a <torque_curve>, not both".into(),
            )));
        }
        (None, Some(t)) => Curve::constant(t),
        (None, None) => {
            return Err(c.err(ErrorKind::Invalid(
                "missing 'max_torque' (or a <torque_curve>)".into(),
            )));
        }
        (Some(t), None) => {
            t.check(&["speeds", "torques"], &[])?;
            let x = increasing(&t, "speeds")?;
            let y = t
                .list_of("torques", &[x.len()])?
                .ok_or_else(|| t.err(ErrorKind::MissingAttribute("torques")))?;
            if y.iter().any(|&v| v < 0.0) {
                return Err(t.attr_invalid("torques", "torques must be >= 0".into()));
            }
            Curve { x, y }
        }
    };
    let map = c
        .optional_child("fuel_map")?
        .ok_or_else(|| c.err(ErrorKind::MissingElement("fuel_map")))?;
    map.check(&["speeds", "torques", "bsfc_g_per_kwh"], &[])?;
    let x = increasing(&map, "speeds")?;
    let y = increasing(&map, "torques")?;
    let z = map
        .list_of("bsfc_g_per_kwh", &[x.len() * y.len()])?
        .ok_or_else(|| map.err(ErrorKind::MissingAttribute("bsfc_g_per_kwh")))?;
    if z.iter().any(|&v| v <= 0.0) {
        return Err(map.attr_invalid(
            "bsfc_g_per_kwh",
            "every fuel consumption must be > 0".into(),
        ));
    }
    Ok(HydraulicKind::Engine(crate::hydraulics::engine::Params {
        inertia: c.positive("inertia")?,
        idle_speed: idle,
        rated_speed: rated,
        max_torque,
        governor_gain: c.positive("governor_gain")?,
        governor_integral_gain: c.nonneg_or("governor_integral_gain", 0.0)?,
        damping: c.nonneg_or("damping", 0.0)?,
        fuel_density: c.positive_or("fuel_density", 832.0)?,
        bsfc: Map { x, y, z },
    }))
}

fn read_cylinder(c: &El<'_>) -> Result<HydraulicKind, LoadError> {
    use crate::hydraulics::cylinder::{Params, default_friction};
    use crate::hydraulics::interp::MonotoneSpline;
    c.check(
        &[
            "name",
            "a",
            "b",
            "piston_diameter",
            "rod_diameter",
            "piston_length",
            "attachment_length",
            "stroke_min",
            "stroke_max",
            "cylinder_bulk_modulus",
            "oil_bulk_modulus",
            "efficiency",
            "leakage",
            "leakage_pressure",
            "end_stiffness",
            "end_damping",
            "end_ramp",
            "viscous_damping",
            "stick_velocity",
            "dead_volume_a",
            "dead_volume_b",
        ],
        &["friction"],
    )?;
    let piston = c.positive("piston_diameter")?;
    let rod = c.positive("rod_diameter")?;
    if rod >= piston {
        return Err(c.attr_invalid(
            "rod_diameter",
            format!(
                "rod_diameter {rod} is not below piston_diameter {piston}: the rod-side area would be <= 0"
            ),
        ));
    }
    let stroke_min = c.nonneg_or("stroke_min", 0.0)?;
    let stroke_max = c.positive("stroke_max")?;
    if stroke_min >= stroke_max {
        return Err(c.attr_invalid(
            "stroke_min",
            format!("stroke_min {stroke_min} is not below stroke_max {stroke_max}"),
        ));
    }
    let piston_length = c.nonneg_or("piston_length", 0.0)?;
    let attachment_length = c.positive("attachment_length")?;
    if piston_length >= attachment_length {
        return Err(c.attr_invalid(
            "piston_length",
            format!(
                "piston_length {piston_length} does not fit in attachment_length {attachment_length}"
            ),
        ));
    }
    let leakage = c.nonneg_or("leakage", 0.0)?;
    let leakage_pressure = match c.opt_positive("leakage_pressure")? {
        Some(p) => p,
        None if leakage > 0.0 => {
            return Err(c.err(ErrorKind::Invalid(
                "'leakage' needs the 'leakage_pressure' it is rated at".into(),
            )));
        }
        None => 1.0,
    };
    let friction = match c.optional_child("friction")? {
        None => default_friction(),
        Some(f) => {
            f.check(&["velocities", "coefficients"], &[])?;
            let v = increasing(&f, "velocities")?;
            if v[0] != 0.0 {
                return Err(f.attr_invalid(
                    "velocities",
                    "the friction spline's velocities must start at 0".into(),
                ));
            }
            let k = f
                .list_of("coefficients", &[v.len()])?
                .ok_or_else(|| f.err(ErrorKind::MissingAttribute("coefficients")))?;
            if k.iter().any(|&x| x < 0.0) {
                return Err(
                    f.attr_invalid("coefficients", "friction coefficients must be >= 0".into())
                );
            }
            // A Stribeck curve: falling to one minimum, rising after it.
            let i_min = k
                .iter()
                .enumerate()
                .fold(0, |m, (i, x)| if *x < k[m] { i } else { m });
            if let Some(w) = (0..i_min).find(|&i| k[i + 1] > k[i]) {
                return Err(f.attr_invalid(
                    "coefficients",
                    format!(
                        "the friction spline is not monotone where it must be: it rises from {} to {} between {} and {} m/s, before its minimum at {} m/s (it must fall to one minimum, then rise)",
                        k[w], k[w + 1], v[w], v[w + 1], v[i_min]
                    ),
                ));
            }
            if let Some(w) = (i_min..k.len() - 1).find(|&i| k[i + 1] < k[i]) {
                return Err(f.attr_invalid(
                    "coefficients",
                    format!(
                        "the friction spline is not monotone where it must be: it falls from {} to {} between {} and {} m/s, after its minimum at {} m/s (it must fall to one minimum, then rise)",
                        k[w], k[w + 1], v[w], v[w + 1], v[i_min]
                    ),
                ));
            }
            MonotoneSpline::new(v, k)
        }
    };
    let area_a = std::f64::consts::FRAC_PI_4 * piston * piston;
    let area_b = std::f64::consts::FRAC_PI_4 * (piston * piston - rod * rod);
    Ok(HydraulicKind::Cylinder {
        a: c.str("a")?.trim().to_string(),
        b: c.str("b")?.trim().to_string(),
        params: Params {
            piston_diameter: piston,
            rod_diameter: rod,
            piston_length,
            attachment_length,
            stroke_min,
            stroke_max,
            cylinder_bulk_modulus: c.positive_or("cylinder_bulk_modulus", 210e9)?,
            oil_bulk_modulus: c.opt_positive("oil_bulk_modulus")?,
            efficiency: c.fraction_or("efficiency", 1.0)?,
            leakage,
            leakage_pressure,
            end_stiffness: c.nonneg_or("end_stiffness", 0.0)?,
            end_damping: c.nonneg_or("end_damping", 0.0)?,
            end_ramp: c.positive_or("end_ramp", 1e-3)?,
            viscous_damping: c.nonneg_or("viscous_damping", 0.0)?,
            friction,
            stick_velocity: c.positive_or("stick_velocity", 1e-3)?,
            dead_volume_a: c.positive_or("dead_volume_a", 0.01 * area_a)?,
            dead_volume_b: c.positive_or("dead_volume_b", 0.01 * area_b)?,
        },
    })
}
