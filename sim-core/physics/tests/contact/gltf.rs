//! glTF 2.0 collision meshes: `.gltf` with a base64 data URI or an external `.bin`, `.glb`;
//! node transforms; the same convex hull and triangle mesh as the OBJ of the same cube; and
//! malformed files rejected naming the file (and, through a model, the XML element).
//!
//! The glTF files are written by the tests themselves, from a unit cube.

use nalgebra::Vector3;
use parry3d_f64::math::Pose;
use parry3d_f64::shape::Shape as _;
use sim_physics::contact::geometry::{Compiled, Convex};
use sim_physics::load::mesh::load_mesh;
use sim_physics::model::Model;
use std::path::{Path, PathBuf};

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("contact_gltf_{}_{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn one() -> Vector3<f64> {
    Vector3::new(1.0, 1.0, 1.0)
}

/// The unit cube centred on the origin: 8 corners (bit 0 = x, 1 = y, 2 = z), 12 triangles
/// wound outward.
fn cube() -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
    let v: Vec<[f32; 3]> = (0..8)
        .map(|k| {
            let c = |b: u32| if k & (1 << b) != 0 { 0.5 } else { -0.5 };
            [c(0), c(1), c(2)]
        })
        .collect();
    let quads = [
        [0, 2, 6, 4],
        [1, 3, 7, 5],
        [0, 1, 5, 4],
        [2, 3, 7, 6],
        [0, 1, 3, 2],
        [4, 5, 7, 6],
    ];
    let p = |i: u32| Vector3::new(v[i as usize][0], v[i as usize][1], v[i as usize][2]);
    let mut t = Vec::new();
    for q in quads {
        for tri in [[q[0], q[1], q[2]], [q[0], q[2], q[3]]] {
            let n = (p(tri[1]) - p(tri[0])).cross(&(p(tri[2]) - p(tri[0])));
            let c = p(tri[0]) + p(tri[1]) + p(tri[2]);
            t.push(if n.dot(&c) > 0.0 {
                tri
            } else {
                [tri[0], tri[2], tri[1]]
            });
        }
    }
    (v, t)
}

fn cube_obj() -> String {
    let (v, t) = cube();
    let mut s = String::new();
    for p in &v {
        s += &format!("v {} {} {}\n", p[0], p[1], p[2]);
    }
    for f in &t {
        s += &format!("f {} {} {}\n", f[0] + 1, f[1] + 1, f[2] + 1);
    }
    s
}

#[derive(Clone, Copy)]
enum Idx {
    None,
    U8,
    U16,
    U32,
}

/// A one-mesh glTF: its binary buffer and its JSON (`uri` for the buffer, none for GLB;
/// `nodes` the node list, mesh 0 on some of them; `mode` the primitive mode).
struct Doc {
    bin: Vec<u8>,
    idx: Idx,
    n_pos: usize,
    n_idx: usize,
    pos_len: usize,
    mode: u32,
    nodes: String,
}

impl Doc {
    fn cube(idx: Idx) -> Doc {
        let (v, t) = cube();
        let (pos, ind): (Vec<[f32; 3]>, Vec<u32>) = match idx {
            Idx::None => (t.iter().flatten().map(|&i| v[i as usize]).collect(), vec![]),
            _ => (v, t.iter().flatten().copied().collect()),
        };
        let mut bin: Vec<u8> = pos.iter().flatten().flat_map(|x| x.to_le_bytes()).collect();
        let pos_len = bin.len();
        for &i in &ind {
            match idx {
                Idx::U8 => bin.push(i as u8),
                Idx::U16 => bin.extend_from_slice(&(i as u16).to_le_bytes()),
                Idx::U32 => bin.extend_from_slice(&i.to_le_bytes()),
                Idx::None => {}
            }
        }
        Doc {
            bin,
            idx,
            n_pos: pos.len(),
            n_idx: ind.len(),
            pos_len,
            mode: 4,
            nodes: r#"[{"mesh": 0}]"#.into(),
        }
    }

