//! Collision shapes: the description (box, sphere, cylinder, capsule, convex hull of a mesh,
//! triangle mesh, heightfield), its checks, and the parry shapes built from it once at set-up.
//!
//! (shape description, mesh files) => (compiled [`CollisionShape`])
//!
//! Meshes load by file extension: Wavefront OBJ (`.obj`) through `tobj` (triangulated,
//! positions only; materials, normals and texture coordinates are ignored), glTF 2.0
//! (`.gltf`, `.glb`) through `gltf` (triangle primitives of the default scene with their node
//! transforms; read by `crate::load::mesh`). A mesh is used either as the convex hull of
//! its vertices (for moving bodies: the bucket, the boom) or as a triangle mesh (for static
//! objects: the hopper, the pole). Cylinders and capsules have their axis along local z, as
//! in `docs/model-format.md`; parry's are along y, so the compiled shape carries the
//! rotation. Heightfields are world-fixed terrain (see [`crate::terrain::heightfield`]).
//!
//! This file is the only place where nalgebra (the rest of the simulator) meets glam
//! (parry 0.31's math types): [`to_glam`], [`to_na`], [`pose_from`].

use crate::terrain::heightfield::{HeightGrid, HeightGridError};
use nalgebra::{Isometry3, Matrix3, Vector3};
use parry3d_f64::bounding_volume::Aabb;
use parry3d_f64::math::{Pose, Rotation, Vector};
use parry3d_f64::shape::{
    ConvexPolyhedron, Cuboid, Cylinder, HeightField, PolygonalFeatureMap, Segment, Shape, TriMesh,
};
use std::fmt;
use std::path::PathBuf;

/// nalgebra vector to glam.
#[inline]
pub fn to_glam(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x, v.y, v.z)
}

/// glam vector to nalgebra.
#[inline]
pub fn to_na(v: Vector) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

/// A parry pose from a body rotation matrix and origin position (as `Data` holds them).
#[inline]
pub fn pose_from(rot: &Matrix3<f64>, pos: &Vector3<f64>) -> Pose {
    let m = parry3d_f64::math::Matrix::from_cols_array(&[
        rot[(0, 0)],
        rot[(1, 0)],
        rot[(2, 0)],
        rot[(0, 1)],
        rot[(1, 1)],
        rot[(2, 1)],
        rot[(0, 2)],
        rot[(1, 2)],
        rot[(2, 2)],
    ]);
    Pose::from_parts(to_glam(pos), Rotation::from_mat3(&m).normalize())
}

