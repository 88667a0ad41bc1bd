//! Valve blocks as built, against their analytic behaviour: flow sharing of a
//! post-compensated (LUDV-type) block and the starving of the highest load in a
//! pre-compensated one with the pump saturated; the pressure-dependent effective bulk
//! modulus of a node against the harvester paper's eq. (17).

use sim_physics::sim::{Command, Data};
use sim_testkit::fixtures::hydraulics::*;

/// Three sections on one LS line, each feeding a constant load pressure (a tank at the
/// load pressure on its A port), a load-sensing pump of `flow` at full displacement.
fn block(compensation: &str, cv: [f64; 3], loads: [f64; 3], flow: f64) -> Rig {
    let speed = 200.0;
    let mut s = format!(
        r#"
    <tank name="return" pressure="0"/>
    <signal name="ls"/>
    <pump name="pump" type="load_sensing" displacement="{d}" speed="{speed}" margin="2.5e6"
          tau="0.05" max_pressure="30e6" efficiency="0.95"/>
    <hose name="supply" volume="1e-3"/>
    <relief name="relief" setting="32e6" rated_flow="5e-3" override="1e6"/>
    <connect from="pump.in" to="return"/>
    <connect from="pump.out" to="supply"/>
    <connect from="pump.LS" to="ls"/>
    <connect from="relief.in" to="supply"/>
    <connect from="relief.out" to="return"/>
    <connect from="cyl.A" to="return"/>
    <connect from="cyl.B" to="return"/>"#,
        d = flow / speed
    );
    for i in 0..3 {
        s.push_str(&format!(
            r#"
    <tank name="load{i}" pressure="{p}"/>
    <valve name="v{i}" channel="{i}" tau="0.02" compensated="true" compensation="{compensation}"
           margin="2e6" ls="true" cv="{cv}"/>
    <connect from="v{i}.P" to="supply"/>
    <connect from="v{i}.T" to="return"/>
    <connect from="v{i}.A" to="load{i}"/>
    <connect from="v{i}.B" to="return"/>
    <connect from="v{i}.LS" to="ls"/>"#,
            p = loads[i],
            cv = cv[i]
        ));
    }
    let mut rig = Rig::new(&s);
    rig.gravity = 0.0;
    rig
}

/// Steady section flows P→A with every spool fully open.
fn flows(rig: &Rig) -> ([f64; 3], f64) {
    let model = rig.model();
    let mut data = Data::new(&model);
    let mut cmd = Command::default();
    for c in 0..3 {
        cmd.channels[c] = 1.0;
    }
    run(&model, &mut data, 2.0, |_| cmd, |_, _| {});
    let c = &model.hydraulics;
    let q = |i: usize| data.hydraulics.link_flow[c.link(&format!("v{i}.PA")).unwrap()];
    let pump = data.hydraulics.pump_flow[0];
    assert_eq!(data.hydraulics.pump_displacement[0], 1.0, "the pump is saturated");
    ([q(0), q(1), q(2)], pump)
}

#[test]
fn post_compensated_block_shares_a_saturated_pump_in_proportion_within_2_percent() {
    let cv = [1.0e-6, 1.5e-6, 0.8e-6];
    let loads = [5e6, 10e6, 15e6];
    let flow = 2.5e-3;
    let (q, pump) = flows(&block("post", cv, loads, flow));
    // Every meter-in edge sees p_P − p_LS,max: Q_i = Q_p Cv_i / Σ Cv.
    let sum: f64 = cv.iter().sum();
    let margin: f64 = 2e6;
    println!("post-compensated: pump {pump:.4e} m³/s, sections {q:?}");
    for i in 0..3 {
        let expected = pump * cv[i] / sum;
        let demand = cv[i] * margin.sqrt();
        let err = (q[i] - expected).abs() / expected;
        println!(
            "  section {i}: {:.4e} vs analytic {expected:.4e} ({err:.2e}), {:.3} of its demand",
            q[i],
            q[i] / demand
        );
        assert!(err < 0.02);
    }
    // The same fraction of demand for every section.
    let frac: Vec<f64> = (0..3).map(|i| q[i] / (cv[i] * margin.sqrt())).collect();
    assert!((frac[0] - frac[2]).abs() < 0.02 * frac[0], "{frac:?}");
    assert!(frac[0] < 0.7, "the pump is short of the demand: {frac:?}");
}

