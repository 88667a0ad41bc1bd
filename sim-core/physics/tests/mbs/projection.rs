//! The loop projection on a light, fast mechanism (issue 17, item 1): after the position
//! projection moves the joints, the leading matrix is factored again, so the velocity
//! projection and the next step use the matrix at the positions they work at.
//!
//! The mechanism is a free planar four-bar of 1-3 cm links and 20-40 g, under gravity only:
//! conservative, so its total energy is the reference, and nothing from this solver is. With
//! the stale factor of before, semi-implicit Euler ran away (`Runaway` fault) at h = 1e-3,
//! 1e-4 and 1e-5 s for every tolerance, and RK4 at h = 1e-3 s ran away once the tolerance
//! was tightened to 1e-10 (it ran at 1e-8): a tighter tolerance made it worse.
//!
//! Issue 17 item 2: with the old default α = 1e7 × max(1, mean mass) (κ = α / m̄ ≈ 1e9 on
//! these links) RK4's energy error sat on a floor (8.1e-10 J at h = 1e-3 s, 1.9e-10 J at
//! 1e-4 s); with α derived from the loop's effective mass (κ = 2e7) it falls with h, 1.3e-9 J
//! to 3.4e-12 J (tested below).
//!
//! Semi-implicit Euler at h = 1e-3 s with a tolerance of 1e-10 or tighter spun the rocker
//! off (energy error 2e-2 J with the derived α, 6e-3 J with the old one): the position
//! projection's iterations solved with the start factor but the current `Φz`, whose part
//! outside the start Jacobian's range the factor amplifies by α/m; the iteration stalled at
//! its limit in 427 of 500 steps and the loop opened to 4e-2 m. With the start Jacobian in
//! every iteration (simplified Newton) it converges in 1.5 iterations a step, |Φ| ≤ 1e-13,
//! and the energy error is 1.938e-4 J at 1e-8, 1e-10 and 1e-12 alike (tested below).

use sim_physics::model::Model;
use sim_physics::step::{Command, Data, step};

fn circle_intersection(p0: [f64; 2], r0: f64, p1: [f64; 2], r1: f64) -> [f64; 2] {
    let (dx, dz) = (p1[0] - p0[0], p1[1] - p0[1]);
    let dist = (dx * dx + dz * dz).sqrt();
    let a = (r0 * r0 - r1 * r1 + dist * dist) / (2.0 * dist);
    let h = (r0 * r0 - a * a).sqrt();
    let (ux, uz) = (dx / dist, dz / dist);
    [p0[0] + a * ux - h * uz, p0[1] + a * uz + h * ux]
}

fn rod(name: &str, m: f64, len: f64) -> String {
    let i = m * len * len / 12.0;
    format!(
        r#"<body name="{name}"><inertial mass="{m}" com="{c} 0 0" inertia="{j} {i} {i}"/>
           <marker name="tip" xyz="{len} 0 0"/></body>"#,
        c = len / 2.0,
        j = i * 1e-2
    )
}

/// A free four-bar of links 1, 3 and 2.5 cm on a 3.5 cm base, released at rest.
fn light_four_bar(integrator: &str, h: f64, tolerance: f64) -> Model {
    light_four_bar_with(integrator, h, tolerance, "")
}

/// The light four-bar with extra `<solver>` attributes (`solver_extra`).
fn light_four_bar_with(integrator: &str, h: f64, tolerance: f64, solver_extra: &str) -> Model {
    let s = 0.05;
    let (a, b, c, d) = (0.2 * s, 0.6 * s, 0.5 * s, 0.7 * s);
    let theta2: f64 = 0.3;
    let bp = [a * theta2.cos(), a * theta2.sin()];
    let cp = circle_intersection(bp, b, [d, 0.0], c);
    let th3 = (cp[1] - bp[1]).atan2(cp[0] - bp[0]);
    let th4 = cp[1].atan2(cp[0] - d);
    let xml = format!(
        r#"<machine name="light_four_bar">
          <solver timestep="{h}" integrator="{integrator}" projection="true"
                  projection_tolerance="{tolerance}" projection_iterations="20" {solver_extra}/>
          <environment><marker name="D" xyz="{d} 0 0"/></environment>
          {crank}{coupler}{rocker}
          <joint name="crank_pin" type="revolute" parent="world" child="crank" axis="0 -1 0" q0="{theta2}"/>
          <joint name="coupler_pin" type="revolute" parent="crank.tip" child="coupler" axis="0 -1 0" q0="{q3}"/>
          <joint name="rocker_pin" type="revolute" parent="world.D" child="rocker" axis="0 -1 0" q0="{th4}"/>
          <joint name="closing_pin" type="revolute" parent="coupler.tip" child="rocker.tip" axis="0 -1 0" cut="true"/>
        </machine>"#,
        crank = rod("crank", 0.02, a),
        coupler = rod("coupler", 0.04, b),
        rocker = rod("rocker", 0.03, c),
        q3 = th3 - theta2,
    );
    Model::from_xml_str("light_four_bar.xml", &xml).expect("the light four-bar loads")
}

