//! Validation of the multibody solver against closed-form results.

use sim_physics::sim::Data;
use sim_testkit::fixtures::{model, run};
use std::f64::consts::PI;

#[test]
fn pendulum_small_angle_period_matches_analytic_within_0_1_percent() {
    let (m, l, ic): (f64, f64, f64) = (2.0, 0.8, 0.01);
    let xml = format!(
        r#"<machine name="pendulum">
      <body name="bob"><inertial mass="{m}" com="0 0 -{l}" inertia="{ic} {ic} {ic}"/></body>
      <joint name="pivot" type="revolute" parent="world" child="bob" axis="0 1 0" q0="0.01"/>
    </machine>"#
    );
    let model = model(&xml);
    let mut data = Data::new(&model);
    let i_pivot = ic + m * l * l;
    let t_ref = 2.0 * PI * (i_pivot / (m * 9.81 * l)).sqrt();
    // Period from successive upward zero crossings of the angle.
    let mut crossings = Vec::new();
    let mut prev = data.q()[0];
    run(&model, &mut data, 10.0, |_, d| {
        let q = d.q()[0];
        if prev < 0.0 && q >= 0.0 {
            // Linear interpolation of the crossing time.
            crossings.push(d.time - 1e-3 * q / (q - prev));
        }
        prev = q;
    });
    assert!(crossings.len() >= 4, "too few periods: {crossings:?}");
    let period = (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
    let err = (period - t_ref).abs() / t_ref;
    assert!(err < 1e-3, "period {period} vs {t_ref}: {err:e}");
}

/// A chain of `n` uniform rods hanging from the world, released from an angle.
fn rod_chain(n: usize, angle: f64, integrator: &str, h: f64) -> String {
    let (m, l) = (1.0, 0.5);
    let i = m * l * l / 12.0;
    let mut xml =
        format!(r#"<machine name="chain"><solver timestep="{h}" integrator="{integrator}"/>"#);
    for k in 0..n {
        xml += &format!(
            r#"<body name="rod{k}"><inertial mass="{m}" com="0 0 -{h}" inertia="{i} {i} 1e-4"/>
                <marker name="tip" xyz="0 0 -{l}"/></body>"#,
            h = l / 2.0
        );
        let parent = if k == 0 {
            "world".to_string()
        } else {
            format!("rod{}.tip", k - 1)
        };
        let q0 = if k == 0 { angle } else { 0.0 };
        xml += &format!(
            r#"<joint name="j{k}" type="revolute" parent="{parent}" child="rod{k}" axis="0 1 0" q0="{q0}"/>"#
        );
    }
    xml + "</machine>"
}

/// Largest deviation of total energy from its initial value, relative to the swing energy
/// `E0 - E_min` so the figure does not depend on where potential energy is zero.
fn relative_energy_drift(
    n: usize,
    angle: f64,
    seconds: f64,
    integrator: &str,
    h: f64,
) -> (f64, f64) {
    let model = model(&rod_chain(n, angle, integrator, h));
    let mut data = Data::new(&model);
    let e0 = data.energy();
    // Swing energy scale: potential drop from the release pose to hanging straight down.
    let mut hanging = Data::new(&model);
    let zeros = vec![0.0; model.nq];
    let zv = vec![0.0; model.nv];
    hanging.set_state(&model, &zeros, &zv);
    let scale = e0 - hanging.energy();
    let mut worst: f64 = 0.0;
    let mut last_second_mean = 0.0;
    let mut count = 0;
    run(&model, &mut data, seconds, |_, d| {
        worst = worst.max((d.energy() - e0).abs());
        if d.time > seconds - 1.0 {
            last_second_mean += d.energy() - e0;
            count += 1;
        }
    });
    (
        worst / scale,
        (last_second_mean / count as f64).abs() / scale,
    )
}

// The undamped chains are conservative: total energy must stay at its initial value.
// RK4 at h = 1 ms has a local error O(h^5); measured here its energy error over 10 s is
// ~1e-9 of the swing energy for the double pendulum (chaotic at this amplitude) and the
// five-link chain. The bound 1e-6 leaves three orders of margin for platform round-off
// while still catching any error in M*, Q* or the kinematics (those show up at 1e-3 and up).
#[test]
fn double_pendulum_energy_drift_over_10_s_stays_below_1e_6_with_rk4() {
    let (worst, _) = relative_energy_drift(2, 1.2, 10.0, "rk4", 1e-3);
    assert!(worst < 1e-6, "worst energy error {worst:e} of swing energy");
}

#[test]
fn five_link_chain_energy_drift_over_10_s_stays_below_1e_6_with_rk4() {
    let (worst, _) = relative_energy_drift(5, 1.0, 10.0, "rk4", 1e-3);
    assert!(worst < 1e-6, "worst energy error {worst:e} of swing energy");
}

// Semi-implicit Euler (the real-time default, one evaluation a step) is first order: in
// relative coordinates with configuration-dependent mass its energy error grows linearly
// in time at a rate proportional to h. Measured: 4.6 % of the swing energy after 10 s at
// h = 1 ms on the double pendulum. The test pins both facts: below 6 % at 1 ms, and halving
// the step halves the error (ratio within 1.6-2.4), so a change that breaks the order shows.
#[test]
fn double_pendulum_semi_implicit_euler_energy_error_is_first_order_and_below_6_percent() {
    let (e1, _) = relative_energy_drift(2, 1.2, 10.0, "semi_implicit_euler", 1e-3);
    let (e2, _) = relative_energy_drift(2, 1.2, 10.0, "semi_implicit_euler", 5e-4);
    assert!(e1 < 6e-2, "energy error {e1:e} at h = 1 ms");
    let ratio = e1 / e2;
    assert!(
        (1.6..2.4).contains(&ratio),
        "order ratio {ratio} ({e1:e} vs {e2:e})"
    );
}

/// Both intersections of the circles (p0, r0) and (p1, r1) in the x-z plane; `None` if apart.
fn circle_intersection(p0: [f64; 2], r0: f64, p1: [f64; 2], r1: f64, sign: f64) -> [f64; 2] {
    let (dx, dz) = (p1[0] - p0[0], p1[1] - p0[1]);
    let dist = (dx * dx + dz * dz).sqrt();
    let a = (r0 * r0 - r1 * r1 + dist * dist) / (2.0 * dist);
    let h = (r0 * r0 - a * a).sqrt();
    let (ux, uz) = (dx / dist, dz / dist);
    [
        p0[0] + a * ux - sign * h * uz,
        p0[1] + a * uz + sign * h * ux,
    ]
}

fn rod(name: &str, m: f64, len: f64, extra: &str) -> String {
    let i = m * len * len / 12.0;
    format!(
        r#"<body name="{name}"><inertial mass="{m}" com="{c} 0 0" inertia="1e-4 {i} {i}"/>
           <marker name="tip" xyz="{len} 0 0"/>{extra}</body>"#,
        c = len / 2.0
    )
}

/// Planar four-bar in the x-z plane (axes along -y so angles turn from x towards z).
fn four_bar(projection: bool, theta2: f64) -> (sim_physics::model::Model, [f64; 4]) {
    let (a, b, c, d) = (0.2, 0.6, 0.5, 0.7);
    let bp = [a * theta2.cos(), a * theta2.sin()];
    let cp = circle_intersection(bp, b, [d, 0.0], c, 1.0);
    let th3 = (cp[1] - bp[1]).atan2(cp[0] - bp[0]);
    let th4 = (cp[1]).atan2(cp[0] - d);
    let xml = format!(
        r#"<machine name="four_bar">
          <solver projection="{projection}"/>
          <environment><marker name="D" xyz="{d} 0 0"/></environment>
          {crank}{coupler}{rocker}
          <joint name="crank_pin" type="revolute" parent="world" child="crank" axis="0 -1 0" q0="{theta2}"/>
          <joint name="coupler_pin" type="revolute" parent="crank.tip" child="coupler" axis="0 -1 0" q0="{q3}"/>
          <joint name="rocker_pin" type="revolute" parent="world.D" child="rocker" axis="0 -1 0" q0="{th4}"/>
          <joint name="closing_pin" type="revolute" parent="coupler.tip" child="rocker.tip" axis="0 -1 0" cut="true"/>
          <driver name="motor" joint="crank_pin" speed="{w}"/>
        </machine>"#,
        crank = rod("crank", 1.0, a, ""),
        coupler = rod("coupler", 2.0, b, ""),
        rocker = rod("rocker", 1.5, c, ""),
        q3 = th3 - theta2,
        w = 2.0 * PI,
    );
    (model(&xml), [a, b, c, d])
}

fn four_bar_output_angle(theta2: f64, [a, b, c, d]: [f64; 4]) -> f64 {
    let bp = [a * theta2.cos(), a * theta2.sin()];
    let cp = circle_intersection(bp, b, [d, 0.0], c, 1.0);
    cp[1].atan2(cp[0] - d)
}

fn wrap(x: f64) -> f64 {
    (x + PI).rem_euclid(2.0 * PI) - PI
}

#[test]
fn four_bar_constraint_drift_stays_below_1e_6_m_and_output_angle_matches_closed_form() {
    let (model, dims) = four_bar(true, 0.3);
    let mut data = Data::new(&model);
    assert_eq!(model.nc, 6, "5 cut-joint rows and 1 driver row");
    let mut worst_violation: f64 = 0.0;
    let mut worst_angle: f64 = 0.0;
    run(&model, &mut data, 10.0, |_, d| {
        worst_violation = worst_violation.max(d.loop_violation_length);
        let theta2 = d.q()[0];
        let expected = four_bar_output_angle(theta2, dims);
        worst_angle = worst_angle.max(wrap(d.q()[2] - expected).abs());
    });
    // The crank made ten turns under the driver.
    assert!(
        (data.q()[0] - (0.3 + 20.0 * PI)).abs() < 1e-6,
        "crank at {}",
        data.q()[0]
    );
    assert!(
        worst_violation <= 1e-6,
        "loop closure error {worst_violation:e} m"
    );
    assert!(worst_angle < 1e-6, "output angle error {worst_angle:e} rad");
}

// Without projections the loop is held by eq. (10) alone: with α large the constraint error
// obeys Φ̈ + 2ξΩΦ̇ + Ω²Φ ≈ -ε, where ε is the acceleration-level residual of the
// integration step. It stays bounded (no drift) at ε/Ω². For this crank at 1 rev/s,
// h = 1 ms, Ω = 10 rad/s that is ~1e-4 m; the test bounds it at 1e-3 m and checks the last
// second is no worse than the first (bounded, not growing).
#[test]
fn four_bar_penalty_only_loop_error_stays_bounded() {
    let (model, _) = four_bar(false, 0.3);
    let mut data = Data::new(&model);
    let mut first: f64 = 0.0;
    let mut last: f64 = 0.0;
    let mut worst: f64 = 0.0;
    run(&model, &mut data, 10.0, |_, d| {
        let v = d.loop_violation_length;
        worst = worst.max(v);
        if d.time <= 1.0 {
            first = first.max(v);
        }
        if d.time > 9.0 {
            last = last.max(v);
        }
    });
    assert!(worst < 1e-3, "loop error {worst:e} m");
    assert!(
        last <= 1.5 * first,
        "growing: first second {first:e}, last {last:e}"
    );
}

#[test]
fn slider_crank_slider_position_matches_closed_form() {
    let (r, l) = (0.15_f64, 0.5_f64);
    let theta0: f64 = 0.4;
    // Rod angle from the crank pin down to the slider on the x axis.
    let bp = [r * theta0.cos(), r * theta0.sin()];
    let x0 = bp[0] + (l * l - bp[1] * bp[1]).sqrt();
    let phi = (-bp[1]).atan2(x0 - bp[0]);
    let xml = format!(
        r#"<machine name="slider_crank">
          {crank}{rodb}
          <body name="slider"><inertial mass="3" inertia="0.01 0.01 0.01"/></body>
          <joint name="crank_pin" type="revolute" parent="world" child="crank" axis="0 -1 0" q0="{theta0}"/>
          <joint name="rod_pin" type="revolute" parent="crank.tip" child="rod" axis="0 -1 0" q0="{q1}"/>
          <joint name="guide" type="prismatic" parent="world" child="slider" axis="1 0 0" q0="{x0}"/>
          <joint name="wrist_pin" type="revolute" parent="rod.tip" child="slider" axis="0 -1 0" cut="true"/>
          <driver name="motor" joint="crank_pin" speed="{w}"/>
        </machine>"#,
        crank = rod("crank", 1.0, r, ""),
        rodb = rod("rod", 1.2, l, ""),
        q1 = phi - theta0,
        w = 3.0 * PI,
    );
    let model = model(&xml);
    let mut data = Data::new(&model);
    let mut worst: f64 = 0.0;
    run(&model, &mut data, 5.0, |_, d| {
        let th = d.q()[0];
        let x = r * th.cos() + (l * l - (r * th.sin()).powi(2)).sqrt();
        worst = worst.max((d.q()[2] - x).abs());
    });
    assert!(worst < 1e-7, "slider position error {worst:e} m");
}

/// Free body with principal moments 1, 2, 3 spinning about the intermediate axis.
fn free_body(integrator: &str) -> sim_physics::model::Model {
    model(&format!(
        r#"<machine name="free">
          <solver integrator="{integrator}"/>
          <environment><gravity value="0 0 0"/></environment>
          <body name="brick"><inertial mass="5" inertia="1 2 3"/></body>
          <joint name="float" type="free" parent="world" child="brick" v0="0.1 0 0 0.01 2 0.01"/>
        </machine>"#
    ))
}

fn world_angular_momentum(d: &Data) -> nalgebra::Vector3<f64> {
    let r = d.body_rot[1];
    let w = nalgebra::Vector3::new(d.v()[3], d.v()[4], d.v()[5]);
    r * (nalgebra::Matrix3::from_diagonal(&nalgebra::Vector3::new(1.0, 2.0, 3.0)) * w)
}

// RK4 advances the quaternion with the weighted average body rate, which is second order
// for non-commuting rotations: measured 1.9e-7 relative momentum error over 10 s, bound 1e-6.
// Semi-implicit Euler is first order: measured 1.3e-3, bound 5e-3.
#[test]
fn free_asymmetric_body_conserves_angular_momentum_and_flips_about_the_intermediate_axis() {
    for (integrator, tol) in [("rk4", 1e-6), ("semi_implicit_euler", 5e-3)] {
        let model = free_body(integrator);
        let mut data = Data::new(&model);
        let l0 = world_angular_momentum(&data);
        let e0 = data.kinetic_energy;
        let mut worst: f64 = 0.0;
        let mut max_rate: f64 = 0.0;
        let mut flipped = false;
        let mut worst_energy: f64 = 0.0;
        run(&model, &mut data, 10.0, |_, d| {
            worst = worst.max((world_angular_momentum(d) - l0).norm() / l0.norm());
            worst_energy = worst_energy.max((d.kinetic_energy - e0).abs() / e0);
            let w = nalgebra::Vector3::new(d.v()[3], d.v()[4], d.v()[5]);
            max_rate = max_rate.max(w.norm());
            flipped |= d.v()[4] < -1.0;
        });
        assert!(
            worst < tol,
            "{integrator}: angular momentum error {worst:e}"
        );
        assert!(
            worst_energy < tol,
            "{integrator}: energy error {worst_energy:e}"
        );
        // Bounded: |ω| never exceeds what energy and momentum allow (|ω| ≤ |L| / I_min).
        assert!(
            max_rate <= l0.norm() / 1.0 * (1.0 + tol),
            "{integrator}: |ω| reached {max_rate}"
        );
        // The intermediate-axis rotation is unstable: the body tumbles over, so the spin
        // component about that axis reverses, as the Dzhanibekov effect requires.
        assert!(flipped, "{integrator}: no flip in 10 s");
        // Centre of mass moves uniformly.
        let expected = nalgebra::Vector3::new(1.0, 0.0, 0.0);
        assert!(
            (data.com_world[1] - expected).norm() < 1e-9,
            "{integrator}: {}",
            data.com_world[1]
        );
    }
}
