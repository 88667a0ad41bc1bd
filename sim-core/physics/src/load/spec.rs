//! The validated description: what the XML files say, merged over the machine's
//! components and the chosen variants, with names still as names. [`super::compile`]
//! resolves the names into the flat, indexed [`super::Model`].

use super::error::{ErrorKind, LoadError, Location};
pub use crate::model::{IntegratorKind, JointKind, Shape};
use nalgebra::{Isometry3, Matrix3, Vector3};

/// Where a spec item was written, for errors found after parsing.
#[derive(Debug, Clone, PartialEq)]
pub struct Source {
    pub location: Location,
    pub element: String,
}

impl Source {
    /// An error about this item.
    pub fn error(&self, kind: ErrorKind) -> LoadError {
        LoadError {
            location: self.location.clone(),
            element: self.element.clone(),
            kind,
        }
    }

    /// Where this item is, in `file:line:column` form.
    pub fn at(&self) -> String {
        format!(
            "{}:{}:{}",
            self.location.file.display(),
            self.location.line,
            self.location.column
        )
    }
}

/// A named frame on a body (or on the world).
#[derive(Debug, Clone)]
pub struct MarkerSpec {
    pub name: String,
    /// Pose relative to the body frame.
    pub pose: Isometry3<f64>,
    pub source: Source,
}

/// A shape placed on a body.
#[derive(Debug, Clone)]
pub struct GeometrySpec {
    /// `name` attribute; geometries without one are named after their body.
    pub name: Option<String>,
    pub shape: Shape,
    pub pose: Isometry3<f64>,
    pub rgba: [f32; 4],
    pub source: Source,
}

/// A rigid body.
#[derive(Debug, Clone)]
pub struct BodySpec {
    pub name: String,
    /// The component (slot) it came from; `machine` for bodies written in machine.xml.
    pub component: String,
    pub mass: f64,
    /// Centre of mass in the body frame.
    pub com: Vector3<f64>,
    /// Inertia tensor about the centre of mass, body axes.
    pub inertia: Matrix3<f64>,
    pub markers: Vec<MarkerSpec>,
    pub visuals: Vec<GeometrySpec>,
    pub collisions: Vec<GeometrySpec>,
    pub source: Source,
}

/// Penalty parameters of excavator eq. (10) for one constraint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PenaltySpec {
    /// α; `None` takes the solver default.
    pub alpha: Option<f64>,
    /// ξ, damping ratio of the constraint's error dynamics.
    pub xi: Option<f64>,
    /// Ω, natural frequency of the constraint's error dynamics, rad/s.
    pub omega: Option<f64>,
}

/// One-sided penalty stops on a scalar joint coordinate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LimitSpec {
    pub lower: f64,
    pub upper: f64,
    pub stiffness: f64,
    pub damping: f64,
}

/// A spring-damper on a scalar joint coordinate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointSpringSpec {
    pub stiffness: f64,
    pub damping: f64,
    pub rest: f64,
}

/// A joint between two markers: a tree joint, or a cut joint closing a loop.
#[derive(Debug, Clone)]
pub struct JointSpec {
    pub name: String,
    pub kind: JointKind,
    /// `body.marker`, or `world` / `world.marker`.
    pub parent: String,
    pub child: String,
    /// Unit axis in the parent marker frame.
    pub axis: Vector3<f64>,
    /// Second unit axis (universal joints), in the parent marker frame at zero angle.
    pub axis2: Vector3<f64>,
    pub q0: Vec<f64>,
    pub v0: Vec<f64>,
    pub cut: bool,
    pub penalty: PenaltySpec,
    /// Rod length for a distance cut joint; `None` takes the initial distance.
    pub length: Option<f64>,
    /// One per scalar coordinate; `None` where not given.
    pub limits: Vec<Option<LimitSpec>>,
    pub springs: Vec<Option<JointSpringSpec>>,
    pub source: Source,
}

/// A point-to-point spring-damper between two markers.
#[derive(Debug, Clone)]
pub struct SpringDamperSpec {
    pub name: String,
    pub a: String,
    pub b: String,
    pub stiffness: f64,
    pub damping: f64,
    /// `None`: the distance in the initial configuration.
    pub rest_length: Option<f64>,
    pub source: Source,
}

/// A piecewise-linear factor over time.
#[derive(Debug, Clone, PartialEq)]
pub struct ScheduleSpec {
    pub times: Vec<f64>,
    pub values: Vec<f64>,
}

/// A force or torque applied at a marker.
#[derive(Debug, Clone)]
pub struct LoadSpec {
    pub name: String,
    pub marker: String,
    pub torque: bool,
    pub value: Vector3<f64>,
    /// Vector given in the marker's frame (moves with the body) instead of world axes.
    pub local: bool,
    pub schedule: Option<ScheduleSpec>,
    pub source: Source,
}

/// A velocity servo on one scalar joint coordinate, driven by a command channel.
#[derive(Debug, Clone)]
pub struct ServoSpec {
    pub name: String,
    pub joint: String,
    /// Which coordinate of the joint (0 for single-DOF joints).
    pub coordinate: usize,
    pub channel: usize,
    /// Speed at full command, rad/s or m/s.
    pub max_speed: f64,
    /// Torque or force per unit speed error.
    pub gain: f64,
    /// Torque or force magnitude limit.
    pub max_effort: f64,
    pub source: Source,
}

