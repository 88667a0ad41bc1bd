//! The contact site of a [`Model`] in MJCF: the collision geometries that our configured
//! pairs use, with `contype`/`conaffinity` bits so that MuJoCo tests exactly those pairs.
//!
//! (model.contact pairs and geoms, model.bodies collisions) => (MJCF assets, geoms per
//! body, explicit pairs when bits cannot say it, notes)
//!
//! Bits: each geometry in a pair gets its own bit in `contype` and the bits of its partners
//! in `conaffinity`; MuJoCo tests two geoms when `contype1 & conaffinity2 ||
//! contype2 & conaffinity1`, which is then exactly "the pair is configured". Geometries in
//! no pair are not written. When more than 31 geometries take part, or when MuJoCo's
//! dynamic-collision filters (same weld body, welded parent and child) would drop a
//! configured pair, every geom gets `contype="0" conaffinity="0"` and the pairs are
//! written as `<contact><pair>` elements instead (also exactly the configured pairs).
//!
//! Shapes: box, sphere, cylinder and capsule map one to one (MuJoCo sizes are half
//! lengths); a mesh on a body is its convex hull in both engines; a mesh on the world is a
//! triangle mesh in ours and, since MuJoCo collides meshes as convex hulls, one thin prism
//! per triangle here (the triangle extruded [`TRIANGLE_THICKNESS_M`] along its normal, so
//! the face itself stays where ours is); a flat terrain is a plane, an uneven one an
//! `hfield`. Friction: the material's Coulomb coefficient (LuGre's `mu_coulomb`), set per
//! geom so that MuJoCo's rule (the larger of the two geoms') gives each pair its own;
//! stiffness and damping stay MuJoCo's soft-contact defaults.

use nalgebra::{Isometry3, Vector3};
use sim_physics::contact::Friction;
use sim_physics::contact::geometry::Compiled;
use sim_physics::load::mesh::load_mesh;
use sim_physics::model::{JointKind, Model, Shape};
use sim_physics::terrain::heightfield::HeightGrid;
use std::fmt::Write;

use super::{num, quat_wxyz, v3};

/// Thickness of the prism a world triangle becomes, m.
pub const TRIANGLE_THICKNESS_M: f64 = 0.05;

/// Highest bit used in `contype`/`conaffinity` (MuJoCo stores them as `int`).
const MAX_BITS: usize = 31;

/// The contact part of an MJCF.
#[derive(Debug, Default)]
pub(super) struct ContactXml {
    /// `<mesh>` and `<hfield>` elements for `<asset>`.
    pub assets: String,
    /// Geom lines per body (index 0: the world), unindented.
    pub geoms: Vec<Vec<String>>,
    /// `<pair>` lines for `<contact>`, empty when the bits say it.
    pub pairs: String,
    pub notes: Vec<String>,
    /// MJCF geom names of each of our geometries (several for a world mesh).
    pub names: Vec<Vec<String>>,
}

/// One geom of ours in MJCF: its element lines without the collision attributes, which are
/// appended per piece.
struct Pieces {
    body: usize,
    /// (name, element without the closing `/>`).
    elements: Vec<(String, String)>,
}

fn material_mu(f: &Friction) -> f64 {
    match f {
        Friction::None => 0.0,
        Friction::Coulomb { mu, .. } => *mu,
        Friction::LuGre(l) => l.mu_coulomb,
    }
}

fn placed(pose: &Isometry3<f64>) -> String {
    format!(
        "pos=\"{}\" quat=\"{}\"",
        v3(&pose.translation.vector),
        quat_wxyz(&pose.rotation)
    )
}

fn xml_name(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('"', "&quot;")
        .replace('<', "&lt;")
}

/// The triangle `a b c` extruded by `thickness` along its normal: 6 vertices.
fn prism(
    a: &Vector3<f64>,
    b: &Vector3<f64>,
    c: &Vector3<f64>,
    thickness: f64,
) -> Vec<Vector3<f64>> {
    let n = (b - a).cross(&(c - a)).normalize() * thickness;
    vec![*a, *b, *c, a + n, b + n, c + n]
}

