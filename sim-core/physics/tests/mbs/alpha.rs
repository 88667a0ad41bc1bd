//! The derived default penalty α (issue 17 item 2): for each cut joint `α = κ m̄`, `m̄` the
//! mean effective mass `1 / (Φz M⁻¹ Φzᵀ)_rr` of the joint's reachable rows at `q0`,
//! κ = `PENALTY_RATIO` (2e7; derivation in `docs/model-format.md`).

use sim_physics::load::compile::PENALTY_RATIO;
use sim_physics::model::{Loader, Model};
use sim_physics::sim::{Command, Data, step};

fn models_dir() -> String {
    format!("{}/../../models", env!("CARGO_MANIFEST_DIR"))
}

/// A uniform rod of mass `m` and length `l` pivoted at the world origin (revolute about y,
/// along +x at `q0`), its tip held on the world point (l, 0, 0) by a spherical cut joint.
fn pinned_rod(m: f64, l: f64, alpha: &str) -> Model {
    let i = m * l * l / 12.0;
    let xml = format!(
        r#"<machine name="pinned_rod">
          <environment><marker name="T" xyz="{l} 0 0"/></environment>
          <body name="rod"><inertial mass="{m}" com="{c} 0 0" inertia="{j} {i} {i}"/>
             <marker name="tip" xyz="{l} 0 0"/></body>
          <joint name="pivot" type="revolute" parent="world" child="rod" axis="0 1 0"/>
          <joint name="close" type="spherical" parent="world.T" child="rod.tip" cut="true" {alpha}/>
        </machine>"#,
        c = l / 2.0,
        j = i * 1e-2,
    );
    Model::from_xml_str("pinned_rod.xml", &xml).expect("the pinned rod loads")
}

#[test]
fn the_default_alpha_is_kappa_times_the_rod_tip_effective_mass_of_the_textbook() {
    // The tip of a uniform rod pivoted at one end moves along z with the effective mass
    // I_O / l² = (m l² / 3) / l² = m / 3 (Meriam & Kraige, Engineering Mechanics: Dynamics,
    // 7th ed., Table D/4: I_O = m l² / 3 for a slender rod about its end). The x and y rows
    // are not reached by the rotation (zero Jacobian at q0) and take the joint's mean.
    for (m, l) in [(3.0, 1.0), (0.03, 0.02), (600.0, 4.0)] {
        let model = pinned_rod(m, l, "");
        assert_eq!(model.nc, 3);
        let expect = m / 3.0;
        let z = model.row_effective_mass[2];
        println!(
            "rod {m} kg, {l} m: m_r {:?}, α {:e}",
            model.row_effective_mass, model.row_penalty[0].alpha
        );
        assert!(
            (z - expect).abs() < 1e-9 * expect,
            "m_z {z} against m/3 = {expect}"
        );
        for r in 0..3 {
            let a = model.row_penalty[r].alpha;
            assert!(
                (a - PENALTY_RATIO * expect).abs() < 1e-9 * a,
                "row {r}: α {a:e}, κ m/3 = {:e}",
                PENALTY_RATIO * expect
            );
        }
    }
}

#[test]
fn an_alpha_on_the_joint_overrides_the_derived_default() {
    let model = pinned_rod(3.0, 1.0, r#"alpha="12345""#);
    assert!(model.row_penalty.iter().all(|p| p.alpha == 12345.0));
    // The effective masses are still reported.
    assert!((model.row_effective_mass[2] - 1.0).abs() < 1e-9);
}

#[test]
fn the_machines_take_alpha_from_their_loops_effective_mass() {
    // Excavator: one spherical cut joint (bucket linkage), rows x, y, z; y (out of the
    // linkage's plane) is not reached. Harvester: its cut joints each with their own α.
    for name in ["excavator", "harvester"] {
        let m: Model = Loader::new(format!("{}/{name}", models_dir()))
            .load()
            .unwrap();
        for l in &m.loops {
            let rows = l.first_row..l.first_row + l.rows;
            let masses = &m.row_effective_mass[rows.clone()];
            let alpha = m.row_penalty[l.first_row].alpha;
            println!("{name} {}: m_r {masses:.3?} kg, α {alpha:.3e}", l.name);
            let lo = masses.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = masses.iter().copied().fold(0.0, f64::max);
            assert!(lo > 0.0 && hi < 1e5, "{name}: effective masses {masses:?}");
            assert!(alpha >= PENALTY_RATIO * lo && alpha <= PENALTY_RATIO * hi);
            assert!(rows.clone().all(|r| m.row_penalty[r].alpha == alpha));
        }
    }
}

#[test]
fn a02_passes_its_singular_positions_with_the_derived_default_too() {
    // The model file sets α = 1e5 (1.8e-4 m, the benchmark test); with the derived default
    // (α = 2e7 × 0.5 kg = 1e7 per cut joint) it stays inside the library's high precision,
    // 1e-3 m, less well: measured 8.6e-4 m.
    let dir = format!("{}/benchmarks/a02_n_four_bar", models_dir());
    let xml = std::fs::read_to_string(format!("{dir}/machine.xml")).unwrap();
    assert!(xml.contains(r#" alpha="1e5""#));
    let xml = xml.replace(r#" alpha="1e5""#, "");
    let model = Model::from_xml_str(format!("{dir}/machine.xml"), &xml).expect("loads");
    assert!((model.row_penalty[0].alpha - 1e7).abs() < 1e-6 * 1e7);
    let text = std::fs::read_to_string(format!("{dir}/reference.csv")).unwrap();
    let rows: Vec<Vec<f64>> = text
        .lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .map(|l| l.split(',').map(|x| x.trim().parse().unwrap()).collect())
        .collect();
    let mut data = Data::new(&model);
    let b = model.body_index("v0").unwrap();
    let mk = model.marker_index("v0", "tip").unwrap();
    let mut worst: f64 = 0.0;
    for row in &rows {
        let target = (row[0] / model.timestep).round() as u64;
        while data.steps < target {
            step(&model, &mut data, &Command::default());
            assert!(data.fault.is_none(), "{:?}", data.fault_message(&model));
        }
        let p = data.body_pos[b] + data.body_rot[b] * model.markers[mk].pose.translation.vector;
        worst = worst.max((p.x - row[1]).abs().max((p.y - row[2]).abs()));
    }
    println!("A02 with the derived α: largest |ΔB0| {worst:.3e} m");
    assert!(worst < 1e-3, "A02 error {worst:e} m");
}
