//! Bad input is rejected at set-up with an error that says what is wrong, and, placed at
//! the element that described it, where: malformed and empty meshes, degenerate shapes,
//! heightfields with the wrong sample count, negative soil parameters.

use nalgebra::{Isometry3, Vector3};
use sim_physics::contact::{
    ContactError, ContactModelBuilder, Friction, GeometryError, Material, MeshUse, ShapeDesc,
};
use sim_physics::model::spec::Source;
use sim_physics::model::{Location, Shape};
use sim_physics::terrain::heightfield::{HeightGrid, HeightGridError};
use sim_physics::terrain::soil::{Soil, SoilParams};

fn temp_file(name: &str, text: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("contact_errors_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn source() -> Source {
    Source {
        location: Location {
            file: "models/site/environment.xml".into(),
            line: 12,
            column: 5,
        },
        element: "environment/collision[hopper]".into(),
    }
}

fn mesh(file: std::path::PathBuf) -> Shape {
    Shape::Mesh {
        file,
        scale: Vector3::new(1.0, 1.0, 1.0),
    }
}

#[test]
fn malformed_mesh_names_the_obj_file_and_line_and_the_xml_element() {
    let f = temp_file(
        "bad.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 17\n",
    );
    let e = sim_physics::load::mesh::shape_desc(&mesh(f), MeshUse::ConvexHull).unwrap_err();
    let s = e.to_string();
    assert!(s.contains("bad.obj:6") && s.contains("vertex 17"), "{s}");
    let f = temp_file("nan.obj", "v 0 0 0\nv 1 0 x\n");
    let s = sim_physics::load::mesh::shape_desc(&mesh(f), MeshUse::TriMesh)
        .unwrap_err()
        .to_string();
    assert!(
        s.contains("nan.obj:2") && s.contains("'x' is not a number"),
        "{s}"
    );
    let missing = std::env::temp_dir().join("contact_errors_no_such.obj");
    let s = sim_physics::load::mesh::shape_desc(&mesh(missing), MeshUse::TriMesh)
        .unwrap_err()
        .to_string();
    assert!(s.contains("cannot read the file"), "{s}");
    // Placed at the XML element that asked for the mesh.
    let err = ContactError::Geometry {
        geom: "hopper".into(),
        error: e,
    };
    let load = sim_physics::load::compile::contact_error_at(&err, &source()).to_string();
    println!("{load}");
    assert!(
        load.starts_with("models/site/environment.xml:12:5: in <environment/collision[hopper]>: collision geometry 'hopper': malformed mesh"),
        "{load}"
    );
}

#[test]
fn empty_mesh_and_flat_hull_are_rejected() {
    let f = temp_file("empty.obj", "# exported with no faces\nv 0 0 0\n");
    let e = sim_physics::load::mesh::shape_desc(&mesh(f.clone()), MeshUse::TriMesh).unwrap_err();
    assert_eq!(e, GeometryError::EmptyMesh { file: f });
    let flat = temp_file(
        "flat.obj",
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n",
    );
    let desc = sim_physics::load::mesh::shape_desc(&mesh(flat), MeshUse::ConvexHull).unwrap();
    let mut b = ContactModelBuilder::new(Vector3::zeros());
    let e = b
        .geom("bucket", 1, &desc, &Isometry3::identity())
        .unwrap_err();
    let s = e.to_string();
    println!("{s}");
    assert!(
        s.contains("'bucket'") && s.contains("degenerate convex hull"),
        "{s}"
    );
}

#[test]
fn degenerate_primitive_shapes_are_rejected_naming_the_geometry() {
    let mut b = ContactModelBuilder::new(Vector3::zeros());
    let cases = [
        (
            ShapeDesc::Box {
                half_extents: Vector3::new(0.5, 0.0, 0.5),
            },
            "degenerate box",
        ),
        (ShapeDesc::Sphere { radius: 0.0 }, "degenerate sphere"),
        (
            ShapeDesc::Capsule {
                radius: 0.1,
                length: -1.0,
            },
            "degenerate capsule",
        ),
        (
            ShapeDesc::TriMesh {
                vertices: vec![Vector3::zeros(), Vector3::x(), Vector3::x()],
                triangles: vec![[0, 1, 2]],
            },
            "zero area",
        ),
    ];
    for (desc, what) in cases {
        let s = b
            .geom("boom", 2, &desc, &Isometry3::identity())
            .unwrap_err()
            .to_string();
        println!("{s}");
        assert!(s.contains("'boom'") && s.contains(what), "{s}");
    }
    // A triangle mesh on a moving body is refused: it is for static objects.
    let tri = ShapeDesc::TriMesh {
        vertices: vec![Vector3::zeros(), Vector3::x(), Vector3::y()],
        triangles: vec![[0, 1, 2]],
    };
    assert!(b.geom("plate", 2, &tri, &Isometry3::identity()).is_err());
    // Materials.
    let e = b
        .material(
            "rubber",
            Material {
                stiffness: -1.0,
                damping: 0.0,
                friction: Friction::None,
            },
        )
        .unwrap_err();
    assert!(e.to_string().contains("'rubber': stiffness = -1"), "{e}");
}

#[test]
fn heightfield_with_wrong_sample_count_is_rejected() {
    let e = HeightGrid::new(10, 8, 0.5, 0.5, [0.0, 0.0], vec![0.0; 79]).unwrap_err();
    assert_eq!(
        e,
        HeightGridError::WrongSampleCount {
            nx: 10,
            ny: 8,
            expected: 80,
            found: 79
        }
    );
    // A grid assembled by hand with inconsistent fields is caught when compiled.
    let bad = HeightGrid {
        nx: 4,
        ny: 4,
        dx: 1.0,
        dy: 1.0,
        origin: [0.0, 0.0],
        heights: vec![0.0; 15],
    };
    let mut b = ContactModelBuilder::new(Vector3::zeros());
    let s = b
        .geom(
            "terrain",
            0,
            &ShapeDesc::HeightField(bad),
            &Isometry3::identity(),
        )
        .unwrap_err()
        .to_string();
    println!("{s}");
    assert!(
        s.contains("'terrain'") && s.contains("needs 16 heights, found 15"),
        "{s}"
    );
}

#[test]
fn negative_soil_parameters_are_rejected_naming_the_parameter() {
    for (name, params) in [
        (
            "cohesion",
            SoilParams {
                cohesion: -1e3,
                ..SoilParams::sand()
            },
        ),
        (
            "density",
            SoilParams {
                density: -2000.0,
                ..SoilParams::sand()
            },
        ),
        (
            "surcharge",
            SoilParams {
                surcharge: -5.0,
                ..SoilParams::sand()
            },
        ),
        (
            "tool_friction_angle",
            SoilParams {
                tool_friction_angle: -0.2,
                ..SoilParams::sand()
            },
        ),
    ] {
        let e = Soil::new(params, 9.81, 1.0).unwrap_err();
        println!("{e}");
        assert_eq!(e.parameter, name);
        assert!(e.to_string().contains(name));
    }
}