fn vertex_list(v: &[Vector3<f64>]) -> String {
    v.iter().map(v3).collect::<Vec<_>>().join("  ")
}

/// A terrain as a plane (flat) or an `hfield` asset (uneven).
fn terrain(
    name: &str,
    grid: &HeightGrid,
    assets: &mut String,
    notes: &mut Vec<String>,
) -> (String, String) {
    let (lo, hi) = grid.height_range();
    let half = Vector3::new(
        0.5 * (grid.nx - 1) as f64 * grid.dx,
        0.5 * (grid.ny - 1) as f64 * grid.dy,
        0.0,
    );
    let centre = Vector3::new(grid.origin[0] + half.x, grid.origin[1] + half.y, lo);
    if hi - lo <= 1e-12 {
        notes.push(format!(
            "terrain '{name}' is flat: a MuJoCo plane at z = {} (infinite, ours ends at the \
             grid's edge)",
            num(lo)
        ));
        return (
            name.to_string(),
            format!(
                "<geom name=\"{}\" type=\"plane\" size=\"{} {} 0.1\" pos=\"{}\"",
                xml_name(name),
                num(half.x),
                num(half.y),
                v3(&centre)
            ),
        );
    }
    // MuJoCo scales the elevation to [0, 1] and then by size[2], and reads the first row
    // as the +y edge: our rows (j up from origin y) go in reversed.
    let elevation: Vec<String> = (0..grid.ny)
        .rev()
        .flat_map(|j| grid.heights[j * grid.nx..(j + 1) * grid.nx].iter())
        .map(|h| num(h - lo))
        .collect();
    let _ = writeln!(
        assets,
        "    <hfield name=\"{}_hfield\" nrow=\"{}\" ncol=\"{}\" size=\"{} {} {} 0.1\" elevation=\"{}\"/>",
        xml_name(name),
        grid.ny,
        grid.nx,
        num(half.x),
        num(half.y),
        num(hi - lo),
        elevation.join(" ")
    );
    (
        name.to_string(),
        format!(
            "<geom name=\"{}\" type=\"hfield\" hfield=\"{}_hfield\" pos=\"{}\"",
            xml_name(name),
            xml_name(name),
            v3(&centre)
        ),
    )
}

/// MJCF elements of contact geometry `k`, or why it cannot be written.
fn pieces(
    model: &Model,
    k: usize,
    assets: &mut String,
    notes: &mut Vec<String>,
) -> Result<Pieces, String> {
    let g = &model.contact.geoms[k];
    if let Compiled::HeightField(_) = g.shape.compiled {
        let grid = model
            .contact
            .ground
            .as_ref()
            .ok_or_else(|| format!("heightfield '{}' without a ground grid", g.name))?;
        return Ok(Pieces {
            body: g.body,
            elements: vec![terrain(&g.name, grid, assets, notes)],
        });
    }
    let body = &model.bodies[g.body];
    let geo = body
        .collisions
        .iter()
        .find(|c| format!("{}.{}", body.name, c.name) == g.name)
        .ok_or_else(|| format!("no collision geometry '{}' on body '{}'", g.name, body.name))?;
    let name = xml_name(&g.name);
    let at = placed(&geo.pose);
    let one = |shape: &str, size: String| Pieces {
        body: g.body,
        elements: vec![(
            g.name.clone(),
            format!("<geom name=\"{name}\" type=\"{shape}\" size=\"{size}\" {at}"),
        )],
    };
    Ok(match &geo.shape {
        Shape::Box { half_extents } => one("box", v3(half_extents)),
        Shape::Sphere { radius } => one("sphere", num(*radius)),
        Shape::Cylinder { radius, length } => one(
            "cylinder",
            format!("{} {}", num(*radius), num(0.5 * length)),
        ),
        Shape::Capsule { radius, length } => {
            one("capsule", format!("{} {}", num(*radius), num(0.5 * length)))
        }
        Shape::Mesh { file, scale } => {
            let (vertices, triangles) =
                load_mesh(file, scale).map_err(|e| format!("mesh of '{}': {e}", g.name))?;
            if g.body != 0 {
                let _ = writeln!(
                    assets,
                    "    <mesh name=\"{name}_mesh\" vertex=\"{}\"/>",
                    vertex_list(&vertices)
                );
                Pieces {
                    body: g.body,
                    elements: vec![(
                        g.name.clone(),
                        format!("<geom name=\"{name}\" type=\"mesh\" mesh=\"{name}_mesh\" {at}"),
                    )],
                }
            } else {
                notes.push(format!(
                    "triangle mesh '{}' ({} triangles): one convex prism per triangle, {} m \
                     thick behind the face (MuJoCo collides meshes as convex hulls)",
                    g.name,
                    triangles.len(),
                    num(TRIANGLE_THICKNESS_M)
                ));
                let mut elements = Vec::with_capacity(triangles.len());
                for (t, tri) in triangles.iter().enumerate() {
                    let [a, b, c] = tri.map(|i| vertices[i as usize]);
                    let piece = format!("{}/{t}", g.name);
                    let pn = xml_name(&piece);
                    let _ = writeln!(
                        assets,
                        "    <mesh name=\"{pn}_mesh\" vertex=\"{}\"/>",
                        vertex_list(&prism(&a, &b, &c, TRIANGLE_THICKNESS_M))
                    );
                    elements.push((
                        piece,
                        format!("<geom name=\"{pn}\" type=\"mesh\" mesh=\"{pn}_mesh\" {at}"),
                    ));
                }
                Pieces { body: 0, elements }
            }
        }
    })
}

