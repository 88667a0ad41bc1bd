//! ISO 6015 tool forces of an excavator, calculated from its model: (Model, pressure) =>
//! bucket digging force and arm crowd force at the poses where they are largest.
//!
//! ISO 6015:2006 (*Earth-moving machinery — Hydraulic excavators and backhoe loaders —
//! Methods of determining tool forces*, its calculation method; SAE J1179, which it
//! superseded, words it the same way):
//! - the **bucket cylinder tool force** (bucket digging force) acts at the bucket lip,
//!   tangent to the arc the lip describes about the bucket pivot, with the bucket at the
//!   pose that gives the largest output moment from the bucket cylinder and its linkage;
//! - the **arm cylinder tool force** (arm crowd force) acts at the bucket lip, tangent to
//!   the arc the lip describes about the arm pivot, with the arm at the pose that gives the
//!   largest output moment from the arm cylinder and the bucket as for the bucket force;
//! - the cylinder pushes with the maximum relief circuit pressure on its piston area;
//!   weights and friction are left out.
//!
//! By virtual work a cylinder force `F` turning its joint by `dθ` while its length changes
//! by `dL` gives the lip, at radius `R` from the joint, the tangential force
//! `F_t = F |dL/dθ| / R`. `dL/dθ` is the linkage ratio (m/rad); for the bucket it comes
//! from the closed four-bar (arm, rocker, connector, bucket), so each pose is assembled by
//! the model's own loop projection and the ratio taken by finite differences between
//! neighbouring poses. A linkage without a toggle point keeps the ratio of one sign and
//! bounded over the joint's range; [`ToolForce::curve`] lists it pose by pose.
//!
//! The poses swept are those inside the joint's limits; the force is the largest of those
//! where the cylinder is inside its stroke (where an end stop acts, the stop carries the
//! load, not the relief pressure).

use sim_physics::data::Data;
use sim_physics::model::Model;

/// The names an excavator's tool forces are computed from (those of `models/excavator`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Names {
    /// The bucket's joint on the arm (its pivot is the joint's origin).
    pub bucket_joint: &'static str,
    /// The cylinder that curls the bucket.
    pub bucket_cylinder: &'static str,
    /// The arm's joint on the boom.
    pub arm_joint: &'static str,
    /// The cylinder that crowds the arm.
    pub arm_cylinder: &'static str,
    /// The bucket lip: `(body, marker)`.
    pub lip: (&'static str, &'static str),
}

/// The names of `models/excavator`.
pub const EXCAVATOR: Names = Names {
    bucket_joint: "bucket_pin",
    bucket_cylinder: "bucket_cyl",
    arm_joint: "arm_pin",
    arm_cylinder: "arm_cyl",
    lip: ("bucket", "cutting_edge"),
};

/// One pose of a sweep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// The joint's angle, rad.
    pub angle: f64,
    /// The cylinder's stroke there, m.
    pub stroke: f64,
    /// Linkage ratio `dL/dθ`, m/rad (the cylinder's length change per joint turn).
    pub ratio: f64,
    /// Lip radius about the joint, m.
    pub radius: f64,
    /// Tangential force at the lip with the cylinder's piston side at the pressure, N.
    pub force: f64,
    /// The stroke is inside the cylinder's `stroke_min..=stroke_max` (outside, an end stop
    /// carries the load).
    pub in_stroke: bool,
}

/// A tool force: the largest over the sweep, the pose it is at, and the sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct ToolForce {
    /// N.
    pub force: f64,
    /// Where it is largest.
    pub pose: Pose,
    /// Cylinder force on the piston area at the pressure, N.
    pub cylinder_force: f64,
    /// The joint's limits, rad.
    pub limits: (f64, f64),
    /// The angles swept where the linkage closed (the whole of `limits` unless the
    /// linkage has a dead point inside them), rad.
    pub closed: (f64, f64),
    /// The cylinder's `(stroke_min, stroke_max)`, m.
    pub stroke_limits: (f64, f64),
    /// Every pose swept, in increasing angle; the force is the largest of those
    /// [`Pose::in_stroke`].
    pub curve: Vec<Pose>,
}