/// A rheonomic driving constraint `z - (z0 + speed t) = 0` on one scalar coordinate.
#[derive(Debug, Clone)]
pub struct DriverSpec {
    pub name: String,
    pub joint: String,
    pub coordinate: usize,
    pub speed: f64,
    pub penalty: PenaltySpec,
    pub source: Source,
}

/// Solver settings.
#[derive(Debug, Clone, PartialEq)]
pub struct SolverSpec {
    pub timestep: f64,
    pub integrator: IntegratorKind,
    /// Mass-orthogonal projection of positions and velocities onto the loop constraints after
    /// each step (reusing the factorization of eq. 10's leading matrix).
    pub projection: bool,
    pub projection_tolerance: f64,
    pub projection_iterations: usize,
    pub penalty: PenaltySpec,
}

impl Default for SolverSpec {
    fn default() -> Self {
        SolverSpec {
            timestep: 1e-3,
            integrator: IntegratorKind::SemiImplicitEuler,
            projection: true,
            projection_tolerance: 1e-7,
            projection_iterations: 3,
            penalty: PenaltySpec {
                alpha: None,
                xi: None,
                omega: None,
            },
        }
    }
}

/// A variant group as the machine declares it.
#[derive(Debug, Clone)]
pub struct SlotSpec {
    pub name: String,
    pub variants: Vec<(String, std::path::PathBuf)>,
    pub default: String,
    pub chosen: String,
    pub source: Source,
}

/// Everything the files say, merged.
#[derive(Debug, Clone)]
pub struct MachineSpec {
    pub name: String,
    pub root_dir: std::path::PathBuf,
    pub solver: SolverSpec,
    pub gravity: Vector3<f64>,
    pub world_markers: Vec<MarkerSpec>,
    pub bodies: Vec<BodySpec>,
    pub joints: Vec<JointSpec>,
    pub spring_dampers: Vec<SpringDamperSpec>,
    pub loads: Vec<LoadSpec>,
    pub servos: Vec<ServoSpec>,
    pub drivers: Vec<DriverSpec>,
    pub slots: Vec<SlotSpec>,
    pub hydraulics: HydraulicsSpec,
    /// Shapes fixed in the world (`<visual>` and `<collision>` of the environment).
    pub world_visuals: Vec<GeometrySpec>,
    pub world_collisions: Vec<GeometrySpec>,
    pub contact: ContactSpec,
}

/// A hydraulic element as written, parameters checked, names not yet resolved.
#[derive(Debug, Clone, PartialEq)]
pub enum HydraulicKind {
    /// `<volume>` or `<hose>`.
    Volume(crate::hydraulics::Volume),
    /// `<tank>` at a pressure, Pa.
    Tank(f64),
    /// `<signal>`: an LS signal line.
    Signal,
    Valve(Box<crate::hydraulics::valve::Params>),
    Orifice(crate::hydraulics::restrictor::Orifice),
    Relief(crate::hydraulics::relief::Params),
    Check(crate::hydraulics::check::Params),
    Counterbalance(crate::hydraulics::counterbalance::Params),
    Pump(crate::hydraulics::pump::Params),
    Engine(crate::hydraulics::engine::Params),
    Cylinder {
        /// Marker references of the barrel pin and the rod eye.
        a: String,
        b: String,
        params: crate::hydraulics::cylinder::Params,
    },
    Motor {
        joint: String,
        coordinate: usize,
        params: crate::hydraulics::motor::Params,
    },
}

/// What a port carries; only ports of one kind may be connected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PortKind {
    /// Hydraulic oil.
    Oil,
    /// A load-sensing pressure signal.
    Signal,
    /// A rotating shaft (engine to pump).
    Shaft,
}

impl PortKind {
    pub fn name(self) -> &'static str {
        match self {
            PortKind::Oil => "oil",
            PortKind::Signal => "signal",
            PortKind::Shaft => "shaft",
        }
    }
}

