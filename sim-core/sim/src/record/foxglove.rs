//! Foxglove's own message types next to the recorded services, so that Foxglove's 3D and
//! Plot panels show a recording without plugins or extensions: JSON messages (`json`)
//! with JSON Schema schemas (`jsonschema`), the schemas named as Foxglove names them.
//!
//! (model names and shapes, each recorded state) => three channels:
//! - `{prefix}/tf`, `foxglove.FrameTransforms`: for every recorded state one transform per
//!   body (parent frame `world`, child frame the model's body name, the state's body
//!   position and quaternion);
//! - `{prefix}/scene`, `foxglove.SceneUpdate`: the bodies' shapes as primitives (cubes,
//!   spheres, cylinders from the visual shapes, else the collision shapes; a capsule is a
//!   cylinder and two spheres; a mesh a triangle list of its file's triangles, and a body
//!   with no drawable shape a line from its origin to each child joint), each entity
//!   locked to its body's frame; the soil bed (or the
//!   ground) as a triangle list in `world`. Written with the first state, and again when
//!   the state's body count changes (another model loaded); the bed alone again as the
//!   terrain service publishes it ([`bed_update`], the recorder's writing thread);
//! - `{prefix}/signals`, `sim_core.Signals`: joint positions and velocities by joint name,
//!   cylinder strokes, velocities and forces by cylinder name, pressures by volume name,
//!   engine speed, fuel, payload and delivered mass, for the Plot panel.
//!
//! Numbers are written with Rust's shortest round-trip formatting, so a correctly rounding
//! JSON reader (Python's, a browser's `JSON.parse`) gets the recorded `f64` back exactly; NaN and infinities are written as `null`.
//! Layout and panels: docs/recording.md.

use sim_ipc::StateMsg;
use sim_physics::model::{Model, Shape};
use std::fmt::Write as _;

/// Schema names, as Foxglove's 3D panel expects them.
pub const FRAME_TRANSFORMS: &str = "foxglove.FrameTransforms";
pub const SCENE_UPDATE: &str = "foxglove.SceneUpdate";
/// The named signals' schema.
pub const SIGNALS: &str = "sim_core.Signals";
/// The parent frame of every transform.
pub const WORLD_FRAME: &str = "world";
/// Topic suffixes of the Foxglove channels (`{prefix}/tf`, ...), in a recording and on the
/// live bridge (`sim foxglove`) alike.
pub const TF_TOPIC: &str = "tf";
pub const SCENE_TOPIC: &str = "scene";
pub const SIGNALS_TOPIC: &str = "signals";

/// One Foxglove channel: its topic under `prefix`, its schema's name and JSON Schema text
/// (message encoding `json`, schema encoding `jsonschema`). What a recording declares and
/// what the live bridge advertises are these, from [`Names::channels`].
#[derive(Debug, Clone)]
pub struct Channel {
    pub topic: String,
    pub schema_name: &'static str,
    pub schema: String,
}

/// `{prefix}/{suffix}` (a trailing `/` of the prefix dropped).
pub fn topic(prefix: &str, suffix: &str) -> String {
    format!("{}/{suffix}", prefix.trim_end_matches('/'))
}

/// Samples of the drawn bed per side at most (a larger bed is drawn decimated).
pub const MAX_BED_SAMPLES: usize = 128;

/// A name made usable as one step of a Foxglove message path (`/sim/signals.pressure.x`):
/// ASCII letters, digits and `_`, anything else `_`.
pub fn path_name(name: &str) -> String {
    let s: String = name
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    if s.starts_with(|c: char| c.is_ascii_digit()) || s.is_empty() {
        format!("_{s}")
    } else {
        s
    }
}

/// What the Foxglove channels need of the model: names and shapes, copied once.
#[derive(Debug, Clone)]
pub struct Names {
    /// Body names by body index (index 0, the world, is not transformed).
    pub bodies: Vec<String>,
    /// (field name, q index, v index) per scalar coordinate.
    pub joints: Vec<(String, usize, usize)>,
    /// Actuator names (cylinders, then motors), by actuator index.
    pub cylinders: Vec<String>,
    /// Volume (net) names by pressure index: the first member of the net.
    pub volumes: Vec<String>,
    /// The SceneUpdate JSON (the model's shapes and bed), without its timestamps: built
    /// once, `{T}` stands for the timestamp.
    scene: String,
}

fn num(out: &mut String, x: f64) {
    if x.is_finite() {
        let _ = write!(out, "{x:?}");
    } else {
        out.push_str("null");
    }
}

