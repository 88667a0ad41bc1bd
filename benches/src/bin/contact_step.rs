//! Cost of the contact stage at an excavator site: about 20 configured pairs of which a few
//! are in contact, the carriage standing on the terrain with LuGre friction, the bucket
//! brushing the hopper, and the bucket's cutting edge in the soil (resistance, fill, bed
//! update) every step.
//!
//! `cargo run --release -p sim-benches --bin contact_step`
//!
//! Prints the mean time per `contact::step` call (median and best of the repeats), the p50
//! and p99 of single calls, and the ratio to the 5 µs target, for the whole stage and for
//! the same site without soil. The body motion is precomputed so that only the stage is
//! timed. `-- STEPS REPEATS` overrides the run length (20000 x 7), for profilers.

use nalgebra::{Isometry3, Matrix3, Rotation3, Vector3};
use sim_physics::contact::{
    self, Bodies, ContactData, ContactModel, ContactModelBuilder, Friction, Material, ShapeDesc,
};
use sim_physics::mbs::spatial::{Force, Motion};
use sim_physics::terrain::bucket::{BucketSpec, Hopper, SoilModel};
use sim_physics::terrain::heightfield::HeightGrid;
use sim_physics::terrain::lugre::LuGre;
use sim_physics::terrain::soil::{Soil, SoilParams};
use std::time::Instant;

const TARGET_US: f64 = 5.0;
const H: f64 = 1e-3;
const BODIES: usize = 6;