/// What is wrong with a shape or a mesh.
#[derive(Debug, Clone, PartialEq)]
pub enum GeometryError {
    /// A size that must be finite and > 0 is not.
    ZeroExtent { shape: &'static str, what: String },
    /// The mesh file could not be read or parsed. `line` is 0 when unknown.
    MalformedMesh {
        file: PathBuf,
        line: usize,
        reason: String,
    },
    /// The mesh has no triangles (or no vertices).
    EmptyMesh { file: PathBuf },
    /// The mesh file's extension is not one of the supported formats.
    UnsupportedMeshFormat { file: PathBuf },
    /// A triangle with (near) zero area, or an index past the vertex list.
    BadTriangle { index: usize, reason: String },
    /// The points span no volume: coplanar, collinear, or fewer than four.
    DegenerateHull { points: usize },
    /// The heightfield description.
    HeightField(HeightGridError),
}

impl fmt::Display for GeometryError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            GeometryError::ZeroExtent { shape, what } => {
                write!(f, "degenerate {shape}: {what}")
            }
            GeometryError::MalformedMesh { file, line, reason } if *line > 0 => {
                write!(f, "malformed mesh {}:{line}: {reason}", file.display())
            }
            GeometryError::MalformedMesh { file, reason, .. } => {
                write!(f, "malformed mesh {}: {reason}", file.display())
            }
            GeometryError::EmptyMesh { file } => {
                write!(f, "mesh {} has no triangles", file.display())
            }
            GeometryError::UnsupportedMeshFormat { file } => write!(
                f,
                "mesh {}: unsupported format; supported are {SUPPORTED_MESH_FORMATS}",
                file.display()
            ),
            GeometryError::BadTriangle { index, reason } => {
                write!(f, "triangle {index}: {reason}")
            }
            GeometryError::DegenerateHull { points } => write!(
                f,
                "degenerate convex hull: the {points} points span no volume (need at least 4 points not all in one plane)"
            ),
            GeometryError::HeightField(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for GeometryError {}

impl From<HeightGridError> for GeometryError {
    fn from(e: HeightGridError) -> Self {
        GeometryError::HeightField(e)
    }
}

/// A collision shape as described, before compiling.
#[derive(Debug, Clone, PartialEq)]
pub enum ShapeDesc {
    Box {
        half_extents: Vector3<f64>,
    },
    Sphere {
        radius: f64,
    },
    /// Axis along local z.
    Cylinder {
        radius: f64,
        length: f64,
    },
    /// Axis along local z; `length` is the distance between the end-cap centres.
    Capsule {
        radius: f64,
        length: f64,
    },
    /// Convex hull of these points.
    ConvexHull {
        points: Vec<Vector3<f64>>,
    },
    /// Triangle mesh (static objects).
    TriMesh {
        vertices: Vec<Vector3<f64>>,
        triangles: Vec<[u32; 3]>,
    },
    /// World-fixed terrain.
    HeightField(HeightGrid),
}

/// How a mesh file is used.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MeshUse {
    ConvexHull,
    TriMesh,
}

/// Vertices and triangles of a mesh.
pub type MeshData = (Vec<Vector3<f64>>, Vec<[u32; 3]>);

/// The mesh file formats, by extension, as error messages name them.
pub const SUPPORTED_MESH_FORMATS: &str = ".obj (Wavefront OBJ), .gltf and .glb (glTF 2.0)";

/// A convex piece in the form the narrow phase wants: a polygonal core and a rounding radius.
#[derive(Debug, Clone)]
pub enum Convex {
    Cuboid(Cuboid),
    /// Axis along parry's y; the rotation to local z is in the shape's pose.
    Cylinder(Cylinder),
    /// A sphere (`a == b`) or a capsule: a segment core swept by `radius`.
    Rounded {
        core: Segment,
        radius: f64,
    },
    Hull(ConvexPolyhedron),
}

impl Convex {
    /// The polygonal core and the radius added around it.
    #[inline]
    pub fn core(&self) -> (&dyn PolygonalFeatureMap, f64) {
        match self {
            Convex::Cuboid(s) => (s, 0.0),
            Convex::Cylinder(s) => (s, 0.0),
            Convex::Rounded { core, radius } => (core, *radius),
            Convex::Hull(s) => (s, 0.0),
        }
    }

    /// True for a sphere: its core is a point, there is no polygonal feature to clip.
    #[inline]
    pub fn is_point_core(&self) -> bool {
        matches!(self, Convex::Rounded { core, .. } if core.a == core.b)
    }

