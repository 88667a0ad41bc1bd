//! The 3D scene: every body's visual geometry placed by the pose the state carries, the
//! hydraulic cylinders between their pins, the payload on the bucket, a ground backdrop, and
//! the two cameras.
//!
//! (model tree's `<visual>` shapes, `StateMsg::body_position` / `body_quaternion`,
//! `payload_mass`) => (meshes with world transforms, drawn by three-d).
//!
//! [`SceneModel`] is the GPU-free description built from a [`Model`]; [`Scene`] uploads it and
//! draws it into any render target (the window or the off-screen texture of `--screenshot`).
//! In picking mode every body is drawn unlit in its own [`pick_colour`] on black, so a test can
//! find a body's pixels and compare them with where the state says the body is.

use crate::shapes::{self, TriMesh};
use crate::terrain::StartBed;
use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};
use sim_ipc::StateMsg;
use sim_ipc::terrain::TerrainView;
use sim_physics::model::Model;
use three_d::{
    AmbientLight, Camera, ClearState, ColorMaterial, Context, CpuMaterial, CpuMesh,
    DirectionalLight, Gm, Indices, Mat4, Mesh, PhysicalMaterial, Positions, RenderTarget, Srgba,
    Vec3, Viewport, degrees, vec3,
};

/// Bulk density of the soil drawn as the payload, kg/m³.
pub const SOIL_DENSITY: f64 = 1600.0;

/// Vertical field of view of both cameras, degrees.
pub const FOV_Y_DEG: f32 = 45.0;
/// Near and far clip planes, m.
pub const Z_NEAR: f32 = 0.1;
pub const Z_FAR: f32 = 500.0;

/// The colour body `i` is drawn in when picking: `i + 1` in base 4, one digit per channel at
/// levels 0, 85, 170, 255, so any two bodies differ by at least 85 in a channel and none is
/// black (the background). 63 colours, then they repeat. Tests compare with a tolerance of a
/// few units per channel.
pub fn pick_colour(i: usize) -> [u8; 3] {
    let n = i % 63 + 1;
    [(n / 16) % 4, (n / 4) % 4, n % 4].map(|d| (d * 85) as u8)
}

/// One visual shape on one body.
#[derive(Debug, Clone)]
pub struct Item {
    pub body: usize,
    /// Pose in the body frame.
    pub local: Isometry3<f64>,
    pub mesh: TriMesh,
    pub rgba: [f32; 4],
}

/// A hydraulic cylinder drawn between its pins.
#[derive(Debug, Clone)]
pub struct CylinderLine {
    pub name: String,
    pub body_a: usize,
    pub point_a: Vector3<f64>,
    pub body_b: usize,
    pub point_b: Vector3<f64>,
}

/// What the scene draws, from the model, without the GPU.
#[derive(Debug, Clone)]
pub struct SceneModel {
    pub items: Vec<Item>,
    pub cylinders: Vec<CylinderLine>,
    pub body_names: Vec<String>,
    /// The bucket body and its (first) visual box: pose in the body frame, half extents.
    pub bucket: Option<(usize, Isometry3<f64>, Vector3<f64>)>,
    /// The operator's seat: body and marker pose in the body frame.
    pub seat: Option<(usize, Isometry3<f64>)>,
    /// The world has no visual geometry: draw a ground backdrop at z = 0.
    pub backdrop: bool,
    /// Names of the counted contact pairs, in the order of the state's `pair_*` entries
    /// (`ContactModel::counters`), and the moving bodies each joins.
    pub counter_names: Vec<String>,
    pub counter_bodies: Vec<Vec<usize>>,
    /// Shapes that could not be drawn, as sentences.
    pub warnings: Vec<String>,
    /// The model's soil bed at the start (the terrain's colours are relative to it).
    pub start_bed: Option<StartBed>,
}