    fn json(&self, uri: Option<&str>) -> String {
        let uri = uri
            .map(|u| format!(r#", "uri": "{u}""#))
            .unwrap_or_default();
        let (indices, view, accessor) = match self.idx {
            Idx::None => (String::new(), String::new(), String::new()),
            k => {
                let ct = match k {
                    Idx::U8 => 5121,
                    Idx::U16 => 5123,
                    _ => 5125,
                };
                (
                    r#", "indices": 1"#.to_string(),
                    format!(
                        r#", {{"buffer": 0, "byteOffset": {}, "byteLength": {}}}"#,
                        self.pos_len,
                        self.bin.len() - self.pos_len
                    ),
                    format!(
                        r#", {{"bufferView": 1, "componentType": {ct}, "count": {}, "type": "SCALAR"}}"#,
                        self.n_idx
                    ),
                )
            }
        };
        format!(
            r#"{{
  "asset": {{"version": "2.0"}},
  "scene": 0,
  "scenes": [{{"nodes": [0]}}],
  "nodes": {nodes},
  "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0}}{indices}, "mode": {mode}}}]}}],
  "buffers": [{{"byteLength": {len}{uri}}}],
  "bufferViews": [{{"buffer": 0, "byteLength": {pos_len}}}{view}],
  "accessors": [{{"bufferView": 0, "componentType": 5126, "count": {n_pos}, "type": "VEC3",
                  "min": [-0.5, -0.5, -0.5], "max": [0.5, 0.5, 0.5]}}{accessor}]
}}"#,
            nodes = self.nodes,
            mode = self.mode,
            len = self.bin.len(),
            pos_len = self.pos_len,
            n_pos = self.n_pos,
        )
    }

    /// `.gltf` with the buffer as a base64 data URI.
    fn write_embedded(&self, path: &Path) {
        let uri = format!("data:application/octet-stream;base64,{}", base64(&self.bin));
        std::fs::write(path, self.json(Some(&uri))).unwrap();
    }

    /// `.gltf` with the buffer in `bin_name` beside it (`uri` as written in the JSON).
    fn write_external(&self, path: &Path, bin_name: &str, uri: &str) {
        std::fs::write(path.with_file_name(bin_name), &self.bin).unwrap();
        std::fs::write(path, self.json(Some(uri))).unwrap();
    }

    fn write_glb(&self, path: &Path) {
        std::fs::write(path, glb(&self.json(None), &self.bin)).unwrap();
    }
}

