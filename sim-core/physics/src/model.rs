//! The compiled machine, [`Model`]: immutable while stepping, flat arrays indexed by body,
//! degree of freedom, constraint row, hydraulic element and contact pair (MuJoCo's
//! `mjmodel.h`). It is built by the loader ([`crate::load`]) and read by every stage of
//! [`crate::step`]; nothing in it changes while stepping. Each subsystem's compiled part is
//! its own type from the floor below ([`crate::hydraulics::Circuit`],
//! [`crate::contact::ContactModel`]).

use nalgebra::{Isometry3, Matrix3, Vector3};
use std::path::PathBuf;

/// Tree and cut joint kinds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    Fixed,
    Revolute,
    Prismatic,
    Cylindrical,
    Universal,
    Spherical,
    Free,
    /// Only as a cut joint: a massless rigid rod between two marker origins.
    Distance,
}

impl JointKind {
    /// Position coordinates of a tree joint.
    pub fn nq(self) -> usize {
        match self {
            JointKind::Fixed | JointKind::Distance => 0,
            JointKind::Revolute | JointKind::Prismatic => 1,
            JointKind::Cylindrical | JointKind::Universal => 2,
            JointKind::Spherical => 4,
            JointKind::Free => 7,
        }
    }

    /// Velocity coordinates (degrees of freedom) of a tree joint.
    pub fn nv(self) -> usize {
        match self {
            JointKind::Fixed | JointKind::Distance => 0,
            JointKind::Revolute | JointKind::Prismatic => 1,
            JointKind::Cylindrical | JointKind::Universal => 2,
            JointKind::Spherical => 3,
            JointKind::Free => 6,
        }
    }

    /// Constraint equations this joint imposes when it is cut.
    pub fn cut_rows(self) -> usize {
        match self {
            JointKind::Fixed => 6,
            JointKind::Revolute | JointKind::Prismatic => 5,
            JointKind::Cylindrical | JointKind::Universal => 4,
            JointKind::Spherical => 3,
            JointKind::Distance => 1,
            JointKind::Free => 0,
        }
    }

    /// True where every coordinate is a plain scalar (angle or length), so springs,
    /// limits, servos and drivers can act on it.
    pub fn scalar_coordinates(self) -> bool {
        matches!(
            self,
            JointKind::Revolute
                | JointKind::Prismatic
                | JointKind::Cylindrical
                | JointKind::Universal
        )
    }

    pub fn name(self) -> &'static str {
        match self {
            JointKind::Fixed => "fixed",
            JointKind::Revolute => "revolute",
            JointKind::Prismatic => "prismatic",
            JointKind::Cylindrical => "cylindrical",
            JointKind::Universal => "universal",
            JointKind::Spherical => "spherical",
            JointKind::Free => "free",
            JointKind::Distance => "distance",
        }
    }

    pub const NAMES: &'static [&'static str] = &[
        "fixed",
        "revolute",
        "prismatic",
        "cylindrical",
        "universal",
        "spherical",
        "free",
        "distance",
    ];

    pub fn from_name(s: &str) -> Option<JointKind> {
        Some(match s {
            "fixed" => JointKind::Fixed,
            "revolute" => JointKind::Revolute,
            "prismatic" => JointKind::Prismatic,
            "cylindrical" => JointKind::Cylindrical,
            "universal" => JointKind::Universal,
            "spherical" => JointKind::Spherical,
            "free" => JointKind::Free,
            "distance" => JointKind::Distance,
            _ => return None,
        })
    }
}

/// A primitive or mesh shape for drawing or for contact.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    Box {
        half_extents: Vector3<f64>,
    },
    Sphere {
        radius: f64,
    },
    Cylinder {
        radius: f64,
        length: f64,
    },
    Capsule {
        radius: f64,
        length: f64,
    },
    Mesh {
        file: std::path::PathBuf,
        scale: Vector3<f64>,
    },
}

/// The integration scheme.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IntegratorKind {
    /// Velocity first, then positions with the new velocity. One dynamics evaluation a step.
    SemiImplicitEuler,
    /// Classical fourth-order Runge-Kutta. Four evaluations a step.
    RungeKutta4,
}