/// The body whose frame MuJoCo welds `body` into (fixed joints merge bodies): 0 = world.
fn weld_root(model: &Model, mut body: usize) -> usize {
    while body != 0 && model.bodies[body].joint.kind == JointKind::Fixed {
        body = model.bodies[body].parent;
    }
    body
}

/// True when MuJoCo's filters for bit-selected collisions would skip bodies `a`, `b`.
fn filtered(model: &Model, a: usize, b: usize) -> bool {
    let (wa, wb) = (weld_root(model, a), weld_root(model, b));
    if wa == wb {
        return true;
    }
    let parent = |w: usize| weld_root(model, model.bodies[w].parent);
    // filterparent (on by default): welded parent and child, the world excepted.
    wa != 0 && wb != 0 && (parent(wa) == wb || parent(wb) == wa)
}

/// The contact site of `model` in MJCF. See the module documentation.
pub(super) fn contact_xml(model: &Model) -> ContactXml {
    let cm = &model.contact;
    let mut out = ContactXml {
        geoms: vec![Vec::new(); model.bodies.len()],
        names: vec![Vec::new(); cm.geoms.len()],
        ..ContactXml::default()
    };
    let mut used: Vec<usize> = cm.pairs.iter().flat_map(|p| [p.geom_a, p.geom_b]).collect();
    used.sort_unstable();
    used.dedup();
    let mut built: Vec<Option<Pieces>> = (0..cm.geoms.len()).map(|_| None).collect();
    for &k in &used {
        match pieces(model, k, &mut out.assets, &mut out.notes) {
            Ok(p) => {
                out.names[k] = p.elements.iter().map(|(n, _)| n.clone()).collect();
                built[k] = Some(p);
            }
            Err(e) => out
                .notes
                .push(format!("contact geometry not exported: {e}")),
        }
    }
    let pairs: Vec<_> = cm
        .pairs
        .iter()
        .filter(|p| built[p.geom_a].is_some() && built[p.geom_b].is_some())
        .collect();
    let mu_of = |p: &sim_physics::contact::Pair| material_mu(&cm.materials[p.material].friction);
    let explicit = used.len() > MAX_BITS
        || pairs
            .iter()
            .any(|p| filtered(model, cm.geoms[p.geom_a].body, cm.geoms[p.geom_b].body));

    // Per-geom bits and friction.
    let bit = |k: usize| -> u32 { used.iter().position(|&u| u == k).map_or(0, |i| 1 << i) };
    let mut contype = vec![0u32; cm.geoms.len()];
    let mut conaffinity = vec![0u32; cm.geoms.len()];
    let mut mu = vec![f64::INFINITY; cm.geoms.len()];
    for p in &pairs {
        let m = mu_of(p);
        for (g, other) in [(p.geom_a, p.geom_b), (p.geom_b, p.geom_a)] {
            mu[g] = mu[g].min(m);
            if !explicit {
                contype[g] = bit(g);
                conaffinity[g] |= bit(other);
            }
        }
    }
    for p in &pairs {
        let m = mu_of(p);
        let got = mu[p.geom_a].max(mu[p.geom_b]);
        if !explicit && (got - m).abs() > 1e-12 {
            out.notes.push(format!(
                "pair '{}': friction {} in MuJoCo (the larger geom friction), {} in ours",
                p.name,
                num(got),
                num(m)
            ));
        }
    }
    for (k, p) in built.iter().enumerate() {
        let Some(p) = p else { continue };
        let mu = if mu[k].is_finite() { mu[k] } else { 0.0 };
        for (_, e) in &p.elements {
            out.geoms[p.body].push(format!(
                "{e} contype=\"{}\" conaffinity=\"{}\" friction=\"{} 0.005 0.0001\" group=\"3\"/>",
                contype[k],
                conaffinity[k],
                num(mu)
            ));
        }
    }
    if explicit {
        for p in &pairs {
            let m = num(mu_of(p));
            for a in &out.names[p.geom_a] {
                for b in &out.names[p.geom_b] {
                    let _ = writeln!(
                        out.pairs,
                        "    <pair geom1=\"{}\" geom2=\"{}\" condim=\"3\" friction=\"{m} {m} 0.005 0.0001 0.0001\"/>",
                        xml_name(a),
                        xml_name(b)
                    );
                }
            }
        }
        out.notes.push(format!(
            "{} configured pairs as explicit <pair> elements ({} geometries take part; \
             contype/conaffinity 0)",
            pairs.len(),
            used.len()
        ));
    } else {
        out.notes.push(format!(
            "{} configured pairs selected by contype/conaffinity bits ({} geometries, one bit \
             each): MuJoCo tests exactly these",
            pairs.len(),
            used.len()
        ));
    }
    out.notes.push(
        "contact response: MuJoCo's soft contact (default solref/solimp, condim 3, pyramidal \
         cone) instead of our penalty stiffness and damping; LuGre friction as its Coulomb \
         coefficient"
            .into(),
    );
    out
}