impl SceneModel {
    pub fn from_model(model: &Model) -> SceneModel {
        let mut items = Vec::new();
        let mut warnings = Vec::new();
        let start_bed = StartBed::of_model(model);
        for (b, body) in model.bodies.iter().enumerate() {
            for g in &body.visuals {
                if b == 0
                    && let Some(bed) = &start_bed
                    && let Some(frame) = ground_around_bed(g, bed)
                {
                    items.extend(frame);
                    continue;
                }
                match shapes::of_shape(&g.shape) {
                    Ok(mesh) => items.push(Item {
                        body: b,
                        local: g.pose,
                        mesh,
                        rgba: g.rgba,
                    }),
                    Err(e) => warnings.push(format!("body '{}': {e}", body.name)),
                }
            }
        }
        let bucket_body = model
            .body_index("bucket")
            .or_else(|| model.bodies.iter().position(|b| b.component == "bucket"));
        // The bucket's first box, or its first mesh's extent about the visual's origin
        // (the shipped buckets are meshes: `models/excavator/meshes/generate.py`).
        let bucket = bucket_body.and_then(|b| {
            model.bodies[b].visuals.iter().find_map(|g| match &g.shape {
                sim_physics::model::Shape::Box { half_extents } => Some((b, g.pose, *half_extents)),
                sim_physics::model::Shape::Mesh { .. } => {
                    let m = crate::shapes::of_shape(&g.shape).ok()?;
                    let mut h = Vector3::zeros();
                    for p in &m.positions {
                        for k in 0..3 {
                            h[k] = f64::max(h[k], f64::from(p[k].abs()));
                        }
                    }
                    (h.min() > 0.0).then_some((b, g.pose, h))
                }
                _ => None,
            })
        });
        let seat = model
            .markers
            .iter()
            .find(|m| m.name == "operator_seat")
            .map(|m| (m.body, m.pose));
        let cylinders = model
            .hydraulics
            .cylinders
            .iter()
            .map(|c| CylinderLine {
                name: c.name.clone(),
                body_a: c.body_a,
                point_a: c.point_a,
                body_b: c.body_b,
                point_b: c.point_b,
            })
            .collect();
        let cm = &model.contact;
        let counter_bodies = (0..cm.counters.len())
            .map(|c| {
                let mut bodies: Vec<usize> = cm
                    .pairs
                    .iter()
                    .filter(|p| p.counter == Some(c))
                    .flat_map(|p| [p.geom_a, p.geom_b])
                    .filter_map(|g| cm.geoms.get(g).map(|g| g.body))
                    .filter(|&b| b != 0)
                    .collect();
                bodies.sort_unstable();
                bodies.dedup();
                bodies
            })
            .collect();
        SceneModel {
            counter_names: cm.counters.clone(),
            counter_bodies,
            backdrop: model.bodies.first().is_none_or(|w| w.visuals.is_empty()),
            items,
            cylinders,
            body_names: model.bodies.iter().map(|b| b.name.clone()).collect(),
            bucket,
            seat,
            warnings,
            start_bed,
        }
    }

    /// The world position of the centre of the bucket's visual box in `st`.
    pub fn bucket_centre(&self, st: &StateMsg) -> Option<Point3<f64>> {
        let (b, local, _) = self.bucket.as_ref()?;
        Some(body_pose(st, *b)? * local * Point3::origin())
    }
}

/// A world box visual that lies flat under the soil bed (its top within 5 cm of the bed's
/// top, its footprint over the whole bed) is the site's ground slab: it would hide a trench
/// cut below its top. It is drawn as a frame of up to four boxes around the bed's footprint
/// instead; `None` for any other visual.
fn ground_around_bed(g: &sim_physics::model::Geometry, bed: &StartBed) -> Option<Vec<Item>> {
    let sim_physics::model::Shape::Box { half_extents: h } = g.shape else {
        return None;
    };
    if g.pose.rotation.angle() > 1e-6 {
        return None;
    }
    let c = g.pose.translation.vector;
    let outer = [c.x - h.x, c.y - h.y, c.x + h.x, c.y + h.y];
    let hole = bed.footprint();
    let covers =
        outer[0] <= hole[0] && outer[1] <= hole[1] && outer[2] >= hole[2] && outer[3] >= hole[3];
    if !covers || (c.z + h.z - bed.max_height()).abs() > 0.05 {
        return None;
    }
    Some(
        crate::terrain::frame_around(outer, hole)
            .into_iter()
            .map(|r| {
                let half = [(r[2] - r[0]) / 2.0, (r[3] - r[1]) / 2.0, h.z];
                Item {
                    body: 0,
                    local: Isometry3::translation((r[0] + r[2]) / 2.0, (r[1] + r[3]) / 2.0, c.z),
                    mesh: shapes::cuboid(half.map(|x| x as f32)),
                    rgba: g.rgba,
                }
            })
            .collect(),
    )
}