fn site(with_soil: bool) -> ContactModel {
    let mut b = ContactModelBuilder::new(Vector3::new(0.0, 0.0, -9.81));
    let mut hs = Vec::with_capacity(81 * 81);
    for j in 0..81 {
        for i in 0..81 {
            hs.push(0.03 * (i as f64 * 0.4).sin() * (j as f64 * 0.3).cos());
        }
    }
    let grid = HeightGrid::new(81, 81, 0.5, 0.5, [-20.0, -20.0], hs).unwrap();
    let terrain = b
        .geom(
            "terrain",
            0,
            &ShapeDesc::HeightField(grid),
            &Isometry3::identity(),
        )
        .unwrap();
    let hopper = b
        .geom(
            "hopper",
            0,
            &ShapeDesc::TriMesh {
                vertices: vec![
                    Vector3::new(4.0, -1.0, 0.0),
                    Vector3::new(8.0, -1.0, 0.0),
                    Vector3::new(8.0, 1.0, 0.0),
                    Vector3::new(4.0, 1.0, 0.0),
                    Vector3::new(4.0, -1.0, 1.2),
                    Vector3::new(8.0, -1.0, 1.2),
                    Vector3::new(8.0, 1.0, 1.2),
                    Vector3::new(4.0, 1.0, 1.2),
                ],
                triangles: vec![
                    [0, 1, 2],
                    [0, 2, 3],
                    [0, 1, 5],
                    [0, 5, 4],
                    [1, 2, 6],
                    [1, 6, 5],
                    [2, 3, 7],
                    [2, 7, 6],
                    [3, 0, 4],
                    [3, 4, 7],
                ],
            },
            &Isometry3::identity(),
        )
        .unwrap();
    let pole = b
        .geom(
            "pole",
            0,
            &ShapeDesc::Cylinder {
                radius: 0.15,
                length: 9.0,
            },
            &Isometry3::translation(4.0, -2.2, 4.5),
        )
        .unwrap();
    let carriage = b
        .geom(
            "carriage",
            1,
            &ShapeDesc::Box {
                half_extents: Vector3::new(2.0, 1.3, 0.45),
            },
            &Isometry3::identity(),
        )
        .unwrap();
    let upper = b
        .geom(
            "upper",
            2,
            &ShapeDesc::Box {
                half_extents: Vector3::new(1.5, 1.2, 0.6),
            },
            &Isometry3::identity(),
        )
        .unwrap();
    let along_x = Isometry3::rotation(Vector3::new(0.0, std::f64::consts::FRAC_PI_2, 0.0));
    let boom = b
        .geom(
            "boom",
            3,
            &ShapeDesc::Capsule {
                radius: 0.25,
                length: 4.0,
            },
            &along_x,
        )
        .unwrap();
    let arm = b
        .geom(
            "arm",
            4,
            &ShapeDesc::Capsule {
                radius: 0.2,
                length: 2.5,
            },
            &along_x,
        )
        .unwrap();
    let mut hull = Vec::new();
    for &x in &[-0.6, 0.6] {
        for &y in &[-0.45, 0.45] {
            for &z in &[-0.45, 0.45] {
                hull.push(Vector3::new(x, y, z));
            }
        }
    }
    hull.push(Vector3::new(0.75, 0.0, -0.5));
    let bucket = b
        .geom(
            "bucket",
            5,
            &ShapeDesc::ConvexHull { points: hull },
            &Isometry3::identity(),
        )
        .unwrap();
    let steel = b
        .material(
            "steel",
            Material {
                stiffness: 1e7,
                damping: 2e4,
                friction: Friction::Coulomb {
                    mu: 0.3,
                    slip_velocity: 0.01,
                },
            },
        )
        .unwrap();
    let track = b
        .material(
            "track-ground",
            Material {
                stiffness: 2e7,
                damping: 5e5,
                friction: Friction::LuGre(LuGre::coulomb_like(0.7)),
            },
        )
        .unwrap();
    b.pair("carriage-terrain", carriage, terrain, track, None)
        .unwrap();
    b.pairs_between("terrain", &[upper, boom, arm], &[terrain], steel, None)
        .unwrap();
    b.pair(
        "bucket-hopper",
        bucket,
        hopper,
        steel,
        Some("bucket-hopper"),
    )
    .unwrap();
    b.pairs_between(
        "hopper",
        &[boom, arm, carriage, upper],
        &[hopper],
        steel,
        None,
    )
    .unwrap();
    b.pairs_between(
        "pole",
        &[boom, arm, bucket, upper, carriage],
        &[pole],
        steel,
        Some("pole"),
    )
    .unwrap();
    b.pairs_between(
        "self",
        &[bucket, arm, boom],
        &[carriage, upper],
        steel,
        None,
    )
    .unwrap();
    if with_soil {
        let soil = Soil::new(SoilParams::sand(), 9.81, 1.5).unwrap();
        let bed = HeightGrid::flat(161, 61, 0.05, 0.05, [0.5, -4.5], 0.0).unwrap();
        let a = 50f64.to_radians();
        b.soil(
            SoilModel::new(
                soil,
                bed,
                BucketSpec {
                    body: 5,
                    edge_a: Vector3::new(0.75, -0.45, -0.5),
                    edge_b: Vector3::new(0.75, 0.45, -0.5),
                    blade: Vector3::new(-a.cos(), 0.0, a.sin()),
                    // Facing the cut (+x): the edge cuts and fills (issue 15: only a mouth
                    // that faces the motion fills).
                    mouth: Vector3::new(1.0, 0.0, 0.3),
                    heaped_capacity: 1e3,
                    payload_com: Vector3::zeros(),
                    dump_angle: 100f64.to_radians(),
                    release_time: 1.0,
                },
                Some(Hopper {
                    min: Vector3::new(4.0, -1.0, 0.0),
                    max: Vector3::new(8.0, 1.0, 3.0),
                }),
            )
            .unwrap(),
        );
    }
    b.build().unwrap()
}

struct Frame {
    rot: [Matrix3<f64>; BODIES],
    pos: [Vector3<f64>; BODIES],
    twist: [Motion; BODIES],
}

/// The carriage settled on the terrain; the bucket cutting forward at 0.3 m/s and 0.25 m
/// depth through the bed (fresh soil every step), passing the pole 0.2 m off; the arm
/// leaning on the hopper's side wall; the boom and the upper structure clear.
fn frames(steps: usize) -> Vec<Frame> {
    let place = |t: f64| {
        let pos_bucket = Vector3::new(1.0 + 0.3 * t, -3.0, 0.25 + 0.01 * (1.3 * t).sin());
        let tilt = 0.05 * (0.7 * t).sin();
        (pos_bucket, tilt)
    };
    (0..steps)
        .map(|i| {
            let t = i as f64 * H;
            let (p, tilt) = place(t);
            let (p1, tilt1) = place(t + H);
            let mut rot = [Matrix3::identity(); BODIES];
            let mut pos = [Vector3::zeros(); BODIES];
            let mut twist = [Motion::ZERO; BODIES];
            pos[1] = Vector3::new(0.0, 0.0, 0.44);
            pos[2] = Vector3::new(0.0, 0.0, 1.6);
            pos[3] = Vector3::new(1.5, 0.0, 3.3);
            pos[4] = Vector3::new(6.0, -1.19, 0.9);
            rot[5] = *Rotation3::from_euler_angles(0.0, tilt, 0.0).matrix();
            pos[5] = p;
            let w = Vector3::new(0.0, (tilt1 - tilt) / H, 0.0);
            twist[5] = Motion {
                ang: w,
                lin: (p1 - p) / H - w.cross(&p),
            };
            Frame { rot, pos, twist }
        })
        .collect()
}

