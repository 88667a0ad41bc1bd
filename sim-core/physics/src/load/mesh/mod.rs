//! Collision meshes from files: Wavefront OBJ through `tobj` (triangulated, positions only;
//! materials, normals and texture coordinates are ignored) and glTF 2.0 through `gltf`
//! ([`gltf`]); and the loader's [`Shape`] turned into the contact stage's [`ShapeDesc`].
//! (mesh file, scale) => (vertices, triangles)

pub mod gltf;

use crate::contact::geometry::{GeometryError, MeshData, MeshUse, ShapeDesc};
use crate::load::file::read_text_bounded;
use crate::load::limits::{MAX_LENGTH, MAX_MESH_BYTES};
use crate::model::Shape;
use nalgebra::Vector3;
use std::path::Path;

/// The contact stage's description of a model shape. A mesh is read ([`load_mesh`]) and
/// used as `mesh_use` says.
pub fn shape_desc(shape: &Shape, mesh_use: MeshUse) -> Result<ShapeDesc, GeometryError> {
    use Shape as S;
    Ok(match shape {
        S::Box { half_extents } => ShapeDesc::Box {
            half_extents: *half_extents,
        },
        S::Sphere { radius } => ShapeDesc::Sphere { radius: *radius },
        S::Cylinder { radius, length } => ShapeDesc::Cylinder {
            radius: *radius,
            length: *length,
        },
        S::Capsule { radius, length } => ShapeDesc::Capsule {
            radius: *radius,
            length: *length,
        },
        S::Mesh { file, scale } => {
            let (vertices, triangles) = load_mesh(file, scale)?;
            match mesh_use {
                MeshUse::ConvexHull => ShapeDesc::ConvexHull { points: vertices },
                MeshUse::TriMesh => ShapeDesc::TriMesh {
                    vertices,
                    triangles,
                },
            }
        }
    })
}

/// Reads a mesh file in the format its extension names (case-insensitive): `.obj` with
/// [`load_obj`], `.gltf` and `.glb` with [`gltf::load_gltf`]; scaled per axis.
/// The vertices must lie within ±[`MAX_LENGTH`] after scaling.
pub fn load_mesh(file: &Path, scale: &Vector3<f64>) -> Result<MeshData, GeometryError> {
    let ext = file
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let (vertices, triangles) = match ext.as_deref() {
        Some("obj") => load_obj(file, scale),
        Some("gltf" | "glb") => gltf::load_gltf(file, scale),
        _ => Err(GeometryError::UnsupportedMeshFormat {
            file: file.to_path_buf(),
        }),
    }?;
    if let Some(i) = vertices.iter().position(|v| v.amax() > MAX_LENGTH) {
        return Err(GeometryError::MalformedMesh {
            file: file.to_path_buf(),
            line: 0,
            reason: format!(
                "vertex {} lies beyond ±1e4 m after scaling (the loader's MAX_LENGTH)",
                i + 1
            ),
        });
    }
    Ok((vertices, triangles))
}

/// A token of a mesh file as a message quotes it: at most 12 ASCII letters, digits, `+`,
/// `-` and `.` (a mistyped number); anything else is "a value" (the file may be anything;
/// messages do not echo it).
fn token(t: &str) -> String {
    if t.len() <= 12
        && t.chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '+' | '-' | '.'))
    {
        format!("'{t}'")
    } else {
        "a value".to_owned()
    }
}

/// Reads an OBJ file: all its objects merged, triangulated, scaled per axis.
/// The file is read through [`crate::load::file::read_text_bounded`]: a regular file of
/// at most [`MAX_MESH_BYTES`].
pub fn load_obj(file: &Path, scale: &Vector3<f64>) -> Result<MeshData, GeometryError> {
    let text = read_text_bounded(file, MAX_MESH_BYTES, "file").map_err(|e| {
        GeometryError::MalformedMesh {
            file: file.to_path_buf(),
            line: 0,
            reason: format!("cannot read the file: {}", e.reason),
        }
    })?;
    parse_obj(file, &text, scale)
}