#[cfg(test)]
mod tests {
    use super::super::{MjcfOptions, to_mjcf_with};
    use sim_physics::model::Model;
    use std::collections::BTreeSet;
    use std::path::PathBuf;

    fn with_contacts(model: &Model) -> super::super::MjcfExport {
        to_mjcf_with(
            model,
            &MjcfOptions {
                contacts: true,
                ..MjcfOptions::default()
            },
        )
    }

    fn attr<'a>(line: &'a str, name: &str) -> Option<&'a str> {
        line.split(&format!(" {name}=\"")).nth(1)?.split('"').next()
    }

    /// (name, contype, conaffinity) of every geom.
    fn geoms(xml: &str) -> Vec<(String, u32, u32)> {
        xml.lines()
            .filter(|l| l.trim_start().starts_with("<geom "))
            .map(|l| {
                let n = |k| attr(l, k).and_then(|v| v.parse().ok()).unwrap_or(u32::MAX);
                (
                    attr(l, "name").unwrap_or("").to_string(),
                    n("contype"),
                    n("conaffinity"),
                )
            })
            .collect()
    }

    /// Our geometry a MJCF geom stands for (`world.hopper/3` is a piece of `world.hopper`).
    fn ours(name: &str) -> &str {
        name.split('/').next().unwrap_or(name)
    }

    #[test]
    fn the_excavator_site_bits_select_exactly_the_configured_pairs() {
        let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../models/excavator");
        let m = Model::load(path).unwrap_or_else(|e| panic!("{e}"));
        let e = with_contacts(&m);
        assert!(!e.xml.contains("contact=\"disable\""));
        assert!(!e.xml.contains("<pair "), "bits suffice here");
        let g = geoms(&e.xml);
        // 4 track shoes, upper, boom, arm, bucket; pole, ground, 10 hopper triangles.
        assert_eq!(g.len(), 20, "{g:?}");
        assert_eq!(
            g.iter()
                .filter(|x| x.0.starts_with("world.hopper/"))
                .count(),
            10
        );
        assert!(e.xml.contains("name=\"world.ground\" type=\"plane\""));
        assert!(
            e.xml
                .contains("name=\"world.pole\" type=\"cylinder\" size=\"0.15 4.5\"")
        );
        let want: BTreeSet<(String, String)> = m
            .contact
            .pairs
            .iter()
            .map(|p| {
                let (a, b) = (
                    &m.contact.geoms[p.geom_a].name,
                    &m.contact.geoms[p.geom_b].name,
                );
                (a.min(b).clone(), a.max(b).clone())
            })
            .collect();
        assert_eq!(want.len(), 11);
        let mut tested = BTreeSet::new();
        for (i, a) in g.iter().enumerate() {
            for b in &g[i + 1..] {
                if a.1 & b.2 != 0 || b.1 & a.2 != 0 {
                    let (x, y) = (ours(&a.0).to_string(), ours(&b.0).to_string());
                    tested.insert((x.clone().min(y.clone()), x.max(y)));
                }
            }
        }
        assert_eq!(tested, want);
        // Friction per pair: the ground's LuGre mu_coulomb on the shoes, steel elsewhere.
        let shoe = e
            .xml
            .lines()
            .find(|l| l.contains("\"track_left.front\""))
            .unwrap();
        assert_eq!(attr(shoe, "friction"), Some("0.6 0.005 0.0001"));
        assert!(
            !e.notes.iter().any(|n| n.contains("friction 0")),
            "{:?}",
            e.notes
        );
    }

    const LINK: &str = r#"<machine name="link">
  <environment>
    <gravity value="0 0 -9.81"/>
    <terrain name="ground" nx="2" ny="2" dx="10" dy="10" origin="-5 -5" heights="0 0 0 0.5"/>
    <contact><material name="m" stiffness="1e7" damping="1e5" mu="0.4"/></contact>
  </environment>
  <body name="a"><inertial mass="10" inertia="1 1 1"/><marker name="tip" xyz="1 0 0"/>
    <collision name="box" shape="box" size="0.2 0.2 0.2"/></body>
  <body name="b"><inertial mass="10" inertia="1 1 1"/>
    <collision name="ball" shape="sphere" radius="0.1"/></body>
  <joint name="ja" type="revolute" parent="world" child="a" axis="0 1 0"/>
  <joint name="jb" type="revolute" parent="a.tip" child="b" axis="0 1 0"/>
  <contact>
    <pair name="ab" a="a" b="b" material="m"/>
    <pair name="b_ground" a="b" b="world.ground" material="m"/>
  </contact>