    /// AABB of this convex piece at `pose`.
    pub fn aabb_at(&self, pose: &Pose) -> Aabb {
        match self {
            Convex::Cuboid(s) => s.compute_aabb(pose),
            Convex::Cylinder(s) => s.compute_aabb(pose),
            Convex::Rounded { core, radius } => {
                let a = pose * core.a;
                let b = pose * core.b;
                let r = Vector::splat(*radius);
                Aabb::new(a.min(b) - r, a.max(b) + r)
            }
            Convex::Hull(s) => s.compute_aabb(pose),
        }
    }
}

/// What the narrow phase works on.
#[derive(Debug, Clone)]
pub enum Compiled {
    Convex(Convex),
    TriMesh(TriMesh),
    /// Parry's heightfield has y up; its pose maps y to world z.
    HeightField(HeightField),
}

/// A compiled shape: parry geometry, its pose in the body frame, and its bounding sphere.
#[derive(Debug, Clone)]
pub struct CollisionShape {
    pub compiled: Compiled,
    /// Pose of the parry shape in the body frame (includes the axis fix-ups).
    pub local_pose: Pose,
    /// Bounding sphere centre in the body frame and radius: the seeds' "rough spherical
    /// boundary".
    pub sphere_center: Vector3<f64>,
    pub sphere_radius: f64,
}

fn positive(shape: &'static str, what: &str, v: f64) -> Result<f64, GeometryError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(GeometryError::ZeroExtent {
            shape,
            what: format!("{what} = {v} must be finite and > 0"),
        })
    }
}

/// Rotation taking parry's y axis to local z (+90° about x).
fn y_to_z() -> Rotation {
    Rotation::from_rotation_x(std::f64::consts::FRAC_PI_2)
}

fn check_triangles(
    vertices: &[Vector3<f64>],
    triangles: &[[u32; 3]],
) -> Result<f64, GeometryError> {
    let mut size = 0.0_f64;
    for v in vertices {
        size = size.max(v.amax());
    }
    let area_eps = (size * 1e-9).powi(2).max(1e-24);
    for (k, t) in triangles.iter().enumerate() {
        if let Some(&i) = t.iter().find(|&&i| i as usize >= vertices.len()) {
            return Err(GeometryError::BadTriangle {
                index: k,
                reason: format!("vertex index {i} is past the {} vertices", vertices.len()),
            });
        }
        let (a, b, c) = (
            vertices[t[0] as usize],
            vertices[t[1] as usize],
            vertices[t[2] as usize],
        );
        if (b - a).cross(&(c - a)).norm() * 0.5 <= area_eps {
            return Err(GeometryError::BadTriangle {
                index: k,
                reason: "zero area (repeated or collinear vertices)".into(),
            });
        }
    }
    Ok(size)
}