/// [`load_obj`] on text already read; `file` names it in errors.
pub fn parse_obj(file: &Path, text: &str, scale: &Vector3<f64>) -> Result<MeshData, GeometryError> {
    let opts = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ignore_points: true,
        ignore_lines: true,
    };
    let mut reader = std::io::BufReader::new(text.as_bytes());
    let parsed = tobj::load_obj_buf(&mut reader, &opts, |_| {
        Err(tobj::LoadError::MaterialParseError)
    });
    let models = match parsed {
        Ok((models, _materials)) => models,
        Err(e) => {
            let (line, reason) = diagnose_obj(text).unwrap_or((0, e.to_string()));
            return Err(GeometryError::MalformedMesh {
                file: file.to_path_buf(),
                line,
                reason,
            });
        }
    };
    let nv: usize = models.iter().map(|m| m.mesh.positions.len() / 3).sum();
    let nt: usize = models.iter().map(|m| m.mesh.indices.len() / 3).sum();
    if nv > gltf::MAX_VERTICES || nt > gltf::MAX_VERTICES {
        return Err(GeometryError::MalformedMesh {
            file: file.to_path_buf(),
            line: 0,
            reason: format!(
                "{nv} vertices and {nt} triangles: more than {} (the loader's limit)",
                gltf::MAX_VERTICES
            ),
        });
    }
    let mut vertices = Vec::new();
    let mut triangles = Vec::new();
    for m in &models {
        let base = vertices.len() as u32;
        let p = &m.mesh.positions;
        for v in p.chunks_exact(3) {
            vertices.push(Vector3::new(
                v[0] as f64 * scale.x,
                v[1] as f64 * scale.y,
                v[2] as f64 * scale.z,
            ));
        }
        for t in m.mesh.indices.chunks_exact(3) {
            triangles.push([base + t[0], base + t[1], base + t[2]]);
        }
    }
    if triangles.is_empty() || vertices.is_empty() {
        return Err(GeometryError::EmptyMesh {
            file: file.to_path_buf(),
        });
    }
    if let Some(i) = vertices
        .iter()
        .position(|v| !v.iter().all(|x| x.is_finite()))
    {
        return Err(GeometryError::MalformedMesh {
            file: file.to_path_buf(),
            line: 0,
            reason: format!("vertex {} is not finite", i + 1),
        });
    }
    Ok((vertices, triangles))
}

/// tobj says what failed but not where: find the first line that is wrong.
fn diagnose_obj(text: &str) -> Option<(usize, String)> {
    let mut nv: i64 = 0;
    for (k, raw) in text.lines().enumerate() {
        let line = k + 1;
        let l = raw.trim();
        let mut it = l.split_whitespace();
        match it.next() {
            Some("v") => {
                let nums: Vec<&str> = it.collect();
                if nums.len() < 3 {
                    return Some((line, "a vertex needs 3 coordinates".to_owned()));
                }
                if let Some(bad) = nums.iter().find(|t| t.parse::<f32>().is_err()) {
                    return Some((line, format!("{} is not a number", token(bad))));
                }
                nv += 1;
            }
            Some("f") => {
                let refs: Vec<&str> = it.collect();
                if refs.len() < 3 {
                    return Some((line, "a face needs at least 3 vertices".to_owned()));
                }
                for r in refs {
                    let idx = r.split('/').next().unwrap_or("");
                    match idx.parse::<i64>() {
                        Ok(i) if i > 0 && i <= nv => {}
                        Ok(i) if i < 0 && -i <= nv => {}
                        Ok(i) => {
                            return Some((
                                line,
                                format!(
                                    "face refers to vertex {i}, but only {nv} vertices are defined before it"
                                ),
                            ));
                        }
                        Err(_) => {
                            return Some((line, format!("{} is not a vertex index", token(r))));
                        }
                    }
                }
            }
            _ => {}
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn malformed_and_empty_obj_name_file_and_line() {
        let f = Path::new("meshes/hopper.obj");
        let one = Vector3::new(1.0, 1.0, 1.0);
        let e = parse_obj(f, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", &one).unwrap_err();
        let s = e.to_string();
        assert!(s.contains("hopper.obj:4") && s.contains("vertex 9"), "{s}");
        let e = parse_obj(f, "v 0 0 0\nv 1 zero 0\n", &one).unwrap_err();
        assert!(e.to_string().contains("hopper.obj:2"), "{e}");
        let e = parse_obj(f, "# nothing\n", &one).unwrap_err();
        assert_eq!(e, GeometryError::EmptyMesh { file: f.into() });
        let (v, t) = parse_obj(
            f,
            "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n",
            &Vector3::new(2.0, 1.0, 1.0),
        )
        .unwrap();
        assert_eq!((v.len(), t.len()), (4, 2));
        assert_eq!(v[1].x, 2.0);
    }
}
