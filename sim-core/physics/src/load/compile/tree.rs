//! The kinematic tree: one tree joint per body, the depth-first order from the world, and
//! the model's bodies (tree joints, initial coordinates, dofs, joint springs and limits),
//! markers and geometry in that order.

use super::names::{MarkerRef, Names};
use crate::load::error::{ErrorKind, LoadError};
use crate::load::spec::*;
use crate::model::{Body, Dof, Geometry, JointLimit, JointSpring, Marker, TreeJoint};
use nalgebra::{Isometry3, Matrix3, Vector3};

/// The tree joints, resolved and ordered.
pub(super) struct Tree {
    /// The tree joint of each spec body (the one whose child it is).
    pub(super) parent_joint: Vec<Option<usize>>,
    /// The (parent, child) markers of each spec joint.
    pub(super) resolved: Vec<(MarkerRef, MarkerRef)>,
    /// The spec bodies in depth-first order from the world.
    pub(super) order: Vec<usize>,
    /// Model index of each spec body.
    pub(super) index_of: Vec<usize>,
}

impl Tree {
    /// The model body of a resolved marker (0 = world).
    pub(super) fn model_body(&self, r: &MarkerRef) -> usize {
        r.body.map(|b| self.index_of[b]).unwrap_or(0)
    }
}

/// Orders the tree: exactly one tree joint per body, every body reached from the world.
pub(super) fn order(spec: &MachineSpec, names: &Names<'_>) -> Result<Tree, LoadError> {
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
    Ok(Tree {
        parent_joint,
        resolved,
        order,
        index_of,
    })
}

/// The model's bodies in tree order (the world first) and their coordinates.
pub(super) struct Mechanism {
    pub(super) bodies: Vec<Body>,
    pub(super) dofs: Vec<Dof>,
    pub(super) q0: Vec<f64>,
    pub(super) v0: Vec<f64>,
    pub(super) joint_springs: Vec<JointSpring>,
    pub(super) joint_limits: Vec<JointLimit>,
}

/// A spec geometry as the model's, named `{kind}{k}` if it has no name.
pub(super) fn geometry((k, g): (usize, &GeometrySpec), kind: &str) -> Geometry {
    Geometry {
        name: g.name.clone().unwrap_or_else(|| format!("{kind}{k}")),
        shape: g.shape.clone(),
        pose: g.pose,
        rgba: g.rgba,
    }
}

/// The bodies in tree order with their tree joints, initial coordinates (quaternions
/// normalized), dofs, joint springs and limits.
pub(super) fn bodies(spec: &MachineSpec, tree: &Tree) -> Result<Mechanism, LoadError> {
    let model_body = |r: &MarkerRef| tree.model_body(r);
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
    for &sb in &tree.order {
        let b = &spec.bodies[sb];
        let ji = tree.parent_joint[sb].unwrap_or(0);
        let j = &spec.joints[ji];
        let (p, c) = tree.resolved[ji];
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
    Ok(Mechanism {
        bodies,
        dofs,
        q0,
        v0,
        joint_springs,
        joint_limits,
    })
}

impl Mechanism {
    /// Resolves (joint, coordinate) of a tree joint with scalar coordinates to (dof, q index,
    /// q0).
    pub(super) fn scalar_coordinate(
        &self,
        joint: &str,
        coordinate: usize,
        src: &Source,
    ) -> Result<(usize, usize, f64), LoadError> {
        let bodies = &self.bodies;
        let q0 = &self.q0;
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
    }
}

/// The world's markers, then each body's, in tree order.
pub(super) fn markers(spec: &MachineSpec, tree: &Tree) -> Vec<Marker> {
    let mut markers: Vec<Marker> = spec
        .world_markers
        .iter()
        .map(|m| Marker {
            name: m.name.clone(),
            body: 0,
            pose: m.pose,
        })
        .collect();
    for &sb in &tree.order {
        for m in &spec.bodies[sb].markers {
            markers.push(Marker {
                name: m.name.clone(),
                body: tree.index_of[sb],
                pose: m.pose,
            });
        }
    }
    markers
}

/// The environment's visuals and collision shapes, on the world body.
pub(super) fn world_geometry(spec: &MachineSpec, world: &mut Body) {
    world.visuals = spec
        .world_visuals
        .iter()
        .enumerate()
        .map(|g| geometry(g, "visual"))
        .collect();
    world.collisions = spec
        .world_collisions
        .iter()
        .enumerate()
        .map(|g| geometry(g, "collision"))
        .collect();
}