impl CollisionShape {
    /// Checks and compiles a shape placed at `pose` in its body frame.
    pub fn build(desc: &ShapeDesc, pose: &Isometry3<f64>) -> Result<CollisionShape, GeometryError> {
        let body_pose: Pose = (*pose).into();
        let (compiled, local_pose) = match desc {
            ShapeDesc::Box { half_extents } => {
                for (axis, v) in ["x", "y", "z"].iter().zip(half_extents.iter()) {
                    positive("box", &format!("half extent along {axis}"), *v)?;
                }
                (
                    Compiled::Convex(Convex::Cuboid(Cuboid::new(to_glam(half_extents)))),
                    body_pose,
                )
            }
            ShapeDesc::Sphere { radius } => {
                let r = positive("sphere", "radius", *radius)?;
                (
                    Compiled::Convex(Convex::Rounded {
                        core: Segment::new(Vector::ZERO, Vector::ZERO),
                        radius: r,
                    }),
                    body_pose,
                )
            }
            ShapeDesc::Cylinder { radius, length } => {
                let r = positive("cylinder", "radius", *radius)?;
                let l = positive("cylinder", "length", *length)?;
                (
                    Compiled::Convex(Convex::Cylinder(Cylinder::new(0.5 * l, r))),
                    body_pose * Pose::from_parts(Vector::ZERO, y_to_z()),
                )
            }
            ShapeDesc::Capsule { radius, length } => {
                let r = positive("capsule", "radius", *radius)?;
                let l = positive("capsule", "length", *length)?;
                let half = Vector::new(0.0, 0.0, 0.5 * l);
                (
                    Compiled::Convex(Convex::Rounded {
                        core: Segment::new(-half, half),
                        radius: r,
                    }),
                    body_pose,
                )
            }
            ShapeDesc::ConvexHull { points } => {
                if points.iter().any(|p| !p.iter().all(|x| x.is_finite())) {
                    return Err(GeometryError::ZeroExtent {
                        shape: "convex hull",
                        what: "a point is not finite".into(),
                    });
                }
                let pts: Vec<Vector> = points.iter().map(to_glam).collect();
                let hull = (pts.len() >= 4)
                    .then(|| ConvexPolyhedron::from_convex_hull(&pts))
                    .flatten()
                    .filter(|h| hull_volume(h) > 1e-12 * extent(points).powi(3).max(1e-30))
                    .ok_or(GeometryError::DegenerateHull {
                        points: points.len(),
                    })?;
                (Compiled::Convex(Convex::Hull(hull)), body_pose)
            }
            ShapeDesc::TriMesh {
                vertices,
                triangles,
            } => {
                if triangles.is_empty() || vertices.len() < 3 {
                    return Err(GeometryError::BadTriangle {
                        index: 0,
                        reason: "the mesh has no triangles".into(),
                    });
                }
                check_triangles(vertices, triangles)?;
                let mesh = TriMesh::new(vertices.iter().map(to_glam).collect(), triangles.clone())
                    .map_err(|e| GeometryError::BadTriangle {
                        index: 0,
                        reason: format!("{e:?}"),
                    })?;
                (Compiled::TriMesh(mesh), body_pose)
            }
            ShapeDesc::HeightField(grid) => {
                let g = HeightGrid::new(
                    grid.nx,
                    grid.ny,
                    grid.dx,
                    grid.dy,
                    grid.origin,
                    grid.heights.clone(),
                )?;
                let (hf, hf_pose) = parry_heightfield(&g);
                (Compiled::HeightField(hf), body_pose * hf_pose)
            }
        };
        let sphere = match &compiled {
            Compiled::Convex(c) => match c {
                Convex::Cuboid(s) => s.compute_local_bounding_sphere(),
                Convex::Cylinder(s) => s.compute_local_bounding_sphere(),
                Convex::Rounded { core, radius } => {
                    let mut b = core.compute_local_bounding_sphere();
                    b.radius += radius;
                    b
                }
                Convex::Hull(s) => s.compute_local_bounding_sphere(),
            },
            Compiled::TriMesh(s) => s.compute_local_bounding_sphere(),
            Compiled::HeightField(s) => s.compute_local_bounding_sphere(),
        };
        let c = to_na(local_pose * sphere.center);
        Ok(CollisionShape {
            compiled,
            local_pose,
            sphere_center: c,
            sphere_radius: sphere.radius,
        })
    }

    /// World-space AABB at this pose of the parry shape.
    pub fn aabb(&self, shape_pose: &Pose) -> Aabb {
        match &self.compiled {
            Compiled::Convex(c) => c.aabb_at(shape_pose),
            Compiled::TriMesh(s) => s.compute_aabb(shape_pose),
            Compiled::HeightField(s) => s.compute_aabb(shape_pose),
        }
    }

    /// True for a shape that can only be static (on the world body).
    pub fn is_static_only(&self) -> bool {
        !matches!(self.compiled, Compiled::Convex(_))
    }
}