impl HydraulicKind {
    /// The XML element name.
    pub fn element(&self) -> &'static str {
        match self {
            HydraulicKind::Volume(_) => "volume",
            HydraulicKind::Tank(_) => "tank",
            HydraulicKind::Signal => "signal",
            HydraulicKind::Valve(_) => "valve",
            HydraulicKind::Orifice(_) => "orifice",
            HydraulicKind::Relief(_) => "relief",
            HydraulicKind::Check(_) => "check",
            HydraulicKind::Counterbalance(_) => "counterbalance",
            HydraulicKind::Pump(_) => "pump",
            HydraulicKind::Engine(_) => "engine",
            HydraulicKind::Cylinder { .. } => "cylinder",
            HydraulicKind::Motor { .. } => "motor",
        }
    }

    /// Node elements (volumes, hoses, tanks, signal lines, the engine's shaft) are
    /// connected by their bare name, any number of times; this is what they join.
    pub fn node_kind(&self) -> Option<PortKind> {
        match self {
            HydraulicKind::Volume(_) | HydraulicKind::Tank(_) => Some(PortKind::Oil),
            HydraulicKind::Signal => Some(PortKind::Signal),
            HydraulicKind::Engine(_) => Some(PortKind::Shaft),
            _ => None,
        }
    }

    /// The ports of a component element, each to be connected exactly once.
    pub fn ports(&self) -> Vec<(&'static str, PortKind)> {
        use crate::hydraulics::pump::{Control, Drive};
        use PortKind::*;
        match self {
            HydraulicKind::Valve(v) => {
                let mut p = vec![("P", Oil), ("T", Oil), ("A", Oil), ("B", Oil)];
                if v.load_sensing {
                    p.push(("LS", Signal));
                }
                p
            }
            HydraulicKind::Orifice(_) | HydraulicKind::Relief(_) | HydraulicKind::Check(_) => {
                vec![("in", Oil), ("out", Oil)]
            }
            HydraulicKind::Counterbalance(_) => vec![("load", Oil), ("valve", Oil), ("pilot", Oil)],
            HydraulicKind::Pump(p) => {
                let mut v = vec![("in", Oil), ("out", Oil)];
                if let Control::LoadSensing { .. } = p.control {
                    v.push(("LS", Signal));
                }
                if let Drive::Engine { .. } = p.drive {
                    v.push(("shaft", Shaft));
                }
                v
            }
            HydraulicKind::Cylinder { .. } | HydraulicKind::Motor { .. } => {
                vec![("A", Oil), ("B", Oil)]
            }
            _ => Vec::new(),
        }
    }
}

/// A hydraulic element with its name and where it was written.
#[derive(Debug, Clone, PartialEq)]
pub struct HydraulicElementSpec {
    pub name: String,
    pub kind: HydraulicKind,
    pub source: Source,
}

/// `<connect from to>`: `element.port` or a node element's name at both ends.
#[derive(Debug, Clone, PartialEq)]
pub struct ConnectSpec {
    pub from: String,
    pub to: String,
    pub source: Source,
}

/// Every `<hydraulics>` block of the machine's files, merged.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct HydraulicsSpec {
    pub fluid: Option<(crate::hydraulics::Fluid, Source)>,
    pub elements: Vec<HydraulicElementSpec>,
    pub connects: Vec<ConnectSpec>,
    /// The first `<hydraulics>` element.
    pub source: Option<Source>,
}

/// A `<material>` of `<contact>`.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactMaterialSpec {
    pub name: String,
    pub material: crate::contact::Material,
    pub source: Source,
}

/// A `<pair>` of `<contact>`: every geometry of `a` against every geometry of `b`.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactPairSpec {
    pub name: String,
    /// References: `body`, `body.geometry`, `world`, `world.geometry`.
    pub a: Vec<String>,
    pub b: Vec<String>,
    pub material: String,
    pub counter: Option<String>,
    pub source: Source,
}

/// A `<terrain>`: the ground heightfield (a world collision shape and the tires' ground).
#[derive(Debug, Clone, PartialEq)]
pub struct TerrainSpec {
    pub name: String,
    pub grid: crate::terrain::heightfield::HeightGrid,
    pub source: Source,
}

/// A `<soil>`: the diggable bed and its parameters, and the hopper that receives material.
#[derive(Debug, Clone, PartialEq)]
pub struct SoilSpec {
    pub params: crate::terrain::soil::SoilParams,
    pub max_depth: f64,
    pub engage_speed: Option<f64>,
    /// Thickness of the bucket's cutting edge with teeth, m.
    pub lip_thickness: Option<f64>,
    pub bed: crate::terrain::heightfield::HeightGrid,
    pub hopper: Option<crate::terrain::bucket::Hopper>,
    pub source: Source,
}

/// A `<bucket>`: the soil stage's view of a body. Vectors in the body frame.
#[derive(Debug, Clone, PartialEq)]
pub struct BucketToolSpec {
    pub body: String,
    pub edge_a: Vector3<f64>,
    pub edge_b: Vector3<f64>,
    pub blade: Vector3<f64>,
    pub mouth: Vector3<f64>,
    pub heaped_capacity: f64,
    pub payload_com: Vector3<f64>,
    pub dump_angle: f64,
    pub release_time: f64,
    pub source: Source,
}

/// A `<tire>` on a wheel body.
#[derive(Debug, Clone, PartialEq)]
pub struct TireXmlSpec {
    pub body: String,
    /// The tire with `body` still unresolved (0).
    pub tire: crate::terrain::tire::TireSpec,
    pub source: Source,
}

/// Every `<contact>`, `<terrain>`, `<soil>`, `<bucket>` and `<tire>` of the machine's files.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ContactSpec {
    pub release_gap: Option<(f64, Source)>,
    pub materials: Vec<ContactMaterialSpec>,
    pub pairs: Vec<ContactPairSpec>,
    pub terrain: Option<TerrainSpec>,
    pub soil: Option<SoilSpec>,
    pub bucket: Option<BucketToolSpec>,
    pub tires: Vec<TireXmlSpec>,
}
