//! A compiled [`Model`] written out for peer engines: MJCF for MuJoCo ([`to_mjcf`]) and the
//! open kinematic tree as URDF for Pinocchio ([`to_urdf_tree`]).
//!
//! # MJCF
//!
//! Same bodies, nested per the tree, placed at the *assembled* initial configuration (the
//! one [`Data::new`] reaches), each scalar joint with `ref` set to its initial coordinate,
//! so MuJoCo's `qpos0` is our initial state and hinge and slide positions are our
//! coordinates one to one. Joint kinds: revolute → hinge, prismatic → slide, cylindrical →
//! hinge + slide on the same axis, universal → two hinges (the second axis as ours, the
//! first expressed so the composition matches at any angle), spherical → ball, free →
//! freejoint, fixed → no joint (the body is welded to its parent). Cut joints become
//! equality constraints: spherical → `connect` (exact), fixed → `weld` (exact), distance
//! → a spatial tendon between the two marker sites held at its initial length by a tendon
//! equality (exact), revolute and universal → `connect` (3 of their 5 or 4 equations;
//! the rest are redundant in planar loops, see [`MjcfExport::notes`]), all made as stiff
//! as MuJoCo allows unless [`MjcfOptions::default_solref`]. Point
//! spring-dampers become spatial tendons with stiffness, damping and `springlength`;
//! joint springs become joint `stiffness`/`springref`/`damping`; joint limits become
//! `range` (MuJoCo's soft limit constraint, not our penalty stop); velocity servos become
//! `general` actuators with `force = kv (ctrl max_speed - v)` clamped to the effort limit.
//! [`MjcfOptions::command`] bakes a constant command into the actuator bias, for a run
//! that leaves `ctrl` at zero. [`MjcfOptions::position_servos`] adds position actuators
//! (`ctrl` is the target coordinate) for joints ours drives otherwise (a hydraulic
//! cylinder, say). Timestep, gravity, `integrator="Euler"`, contacts off unless
//! [`MjcfOptions::contacts`]: then the configured contact pairs' geometries with
//! `contype`/`conaffinity` so that MuJoCo tests exactly those pairs ([`contact`]).
//! Hydraulics, soil and tires are not exported (a note says so).
//!
//! # URDF
//!
//! The spanning tree only (cut joints dropped, nothing else of the loops kept). The free
//! joint of a floating base is left out: the root link is that body and the peer script
//! adds a free-flyer (`--free-flyer`). Each link's frame is its joint's child marker frame,
//! the inertial block carries the body frame's offset. Multi-axis joints become chains of
//! single-axis URDF joints through massless links.

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, Unit, UnitQuaternion, Vector3};
use sim_physics::mbs::joint::relative_transform;
use sim_physics::model::{JointKind, Model};
use sim_physics::sim::{Command, Data};
use std::fmt::Write;

pub mod contact;

/// A servo on a joint path: `force = kp (q* - q) + kv (q̇* - q̇)` on one scalar joint, as
/// two MJCF actuators, `{joint}_position` (`ctrl` = q*) and `{joint}_velocity` (`ctrl` =
/// q̇*). All the position actuators come first, then all the velocity ones.
#[derive(Debug, Clone, PartialEq)]
pub struct PositionServo {
    /// The MJCF joint name (see [`mjcf_scalar_joints`]).
    pub joint: String,
    /// N·m/rad or N/m.
    pub kp: f64,
    /// N·m·s/rad or N·s/m.
    pub kv: f64,
}

/// How to write the MJCF.
#[derive(Debug, Clone, Default)]
pub struct MjcfOptions {
    /// A constant command baked into the actuators (`bias = kv·max_speed·command`), for
    /// runs that keep `ctrl` at zero. `None`: the actuators follow `ctrl` in [-1, 1].
    pub command: Option<Command>,
    /// Keep MuJoCo's default soft equality constraints (`solref="0.02 1"`, `solimp="0.9
    /// 0.95 0.001"`). Otherwise (the default) every equality gets a time constant of two
    /// timesteps and MuJoCo's largest impedance, 0.9999. A soft constraint leaves a fraction
    /// 1 - d of the unconstrained acceleration at the constraint: on the harvester-like
    /// model's light linkage links carrying ~100 kN that is ~100 rad/s² at d = 0.99 and the
    /// engines part by decimetres within a second; at 0.9999 they agree to ~0.1 mm.
    pub default_solref: bool,
    /// Write the configured contact pairs (geoms, `contype`/`conaffinity`, friction) and
    /// leave MuJoCo's collision on. Otherwise contacts are disabled.
    pub contacts: bool,
    /// Path servos to add after the velocity servos' actuators, in this order (`ctrl`
    /// indices follow those: every target coordinate, then every target velocity).
    pub position_servos: Vec<PositionServo>,
}

/// The MJCF text and what in it differs from our model.
#[derive(Debug, Clone)]
pub struct MjcfExport {
    pub xml: String,
    /// One sentence per approximation made.
    pub notes: Vec<String>,
}

/// MJCF of `model`, actuators on `ctrl`. See the module documentation.
pub fn to_mjcf(model: &Model) -> String {
    to_mjcf_with(model, &MjcfOptions::default()).xml
}

