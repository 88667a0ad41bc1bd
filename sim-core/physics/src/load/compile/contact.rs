//! Resolves the contact description ([`ContactSpec`], the bodies' `<collision>`s and the
//! environment's) into a [`ContactModel`]: geometries in body order, materials, pairs with
//! their references expanded, the terrain, tires, soil and bucket.
//!
//! Geometry names in the compiled model are `body.geometry` (`world.geometry` for the
//! environment's shapes, `world.NAME` for the terrain).

use crate::contact::{ContactError, ContactModel, ContactModelBuilder, MeshUse, ShapeDesc};
use crate::load::error::{ErrorKind, LoadError};
use crate::load::limits::MAX_CONTACT_PAIRS;
use crate::load::mesh::shape_desc;
use crate::load::spec::*;
use crate::model::Body;
use crate::terrain::bucket::{BucketSpec, SoilModel};
use crate::terrain::soil::Soil;
use nalgebra::Isometry3;

/// A contact set-up error as a load error at the element that described the item.
pub fn at(e: &ContactError, source: &Source) -> LoadError {
    source.error(ErrorKind::Invalid(e.to_string()))
}

/// The `<collision>` elements of a body, for their sources.
fn collision_sources<'a>(spec: &'a MachineSpec, body: &Body) -> Vec<&'a Source> {
    if body.name == "world" {
        return spec.world_collisions.iter().map(|g| &g.source).collect();
    }
    spec.bodies
        .iter()
        .find(|b| b.name == body.name)
        .map(|b| b.collisions.iter().map(|g| &g.source).collect())
        .unwrap_or_default()
}

fn body_index(
    bodies: &[Body],
    name: &str,
    src: &Source,
    what: &'static str,
) -> Result<usize, LoadError> {
    bodies
        .iter()
        .position(|b| b.name == name && name != "world")
        .ok_or_else(|| {
            src.error(ErrorKind::UnknownName {
                what,
                name: name.to_string(),
                known: bodies[1..].iter().map(|b| b.name.clone()).collect(),
            })
        })
}