fn extent(points: &[Vector3<f64>]) -> f64 {
    let mut lo = Vector3::repeat(f64::INFINITY);
    let mut hi = Vector3::repeat(f64::NEG_INFINITY);
    for p in points {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    (hi - lo).amax()
}

fn hull_volume(h: &ConvexPolyhedron) -> f64 {
    h.mass_properties(1.0).mass()
}

/// Parry's heightfield for a grid, and the pose that puts it in world coordinates.
///
/// Parry samples heights on its local x-z plane, centred, y up, row index along z. The
/// pose rotates local y to world z and local z to world -y, so row `r` is grid row
/// `ny - 1 - r`.
pub fn parry_heightfield(g: &HeightGrid) -> (HeightField, Pose) {
    let (nx, ny) = (g.nx, g.ny);
    let mut data = vec![0.0; nx * ny];
    // Column-major: element (row, col) at row + col * nrows, nrows = ny.
    for col in 0..nx {
        for row in 0..ny {
            data[row + col * ny] = g.at(col, ny - 1 - row);
        }
    }
    let heights = parry3d_f64::utils::Array2::new(ny, nx, data);
    let size = g.size();
    let hf = HeightField::new(heights, Vector::new(size[0], 1.0, size[1]));
    let center = Vector::new(
        g.origin[0] + 0.5 * size[0],
        g.origin[1] + 0.5 * size[1],
        0.0,
    );
    let rot = Rotation::from_rotation_x(std::f64::consts::FRAC_PI_2);
    (hf, Pose::from_parts(center, rot))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn degenerate_shapes_are_rejected_with_what_is_wrong() {
        let id = Isometry3::identity();
        let e = CollisionShape::build(
            &ShapeDesc::Box {
                half_extents: Vector3::new(1.0, 0.0, 1.0),
            },
            &id,
        )
        .unwrap_err();
        assert!(e.to_string().contains("half extent along y = 0"), "{e}");
        assert!(CollisionShape::build(&ShapeDesc::Sphere { radius: -1.0 }, &id).is_err());
        assert!(
            CollisionShape::build(
                &ShapeDesc::Cylinder {
                    radius: 0.1,
                    length: f64::NAN
                },
                &id
            )
            .is_err()
        );
        // Four coplanar points: no volume.
        let flat = ShapeDesc::ConvexHull {
            points: vec![
                Vector3::new(0.0, 0.0, 0.0),
                Vector3::new(1.0, 0.0, 0.0),
                Vector3::new(0.0, 1.0, 0.0),
                Vector3::new(1.0, 1.0, 0.0),
            ],
        };
        let e = CollisionShape::build(&flat, &id).unwrap_err();
        assert!(
            matches!(e, GeometryError::DegenerateHull { points: 4 }),
            "{e}"
        );
        let tri = ShapeDesc::TriMesh {
            vertices: vec![Vector3::zeros(), Vector3::x(), Vector3::x() * 2.0],
            triangles: vec![[0, 1, 2]],
        };
        let e = CollisionShape::build(&tri, &id).unwrap_err();
        assert!(e.to_string().contains("zero area"), "{e}");
        let tri = ShapeDesc::TriMesh {
            vertices: vec![Vector3::zeros(), Vector3::x(), Vector3::y()],
            triangles: vec![[0, 1, 7]],
        };
        assert!(
            CollisionShape::build(&tri, &id)
                .unwrap_err()
                .to_string()
                .contains("index 7")
        );
    }

    #[test]
    fn heightfield_pose_puts_grid_samples_at_their_world_heights() {
        let mut h = Vec::new();
        for j in 0..4 {
            for i in 0..3 {
                h.push(0.1 * i as f64 + 0.01 * j as f64);
            }
        }
        let g = HeightGrid::new(3, 4, 1.0, 0.5, [2.0, -1.0], h).unwrap();
        let (hf, pose) = parry_heightfield(&g);
        // Every triangle vertex, in world coordinates, lies on a grid sample.
        for tri in hf.triangles() {
            for p in [tri.a, tri.b, tri.c] {
                let w = pose * p;
                let z = g.height_at(w.x, w.y);
                assert!((w.z - z).abs() < 1e-12, "{w:?} vs {z}");
            }
        }
    }

    #[test]
    fn pose_from_matches_nalgebra_rotation() {
        let r = nalgebra::Rotation3::from_euler_angles(0.3, -0.7, 1.9);
        let p = Vector3::new(1.0, 2.0, 3.0);
        let pose = pose_from(r.matrix(), &p);
        let x = Vector3::new(0.2, -0.4, 0.9);
        let a = to_na(pose * to_glam(&x));
        assert!((a - (r * x + p)).norm() < 1e-12);
    }
}