/// A MuJoCo joint written for one of our scalar coordinates: its name and the index into
/// our `q`. With the `ref` values of [`to_mjcf`], MuJoCo's `qpos` of that joint equals our
/// coordinate.
pub fn mjcf_scalar_joints(model: &Model) -> Vec<(String, usize)> {
    let mut out = Vec::new();
    for b in &model.bodies[1..] {
        let j = &b.joint;
        for (k, name) in mjcf_joint_names(&j.name, j.kind).into_iter().enumerate() {
            if j.kind.scalar_coordinates() {
                out.push((name, j.q_adr + k));
            }
        }
    }
    out
}

fn mjcf_joint_names(name: &str, kind: JointKind) -> Vec<String> {
    match kind {
        JointKind::Fixed | JointKind::Distance => vec![],
        JointKind::Cylindrical => vec![format!("{name}_rot"), format!("{name}_slide")],
        JointKind::Universal => vec![format!("{name}_1"), format!("{name}_2")],
        _ => vec![name.to_string()],
    }
}

/// Shortest text that reads back to the same `f64`.
fn num(x: f64) -> String {
    let a = x.abs();
    if x == 0.0 {
        "0".into()
    } else if (1e-4..1e15).contains(&a) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

fn v3(v: &Vector3<f64>) -> String {
    format!("{} {} {}", num(v.x), num(v.y), num(v.z))
}

fn quat_wxyz(q: &UnitQuaternion<f64>) -> String {
    // One hemisphere, so identical rotations print identically.
    let q = if q.w < 0.0 {
        UnitQuaternion::new_unchecked(-q.into_inner())
    } else {
        *q
    };
    format!("{} {} {} {}", num(q.w), num(q.i), num(q.j), num(q.k))
}

fn full_inertia(i: &Matrix3<f64>) -> String {
    format!(
        "{} {} {} {} {} {}",
        num(i[(0, 0)]),
        num(i[(1, 1)]),
        num(i[(2, 2)]),
        num(i[(0, 1)]),
        num(i[(0, 2)]),
        num(i[(1, 2)])
    )
}

/// Body frame in its parent's body frame at coordinates `q`:
/// `parent_frame · joint(q) · child_frame_inv`.
fn relative_pose(model: &Model, body: usize, q: &[f64]) -> Isometry3<f64> {
    let j = &model.bodies[body].joint;
    let (r, t) = relative_transform(j, &q[j.q_adr..j.q_adr + j.kind.nq()]);
    let joint = Isometry3::from_parts(
        Translation3::from(t),
        UnitQuaternion::from_rotation_matrix(&r),
    );
    j.parent_frame * joint * j.child_frame_inv
}

fn children(model: &Model) -> Vec<Vec<usize>> {
    let mut c = vec![Vec::new(); model.bodies.len()];
    for (i, b) in model.bodies.iter().enumerate().skip(1) {
        c[b.parent].push(i);
    }
    c
}

/// A site (named point) needed on a body for a tendon end.
struct Site {
    name: String,
    pos: Vector3<f64>,
}

/// MJCF of `model` with options, and the list of approximations. See the module
/// documentation.
pub fn to_mjcf_with(model: &Model, opts: &MjcfOptions) -> MjcfExport {
    let data = Data::new(model);
    let q = data.q();
    let mut notes = Vec::new();
    if data.warnings.assembly_not_converged > 0 {
        notes.push(
            "the initial configuration did not assemble: MuJoCo's qpos0 carries the loop error"
                .into(),
        );
    }
    let kids = children(model);
    let mut sites: Vec<Vec<Site>> = (0..model.bodies.len()).map(|_| Vec::new()).collect();
    let mut tendons = String::new();
    let mut equality = String::new();

    for s in &model.spring_dampers {
        let (a, b) = (format!("sd_{}_a", s.name), format!("sd_{}_b", s.name));
        sites[s.body_a].push(Site {
            name: a.clone(),
            pos: s.point_a,
        });
        sites[s.body_b].push(Site {
            name: b.clone(),
            pos: s.point_b,
        });
        let _ = writeln!(
            tendons,
            "    <spatial name=\"sd_{}\" stiffness=\"{}\" damping=\"{}\" springlength=\"{}\">\n      <site site=\"{a}\"/>\n      <site site=\"{b}\"/>\n    </spatial>",
            s.name,
            num(s.stiffness),
            num(s.damping),
            num(s.rest_length)
        );
    }
    let bname = |i: usize| -> String {
        if i == 0 {
            "world".into()
        } else {
            model.bodies[i].name.clone()
        }
    };
    let eq_attr = if opts.default_solref {
        String::new()
    } else {
        format!(
            " solref=\"{} 1\" solimp=\"0.9999 0.9999 0.001\"",
            num(2.0 * model.timestep)
        )
    };
    if !model.loops.is_empty() {
        notes.push(if opts.default_solref {
            "loop equalities keep MuJoCo's default soft solref/solimp".to_string()
        } else {
            format!(
                "loop equalities made stiff (solref {} 1, solimp 0.9999, MuJoCo's maximum): MuJoCo's \
                 constraints stay soft, ours are closed by projection",
                num(2.0 * model.timestep)
            )
        });
    }
    for c in &model.loops {
        let anchor = v3(&c.frame_a.translation.vector);
        let connect = format!(
            "    <connect name=\"{}\" body1=\"{}\" body2=\"{}\" anchor=\"{anchor}\"{eq_attr}/>\n",
            c.name,
            bname(c.body_a),
            bname(c.body_b)
        );
        match c.kind {
            JointKind::Spherical => equality.push_str(&connect),
            JointKind::Revolute | JointKind::Universal => {
                equality.push_str(&connect);
                notes.push(format!(
                    "{} cut joint '{}' ({} equations) exported as a connect (3): the {} \
                     orientation equations are dropped (redundant in a planar loop)",
                    c.kind.name(),
                    c.name,
                    c.rows,
                    c.rows - 3
                ));
            }
            JointKind::Fixed => {
                let _ = writeln!(
                    equality,
                    "    <weld name=\"{}\" body1=\"{}\" body2=\"{}\" anchor=\"{}\"{eq_attr}/>",
                    c.name,
                    bname(c.body_a),
                    bname(c.body_b),
                    v3(&c.frame_b.translation.vector)
                );
            }
            JointKind::Distance => {
                let (a, b) = (format!("cut_{}_a", c.name), format!("cut_{}_b", c.name));
                sites[c.body_a].push(Site {
                    name: a.clone(),
                    pos: c.frame_a.translation.vector,
                });
                sites[c.body_b].push(Site {
                    name: b.clone(),
                    pos: c.frame_b.translation.vector,
                });
                let _ = writeln!(
                    tendons,
                    "    <spatial name=\"cut_{}\">\n      <site site=\"{a}\"/>\n      <site site=\"{b}\"/>\n    </spatial>",
                    c.name
                );
                // Tendon length minus its length at qpos0 = polycoef[0] = 0.
                let _ = writeln!(
                    equality,
                    "    <tendon name=\"{}\" tendon1=\"cut_{}\" polycoef=\"0 0 0 0 0\"{eq_attr}/>",
                    c.name, c.name
                );
            }
            JointKind::Prismatic | JointKind::Cylindrical | JointKind::Free => {
                equality.push_str(&connect);
                notes.push(format!(
                    "{} cut joint '{}' ({} equations) has no MJCF equivalent: exported as a \
                     connect (3 point equations), which is wrong for a sliding joint",
                    c.kind.name(),
                    c.name,
                    c.rows
                ));
            }
        }
    }
    if !model.drivers.is_empty() {
        notes.push(format!(
            "{} rheonomic driver(s) not exported (MuJoCo has no time-dependent equality)",
            model.drivers.len()
        ));
    }
    if !model.loads.is_empty() {
        notes.push(format!(
            "{} marker load(s) not exported (MJCF has no applied-force element)",
            model.loads.len()
        ));
    }
    if !model.joint_limits.is_empty() {
        notes.push(
            "joint limits: MuJoCo's soft limit constraint (default solref) instead of our \
             penalty stop stiffness/damping"
                .into(),
        );
    }
    if !model.joint_springs.is_empty() || !model.spring_dampers.is_empty() {
        notes.push(
            "damping: MuJoCo's Euler integrates joint (and tendon) damping implicitly, ours \
             explicitly"
                .into(),
        );
    }

    // Joint properties by coordinate.
    let mut spring = vec![None; model.nq];
    for s in &model.joint_springs {
        spring[s.q_index] = Some(*s);
    }
    let mut limit = vec![None; model.nq];
    for l in &model.joint_limits {
        limit[l.q_index] = Some(*l);
    }

    let mut xml = String::new();
    let _ = writeln!(
        xml,
        "<!-- Exported by sim-benches from '{}' ({}). Bodies at the assembled initial \
         configuration; hinge/slide qpos equal our coordinates. -->",
        model.name,
        model.source.display()
    );
    let _ = writeln!(xml, "<mujoco model=\"{}\">", model.name);
    let _ = writeln!(
        xml,
        "  <compiler angle=\"radian\" autolimits=\"true\" inertiafromgeom=\"false\"/>"
    );
    let _ = writeln!(
        xml,
        "  <option timestep=\"{}\" gravity=\"{}\" integrator=\"Euler\">{}\n  </option>",
        num(model.timestep),
        v3(&model.gravity),
        if opts.contacts && !model.contact.pairs.is_empty() {
            ""
        } else {
            "\n    <flag contact=\"disable\"/>"
        }
    );
    let site = if opts.contacts {
        contact::contact_xml(model)
    } else {
        contact::ContactXml {
            geoms: vec![Vec::new(); model.bodies.len()],
            ..contact::ContactXml::default()
        }
    };
    notes.extend(site.notes.iter().cloned());
    if !site.assets.is_empty() {
        let _ = writeln!(xml, "  <asset>\n{}  </asset>", site.assets);
    }
    if model.integrator != sim_physics::model::IntegratorKind::SemiImplicitEuler {
        notes.push("our model integrates with RK4; the MJCF uses Euler".into());
    }
    let _ = writeln!(xml, "  <worldbody>");
    for g in &site.geoms[0] {
        let _ = writeln!(xml, "    {g}");
    }
    for s in &sites[0] {
        let _ = writeln!(
            xml,
            "    <site name=\"{}\" pos=\"{}\"/>",
            s.name,
            v3(&s.pos)
        );
    }

    let poses: Vec<Isometry3<f64>> = (0..model.bodies.len())
        .map(|i| {
            if i == 0 {
                Isometry3::identity()
            } else {
                relative_pose(model, i, q)
            }
        })
        .collect();
    // Depth-first, writing the opening tag on the way down and closing on the way up.
    fn write_body(
        xml: &mut String,
        model: &Model,
        i: usize,
        depth: usize,
        ctx: &BodyCtx<'_>,
        notes: &mut Vec<String>,
    ) {
        let b = &model.bodies[i];
        let j = &b.joint;
        let pad = "  ".repeat(depth + 2);
        let rel = ctx.poses[i];
        let _ = writeln!(
            xml,
            "{pad}<body name=\"{}\" pos=\"{}\" quat=\"{}\">",
            b.name,
            v3(&rel.translation.vector),
            quat_wxyz(&rel.rotation)
        );
        let _ = writeln!(
            xml,
            "{pad}  <inertial pos=\"{}\" mass=\"{}\" fullinertia=\"{}\"/>",
            v3(&b.com),
            num(b.mass),
            full_inertia(&b.inertia)
        );
        // Child marker pose in the body frame: joint anchor and axis directions.
        let c = j.child_frame_inv.inverse();
        let anchor = v3(&c.translation.vector);
        let in_body = |a: &Vector3<f64>| c.rotation * a;
        let names = mjcf_joint_names(&j.name, j.kind);
        let q = &ctx.q[j.q_adr..j.q_adr + j.kind.nq()];
        let scalar = |k: usize, kind: &str, axis: Vector3<f64>| -> String {
            let qi = j.q_adr + k;
            let mut s = format!(
                "{pad}  <joint name=\"{}\" type=\"{kind}\" pos=\"{anchor}\" axis=\"{}\" ref=\"{}\"",
                names[k],
                v3(&axis),
                num(ctx.q[qi])
            );
            if let Some(sp) = ctx.spring[qi] {
                let _ = write!(
                    s,
                    " stiffness=\"{}\" springref=\"{}\" damping=\"{}\"",
                    num(sp.stiffness),
                    num(sp.rest),
                    num(sp.damping)
                );
            }
            if let Some(l) = ctx.limit[qi] {
                let _ = write!(
                    s,
                    " limited=\"true\" range=\"{} {}\"",
                    num(l.lower),
                    num(l.upper)
                );
            }
            s.push_str("/>\n");
            s
        };
        match j.kind {
            JointKind::Fixed | JointKind::Distance => {}
            JointKind::Revolute => xml.push_str(&scalar(0, "hinge", in_body(&j.axis))),
            JointKind::Prismatic => xml.push_str(&scalar(0, "slide", in_body(&j.axis))),
            JointKind::Cylindrical => {
                xml.push_str(&scalar(0, "hinge", in_body(&j.axis)));
                xml.push_str(&scalar(1, "slide", in_body(&j.axis)));
            }
            JointKind::Universal => {
                // body = X R(b1, q0 - q0i) R(b2, q1 - q1i) with X at (q0i, q1i):
                // b1 = C R(a2, -q1i) a, b2 = C a2.
                let r2 = Rotation3::from_axis_angle(&Unit::new_normalize(j.axis2), -q[1]);
                xml.push_str(&scalar(0, "hinge", in_body(&(r2 * j.axis))));
                xml.push_str(&scalar(1, "hinge", in_body(&j.axis2)));
            }
            JointKind::Spherical => {
                let _ = writeln!(
                    xml,
                    "{pad}  <joint name=\"{}\" type=\"ball\" pos=\"{anchor}\"/>",
                    names[0]
                );
                notes.push(format!(
                    "spherical joint '{}': MuJoCo's ball quaternion is relative to the initial \
                     placement, ours to the zero configuration",
                    j.name
                ));
            }
            JointKind::Free => {
                let _ = writeln!(xml, "{pad}  <freejoint name=\"{}\"/>", names[0]);
                if b.parent != 0 {
                    notes.push(format!(
                        "free joint '{}' is not on a world child; MuJoCo may refuse it",
                        j.name
                    ));
                }
                notes.push(format!(
                    "free joint '{}': MuJoCo's qpos is the body's world pose, ours the child \
                     marker in the parent marker frame; same motion",
                    j.name
                ));
            }
        }
        for g in &ctx.geoms[i] {
            let _ = writeln!(xml, "{pad}  {g}");
        }
        for s in &ctx.sites[i] {
            let _ = writeln!(
                xml,
                "{pad}  <site name=\"{}\" pos=\"{}\"/>",
                s.name,
                v3(&s.pos)
            );
        }
        for &k in &ctx.kids[i] {
            write_body(xml, model, k, depth + 1, ctx, notes);
        }
        let _ = writeln!(xml, "{pad}</body>");
    }
    struct BodyCtx<'a> {
        poses: &'a [Isometry3<f64>],
        q: &'a [f64],
        kids: &'a [Vec<usize>],
        sites: &'a [Vec<Site>],
        geoms: &'a [Vec<String>],
        spring: &'a [Option<sim_physics::model::JointSpring>],
        limit: &'a [Option<sim_physics::model::JointLimit>],
    }
    let ctx = BodyCtx {
        poses: &poses,
        q,
        kids: &kids,
        sites: &sites,
        geoms: &site.geoms,
        spring: &spring,
        limit: &limit,
    };
    for &k in &kids[0] {
        write_body(&mut xml, model, k, 0, &ctx, &mut notes);
    }
    let _ = writeln!(xml, "  </worldbody>");
    if !tendons.is_empty() {
        let _ = writeln!(xml, "  <tendon>\n{tendons}  </tendon>");
    }
    if !equality.is_empty() {
        let _ = writeln!(xml, "  <equality>\n{equality}  </equality>");
    }
    if !site.pairs.is_empty() {
        let _ = writeln!(xml, "  <contact>\n{}  </contact>", site.pairs);
    }
    if !model.servos.is_empty() || !opts.position_servos.is_empty() {
        let _ = writeln!(xml, "  <actuator>");
        for s in &model.servos {
            let b = &model.bodies[model.dofs[s.dof].body];
            let k = s.dof - b.joint.v_adr;
            let joint = &mjcf_joint_names(&b.joint.name, b.joint.kind)[k];
            let c = opts
                .command
                .map_or(0.0, |c| c.channels[s.channel].clamp(-1.0, 1.0));
            // force = gain ctrl + b0 + b2 v = kv (ctrl max_speed + c max_speed - v).
            let _ = writeln!(
                xml,
                "    <general name=\"{}\" joint=\"{joint}\" gainprm=\"{}\" biastype=\"affine\" \
                 biasprm=\"{} 0 {}\" ctrllimited=\"true\" ctrlrange=\"-1 1\" \
                 forcelimited=\"true\" forcerange=\"{} {}\"/>",
                s.name,
                num(s.gain * s.max_speed),
                num(s.gain * s.max_speed * c),
                num(-s.gain),
                num(-s.max_effort),
                num(s.max_effort)
            );
        }
        let joints = mjcf_scalar_joints(model);
        let path: Vec<&PositionServo> = opts
            .position_servos
            .iter()
            .filter(|p| {
                let known = joints.iter().any(|(j, _)| *j == p.joint);
                if !known {
                    notes.push(format!(
                        "servo on '{}' not written: no such scalar joint",
                        p.joint
                    ));
                }
                known
            })
            .collect();
        // force = gain ctrl + b1 q + b2 v: kp (q* - q), then kv (v* - v).
        for (p, kind, gain, bias) in path
            .iter()
            .map(|p| (p, "position", p.kp, format!("0 {} 0", num(-p.kp))))
            .chain(
                path.iter()
                    .map(|p| (p, "velocity", p.kv, format!("0 0 {}", num(-p.kv)))),
            )
        {
            let _ = writeln!(
                xml,
                "    <general name=\"{}_{kind}\" joint=\"{}\" gainprm=\"{}\" biastype=\"affine\" \
                 biasprm=\"{bias}\"/>",
                p.joint,
                p.joint,
                num(gain)
            );
        }
        let _ = writeln!(xml, "  </actuator>");
        if opts.command.is_some() && !model.servos.is_empty() {
            notes.push(
                "the constant servo command is baked into the actuator bias (ctrl = 0 runs it)"
                    .into(),
            );
        }
    }
    let _ = writeln!(xml, "</mujoco>");
    if !model.hydraulics.is_empty() {
        notes.push(if opts.position_servos.is_empty() {
            "the hydraulic circuit is not exported: the joints it drives are passive".to_string()
        } else {
            format!(
                "the hydraulic circuit is not exported: {} joint(s) follow our path on servos instead",
                opts.position_servos.len()
            )
        });
    }
    if model.contact.soil.is_some() {
        notes.push("the soil bed and the bucket's digging forces are not exported".into());
    }
    if !model.contact.tires.is_empty() {
        notes.push(format!(
            "{} tire(s) not exported",
            model.contact.tires.len()
        ));
    }
    notes.dedup();
    MjcfExport { xml, notes }
}