#[test]
fn pre_compensated_block_starves_the_highest_load_against_the_analytic_flows() {
    let cv = [1.0e-6; 3];
    let loads = [5e6, 10e6, 15e6];
    let flow = 3.5e-3;
    let (q, pump) = flows(&block("pre", cv, loads, flow));
    // The two lower loads keep their margin: Q = Cv √margin; the highest takes the rest.
    let margin: f64 = 2e6;
    let full = cv[0] * margin.sqrt();
    let expected = [full, full, pump - 2.0 * full];
    println!("pre-compensated: pump {pump:.4e} m³/s, sections {q:?}, analytic {expected:?}");
    for i in 0..3 {
        let err = (q[i] - expected[i]).abs() / expected[i];
        assert!(err < 0.02, "section {i}: {} vs {} ({err:.2e})", q[i], expected[i]);
    }
    assert!(q[2] < 0.6 * q[0], "the highest load starves");
}

#[test]
fn effective_bulk_modulus_with_entrained_air_and_hose_walls_follows_eq_17_within_1_percent() {
    // A closed node of a rigid volume and a hose with a compliant wall, filled by a constant
    // flow: Be = V ṗ / Q against the harvester paper's eq. (17),
    // 1/Be = 1/B_oil(p) + (V_hose/V)/B_hose, with the entrained-air B_oil(p) of the fluid.
    let (v_rigid, v_hose, b_hose, q) = (4e-4, 6e-4, 1.2e9, 1e-4);
    let (b_max, p_ref) = (1.6e9, 28e6);
    let circuit = format!(
        r#"
    <fluid bulk_modulus="{b_max}" model="entrained_air" reference_pressure="{p_ref}"/>
    <tank name="return" pressure="0"/>
    <pump name="pump" displacement="{d}" speed="100"/>
    <volume name="block" volume="{v_rigid}"/>
    <hose name="hose" volume="{v_hose}" wall_bulk_modulus="{b_hose}"/>
    <orifice name="join" cv="1e-3"/>
    <relief name="relief" setting="40e6" rated_flow="5e-3" override="1e6"/>
    <connect from="pump.in" to="return"/>
    <connect from="pump.out" to="block"/>
    <connect from="join.in" to="block"/>
    <connect from="join.out" to="hose"/>
    <connect from="relief.in" to="hose"/>
    <connect from="relief.out" to="return"/>
    <connect from="cyl.A" to="return"/>
    <connect from="cyl.B" to="return"/>"#,
        d = q / 100.0
    );
    let mut rig = Rig::new(&circuit);
    rig.gravity = 0.0;
    let model = rig.model();
    let net = model.hydraulics.net("hose").unwrap();
    let mut data = Data::new(&model);
    let b_oil = |p: f64| b_max * (0.5 * (90.0 * p.max(0.0) / p_ref + 3.0).log10()).clamp(0.05, 1.0);
    let v = v_rigid + v_hose;
    let mut checked = 0;
    let mut worst = 0.0f64;
    let h = model.timestep;
    for _ in 0..2000 {
        let p0 = data.hydraulics.pressure[net];
        sim_physics::sim::step(&model, &mut data, &Command::default());
        let p1 = data.hydraulics.pressure[net];
        if !(1e6..35e6).contains(&p0) {
            continue;
        }
        let measured = v * (p1 - p0) / h / q;
        let expected = 1.0 / (1.0 / b_oil(p0) + (v_hose / v) / b_hose);
        let err = (measured - expected).abs() / expected;
        worst = worst.max(err);
        if checked % 40 == 0 {
            println!("p {:.1} MPa: Be {measured:.4e} vs eq. 17 {expected:.4e} ({err:.1e})", p0 / 1e6);
        }
        checked += 1;
    }
    println!("{checked} steps checked, worst {worst:.2e}");
    assert!(checked > 100);
    assert!(worst < 0.01);
}
