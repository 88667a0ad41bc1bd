//! `machine.xml` and `component.xml`: the root elements, `<solver>`, `<environment>`,
//! `<component>` and `<slot>` (variants chosen here), and the items either file holds.

use super::body::{read_body, read_geometry, read_marker, unique_geometry_name};
use super::force::{read_load, read_servo, read_spring_damper};
use super::hydraulics::read_hydraulics;
use super::joint::{read_driver, read_joint, read_penalty};
use super::{El, contact};
use crate::load::error::{ErrorKind, LoadError};
use crate::load::limits::*;
use crate::load::spec::*;
use crate::load::xml::Document;
use nalgebra::Vector3;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// The XML files one machine has read so far: at most [`MAX_XML_FILES`] of at most
/// [`MAX_MACHINE_XML_BYTES`] together.
#[derive(Default)]
struct Budget {
    files: usize,
    bytes: u64,
}

impl Budget {
    /// Counts a document read (or given as text).
    fn count(&mut self, doc: &Document, by: Option<&El<'_>>) -> Result<(), LoadError> {
        self.files += 1;
        self.bytes += doc.len_bytes() as u64;
        let over = if self.files > MAX_XML_FILES {
            format!("the machine reads more than {MAX_XML_FILES} XML files (the loader's limit)")
        } else if self.bytes > MAX_MACHINE_XML_BYTES {
            format!(
                "the machine's XML files hold more than {MAX_MACHINE_XML_BYTES} bytes together (the loader's limit)"
            )
        } else {
            return Ok(());
        };
        Err(match by {
            Some(el) => el.err(ErrorKind::Invalid(over)),
            None => El::root(doc).err(ErrorKind::Invalid(over)),
        })
    }

    fn load(&mut self, path: &Path, by: &El<'_>) -> Result<Document, LoadError> {
        if self.files >= MAX_XML_FILES {
            return Err(by.err(ErrorKind::Invalid(format!(
                "the machine reads more than {MAX_XML_FILES} XML files (the loader's limit)"
            ))));
        }
        let doc = Document::load(path)?;
        self.count(&doc, Some(by))?;
        Ok(doc)
    }
}

/// Counts that grow with each item read, checked as it is added so that no file (and no
/// number of files) makes the description grow past the loader's limits.
fn check_counts(spec: &MachineSpec, at: &El<'_>) -> Result<(), LoadError> {
    let over = |what: &str, limit: usize| {
        Err(at.err(ErrorKind::Invalid(format!(
            "more than {limit} {what} (the loader's limit)"
        ))))
    };
    if spec.bodies.len() > MAX_BODIES {
        return over("bodies", MAX_BODIES);
    }
    if spec.joints.len() > MAX_JOINTS {
        return over("joints", MAX_JOINTS);
    }
    let forces =
        spec.spring_dampers.len() + spec.loads.len() + spec.servos.len() + spec.drivers.len();
    if forces > MAX_FORCE_ELEMENTS {
        return over("force elements and drivers", MAX_FORCE_ELEMENTS);
    }
    if spec.slots.len() > MAX_SLOTS {
        return over("slots", MAX_SLOTS);
    }
    let c = &spec.contact;
    if c.materials.len() > MAX_CONTACT_ITEMS
        || c.pairs.len() > MAX_CONTACT_ITEMS
        || c.tires.len() > MAX_CONTACT_ITEMS
    {
        return over("contact materials, pairs or tires", MAX_CONTACT_ITEMS);
    }
    Ok(())
}

/// The counts summed over the bodies, checked when a body is added.
fn check_body_counts(spec: &MachineSpec, at: &El<'_>) -> Result<(), LoadError> {
    let markers =
        spec.world_markers.len() + spec.bodies.iter().map(|b| b.markers.len()).sum::<usize>();
    let collisions = spec.world_collisions.len()
        + spec
            .bodies
            .iter()
            .map(|b| b.collisions.len())
            .sum::<usize>();
    let geometries = collisions
        + spec.world_visuals.len()
        + spec.bodies.iter().map(|b| b.visuals.len()).sum::<usize>();
    let over = |what: &str, limit: usize| {
        Err(at.err(ErrorKind::Invalid(format!(
            "more than {limit} {what} (the loader's limit)"
        ))))
    };
    if markers > MAX_MARKERS {
        return over("markers", MAX_MARKERS);
    }
    if collisions > MAX_COLLISIONS {
        return over("collision geometries", MAX_COLLISIONS);
    }
    if geometries > MAX_GEOMETRIES {
        return over("visual and collision geometries", MAX_GEOMETRIES);
    }
    Ok(())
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
    let mut budget = Budget::default();
    budget.count(&doc, None)?;
    read_machine_doc(&doc, choices, &mut budget)
}

/// Reads a machine from text (single-file machines; components are looked up beside `path`).
pub fn read_machine_str(
    path: &Path,
    text: &str,
    choices: &[(String, String)],
) -> Result<MachineSpec, LoadError> {
    let doc = Document::parse(path, text)?;
    let mut budget = Budget::default();
    budget.count(&doc, None)?;
    read_machine_doc(&doc, choices, &mut budget)
}

