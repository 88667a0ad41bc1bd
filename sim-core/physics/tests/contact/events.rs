//! Named collision counts (excavator paper section 2.3: bucket-hopper, boom/arm/bucket-pole):
//! every contact event is counted exactly once, chatter included.

use nalgebra::{Isometry3, Matrix3, Vector3};
use sim_physics::contact::{
    ContactData, ContactModel, ContactModelBuilder, EventKind, Friction, Material, MeshUse,
    ShapeDesc,
};
use sim_physics::model::Shape;
use sim_testkit::fixtures::contact::{Body, World};

const H: f64 = 1e-3;

/// An open box (floor and four walls, no top): the hopper, as an OBJ file.
fn hopper_obj(dir: &std::path::Path) -> std::path::PathBuf {
    let (x0, x1, y0, y1, z0, z1) = (5.0, 7.0, -1.0, 1.0, 0.0, 1.2);
    let v = [
        (x0, y0, z0),
        (x1, y0, z0),
        (x1, y1, z0),
        (x0, y1, z0),
        (x0, y0, z1),
        (x1, y0, z1),
        (x1, y1, z1),
        (x0, y1, z1),
    ];
    let quads = [
        [1, 2, 3, 4], // floor
        [1, 2, 6, 5],
        [2, 3, 7, 6],
        [3, 4, 8, 7],
        [4, 1, 5, 8],
    ];
    let mut s = String::from("# hopper\n");
    for (x, y, z) in v {
        s += &format!("v {x} {y} {z}\n");
    }
    for q in quads {
        s += &format!("f {} {} {} {}\n", q[0], q[1], q[2], q[3]);
    }
    let path = dir.join("hopper.obj");
    std::fs::write(&path, s).unwrap();
    path
}

struct Site {
    model: ContactModel,
    pairs: [usize; 4],
}

