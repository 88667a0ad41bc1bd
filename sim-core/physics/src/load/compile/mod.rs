//! Second pass: resolve names, order the kinematic tree, check the topology and produce
//! the flat [`Model`].

use super::error::ErrorKind;
use super::spec::*;
use crate::hydraulics::Circuit;
use crate::model::*;

mod contact;

use crate::mbs;
pub use contact::at as contact_error_at;
use nalgebra::{Isometry3, Matrix3, Vector3};
use std::collections::HashMap;
use std::path::Path;

/// A resolved marker reference: spec body index (None = world) and marker pose.
#[derive(Clone, Copy)]
struct MarkerRef {
    body: Option<usize>,
    pose: Isometry3<f64>,
}

struct Names<'a> {
    spec: &'a MachineSpec,
    body_by_name: HashMap<&'a str, usize>,
}

impl<'a> Names<'a> {
    fn marker(&self, r: &str, src: &Source, what: &'static str) -> Result<MarkerRef, LoadError> {
        let (body, marker) = match r.split_once('.') {
            Some((b, m)) => (b, Some(m)),
            None => (r, None),
        };
        if body == "world" {
            return match marker {
                None => Ok(MarkerRef {
                    body: None,
                    pose: Isometry3::identity(),
                }),
                Some(m) => self
                    .spec
                    .world_markers
                    .iter()
                    .find(|x| x.name == m)
                    .map(|x| MarkerRef {
                        body: None,
                        pose: x.pose,
                    })
                    .ok_or_else(|| {
                        src.error(ErrorKind::UnknownName {
                            what,
                            name: r.to_string(),
                            known: self
                                .spec
                                .world_markers
                                .iter()
                                .map(|x| format!("world.{}", x.name))
                                .collect(),
                        })
                    }),
            };
        }
        let Some(&bi) = self.body_by_name.get(body) else {
            return Err(src.error(ErrorKind::UnknownName {
                what: "body",
                name: body.to_string(),
                known: self.spec.bodies.iter().map(|b| b.name.clone()).collect(),
            }));
        };
        let b = &self.spec.bodies[bi];
        match marker {
            None => Ok(MarkerRef {
                body: Some(bi),
                pose: Isometry3::identity(),
            }),
            Some(m) => b
                .markers
                .iter()
                .find(|x| x.name == m)
                .map(|x| MarkerRef {
                    body: Some(bi),
                    pose: x.pose,
                })
                .ok_or_else(|| {
                    src.error(ErrorKind::UnknownName {
                        what,
                        name: r.to_string(),
                        known: b
                            .markers
                            .iter()
                            .map(|x| format!("{}.{}", b.name, x.name))
                            .collect(),
                    })
                }),
        }
    }
}

fn perpendiculars(axis: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let trial = if axis.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let p1 = axis.cross(&trial).normalize();
    let p2 = axis.cross(&p1);
    (p1, p2)
}

fn check_unique<'a, I>(items: I, what: &'static str) -> Result<(), LoadError>
where
    I: Iterator<Item = (&'a str, &'a Source)>,
{
    let mut seen: HashMap<&str, &Source> = HashMap::new();
    for (name, src) in items {
        if let Some(first) = seen.get(name) {
            return Err(src.error(ErrorKind::DuplicateName {
                what,
                name: name.to_string(),
                first: first.at(),
            }));
        }
        seen.insert(name, src);
    }
    Ok(())
}

