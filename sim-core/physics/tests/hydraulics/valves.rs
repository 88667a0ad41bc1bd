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

/// The weightless rig of `circuit` run for `seconds` under a constant `cmd`.
fn settle(circuit: &str, seconds: f64, cmd: Command) -> (sim_physics::model::Model, Data) {
    let mut rig = Rig::new(circuit);
    rig.gravity = 0.0;
    let model = rig.model();
    let mut data = Data::new(&model);
    run(&model, &mut data, seconds, |_| cmd, |_, _| {});
    (model, data)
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
    assert_eq!(
        data.hydraulics.pump_displacement[0], 1.0,
        "the pump is saturated"
    );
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
        assert!(
            err < 0.02,
            "section {i}: {} vs {} ({err:.2e})",
            q[i],
            expected[i]
        );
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
            println!(
                "p {:.1} MPa: Be {measured:.4e} vs eq. 17 {expected:.4e} ({err:.1e})",
                p0 / 1e6
            );
        }
        checked += 1;
    }
    println!("{checked} steps checked, worst {worst:.2e}");
    assert!(checked > 100);
    assert!(worst < 0.01);
}

#[test]
fn a_line_throttle_passes_the_darcy_weisbach_flow_within_1_percent() {
    // 6 m of 25 mm hose between a 0.2 MPa supply and the return: Q from Darcy-Weisbach,
    // Δp = λ (L/d) ρ v²/2, with λ = 0.04 and ρ = 870 kg/m³.
    let (l, d, lambda, rho, dp) = (6.0, 0.025, 0.04, 870.0, 2e5);
    let circuit = format!(
        r#"
    <tank name="supply" pressure="{dp}"/>
    <tank name="return" pressure="0"/>
    <hose name="mid" volume="1e-4"/>
    <orifice name="line" length="{l}" inner_diameter="{d}" friction_factor="{lambda}" density="{rho}"/>
    <orifice name="out" cv="1"/>
    <connect from="line.in" to="supply"/>
    <connect from="line.out" to="mid"/>
    <connect from="out.in" to="mid"/>
    <connect from="out.out" to="return"/>
    <connect from="cyl.A" to="return"/>
    <connect from="cyl.B" to="return"/>"#
    );
    let (model, data) = settle(&circuit, 0.5, Command::default());
    let q = data.hydraulics.link_flow[model.hydraulics.link("line").unwrap()];
    let p_mid = data.hydraulics.pressure[model.hydraulics.net("mid").unwrap()];
    // v from Δp across the line itself (the outlet orifice takes a little).
    let area = std::f64::consts::FRAC_PI_4 * d * d;
    let v = (2.0 * (dp - p_mid) * d / (lambda * l * rho)).sqrt();
    let expected = area * v;
    let err = (q - expected).abs() / expected;
    println!(
        "line throttle: {q:.5e} m³/s vs Darcy-Weisbach {expected:.5e} ({err:.1e}), v {v:.2} m/s"
    );
    assert!(err < 0.01);
}

/// A 2 t mass on a vertical cylinder whose piston side is held by a counterbalance valve;
/// the valve port burst (a tank at 0), the rod side and the pilot on a tank at `pilot`.
fn counterbalance_rig(pilot: f64) -> Rig {
    // Start at the load-holding pressure, so that the mass starts at rest.
    let d = Rig::new("");
    let p0 = (d.mass * d.gravity + pilot * d.area_b()) / d.area_a();
    let circuit = format!(
        r#"
    <tank name="burst" pressure="0"/>
    <tank name="rod" pressure="{pilot}"/>
    <hose name="cyl_a" volume="5e-4" initial_pressure="{p0}"/>
    <counterbalance name="cbv" cv="1e-6" setting="5.5e6" pilot_ratio="4" opening_range="2e6"/>
    <check name="cbv_check" cv="2e-5" cracking_pressure="2e4"/>
    <connect from="cyl.A" to="cyl_a"/>
    <connect from="cbv.load" to="cyl_a"/>
    <connect from="cbv.valve" to="burst"/>
    <connect from="cbv.pilot" to="rod"/>
    <connect from="cbv_check.in" to="burst"/>
    <connect from="cbv_check.out" to="cyl_a"/>
    <connect from="cyl.B" to="rod"/>"#
    );
    let mut rig = Rig::new(&circuit);
    rig.x0 = 1.0;
    rig
}