pub fn compile(spec: &MachineSpec, bodies: &[Body]) -> Result<ContactModel, LoadError> {
    let cs = &spec.contact;
    let mut b = ContactModelBuilder::new(spec.gravity);
    if let Some((gap, _)) = &cs.release_gap {
        b = b.release_gap(*gap);
    }
    // Geometries, body by body; `owner[k]` = (body, name) of geometry k.
    let mut owner: Vec<(usize, String)> = Vec::new();
    for (i, body) in bodies.iter().enumerate() {
        let sources = collision_sources(spec, body);
        for (k, g) in body.collisions.iter().enumerate() {
            let Some(src) = sources.get(k) else {
                continue;
            };
            let mesh_use = if i == 0 {
                MeshUse::TriMesh
            } else {
                MeshUse::ConvexHull
            };
            let full = format!("{}.{}", body.name, g.name);
            let desc = shape_desc(&g.shape, mesh_use)
                .map_err(|e| src.error(ErrorKind::Invalid(format!("collision '{full}': {e}"))))?;
            b.geom(&full, i, &desc, &g.pose).map_err(|e| at(&e, src))?;
            owner.push((i, g.name.clone()));
        }
    }
    let mut ground = None;
    if let Some(t) = &cs.terrain {
        if owner.iter().any(|(i, n)| *i == 0 && *n == t.name) {
            return Err(t.source.error(ErrorKind::DuplicateName {
                what: "world collision geometry",
                name: t.name.clone(),
                first: "an environment <collision>".into(),
            }));
        }
        let full = format!("world.{}", t.name);
        b.geom(
            &full,
            0,
            &ShapeDesc::HeightField(t.grid.clone()),
            &Isometry3::identity(),
        )
        .map_err(|e| at(&e, &t.source))?;
        owner.push((0, t.name.clone()));
        ground = Some(t.grid.clone());
    }
    for m in &cs.materials {
        b.material(&m.name, m.material)
            .map_err(|e| at(&e, &m.source))?;
    }
    // Pairs: references expanded to geometry indices.
    let mut expanded = 0usize;
    for p in &cs.pairs {
        let material = cs
            .materials
            .iter()
            .position(|m| m.name == p.material)
            .ok_or_else(|| {
                p.source.error(ErrorKind::UnknownName {
                    what: "contact material",
                    name: p.material.clone(),
                    known: cs.materials.iter().map(|m| m.name.clone()).collect(),
                })
            })?;
        let resolve = |refs: &[String]| -> Result<Vec<usize>, LoadError> {
            let mut out = Vec::new();
            for r in refs {
                let (bname, gname) = match r.split_once('.') {
                    Some((x, y)) => (x, Some(y)),
                    None => (r.as_str(), None),
                };
                let bi = if bname == "world" {
                    0
                } else {
                    body_index(bodies, bname, &p.source, "body")?
                };
                let before = out.len();
                for (k, (i, n)) in owner.iter().enumerate() {
                    if *i == bi && gname.is_none_or(|g| g == n) && !out.contains(&k) {
                        out.push(k);
                    }
                }
                if out.len() == before {
                    let known: Vec<String> = owner
                        .iter()
                        .filter(|(i, _)| *i == bi)
                        .map(|(_, n)| format!("{bname}.{n}"))
                        .collect();
                    return Err(p.source.error(match gname {
                        Some(_) => ErrorKind::UnknownName {
                            what: "collision geometry",
                            name: r.clone(),
                            known,
                        },
                        None => ErrorKind::Invalid(format!(
                            "'{bname}' has no <collision> geometry to pair"
                        )),
                    }));
                }
            }
            Ok(out)
        };
        let ga = resolve(&p.a)?;
        let gb = resolve(&p.b)?;
        // Each pair is tested every step, and adding one checks those before it.
        expanded = expanded.saturating_add(ga.len().saturating_mul(gb.len()));
        if expanded > MAX_CONTACT_PAIRS {
            return Err(p.source.error(ErrorKind::Invalid(format!(
                "the pairs name more than {MAX_CONTACT_PAIRS} geometry pairs (the loader's MAX_CONTACT_PAIRS)"
            ))));
        }
        if ga.len() == 1 && gb.len() == 1 {
            b.pair(&p.name, ga[0], gb[0], material, p.counter.as_deref())
                .map_err(|e| at(&e, &p.source))?;
        } else {
            if !ga
                .iter()
                .any(|&x| gb.iter().any(|&y| owner[x].0 != owner[y].0))
            {
                return Err(p.source.error(ErrorKind::Invalid(
                    "every combination of a and b is on one body: the pair tests nothing".into(),
                )));
            }
            b.pairs_between(&p.name, &ga, &gb, material, p.counter.as_deref())
                .map_err(|e| at(&e, &p.source))?;
        }
    }
    if let Some(g) = ground {
        b.ground(g);
    }
    for t in &cs.tires {
        let mut tire = t.tire.clone();
        tire.body = body_index(bodies, &t.body, &t.source, "body")?;
        b.tire(tire).map_err(|e| at(&e, &t.source))?;
    }
    // A bucket without a soil bed (or a bed without a bucket) digs nothing; a machine
    // may be loaded on a site without soil.
    if let (Some(s), Some(bk)) = (&cs.soil, &cs.bucket) {
        let g = spec.gravity.norm();
        let soil = Soil::new(s.params, g, s.max_depth).map_err(|e| {
            s.source.error(ErrorKind::OutOfRange {
                attribute: e.parameter.into(),
                value: e.value,
                requirement: e.requirement,
            })
        })?;
        let bucket = BucketSpec {
            body: body_index(bodies, &bk.body, &bk.source, "body")?,
            edge_a: bk.edge_a,
            edge_b: bk.edge_b,
            blade: bk.blade,
            mouth: bk.mouth,
            heaped_capacity: bk.heaped_capacity,
            payload_com: bk.payload_com,
            dump_angle: bk.dump_angle,
            release_time: bk.release_time,
        };
        let mut sm = SoilModel::new(soil, s.bed.clone(), bucket, s.hopper)
            .map_err(|e| bk.source.error(ErrorKind::Invalid(e.to_string())))?;
        if let Some(v) = s.engage_speed {
            sm.engage_speed = v;
        }
        if let Some(t) = s.lip_thickness {
            sm.set_lip_thickness(t);
        }
        b.soil(sm);
    }
    b.build().map_err(|e| match cs.tires.first() {
        Some(t) => at(&e, &t.source),
        None => LoadError {
            location: crate::load::error::Location::file_only(&spec.root_dir),
            element: "contact".into(),
            kind: ErrorKind::Invalid(e.to_string()),
        },
    })
}
