//! The benchmark suite of `models/benchmarks/` (issue 17 item 4): published problems, each a
//! model file, a reference with its source and a test here with its tolerance stated.
//!
//! The references (`reference.csv` beside each model) are NOT from this solver: they come
//! from `models/benchmarks/reference.py`, which writes each problem from its specification in
//! its own coordinates (minimal coordinates or a closed form; SymPy derives Lagrange's
//! equations, SciPy integrates them: DOP853 at rtol = atol = 1e-12, LSODA at 1e-11 for A05).
//! Problems: the IFToMM multibody benchmark library (González, Dopico, Lugrís, Cuadrado,
//! "A benchmarking system for MBS simulation software", Multibody System Dynamics 16,
//! 179-190, 2006; iftomm-multibody.org/benchmark) A01, A02, A04, A05; a slider-crank and a
//! four-bar with closed-form kinematics (Norton, Design of Machinery, ch. 4).
//!
//! The library states its precision as the largest error of the reference observables
//! over the output steps: 1e-1 "low" and 1e-3 "high" (A01: 4000 output steps over 2000 s;
//! A02: 400 over 20 s). The tests here hold the high precision and print the figure.

use sim_physics::model::{Loader, Model};
use sim_physics::sim::{Command, Data, step};

fn bench_dir(name: &str) -> String {
    format!(
        "{}/../../models/benchmarks/{name}",
        env!("CARGO_MANIFEST_DIR")
    )
}

fn load(name: &str) -> Model {
    Loader::new(bench_dir(name))
        .load()
        .unwrap_or_else(|e| panic!("benchmark {name} does not load: {e}"))
}

/// `reference.csv`: a `#` note, a header, then rows of numbers.
fn reference(name: &str) -> Vec<Vec<f64>> {
    let path = format!("{}/reference.csv", bench_dir(name));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    text.lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .map(|l| {
            l.split(',')
                .map(|x| x.trim().parse::<f64>().expect("a number"))
                .collect()
        })
        .collect()
}

fn marker_world(model: &Model, data: &Data, body: &str, marker: &str) -> nalgebra::Vector3<f64> {
    let b = model.body_index(body).expect("body");
    let m = model.marker_index(body, marker).expect("marker");
    data.body_pos[b] + data.body_rot[b] * model.markers[m].pose.translation.vector
}

fn q_of(model: &Model, data: &Data, joint: &str) -> f64 {
    let b = model.joint_body(joint).expect("joint");
    data.q()[model.bodies[b].joint.q_adr]
}

/// Steps to each reference time and calls `compare(data, row)`; returns the largest value
/// it gave.
fn run_against(
    model: &Model,
    data: &mut Data,
    rows: &[Vec<f64>],
    mut compare: impl FnMut(&Model, &Data, &[f64]) -> f64,
) -> f64 {
    let h = model.timestep;
    let cmd = Command::default();
    let mut worst: f64 = 0.0;
    for row in rows {
        let target = (row[0] / h).round() as u64;
        while data.steps < target {
            step(model, data, &cmd);
            assert!(data.fault.is_none(), "{:?}", data.fault_message(model));
        }
        worst = worst.max(compare(model, data, row));
    }
    worst
}

#[test]
fn a01_simple_pendulum_matches_the_reference_to_the_library_high_precision_over_2000_s() {
    // RK4, h = 1 ms. Reference: θ̈ = −(g/L) cos θ by DOP853. Measured: 1.1e-6 m over the
    // 4000 output steps of 2000 s. Tolerance: the library's high precision, 1e-3 m.
    let model = load("a01_pendulum");
    let rows = reference("a01_pendulum");
    let mut data = Data::new(&model);
    let worst = run_against(&model, &mut data, &rows, |m, d, r| {
        let p = marker_world(m, d, "bob", "p1");
        (p.x - r[1]).abs().max((p.y - r[2]).abs())
    });
    println!(
        "A01: largest |ΔP1| {worst:.3e} m over {} samples",
        rows.len()
    );
    assert!(worst < 1e-3, "A01 error {worst:e} m");
}

#[test]
fn a02_forty_four_bars_pass_their_singular_positions_to_the_library_high_precision() {
    // RK4, h = 1 ms, α = 1e5, projection to 1e-10 (the model file says why); 81 bars,
    // 40 revolute cut joints (200 equations, 80 independent away from the singular position,
    // fewer at it). Reference: the parallelogram mode in its one coordinate by DOP853. B0
    // passes the horizontal (singular) position about every 1.2 s. Measured: 1.8e-4 m over
    // the 400 output steps; the library's high precision is 1e-3 m.
    let model = load("a02_n_four_bar");
    assert_eq!(model.nv, 81);
    let rows = reference("a02_n_four_bar");
    let mut data = Data::new(&model);
    let e0 = data.energy();
    let mut singular_passes = 0;
    let mut prev_y = 1.0;
    let worst = run_against(&model, &mut data, &rows, |m, d, r| {
        let p = marker_world(m, d, "v0", "tip");
        if (p.y > 0.0) != (prev_y > 0.0) {
            singular_passes += 1;
        }
        prev_y = p.y;
        (p.x - r[1]).abs().max((p.y - r[2]).abs())
    });
    let drift = (data.energy() - e0).abs();
    println!(
        "A02: largest |ΔB0| {worst:.3e} m over {} samples, {singular_passes} singular passes, energy drift {drift:.3e} J",
        rows.len()
    );
    assert!(singular_passes >= 6, "only {singular_passes} passes");
    assert!(worst < 1e-3, "A02 error {worst:e} m");
}