#[test]
fn counterbalance_valve_holds_the_load_with_a_burst_line_and_lowers_at_its_pilot_ratio() {
    let (set, k, range, cv) = (5.5e6, 4.0, 2e6, 1e-6);
    // Hold: the line downstream burst, no pilot: drift over a minute.
    let rig = counterbalance_rig(0.0);
    let model = rig.model();
    let mut data = Data::new(&model);
    run(&model, &mut data, 1.0, |_| Command::default(), |_, _| {});
    let x0 = slide(&model, &data).0;
    run(&model, &mut data, 60.0, |_| Command::default(), |_, _| {});
    let drift = (slide(&model, &data).0 - x0).abs();
    println!(
        "held with the line burst: drift {:.3e} mm in 60 s",
        drift * 1e3
    );
    assert!(drift < 1e-3, "drift {drift} m/min");
    // The pilot at which it opens: p_load + k p_pilot = p_set, with p_load carrying the
    // mass and the pilot's push on the annulus: p_A = (m g + p_pilot A_B)/A_A.
    let (aa, ab) = (rig.area_a(), rig.area_b());
    let w = rig.mass * rig.gravity;
    let crack = (set - w / aa) / (k + ab / aa);
    println!("cracking pilot pressure {:.3} MPa", crack / 1e6);
    for (pilot, lowers) in [(0.9 * crack, false), (crack + 0.25e6, true)] {
        let rig = counterbalance_rig(pilot);
        let model = rig.model();
        let mut data = Data::new(&model);
        run(&model, &mut data, 1.0, |_| Command::default(), |_, _| {});
        let x0 = slide(&model, &data).0;
        let window = if lowers { 1.0 } else { 60.0 };
        run(&model, &mut data, window, |_| Command::default(), |_, _| {});
        let (x1, v) = slide(&model, &data);
        let pa = w / aa + pilot * ab / aa;
        let u = ((pa + k * pilot - set) / range).clamp(0.0, 1.0);
        let v_expected = -cv * u * pa.sqrt() / aa;
        println!(
            "pilot {:.3} MPa: moved {:.3e} m in {window} s, v {v:.4e} m/s, analytic {v_expected:.4e}",
            pilot / 1e6,
            x1 - x0
        );
        if lowers {
            assert!(v < -1e-3, "it lowers: {v}");
            assert!(
                (v - v_expected).abs() < 0.02 * v_expected.abs(),
                "{v} vs {v_expected}"
            );
        } else {
            assert!((x1 - x0).abs() < 1e-3, "it holds below the cracking pilot");
        }
    }
}

/// A valve between a 10 MPa supply and a 4 MPa load, spool held at `u`, P→A's opening
/// shaped by `edge` (an `<edge>` element, or empty for the linear edge past the 10 %
/// deadband): the steady P→A flow.
fn metered_flow(edge: &str, u: f64) -> f64 {
    let s = format!(
        r#"
    <tank name="return" pressure="0"/>
    <tank name="supply" pressure="10e6"/>
    <tank name="load" pressure="4e6"/>
    <valve name="v" channel="0" tau="0.02" cv="1e-6" deadband="0.1">{edge}</valve>
    <connect from="v.P" to="supply"/>
    <connect from="v.T" to="return"/>
    <connect from="v.A" to="load"/>
    <connect from="v.B" to="return"/>
    <connect from="cyl.A" to="return"/>
    <connect from="cyl.B" to="return"/>"#
    );
    let mut cmd = Command::default();
    cmd.channels[0] = u;
    let (model, data) = settle(&s, 1.0, cmd);
    data.hydraulics.link_flow[model.hydraulics.link("v.PA").unwrap()]
}

/// A spool's metering notch as an `<edge>` curve (docs/model-format.md): the steady flow
/// through the notched edge is the orifice law `Q = Cv · U(s) · √Δp` with `U(s)` the curve's
/// straight lines between its points, within 0.5 %; the same spool without the curve opens
/// linearly past its deadband.
#[test]
fn a_notched_edge_curve_meters_the_orifice_flow_of_its_opening() {
    let notch = r#"<edge path="pa" stroke="0.1 0.3 1" opening="0 0.05 1"/>"#;
    let dp: f64 = 6e6;
    for (u, opening) in [(0.2, 0.025), (0.3, 0.05), (0.65, 0.525), (1.0, 1.0)] {
        let want = 1e-6 * opening * dp.sqrt();
        let q = metered_flow(notch, u);
        assert!(
            (q - want).abs() <= 5e-3 * want,
            "notched P→A at u = {u}: {q:.4e} m³/s, orifice law {want:.4e}"
        );
        let linear = 1e-6 * ((u - 0.1) / 0.9) * dp.sqrt();
        let q = metered_flow("", u);
        assert!(
            (q - linear).abs() <= 5e-3 * linear,
            "linear P→A at u = {u}: {q:.4e} m³/s, orifice law {linear:.4e}"
        );
    }
}

/// A bad `<edge>` is a load error naming the file, the line of the `<edge>` and the element
/// path, and saying what is wrong.
#[test]
fn a_bad_edge_curve_names_its_line_and_what_is_wrong() {
    for (edge, says) in [
        (
            r#"<edge path="pa" stroke="0.1 0.3" opening="0 0.5 1"/>"#,
            "one opening per stroke",
        ),
        (
            r#"<edge path="pa" stroke="0.3 0.1" opening="0 1"/>"#,
            "does not increase",
        ),
        (
            r#"<edge path="px" stroke="0 1" opening="0 1"/>"#,
            "not one of pa, pb, at, bt",
        ),
        (
            r#"<edge path="pb" stroke="0 1" opening="0 1"/><edge path="pb" stroke="0 1" opening="0 1"/>"#,
            "has a curve already",
        ),
        (
            r#"<edge path="at" stroke="0 1"/>"#,
            "missing attribute 'opening'",
        ),
        (
            r#"<edge path="at" stroke="0 1" opening="0 1" notch="2"/>"#,
            "notch",
        ),
    ] {
        let circuit = format!(
            r#"
    <tank name="return" pressure="0"/>
    <valve name="v" channel="0" tau="0.02" cv="1e-6">
      {edge}
    </valve>"#
        );
        let xml = Rig::new(&circuit).xml();
        let line = xml.lines().position(|l| l.contains("<edge")).unwrap() + 1;
        let e = sim_physics::model::Model::from_xml_str("edge.xml", &xml)
            .expect_err("the model should not load");
        let text = e.to_string();
        assert!(text.contains(says), "{edge}: {text}");
        assert!(
            text.starts_with(&format!("edge.xml:{line}:")),
            "{edge}: {text}"
        );
        assert!(text.contains("edge"), "{edge}: {text}");
    }
}
