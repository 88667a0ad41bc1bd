//! Force elements: servos on tree joint coordinates, spring-dampers between markers and
//! loads on a body's marker, resolved to model bodies and dofs.

use super::names::{MarkerRef, Names};
use super::tree::{Mechanism, Tree};
use crate::load::error::{ErrorKind, LoadError};
use crate::load::spec::*;
use crate::model::{Load, Schedule, Servo, SpringDamper};

pub(super) fn servos(spec: &MachineSpec, mech: &Mechanism) -> Result<Vec<Servo>, LoadError> {
    let mut servos = Vec::new();
    for s in &spec.servos {
        let (dof, _, _) = mech.scalar_coordinate(&s.joint, s.coordinate, &s.source)?;
        servos.push(Servo {
            name: s.name.clone(),
            dof,
            channel: s.channel,
            max_speed: s.max_speed,
            gain: s.gain,
            max_effort: s.max_effort,
        });
    }
    Ok(servos)
}

pub(super) fn spring_dampers(
    spec: &MachineSpec,
    names: &Names<'_>,
    tree: &Tree,
) -> Result<Vec<SpringDamper>, LoadError> {
    let model_body = |r: &MarkerRef| tree.model_body(r);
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
    Ok(spring_dampers)
}

pub(super) fn loads(
    spec: &MachineSpec,
    names: &Names<'_>,
    tree: &Tree,
) -> Result<Vec<Load>, LoadError> {
    let model_body = |r: &MarkerRef| tree.model_body(r);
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
    Ok(loads)
}