struct Figures {
    median_us: f64,
    best_us: f64,
    p50_us: f64,
    p99_us: f64,
    tested: usize,
    active: usize,
    pairs: usize,
}

fn measure(model: &ContactModel, frames: &[Frame], repeats: usize) -> Figures {
    let mut data = ContactData::new(model);
    let mut force = [Force::ZERO; BODIES];
    let call = |data: &mut ContactData, f: &Frame, t: f64, force: &mut [Force; BODIES]| {
        force.fill(Force::ZERO);
        let bodies = Bodies {
            rot: &f.rot,
            pos: &f.pos,
            twist: &f.twist,
        };
        contact::step(model, data, &bodies, t, H, force);
    };
    for (i, f) in frames.iter().take(2000.min(frames.len())).enumerate() {
        call(&mut data, f, i as f64 * H, &mut force);
    }
    let mut means = Vec::with_capacity(repeats);
    let mut singles = Vec::with_capacity(repeats * frames.len());
    let (mut tested, mut active) = (0, 0);
    for _ in 0..repeats {
        data.reset(model);
        let start = Instant::now();
        for (i, f) in frames.iter().enumerate() {
            let t0 = Instant::now();
            call(&mut data, f, i as f64 * H, &mut force);
            singles.push(t0.elapsed().as_secs_f64());
        }
        means.push(start.elapsed().as_secs_f64() / frames.len() as f64);
        tested = data.tested_pairs;
        active = data.active_pairs;
    }
    means.sort_by(f64::total_cmp);
    singles.sort_by(f64::total_cmp);
    let pct = |p: f64| singles[((singles.len() as f64 - 1.0) * p) as usize] * 1e6;
    if let Some(s) = &data.soil {
        println!(
            "  soil: cut depth {:.3} m, draft {:.0} N, removed {:.1} kg in {} steps",
            s.cut_depth,
            s.resistance.draft,
            s.removed_mass,
            frames.len()
        );
    }
    Figures {
        median_us: means[repeats / 2] * 1e6,
        best_us: means[0] * 1e6,
        p50_us: pct(0.5),
        p99_us: pct(0.99),
        tested,
        active,
        pairs: model.pairs.len(),
    }
}

/// contact_step - contact::step on the excavator site, in µs per call
#[derive(clap::Parser)]
#[command(name = "contact_step", version)]
struct Args {
    /// Steps per repeat
    #[arg(default_value_t = 20_000)]
    steps: usize,
    /// Repeats (at least 1)
    #[arg(default_value_t = 7)]
    repeats: usize,
}

fn main() {
    let a = <Args as clap::Parser>::parse();
    let (steps, repeats) = (a.steps, a.repeats.max(1));
    let frames = frames(steps);
    println!(
        "contact::step, excavator site, {steps} steps x {repeats} repeats; times in µs per call\n"
    );
    println!(
        "| case | pairs | past sphere stage | in contact | median | best | p50 | p99 | target | ratio to target |"
    );
    println!("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |");
    for (name, soil) in [("pairs + soil", true), ("pairs only", false)] {
        let model = site(soil);
        let f = measure(&model, &frames, repeats);
        println!(
            "| {name} | {} | {} | {} | {:.2} | {:.2} | {:.2} | {:.2} | {TARGET_US:.1} | {:.2} |",
            f.pairs,
            f.tested,
            f.active,
            f.median_us,
            f.best_us,
            f.p50_us,
            f.p99_us,
            f.median_us / TARGET_US
        );
    }
}