/// |E(0.5 s) − E(0)| in J, or the fault.
fn energy_drift(integrator: &str, h: f64, tolerance: f64) -> Result<f64, String> {
    drift_of(&light_four_bar(integrator, h, tolerance), h)
}

fn drift_of(model: &Model, h: f64) -> Result<f64, String> {
    let mut data = Data::new(model);
    let e0 = data.energy();
    for _ in 0..(0.5 / h).round() as usize {
        step(model, &mut data, &Command::default());
        if let Some(f) = data.fault {
            return Err(format!("{:?} at t = {:.4} s", f.kind, f.time));
        }
    }
    Ok((data.energy() - e0).abs())
}

#[test]
fn a_light_four_bar_runs_without_fault_and_its_energy_error_falls_at_first_order_with_h() {
    // Semi-implicit Euler: energy error ∝ h (measured 1.9e-4, 1.9e-5, 1.9e-6 J at h = 1e-3,
    // 1e-4, 1e-5 s with tolerance 1e-8); each decade of h must take off at least a factor 5.
    let mut prev: Option<f64> = None;
    for h in [1e-3, 1e-4, 1e-5] {
        let e = energy_drift("semi_implicit_euler", h, 1e-8)
            .unwrap_or_else(|f| panic!("semi-implicit Euler at h = {h:e}: {f}"));
        println!("semi-implicit Euler h = {h:e}: energy error {e:.3e} J");
        if let Some(p) = prev {
            assert!(
                e < p / 5.0,
                "h = {h:e}: {e:e} J is not first order below {p:e} J"
            );
        }
        prev = Some(e);
    }
}

#[test]
fn a_tighter_projection_tolerance_is_never_worse_on_a_light_four_bar() {
    for (integrator, h) in [
        ("rk4", 1e-3),
        ("rk4", 1e-4),
        ("semi_implicit_euler", 1e-3),
        ("semi_implicit_euler", 1e-4),
        ("semi_implicit_euler", 1e-5),
    ] {
        let loose = energy_drift(integrator, h, 1e-8)
            .unwrap_or_else(|f| panic!("{integrator} h = {h:e} tolerance 1e-8: {f}"));
        for tol in [1e-10, 1e-12] {
            let tight = energy_drift(integrator, h, tol)
                .unwrap_or_else(|f| panic!("{integrator} h = {h:e} tolerance {tol:e}: {f}"));
            println!(
                "{integrator} h = {h:e}: energy error {loose:.3e} J at 1e-8, {tight:.3e} J at {tol:e}"
            );
            // Equal to round-off and the projection's own floor (1e-8 J is 1e-5 of the
            // mechanism's ~1e-3 J potential-energy swing).
            assert!(
                tight <= loose * 1.1 + 1e-8,
                "{integrator} h = {h:e}: tolerance {tol:e} gives {tight:e} J, 1e-8 gives {loose:e} J"
            );
        }
    }
}

#[test]
fn with_the_derived_alpha_the_rk4_energy_error_of_a_light_four_bar_falls_with_h() {
    // Measured with the derived α (κ = 2e7): 1.28e-9 J at h = 1e-3 s, 3.4e-12 J at 1e-4 s
    // (tolerance 1e-8), a factor 380. With the old default α = 1e7 (for links of grams, κ
    // ≈ 1e9) it sat on a floor: 8.1e-10 J and 1.9e-10 J, a factor 4.2. Asked: a factor 30.
    let coarse = energy_drift("rk4", 1e-3, 1e-8).expect("rk4 at 1e-3");
    let fine = energy_drift("rk4", 1e-4, 1e-8).expect("rk4 at 1e-4");
    let old = |h: f64| {
        drift_of(&light_four_bar_with("rk4", h, 1e-8, r#"alpha="1e7""#), h).expect("old α")
    };
    let (old_coarse, old_fine) = (old(1e-3), old(1e-4));
    println!(
        "light four-bar RK4: derived α {coarse:.3e} J -> {fine:.3e} J, old α = 1e7 {old_coarse:.3e} J -> {old_fine:.3e} J"
    );
    assert!(
        fine < coarse / 30.0,
        "{coarse:e} J at 1e-3 s, {fine:e} J at 1e-4 s"
    );
}