fn string(out: &mut String, s: &str) {
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if (c as u32) < 0x20 => {
                let _ = write!(out, "\\u{:04x}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
}

fn vec3(out: &mut String, v: [f64; 3]) {
    out.push_str("{\"x\":");
    num(out, v[0]);
    out.push_str(",\"y\":");
    num(out, v[1]);
    out.push_str(",\"z\":");
    num(out, v[2]);
    out.push('}');
}

/// `{"position":…,"orientation":…}` of an isometry.
fn pose(out: &mut String, p: &nalgebra::Isometry3<f64>) {
    let t = p.translation.vector;
    let q = p.rotation;
    out.push_str("{\"position\":");
    vec3(out, [t.x, t.y, t.z]);
    out.push_str(",\"orientation\":{\"x\":");
    num(out, q.i);
    out.push_str(",\"y\":");
    num(out, q.j);
    out.push_str(",\"z\":");
    num(out, q.k);
    out.push_str(",\"w\":");
    num(out, q.w);
    out.push_str("}}");
}

fn color(out: &mut String, c: [f32; 4]) {
    let _ = write!(
        out,
        "{{\"r\":{:?},\"g\":{:?},\"b\":{:?},\"a\":{:?}}}",
        f64::from(c[0]),
        f64::from(c[1]),
        f64::from(c[2]),
        f64::from(c[3])
    );
}

/// `{"sec":…,"nsec":…}` of ns since the epoch.
fn time(out: &mut String, ns: u64) {
    let _ = write!(
        out,
        "{{\"sec\":{},\"nsec\":{}}}",
        ns / 1_000_000_000,
        ns % 1_000_000_000
    );
}

/// The most triangles of one mesh drawn in the scene (a larger one falls back to the body's
/// collision shapes): the scene message is sent whole to every Foxglove client.
pub const MAX_SCENE_TRIANGLES: usize = 20_000;

#[derive(Default)]
struct Primitives {
    cubes: Vec<String>,
    spheres: Vec<String>,
    cylinders: Vec<String>,
    lines: Vec<String>,
    triangles: Vec<String>,
}

impl Primitives {
    fn is_empty(&self) -> bool {
        self.cubes.is_empty()
            && self.spheres.is_empty()
            && self.cylinders.is_empty()
            && self.lines.is_empty()
            && self.triangles.is_empty()
    }

    /// The shape's primitives; `false` for a mesh that cannot be drawn.
    fn shape(&mut self, shape: &Shape, at: &nalgebra::Isometry3<f64>, rgba: [f32; 4]) -> bool {
        let mut s = String::new();
        match shape {
            Shape::Box { half_extents: h } => {
                s.push_str("{\"pose\":");
                pose(&mut s, at);
                s.push_str(",\"size\":");
                vec3(&mut s, [2.0 * h.x, 2.0 * h.y, 2.0 * h.z]);
                s.push_str(",\"color\":");
                color(&mut s, rgba);
                s.push('}');
                self.cubes.push(s);
            }
            Shape::Sphere { radius } => self.sphere(at, *radius, rgba),
            Shape::Cylinder { radius, length } => self.cylinder(at, *radius, *length, rgba),
            Shape::Capsule { radius, length } => {
                self.cylinder(at, *radius, *length, rgba);
                for end in [-0.5, 0.5] {
                    let off = nalgebra::Translation3::new(0.0, 0.0, end * length);
                    self.sphere(&(at * off), *radius, rgba);
                }
            }
            Shape::Mesh { file, scale } => return self.mesh(file, scale, at, rgba),
        }
        true
    }

    /// A mesh file as a triangle list (Foxglove's `TriangleListPrimitive`, indexed);
    /// `false` if it cannot be read (it was read when the model loaded, so only a file
    /// changed since) or is larger than [`MAX_SCENE_TRIANGLES`].
    fn mesh(
        &mut self,
        file: &std::path::Path,
        scale: &nalgebra::Vector3<f64>,
        at: &nalgebra::Isometry3<f64>,
        rgba: [f32; 4],
    ) -> bool {
        let Ok((vertices, triangles)) = sim_physics::load::mesh::load_mesh(file, scale) else {
            return false;
        };
        if triangles.len() > MAX_SCENE_TRIANGLES {
            return false;
        }
        let mut s = String::from("{\"pose\":");
        pose(&mut s, at);
        s.push_str(",\"points\":[");
        for (k, v) in vertices.iter().enumerate() {
            if k > 0 {
                s.push(',');
            }
            vec3(&mut s, [v.x, v.y, v.z]);
        }
        s.push_str("],\"color\":");
        color(&mut s, rgba);
        s.push_str(",\"colors\":[],\"indices\":[");
        for (k, t) in triangles.iter().enumerate() {
            if k > 0 {
                s.push(',');
            }
            let _ = write!(s, "{},{},{}", t[0], t[1], t[2]);
        }
        s.push_str("]}");
        self.triangles.push(s);
        true
    }

    fn sphere(&mut self, at: &nalgebra::Isometry3<f64>, r: f64, rgba: [f32; 4]) {
        let mut s = String::from("{\"pose\":");
        pose(&mut s, at);
        s.push_str(",\"size\":");
        vec3(&mut s, [2.0 * r, 2.0 * r, 2.0 * r]);
        s.push_str(",\"color\":");
        color(&mut s, rgba);
        s.push('}');
        self.spheres.push(s);
    }

    fn cylinder(&mut self, at: &nalgebra::Isometry3<f64>, r: f64, length: f64, rgba: [f32; 4]) {
        // Foxglove's cylinder, like the model's, has its axis along local z.
        let mut s = String::from("{\"pose\":");
        pose(&mut s, at);
        s.push_str(",\"size\":");
        vec3(&mut s, [2.0 * r, 2.0 * r, length]);
        s.push_str(",\"bottom_scale\":1.0,\"top_scale\":1.0,\"color\":");
        color(&mut s, rgba);
        s.push('}');
        self.cylinders.push(s);
    }

    /// A line list from the origin to each point.
    fn sticks(&mut self, points: &[[f64; 3]], rgba: [f32; 4]) {
        if points.is_empty() {
            return;
        }
        let mut s = String::from(
            "{\"type\":2,\"pose\":{\"position\":{\"x\":0.0,\"y\":0.0,\"z\":0.0},\
             \"orientation\":{\"x\":0.0,\"y\":0.0,\"z\":0.0,\"w\":1.0}},\"thickness\":0.05,\
             \"scale_invariant\":false,\"points\":[",
        );
        for (k, p) in points.iter().enumerate() {
            if k > 0 {
                s.push(',');
            }
            vec3(&mut s, [0.0; 3]);
            s.push(',');
            vec3(&mut s, *p);
        }
        s.push_str("],\"color\":");
        color(&mut s, rgba);
        s.push_str(",\"colors\":[],\"indices\":[]}");
        self.lines.push(s);
    }

    fn entity(&self, out: &mut String, id: &str, frame: &str) {
        out.push_str("{\"timestamp\":{T},\"frame_id\":");
        string(out, frame);
        out.push_str(",\"id\":");
        string(out, id);
        out.push_str(
            ",\"lifetime\":{\"sec\":0,\"nsec\":0},\"frame_locked\":true,\"metadata\":[],\
             \"arrows\":[],\"texts\":[],\"models\":[]",
        );
        for (key, list) in [
            ("cubes", &self.cubes),
            ("spheres", &self.spheres),
            ("cylinders", &self.cylinders),
            ("lines", &self.lines),
            ("triangles", &self.triangles),
        ] {
            let _ = write!(out, ",\"{key}\":[{}]", list.join(","));
        }
        out.push('}');
    }
}

/// A height grid: samples `nx` × `ny`, spacing, world x, y of sample (0, 0), heights
/// `j nx + i`.
pub struct Bed<'a> {
    pub nx: usize,
    pub ny: usize,
    pub dx: f64,
    pub dy: f64,
    pub origin: [f64; 2],
    pub heights: &'a [f64],
}

/// The bed as a triangle list in `world`, decimated to [`MAX_BED_SAMPLES`] per side.
fn bed_triangles(g: &Bed<'_>) -> String {
    let step_i = g.nx.div_ceil(MAX_BED_SAMPLES).max(1);
    let step_j = g.ny.div_ceil(MAX_BED_SAMPLES).max(1);
    let is: Vec<usize> = (0..g.nx).step_by(step_i).collect();
    let js: Vec<usize> = (0..g.ny).step_by(step_j).collect();
    let mut s = String::from(
        "{\"pose\":{\"position\":{\"x\":0.0,\"y\":0.0,\"z\":0.0},\
         \"orientation\":{\"x\":0.0,\"y\":0.0,\"z\":0.0,\"w\":1.0}},\"points\":[",
    );
    for (b, &j) in js.iter().enumerate() {
        for (a, &i) in is.iter().enumerate() {
            if a + b > 0 {
                s.push(',');
            }
            let h = g.heights.get(j * g.nx + i).copied().unwrap_or(0.0);
            vec3(
                &mut s,
                [
                    g.origin[0] + i as f64 * g.dx,
                    g.origin[1] + j as f64 * g.dy,
                    h,
                ],
            );
        }
    }
    s.push_str("],\"color\":");
    color(&mut s, [0.76, 0.60, 0.42, 1.0]);
    s.push_str(",\"colors\":[],\"indices\":[");
    let (na, nb) = (is.len(), js.len());
    let mut first = true;
    for b in 0..nb.saturating_sub(1) {
        for a in 0..na.saturating_sub(1) {
            let k = b * na + a;
            for t in [k, k + 1, k + na + 1, k, k + na + 1, k + na] {
                if !first {
                    s.push(',');
                }
                first = false;
                let _ = write!(s, "{t}");
            }
        }
    }
    s.push_str("]}");
    s
}

/// The `soil_bed` entity (timestamp `{T}`).
fn bed_entity(g: &Bed<'_>) -> String {
    let p = Primitives {
        triangles: vec![bed_triangles(g)],
        ..Primitives::default()
    };
    let mut e = String::new();
    p.entity(&mut e, BED_ENTITY, WORLD_FRAME);
    e
}

/// Id of the soil bed's entity.
pub const BED_ENTITY: &str = "soil_bed";

/// A SceneUpdate of the soil bed alone at `ns` since the epoch (it replaces the entity of
/// the same id: the bed as the terrain service publishes it, the trench dug so far).
pub fn bed_update(g: &Bed<'_>, ns: u64) -> String {
    let mut t = String::new();
    time(&mut t, ns);
    format!("{{\"deletions\":[],\"entities\":[{}]}}", bed_entity(g)).replace("{T}", &t)
}

impl Names {
    /// Names and shapes of `model`.
    pub fn new(model: &Model) -> Names {
        let bodies: Vec<String> = model.bodies.iter().map(|b| b.name.clone()).collect();
        let mut joints = Vec::new();
        for b in model.bodies.iter().skip(1) {
            let j = &b.joint;
            let (nq, nv) = (j.kind.nq(), j.kind.nv());
            for k in 0..nq {
                let name = if nq == 1 {
                    path_name(&j.name)
                } else {
                    format!("{}_{k}", path_name(&j.name))
                };
                // v of a scalar coordinate; a free joint's quaternion has no v of its own.
                let v = if nq == nv { j.v_adr + k } else { usize::MAX };
                joints.push((name, j.q_adr + k, v));
            }
        }
        let h = &model.hydraulics;
        let cylinders = h
            .cylinders
            .iter()
            .map(|c| path_name(&c.name))
            .chain(h.motors.iter().map(|m| path_name(&m.name)))
            .collect();
        let volumes = h
            .nets
            .iter()
            .map(|n| path_name(n.name.split(" + ").next().unwrap_or(&n.name).trim()))
            .collect();
        // Shapes: visuals (meshes as triangle lists), else collisions (a body whose mesh
        // cannot be drawn gets its collision shapes in the visual's colour); a body with
        // neither gets sticks to its children's joints.
        let mut entities = Vec::new();
        for (i, b) in model.bodies.iter().enumerate().skip(1) {
            let mut p = Primitives::default();
            let shapes = if b.visuals.is_empty() {
                &b.collisions
            } else {
                &b.visuals
            };
            for g in shapes {
                p.shape(&g.shape, &g.pose, g.rgba);
            }
            if p.is_empty() {
                let rgba = b.visuals.first().map(|g| g.rgba);
                for g in &b.collisions {
                    p.shape(&g.shape, &g.pose, rgba.unwrap_or(g.rgba));
                }
            }
            if p.is_empty() {
                let ends: Vec<[f64; 3]> = model
                    .bodies
                    .iter()
                    .filter(|c| c.parent == i)
                    .map(|c| {
                        let t = c.joint.parent_frame.translation.vector;
                        [t.x, t.y, t.z]
                    })
                    .collect();
                let rgba = shapes.first().map_or([0.9, 0.7, 0.1, 1.0], |g| g.rgba);
                p.sticks(&ends, rgba);
            }
            if !p.is_empty() {
                let mut e = String::new();
                p.entity(&mut e, &b.name, &b.name);
                entities.push(e);
            }
        }
        let bed = model
            .contact
            .soil
            .as_ref()
            .map(|s| &s.bed)
            .or(model.contact.ground.as_ref());
        if let Some(g) = bed {
            entities.push(bed_entity(&Bed {
                nx: g.nx,
                ny: g.ny,
                dx: g.dx,
                dy: g.dy,
                origin: g.origin,
                heights: &g.heights,
            }));
        }
        let scene = format!("{{\"deletions\":[],\"entities\":[{}]}}", entities.join(","));
        Names {
            bodies,
            joints,
            cylinders,
            volumes,
            scene,
        }
    }

    /// The three channels under `prefix`: tf, scene, signals (in this order).
    pub fn channels(&self, prefix: &str) -> [Channel; 3] {
        [
            Channel {
                topic: topic(prefix, TF_TOPIC),
                schema_name: FRAME_TRANSFORMS,
                schema: frame_transforms_schema(),
            },
            Channel {
                topic: topic(prefix, SCENE_TOPIC),
                schema_name: SCENE_UPDATE,
                schema: scene_update_schema(),
            },
            Channel {
                topic: topic(prefix, SIGNALS_TOPIC),
                schema_name: SIGNALS,
                schema: self.signals_schema(),
            },
        ]
    }

    /// The SceneUpdate at `ns` since the epoch.
    pub fn scene_update(&self, ns: u64) -> String {
        let mut t = String::new();
        time(&mut t, ns);
        self.scene.replace("{T}", &t)
    }

    /// The FrameTransforms of a state at `ns` since the epoch, into `out`.
    pub fn frame_transforms(&self, st: &StateMsg, ns: u64, out: &mut String) {
        out.clear();
        out.push_str("{\"transforms\":[");
        let n = (st.body_count as usize)
            .min(self.bodies.len())
            .min(st.body_position.len());
        for i in 1..n {
            if i > 1 {
                out.push(',');
            }
            out.push_str("{\"timestamp\":");
            time(out, ns);
            out.push_str(",\"parent_frame_id\":");
            string(out, WORLD_FRAME);
            out.push_str(",\"child_frame_id\":");
            string(out, &self.bodies[i]);
            out.push_str(",\"translation\":");
            vec3(out, st.body_position[i]);
            let q = st.body_quaternion[i];
            out.push_str(",\"rotation\":{\"x\":");
            num(out, q[1]);
            out.push_str(",\"y\":");
            num(out, q[2]);
            out.push_str(",\"z\":");
            num(out, q[3]);
            out.push_str(",\"w\":");
            num(out, q[0]);
            out.push_str("}}");
        }
        out.push_str("]}");
    }

    /// The named signals of a state, into `out`.
    pub fn signals(&self, st: &StateMsg, out: &mut String) {
        out.clear();
        out.push_str("{\"sim_time\":");
        num(out, st.sim_time);
        let _ = write!(out, ",\"seq\":{}", st.seq);
        let group = |out: &mut String, key: &str, names: &mut dyn Iterator<Item = (&str, f64)>| {
            let _ = write!(out, ",\"{key}\":{{");
            for (k, (name, x)) in names.enumerate() {
                if k > 0 {
                    out.push(',');
                }
                string(out, name);
                out.push(':');
                num(out, x);
            }
            out.push('}');
        };
        // Bounded by the arrays too: the recorder's model may not be the solver's.
        let nq = (st.nq as usize).min(st.q.len());
        let nv = (st.nv as usize).min(st.v.len());
        group(
            out,
            "joint_position",
            &mut self
                .joints
                .iter()
                .filter(|j| j.1 < nq)
                .map(|j| (j.0.as_str(), st.q[j.1])),
        );
        group(
            out,
            "joint_velocity",
            &mut self
                .joints
                .iter()
                .filter(|j| j.2 < nv)
                .map(|j| (j.0.as_str(), st.v[j.2])),
        );
        let nc = (st.cylinder_count as usize)
            .min(self.cylinders.len())
            .min(st.cylinder_stroke.len());
        let cyl = |a: &[f64; sim_ipc::MAX_CYLINDERS]| {
            self.cylinders[..nc]
                .iter()
                .zip(a.iter())
                .map(|(n, x)| (n.as_str(), *x))
                .collect::<Vec<_>>()
        };
        group(
            out,
            "cylinder_stroke",
            &mut cyl(&st.cylinder_stroke).into_iter(),
        );
        group(
            out,
            "cylinder_velocity",
            &mut cyl(&st.cylinder_velocity).into_iter(),
        );
        group(
            out,
            "cylinder_force",
            &mut cyl(&st.cylinder_force).into_iter(),
        );
        let nn = (st.volume_count as usize).min(self.volumes.len());
        group(
            out,
            "pressure",
            &mut self.volumes[..nn]
                .iter()
                .zip(st.volume_pressure.iter())
                .map(|(n, x)| (n.as_str(), *x)),
        );
        for (key, x) in [
            ("engine_speed", st.engine_speed),
            ("fuel_rate", st.fuel_rate),
            ("fuel_total", st.fuel_total),
            ("payload_mass", st.payload_mass),
            ("delivered_mass", st.delivered_mass),
        ] {
            let _ = write!(out, ",\"{key}\":");
            num(out, x);
        }
        out.push('}');
    }

    /// The JSON Schema of [`Names::signals`], every name a property.
    pub fn signals_schema(&self) -> String {
        let props = |names: &mut dyn Iterator<Item = &str>| {
            let p: Vec<String> = names
                .map(|n| format!("\"{n}\":{{\"type\":\"number\"}}"))
                .collect();
            format!("{{\"type\":\"object\",\"properties\":{{{}}}}}", p.join(","))
        };
        let joints = props(&mut self.joints.iter().map(|j| j.0.as_str()));
        let cyl = props(&mut self.cylinders.iter().map(String::as_str));
        let vol = props(&mut self.volumes.iter().map(String::as_str));
        let n = "{\"type\":\"number\"}";
        format!(
            "{{\"title\":\"sim_core.Signals\",\"description\":\"A recorded state by the \
             model's names: joint coordinates (rad or m), cylinder strokes (m), velocities \
             (m/s) and forces (N), pressures (Pa), engine speed (rad/s), fuel (kg/s, kg), \
             payload and delivered mass (kg)\",\"type\":\"object\",\"properties\":{{\
             \"sim_time\":{n},\"seq\":{{\"type\":\"integer\"}},\"joint_position\":{joints},\
             \"joint_velocity\":{joints},\"cylinder_stroke\":{cyl},\"cylinder_velocity\":{cyl},\
             \"cylinder_force\":{cyl},\"pressure\":{vol},\"engine_speed\":{n},\
             \"fuel_rate\":{n},\"fuel_total\":{n},\"payload_mass\":{n},\"delivered_mass\":{n}}}}}"
        )
    }
}

const TIME: &str = "{\"type\":\"object\",\"title\":\"time\",\"properties\":{\"sec\":{\"type\":\"integer\",\"minimum\":0},\"nsec\":{\"type\":\"integer\",\"minimum\":0,\"maximum\":999999999}}}";
const VECTOR3: &str = "{\"type\":\"object\",\"properties\":{\"x\":{\"type\":\"number\"},\"y\":{\"type\":\"number\"},\"z\":{\"type\":\"number\"}}}";
const QUATERNION: &str = "{\"type\":\"object\",\"properties\":{\"x\":{\"type\":\"number\"},\"y\":{\"type\":\"number\"},\"z\":{\"type\":\"number\"},\"w\":{\"type\":\"number\"}}}";
const COLOR: &str = "{\"type\":\"object\",\"properties\":{\"r\":{\"type\":\"number\"},\"g\":{\"type\":\"number\"},\"b\":{\"type\":\"number\"},\"a\":{\"type\":\"number\"}}}";

/// The JSON Schema of `foxglove.FrameTransforms` (the fields of Foxglove's schema).
pub fn frame_transforms_schema() -> String {
    format!(
        "{{\"title\":\"foxglove.FrameTransforms\",\"description\":\"An array of \
         FrameTransform messages\",\"$comment\":\"Generated by sim-core from the field list \
         of Foxglove's schema\",\"type\":\"object\",\"properties\":{{\"transforms\":{{\
         \"type\":\"array\",\"items\":{{\"title\":\"foxglove.FrameTransform\",\"type\":\
         \"object\",\"properties\":{{\"timestamp\":{TIME},\"parent_frame_id\":{{\"type\":\
         \"string\"}},\"child_frame_id\":{{\"type\":\"string\"}},\"translation\":{VECTOR3},\
         \"rotation\":{QUATERNION}}}}}}}}}}}"
    )
}

/// The JSON Schema of `foxglove.SceneUpdate` (the fields of Foxglove's schema this
/// recorder writes; `models`, `arrows`, `texts` and `metadata` are always empty).
pub fn scene_update_schema() -> String {
    let pose = format!(
        "{{\"type\":\"object\",\"properties\":{{\"position\":{VECTOR3},\"orientation\":{QUATERNION}}}}}"
    );
    let sized = format!(
        "{{\"type\":\"array\",\"items\":{{\"type\":\"object\",\"properties\":{{\"pose\":{pose},\
         \"size\":{VECTOR3},\"color\":{COLOR}}}}}}}"
    );
    let cylinders = format!(
        "{{\"type\":\"array\",\"items\":{{\"type\":\"object\",\"properties\":{{\"pose\":{pose},\
         \"size\":{VECTOR3},\"bottom_scale\":{{\"type\":\"number\"}},\"top_scale\":{{\"type\":\
         \"number\"}},\"color\":{COLOR}}}}}}}"
    );
    let points = format!("{{\"type\":\"array\",\"items\":{VECTOR3}}}");
    let colors = format!("{{\"type\":\"array\",\"items\":{COLOR}}}");
    let indices = "{\"type\":\"array\",\"items\":{\"type\":\"integer\",\"minimum\":0}}";
    let lines = format!(
        "{{\"type\":\"array\",\"items\":{{\"type\":\"object\",\"properties\":{{\"type\":{{\
         \"type\":\"integer\",\"description\":\"0 LINE_STRIP, 1 LINE_LOOP, 2 LINE_LIST\",\
         \"oneOf\":[{{\"const\":0}},{{\"const\":1}},{{\"const\":2}}]}},\"pose\":{pose},\
         \"thickness\":{{\"type\":\"number\"}},\"scale_invariant\":{{\"type\":\"boolean\"}},\
         \"points\":{points},\"color\":{COLOR},\"colors\":{colors},\"indices\":{indices}}}}}}}"
    );
    let triangles = format!(
        "{{\"type\":\"array\",\"items\":{{\"type\":\"object\",\"properties\":{{\"pose\":{pose},\
         \"points\":{points},\"color\":{COLOR},\"colors\":{colors},\"indices\":{indices}}}}}}}"
    );
    let any = "{\"type\":\"array\",\"items\":{\"type\":\"object\"}}";
    format!(
        "{{\"title\":\"foxglove.SceneUpdate\",\"description\":\"An update to the entities \
         displayed in a 3D scene\",\"$comment\":\"Generated by sim-core from the field list \
         of Foxglove's schema\",\"type\":\"object\",\"properties\":{{\"deletions\":{any},\
         \"entities\":{{\"type\":\"array\",\"items\":{{\"title\":\"foxglove.SceneEntity\",\
         \"type\":\"object\",\"properties\":{{\"timestamp\":{TIME},\"frame_id\":{{\"type\":\
         \"string\"}},\"id\":{{\"type\":\"string\"}},\"lifetime\":{TIME},\"frame_locked\":{{\
         \"type\":\"boolean\"}},\"metadata\":{any},\"arrows\":{any},\"cubes\":{sized},\
         \"spheres\":{sized},\"cylinders\":{cylinders},\"lines\":{lines},\"triangles\":\
         {triangles},\"texts\":{any},\"models\":{any}}}}}}}}}}}"
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Both machines: the scene is JSON, every body with a shape has an entity locked to
    /// its frame, the bed is drawn, the signals name every joint coordinate and cylinder,
    /// and a state's transforms and signals are JSON with the state's numbers.
    #[test]
    fn the_machines_scene_and_signals_are_json_by_the_models_names() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        for machine in ["models/excavator", "models/harvester"] {
            let model = sim_session::load_model(&root.join(machine), &[]).unwrap();
            let n = Names::new(&model);
            let scene: serde_json::Value =
                serde_json::from_str(&n.scene_update(1_500_000_000)).unwrap();
            let entities = scene["entities"].as_array().unwrap();
            let mut mesh_bodies = 0;
            for (i, b) in model.bodies.iter().enumerate().skip(1) {
                let shaped = !b.visuals.is_empty() || !b.collisions.is_empty();
                let e = entities.iter().find(|e| e["id"] == b.name.as_str());
                assert_eq!(
                    e.is_some(),
                    shaped || model.bodies.iter().any(|c| c.parent == i)
                );
                if let Some(e) = e {
                    assert_eq!(e["frame_id"], b.name.as_str());
                    assert_eq!(e["timestamp"]["sec"], 1);
                    assert_eq!(e["timestamp"]["nsec"], 500_000_000);
                    // A body drawn by meshes carries them as indexed triangle lists: every
                    // index inside its points, as many as the mesh file has triangles.
                    let meshes: Vec<_> = b
                        .visuals
                        .iter()
                        .filter_map(|g| match &g.shape {
                            sim_physics::model::Shape::Mesh { file, scale } => {
                                Some(sim_physics::load::mesh::load_mesh(file, scale).unwrap())
                            }
                            _ => None,
                        })
                        .collect();
                    let lists = e["triangles"].as_array().unwrap();
                    assert_eq!(lists.len(), meshes.len(), "{}", b.name);
                    for (l, (v, t)) in lists.iter().zip(&meshes) {
                        let points = l["points"].as_array().unwrap().len();
                        let indices = l["indices"].as_array().unwrap();
                        assert_eq!(points, v.len(), "{}", b.name);
                        assert_eq!(indices.len(), 3 * t.len(), "{}", b.name);
                        assert!(
                            indices
                                .iter()
                                .all(|i| (i.as_u64().unwrap() as usize) < points)
                        );
                    }
                    mesh_bodies += usize::from(!meshes.is_empty());
                }
            }
            assert!(
                mesh_bodies >= 5,
                "{machine}: {mesh_bodies} bodies drawn by meshes"
            );
            let has_bed = model.contact.soil.is_some() || model.contact.ground.is_some();
            assert_eq!(
                entities.iter().any(|e| e["id"] == BED_ENTITY),
                has_bed,
                "{machine}"
            );
            assert_eq!(
                n.joints.len(),
                model.nq,
                "{machine}: one name per coordinate"
            );
            assert_eq!(n.cylinders.len(), model.hydraulics.actuators());
            let mut st = <sim_ipc::StateMsg as sim_ipc::Message>::new();
            let data = sim_physics::sim::Data::new(&model);
            st.body_count = model.bodies.len() as u32;
            for i in 0..model.bodies.len() {
                let p = data.body_pos[i];
                st.body_position[i] = [p.x, p.y, p.z];
                st.body_quaternion[i] = [1.0, 0.0, 0.0, 0.0];
            }
            st.nq = model.nq as u32;
            st.q[..model.nq].copy_from_slice(data.q());
            let mut out = String::new();
            n.frame_transforms(&st, 7, &mut out);
            let tf: serde_json::Value = serde_json::from_str(&out).unwrap();
            let last = model.bodies.len() - 1;
            let t = &tf["transforms"][last - 1];
            assert_eq!(t["child_frame_id"], model.bodies[last].name.as_str());
            let z = t["translation"]["z"].as_f64().unwrap();
            let want = st.body_position[last][2];
            assert!((z - want).abs() <= 2.0 * f64::EPSILON * want.abs());
            n.signals(&st, &mut out);
            let sig: serde_json::Value = serde_json::from_str(&out).unwrap();
            // serde_json's default parser may round the last bit differently (Python's and
            // a browser's JSON.parse are exact): equal within 2 ulp here.
            for (name, q, _) in &n.joints {
                let got = sig["joint_position"][name].as_f64().unwrap();
                let want = st.q[*q];
                assert!(
                    (got - want).abs() <= 2.0 * f64::EPSILON * want.abs(),
                    "{name}"
                );
            }
            let schema: serde_json::Value = serde_json::from_str(&n.signals_schema()).unwrap();
            assert!(schema["properties"]["joint_position"]["properties"].is_object());
            for text in [frame_transforms_schema(), scene_update_schema()] {
                serde_json::from_str::<serde_json::Value>(&text).unwrap();
            }
        }
    }

    #[test]
    fn names_are_message_path_steps_and_numbers_round_trip() {
        assert_eq!(path_name("valve_boom.A"), "valve_boom_A");
        assert_eq!(path_name("2nd arm"), "_2nd_arm");
        let mut s = String::new();
        for x in [0.1, -1e-300, 123456.789e10, f64::NAN] {
            s.clear();
            num(&mut s, x);
            if x.is_finite() {
                assert_eq!(s.parse::<f64>().unwrap().to_bits(), x.to_bits(), "{s}");
            } else {
                assert_eq!(s, "null");
            }
        }
        let mut s = String::new();
        string(&mut s, "a\"b\\c\n");
        assert_eq!(s, "\"a\\\"b\\\\c\\u000a\"");
    }
}
