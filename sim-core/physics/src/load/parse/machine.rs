//! `machine.xml` and `component.xml`: the root elements, `<solver>`, `<environment>`,
//! `<component>` and `<slot>` (variants chosen here), and the items either file holds.

use super::body::{read_body, read_geometry, read_marker, unique_geometry_name};
use super::force::{read_load, read_servo, read_spring_damper};
use super::hydraulics::read_hydraulics;
use super::joint::{read_driver, read_joint, read_penalty};
use super::{El, contact};
use crate::load::error::{ErrorKind, LoadError};
use crate::load::spec::*;
use crate::load::xml::Document;
use nalgebra::Vector3;
use std::path::{Path, PathBuf};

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