/// Both ISO 6015 tool forces of an excavator.
#[derive(Debug, Clone, PartialEq)]
pub struct Iso6015 {
    /// Pressure on the piston areas, Pa.
    pub pressure: f64,
    /// Bucket digging force (bucket cylinder tool force).
    pub bucket: ToolForce,
    /// Arm crowd force (arm cylinder tool force).
    pub arm: ToolForce,
}

/// Why the tool forces cannot be computed.
#[derive(Debug, Clone, PartialEq)]
pub enum Iso6015Error {
    MissingJoint(String),
    MissingCylinder(String),
    MissingMarker(String),
    /// No relief valve on a pump's outlet (pass the pressure instead).
    NoMainRelief,
    /// The joint has no limits (the sweep needs a range).
    NoLimits(String),
    /// Fewer than three poses inside both the joint's limits and the cylinder's stroke.
    NoRange(String),
    /// The loop could not be closed at a pose.
    Assembly {
        joint: String,
        angle: f64,
    },
}

impl std::fmt::Display for Iso6015Error {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Iso6015Error::MissingJoint(j) => write!(f, "ISO 6015: the model has no joint '{j}'"),
            Iso6015Error::MissingCylinder(c) => {
                write!(f, "ISO 6015: the model has no cylinder '{c}'")
            }
            Iso6015Error::MissingMarker(m) => write!(f, "ISO 6015: the model has no marker '{m}'"),
            Iso6015Error::NoMainRelief => write!(
                f,
                "ISO 6015: no relief valve on a pump's outlet gives the relief pressure"
            ),
            Iso6015Error::NoLimits(j) => write!(f, "ISO 6015: joint '{j}' has no limits"),
            Iso6015Error::NoRange(j) => write!(
                f,
                "ISO 6015: joint '{j}' has no range inside both its limits and its cylinder's stroke"
            ),
            Iso6015Error::Assembly { joint, angle } => write!(
                f,
                "ISO 6015: the linkage does not close with joint '{joint}' at {angle:.4} rad"
            ),
        }
    }
}

impl std::error::Error for Iso6015Error {}

/// The setting of the relief valve on a pump's outlet (the maximum relief circuit pressure
/// of ISO 6015), Pa; the highest if there are several.
pub fn main_relief_pressure(model: &Model) -> Option<f64> {
    let c = &model.hydraulics;
    c.links
        .iter()
        .filter_map(|l| match l.law {
            sim_physics::hydraulics::LinkLaw::Relief(r)
                if c.pumps.iter().any(|p| p.outlet == l.a) =>
            {
                Some(r.setting)
            }
            _ => None,
        })
        .reduce(f64::max)
}

/// Both tool forces of `models/excavator` (or a model with its names) at its main relief
/// pressure.
pub fn excavator(model: &Model) -> Result<Iso6015, Iso6015Error> {
    let p = main_relief_pressure(model).ok_or(Iso6015Error::NoMainRelief)?;
    tool_forces(model, &EXCAVATOR, p)
}

/// Angular step of the sweeps, rad.
const STEP: f64 = 0.01;

struct Joint {
    q: usize,
    lower: f64,
    upper: f64,
}

fn joint(model: &Model, name: &str) -> Result<Joint, Iso6015Error> {
    let b = model
        .joint_body(name)
        .ok_or_else(|| Iso6015Error::MissingJoint(name.into()))?;
    let j = &model.bodies[b].joint;
    let l = model
        .joint_limits
        .iter()
        .find(|l| l.dof == j.v_adr)
        .ok_or_else(|| Iso6015Error::NoLimits(name.into()))?;
    Ok(Joint {
        q: j.q_adr,
        lower: l.lower,
        upper: l.upper,
    })
}

fn cylinder(model: &Model, name: &str) -> Result<usize, Iso6015Error> {
    model
        .hydraulics
        .cylinders
        .iter()
        .position(|c| c.name == name)
        .ok_or_else(|| Iso6015Error::MissingCylinder(name.into()))
}

