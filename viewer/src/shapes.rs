//! Triangle meshes of the model's visual shapes, in the shape's own frame, with the
//! conventions of `docs/model-format.md`: boxes by half extents, cylinders and capsules
//! along local z and centred on the origin (a capsule's `length` is the distance between its
//! end-cap centres), meshes read from OBJ and scaled per axis. Plain arrays, no GPU: the
//! scene uploads them.

use nalgebra::Vector3;
use sim_physics::contact::GeometryError;
use sim_physics::model::Shape;

/// An indexed triangle mesh with one normal per vertex.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TriMesh {
    pub positions: Vec<[f32; 3]>,
    pub normals: Vec<[f32; 3]>,
    pub indices: Vec<u32>,
}

impl TriMesh {
    fn vertex(&mut self, p: [f32; 3], n: [f32; 3]) -> u32 {
        self.positions.push(p);
        self.normals.push(n);
        (self.positions.len() - 1) as u32
    }

    fn triangle(&mut self, a: u32, b: u32, c: u32) {
        self.indices.extend_from_slice(&[a, b, c]);
    }

    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }

    /// Smallest and largest corner of the vertices (zeros when empty).
    pub fn bounds(&self) -> ([f32; 3], [f32; 3]) {
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        for p in &self.positions {
            for ((l, h), x) in lo.iter_mut().zip(hi.iter_mut()).zip(p) {
                *l = l.min(*x);
                *h = h.max(*x);
            }
        }
        if self.positions.is_empty() {
            ([0.0; 3], [0.0; 3])
        } else {
            (lo, hi)
        }
    }
}

/// Segments around a circle of cylinders, spheres and capsules.
const ROUND: u32 = 24;

/// A box with the given half extents, flat-shaded (4 vertices per face).
pub fn cuboid(h: [f32; 3]) -> TriMesh {
    let mut m = TriMesh::default();
    // (normal axis, sign): each face spans the two other axes, counter-clockwise outside.
    for axis in 0..3 {
        for sign in [1.0f32, -1.0] {
            let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
            let mut n = [0.0; 3];
            n[axis] = sign;
            let corner = |su: f32, sv: f32| {
                let mut p = [0.0; 3];
                p[axis] = sign * h[axis];
                p[u] = su * h[u];
                p[v] = sv * h[v];
                p
            };
            let a = m.vertex(corner(-1.0, -1.0), n);
            let b = m.vertex(corner(1.0, -1.0), n);
            let c = m.vertex(corner(1.0, 1.0), n);
            let d = m.vertex(corner(-1.0, 1.0), n);
            if sign > 0.0 {
                m.triangle(a, b, c);
                m.triangle(a, c, d);
            } else {
                m.triangle(a, c, b);
                m.triangle(a, d, c);
            }
        }
    }
    m
}

/// A UV sphere of `radius` centred at `centre`, only the part with `z_sign * z >= 0` when
/// `hemisphere` is given (capsule ends).
fn sphere_part(m: &mut TriMesh, radius: f32, centre: [f32; 3], hemisphere: Option<f32>) {
    let rings = ROUND / 2;
    let (first, last) = match hemisphere {
        None => (0, rings),
        Some(s) if s > 0.0 => (0, rings / 2),
        Some(_) => (rings / 2, rings),
    };
    let base = m.positions.len() as u32;
    for i in first..=last {
        let theta = std::f32::consts::PI * i as f32 / rings as f32;
        let (st, ct) = theta.sin_cos();
        for j in 0..=ROUND {
            let phi = 2.0 * std::f32::consts::PI * j as f32 / ROUND as f32;
            let (sp, cp) = phi.sin_cos();
            let n = [st * cp, st * sp, ct];
            m.vertex(
                [
                    centre[0] + radius * n[0],
                    centre[1] + radius * n[1],
                    centre[2] + radius * n[2],
                ],
                n,
            );
        }
    }
    let row = ROUND + 1;
    for i in 0..(last - first) {
        for j in 0..ROUND {
            let a = base + i * row + j;
            let b = a + row;
            m.triangle(a, b, b + 1);
            m.triangle(a, b + 1, a + 1);
        }
    }
}