/// Body `i`'s pose in `st`, if the state carries it (a zero or non-finite quaternion is
/// not a pose).
pub fn body_pose(st: &StateMsg, i: usize) -> Option<Isometry3<f64>> {
    if i >= (st.body_count as usize).min(st.body_position.len()) {
        return None;
    }
    let p = st.body_position[i];
    let [w, x, y, z] = st.body_quaternion[i];
    let q = Quaternion::new(w, x, y, z);
    let n = q.norm();
    if !(n.is_finite() && n > 1e-9 && p.iter().all(|c| c.is_finite())) {
        return None;
    }
    Some(Isometry3::from_parts(
        Translation3::new(p[0], p[1], p[2]),
        UnitQuaternion::from_quaternion(q),
    ))
}

fn to_mat4(iso: &Isometry3<f64>) -> Mat4 {
    let m = iso.to_homogeneous();
    let s = m.as_slice(); // column-major, as cgmath's constructor
    Mat4::new(
        s[0] as f32,
        s[1] as f32,
        s[2] as f32,
        s[3] as f32,
        s[4] as f32,
        s[5] as f32,
        s[6] as f32,
        s[7] as f32,
        s[8] as f32,
        s[9] as f32,
        s[10] as f32,
        s[11] as f32,
        s[12] as f32,
        s[13] as f32,
        s[14] as f32,
        s[15] as f32,
    )
}

fn v3(p: &Point3<f64>) -> Vec3 {
    vec3(p.x as f32, p.y as f32, p.z as f32)
}

fn cpu_mesh(m: &TriMesh) -> CpuMesh {
    CpuMesh {
        positions: Positions::F32(m.positions.iter().map(|p| vec3(p[0], p[1], p[2])).collect()),
        normals: Some(m.normals.iter().map(|n| vec3(n[0], n[1], n[2])).collect()),
        indices: Indices::U32(m.indices.clone()),
        ..Default::default()
    }
}

fn srgba(c: [f32; 4]) -> Srgba {
    let b = |x: f32| (x.clamp(0.0, 1.0) * 255.0).round() as u8;
    Srgba::new(b(c[0]), b(c[1]), b(c[2]), b(c[3]))
}

fn lit(context: &Context, mesh: &TriMesh, rgba: [f32; 4]) -> Gm<Mesh, PhysicalMaterial> {
    Gm::new(
        Mesh::new(context, &cpu_mesh(mesh)),
        PhysicalMaterial::new_opaque(
            context,
            &CpuMaterial {
                albedo: srgba(rgba),
                roughness: 0.7,
                metallic: 0.0,
                // Much cheaper than the default Cook-Torrance on a software renderer.
                lighting_model: three_d::LightingModel::Blinn,
                ..Default::default()
            },
        ),
    )
}

/// Which camera looks at the scene.
pub use crate::cli::CameraMode;

/// The uploaded scene.
pub struct Scene {
    pub model: SceneModel,
    parts: Vec<(usize, Isometry3<f64>, Gm<Mesh, PhysicalMaterial>)>,
    /// A unit cylinder along z (radius 1, length 1, centred) for the hydraulic cylinders.
    cylinder: Gm<Mesh, PhysicalMaterial>,
    /// A unit box (half extents 1) for the payload.
    payload: Gm<Mesh, PhysicalMaterial>,
    ground: Gm<Mesh, PhysicalMaterial>,
    /// Bodies of a counted pair in contact are drawn in this.
    highlight: PhysicalMaterial,
    ambient: AmbientLight,
    sun: DirectionalLight,
    /// Bodies not drawn (the cabin in the seat view).
    hidden: Option<usize>,
    context: Context,
    /// The soil bed's mesh and the (generation, revision) of the view it was built from.
    terrain: Option<Gm<Mesh, PhysicalMaterial>>,
    terrain_key: Option<(u64, u64)>,
    /// Draw the site and the terrain only: no machine bodies, cylinders or payload.
    pub site_only: bool,
}

/// The colour of the scene's background (sky).
pub const SKY: [f32; 4] = [0.62, 0.74, 0.86, 1.0];