/// The body carried by a free joint on the world, if the tree has exactly one world child
/// and it is free: the root link of [`to_urdf_tree`], to be given a free-flyer.
pub fn floating_base(model: &Model) -> Option<usize> {
    let roots: Vec<usize> = (1..model.bodies.len())
        .filter(|&i| model.bodies[i].parent == 0)
        .collect();
    match roots.as_slice() {
        [r] if model.bodies[*r].joint.kind == JointKind::Free => Some(*r),
        _ => None,
    }
}

fn urdf_origin(p: &Isometry3<f64>) -> String {
    let (r, pt, y) = p.rotation.euler_angles();
    format!(
        "<origin xyz=\"{}\" rpy=\"{} {} {}\"/>",
        v3(&p.translation.vector),
        num(r),
        num(pt),
        num(y)
    )
}

/// An axis along ±x, ±y or ±z written as the positive one, so Pinocchio builds its aligned
/// joint model (the coordinate's sign flips, which changes nothing in the timing).
fn aligned(axis: &Vector3<f64>) -> (Vector3<f64>, f64) {
    for k in 0..3 {
        if (axis[k].abs() - 1.0).abs() < 1e-12 && axis[k] < 0.0 {
            return (-axis, -1.0);
        }
    }
    (*axis, 1.0)
}