#[test]
fn a05_stiff_flyball_governor_slider_matches_the_reference_to_the_library_high_precision() {
    // RK4, h = 0.1 ms (the spring-dampers are explicit). Reference: Lagrange's equations in
    // (φ, s, β1, β2) by LSODA at 1e-11. Observable: the slider position s. Measured:
    // 1.1e-9 m (and 6e-9 rad/s on the shaft speed) over 1001 samples; the library high
    // precision is 1e-3 m.
    let model = load("a05_flyball_governor");
    let rows = reference("a05_flyball_governor");
    let mut data = Data::new(&model);
    let mut worst_omega: f64 = 0.0;
    let worst = run_against(&model, &mut data, &rows, |m, d, r| {
        let b = m.joint_body("spin").unwrap();
        worst_omega = worst_omega.max((d.v()[m.bodies[b].joint.v_adr] - r[3]).abs());
        (q_of(m, d, "s") - r[1]).abs()
    });
    println!(
        "A05: largest |Δs| {worst:.3e} m, |Δω| {worst_omega:.3e} rad/s over {} samples",
        rows.len()
    );
    assert!(worst < 1e-3, "A05 error {worst:e} m");
}

#[test]
fn slider_crank_slider_matches_the_closed_form() {
    // RK4, h = 1 ms, driven crank. Closed form x = r cos θ + sqrt(l² − r² sin² θ).
    // Tolerance 1e-6 m (the loop closes to the projection tolerance, 1e-7).
    let model = load("slider_crank");
    let rows = reference("slider_crank");
    let mut data = Data::new(&model);
    let worst = run_against(&model, &mut data, &rows, |m, d, r| {
        (q_of(m, d, "slide") - r[1]).abs()
    });
    println!("slider-crank: largest |Δx| {worst:.3e} m");
    assert!(worst < 1e-6, "slider-crank error {worst:e} m");
}

#[test]
fn four_bar_rocker_matches_the_closed_form() {
    // RK4, h = 1 ms, driven crank. Closed form: the rocker angle from loop closure.
    // Tolerance 1e-6 rad.
    let model = load("four_bar");
    let rows = reference("four_bar");
    let mut data = Data::new(&model);
    let worst = run_against(&model, &mut data, &rows, |m, d, r| {
        let th4 = q_of(m, d, "rocker_pin");
        let e = (th4 - r[1]).rem_euclid(std::f64::consts::TAU);
        e.min(std::f64::consts::TAU - e)
    });
    println!("four-bar: largest |Δθ4| {worst:.3e} rad");
    assert!(worst < 1e-6, "four-bar error {worst:e} rad");
}

#[test]
fn a04_bricard_with_its_redundant_constraint_matches_the_reference_to_the_library_high_precision() {
    // RK4, h = 1 ms. Five tree joints and a revolute cut of 5 equations, 4 independent: one
    // degree of freedom where Grübler counts none. Reference: joint angles with the closure
    // by Lagrange multipliers (least squares over the redundant row), DOP853 at 1e-12,
    // |Φ| ≤ 3.5e-11 along it.
    // Observable: P3, the tip of the third rod (it swings through x = 1 … −1 m, z = 1 … 0 m).
    // Measured: 2.2e-6 m over the 1001 samples; the library's high precision is 1e-3 m.
    let model = load("a04_bricard");
    assert_eq!((model.nv, model.nc), (5, 5));
    let mut data = Data::new(&model);
    assert_eq!(
        sim_physics::mbs::constraints::mobility(&model, &mut data),
        1,
        "the redundant equation leaves one degree of freedom"
    );
    let mut data = Data::new(&model);
    let rows = reference("a04_bricard");
    let e0 = data.energy();
    let worst = run_against(&model, &mut data, &rows, |m, d, r| {
        let p = marker_world(m, d, "rod3", "tip");
        (p.x - r[1])
            .abs()
            .max((p.y - r[2]).abs())
            .max((p.z - r[3]).abs())
    });
    let drift = (data.energy() - e0).abs();
    println!(
        "A04: largest |ΔP3| {worst:.3e} m over {} samples, energy drift {drift:.3e} J",
        rows.len()
    );
    assert!(worst < 1e-3, "A04 error {worst:e} m");
}