/// Compiles a validated description into a `Model`.
pub fn compile(spec: &MachineSpec, source: &Path) -> Result<Model, LoadError> {
    check_unique(
        spec.bodies.iter().map(|b| (b.name.as_str(), &b.source)),
        "body",
    )?;
    if let Some(b) = spec.bodies.iter().find(|b| b.name == "world") {
        return Err(b.source.error(ErrorKind::Invalid(
            "'world' is reserved for the fixed world frame".into(),
        )));
    }
    check_unique(
        spec.joints.iter().map(|j| (j.name.as_str(), &j.source)),
        "joint",
    )?;
    check_unique(
        spec.spring_dampers
            .iter()
            .map(|j| (j.name.as_str(), &j.source))
            .chain(spec.loads.iter().map(|j| (j.name.as_str(), &j.source)))
            .chain(spec.servos.iter().map(|j| (j.name.as_str(), &j.source)))
            .chain(spec.drivers.iter().map(|j| (j.name.as_str(), &j.source))),
        "force element",
    )?;
    let names = Names {
        spec,
        body_by_name: spec
            .bodies
            .iter()
            .enumerate()
            .map(|(i, b)| (b.name.as_str(), i))
            .collect(),
    };

    // Tree joints: exactly one per body, its child.
    let nbs = spec.bodies.len();
    let mut parent_joint: Vec<Option<usize>> = vec![None; nbs];
    let mut resolved: Vec<(MarkerRef, MarkerRef)> = Vec::with_capacity(spec.joints.len());
    for (ji, j) in spec.joints.iter().enumerate() {
        let p = names.marker(&j.parent, &j.source, "parent marker")?;
        let c = names.marker(&j.child, &j.source, "child marker")?;
        resolved.push((p, c));
        if p.body == c.body {
            return Err(j.source.error(ErrorKind::Invalid(format!(
                "joint '{}' connects a body to itself",
                j.name
            ))));
        }
        if j.cut {
            continue;
        }
        let Some(cb) = c.body else {
            return Err(j.source.error(ErrorKind::Invalid(format!(
                "the child of tree joint '{}' is the world; swap parent and child",
                j.name
            ))));
        };
        if let Some(other) = parent_joint[cb] {
            return Err(j.source.error(ErrorKind::JointCycle {
                body: spec.bodies[cb].name.clone(),
                joints: vec![spec.joints[other].name.clone(), j.name.clone()],
            }));
        }
        parent_joint[cb] = Some(ji);
    }
    // Depth-first order from the world; bodies not reached are unattached or on a cycle.
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); nbs + 1]; // index nbs = world
    for (b, pj) in parent_joint.iter().enumerate() {
        if let Some(ji) = pj {
            let p = resolved[*ji].0.body.unwrap_or(nbs);
            children[p].push(b);
        }
    }
    let mut order: Vec<usize> = Vec::with_capacity(nbs);
    let mut stack: Vec<usize> = children[nbs].iter().rev().copied().collect();
    while let Some(b) = stack.pop() {
        order.push(b);
        stack.extend(children[b].iter().rev().copied());
    }
    if order.len() < nbs {
        let missing = (0..nbs).find(|b| !order.contains(b)).unwrap_or(0);
        let body = &spec.bodies[missing];
        return Err(match parent_joint[missing] {
            None => body.source.error(ErrorKind::Unattached {
                body: body.name.clone(),
            }),
            Some(_) => {
                // Walk up the parents to name the joints of the cycle.
                let mut joints = Vec::new();
                let mut b = missing;
                for _ in 0..nbs {
                    let Some(ji) = parent_joint[b] else { break };
                    joints.push(spec.joints[ji].name.clone());
                    match resolved[ji].0.body {
                        Some(p) if p != missing => b = p,
                        _ => break,
                    }
                }
                let first = parent_joint[missing].unwrap_or(0);
                spec.joints[first].source.error(ErrorKind::JointCycle {
                    body: body.name.clone(),
                    joints,
                })
            }
        });
    }
    // Model index of each spec body.
    let mut index_of = vec![0usize; nbs];
    for (k, &b) in order.iter().enumerate() {
        index_of[b] = k + 1;
    }
    let model_body = |r: &MarkerRef| r.body.map(|b| index_of[b]).unwrap_or(0);

    let world_joint = TreeJoint {
        name: "world".into(),
        kind: JointKind::Fixed,
        parent_frame: Isometry3::identity(),
        child_frame_inv: Isometry3::identity(),
        parent_rot: Matrix3::identity(),
        child_inv_rot: Matrix3::identity(),
        parent_rot_identity: true,
        child_rot_identity: true,
        axis: Vector3::z(),
        axis2: Vector3::x(),
        q_adr: 0,
        v_adr: 0,
    };
    let mut bodies = vec![Body {
        name: "world".into(),
        component: "environment".into(),
        parent: 0,
        mass: 0.0,
        com: Vector3::zeros(),
        inertia: Matrix3::zeros(),
        joint: world_joint,
        visuals: Vec::new(),
        collisions: Vec::new(),
    }];
    let mut dofs = Vec::new();
    let mut q0 = Vec::new();
    let mut v0 = Vec::new();
    let mut joint_springs = Vec::new();
    let mut joint_limits = Vec::new();
    let geometry = |(k, g): (usize, &GeometrySpec), kind: &str| Geometry {
        name: g.name.clone().unwrap_or_else(|| format!("{kind}{k}")),
        shape: g.shape.clone(),
        pose: g.pose,
        rgba: g.rgba,
    };
    for &sb in &order {
        let b = &spec.bodies[sb];
        let ji = parent_joint[sb].unwrap_or(0);
        let j = &spec.joints[ji];
        let (p, c) = resolved[ji];
        let q_adr = q0.len();
        let v_adr = v0.len();
        let index = bodies.len();
        // Initial coordinates.
        let mut jq: Vec<f64> = match j.kind {
            JointKind::Spherical => vec![1.0, 0.0, 0.0, 0.0],
            JointKind::Free => vec![0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
            k => vec![0.0; k.nq()],
        };
        if !j.q0.is_empty() {
            jq.copy_from_slice(&j.q0);
            let qo = match j.kind {
                JointKind::Spherical => Some(0),
                JointKind::Free => Some(3),
                _ => None,
            };
            if let Some(o) = qo {
                // Scaled by the largest component first: the norm of huge components
                // overflows.
                let m = jq[o..o + 4].iter().fold(0.0_f64, |m, x| m.max(x.abs()));
                if m < 1e-9 {
                    return Err(j.source.error(ErrorKind::Invalid(
                        "attribute 'q0': the quaternion part is zero".into(),
                    )));
                }
                let n = jq[o..o + 4]
                    .iter()
                    .map(|x| (x / m).powi(2))
                    .sum::<f64>()
                    .sqrt();
                for x in &mut jq[o..o + 4] {
                    *x = *x / m / n;
                }
            }
        }
        q0.extend_from_slice(&jq);
        if j.v0.is_empty() {
            v0.extend(std::iter::repeat_n(0.0, j.kind.nv()));
        } else {
            v0.extend_from_slice(&j.v0);
        }
        for k in 0..j.kind.nv() {
            let child_fixed = match j.kind {
                JointKind::Spherical => true,
                JointKind::Free => k >= 3,
                JointKind::Universal => k == 1,
                _ => false,
            };
            dofs.push(Dof {
                body: index,
                child_fixed,
            });
        }
        for (k, s) in j.springs.iter().enumerate() {
            if let Some(s) = s {
                joint_springs.push(JointSpring {
                    dof: v_adr + k,
                    q_index: q_adr + k,
                    stiffness: s.stiffness,
                    damping: s.damping,
                    rest: s.rest,
                });
            }
        }
        for (k, l) in j.limits.iter().enumerate() {
            if let Some(l) = l {
                joint_limits.push(JointLimit {
                    dof: v_adr + k,
                    q_index: q_adr + k,
                    lower: l.lower,
                    upper: l.upper,
                    stiffness: l.stiffness,
                    damping: l.damping,
                });
            }
        }
        bodies.push(Body {
            name: b.name.clone(),
            component: b.component.clone(),
            parent: model_body(&p),
            mass: b.mass,
            com: b.com,
            inertia: b.inertia,
            joint: TreeJoint {
                name: j.name.clone(),
                kind: j.kind,
                parent_frame: p.pose,
                child_frame_inv: c.pose.inverse(),
                parent_rot: *p.pose.rotation.to_rotation_matrix().matrix(),
                child_inv_rot: *c.pose.inverse().rotation.to_rotation_matrix().matrix(),
                parent_rot_identity: p.pose.rotation.angle() == 0.0,
                child_rot_identity: c.pose.rotation.angle() == 0.0,
                axis: j.axis,
                axis2: j.axis2,
                q_adr,
                v_adr,
            },
            visuals: b
                .visuals
                .iter()
                .enumerate()
                .map(|g| geometry(g, "visual"))
                .collect(),
            collisions: b
                .collisions
                .iter()
                .enumerate()
                .map(|g| geometry(g, "collision"))
                .collect(),
        });
    }
    let mut markers: Vec<Marker> = spec
        .world_markers
        .iter()
        .map(|m| Marker {
            name: m.name.clone(),
            body: 0,
            pose: m.pose,
        })
        .collect();
    for &sb in &order {
        for m in &spec.bodies[sb].markers {
            markers.push(Marker {
                name: m.name.clone(),
                body: index_of[sb],
                pose: m.pose,
            });
        }
    }

    let mean_mass = spec.bodies.iter().map(|b| b.mass).sum::<f64>() / (nbs.max(1) as f64);
    let penalty = |p: &PenaltySpec| Penalty {
        alpha: p
            .alpha
            .or(spec.solver.penalty.alpha)
            .unwrap_or(1e7 * mean_mass.max(1.0)),
        xi: p.xi.or(spec.solver.penalty.xi).unwrap_or(1.0),
        omega: p.omega.or(spec.solver.penalty.omega).unwrap_or(10.0),
    };

    // Cut joints become loop constraints.
    let mut loops = Vec::new();
    let mut nc = 0;
    let mut row_penalty = Vec::new();
    for (ji, j) in spec.joints.iter().enumerate() {
        if !j.cut {
            continue;
        }
        let (p, c) = resolved[ji];
        let rows = j.kind.cut_rows();
        let (perp1, perp2) = perpendiculars(&j.axis);
        let pen = penalty(&j.penalty);
        let (ba, bb) = (model_body(&p), model_body(&c));
        loops.push(LoopConstraint {
            common_ancestor: common_ancestor(&bodies, ba, bb),
            name: j.name.clone(),
            kind: j.kind,
            body_a: model_body(&p),
            frame_a: p.pose,
            rot_a: *p.pose.rotation.to_rotation_matrix().matrix(),
            rot_b: *c.pose.rotation.to_rotation_matrix().matrix(),
            body_b: model_body(&c),
            frame_b: c.pose,
            axis: j.axis,
            perp1,
            perp2,
            axis2: j.axis2,
            length: j.length.unwrap_or(-1.0),
            first_row: nc,
            rows,
            penalty: pen,
        });
        row_penalty.extend(std::iter::repeat_n(pen, rows));
        nc += rows;
    }

    let scalar_coordinate =
        |joint: &str, coordinate: usize, src: &Source| -> Result<(usize, usize, f64), LoadError> {
            let Some(bi) = bodies
                .iter()
                .skip(1)
                .position(|b| b.joint.name == joint)
                .map(|i| i + 1)
            else {
                return Err(src.error(ErrorKind::UnknownName {
                    what: "tree joint",
                    name: joint.to_string(),
                    known: bodies[1..].iter().map(|b| b.joint.name.clone()).collect(),
                }));
            };
            let tj = &bodies[bi].joint;
            if !tj.kind.scalar_coordinates() {
                return Err(src.error(ErrorKind::Invalid(format!(
                    "joint '{joint}' is {}; this needs a joint with scalar coordinates",
                    tj.kind.name()
                ))));
            }
            if coordinate >= tj.kind.nv() {
                return Err(src.error(ErrorKind::OutOfRange {
                    attribute: "coordinate".into(),
                    value: coordinate as f64,
                    requirement: "must name one of the joint's coordinates (from 0)",
                }));
            }
            Ok((
                tj.v_adr + coordinate,
                tj.q_adr + coordinate,
                q0[tj.q_adr + coordinate],
            ))
        };

    let mut drivers = Vec::new();
    for d in &spec.drivers {
        let (dof, q_index, start) = scalar_coordinate(&d.joint, d.coordinate, &d.source)?;
        let pen = penalty(&d.penalty);
        drivers.push(Driver {
            name: d.name.clone(),
            dof,
            q_index,
            start,
            speed: d.speed,
            row: nc,
            penalty: pen,
        });
        row_penalty.push(pen);
        nc += 1;
    }
    let mut servos = Vec::new();
    for s in &spec.servos {
        let (dof, _, _) = scalar_coordinate(&s.joint, s.coordinate, &s.source)?;
        servos.push(Servo {
            name: s.name.clone(),
            dof,
            channel: s.channel,
            max_speed: s.max_speed,
            gain: s.gain,
            max_effort: s.max_effort,
        });
    }
    let mut spring_dampers = Vec::new();
    for s in &spec.spring_dampers {
        let a = names.marker(&s.a, &s.source, "marker")?;
        let b = names.marker(&s.b, &s.source, "marker")?;
        if a.body == b.body {
            return Err(s
                .source
                .error(ErrorKind::Invalid("both ends are on the same body".into())));
        }
        spring_dampers.push(SpringDamper {
            name: s.name.clone(),
            body_a: model_body(&a),
            point_a: a.pose.translation.vector,
            body_b: model_body(&b),
            point_b: b.pose.translation.vector,
            stiffness: s.stiffness,
            damping: s.damping,
            rest_length: s.rest_length.unwrap_or(-1.0),
        });
    }
    let mut loads = Vec::new();
    for l in &spec.loads {
        let m = names.marker(&l.marker, &l.source, "marker")?;
        if m.body.is_none() {
            return Err(l.source.error(ErrorKind::Invalid(
                "a load on the world does nothing; put it on a body's marker".into(),
            )));
        }
        loads.push(Load {
            name: l.name.clone(),
            body: model_body(&m),
            frame: m.pose,
            torque: l.torque,
            value: l.value,
            local: l.local,
            schedule: l.schedule.as_ref().map(|s| Schedule {
                times: s.times.clone(),
                values: s.values.clone(),
            }),
        });
    }

    let marker = |r: &str, src: &Source| -> Result<(usize, Vector3<f64>), LoadError> {
        let m = names.marker(r, src, "marker")?;
        Ok((model_body(&m), m.pose.translation.vector))
    };
    let hydraulics = compile_hydraulics(spec, &marker, &scalar_coordinate)?;
    bodies[0].visuals = spec
        .world_visuals
        .iter()
        .enumerate()
        .map(|g| geometry(g, "visual"))
        .collect();
    bodies[0].collisions = spec
        .world_collisions
        .iter()
        .enumerate()
        .map(|g| geometry(g, "collision"))
        .collect();
    let contact = contact::compile(spec, &bodies)?;

    let mut model = Model {
        name: spec.name.clone(),
        source: source.to_path_buf(),
        timestep: spec.solver.timestep,
        integrator: spec.solver.integrator,
        projection: spec.solver.projection,
        projection_tolerance: spec.solver.projection_tolerance,
        projection_iterations: spec.solver.projection_iterations,
        gravity: spec.gravity,
        nq: q0.len(),
        nv: v0.len(),
        nc,
        bodies,
        dofs,
        markers,
        loops,
        drivers,
        joint_springs,
        joint_limits,
        spring_dampers,
        loads,
        servos,
        slots: spec
            .slots
            .iter()
            .map(|s| Slot {
                name: s.name.clone(),
                variants: s.variants.iter().map(|(n, _)| n.clone()).collect(),
                default: s.default.clone(),
                chosen: s.chosen.clone(),
            })
            .collect(),
        q0,
        v0,
        row_penalty,
        hydraulics,
        contact,
    };
    if model.nv == 0 {
        // Every body is welded by a fixed joint; parse rejects a machine with no body.
        let kind = ErrorKind::Invalid(
            "the machine has no degree of freedom (every body hangs on a fixed joint)".into(),
        );
        return Err(match order.first() {
            Some(&b) => spec.bodies[b].source.error(kind),
            None => LoadError {
                location: Location::file_only(source),
                element: "machine".into(),
                kind,
            },
        });
    }
    fill_initial_lengths(&mut model);
    let parent: Vec<usize> = model.bodies.iter().map(|b| b.parent).collect();
    let dofs: Vec<(usize, usize)> = model
        .bodies
        .iter()
        .map(|b| (b.joint.v_adr, b.joint.kind.nv()))
        .collect();
    model.hydraulics.resolve_paths(&parent, &dofs);
    check_cylinder_strokes(&model, spec)?;
    Ok(model)
}

