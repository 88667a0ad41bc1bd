//! Names across the machine: bodies, joints and force elements each unique, and marker
//! references (`body`, `body.marker`, `world`, `world.marker`) resolved to spec bodies.

use crate::load::error::{ErrorKind, LoadError};
use crate::load::spec::*;
use nalgebra::Isometry3;
use std::collections::HashMap;

/// A resolved marker reference: spec body index (None = world) and marker pose.
#[derive(Clone, Copy)]
pub(super) struct MarkerRef {
    pub(super) body: Option<usize>,
    pub(super) pose: Isometry3<f64>,
}

/// Bodies and markers indexed by name: every reference resolved in constant time (issue 18:
/// a linear search per reference made loading quadratic in the markers).
pub(super) struct Names<'a> {
    spec: &'a MachineSpec,
    body_by_name: HashMap<&'a str, usize>,
    world_markers: HashMap<&'a str, usize>,
    body_markers: Vec<HashMap<&'a str, usize>>,
}

impl<'a> Names<'a> {
    pub(super) fn new(spec: &'a MachineSpec) -> Names<'a> {
        let index = |markers: &'a [MarkerSpec]| {
            markers
                .iter()
                .enumerate()
                .map(|(i, m)| (m.name.as_str(), i))
                .collect::<HashMap<_, _>>()
        };
        Names {
            spec,
            body_by_name: spec
                .bodies
                .iter()
                .enumerate()
                .map(|(i, b)| (b.name.as_str(), i))
                .collect(),
            world_markers: index(&spec.world_markers),
            body_markers: spec.bodies.iter().map(|b| index(&b.markers)).collect(),
        }
    }

    pub(super) fn marker(
        &self,
        r: &str,
        src: &Source,
        what: &'static str,
    ) -> Result<MarkerRef, LoadError> {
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
                    .world_markers
                    .get(m)
                    .map(|&i| &self.spec.world_markers[i])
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
            Some(m) => self.body_markers[bi]
                .get(m)
                .map(|&i| &b.markers[i])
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

pub(super) fn check_unique<'a, I>(items: I, what: &'static str) -> Result<(), LoadError>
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

/// Bodies (`world` is reserved), joints and force elements: each name once.
pub(super) fn check_names(spec: &MachineSpec) -> Result<(), LoadError> {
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
    Ok(())
}