/// Bodies: 1 bucket (box), 2 boom (capsule along x), 3 arm (capsule along x). World:
/// hopper (triangle mesh from OBJ) and the electric pole (cylinder).
fn site() -> Site {
    // One folder per call: the tests run in parallel threads, and a shared file would be
    // read by one test while another rewrites it.
    static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let call = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let dir = std::env::temp_dir().join(format!("contact_events_{}_{call}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let hopper_file = hopper_obj(&dir);
    let mut b = ContactModelBuilder::new(Vector3::new(0.0, 0.0, -9.81)).release_gap(0.01);
    let hopper_desc = sim_physics::load::mesh::shape_desc(
        &Shape::Mesh {
            file: hopper_file,
            scale: Vector3::new(1.0, 1.0, 1.0),
        },
        MeshUse::TriMesh,
    )
    .unwrap();
    let hopper = b
        .geom("hopper", 0, &hopper_desc, &Isometry3::identity())
        .unwrap();
    let pole = b
        .geom(
            "pole",
            0,
            &ShapeDesc::Cylinder {
                radius: 0.15,
                length: 8.0,
            },
            &Isometry3::translation(3.0, 3.0, 4.0),
        )
        .unwrap();
    let bucket = b
        .geom(
            "bucket",
            1,
            &ShapeDesc::Box {
                half_extents: Vector3::new(0.5, 0.4, 0.4),
            },
            &Isometry3::identity(),
        )
        .unwrap();
    let along_x = Isometry3::rotation(Vector3::new(0.0, std::f64::consts::FRAC_PI_2, 0.0));
    let boom = b
        .geom(
            "boom",
            2,
            &ShapeDesc::Capsule {
                radius: 0.2,
                length: 3.0,
            },
            &along_x,
        )
        .unwrap();
    let arm = b
        .geom(
            "arm",
            3,
            &ShapeDesc::Capsule {
                radius: 0.15,
                length: 2.0,
            },
            &along_x,
        )
        .unwrap();
    let steel = b
        .material(
            "steel",
            Material {
                stiffness: 1e7,
                damping: 1e4,
                friction: Friction::Coulomb {
                    mu: 0.3,
                    slip_velocity: 0.01,
                },
            },
        )
        .unwrap();
    let p0 = b
        .pair(
            "bucket-hopper",
            bucket,
            hopper,
            steel,
            Some("bucket-hopper"),
        )
        .unwrap();
    let p1 = b
        .pair("boom-pole", boom, pole, steel, Some("pole"))
        .unwrap();
    let p2 = b.pair("arm-pole", arm, pole, steel, Some("pole")).unwrap();
    let p3 = b
        .pair("bucket-pole", bucket, pole, steel, Some("pole"))
        .unwrap();
    Site {
        model: b.build().unwrap(),
        pairs: [p0, p1, p2, p3],
    }
}

fn kinematic_world() -> World {
    World::new(
        vec![
            Body::kinematic(Vector3::new(0.0, 0.0, 3.0), Matrix3::identity()),
            Body::kinematic(Vector3::new(0.0, 6.0, 2.0), Matrix3::identity()),
            Body::kinematic(Vector3::new(0.0, -6.0, 5.0), Matrix3::identity()),
        ],
        Vector3::zeros(),
    )
}

/// Moves kinematic body `i` to `p` over one step.
fn drive(world: &mut World, i: usize, p: Vector3<f64>) {
    let b = world.body_mut(i);
    b.vel = (p - b.pos) / H;
}

#[test]
fn bucket_pressed_on_the_hopper_wall_with_chatter_counts_one_collision_per_contact() {
    let s = site();
    let mut data = ContactData::new(&s.model);
    let mut world = kinematic_world();
    // The bucket's face meets the hopper's outer wall (x = 5) when its centre is at x = 4.5.
    let touch = 4.5;
    let mut path = Vec::new();
    let (y, z) = (0.0, 0.8);
    for i in 0..1000 {
        path.push(3.5 + (touch + 0.004 - 3.5) * i as f64 / 1000.0);
    }
    // Chatter: in and out by 2-3 mm, inside the 10 mm release gap, 40 times.
    for i in 0..2000 {
        let t = i as f64 * H;
        path.push(touch - 0.0005 + 0.0025 * (2.0 * std::f64::consts::PI * 20.0 * t).sin());
    }
    for i in 0..1000 {
        path.push(touch - 0.5 * i as f64 / 1000.0);
    }
    // Second contact, then away.
    for i in 0..1000 {
        path.push(touch - 0.5 + 0.503 * i as f64 / 1000.0);
    }
    for i in 0..1000 {
        path.push(touch + 0.003 - 1.0 * i as f64 / 1000.0);
    }
    let mut touching_steps_out = 0;
    for x in path {
        drive(&mut world, 1, Vector3::new(x, y, z));
        world.step(&s.model, &mut data, H, &[]);
        if data.tracks[s.pairs[0]].distance > 0.0 && data.points[s.pairs[0]].len == 0 {
            touching_steps_out += 1;
        }
    }
    let begins = data
        .events
        .recent()
        .filter(|e| e.pair as usize == s.pairs[0] && e.kind == EventKind::Begin)
        .count();
    let impact: Vec<(f64, f64)> = data
        .events
        .recent()
        .filter(|e| e.kind == EventKind::Begin)
        .map(|e| (e.time, e.impact_speed))
        .collect();
    println!(
        "bucket-hopper: {} collisions ({begins} begin events, impact speeds {impact:.3?} m/s), {touching_steps_out} steps apart during chatter",
        data.count(&s.model, "bucket-hopper").unwrap()
    );
    assert!(touching_steps_out > 100, "the chatter must really separate");
    assert_eq!(data.count(&s.model, "bucket-hopper"), Some(2));
    assert_eq!(begins, 2);
    assert!((impact[0].1 - 1.004).abs() < 0.01 && (impact[1].1 - 0.503).abs() < 0.01);
    assert_eq!(data.count(&s.model, "pole"), Some(0));
}

#[test]
fn boom_and_arm_hitting_the_pole_count_on_the_pole_counter_once_per_contact() {
    let s = site();
    let mut data = ContactData::new(&s.model);
    let mut world = kinematic_world();
    // The boom capsule (axis along x, centre y) touches the pole (x = 3, y = 3) when its
    // centre line is within 0.35 m of the pole axis: a slewing sweep past the pole and back.
    let boom_y = |t: f64| 4.0 - 2.0 * (std::f64::consts::PI * t / 2.0).sin();
    for i in 0..2000 {
        let t = i as f64 * H;
        drive(&mut world, 2, Vector3::new(3.0, boom_y(t), 2.0));
        world.step(&s.model, &mut data, H, &[]);
    }
    // The arm comes to rest against the pole with a vibrating contact.
    for i in 0..3000 {
        let t = i as f64 * H;
        let y = if t < 1.0 {
            -2.0 + (3.0 - 0.3 - 0.001 - (-2.0)) * t
        } else {
            3.0 - 0.3 - 0.001 + 0.002 * (2.0 * std::f64::consts::PI * 30.0 * t).sin()
        };
        drive(&mut world, 3, Vector3::new(3.0, y, 5.0));
        world.step(&s.model, &mut data, H, &[]);
    }
    let per_pair: Vec<usize> = s.pairs[1..]
        .iter()
        .map(|&p| {
            data.events
                .recent()
                .filter(|e| e.pair as usize == p && e.kind == EventKind::Begin)
                .count()
        })
        .collect();
    println!(
        "pole: {} collisions (boom {}, arm {}, bucket {})",
        data.count(&s.model, "pole").unwrap(),
        per_pair[0],
        per_pair[1],
        per_pair[2]
    );
    assert_eq!(per_pair, vec![2, 1, 0]);
    assert_eq!(data.count(&s.model, "pole"), Some(3));
}

#[test]
fn a_box_dropped_into_the_hopper_settles_as_one_collision() {
    let s = site();
    let mut data = ContactData::new(&s.model);
    let mut world = kinematic_world();
    world.bodies[0] = Body::free_box(
        500.0,
        Vector3::new(0.5, 0.4, 0.4),
        Vector3::new(6.0, 0.0, 0.405),
    );
    world.gravity = Vector3::new(0.0, 0.0, -9.81);
    for b in &mut world.bodies[1..] {
        b.vel = Vector3::zeros();
    }
    for _ in 0..3000 {
        world.step(&s.model, &mut data, H, &[]);
    }
    let z = world.body(1).pos.z;
    println!(
        "box settled at z = {z:.5} m on the hopper floor, {} collision(s)",
        data.count(&s.model, "bucket-hopper").unwrap()
    );
    assert!((z - (0.4 - 500.0 * 9.81 / 1e7)).abs() < 1e-4);
    assert_eq!(data.count(&s.model, "bucket-hopper"), Some(1));
}