/// A tree joint as the solver uses it: the joint between a body and its parent.
#[derive(Debug, Clone)]
pub struct TreeJoint {
    pub name: String,
    pub kind: JointKind,
    /// Parent marker pose in the parent body frame.
    pub parent_frame: Isometry3<f64>,
    /// Inverse of the child marker pose in the child body frame.
    pub child_frame_inv: Isometry3<f64>,
    /// `parent_frame`'s rotation as a matrix.
    pub parent_rot: Matrix3<f64>,
    /// `child_frame_inv`'s rotation as a matrix.
    pub child_inv_rot: Matrix3<f64>,
    /// `parent_rot` and `child_inv_rot` are the identity (the common case): their products
    /// are skipped.
    pub parent_rot_identity: bool,
    pub child_rot_identity: bool,
    /// Unit axis in the parent marker frame.
    pub axis: Vector3<f64>,
    /// Second axis of a universal joint, in the parent marker frame at zero first angle.
    pub axis2: Vector3<f64>,
    /// First index into `q`.
    pub q_adr: usize,
    /// First index into `v` (and into the degrees of freedom).
    pub v_adr: usize,
}

/// A geometry attached to a body.
#[derive(Debug, Clone)]
pub struct Geometry {
    /// Unique among the body's geometries of its kind (collision or visual).
    pub name: String,
    pub shape: Shape,
    /// Pose in the body frame.
    pub pose: Isometry3<f64>,
    pub rgba: [f32; 4],
}

/// A rigid body. Body 0 is the world.
#[derive(Debug, Clone)]
pub struct Body {
    pub name: String,
    pub component: String,
    /// Parent body index; the world's parent is itself (0).
    pub parent: usize,
    pub mass: f64,
    /// Centre of mass in the body frame.
    pub com: Vector3<f64>,
    /// Inertia about the centre of mass, body axes.
    pub inertia: Matrix3<f64>,
    pub joint: TreeJoint,
    pub visuals: Vec<Geometry>,
    pub collisions: Vec<Geometry>,
}

/// A named frame on a body.
#[derive(Debug, Clone)]
pub struct Marker {
    pub name: String,
    pub body: usize,
    pub pose: Isometry3<f64>,
}

/// One degree of freedom: a column of the velocity transformation `R`.
#[derive(Debug, Clone, Copy)]
pub struct Dof {
    pub body: usize,
    /// The column is fixed in the child body (spherical, free rotation, universal's second
    /// axis) rather than in the parent; this decides its time derivative.
    pub child_fixed: bool,
}

/// Eq. (10) penalty parameters, resolved.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Penalty {
    pub alpha: f64,
    pub xi: f64,
    pub omega: f64,
}

/// A cut joint: the constraint equations that close a kinematic loop.
#[derive(Debug, Clone)]
pub struct LoopConstraint {
    pub name: String,
    pub kind: JointKind,
    pub body_a: usize,
    /// Marker frame on body a, in the body frame.
    pub frame_a: Isometry3<f64>,
    /// The marker frames' rotations as matrices.
    pub rot_a: Matrix3<f64>,
    pub rot_b: Matrix3<f64>,
    pub body_b: usize,
    pub frame_b: Isometry3<f64>,
    /// The deepest body on both bodies' paths to the world (0 = the world).
    pub common_ancestor: usize,
    /// Joint axis in the marker frames.
    pub axis: Vector3<f64>,
    /// Two unit vectors perpendicular to `axis`, in the marker frames.
    pub perp1: Vector3<f64>,
    pub perp2: Vector3<f64>,
    /// Second axis of a universal cut joint, in marker frame b.
    pub axis2: Vector3<f64>,
    /// Rod length of a distance constraint.
    pub length: f64,
    pub first_row: usize,
    pub rows: usize,
    pub penalty: Penalty,
}

/// A rheonomic driver `z - (z0 + speed t) = 0`.
#[derive(Debug, Clone)]
pub struct Driver {
    pub name: String,
    pub dof: usize,
    pub q_index: usize,
    pub start: f64,
    pub speed: f64,
    pub row: usize,
    pub penalty: Penalty,
}

/// Spring-damper on one scalar coordinate.
#[derive(Debug, Clone, Copy)]
pub struct JointSpring {
    pub dof: usize,
    pub q_index: usize,
    pub stiffness: f64,
    pub damping: f64,
    pub rest: f64,
}

/// Penalty stops on one scalar coordinate.
#[derive(Debug, Clone, Copy)]
pub struct JointLimit {
    pub dof: usize,
    pub q_index: usize,
    pub lower: f64,
    pub upper: f64,
    pub stiffness: f64,
    pub damping: f64,
}

/// Point-to-point spring-damper.
#[derive(Debug, Clone)]
pub struct SpringDamper {
    pub name: String,
    pub body_a: usize,
    pub point_a: Vector3<f64>,
    pub body_b: usize,
    pub point_b: Vector3<f64>,
    pub stiffness: f64,
    pub damping: f64,
    pub rest_length: f64,
}

/// Piecewise-linear factor over time; constant beyond the ends.
#[derive(Debug, Clone, PartialEq)]
pub struct Schedule {
    pub times: Vec<f64>,
    pub values: Vec<f64>,
}