/// URDF of the spanning tree of `model`: cut joints dropped, the floating base's free joint
/// omitted (see [`floating_base`]), fixed joints as URDF fixed. See the module
/// documentation.
pub fn to_urdf_tree(model: &Model) -> String {
    let base = floating_base(model);
    let mut limit = vec![None; model.nq];
    for l in &model.joint_limits {
        limit[l.q_index] = Some(*l);
    }
    let link_name = |i: usize| -> String {
        if i == 0 {
            "world".into()
        } else {
            model.bodies[i].name.clone()
        }
    };
    // Link frame of body i in its body frame: the child marker pose (identity for world).
    let link_in_body = |i: usize| -> Isometry3<f64> {
        if i == 0 {
            Isometry3::identity()
        } else {
            model.bodies[i].joint.child_frame_inv.inverse()
        }
    };
    let mut s = String::new();
    let _ = writeln!(
        s,
        "<?xml version=\"1.0\"?>\n<!-- Exported by sim-benches from '{}': the spanning tree, cut \
         joints dropped{}. -->\n<robot name=\"{}\">",
        model.name,
        if base.is_some() {
            ", the floating base's free joint left to the reader (free-flyer)"
        } else {
            ""
        },
        model.name
    );
    if base.is_none() {
        let _ = writeln!(s, "  <link name=\"world\"/>");
    }
    for (i, b) in model.bodies.iter().enumerate().skip(1) {
        let inertial = link_in_body(i).inverse() * Translation3::from(b.com);
        let iner = &b.inertia;
        let _ = writeln!(
            s,
            "  <link name=\"{}\">\n    <inertial>\n      {}\n      <mass value=\"{}\"/>\n      \
             <inertia ixx=\"{}\" ixy=\"{}\" ixz=\"{}\" iyy=\"{}\" iyz=\"{}\" izz=\"{}\"/>\n    \
             </inertial>\n  </link>",
            b.name,
            urdf_origin(&inertial),
            num(b.mass),
            num(iner[(0, 0)]),
            num(iner[(0, 1)]),
            num(iner[(0, 2)]),
            num(iner[(1, 1)]),
            num(iner[(1, 2)]),
            num(iner[(2, 2)])
        );
    }
    for (i, b) in model.bodies.iter().enumerate().skip(1) {
        if Some(i) == base {
            continue;
        }
        let j = &b.joint;
        // Parent marker in the parent's link frame.
        let origin = link_in_body(b.parent).inverse() * j.parent_frame;
        let parent = link_name(b.parent);
        let child = b.name.clone();
        // Single-axis joints along the chain parent -> (massless links) -> child.
        let mut axes: Vec<(&str, Vector3<f64>, Option<usize>)> = Vec::new();
        match j.kind {
            JointKind::Fixed | JointKind::Distance => {}
            JointKind::Revolute => axes.push(("revolute", j.axis, Some(j.q_adr))),
            JointKind::Prismatic => axes.push(("prismatic", j.axis, Some(j.q_adr))),
            JointKind::Cylindrical => {
                axes.push(("revolute", j.axis, Some(j.q_adr)));
                axes.push(("prismatic", j.axis, Some(j.q_adr + 1)));
            }
            JointKind::Universal => {
                axes.push(("revolute", j.axis, Some(j.q_adr)));
                axes.push(("revolute", j.axis2, Some(j.q_adr + 1)));
            }
            JointKind::Spherical => {
                for a in [Vector3::x(), Vector3::y(), Vector3::z()] {
                    axes.push(("revolute", a, None));
                }
            }
            JointKind::Free => {}
        }
        // Joints without axes: one URDF joint of the whole frame.
        let whole = if j.kind == JointKind::Free {
            Some("floating")
        } else if axes.is_empty() {
            Some("fixed")
        } else {
            None
        };
        if let Some(kind) = whole {
            let _ = writeln!(
                s,
                "  <joint name=\"{}\" type=\"{kind}\">\n    {}\n    <parent link=\"{parent}\"/>\n    \
                 <child link=\"{child}\"/>\n  </joint>",
                j.name,
                urdf_origin(&origin)
            );
            continue;
        }
        let n = axes.len();
        let mut from = parent;
        for (k, (kind, axis, qi)) in axes.into_iter().enumerate() {
            let to = if k + 1 == n {
                child.clone()
            } else {
                let mid = format!("{}__{}", j.name, k + 1);
                let _ = writeln!(s, "  <link name=\"{mid}\"/>");
                mid
            };
            let o = if k == 0 {
                origin
            } else {
                Isometry3::identity()
            };
            let (axis, sign) = aligned(&axis);
            let (lo, hi) = match qi.and_then(|q| limit[q]) {
                Some(l) if sign > 0.0 => (l.lower, l.upper),
                Some(l) => (-l.upper, -l.lower),
                None if kind == "revolute" => (-std::f64::consts::PI, std::f64::consts::PI),
                None => (-1.0, 1.0),
            };
            let name = if n == 1 {
                j.name.clone()
            } else {
                format!("{}_{}", j.name, k + 1)
            };
            let _ = writeln!(
                s,
                "  <joint name=\"{name}\" type=\"{kind}\">\n    {}\n    <parent link=\"{from}\"/>\n    \
                 <child link=\"{to}\"/>\n    <axis xyz=\"{}\"/>\n    <limit lower=\"{}\" \
                 upper=\"{}\" effort=\"1e9\" velocity=\"1e3\"/>\n  </joint>",
                urdf_origin(&o),
                v3(&axis),
                num(lo),
                num(hi)
            );
            from = to;
        }
    }
    let _ = writeln!(s, "</robot>");
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn excavator() -> Model {
        let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../benches/models/excavator_rigid");
        Model::load(p).unwrap_or_else(|e| panic!("{e}"))
    }

    const FOUR_BAR: &str = r#"
<machine name="four_bar">
  <body name="crank"><inertial mass="1" com="0.5 0 0" inertia="0.01 0.1 0.1"/>
    <marker name="tip" xyz="1 0 0"/></body>
  <body name="coupler"><inertial mass="2" com="1 0 0" inertia="0.01 0.7 0.7"/>
    <marker name="tip" xyz="2 0 0"/></body>
  <body name="rocker"><inertial mass="1.5" com="0.75 0 0" inertia="0.01 0.3 0.3"/>
    <marker name="tip" xyz="1.5 0 0"/></body>
  <environment><marker name="a" xyz="0 0 0"/><marker name="d" xyz="2 0 0"/></environment>
  <joint name="j1" type="revolute" parent="world.a" child="crank" axis="0 1 0" q0="-1.2"/>
  <joint name="j2" type="revolute" parent="crank.tip" child="coupler" axis="0 1 0" q0="0.9"/>
  <joint name="j3" type="revolute" parent="world.d" child="rocker" axis="0 1 0" q0="-1.9"/>
  <joint name="close" type="revolute" parent="coupler.tip" child="rocker.tip" axis="0 1 0" cut="true"/>
</machine>"#;

    fn count(s: &str, pat: &str) -> usize {
        s.matches(pat).count()
    }

    /// Every joint kind but free, at non-zero initial coordinates.
    const ALL_KINDS: &str = r#"
<machine name="ut">
  <body name="a"><inertial mass="2" com="0.3 0.1 -0.2" inertia="0.1 0.12 0.15 0.01 0.0 0.02"/>
    <marker name="tip" xyz="0.6 0 -0.1" rpy="0.3 -0.2 0.5"/></body>
  <body name="b"><inertial mass="1.5" com="0.2 0 -0.3" inertia="0.08 0.09 0.05"/>
    <marker name="tip" xyz="0.4 0.1 -0.5"/><marker name="in" xyz="0.05 0.02 0.1" rpy="0.1 0.2 0.3"/></body>
  <body name="c"><inertial mass="1" com="0.1 0.1 -0.2" inertia="0.05 0.06 0.07"/>
    <marker name="in" xyz="-0.1 0 0.05" rpy="0 0.4 0"/><marker name="tip" xyz="0.3 0 -0.3"/></body>
  <body name="d"><inertial mass="0.8" com="0 0.1 -0.2" inertia="0.03 0.04 0.05"/></body>
  <body name="e"><inertial mass="0.5" com="0.1 0 -0.1" inertia="0.01 0.02 0.02"/></body>
  <environment><marker name="o" xyz="0 0 2" rpy="0.2 0.1 0"/></environment>
  <joint name="u" type="universal" parent="world.o" child="a" axis="1 0 0" axis2="0 1 0" q0="0.4 -0.7"/>
  <joint name="cy" type="cylindrical" parent="a.tip" child="b.in" axis="0 0 1" q0="0.8 0.15"/>
  <joint name="sp" type="spherical" parent="b.tip" child="c.in" q0="0.9 0.2 -0.3 0.1"/>
  <joint name="pr" type="prismatic" parent="c.tip" child="d" axis="0.6 0 0.8" q0="0.2"/>
  <joint name="u2" type="universal" parent="d" child="e" axis="0 0 1" axis2="1 0 0" q0="-0.5 0.9"/>
</machine>"#;

    #[test]
    fn relative_poses_compose_to_our_world_poses() {
        let m = Model::from_xml_str("all_kinds.xml", ALL_KINDS).unwrap();
        let d = Data::new(&m);
        let mut world = vec![Isometry3::identity(); m.bodies.len()];
        for i in 1..m.bodies.len() {
            world[i] = world[m.bodies[i].parent] * relative_pose(&m, i, d.q());
            let dp = (world[i].translation.vector - d.body_pos[i]).norm();
            let dr = (world[i].rotation.to_rotation_matrix().matrix() - d.body_rot[i]).norm();
            assert!(dp < 1e-12 && dr < 1e-12, "body {i}: {dp} {dr}");
        }
        let x = to_mjcf(&m);
        assert_eq!(count(&x, "type=\"hinge\""), 5);
        assert_eq!(count(&x, "type=\"slide\""), 2);
        assert_eq!(count(&x, "type=\"ball\""), 1);
        assert!(
            x.contains("name=\"u_2\" type=\"hinge\" pos=\"0 0 0\" axis=\"0 1 0\" ref=\"-0.7\"")
        );
        let u = to_urdf_tree(&m);
        // 2 + 1 + 3 + 0 + 2 revolute, 1 + 1 prismatic.
        assert_eq!(count(&u, "type=\"revolute\""), 8);
        assert_eq!(count(&u, "type=\"prismatic\""), 2);
    }

    #[test]
    fn excavator_mjcf_has_every_body_joint_and_element() {
        let m = excavator();
        let e = to_mjcf_with(&m, &MjcfOptions::default());
        let x = &e.xml;
        assert_eq!(count(x, "<body "), m.body_count());
        assert_eq!(count(x, "</body>"), m.body_count());
        assert_eq!(count(x, "<inertial "), m.body_count());
        assert_eq!(count(x, "<freejoint"), 1);
        // slew, boom, arm, rocker, connector, bucket.
        assert_eq!(count(x, "type=\"hinge\""), 6);
        assert_eq!(count(x, "<connect "), 1);
        assert_eq!(count(x, "<spatial "), m.spring_dampers.len());
        assert_eq!(count(x, "<general "), m.servos.len());
        assert!(x.contains("integrator=\"Euler\""));
        assert!(x.contains("<flag contact=\"disable\"/>"));
        assert!(x.contains("timestep=\"0.001\""));
        assert!(x.contains("angle=\"radian\""));
        // The boom starts at 0.6 rad: qpos0 = ref.
        let line = x.lines().find(|l| l.contains("name=\"boom_pin\"")).unwrap();
        assert!(line.contains("type=\"hinge\""), "{line}");
        let r: f64 = line
            .split("ref=\"")
            .nth(1)
            .unwrap()
            .split('"')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        assert!((r - 0.6).abs() < 1e-6, "{line}");
        // The linkage's spherical cut is exactly a connect: no approximation note.
        assert!(x.contains("<connect"), "the loop is exported");
        assert!(
            !e.notes.iter().any(|n| n.contains("link_pin")),
            "{:?}",
            e.notes
        );
        assert_eq!(to_mjcf(&m), e.xml);
    }

    #[test]
    fn baked_command_sets_the_actuator_bias() {
        let m = excavator();
        let mut c = Command::default();
        c.channels[0] = 0.5;
        let x = to_mjcf_with(
            &m,
            &MjcfOptions {
                command: Some(c),
                ..MjcfOptions::default()
            },
        )
        .xml;
        // slew_drive: gain 4e5, max_speed 0.8 -> bias 0.5 * 3.2e5.
        assert!(x.contains("biasprm=\"160000 0 -400000\""), "{x}");
        assert!(x.contains("biasprm=\"0 0 -3000000\""));
    }

    #[test]
    fn body_poses_follow_the_assembled_configuration() {
        let m = Model::from_xml_str("four_bar.xml", FOUR_BAR).unwrap();
        let e = to_mjcf_with(&m, &MjcfOptions::default());
        assert_eq!(count(&e.xml, "<body "), 3);
        // The rocker hangs on the world, the coupler inside the crank.
        let crank = e.xml.find("name=\"crank\"").unwrap();
        let coupler = e.xml.find("name=\"coupler\"").unwrap();
        let rocker = e.xml.find("name=\"rocker\"").unwrap();
        assert!(crank < coupler && coupler < rocker);
        assert!(
            e.xml
                .contains("<connect name=\"close\" body1=\"coupler\" body2=\"rocker\"")
        );
        assert!(
            e.xml
                .contains("solref=\"0.002 1\" solimp=\"0.9999 0.9999 0.001\"")
        );
        let soft = to_mjcf_with(
            &m,
            &MjcfOptions {
                default_solref: true,
                ..MjcfOptions::default()
            },
        );
        assert!(!soft.xml.contains("solref"));
        // Three hinges, refs are the assembled angles (finite, one per joint).
        assert_eq!(count(&e.xml, " ref=\""), 3);
        let joints = mjcf_scalar_joints(&m);
        assert_eq!(joints.len(), 3);
        assert_eq!(joints[0].0, "j1");
    }

    #[test]
    fn urdf_tree_drops_the_cut_and_the_floating_base() {
        let m = excavator();
        assert_eq!(floating_base(&m), m.body_index("carriage"));
        let u = to_urdf_tree(&m);
        assert_eq!(count(&u, "<link "), m.body_count());
        // Every body but the base has a joint; the cut joint is gone.
        assert_eq!(count(&u, "<joint "), m.body_count() - 1);
        assert_eq!(count(&u, "type=\"fixed\""), 3);
        assert_eq!(count(&u, "type=\"revolute\""), 6);
        assert!(!u.contains("link_pin"));
        assert!(!u.contains("type=\"floating\""));
        // Axes "0 -1 0" are written aligned.
        assert!(!u.contains("<axis xyz=\"0 -1 0\""));
        assert!(u.contains("<axis xyz=\"0 1 0\""));
    }

    #[test]
    fn urdf_chains_multi_axis_joints_and_roots_a_fixed_base() {
        let m = Model::from_xml_str(
            "u.xml",
            r#"<machine name="u">
  <body name="a"><inertial mass="1" inertia="0.1 0.1 0.1"/></body>
  <body name="b"><inertial mass="1" inertia="0.1 0.1 0.1"/></body>
  <joint name="ua" type="universal" parent="world" child="a" axis="1 0 0" axis2="0 1 0"/>
  <joint name="cb" type="cylindrical" parent="a" child="b" axis="0 0 1"/>
</machine>"#,
        )
        .unwrap();
        assert_eq!(floating_base(&m), None);
        let u = to_urdf_tree(&m);
        assert!(u.contains("<link name=\"world\"/>"));
        assert_eq!(count(&u, "type=\"revolute\""), 3);
        assert_eq!(count(&u, "type=\"prismatic\""), 1);
        assert!(u.contains("<link name=\"ua__1\"/>") && u.contains("<link name=\"cb__1\"/>"));
        let x = to_mjcf(&m);
        assert!(x.contains("name=\"ua_1\"") && x.contains("name=\"ua_2\""));
        assert!(x.contains("name=\"cb_rot\"") && x.contains("name=\"cb_slide\""));
    }
}