fn marker(model: &Model, body: &str, name: &str) -> Result<usize, Iso6015Error> {
    model
        .marker_index(body, name)
        .ok_or_else(|| Iso6015Error::MissingMarker(format!("{body}.{name}")))
}

/// The coordinates that close the loops with `fixed` (a `q` index) held: the one-coordinate
/// joints on each loop's two paths up to their common ancestor.
fn loop_coordinates(model: &Model, fixed: usize) -> Vec<usize> {
    let mut out = Vec::new();
    for l in &model.loops {
        for start in [l.body_a, l.body_b] {
            let mut b = start;
            while b != l.common_ancestor && b != 0 {
                let j = &model.bodies[b].joint;
                if j.kind.nq() == 1 && j.q_adr != fixed && !out.contains(&j.q_adr) {
                    out.push(j.q_adr);
                }
                b = model.bodies[b].parent;
            }
        }
    }
    out
}

/// The loops' point mismatches (cut frame b's origin minus cut frame a's), stacked.
fn mismatch(model: &Model, data: &Data, out: &mut Vec<f64>) {
    out.clear();
    for l in &model.loops {
        let pa = data.body_pos[l.body_a] + data.body_rot[l.body_a] * l.frame_a.translation.vector;
        let pb = data.body_pos[l.body_b] + data.body_rot[l.body_b] * l.frame_b.translation.vector;
        out.extend((pb - pa).iter());
    }
}

/// Sets `q`, closes the loops (Gauss-Newton on the loop coordinates `free`, the swept joint
/// held) and leaves the kinematics and strokes fresh. `false` if they do not close.
fn assemble(model: &Model, data: &mut Data, q: &[f64], free: &[usize]) -> bool {
    let v = vec![0.0; model.nv];
    let mut q = q.to_vec();
    data.set_state(model, &q, &v);
    if model.loops.is_empty() {
        return true;
    }
    let (mut r, mut r1) = (Vec::new(), Vec::new());
    let n = free.len();
    for _ in 0..40 {
        mismatch(model, data, &mut r);
        if r.iter().all(|x| x.abs() <= 1e-10) {
            return true;
        }
        let m = r.len();
        let mut jac = nalgebra::DMatrix::<f64>::zeros(m, n);
        let h = 1e-7;
        for (c, &i) in free.iter().enumerate() {
            q[i] += h;
            data.set_state(model, &q, &v);
            mismatch(model, data, &mut r1);
            q[i] -= h;
            for k in 0..m {
                jac[(k, c)] = (r1[k] - r[k]) / h;
            }
        }
        let rhs = nalgebra::DVector::from_column_slice(&r);
        let Ok(dz) = jac.svd(true, true).solve(&rhs, 1e-9) else {
            return false;
        };
        let step = dz.amax();
        // A Newton step that large means the loop has no nearby solution.
        if !step.is_finite() || step > 0.5 {
            return false;
        }
        for (c, &i) in free.iter().enumerate() {
            q[i] -= dz[c];
        }
        data.set_state(model, &q, &v);
    }
    mismatch(model, data, &mut r);
    r.iter().all(|x| x.abs() <= 1e-8)
}

/// A world point of a marker.
fn point(model: &Model, data: &Data, m: usize) -> nalgebra::Vector3<f64> {
    data.marker_position(model, m)
}

/// The lip radius about a joint: distance from the joint's origin (the parent frame's
/// point) to the lip.
fn radius(model: &Model, data: &Data, body: usize, lip: usize) -> f64 {
    let j = &model.bodies[body].joint;
    let parent = model.bodies[body].parent;
    let origin = data.body_pos[parent] + data.body_rot[parent] * j.parent_frame.translation.vector;
    (point(model, data, lip) - origin).norm()
}

