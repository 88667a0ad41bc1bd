//! `<body>` with its `<inertial>` (mass and a physically possible inertia), `<marker>`s and
//! `<visual>`/`<collision>` geometry (also the environment's).

use super::El;
use crate::load::error::{ErrorKind, LoadError};
use crate::load::limits::*;
use crate::load::spec::*;
use nalgebra::{Matrix3, Vector3};
use std::collections::HashMap;
use std::path::Path;

/// Collision geometry names are unique per body (the world included). `seen` indexes the
/// names of `existing` (the geometry about to be added is entered in it).
pub(super) fn unique_geometry_name(
    c: &El<'_>,
    seen: &mut HashMap<String, usize>,
    existing: &[GeometrySpec],
    g: &GeometrySpec,
) -> Result<(), LoadError> {
    if let Some(name) = &g.name {
        if let Some(&first) = seen.get(name) {
            return Err(c.err(ErrorKind::DuplicateName {
                what: "collision geometry",
                name: name.clone(),
                first: existing[first].source.at(),
            }));
        }
        seen.insert(name.clone(), existing.len());
    }
    Ok(())
}

/// A shape size (box extent, radius, length), m: in `[MIN_SIZE, MAX_LENGTH]`.
fn size(g: &El<'_>, name: &'static str) -> Result<f64, LoadError> {
    let v = g.positive(name)?;
    if !(MIN_SIZE..=MAX_LENGTH).contains(&v) {
        return Err(g.range_err(
            name,
            v,
            "must lie in [1e-6, 1e4] m (the loader's MIN_SIZE and MAX_LENGTH)",
        ));
    }
    Ok(v)
}

pub(super) fn read_marker(m: &El<'_>) -> Result<MarkerSpec, LoadError> {
    m.check(&["name", "xyz", "rpy", "quat"], &[])?;
    Ok(MarkerSpec {
        name: m.ident("name")?,
        pose: m.pose()?,
        source: m.source(),
    })
}

pub(super) fn read_geometry(g: &El<'_>, visual: bool) -> Result<GeometrySpec, LoadError> {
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
            if let Some(&x) = size
                .iter()
                .find(|&&x| !(MIN_SIZE..=MAX_LENGTH).contains(&x))
            {
                return Err(g.range_err(
                    "size",
                    x,
                    "every extent must lie in [1e-6, 1e4] m (the loader's MIN_SIZE and MAX_LENGTH)",
                ));
            }
            Shape::Box {
                half_extents: size * 0.5,
            }
        }
        "sphere" => Shape::Sphere {
            radius: size(g, "radius")?,
        },
        "cylinder" => Shape::Cylinder {
            radius: size(g, "radius")?,
            length: size(g, "length")?,
        },
        "capsule" => Shape::Capsule {
            radius: size(g, "radius")?,
            length: size(g, "length")?,
        },
        "mesh" => {
            let rel = g.str("file")?;
            let dir = g.doc.file.parent().unwrap_or(Path::new("."));
            let file = dir.join(rel);
            if !file.exists() {
                return Err(g.err(ErrorKind::Invalid(format!(
                    "mesh file '{}' does not exist",
                    file.display()
                ))));
            }
            crate::load::file::check_regular(&file, "mesh file").map_err(|e| {
                g.err(ErrorKind::Invalid(format!(
                    "mesh file '{}': {}",
                    file.display(),
                    e.reason
                )))
            })?;
            let scale = g.vec3_or("scale", Vector3::new(1.0, 1.0, 1.0))?;
            if scale.iter().any(|&x| x <= 0.0) {
                return Err(g.err(ErrorKind::Invalid(
                    "attribute 'scale': every factor must be > 0".into(),
                )));
            }
            if let Some(&x) = scale
                .iter()
                .find(|&&x| !(MIN_SCALE..=MAX_SCALE).contains(&x))
            {
                return Err(g.range_err(
                    "scale",
                    x,
                    "every factor must lie in [1e-6, 1e6] (the loader's MIN_SCALE and MAX_SCALE)",
                ));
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

pub(super) fn read_body(b: &El<'_>, component: &str) -> Result<BodySpec, LoadError> {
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
    if !(MIN_MASS..=MAX_MASS).contains(&mass) {
        return Err(inertial.err(ErrorKind::OutOfRange {
            attribute: "mass".into(),
            value: mass,
            requirement: "must lie in [1e-6, 1e8] kg (the loader's MIN_MASS and MAX_MASS)",
        }));
    }
    let com = inertial.position_or("com", Vector3::zeros())?;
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
    // Names indexed as they are read: linear in the file (issue 18).
    let mut marker_names: HashMap<String, usize> = HashMap::new();
    let mut collision_names = HashMap::new();
    for c in b.children() {
        match c.name() {
            "marker" => {
                let m = read_marker(&c)?;
                if let Some(&first) = marker_names.get(&m.name) {
                    return Err(c.err(ErrorKind::DuplicateName {
                        what: "marker",
                        name: m.name,
                        first: markers[first].source.at(),
                    }));
                }
                marker_names.insert(m.name.clone(), markers.len());
                markers.push(m);
            }
            "visual" => visuals.push(read_geometry(&c, true)?),
            "collision" => {
                if collisions.len() >= MAX_COLLISIONS {
                    return Err(c.err(ErrorKind::Invalid(format!(
                        "more than {MAX_COLLISIONS} collision geometries (the loader's limit)"
                    ))));
                }
                let g = read_geometry(&c, false)?;
                unique_geometry_name(&c, &mut collision_names, &collisions, &g)?;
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
    // Bounded before the eigen-decomposition: its iteration does not end on overflowing
    // entries.
    if let Some(&x) = inertia.iter().find(|x| x.abs() > MAX_INERTIA) {
        return Err(el.err(ErrorKind::OutOfRange {
            attribute: "inertia".into(),
            value: x,
            requirement: "every entry must be at most 1e10 kg·m² in magnitude (the loader's MAX_INERTIA)",
        }));
    }
    let eig = inertia.symmetric_eigen();
    let mut ev = [eig.eigenvalues[0], eig.eigenvalues[1], eig.eigenvalues[2]];
    ev.sort_by(|a, b| a.total_cmp(b));
    if ev[0] <= 0.0 {
        return Err(el.err(ErrorKind::InertiaNotPositiveDefinite { eigenvalues: ev }));
    }
    if !ev.iter().all(|x| x.is_finite()) {
        return Err(el.err(ErrorKind::InertiaNotPositiveDefinite { eigenvalues: ev }));
    }
    let tol = 1e-9 * ev[2];
    if ev[2] > ev[0] + ev[1] + tol {
        return Err(el.err(ErrorKind::TriangleInequality { moments: ev }));
    }
    Ok(())
}