impl Scene {
    pub fn new(context: &Context, model: SceneModel) -> Scene {
        let parts = model
            .items
            .iter()
            .map(|it| (it.body, it.local, lit(context, &it.mesh, it.rgba)))
            .collect();
        let mut ground = lit(
            context,
            &shapes::cuboid([40.0, 40.0, 0.05]),
            [0.55, 0.47, 0.33, 1.0],
        );
        ground.set_transformation(Mat4::from_translation(vec3(0.0, 0.0, -0.05)));
        let highlight = PhysicalMaterial::new_opaque(
            context,
            &CpuMaterial {
                albedo: Srgba::new(235, 30, 30, 255),
                emissive: Srgba::new(120, 0, 0, 255),
                roughness: 0.7,
                lighting_model: three_d::LightingModel::Blinn,
                ..Default::default()
            },
        );
        Scene {
            highlight,
            parts,
            cylinder: lit(
                context,
                &shapes::cylinder(1.0, 1.0),
                [0.75, 0.75, 0.78, 1.0],
            ),
            payload: lit(context, &shapes::cuboid([1.0; 3]), [0.42, 0.3, 0.18, 1.0]),
            ground,
            ambient: AmbientLight::new(context, 0.45, Srgba::WHITE),
            sun: DirectionalLight::new(context, 2.2, Srgba::WHITE, vec3(-0.4, 0.3, -1.0)),
            hidden: None,
            context: context.clone(),
            terrain: None,
            terrain_key: None,
            site_only: false,
            model,
        }
    }

    /// Rebuilds the terrain mesh when `view` holds another bed than the one drawn.
    /// Returns whether a mesh is drawn.
    pub fn set_terrain(&mut self, view: &TerrainView) -> bool {
        let key = (view.generation, view.revision);
        if self.terrain_key != Some(key) {
            self.terrain_key = Some(key);
            self.terrain =
                crate::terrain::mesh(view, self.model.start_bed.as_ref()).map(|(m, colours)| {
                    let mut cpu = cpu_mesh(&m);
                    cpu.colors = Some(
                        colours
                            .iter()
                            .map(|c| srgba([c[0], c[1], c[2], 1.0]))
                            .collect(),
                    );
                    Gm::new(
                        Mesh::new(&self.context, &cpu),
                        PhysicalMaterial::new_opaque(
                            &self.context,
                            &CpuMaterial {
                                albedo: Srgba::WHITE,
                                roughness: 0.9,
                                metallic: 0.0,
                                lighting_model: three_d::LightingModel::Blinn,
                                ..Default::default()
                            },
                        ),
                    )
                });
        }
        self.terrain.is_some()
    }

    /// Places every body as `st` says; bodies the state does not carry are not drawn.
    /// Returns the number of parts placed.
    pub fn update(&mut self, st: &StateMsg) -> usize {
        let mut placed = 0;
        for (body, local, gm) in &mut self.parts {
            if let Some(pose) = body_pose(st, *body) {
                gm.set_transformation(to_mat4(&(pose * *local)));
                placed += 1;
            }
        }
        placed
    }

    /// The moving bodies of the counted pairs that are in contact in `st`.
    pub fn touching(&self, st: &StateMsg) -> Vec<usize> {
        let n = (st.pair_count as usize)
            .min(st.pair_in_contact.len())
            .min(self.model.counter_bodies.len());
        let mut v: Vec<usize> = (0..n)
            .filter(|&i| st.pair_in_contact[i] != 0)
            .flat_map(|i| self.model.counter_bodies[i].iter().copied())
            .collect();
        v.sort_unstable();
        v.dedup();
        v
    }

    /// A camera for `mode` in `viewport`: the orbit camera as given, or the seat's view.
    pub fn seat_camera(&self, st: &StateMsg, viewport: Viewport) -> Option<Camera> {
        let (b, marker) = self.model.seat.as_ref()?;
        let frame = body_pose(st, *b)? * marker;
        let eye = frame * Point3::new(0.0, 0.0, 0.75);
        let ahead = frame * Point3::new(4.0, 0.0, -0.6);
        let up = frame.rotation * Vector3::z();
        Some(Camera::new_perspective(
            viewport,
            v3(&eye),
            v3(&ahead),
            vec3(up.x as f32, up.y as f32, up.z as f32),
            degrees(FOV_Y_DEG),
            Z_NEAR,
            Z_FAR,
        ))
    }

    /// Hides the body carrying the seat (its walls would block the seat view) or nothing.
    pub fn set_seat_view(&mut self, seat: bool) {
        self.hidden = if seat {
            self.model.seat.as_ref().map(|s| s.0)
        } else {
            None
        };
    }