fn base64(b: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for c in b.chunks(3) {
        let n = (c[0] as u32) << 16
            | (*c.get(1).unwrap_or(&0) as u32) << 8
            | *c.get(2).unwrap_or(&0) as u32;
        for k in 0..4 {
            if k <= c.len() {
                s.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

fn glb(json: &str, bin: &[u8]) -> Vec<u8> {
    let mut j = json.as_bytes().to_vec();
    while !j.len().is_multiple_of(4) {
        j.push(b' ');
    }
    let mut b = bin.to_vec();
    while !b.len().is_multiple_of(4) {
        b.push(0);
    }
    let total = 12 + 8 + j.len() + 8 + b.len();
    let mut out = b"glTF".to_vec();
    for x in [2, total as u32, j.len() as u32] {
        out.extend_from_slice(&x.to_le_bytes());
    }
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&j);
    out.extend_from_slice(&(b.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&b);
    out
}

fn bbox(v: &[Vector3<f64>]) -> (Vector3<f64>, Vector3<f64>) {
    let mut lo = Vector3::repeat(f64::INFINITY);
    let mut hi = Vector3::repeat(f64::NEG_INFINITY);
    for p in v {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    (lo, hi)
}

/// Signed volume enclosed by the triangles: positive when they are wound outward.
fn signed_volume(v: &[Vector3<f64>], t: &[[u32; 3]]) -> f64 {
    t.iter()
        .map(|f| {
            let (a, b, c) = (v[f[0] as usize], v[f[1] as usize], v[f[2] as usize]);
            a.dot(&b.cross(&c)) / 6.0
        })
        .sum()
}

fn assert_near(a: Vector3<f64>, b: Vector3<f64>, tol: f64) {
    assert!((a - b).amax() <= tol, "{a:?} vs {b:?}");
}

#[test]
fn a_gltf_with_a_data_uri_buffer_loads_the_cube_as_written() {
    let d = dir("embedded");
    let (v, t) = cube();
    for idx in [Idx::U8, Idx::U16, Idx::U32] {
        let f = d.join("cube.gltf");
        Doc::cube(idx).write_embedded(&f);
        let (verts, tris) = load_mesh(&f, &one()).unwrap();
        let expect: Vec<Vector3<f64>> = v
            .iter()
            .map(|p| Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64))
            .collect();
        assert_eq!(verts, expect);
        assert_eq!(tris, t);
    }
    // Non-indexed: one vertex per triangle corner.
    let f = d.join("soup.gltf");
    Doc::cube(Idx::None).write_embedded(&f);
    let (verts, tris) = load_mesh(&f, &Vector3::new(2.0, 1.0, 1.0)).unwrap();
    assert_eq!((verts.len(), tris.len()), (36, 12));
    assert_eq!(tris[1], [3, 4, 5]);
    let (lo, hi) = bbox(&verts);
    assert_eq!(
        (lo, hi),
        (Vector3::new(-1.0, -0.5, -0.5), Vector3::new(1.0, 0.5, 0.5))
    );
    assert!((signed_volume(&verts, &tris) - 2.0).abs() < 1e-12);
}

#[test]
fn a_glb_and_a_gltf_with_an_external_bin_load_the_same_mesh() {
    let d = dir("glb_bin");
    let a = d.join("cube.glb");
    Doc::cube(Idx::U16).write_glb(&a);
    // The buffer file's name has a space, percent-encoded in the URI.
    let b = d.join("cube.gltf");
    Doc::cube(Idx::U16).write_external(&b, "cube data.bin", "cube%20data.bin");
    let ma = load_mesh(&a, &one()).unwrap();
    let mb = load_mesh(&b, &one()).unwrap();
    assert_eq!(ma, mb);
    assert_eq!((ma.0.len(), ma.1.len()), (8, 12));
    assert!((signed_volume(&ma.0, &ma.1) - 1.0).abs() < 1e-12);
    // Extensions are matched without case.
    let c = d.join("CUBE.GLB");
    Doc::cube(Idx::U16).write_glb(&c);
    assert_eq!(load_mesh(&c, &one()).unwrap(), ma);
}

#[test]
fn node_transforms_are_applied_through_the_hierarchy() {
    let d = dir("nodes");
    let f = d.join("moved.glb");
    // Root translated, child scaled; the mesh on the child: v' = t + s v.
    let mut doc = Doc::cube(Idx::U32);
    doc.nodes =
        r#"[{"translation": [1, 2, 3], "children": [1]}, {"scale": [2, 4, 6], "mesh": 0}]"#.into();
    doc.write_glb(&f);
    let (v, t) = load_mesh(&f, &one()).unwrap();
    let (lo, hi) = bbox(&v);
    assert_eq!(lo, Vector3::new(0.0, 0.0, 0.0));
    assert_eq!(hi, Vector3::new(2.0, 4.0, 6.0));
    assert!((signed_volume(&v, &t) - 48.0).abs() < 1e-9);
    // The XML scale applies after, in the file's frame.
    let (v, _) = load_mesh(&f, &Vector3::new(0.5, 0.25, 1.0)).unwrap();
    assert_eq!(bbox(&v).1, Vector3::new(1.0, 1.0, 6.0));

    // A rotation (90° about z) then a matrix (translation x + 10), parent to child.
    let s = std::f32::consts::FRAC_1_SQRT_2;
    doc.nodes = format!(
        r#"[{{"matrix": [1,0,0,0, 0,1,0,0, 0,0,1,0, 10,0,0,1], "children": [1]}},
            {{"rotation": [0, 0, {s}, {s}], "scale": [2, 1, 1], "mesh": 0}}]"#
    );
    doc.write_glb(&f);
    let (v, _) = load_mesh(&f, &one()).unwrap();
    let (lo, hi) = bbox(&v);
    // The x extent (2) turned onto y.
    assert_near(lo, Vector3::new(9.5, -1.0, -0.5), 1e-6);
    assert_near(hi, Vector3::new(10.5, 1.0, 0.5), 1e-6);

    // A mirror keeps the faces wound outward.
    doc.nodes = r#"[{"scale": [-1, 1, 1], "mesh": 0}]"#.into();
    doc.write_glb(&f);
    let (v, t) = load_mesh(&f, &one()).unwrap();
    assert!((signed_volume(&v, &t) - 1.0).abs() < 1e-12);

    // Nodes outside the default scene are not read; two nodes with the mesh give two copies.
    doc.nodes = r#"[{"children": [1, 2]}, {"mesh": 0, "translation": [0, 0, 5]}, {"mesh": 0}, {"mesh": 0, "translation": [99, 0, 0]}]"#.into();
    doc.write_glb(&f);
    let (v, t) = load_mesh(&f, &one()).unwrap();
    assert_eq!((v.len(), t.len()), (16, 24));
    assert_eq!(
        bbox(&v),
        (Vector3::new(-0.5, -0.5, -0.5), Vector3::new(0.5, 0.5, 5.5))
    );
}

fn machine(env: &str, body_mesh: &str) -> String {
    format!(
        r#"<machine name="m">
  <environment>
    <gravity value="0 0 -9.81"/>
    {env}
  </environment>
  <body name="block">
    <inertial mass="1000" inertia="166.7 166.7 166.7"/>
    <collision name="shell" shape="mesh" file="{body_mesh}"/>
  </body>
  <joint name="float" type="free" parent="world" child="block" q0="0 0 1 1 0 0 0"/>
</machine>"#
    )
}

fn load(dir: &Path, text: &str) -> Result<Model, String> {
    Model::from_xml_str(dir.join("machine.xml"), text).map_err(|e| e.to_string())
}

#[test]
fn collision_meshes_from_gltf_compile_as_those_from_obj() {
    let d = dir("model");
    std::fs::write(d.join("cube.obj"), cube_obj()).unwrap();
    Doc::cube(Idx::U16).write_glb(&d.join("cube.glb"));
    Doc::cube(Idx::U8).write_embedded(&d.join("cube.gltf"));
    let env = |f: &str| format!(r#"<collision name="bin" shape="mesh" file="{f}"/>"#);
    let obj = load(&d, &machine(&env("cube.obj"), "cube.obj")).unwrap();
    for f in ["cube.glb", "cube.gltf"] {
        let m = load(&d, &machine(&env(f), f)).unwrap();
        for name in ["block.shell", "world.bin"] {
            let g = |m: &Model| {
                m.contact
                    .geoms
                    .iter()
                    .find(|g| g.name == name)
                    .unwrap_or_else(|| panic!("no geometry {name}"))
                    .shape
                    .clone()
            };
            let (a, b) = (g(&obj), g(&m));
            let (ba, bb) = (a.aabb(&a.local_pose), b.aabb(&b.local_pose));
            assert!(
                (ba.mins - bb.mins).abs().max_element() <= 1e-12,
                "{f} {name}"
            );
            assert!(
                (ba.maxs - bb.maxs).abs().max_element() <= 1e-12,
                "{f} {name}"
            );
            match (&a.compiled, &b.compiled) {
                (Compiled::Convex(Convex::Hull(ha)), Compiled::Convex(Convex::Hull(hb))) => {
                    assert_eq!(name, "block.shell");
                    let (va, vb) = (
                        ha.mass_properties(1.0).mass(),
                        hb.mass_properties(1.0).mass(),
                    );
                    assert!(
                        (va - 1.0).abs() < 1e-12 && (va - vb).abs() < 1e-12,
                        "{va} {vb}"
                    );
                    assert_eq!(ha.points().len(), hb.points().len());
                    let ab = hb.compute_aabb(&Pose::IDENTITY);
                    assert_eq!(ab, ha.compute_aabb(&Pose::IDENTITY));
                }
                (Compiled::TriMesh(ta), Compiled::TriMesh(tb)) => {
                    assert_eq!(name, "world.bin");
                    // tobj may number the vertices in another order: compare the
                    // triangles by their corners (winding kept).
                    let corners = |t: &parry3d_f64::shape::TriMesh| {
                        let mut out: Vec<Vec<f64>> = t
                            .triangles()
                            .map(|tri| {
                                let mut c = [tri.a, tri.b, tri.c];
                                let first = (0..3)
                                    .min_by(|&i, &j| {
                                        c[i].to_array().partial_cmp(&c[j].to_array()).unwrap()
                                    })
                                    .unwrap();
                                c.rotate_left(first);
                                c.iter().flat_map(|p| p.to_array()).collect()
                            })
                            .collect();
                        out.sort_by(|a, b| a.partial_cmp(b).unwrap());
                        out
                    };
                    assert_eq!(corners(ta), corners(tb));
                    assert_eq!(ta.vertices().len(), tb.vertices().len());
                }
                _ => panic!("{f} {name}: not a hull on the body and a triangle mesh on the world"),
            }
        }
    }
}

fn mesh_err(f: &Path) -> String {
    match load_mesh(f, &one()) {
        Ok(_) => panic!("{} loaded", f.display()),
        Err(e) => e.to_string(),
    }
}

#[test]
fn malformed_gltf_is_rejected_naming_the_file_and_through_a_model_the_element() {
    let d = dir("malformed");
    let f = d.join("broken.gltf");
    std::fs::write(&f, r#"{"asset": {"version": "2.0"}, "meshes": ["#).unwrap();
    let e = mesh_err(&f);
    assert!(
        e.contains("broken.gltf") && e.contains("invalid glTF"),
        "{e}"
    );
    // Through a model: the XML file, line and element too.
    let e = load(&d, &machine("", "broken.gltf")).unwrap_err();
    println!("{e}");
    assert!(
        e.contains("machine.xml:8:") && e.contains("block") && e.contains("shell"),
        "{e}"
    );
    assert!(
        e.contains("broken.gltf") && e.contains("invalid glTF"),
        "{e}"
    );
    // Valid JSON, invalid glTF: the crate's validation message.
    std::fs::write(
        &f,
        r#"{"asset": {"version": "2.0"}, "meshes": [{"primitives": [{"attributes": {}}]}]}"#,
    )
    .unwrap();
    let e = mesh_err(&f);
    assert!(e.contains("invalid glTF") && e.contains("POSITION"), "{e}");
    // A POSITION accessor that does not exist (the crate's validation would panic on it).
    std::fs::write(
        &f,
        r#"{"asset": {"version": "2.0"}, "meshes": [{"primitives": [{"attributes": {"POSITION": 7}}]}]}"#,
    )
    .unwrap();
    let e = mesh_err(&f);
    assert!(e.contains("accessor 7 does not exist"), "{e}");
    // An unreadable (here missing) file.
    let e = mesh_err(&d.join("none.glb"));
    assert!(
        e.contains("none.glb") && e.contains("cannot read the file"),
        "{e}"
    );
    // A truncated GLB.
    let g = d.join("short.glb");
    let mut bytes = glb(&Doc::cube(Idx::U16).json(None), &Doc::cube(Idx::U16).bin);
    bytes.truncate(bytes.len() - 20);
    std::fs::write(&g, &bytes).unwrap();
    let e = mesh_err(&g);
    assert!(e.contains("short.glb") && e.contains("invalid glTF"), "{e}");
}

#[test]
fn a_missing_buffer_file_is_named() {
    let d = dir("missing_bin");
    let f = d.join("cube.gltf");
    Doc::cube(Idx::U16).write_external(&f, "cube.bin", "cube.bin");
    std::fs::remove_file(d.join("cube.bin")).unwrap();
    let e = mesh_err(&f);
    assert!(
        e.contains("cube.gltf")
            && e.contains("cannot read the buffer file")
            && e.contains("cube.bin"),
        "{e}"
    );
    let e = load(&d, &machine("", "cube.gltf")).unwrap_err();
    assert!(
        e.contains("machine.xml:8:") && e.contains("cube.bin"),
        "{e}"
    );
    // A buffer shorter than its byteLength, and a URI with a scheme.
    std::fs::write(d.join("cube.bin"), [0u8; 10]).unwrap();
    let e = mesh_err(&f);
    assert!(e.contains("buffer 0 has 10 bytes"), "{e}");
    std::fs::write(
        &f,
        Doc::cube(Idx::U16).json(Some("https://example.com/cube.bin")),
    )
    .unwrap();
    let e = mesh_err(&f);
    assert!(e.contains("is not supported"), "{e}");
}

#[test]
fn an_unsupported_extension_names_the_supported_formats() {
    let d = dir("ext");
    let f = d.join("cube.stl");
    std::fs::write(&f, "solid cube\nendsolid cube\n").unwrap();
    let e = mesh_err(&f);
    assert!(
        e.contains("cube.stl") && e.contains(".obj") && e.contains(".gltf") && e.contains(".glb"),
        "{e}"
    );
    let e = load(&d, &machine("", "cube.stl")).unwrap_err();
    assert!(
        e.contains("machine.xml:8:") && e.contains("unsupported format"),
        "{e}"
    );
    let n = d.join("cube");
    std::fs::write(&n, cube_obj()).unwrap();
    assert!(mesh_err(&n).contains("unsupported format"));
}

#[test]
fn bad_indices_vertices_and_primitives_are_rejected() {
    let d = dir("bad_data");
    let f = d.join("bad.glb");
    // An index past the vertices.
    let mut doc = Doc::cube(Idx::U16);
    let k = doc.pos_len + 2 * 5;
    doc.bin[k..k + 2].copy_from_slice(&8u16.to_le_bytes());
    doc.write_glb(&f);
    let e = mesh_err(&f);
    assert!(
        e.contains("bad.glb") && e.contains("index 5 is 8, out of range for the 8 vertices"),
        "{e}"
    );
    // A vertex that is not finite.
    let mut doc = Doc::cube(Idx::U16);
    doc.bin[12..16].copy_from_slice(&f32::NAN.to_le_bytes());
    doc.write_glb(&f);
    let e = mesh_err(&f);
    assert!(e.contains("vertex 1 is not finite"), "{e}");
    // No triangle primitive: points only.
    let mut doc = Doc::cube(Idx::U16);
    doc.mode = 0;
    doc.write_glb(&f);
    let e = mesh_err(&f);
    assert!(e.contains("no triangle primitives"), "{e}");
    // An accessor past its buffer view.
    let mut doc = Doc::cube(Idx::U16);
    doc.n_pos = 9;
    doc.write_glb(&f);
    let e = mesh_err(&f);
    assert!(
        e.contains("9 elements") && e.contains("need 108 bytes"),
        "{e}"
    );
    // A node hierarchy with a cycle.
    let mut doc = Doc::cube(Idx::U16);
    doc.nodes = r#"[{"children": [1]}, {"children": [0], "mesh": 0}]"#.into();
    doc.write_glb(&f);
    let e = mesh_err(&f);
    assert!(e.contains("reached twice"), "{e}");
    // An index count that is not a multiple of 3.
    let mut doc = Doc::cube(Idx::U16);
    doc.n_idx = 35;
    doc.write_glb(&f);
    let e = mesh_err(&f);
    assert!(e.contains("35 indices is not a multiple of 3"), "{e}");
}
