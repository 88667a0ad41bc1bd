//! Validation of the penalty contact (harvester eq. 31) with friction, on the library alone:
//! a box resting on the ground, a block on an incline, a ball dropped on the ground.

use nalgebra::{Isometry3, Vector3};
use sim_physics::contact::{
    ContactData, ContactModel, ContactModelBuilder, Friction, Material, ShapeDesc,
};
use sim_physics::terrain::heightfield::HeightGrid;
use sim_physics::terrain::lugre::LuGre;
use sim_testkit::fixtures::contact::{Body, World};

const G: f64 = 9.81;
const H: f64 = 1e-3;

fn ground_box(b: &mut ContactModelBuilder) -> usize {
    b.geom(
        "ground",
        0,
        &ShapeDesc::Box {
            half_extents: Vector3::new(20.0, 20.0, 0.5),
        },
        &Isometry3::translation(0.0, 0.0, -0.5),
    )
    .unwrap()
}

fn ground_heightfield(b: &mut ContactModelBuilder) -> usize {
    let g = HeightGrid::flat(21, 21, 0.5, 0.5, [-5.0, -5.0], 0.0).unwrap();
    b.geom(
        "terrain",
        0,
        &ShapeDesc::HeightField(g),
        &Isometry3::identity(),
    )
    .unwrap()
}

fn resting_box(use_heightfield: bool) -> (f64, f64, f64, f64) {
    let (m, k) = (100.0, 1e6);
    let half = Vector3::new(0.5, 0.4, 0.25);
    let mut b = ContactModelBuilder::new(Vector3::new(0.0, 0.0, -G));
    let ground = if use_heightfield {
        ground_heightfield(&mut b)
    } else {
        ground_box(&mut b)
    };
    let bx = b
        .geom(
            "box",
            1,
            &ShapeDesc::Box { half_extents: half },
            &Isometry3::identity(),
        )
        .unwrap();
    let mat = b
        .material(
            "steel-ground",
            Material {
                stiffness: k,
                damping: 2.0 * 0.5 * (k * m).sqrt(),
                friction: Friction::LuGre(LuGre::coulomb_like(0.5)),
            },
        )
        .unwrap();
    b.pair("box-ground", ground, bx, mat, None).unwrap();
    let model: ContactModel = b.build().unwrap();
    let mut data = ContactData::new(&model);
    // Off-centre on the grid so that the box straddles several heightfield triangles.
    let mut world = World::new(
        vec![Body::free_box(
            m,
            half,
            Vector3::new(0.13, -0.21, half.z + 0.01),
        )],
        Vector3::new(0.0, 0.0, -G),
    );
    let mut at_1s = Vector3::zeros();
    for i in 0..10_000 {
        world.step(&model, &mut data, H, &[]);
        if i == 999 {
            at_1s = world.body(1).pos;
        }
    }
    let p = world.body(1).pos;
    let depth = half.z - p.z;
    let expect = m * G / k;
    let creep_xy = (p.xy() - at_1s.xy()).norm();
    let sink = (p.z - at_1s.z).abs();
    (depth, expect, creep_xy, sink)
}

#[test]
fn box_resting_on_ground_sinks_mg_over_k_within_1_percent_and_does_not_creep_in_10_s() {
    for hf in [false, true] {
        let (depth, expect, creep, sink) = resting_box(hf);
        let err = (depth - expect) / expect;
        println!(
            "{}: penetration {depth:.6e} m vs m g / K = {expect:.6e} m ({:+.3} %), creep {creep:.2e} m, sink {sink:.2e} m over 1-10 s",
            if hf { "heightfield" } else { "box ground" },
            err * 100.0
        );
        assert!(err.abs() < 0.01);
        assert!(creep < 1e-6, "creep {creep}");
        assert!(sink < 1e-7, "sink {sink}");
    }
}

/// Block on a slope of angle θ (gravity tilted by θ about y: down the slope is +x).
fn slide(theta: f64, friction: Friction) -> (f64, f64, f64) {
    let (m, k) = (20.0, 1e6);
    let g = Vector3::new(G * theta.sin(), 0.0, -G * theta.cos());
    let half = Vector3::new(0.2, 0.2, 0.1);
    let mut b = ContactModelBuilder::new(g);
    let ground = ground_box(&mut b);
    let bx = b
        .geom(
            "block",
            1,
            &ShapeDesc::Box { half_extents: half },
            &Isometry3::identity(),
        )
        .unwrap();
    let mat = b
        .material(
            "block-slope",
            Material {
                stiffness: k,
                damping: 2.0 * 0.7 * (k * m).sqrt(),
                friction,
            },
        )
        .unwrap();
    b.pair("block-slope", ground, bx, mat, None).unwrap();
    let model = b.build().unwrap();
    let mut data = ContactData::new(&model);
    let mut world = World::new(
        vec![Body::free_box(
            m,
            half,
            Vector3::new(0.0, 0.0, half.z - m * G * theta.cos() / k),
        )],
        g,
    );
    let mut x1 = 0.0;
    let mut v1 = 0.0;
    let mut t1 = 0.0;
    for i in 0..3000 {
        world.step(&model, &mut data, H, &[]);
        if i == 999 {
            x1 = world.body(1).pos.x;
            v1 = world.body(1).vel.x;
            t1 = world.time;
        }
    }
    let b = world.body(1);
    let accel = (b.vel.x - v1) / (world.time - t1);
    (b.pos.x - x1, b.vel.x, accel)
}