    fn cylinder_transforms(&self, st: &StateMsg) -> Vec<Mat4> {
        let mut out = Vec::new();
        for c in &self.model.cylinders {
            let (Some(pa), Some(pb)) = (body_pose(st, c.body_a), body_pose(st, c.body_b)) else {
                continue;
            };
            let a = pa * Point3::from(c.point_a);
            let b = pb * Point3::from(c.point_b);
            let d = b - a;
            let len = d.norm();
            if !len.is_finite() || len <= 1e-6 {
                continue;
            }
            let rot = UnitQuaternion::rotation_between(&Vector3::z(), &d).unwrap_or_else(|| {
                UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
            });
            let mid = a + 0.5 * d;
            let iso = Isometry3::from_parts(Translation3::from(mid.coords), rot);
            out.push(to_mat4(&iso) * Mat4::from_nonuniform_scale(0.09, 0.09, len as f32));
        }
        out
    }

    /// The payload as a heap on the bucket's visual box: its footprint, the height the soil
    /// volume takes on it.
    fn payload_transform(&self, st: &StateMsg) -> Option<Mat4> {
        if !st.payload_mass.is_finite() || st.payload_mass <= 0.5 {
            return None;
        }
        let (b, local, h) = self.model.bucket.as_ref()?;
        let pose = body_pose(st, *b)? * local;
        let area = 4.0 * h.x * h.y * 0.81;
        let height = (st.payload_mass / SOIL_DENSITY / area).min(2.0 * h.z);
        let centre = pose * Point3::new(0.0, 0.0, h.z + 0.5 * height);
        let iso = Isometry3::from_parts(Translation3::from(centre.coords), pose.rotation);
        Some(
            to_mat4(&iso)
                * Mat4::from_nonuniform_scale(
                    (0.9 * h.x) as f32,
                    (0.9 * h.y) as f32,
                    (0.5 * height) as f32,
                ),
        )
    }

    /// Clears `viewport` of `target` and draws the scene of `st` (or the bare site without a
    /// state) with `camera`; `pick` draws every moving body in its [`pick_colour`] on black,
    /// unlit, without the site, cylinders and payload.
    pub fn render(
        &mut self,
        target: &RenderTarget,
        camera: &Camera,
        st: Option<&StateMsg>,
        pick: bool,
    ) {
        let vp = camera.viewport();
        let scissor = vp.into();
        let bg = if pick { [0.0, 0.0, 0.0, 1.0] } else { SKY };
        target.clear_partially(
            scissor,
            ClearState::color_and_depth(bg[0], bg[1], bg[2], bg[3], 1.0),
        );
        let st_placed = st.map(|s| (s, self.update(s)));
        let lights: [&dyn three_d::Light; 2] = [&self.ambient, &self.sun];
        if pick {
            if let Some((s, _)) = st_placed {
                // Moving bodies only: the site (world) would hide a bucket in the pit.
                for (body, _, gm) in &self.parts {
                    if *body == 0 || body_pose(s, *body).is_none() || Some(*body) == self.hidden {
                        continue;
                    }
                    let [r, g, b] = pick_colour(*body);
                    let m = ColorMaterial {
                        color: Srgba::new(r, g, b, 255),
                        ..Default::default()
                    };
                    target.render_partially_with_material(scissor, &m, camera, [&gm.geometry], &[]);
                }
            }
            return;
        }
        if self.model.backdrop {
            target.render_partially(scissor, camera, [&self.ground], &lights);
        }
        if let Some(t) = &self.terrain {
            target.render_partially(scissor, camera, [t], &lights);
        }
        let Some((s, _)) = st_placed else {
            return;
        };
        if self.site_only {
            let site = self
                .parts
                .iter()
                .filter(|(b, _, _)| *b == 0)
                .map(|(_, _, gm)| gm);
            target.render_partially(scissor, camera, site, &lights);
            return;
        }
        let hidden = self.hidden;
        let touching = self.touching(s);
        let visible = self
            .parts
            .iter()
            .filter(|(b, _, _)| {
                body_pose(s, *b).is_some() && Some(*b) != hidden && !touching.contains(b)
            })
            .map(|(_, _, gm)| gm);
        target.render_partially(scissor, camera, visible, &lights);
        for (_, _, gm) in self.parts.iter().filter(|(b, _, _)| touching.contains(b)) {
            target.render_partially_with_material(
                scissor,
                &self.highlight,
                camera,
                [&gm.geometry],
                &lights,
            );
        }
        for t in self.cylinder_transforms(s) {
            self.cylinder.set_transformation(t);
            target.render_partially(scissor, camera, [&self.cylinder], &lights);
        }
        if let Some(t) = self.payload_transform(s) {
            self.payload.set_transformation(t);
            target.render_partially(scissor, camera, [&self.payload], &lights);
        }
    }
}