/// The deepest body on both paths to the world.
fn common_ancestor(bodies: &[Body], a: usize, b: usize) -> usize {
    let path = |mut x: usize| {
        let mut p = vec![x];
        while x != 0 {
            x = bodies[x].parent;
            p.push(x);
        }
        p
    };
    let pa = path(a);
    path(b).into_iter().find(|x| pa.contains(x)).unwrap_or(0)
}

/// Rest lengths and rod lengths left open take the distance in the initial configuration.
fn fill_initial_lengths(model: &mut Model) {
    let mut data = crate::data::Data::unassembled(model);
    mbs::kinematics::positions(model, &mut data);
    let world_point = |data: &crate::data::Data, body: usize, p: &Vector3<f64>| {
        data.body_pos[body] + data.body_rot[body] * p
    };
    for l in &mut model.loops {
        if l.kind == JointKind::Distance && l.length < 0.0 {
            let a = world_point(&data, l.body_a, &l.frame_a.translation.vector);
            let b = world_point(&data, l.body_b, &l.frame_b.translation.vector);
            l.length = (b - a).norm();
        }
    }
    for s in &mut model.spring_dampers {
        if s.rest_length < 0.0 {
            let a = world_point(&data, s.body_a, &s.point_a);
            let b = world_point(&data, s.body_b, &s.point_b);
            s.rest_length = (b - a).norm();
        }
    }
}