</machine>"#;

    #[test]
    fn a_parent_child_pair_falls_back_to_explicit_pairs_and_uneven_ground_to_an_hfield() {
        let dir = std::env::temp_dir().join(format!("export_contact_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let m =
            Model::from_xml_str(dir.join("machine.xml"), LINK).unwrap_or_else(|e| panic!("{e}"));
        let e = with_contacts(&m);
        // MuJoCo's filterparent would drop a-b: both pairs become <pair> elements.
        assert!(
            e.xml.contains("<pair geom1=\"a.box\" geom2=\"b.ball\""),
            "{}",
            e.xml
        );
        assert!(
            e.xml
                .contains("<pair geom1=\"b.ball\" geom2=\"world.ground\"")
        );
        assert!(e.xml.contains("friction=\"0.4 0.4 0.005 0.0001 0.0001\""));
        assert!(geoms(&e.xml).iter().all(|g| g.1 == 0 && g.2 == 0));
        assert!(e.xml.contains("<hfield name=\"world.ground_hfield\" nrow=\"2\" ncol=\"2\" size=\"5 5 0.5 0.1\" elevation=\"0 0.5 0 0\""));
        assert!(
            e.xml
                .contains("type=\"hfield\" hfield=\"world.ground_hfield\" pos=\"0 0 0\"")
        );
    }
}