/// The default orbit camera: looking at the machine from the front left, above.
pub fn default_eye_target() -> ([f32; 3], [f32; 3]) {
    ([9.0, -11.0, 6.5], [2.5, 0.0, 1.2])
}

/// The orbit camera for `viewport`.
pub fn orbit_camera(viewport: Viewport, eye: [f32; 3], target: [f32; 3]) -> Camera {
    Camera::new_perspective(
        viewport,
        vec3(eye[0], eye[1], eye[2]),
        vec3(target[0], target[1], target[2]),
        vec3(0.0, 0.0, 1.0),
        degrees(FOV_Y_DEG),
        Z_NEAR,
        Z_FAR,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use sim_ipc::Message;

    #[test]
    fn pick_colours_are_distinct_and_never_black() {
        let c: Vec<_> = (0..63).map(pick_colour).collect();
        for (i, a) in c.iter().enumerate() {
            assert!(a.iter().any(|&x| x >= 85), "{i}: {a:?}");
            for b in &c[..i] {
                let d = a.iter().zip(b).map(|(x, y)| x.abs_diff(*y)).max();
                assert!(d >= Some(85), "{a:?} vs {b:?}");
            }
        }
    }

    #[test]
    fn excavator_scene_has_every_visual_the_bucket_and_the_seat() {
        let model = Model::load(sim_physics::load::default_model()).expect("model");
        let s = SceneModel::from_model(&model);
        let visuals: usize = model.bodies.iter().map(|b| b.visuals.len()).sum();
        // The site's ground slab is drawn as a frame of four boxes around the sand pit (so
        // a trench below its top shows): three items more than visuals.
        assert_eq!(s.items.len(), visuals + 3);
        let bed = s.start_bed.as_ref().expect("the sand pit");
        let [x0, y0, x1, y1] = bed.footprint();
        let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
        let world_boxes = s.items.iter().filter(|it| it.body == 0).count();
        assert!(world_boxes >= 4);
        for it in s.items.iter().filter(|it| it.body == 0) {
            // No world shape lies over the pit's centre at ground level.
            let p = it.local.inverse() * Point3::new(cx, cy, -0.005);
            let (lo, hi) = it.mesh.positions.iter().fold(
                ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]),
                |(lo, hi), q| {
                    (
                        [lo[0].min(q[0]), lo[1].min(q[1]), lo[2].min(q[2])],
                        [hi[0].max(q[0]), hi[1].max(q[1]), hi[2].max(q[2])],
                    )
                },
            );
            let covers = (0..3).all(|k| lo[k] as f64 <= p[k] && p[k] <= hi[k] as f64);
            assert!(!covers, "a world shape covers the pit at ({cx}, {cy})");
        }
        assert!(s.warnings.is_empty(), "{:?}", s.warnings);
        let (b, _, h) = s.bucket.expect("bucket");
        assert_eq!(model.bodies[b].name, "bucket");
        // The bucket's visual is its mesh (shell, side plates, teeth): the payload heap sits
        // on its extent, the medium bucket's 0.75 m breadth and 30 mm side plates across.
        let Some(sim_physics::model::Shape::Mesh { .. }) =
            model.bodies[b].visuals.first().map(|g| &g.shape)
        else {
            panic!("the bucket's first visual is not a mesh");
        };
        assert!((h.y - 0.405).abs() < 1e-3, "{h:?}");
        assert!(h.x > 0.6 && h.z > 0.4, "{h:?}");
        assert!(s.seat.is_some());
        // The counted pairs of the site, with the moving bodies they join.
        let bucket_hopper = s
            .counter_names
            .iter()
            .position(|n| n == "bucket-hopper")
            .expect("bucket-hopper counter");
        assert_eq!(s.counter_bodies[bucket_hopper], [b]);
        assert!(!s.backdrop, "the site has its own ground");
        let mut st = StateMsg::new();
        assert!(
            s.bucket_centre(&st).is_none(),
            "no bodies in an empty state"
        );
        st.body_count = model.bodies.len() as u32;
        for q in st.body_quaternion.iter_mut() {
            *q = [1.0, 0.0, 0.0, 0.0];
        }
        st.body_position[b] = [5.0, 0.0, 1.0];
        let c = s.bucket_centre(&st).unwrap();
        assert!((c - Point3::new(5.7, 0.0, 0.8)).norm() < 1e-12, "{c}");
        st.body_quaternion[b] = [0.0; 4];
        assert!(body_pose(&st, b).is_none());
    }
}