/// A connectable end of the circuit: a component's port or a node element.
#[derive(Debug, Clone, Copy)]
struct Vertex {
    element: usize,
    /// Index into the element's ports; `None` for a node element.
    port: Option<usize>,
    kind: PortKind,
}

fn find_root(parent: &mut [usize], mut v: usize) -> usize {
    while parent[v] != v {
        parent[v] = parent[parent[v]];
        v = parent[v];
    }
    v
}

/// Resolves a marker reference to (model body, point in the body frame).
type MarkerResolver<'a> = &'a dyn Fn(&str, &Source) -> Result<(usize, Vector3<f64>), LoadError>;
/// Resolves (joint, coordinate) to (dof, q index, q0).
type CoordinateResolver<'a> =
    &'a dyn Fn(&str, usize, &Source) -> Result<(usize, usize, f64), LoadError>;

/// Resolves the `<hydraulics>` elements and `<connect>`s into a [`Circuit`]: one node per
/// group of connected ports, every port connected exactly once, kinds matching.
fn compile_hydraulics(
    spec: &MachineSpec,
    marker: MarkerResolver<'_>,
    coordinate: CoordinateResolver<'_>,
) -> Result<Circuit, LoadError> {
    use crate::hydraulics::{self as hy, Element, Link, LinkLaw, Net, Signal};
    let hs = &spec.hydraulics;
    let fluid = hs.fluid.as_ref().map(|(f, _)| *f).unwrap_or_default();
    let h = spec.solver.timestep;
    if hs.elements.is_empty() && hs.connects.is_empty() {
        return Ok(Circuit {
            fluid,
            ..Circuit::default()
        });
    }
    if spec.solver.integrator != IntegratorKind::SemiImplicitEuler {
        let src = hs
            .source
            .clone()
            .unwrap_or_else(|| hs.elements[0].source.clone());
        return Err(src.error(ErrorKind::Invalid(
            "hydraulics need integrator=\"semi_implicit_euler\": the pressure step is coupled to the mechanism's velocity update (see hydraulics module doc)".into(),
        )));
    }
    check_unique(
        hs.elements.iter().map(|e| (e.name.as_str(), &e.source)),
        "hydraulic element",
    )?;
    let elements = &hs.elements;
    let ports: Vec<Vec<(&'static str, PortKind)>> =
        elements.iter().map(|e| e.kind.ports()).collect();
    let mut vertices = Vec::new();
    let mut first_vertex = Vec::with_capacity(elements.len());
    for (i, e) in elements.iter().enumerate() {
        first_vertex.push(vertices.len());
        match e.kind.node_kind() {
            Some(kind) => vertices.push(Vertex {
                element: i,
                port: None,
                kind,
            }),
            None => {
                for (p, (_, kind)) in ports[i].iter().enumerate() {
                    vertices.push(Vertex {
                        element: i,
                        port: Some(p),
                        kind: *kind,
                    });
                }
            }
        }
    }
    let label = |v: &Vertex| match v.port {
        None => elements[v.element].name.clone(),
        Some(p) => format!("{}.{}", elements[v.element].name, ports[v.element][p].0),
    };
    let by_name: HashMap<&str, usize> = elements
        .iter()
        .enumerate()
        .map(|(i, e)| (e.name.as_str(), i))
        .collect();
    let resolve =
        |r: &str, src: &Source| -> Result<usize, LoadError> {
            let (name, port) = match r.split_once('.') {
                Some((n, p)) => (n, Some(p)),
                None => (r, None),
            };
            let Some(&i) = by_name.get(name) else {
                return Err(src.error(ErrorKind::UnknownName {
                    what: "hydraulic element",
                    name: name.to_string(),
                    known: elements.iter().map(|e| e.name.clone()).collect(),
                }));
            };
            let e = &elements[i];
            match (e.kind.node_kind(), port) {
            (Some(_), None) => Ok(first_vertex[i]),
            (Some(_), Some(p)) => Err(src.error(ErrorKind::Invalid(format!(
                "'{name}' is a {} and has no ports: connect it by its name alone, not '{name}.{p}'",
                e.kind.element()
            )))),
            (None, None) => Err(src.error(ErrorKind::Invalid(format!(
                "'{name}' is a {}: name one of its ports ({})",
                e.kind.element(),
                ports[i]
                    .iter()
                    .map(|(p, _)| format!("{name}.{p}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            )))),
            (None, Some(p)) => match ports[i].iter().position(|(n, _)| *n == p) {
                Some(k) => Ok(first_vertex[i] + k),
                None => Err(src.error(ErrorKind::UnknownName {
                    what: "port",
                    name: r.to_string(),
                    known: ports[i].iter().map(|(n, _)| format!("{name}.{n}")).collect(),
                })),
            },
        }
        };
    let nvx = vertices.len();
    let mut parent: Vec<usize> = (0..nvx).collect();
    let mut first_connect: Vec<Option<&Source>> = vec![None; nvx];
    // The tank (pressure, element) each group holds, to catch two joined at once.
    let mut tank_of: Vec<Option<(f64, usize)>> = vertices
        .iter()
        .map(|v| match elements[v.element].kind {
            HydraulicKind::Tank(p) => Some((p, v.element)),
            _ => None,
        })
        .collect();
    for conn in &hs.connects {
        let va = resolve(&conn.from, &conn.source)?;
        let vb = resolve(&conn.to, &conn.source)?;
        if va == vb {
            return Err(conn.source.error(ErrorKind::Invalid(format!(
                "'{}' is connected to itself",
                conn.from
            ))));
        }
        for v in [va, vb] {
            if vertices[v].port.is_some()
                && let Some(first) = first_connect[v]
            {
                return Err(conn.source.error(ErrorKind::Invalid(format!(
                    "port '{}' is connected twice (first at {}); a port takes exactly one connection, join more through a <volume> or <hose>",
                    label(&vertices[v]),
                    first.at()
                ))));
            }
            if first_connect[v].is_none() {
                first_connect[v] = Some(&conn.source);
            }
        }
        let (ka, kb) = (vertices[va].kind, vertices[vb].kind);
        if ka != kb {
            return Err(conn.source.error(ErrorKind::Invalid(format!(
                "cannot connect {} port '{}' to {} port '{}'",
                ka.name(),
                label(&vertices[va]),
                kb.name(),
                label(&vertices[vb])
            ))));
        }
        let (ra, rb) = (find_root(&mut parent, va), find_root(&mut parent, vb));
        if ra != rb {
            if let (Some((pa, ea)), Some((pb, eb))) = (tank_of[ra], tank_of[rb])
                && pa != pb
            {
                return Err(conn.source.error(ErrorKind::Invalid(format!(
                    "this joins tanks '{}' ({pa} Pa) and '{}' ({pb} Pa) into one node",
                    elements[ea].name, elements[eb].name
                ))));
            }
            parent[rb] = ra;
            tank_of[ra] = tank_of[ra].or(tank_of[rb]);
        }
    }
    for (v, vx) in vertices.iter().enumerate() {
        if first_connect[v].is_none() {
            let e = &elements[vx.element];
            let what = match vx.port {
                Some(_) => format!("port '{}' is not connected", label(vx)),
                None => format!("{} '{}' is connected to nothing", e.kind.element(), e.name),
            };
            return Err(e.source.error(ErrorKind::Invalid(what)));
        }
    }
    // Groups of connected vertices, in order of first appearance.
    let mut group_of = vec![usize::MAX; nvx];
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for v in 0..nvx {
        let r = find_root(&mut parent, v);
        if group_of[r] == usize::MAX {
            group_of[r] = groups.len();
            groups.push(Vec::new());
        }
        group_of[v] = group_of[r];
        groups[group_of[r]].push(v);
    }
    let group_source = |g: usize| -> Source {
        groups[g]
            .iter()
            .find_map(|&v| first_connect[v])
            .cloned()
            .unwrap_or_else(|| elements[vertices[groups[g][0]].element].source.clone())
    };
    // Oil groups become nets: free ones first, then tanks.
    let mut net_of_group = vec![usize::MAX; groups.len()];
    let mut free_nets: Vec<(usize, Net)> = Vec::new();
    let mut tank_nets: Vec<(usize, Net)> = Vec::new();
    for (g, members) in groups.iter().enumerate() {
        if vertices[members[0]].kind != PortKind::Oil {
            continue;
        }
        let mut net = Net {
            name: members
                .iter()
                .map(|v| label(&vertices[*v]))
                .collect::<Vec<_>>()
                .join(" + "),
            volume: 0.0,
            wall_compliance: 0.0,
            initial_pressure: 0.0,
            tank: None,
        };
        let mut tank: Option<(f64, &str)> = None;
        let mut initial: Option<(f64, &str)> = None;
        let mut chamber = false;
        for &v in members {
            let e = &elements[vertices[v].element];
            match &e.kind {
                HydraulicKind::Tank(p) => match tank {
                    Some((q, other)) if q != *p => {
                        return Err(group_source(g).error(ErrorKind::Invalid(format!(
                            "tanks '{other}' ({q} Pa) and '{}' ({p} Pa) are connected to each other",
                            e.name
                        ))));
                    }
                    _ => tank = Some((*p, &e.name)),
                },
                HydraulicKind::Volume(vol) => {
                    net.volume += vol.volume;
                    net.wall_compliance += vol.wall_compliance();
                    if let Some(p) = vol.initial_pressure {
                        match initial {
                            Some((q, other)) if q != p => {
                                return Err(e.source.error(ErrorKind::Invalid(format!(
                                    "initial_pressure {p} differs from {q} of '{other}', which is in the same node"
                                ))));
                            }
                            _ => initial = Some((p, &e.name)),
                        }
                    }
                }
                HydraulicKind::Cylinder { .. } => chamber = true,
                HydraulicKind::Motor { params, .. } => net.volume += params.port_volume,
                _ => {}
            }
        }
        net.initial_pressure = initial.map_or(0.0, |(p, _)| p);
        match tank {
            Some((p, _)) => {
                net.tank = Some(p);
                tank_nets.push((g, net));
            }
            None => {
                if net.volume <= 0.0 && !chamber {
                    return Err(group_source(g).error(ErrorKind::Invalid(format!(
                        "the oil node joining {} has no volume: connect a <volume> or <hose> to it",
                        net.name
                    ))));
                }
                free_nets.push((g, net));
            }
        }
    }
    let free = free_nets.len();
    let mut nets = Vec::with_capacity(free + tank_nets.len());
    for (g, net) in free_nets.into_iter().chain(tank_nets) {
        net_of_group[g] = nets.len();
        nets.push(net);
    }
    // Signal lines and shafts.
    let mut signal_of_group = vec![usize::MAX; groups.len()];
    let mut signals = Vec::new();
    let engines: Vec<usize> = (0..elements.len())
        .filter(|&i| matches!(elements[i].kind, HydraulicKind::Engine(_)))
        .collect();
    if let Some(&second) = engines.get(1) {
        return Err(elements[second].source.error(ErrorKind::Invalid(format!(
            "a second engine '{}' (first '{}'): a machine has one engine",
            elements[second].name, elements[engines[0]].name
        ))));
    }
    for (g, members) in groups.iter().enumerate() {
        let kind = vertices[members[0]].kind;
        let count = |k: &str| {
            members
                .iter()
                .filter(|&&v| elements[vertices[v].element].kind.element() == k)
                .count()
        };
        match kind {
            PortKind::Signal => {
                if count("valve") == 0 || count("pump") == 0 {
                    return Err(group_source(g).error(ErrorKind::Invalid(format!(
                        "the LS signal joining {} needs at least one valve with ls=\"true\" and one load-sensing pump",
                        members.iter().map(|v| label(&vertices[*v])).collect::<Vec<_>>().join(", ")
                    ))));
                }
                let name = members
                    .iter()
                    .find(|&&v| vertices[v].port.is_none())
                    .map_or_else(|| label(&vertices[members[0]]), |v| label(&vertices[*v]));
                signal_of_group[g] = signals.len();
                signals.push(Signal {
                    name,
                    sources: Vec::new(),
                });
            }
            PortKind::Shaft => {
                if count("engine") == 0 {
                    return Err(group_source(g).error(ErrorKind::Invalid(format!(
                        "the shaft of {} is connected to no engine",
                        members
                            .iter()
                            .map(|v| label(&vertices[*v]))
                            .collect::<Vec<_>>()
                            .join(", ")
                    ))));
                }
            }
            PortKind::Oil => {}
        }
    }
    let net_at = |e: usize, port: usize| net_of_group[group_of[first_vertex[e] + port]];
    let signal_at = |e: usize, port: usize| signal_of_group[group_of[first_vertex[e] + port]];
    let mut circuit = Circuit {
        fluid,
        nets,
        free,
        signals,
        ..Circuit::default()
    };
    let mut pending_valve_links: Vec<(String, usize, usize, LinkLaw)> = Vec::new();
    for (i, e) in elements.iter().enumerate() {
        let port = |name: &str| ports[i].iter().position(|(n, _)| *n == name).unwrap_or(0);
        let two_terminal = match &e.kind {
            HydraulicKind::Orifice(o) => Some(LinkLaw::Orifice(*o)),
            HydraulicKind::Relief(r) => Some(LinkLaw::Relief(*r)),
            HydraulicKind::Check(c) => Some(LinkLaw::Check(*c)),
            _ => None,
        };
        if let Some(law) = two_terminal {
            circuit.links.push(Link::new(
                e.name.clone(),
                net_at(i, port("in")),
                net_at(i, port("out")),
                law,
                &circuit.valves,
            ));
            circuit.elements.push(Element {
                name: e.name.clone(),
                kind: e.kind.element(),
                index: circuit.links.len() - 1,
            });
            continue;
        }
        let (kind, index) = match &e.kind {
            HydraulicKind::Volume(v) => {
                circuit
                    .volumes
                    .push((v.clone(), net_of_group[group_of[first_vertex[i]]]));
                ("volume", circuit.volumes.len() - 1)
            }
            HydraulicKind::Tank(p) => {
                circuit.tanks.push((
                    hy::Tank {
                        name: e.name.clone(),
                        pressure: *p,
                    },
                    net_of_group[group_of[first_vertex[i]]],
                ));
                ("tank", circuit.tanks.len() - 1)
            }
            HydraulicKind::Signal => ("signal", signal_of_group[group_of[first_vertex[i]]]),
            HydraulicKind::Valve(params) => {
                let v = circuit.valves.len();
                let valve = hy::Valve {
                    name: e.name.clone(),
                    params: *params,
                    p: net_at(i, port("P")),
                    t: net_at(i, port("T")),
                    a: net_at(i, port("A")),
                    b: net_at(i, port("B")),
                    spool_decay: (-h / params.tau).exp(),
                };
                for &path in params.paths() {
                    use hy::valve::Path;
                    let (a, b) = match path {
                        Path::PA => (valve.p, valve.a),
                        Path::PB => (valve.p, valve.b),
                        Path::AT => (valve.a, valve.t),
                        Path::BT => (valve.b, valve.t),
                        Path::PT => (valve.p, valve.t),
                    };
                    pending_valve_links.push((
                        format!("{}.{path:?}", e.name),
                        a,
                        b,
                        LinkLaw::Valve { valve: v, path },
                    ));
                }
                if params.load_sensing {
                    let s = signal_at(i, port("LS"));
                    circuit.signals[s].sources.push(v);
                }
                circuit.valves.push(valve);
                for (name, a, b, law) in pending_valve_links.drain(..) {
                    circuit
                        .links
                        .push(Link::new(name, a, b, law, &circuit.valves));
                }
                ("valve", v)
            }
            HydraulicKind::Orifice(_) | HydraulicKind::Relief(_) | HydraulicKind::Check(_) => {
                continue;
            }
            HydraulicKind::Pump(params) => {
                let (inlet, outlet) = (net_at(i, port("in")), net_at(i, port("out")));
                let signal = match params.control {
                    hy::pump::Control::LoadSensing { .. } => Some(signal_at(i, port("LS"))),
                    hy::pump::Control::Fixed => None,
                };
                if params.leakage > 0.0 {
                    circuit.links.push(Link::new(
                        format!("{}.leak", e.name),
                        outlet,
                        inlet,
                        LinkLaw::Leak {
                            coefficient: params.leakage,
                        },
                        &circuit.valves,
                    ));
                }
                circuit.pumps.push(hy::Pump {
                    name: e.name.clone(),
                    params: *params,
                    inlet,
                    outlet,
                    signal,
                });
                ("pump", circuit.pumps.len() - 1)
            }
            HydraulicKind::Engine(params) => {
                circuit.engine = Some(hy::Engine {
                    name: e.name.clone(),
                    params: params.clone(),
                });
                ("engine", 0)
            }
            HydraulicKind::Cylinder { a, b, params } => {
                let (body_a, point_a) = marker(a, &e.source)?;
                let (body_b, point_b) = marker(b, &e.source)?;
                if body_a == body_b {
                    return Err(e.source.error(ErrorKind::Invalid(format!(
                        "cylinder '{}' has both ends on the same body",
                        e.name
                    ))));
                }
                let cyl = hy::Cylinder {
                    name: e.name.clone(),
                    params: params.clone(),
                    body_a,
                    point_a,
                    body_b,
                    point_b,
                    a: net_at(i, port("A")),
                    b: net_at(i, port("B")),
                    dofs_a: Vec::new(),
                    dofs_b: Vec::new(),
                };
                let leak = params.leakage_coefficient();
                if leak > 0.0 {
                    circuit.links.push(Link::new(
                        format!("{}.leak", e.name),
                        cyl.a,
                        cyl.b,
                        LinkLaw::Leak { coefficient: leak },
                        &circuit.valves,
                    ));
                }
                circuit.cylinders.push(cyl);
                ("cylinder", circuit.cylinders.len() - 1)
            }
            HydraulicKind::Motor {
                joint,
                coordinate: k,
                params,
            } => {
                let (dof, q_index, _) = coordinate(joint, *k, &e.source)?;
                let m = hy::Motor {
                    name: e.name.clone(),
                    params: *params,
                    dof,
                    q_index,
                    a: net_at(i, port("A")),
                    b: net_at(i, port("B")),
                };
                if params.leakage > 0.0 {
                    circuit.links.push(Link::new(
                        format!("{}.leak", e.name),
                        m.a,
                        m.b,
                        LinkLaw::Leak {
                            coefficient: params.leakage,
                        },
                        &circuit.valves,
                    ));
                }
                circuit.motors.push(m);
                ("motor", circuit.motors.len() - 1)
            }
        };
        circuit.elements.push(Element {
            name: e.name.clone(),
            kind,
            index,
        });
    }
    for (v, vx) in vertices.iter().enumerate() {
        if vx.kind == PortKind::Oil {
            circuit.ports.push((label(vx), net_of_group[group_of[v]]));
        }
    }
    circuit.finalize();
    Ok(circuit)
}

/// Every cylinder must start inside its stroke (pins at `q0`, loops not yet closed, so a
/// little slack): outside it the end springs would throw the machine apart.
fn check_cylinder_strokes(model: &Model, spec: &MachineSpec) -> Result<(), LoadError> {
    if model.hydraulics.cylinders.is_empty() {
        return Ok(());
    }
    let mut data = crate::data::Data::unassembled(model);
    mbs::kinematics::positions(model, &mut data);
    for cyl in &model.hydraulics.cylinders {
        let pa = data.body_pos[cyl.body_a] + data.body_rot[cyl.body_a] * cyl.point_a;
        let pb = data.body_pos[cyl.body_b] + data.body_rot[cyl.body_b] * cyl.point_b;
        let len = (pb - pa).norm();
        let p = &cyl.params;
        let x = len - p.attachment_length;
        let slack = 0.05 * p.stroke_max;
        if x < -slack || x > p.stroke_max + slack {
            let src = spec
                .hydraulics
                .elements
                .iter()
                .find(|e| e.name == cyl.name)
                .map(|e| e.source.clone());
            let kind = ErrorKind::Invalid(format!(
                "cylinder '{}': its pins are {len:.4} m apart at q0, a stroke of {x:.4} m outside [0, {}] (attachment_length {} m)",
                cyl.name, p.stroke_max, p.attachment_length
            ));
            return Err(match src {
                Some(s) => s.error(kind),
                None => LoadError {
                    location: Location::file_only(&model.source),
                    element: "hydraulics".into(),
                    kind,
                },
            });
        }
    }
    Ok(())
}