/// Sweeps joint `jn` over its limits from `q_start` (outwards in both directions, each
/// pose assembled from its neighbour), keeping the poses inside the cylinder's stroke.
fn sweep(
    model: &Model,
    data: &mut Data,
    q_start: &[f64],
    jn: &str,
    cyl: usize,
    lip: usize,
    pressure: f64,
) -> Result<(ToolForce, Vec<f64>), Iso6015Error> {
    let j = joint(model, jn)?;
    let body = model
        .joint_body(jn)
        .ok_or(Iso6015Error::MissingJoint(jn.into()))?;
    let params = &model.hydraulics.cylinders[cyl].params;
    let free = loop_coordinates(model, j.q);
    // (angle, stroke, radius, q)
    let mut raw: Vec<(f64, f64, f64, Vec<f64>)> = Vec::new();
    let mut closed = (f64::INFINITY, f64::NEG_INFINITY);
    for dir in [-1.0, 1.0] {
        let mut q = q_start.to_vec();
        let mut a = q[j.q].clamp(j.lower, j.upper);
        let mut first = true;
        loop {
            q[j.q] = a;
            if !assemble(model, data, &q, &free) {
                if first {
                    return Err(Iso6015Error::Assembly {
                        joint: jn.into(),
                        angle: a,
                    });
                }
                // The linkage ends here (a dead point or beyond it).
                break;
            }
            q.copy_from_slice(data.q());
            let measured = q[j.q];
            closed = (closed.0.min(measured), closed.1.max(measured));
            if dir < 0.0 || !first {
                raw.push((
                    measured,
                    data.hydraulics.stroke[cyl],
                    radius(model, data, body, lip),
                    q.clone(),
                ));
            }
            first = false;
            let next = measured + dir * STEP;
            if next < j.lower - 1e-12 || next > j.upper + 1e-12 {
                break;
            }
            a = next;
        }
    }
    raw.sort_by(|x, y| x.0.total_cmp(&y.0));
    raw.dedup_by(|x, y| (x.0 - y.0).abs() < 1e-9);
    let area = params.area_a();
    let cylinder_force = pressure * area;
    let mut curve = Vec::new();
    for k in 1..raw.len().saturating_sub(1) {
        let (a0, s0) = (raw[k - 1].0, raw[k - 1].1);
        let (a, s, r) = (raw[k].0, raw[k].1, raw[k].2);
        let (a1, s1) = (raw[k + 1].0, raw[k + 1].1);
        let ratio = (s1 - s0) / (a1 - a0);
        curve.push(Pose {
            angle: a,
            stroke: s,
            ratio,
            radius: r,
            force: cylinder_force * ratio.abs() / r,
            in_stroke: (params.stroke_min..=params.stroke_max).contains(&s),
        });
    }
    if curve.iter().filter(|p| p.in_stroke).count() < 3 {
        return Err(Iso6015Error::NoRange(jn.into()));
    }
    let pose = *curve
        .iter()
        .filter(|p| p.in_stroke)
        .max_by(|x, y| x.force.total_cmp(&y.force))
        .unwrap_or(&curve[0]);
    let q_max = raw
        .iter()
        .find(|x| x.0 == pose.angle)
        .map(|x| x.3.clone())
        .unwrap_or_else(|| q_start.to_vec());
    Ok((
        ToolForce {
            force: pose.force,
            pose,
            cylinder_force,
            limits: (j.lower, j.upper),
            closed,
            stroke_limits: (params.stroke_min, params.stroke_max),
            curve,
        },
        q_max,
    ))
}

/// Both tool forces at `pressure` (Pa) on the piston areas.
pub fn tool_forces(model: &Model, names: &Names, pressure: f64) -> Result<Iso6015, Iso6015Error> {
    let bucket_cyl = cylinder(model, names.bucket_cylinder)?;
    let arm_cyl = cylinder(model, names.arm_cylinder)?;
    let lip = marker(model, names.lip.0, names.lip.1)?;
    let mut data = Data::new(model);
    let q0 = data.q().to_vec();
    let (bucket, q) = sweep(
        model,
        &mut data,
        &q0,
        names.bucket_joint,
        bucket_cyl,
        lip,
        pressure,
    )?;
    // The arm with the bucket at its digging pose.
    let (arm, _) = sweep(
        model,
        &mut data,
        &q,
        names.arm_joint,
        arm_cyl,
        lip,
        pressure,
    )?;
    Ok(Iso6015 {
        pressure,
        bucket,
        arm,
    })
}