#[test]
fn block_on_incline_sticks_below_friction_angle_and_slides_above_with_coulomb_acceleration_within_2_percent()
 {
    let mu: f64 = 0.5;
    let angle = mu.atan();
    {
        let below = angle - 3f64.to_radians();
        let (dx, v, _) = slide(below, Friction::LuGre(LuGre::coulomb_like(mu)));
        println!(
            "θ = {:.2}° (friction angle {:.2}°): moved {dx:.2e} m in 1-3 s, v = {v:.2e} m/s",
            below.to_degrees(),
            angle.to_degrees()
        );
        assert!(dx.abs() < 1e-6 && v.abs() < 1e-6);
    }
    for friction in [
        Friction::LuGre(LuGre::coulomb_like(mu)),
        Friction::Coulomb {
            mu,
            slip_velocity: 1e-3,
        },
    ] {
        let above = angle + 5f64.to_radians();
        let (_, _, a) = slide(above, friction);
        let expect = G * (above.sin() - mu * above.cos());
        let err = (a - expect) / expect;
        println!(
            "θ = {:.2}°, {friction:?}: a = {a:.5} m/s² vs g (sin θ - μ cos θ) = {expect:.5} ({:+.3} %)",
            above.to_degrees(),
            err * 100.0
        );
        assert!(err.abs() < 0.02);
    }
}

/// Coefficient of restitution of the linear spring-damper contact that cannot pull: the
/// ball leaves when `K x + C ẋ` returns to zero, at `ω t = π - atan2(2 β ω, ω² - β²)`.
fn restitution(k: f64, c: f64, m: f64) -> f64 {
    let w0 = (k / m).sqrt();
    let beta = c / (2.0 * m);
    let w = (w0 * w0 - beta * beta).sqrt();
    let wt = std::f64::consts::PI - (2.0 * beta * w).atan2(w * w - beta * beta);
    let t = wt / w;
    (-beta * t).exp() * ((beta / w) * wt.sin() - wt.cos())
}

#[test]
fn ball_drop_rebound_ratio_matches_the_damping_ratio_within_5_percent() {
    let (m, r, k): (f64, f64, f64) = (100.0, 0.2, 1e6);
    for zeta in [0.05, 0.2, 0.4] {
        let c = 2.0 * zeta * (k * m).sqrt();
        let mut b = ContactModelBuilder::new(Vector3::new(0.0, 0.0, -G));
        let ground = ground_box(&mut b);
        let ball = b
            .geom(
                "ball",
                1,
                &ShapeDesc::Sphere { radius: r },
                &Isometry3::identity(),
            )
            .unwrap();
        let mat = b
            .material(
                "ball",
                Material {
                    stiffness: k,
                    damping: c,
                    friction: Friction::None,
                },
            )
            .unwrap();
        b.pair("ball-ground", ground, ball, mat, None).unwrap();
        let model = b.build().unwrap();
        let mut data = ContactData::new(&model);
        let drop = 2.0;
        let mut world = World::new(
            vec![Body::ball(m, r, Vector3::new(0.0, 0.0, r + drop))],
            Vector3::new(0.0, 0.0, -G),
        );
        let mut v_in = None;
        let mut v_out = None;
        let mut apex: f64 = 0.0;
        let mut was_in = false;
        for _ in 0..4000 {
            let v_before = world.body(1).vel.z;
            world.step(&model, &mut data, H, &[]);
            let touching = data.response[0].normal > 0.0;
            if touching && !was_in && v_in.is_none() {
                v_in = Some(-v_before);
            }
            if !touching && was_in && v_out.is_none() {
                v_out = Some(world.body(1).vel.z);
            }
            if v_out.is_some() {
                apex = apex.max(world.body(1).pos.z - r);
            }
            was_in = touching;
        }
        let e = v_out.unwrap() / v_in.unwrap();
        let expect = restitution(k, c, m);
        let height_ratio = apex / drop;
        println!(
            "ζ = {zeta}: rebound speed ratio {e:.4} vs {expect:.4} ({:+.2} %), height ratio {height_ratio:.4} vs e² = {:.4}",
            (e - expect) / expect * 100.0,
            expect * expect
        );
        assert!(((e - expect) / expect).abs() < 0.05);
    }
}
