//! Convergence per integrator on a closed loop (issue 17 item 5): the free four-bar of
//! `models/benchmarks/four_bar_free` (1 kg rods of 0.2-0.6 m under gravity, released at
//! rest), its rocker angle at t = 1 s against the reference of
//! `models/benchmarks/reference.py` (joint angles with Lagrange multipliers, SciPy DOP853 at
//! rtol = atol = 1e-13, |Φ| ≤ 4e-14 along it; not this solver). The error must fall at the
//! integrator's order (1 for semi-implicit Euler, over three decades; 4 for RK4, over the
//! factor 16 of h it has before the round-off floor, see below), and a tighter projection
//! tolerance must never make it larger.

use sim_physics::model::Model;
use sim_physics::sim::{Command, Data, step};

fn dir() -> String {
    format!(
        "{}/../../models/benchmarks/four_bar_free",
        env!("CARGO_MANIFEST_DIR")
    )
}

fn reference_theta4_at_1s() -> f64 {
    let text = std::fs::read_to_string(format!("{}/reference.csv", dir())).expect("reference");
    let last = text.lines().rev().find(|l| !l.trim().is_empty()).unwrap();
    let cols: Vec<f64> = last.split(',').map(|x| x.parse().unwrap()).collect();
    assert!((cols[0] - 1.0).abs() < 1e-12, "the last row is t = 1 s");
    cols[2]
}

/// |θ4(1 s) − reference| for one integrator, step and projection tolerance.
fn error(integrator: &str, h: f64, tolerance: f64) -> f64 {
    let xml = std::fs::read_to_string(format!("{}/machine.xml", dir())).expect("model");
    let solver = format!(
        r#"<solver timestep="{h}" integrator="{integrator}" projection_tolerance="{tolerance}" projection_iterations="20"/>"#
    );
    let xml = xml.replace(r#"<solver timestep="0.001" integrator="rk4"/>"#, &solver);
    assert!(xml.contains(&solver));
    let model = Model::from_xml_str("four_bar_free.xml", &xml).expect("loads");
    let mut data = Data::new(&model);
    let n = (1.0 / h).round() as usize;
    for _ in 0..n {
        step(&model, &mut data, &Command::default());
        assert!(data.fault.is_none(), "{:?}", data.fault_message(&model));
    }
    let b = model.joint_body("rocker_pin").unwrap();
    let th4 = data.q()[model.bodies[b].joint.q_adr];
    (th4 - reference_theta4_at_1s()).abs()
}

fn sci(x: &[f64]) -> String {
    x.iter()
        .map(|v| format!("{v:.3e}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Observed orders between successive steps (each a factor `ratio` apart).
fn orders(errors: &[f64], ratio: f64) -> Vec<f64> {
    errors
        .windows(2)
        .map(|w| (w[0] / w[1]).log10() / ratio.log10())
        .collect()
}

#[test]
fn semi_implicit_euler_converges_at_first_order_over_three_decades_of_h() {
    // Measured: 1.07e-3, 1.02e-4, 1.02e-5, 1.02e-6 rad at h = 1e-3 … 1e-6 s (orders 1.02,
    // 1.00, 1.00); h = 1e-2 s diverges.
    let hs = [1e-3, 1e-4, 1e-5, 1e-6];
    let errs: Vec<f64> = hs
        .iter()
        .map(|&h| error("semi_implicit_euler", h, 1e-12))
        .collect();
    let p = orders(&errs, 10.0);
    println!(
        "semi-implicit Euler: h {hs:?} error {} order {p:.2?}",
        sci(&errs)
    );
    for (k, o) in p.iter().enumerate() {
        assert!(
            (0.8..1.3).contains(o),
            "order {o:.2} between h = {} and {}",
            hs[k],
            hs[k + 1]
        );
    }
}

#[test]
fn rk4_converges_at_fourth_order_down_to_the_round_off_floor() {
    // h halved from 4e-2 s (8e-2 diverges). Measured: errors 4.2e-3, 1.35e-4, 6.0e-6,
    // 2.8e-7, 1.6e-8, then a floor of 1e-10 to 1e-9 rad (orders 4.97, 4.50, 4.43, 4.12):
    // fourth order from 4e-2 to 2.5e-3 s, a factor 16 (1.2 decades) of h, not two, before
    // the floor. The floor is not the projection tolerance (1e-12 here) nor the
    // reference (|Φ| ≤ 4e-14, DOP853 at 1e-13): it is the solve's round-off with the penalty
    // α in the leading matrix (issue 17 item 2). Past the floor (1e-8 rad) the order is not
    // asked for.
    let hs = [4e-2, 2e-2, 1e-2, 5e-3, 2.5e-3, 1.25e-3, 6.25e-4];
    let errs: Vec<f64> = hs.iter().map(|&h| error("rk4", h, 1e-12)).collect();
    let p = orders(&errs, 2.0);
    println!("RK4: h {hs:?} error {} order {p:.2?}", sci(&errs));
    let floor = 1e-8;
    let mut checked = 0;
    for (k, o) in p.iter().enumerate() {
        if errs[k + 1] < floor {
            break;
        }
        checked += 1;
        assert!(
            (3.5..5.2).contains(o),
            "order {o:.2} between h = {} and {}",
            hs[k],
            hs[k + 1]
        );
    }
    assert!(
        hs[0] / hs[checked] >= 16.0,
        "fourth order shown over only {checked} halvings"
    );
}

#[test]
fn a_tighter_projection_tolerance_never_increases_the_error_of_either_integrator() {
    for (integrator, h) in [
        ("semi_implicit_euler", 1e-3),
        ("semi_implicit_euler", 1e-4),
        ("rk4", 1e-2),
        ("rk4", 1e-3),
    ] {
        let mut prev = f64::INFINITY;
        for tol in [1e-6, 1e-8, 1e-10, 1e-12] {
            let e = error(integrator, h, tol);
            println!("{integrator} h = {h:e} tolerance {tol:e}: error {e:.3e}");
            // Equal within round-off (1e-13 rad) once the tolerance no longer matters.
            assert!(
                e <= prev * 1.05 + 1e-13,
                "{integrator} h = {h:e}: tolerance {tol:e} gives {e:e}, looser gave {prev:e}"
            );
            prev = e;
        }
    }
}