#[cfg(test)]
mod tests {
    //! References: the class range of a 20-t excavator's ISO 6015 forces, bucket
    //! 130-150 kN and arm 90-110 kN (spec sheets of the class; the Cat 320 with the
    //! 5.7 m reach boom and the R2.9 stick this model's boom and arm copy: bucket digging
    //! force (ISO) 31 586 lbf = 140.5 kN, stick digging force (ISO) 23 987 lbf = 106.7 kN,
    //! Caterpillar 320 specifications, stowerscat.com/new-equipment/machines/
    //! medium-excavators/cat-320-hydraulic-excavator). See models/excavator/README.md.
    use super::*;

    fn excavator_model(variants: &[(&str, &str)]) -> Model {
        let mut l = sim_physics::load::Loader::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../models/excavator"
        ));
        for (s, v) in variants {
            l = l.variant(s, v);
        }
        l.load().unwrap()
    }

    const BUCKET_CLASS: (f64, f64) = (130e3, 150e3);
    const ARM_CLASS: (f64, f64) = (90e3, 110e3);

    /// A linkage ratio with no toggle point: one sign over the whole joint range and
    /// bounded away from zero and from infinity (a dead point shows as a ratio through zero
    /// or a jump; a sign change means the joint turns back while the cylinder keeps going).
    fn assert_no_toggle(t: &ToolForce, what: &str) {
        // The sweep closed the linkage over the joint's whole range.
        assert!(
            t.closed.0 <= t.limits.0 + STEP && t.closed.1 >= t.limits.1 - STEP,
            "{what}: closed {:?} of limits {:?}",
            t.closed,
            t.limits
        );
        let sign = t.curve[0].ratio.signum();
        for p in &t.curve {
            assert!(
                p.ratio * sign > 0.1 && p.ratio.abs() < 1.0,
                "{what}: ratio {:.4} m/rad at {:.3} rad",
                p.ratio,
                p.angle
            );
        }
        for w in t.curve.windows(2) {
            let jump = (w[1].ratio - w[0].ratio).abs() / (w[1].angle - w[0].angle);
            assert!(jump < 2.0, "{what}: ratio jumps at {:.3} rad", w[0].angle);
        }
    }

    #[test]
    fn the_default_excavator_digs_with_the_iso_6015_forces_of_its_class() {
        let m = excavator_model(&[]);
        let f = excavator(&m).unwrap();
        // The main relief of models/excavator/hydraulics (32 MPa).
        assert_eq!(f.pressure, 32e6);
        let b = f.bucket.force;
        let a = f.arm.force;
        assert!(
            (BUCKET_CLASS.0..=BUCKET_CLASS.1).contains(&b),
            "bucket digging force {:.1} kN",
            b / 1e3
        );
        assert!(
            (ARM_CLASS.0..=ARM_CLASS.1).contains(&a),
            "arm crowd force {:.1} kN",
            a / 1e3
        );
        // The force is the cylinder's through the linkage: F_t = p A |dL/dθ| / R.
        let p = f.bucket.pose;
        let area = std::f64::consts::FRAC_PI_4 * 0.12f64.powi(2);
        assert!((b - 32e6 * area * p.ratio.abs() / p.radius).abs() < 1.0);
    }

    #[test]
    fn the_bucket_linkage_has_no_toggle_point_and_the_cylinders_end_stops_come_before_the_joint_limits()
     {
        let m = excavator_model(&[]);
        let f = excavator(&m).unwrap();
        assert_no_toggle(&f.bucket, "bucket");
        assert_no_toggle(&f.arm, "arm");
        for (t, what) in [(&f.bucket, "bucket"), (&f.arm, "arm")] {
            // At the joint limit on the extending side the cylinder is past stroke_max:
            // its end damper (the excavator paper's Table 1 for the arm) stops the joint
            // before the limit spring does.
            let first = t.curve.first().unwrap();
            let last = t.curve.last().unwrap();
            let (lo, hi) = (first.stroke.min(last.stroke), first.stroke.max(last.stroke));
            assert!(
                hi > t.stroke_limits.1,
                "{what}: stroke {hi:.3} at the limit, stroke_max {:.3}",
                t.stroke_limits.1
            );
            // The bucket's retracting side too.
            if what == "bucket" {
                assert!(
                    lo < t.stroke_limits.0,
                    "{what}: stroke {lo:.3}, stroke_min {:.3}",
                    t.stroke_limits.0
                );
            }
        }
    }

    #[test]
    fn every_variant_has_its_forces_ordered_by_bore_and_the_bucket_in_its_class() {
        let mut arm = Vec::new();
        for cyl in ["small", "medium", "large"] {
            let mut bucket = Vec::new();
            for bk in ["small", "medium", "large"] {
                let m = excavator_model(&[("arm_cylinder", cyl), ("bucket", bk)]);
                let f = excavator(&m).unwrap();
                assert!(
                    (BUCKET_CLASS.0..=BUCKET_CLASS.1).contains(&f.bucket.force),
                    "{cyl}/{bk}: bucket {:.1} kN",
                    f.bucket.force / 1e3
                );
                bucket.push(f.bucket.force);
                if bk == "medium" {
                    let d = m
                        .hydraulics
                        .cylinders
                        .iter()
                        .find(|c| c.name == "arm_cyl")
                        .unwrap()
                        .params
                        .piston_diameter;
                    arm.push((d, f.arm.force));
                }
            }
            // The buckets share the linkage and the lip radius: the same force.
            assert!(bucket.iter().all(|b| (b - bucket[0]).abs() < 1.0));
        }
        // Ordered by bore, in proportion to the piston area (the same mounting).
        assert!(arm[0].0 < arm[1].0 && arm[1].0 < arm[2].0);
        assert!(arm[0].1 < arm[1].1 && arm[1].1 < arm[2].1, "{arm:?}");
        for &(d, f) in &arm {
            let expect = arm[1].1 * (d / arm[1].0).powi(2);
            assert!(
                (f - expect).abs() < 0.01 * expect,
                "{d}: {f} against {expect}"
            );
        }
        // The medium (the paper's Table 1) is in the class; small and large bracket it.
        assert!((ARM_CLASS.0..=ARM_CLASS.1).contains(&arm[1].1));
    }

    #[test]
    fn a_model_without_the_names_is_a_typed_error() {
        let m = excavator_model(&[]);
        let names = Names {
            bucket_cylinder: "no_such_cylinder",
            ..EXCAVATOR
        };
        assert_eq!(
            tool_forces(&m, &names, 32e6).unwrap_err(),
            Iso6015Error::MissingCylinder("no_such_cylinder".into())
        );
    }

    #[test]
    #[ignore = "prints the sweeps: cargo test -p sim-session --lib iso6015 -- --ignored --nocapture"]
    fn print_sweeps() {
        let m = excavator_model(&[]);
        let f = excavator(&m).unwrap();
        println!("pressure {:.1} MPa", f.pressure / 1e6);
        for (name, t) in [("bucket", &f.bucket), ("arm", &f.arm)] {
            println!(
                "{name}: {:.1} kN at {:.3} rad (cylinder {:.0} kN), limits {:?}, closed {:?}, stroke {:?}",
                t.force / 1e3,
                t.pose.angle,
                t.cylinder_force / 1e3,
                t.limits,
                t.closed,
                t.stroke_limits
            );
            for p in t.curve.iter().step_by(10) {
                println!(
                    "  {:7.3} stroke {:6.3} ratio {:7.4} R {:5.3} F {:6.1} kN {}",
                    p.angle,
                    p.stroke,
                    p.ratio,
                    p.radius,
                    p.force / 1e3,
                    if p.in_stroke { "" } else { "(end stop)" }
                );
            }
        }
    }
}