impl Schedule {
    /// The factor at time `t`.
    pub fn at(&self, t: f64) -> f64 {
        let n = self.times.len();
        if n == 0 {
            return 1.0;
        }
        if t <= self.times[0] {
            return self.values[0];
        }
        if t >= self.times[n - 1] {
            return self.values[n - 1];
        }
        let i = self.times.partition_point(|&x| x <= t);
        let (t0, t1) = (self.times[i - 1], self.times[i]);
        let (v0, v1) = (self.values[i - 1], self.values[i]);
        v0 + (v1 - v0) * (t - t0) / (t1 - t0)
    }
}

/// A force or torque at a marker.
#[derive(Debug, Clone)]
pub struct Load {
    pub name: String,
    pub body: usize,
    /// Marker frame in the body frame.
    pub frame: Isometry3<f64>,
    pub torque: bool,
    pub value: Vector3<f64>,
    pub local: bool,
    pub schedule: Option<Schedule>,
}

/// Velocity servo on one scalar coordinate.
#[derive(Debug, Clone)]
pub struct Servo {
    pub name: String,
    pub dof: usize,
    pub channel: usize,
    pub max_speed: f64,
    pub gain: f64,
    pub max_effort: f64,
}

/// A variant group and the choice made.
#[derive(Debug, Clone)]
pub struct Slot {
    pub name: String,
    pub variants: Vec<String>,
    pub default: String,
    pub chosen: String,
}

/// The compiled machine: immutable while stepping, flat arrays indexed by body, degree of
/// freedom and constraint row.
#[derive(Debug, Clone)]
pub struct Model {
    pub name: String,
    /// Where it was loaded from.
    pub source: PathBuf,
    pub timestep: f64,
    pub integrator: IntegratorKind,
    pub projection: bool,
    pub projection_tolerance: f64,
    pub projection_iterations: usize,
    pub gravity: Vector3<f64>,
    /// Bodies in topological order (every parent before its children); 0 is the world.
    pub bodies: Vec<Body>,
    pub dofs: Vec<Dof>,
    pub markers: Vec<Marker>,
    pub loops: Vec<LoopConstraint>,
    pub drivers: Vec<Driver>,
    pub joint_springs: Vec<JointSpring>,
    pub joint_limits: Vec<JointLimit>,
    pub spring_dampers: Vec<SpringDamper>,
    pub loads: Vec<Load>,
    pub servos: Vec<Servo>,
    pub slots: Vec<Slot>,
    /// Initial joint positions.
    pub q0: Vec<f64>,
    /// Initial joint velocities.
    pub v0: Vec<f64>,
    pub nq: usize,
    pub nv: usize,
    /// Constraint rows: loop closure rows then driver rows.
    pub nc: usize,
    pub row_penalty: Vec<Penalty>,
    /// Each constraint row's effective mass at `q0`, `1 / (Φz M⁻¹ Φzᵀ)_rr` (kg, or kg·m² for
    /// an angle row): the `m_r` of the derived default α (`α_r = κ m_r`).
    pub row_effective_mass: Vec<f64>,
    /// The hydraulic circuit (empty without `<hydraulics>`).
    pub hydraulics: crate::hydraulics::Circuit,
    /// Contact pairs, terrain, tires and soil (empty without `<contact>` and friends).
    pub contact: crate::contact::ContactModel,
}

impl Model {
    /// Number of bodies, the world excluded.
    pub fn body_count(&self) -> usize {
        self.bodies.len() - 1
    }

    /// Degrees of freedom of the mechanism: tree coordinates minus independent loop-closure
    /// equations, as counted at the initial configuration.
    pub fn body_index(&self, name: &str) -> Option<usize> {
        self.bodies.iter().position(|b| b.name == name)
    }

    /// Index of the tree joint (the body it moves) by joint name.
    pub fn joint_body(&self, name: &str) -> Option<usize> {
        self.bodies.iter().position(|b| b.joint.name == name)
    }

    /// Index of a marker by `body.marker` name.
    pub fn marker_index(&self, body: &str, marker: &str) -> Option<usize> {
        let b = self.body_index(body)?;
        self.markers
            .iter()
            .position(|m| m.body == b && m.name == marker)
    }
}

// One release of compatibility with the single `sim-core` crate: the loader's names at their
// old paths (`sim_core::model::{Loader, LoadError, …}`). Only re-exports, for users outside
// this crate: nothing in this file or below it uses them.
#[doc(hidden)]
pub use crate::load::{ErrorKind, LoadError, Loader, Location, compile, parse, spec, xml};