/// A sphere.
pub fn sphere(radius: f32) -> TriMesh {
    let mut m = TriMesh::default();
    sphere_part(&mut m, radius, [0.0; 3], None);
    m
}

fn tube(m: &mut TriMesh, radius: f32, z0: f32, z1: f32) {
    let base = m.positions.len() as u32;
    for j in 0..=ROUND {
        let phi = 2.0 * std::f32::consts::PI * j as f32 / ROUND as f32;
        let (s, c) = phi.sin_cos();
        m.vertex([radius * c, radius * s, z0], [c, s, 0.0]);
        m.vertex([radius * c, radius * s, z1], [c, s, 0.0]);
    }
    for j in 0..ROUND {
        let a = base + 2 * j;
        m.triangle(a, a + 2, a + 3);
        m.triangle(a, a + 3, a + 1);
    }
}

fn disc(m: &mut TriMesh, radius: f32, z: f32, up: bool) {
    let n = [0.0, 0.0, if up { 1.0 } else { -1.0 }];
    let centre = m.vertex([0.0, 0.0, z], n);
    let base = m.positions.len() as u32;
    for j in 0..ROUND {
        let phi = 2.0 * std::f32::consts::PI * j as f32 / ROUND as f32;
        let (s, c) = phi.sin_cos();
        m.vertex([radius * c, radius * s, z], n);
    }
    for j in 0..ROUND {
        let a = base + j;
        let b = base + (j + 1) % ROUND;
        if up {
            m.triangle(centre, a, b);
        } else {
            m.triangle(centre, b, a);
        }
    }
}

/// A closed cylinder along z, centred.
pub fn cylinder(radius: f32, length: f32) -> TriMesh {
    let mut m = TriMesh::default();
    let h = 0.5 * length;
    tube(&mut m, radius, -h, h);
    disc(&mut m, radius, h, true);
    disc(&mut m, radius, -h, false);
    m
}

/// A capsule along z: a tube of `length` between the centres of two hemispheres.
pub fn capsule(radius: f32, length: f32) -> TriMesh {
    let mut m = TriMesh::default();
    let h = 0.5 * length;
    tube(&mut m, radius, -h, h);
    sphere_part(&mut m, radius, [0.0, 0.0, h], Some(1.0));
    sphere_part(&mut m, radius, [0.0, 0.0, -h], Some(-1.0));
    m
}

/// Vertices and triangles (as read from an OBJ file), flat-shaded: each triangle gets its
/// own three vertices with the face normal, so hard edges stay hard.
pub fn from_triangles(vertices: &[Vector3<f64>], triangles: &[[u32; 3]]) -> TriMesh {
    let mut m = TriMesh::default();
    for t in triangles {
        let get = |i: u32| vertices.get(i as usize).copied();
        let (Some(a), Some(b), Some(c)) = (get(t[0]), get(t[1]), get(t[2])) else {
            continue;
        };
        let n = (b - a).cross(&(c - a));
        let n = if n.norm() > 0.0 {
            n.normalize()
        } else {
            Vector3::z()
        };
        let nf = [n.x as f32, n.y as f32, n.z as f32];
        let f = |p: Vector3<f64>| [p.x as f32, p.y as f32, p.z as f32];
        let i = m.vertex(f(a), nf);
        m.vertex(f(b), nf);
        m.vertex(f(c), nf);
        m.triangle(i, i + 1, i + 2);
    }
    m
}

/// Why a model shape cannot be drawn.
#[derive(Debug, Clone, PartialEq)]
pub enum ShapeError {
    /// The mesh file could not be read.
    Mesh(GeometryError),
    /// A shape kind the viewer has no drawing for (its `Debug` text).
    Unsupported(String),
}

impl std::fmt::Display for ShapeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ShapeError::Mesh(e) => write!(f, "{e}"),
            ShapeError::Unsupported(shape) => write!(f, "no drawing for shape {shape}"),
        }
    }
}