fn read_machine_doc(
    doc: &Document,
    choices: &[(String, String)],
    budget: &mut Budget,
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
                let env_doc = budget.load(&root_dir.join(f), &env)?;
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
                read_component_file(&dir, &name, &mut spec, budget, &child)?;
            }
            "slot" => {
                child.check(&["name", "default"], &["variant"])?;
                let name = child.ident("name")?;
                let default = child.ident("default")?;
                let mut variants = Vec::new();
                for v in child.children_named("variant") {
                    v.check(&["name", "path"], &[])?;
                    if variants.len() >= MAX_SLOTS {
                        return Err(v.err(ErrorKind::Invalid(format!(
                            "more than {MAX_SLOTS} variants in a slot (the loader's limit)"
                        ))));
                    }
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
                read_component_file(dir, &name, &mut spec, budget, &child)?;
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
        check_counts(&spec, &child)?;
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
    if !(MIN_TIMESTEP..=MAX_TIMESTEP).contains(&timestep) {
        return Err(s.range_err(
            "timestep",
            timestep,
            "must lie in [1e-6, 0.1] s (the loader's MIN_TIMESTEP and MAX_TIMESTEP)",
        ));
    }
    let projection_iterations = s.usize_or("projection_iterations", d.projection_iterations)?;
    if projection_iterations > MAX_PROJECTION_ITERATIONS {
        return Err(s.range_err(
            "projection_iterations",
            projection_iterations as f64,
            "must be at most 100 (the loader's MAX_PROJECTION_ITERATIONS)",
        ));
    }
    Ok(SolverSpec {
        timestep,
        integrator,
        projection: s.bool_or("projection", d.projection)?,
        projection_tolerance: s
            .opt_positive("projection_tolerance")?
            .unwrap_or(d.projection_tolerance),
        projection_iterations,
        penalty: read_penalty(s)?,
    })
}

fn read_environment(env: &El<'_>, spec: &mut MachineSpec) -> Result<(), LoadError> {
    if let Some(g) = env.optional_child("gravity")? {
        g.check(&["value"], &[])?;
        spec.gravity = g
            .vec3("value")?
            .ok_or_else(|| g.err(ErrorKind::MissingAttribute("value")))?;
    }
    // Names indexed as they are read: the duplicate check is linear in the file (issue 18:
    // a linear search per marker made 200 000 markers take minutes).
    let mut seen: HashMap<String, usize> = HashMap::new();
    for m in env.children_named("marker") {
        let marker = read_marker(&m)?;
        if let Some(&first) = seen.get(&marker.name) {
            return Err(m.err(ErrorKind::DuplicateName {
                what: "world marker",
                name: marker.name,
                first: spec.world_markers[first].source.at(),
            }));
        }
        if spec.world_markers.len() >= MAX_MARKERS {
            return Err(m.err(ErrorKind::Invalid(format!(
                "more than {MAX_MARKERS} markers (the loader's limit)"
            ))));
        }
        seen.insert(marker.name.clone(), spec.world_markers.len());
        spec.world_markers.push(marker);
    }
    let mut collision_names = HashMap::new();
    for c in env.children() {
        match c.name() {
            "visual" | "collision"
                if spec.world_visuals.len() + spec.world_collisions.len() >= MAX_GEOMETRIES =>
            {
                return Err(c.err(ErrorKind::Invalid(format!(
                    "more than {MAX_GEOMETRIES} visual and collision geometries (the loader's limit)"
                ))));
            }
            "collision" if spec.world_collisions.len() >= MAX_COLLISIONS => {
                return Err(c.err(ErrorKind::Invalid(format!(
                    "more than {MAX_COLLISIONS} collision geometries (the loader's limit)"
                ))));
            }
            "visual" => spec.world_visuals.push(read_geometry(&c, true)?),
            "collision" => {
                let g = read_geometry(&c, false)?;
                unique_geometry_name(&c, &mut collision_names, &spec.world_collisions, &g)?;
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

fn read_component_file(
    dir: &Path,
    component: &str,
    spec: &mut MachineSpec,
    budget: &mut Budget,
    by: &El<'_>,
) -> Result<(), LoadError> {
    let file = if dir.extension().is_some_and(|e| e == "xml") {
        dir.to_path_buf()
    } else {
        dir.join("component.xml")
    };
    let doc = budget.load(&file, by)?;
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
        check_counts(spec, &child)?;
    }
    Ok(())
}

/// Bodies, joints and force elements: the same in machine and component files.
fn read_item(child: &El<'_>, component: &str, spec: &mut MachineSpec) -> Result<(), LoadError> {
    match child.name() {
        "body" => {
            spec.bodies.push(read_body(child, component)?);
            check_body_counts(spec, child)?;
        }
        "hydraulics" => read_hydraulics(child, spec)?,
        "contact" => contact::read_contact(child, spec)?,
        "bucket" => contact::read_bucket(child, spec)?,
        "tire" => contact::read_tire(child, spec)?,
        "joint" => spec.joints.push(read_joint(child)?),
        "spring_damper" => spec.spring_dampers.push(read_spring_damper(child)?),
        "force" | "torque" => spec.loads.push(read_load(child)?),
        "servo" => spec.servos.push(read_servo(child)?),
        "driver" => spec.drivers.push(read_driver(child)?),
        _ => {
            return Err(child.err(ErrorKind::UnknownElement {
                found: child.name().to_string(),
                allowed: COMPONENT_CHILDREN,
            }));
        }
    }
    Ok(())
}