impl std::error::Error for ShapeError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            ShapeError::Mesh(e) => Some(e),
            ShapeError::Unsupported(_) => None,
        }
    }
}

/// The mesh of a model shape, or why it cannot be drawn (an unreadable mesh file).
pub fn of_shape(shape: &Shape) -> Result<TriMesh, ShapeError> {
    #[allow(unreachable_patterns)] // shapes added to sim-core later fall to the last arm
    Ok(match shape {
        Shape::Box { half_extents: h } => cuboid([h.x as f32, h.y as f32, h.z as f32]),
        Shape::Sphere { radius } => sphere(*radius as f32),
        Shape::Cylinder { radius, length } => cylinder(*radius as f32, *length as f32),
        Shape::Capsule { radius, length } => capsule(*radius as f32, *length as f32),
        Shape::Mesh { file, scale } => {
            let (v, t) =
                sim_physics::load::mesh::load_mesh(file, scale).map_err(ShapeError::Mesh)?;
            from_triangles(&v, &t)
        }
        other => return Err(ShapeError::Unsupported(format!("{other:?}"))),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn assert_closed_and_outward(m: &TriMesh) {
        assert_eq!(m.positions.len(), m.normals.len());
        assert!(m.indices.iter().all(|&i| (i as usize) < m.positions.len()));
        // Divergence theorem: the signed volume of a closed outward mesh is positive.
        let mut vol = 0.0f64;
        for t in m.indices.chunks_exact(3) {
            let p = |i: u32| Vector3::from(m.positions[i as usize].map(f64::from));
            vol += p(t[0]).dot(&p(t[1]).cross(&p(t[2]))) / 6.0;
        }
        assert!(vol > 0.0, "volume {vol}");
    }

    #[test]
    fn box_has_its_full_extents_and_twelve_outward_triangles() {
        let m = cuboid([0.6, 0.45, 0.45]);
        assert_eq!(m.triangle_count(), 12);
        assert_eq!(m.bounds(), ([-0.6, -0.45, -0.45], [0.6, 0.45, 0.45]));
        assert_closed_and_outward(&m);
        let vol: f64 = m
            .indices
            .chunks_exact(3)
            .map(|t| {
                let p = |i: u32| Vector3::from(m.positions[i as usize].map(f64::from));
                p(t[0]).dot(&p(t[1]).cross(&p(t[2]))) / 6.0
            })
            .sum();
        assert!((vol - 1.2 * 0.9 * 0.9).abs() < 1e-5, "{vol}");
    }

    #[test]
    fn round_shapes_lie_along_z_and_are_closed() {
        let c = cylinder(0.1, 2.0);
        let (lo, hi) = c.bounds();
        assert!((hi[2] - 1.0).abs() < 1e-6 && (lo[2] + 1.0).abs() < 1e-6);
        assert!((hi[0] - 0.1).abs() < 1e-6);
        assert_closed_and_outward(&c);
        let k = capsule(0.1, 2.0);
        let (lo, hi) = k.bounds();
        assert!((hi[2] - 1.1).abs() < 1e-6 && (lo[2] + 1.1).abs() < 1e-6);
        let s = sphere(0.5);
        assert_closed_and_outward(&s);
        assert!(s.positions.iter().all(|p| {
            let r = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
            (r - 0.5).abs() < 1e-5
        }));
    }

    #[test]
    fn obj_triangles_become_flat_faces_and_bad_indices_are_skipped() {
        let v = vec![Vector3::zeros(), Vector3::x(), Vector3::y()];
        let m = from_triangles(&v, &[[0, 1, 2], [0, 1, 7]]);
        assert_eq!(m.triangle_count(), 1);
        assert_eq!(m.normals[0], [0.0, 0.0, 1.0]);
        let missing = Shape::Mesh {
            file: "/nonexistent/mesh.obj".into(),
            scale: Vector3::repeat(1.0),
        };
        assert!(
            of_shape(&missing)
                .unwrap_err()
                .to_string()
                .contains("mesh.obj")
        );
    }
}
