//! Validation of the hydraulics against closed-form results, each with a tolerance.

use sim_physics::sim::Data;
use sim_testkit::fixtures::hydraulics::*;

/// A closed-centre valve on channel 0 between a supply tank and a return tank, its work
/// ports on hoses to the cylinder.
fn valve_circuit(supply: f64, cv: f64) -> String {
    format!(
        r#"
    <tank name="supply" pressure="{supply}"/>
    <tank name="return" pressure="0"/>
    <valve name="v" spool="closed_centre" channel="0" tau="0.02" cv="{cv}"/>
    <hose name="line_a" volume="5e-4"/>
    <hose name="line_b" volume="5e-4"/>
    <connect from="v.P" to="supply"/>
    <connect from="v.T" to="return"/>
    <connect from="v.A" to="line_a"/>
    <connect from="cyl.A" to="line_a"/>
    <connect from="v.B" to="line_b"/>
    <connect from="cyl.B" to="line_b"/>"#
    )
}

#[test]
fn steady_extension_velocity_matches_the_orifice_closed_form_within_1_percent() {
    let (supply, cv, u) = (10e6, 2e-6, 0.5);
    let rig = Rig::new(&valve_circuit(supply, cv));
    let model = rig.model();
    let mut data = Data::new(&model);
    let mut trace = Vec::new();
    run(
        &model,
        &mut data,
        2.0,
        |_| spool(u),
        |m, d| trace.push(slide(m, d)),
    );
    // Q_A = k √(p_s − p_A) = A_A v, Q_B = k √p_B = A_B v, p_A A_A − p_B A_B = m g.
    let (aa, ab) = (rig.area_a(), rig.area_b());
    let k = cv * u;
    let load = rig.mass * rig.gravity;
    let v = k * ((supply * aa - load) / (aa.powi(3) + ab.powi(3))).sqrt();
    let (x, measured) = *trace.last().unwrap();
    assert!(x < rig.stroke_max - 0.1, "ran out of stroke: {x}");
    let err = (measured - v).abs() / v;
    println!(
        "steady extension: closed form {v:.6} m/s, simulated {measured:.6} m/s, error {err:.2e}"
    );
    assert!(err < 0.01, "velocity {measured} vs {v} ({err:.3e})");
    let pa = data
        .hydraulics
        .pressure_at(&model.hydraulics, "cyl.A")
        .unwrap();
    let pa_expected = supply - (aa * v / k).powi(2);
    println!("  p_A {pa:.0} Pa vs {pa_expected:.0} Pa");
    assert!((pa - pa_expected).abs() / pa_expected < 0.01);
}

#[test]
fn closed_valve_holds_gravity_load_at_load_over_area_and_drifts_at_the_leakage_rate() {
    // Rod side vented to tank, piston side behind the closed valve; internal leakage
    // 1 L/min at 10 MPa from A to B.
    let circuit = r#"
    <tank name="supply" pressure="10e6"/>
    <tank name="return" pressure="0"/>
    <valve name="v" spool="closed_centre" channel="0" tau="0.02" cv="2e-6"/>
    <hose name="line_a" volume="5e-4" initial_pressure="3.9e6"/>
    <connect from="v.P" to="supply"/>
    <connect from="v.T" to="return"/>
    <connect from="v.B" to="return"/>
    <connect from="v.A" to="line_a"/>
    <connect from="cyl.A" to="line_a"/>
    <connect from="cyl.B" to="return"/>"#;
    let mut rig = Rig::new(circuit);
    rig.x0 = 0.8;
    let q_rated = 1e-3 / 60.0;
    rig.cylinder_attrs = format!(r#"leakage="{q_rated}" leakage_pressure="10e6""#);
    let model = rig.model();
    let mut data = Data::new(&model);
    run(&model, &mut data, 1.0, |_| spool(0.0), |_, _| {});
    let (x1, _) = slide(&model, &data);
    let t1 = data.time;
    let mut p_sum = 0.0;
    let mut n = 0.0;
    run(
        &model,
        &mut data,
        5.0,
        |_| spool(0.0),
        |m, d| {
            p_sum += d.hydraulics.pressure_at(&m.hydraulics, "cyl.A").unwrap();
            n += 1.0;
        },
    );
    let (x2, _) = slide(&model, &data);
    let p = p_sum / n;
    let load_over_area = rig.mass * rig.gravity / rig.area_a();
    let p_err = (p - load_over_area).abs() / load_over_area;
    let drift = (x2 - x1) / (data.time - t1);
    let predicted = -(q_rated / 10e6) * p / rig.area_a();
    let d_err = (drift - predicted).abs() / predicted.abs();
    println!(
        "held load: p_A {p:.0} Pa vs m g / A_A {load_over_area:.0} Pa ({p_err:.2e}); drift {drift:.4e} m/s vs leakage {predicted:.4e} m/s ({d_err:.2e})"
    );
    assert!(p_err < 0.01);
    assert!(d_err < 0.01);
}

/// Times of downward zero crossings of `v`, interpolated between samples.
fn crossings(t: &[f64], v: &[f64]) -> Vec<f64> {
    let mut out = Vec::new();
    for i in 1..v.len() {
        if v[i - 1] > 0.0 && v[i] <= 0.0 {
            let f = v[i - 1] / (v[i - 1] - v[i]);
            out.push(t[i - 1] + f * (t[i] - t[i - 1]));
        }
    }
    out
}

#[test]
fn blocked_cylinder_oscillates_at_the_oil_spring_frequency_within_2_percent() {
    let (be, hose) = (1.6e9, 2e-3);
    let circuit = format!(
        r#"
    <fluid bulk_modulus="{be}"/>
    <hose name="line_a" volume="{hose}" initial_pressure="5e6"/>
    <hose name="line_b" volume="{hose}" initial_pressure="{pb}"/>
    <connect from="cyl.A" to="line_a"/>
    <connect from="cyl.B" to="line_b"/>"#,
        pb = 5e6 * 0.08f64.powi(2) / (0.08f64.powi(2) - 0.045f64.powi(2))
    );
    let mut rig = Rig::new(&circuit);
    rig.gravity = 0.0;
    rig.mass = 4000.0;
    rig.x0 = 0.5;
    rig.stroke_max = 1.0;
    rig.v0 = 0.01;
    let model = rig.model();
    let cyl = &model.hydraulics.cylinders[0].params;
    let (va0, vb0) = cyl.chamber_volumes(rig.x0);
    let (v1, v2) = (hose + va0, hose + vb0);
    let (aa, ab) = (rig.area_a(), rig.area_b());
    // ω² = Be (A_A²/V1 + A_B²/V2) / m; with A_A = A_B = A this is Be A² (1/V1 + 1/V2)/m.
    let omega = (be * (aa * aa / v1 + ab * ab / v2) / rig.mass).sqrt();
    let mut data = Data::new(&model);
    let (mut t, mut v) = (Vec::new(), Vec::new());
    run(
        &model,
        &mut data,
        0.7,
        |_| spool(0.0),
        |m, d| {
            t.push(d.time);
            v.push(slide(m, d).1);
        },
    );
    let c = crossings(&t, &v);
    assert!(c.len() >= 6, "{} crossings", c.len());
    let period = (c[5] - c[0]) / 5.0;
    let measured = 2.0 * std::f64::consts::PI / period;
    let err = (measured - omega).abs() / omega;
    println!(
        "blocked cylinder: ω = {omega:.3} rad/s closed form, {measured:.3} rad/s simulated ({err:.2e}), ω h = {:.3}",
        omega * model.timestep
    );
    assert!(err < 0.02);
}

/// A fixed pump at constant speed into a hose with a relief valve to tank, and a
/// closed-centre valve that drives the cylinder into its end stop.
fn relief_circuit(setting: f64) -> String {
    format!(
        r#"
    <tank name="tank"/>
    <pump name="pump" displacement="1e-5" speed="100"/>
    <hose name="supply" volume="1e-3"/>
    <relief name="relief" setting="{setting}" rated_flow="2e-3" override="5e5"/>
    <valve name="v" channel="0" tau="0.02" cv="2e-6"/>
    <hose name="line_a" volume="5e-4"/>
    <hose name="line_b" volume="5e-4"/>
    <connect from="pump.in" to="tank"/>
    <connect from="pump.out" to="supply"/>
    <connect from="relief.in" to="supply"/>
    <connect from="relief.out" to="tank"/>
    <connect from="v.P" to="supply"/>
    <connect from="v.T" to="tank"/>
    <connect from="v.A" to="line_a"/>
    <connect from="cyl.A" to="line_a"/>
    <connect from="v.B" to="line_b"/>
    <connect from="cyl.B" to="line_b"/>"#
    )
}

#[test]
fn relief_valve_holds_the_supply_at_its_setting_within_2_percent() {
    let setting = 20e6;
    let mut rig = Rig::new(&relief_circuit(setting));
    rig.stroke_max = 0.5;
    rig.x0 = 0.3;
    rig.cylinder_attrs = r#"end_stiffness="8.2e7" end_damping="3e5""#.into();
    let model = rig.model();
    let mut data = Data::new(&model);
    let supply = model.hydraulics.net("supply").unwrap();
    let mut peak: f64 = 0.0;
    // The cylinder extends into its end stop, then the pump flow has only the relief.
    run(
        &model,
        &mut data,
        3.0,
        |_| spool(1.0),
        |_, d| {
            peak = peak.max(d.hydraulics.pressure[supply]);
        },
    );
    let (x, _) = slide(&model, &data);
    assert!(x > rig.stroke_max, "not at the stop: {x}");
    let p = data.hydraulics.pressure[supply];
    let relief = model.hydraulics.link("relief").unwrap();
    let q = data.hydraulics.link_flow[relief];
    let err = (p - setting).abs() / setting;
    println!(
        "relief: supply {p:.0} Pa at setting {setting:.0} Pa ({err:.2e}), peak {peak:.0} Pa, relief flow {q:.3e} m³/s of {:.3e} pumped",
        data.hydraulics.pump_flow[0]
    );
    assert!(err < 0.02);
    assert!((q - data.hydraulics.pump_flow[0]).abs() < 1e-6);
    assert!(peak < 1.02 * setting, "overshoot to {peak}");
}

/// The rig's load lowered on the valve's meter-out edge (A to tank) with the rod side fed
/// through a meter-in edge far too small for the speed: the annulus draws ~1.3 L/s, the
/// valve feeds ~0.16 L/s. The mass is released onto lines at 0 Pa, so in the first step the
/// mechanism draws the small rod-side volume more than 1 bar down from a prediction made at
/// rest, with the make-up check still closed. `make_up`: a check from the return tank on the
/// rod line.
fn overrun_circuit(make_up: bool) -> String {
    let check = if make_up {
        r#"
    <check name="makeup_b" cv="2e-5" cracking_pressure="2e4"/>
    <connect from="makeup_b.in" to="return"/>
    <connect from="makeup_b.out" to="line_b"/>"#
    } else {
        ""
    };
    format!(
        r#"
    <tank name="supply" pressure="10e6"/>
    <tank name="return" pressure="0"/>
    <valve name="v" channel="0" tau="0.02" cv_pa="2e-6" cv_pb="1e-7" cv_at="2e-6" cv_bt="2e-6"/>
    <hose name="line_a" volume="1e-4"/>
    <hose name="line_b" volume="5e-5"/>
    <connect from="v.P" to="supply"/>
    <connect from="v.T" to="return"/>
    <connect from="v.A" to="line_a"/>
    <connect from="cyl.A" to="line_a"/>
    <connect from="v.B" to="line_b"/>
    <connect from="cyl.B" to="line_b"/>{check}"#
    )
}

/// Lowers the overrunning load for 2 s; returns the model, data, and the rod line's
/// pressure over the last second.
fn lower_overrunning_load(make_up: bool) -> (sim_physics::model::Model, Data, Vec<f64>) {
    let mut rig = Rig::new(&overrun_circuit(make_up));
    rig.x0 = 1.95;
    let model = rig.model();
    let mut data = Data::new(&model);
    let line_b = model.hydraulics.net("line_b").unwrap();
    let mut p_b = Vec::new();
    run(
        &model,
        &mut data,
        2.0,
        |_| spool(-0.5),
        |_, d| {
            if d.time > 1.0 {
                p_b.push(d.hydraulics.pressure[line_b]);
            }
        },
    );
    (model, data, p_b)
}

#[test]
fn make_up_check_holds_an_overrun_rod_line_on_its_flow_law_without_cavitation() {
    let (crack, cv, p_tr) = (2e4, 2e-5, 1e5);
    let (model, data, p_b) = lower_overrunning_load(true);
    let h = &data.hydraulics;
    let (x, v) = slide(&model, &data);
    let q = h.link_flow[model.hydraulics.link("makeup_b").unwrap()];
    let fed = h.link_flow[model.hydraulics.link("v.PB").unwrap()];
    let p = *p_b.last().unwrap();
    // The check's law, Q = Cv s(−p − p_crack), at the line pressure the step ended with.
    let d = -p - crack;
    let r = d / p_tr;
    let law = cv * d / p_tr.sqrt() * (1.25 - 0.25 * r * r);
    let demand = -v * Rig::new("").area_b();
    let o = h.oil;
    println!(
        "overrun with make-up: v {v:.3} m/s at x {x:.2} m, rod line {:.1}..{:.1} kPa, check {q:.3e} m³/s (law {law:.3e}) + valve {fed:.3e} of {demand:.3e} drawn; {} cavitating steps, {} made up after the step, oil residual {:.1e} m³",
        p_b.iter().cloned().fold(f64::INFINITY, f64::min) / 1e3,
        p_b.iter().cloned().fold(f64::NEG_INFINITY, f64::max) / 1e3,
        h.warnings.cavitating_steps,
        h.warnings.make_up_steps,
        o.residual(),
    );
    assert!(v < -0.2, "the load is lowered: {v}");
    assert_eq!(h.warnings.cavitating_steps, 0);
    assert_eq!(o.cavitation, 0.0);
    assert!(
        h.warnings.make_up_steps >= 1,
        "the release is made up after the step"
    );
    for &p in &p_b {
        assert!(p < -crack && p > -crack - 2e4, "rod line at {p} Pa");
    }
    assert!(
        (q - law).abs() < 0.02 * law,
        "check flow {q} vs its law {law}"
    );
    assert!(
        (q + fed - demand).abs() < 1e-3 * demand,
        "make-up {q} + feed {fed} of {demand}"
    );
    assert!(o.residual().abs() < 1e-12, "oil ledger {}", o.residual());
}

#[test]
fn overrun_rod_line_without_a_make_up_check_cavitates() {
    let (_, data, p_b) = lower_overrunning_load(false);
    let h = &data.hydraulics;
    println!(
        "overrun without make-up: {} cavitating steps, vapour {:.3} L, rod line at {:.1} kPa",
        h.warnings.cavitating_steps,
        h.oil.cavitation * 1e3,
        p_b.last().unwrap() / 1e3
    );
    assert!(h.warnings.cavitating_steps > 1000);
    assert!(h.oil.cavitation > 0.0);
    assert_eq!(*p_b.last().unwrap(), -1e5);
    assert!(h.oil.residual().abs() < 1e-12);
}

#[test]
fn stiff_circuit_at_1_6_gpa_with_0_2_l_hoses_survives_60_s_of_valve_reversals_without_growth() {
    let circuit = r#"
    <fluid bulk_modulus="1.6e9"/>
    <tank name="tank"/>
    <pump name="pump" displacement="5e-6" speed="150"/>
    <hose name="supply" volume="2e-4"/>
    <relief name="relief" setting="16e6" rated_flow="1e-3" override="5e5"/>
    <valve name="v" channel="0" tau="0.01" cv="1e-6"/>
    <hose name="line_a" volume="2e-4"/>
    <hose name="line_b" volume="2e-4"/>
    <connect from="pump.in" to="tank"/>
    <connect from="pump.out" to="supply"/>
    <connect from="relief.in" to="supply"/>
    <connect from="relief.out" to="tank"/>
    <connect from="v.P" to="supply"/>
    <connect from="v.T" to="tank"/>
    <connect from="v.A" to="line_a"/>
    <connect from="cyl.A" to="line_a"/>
    <connect from="v.B" to="line_b"/>
    <connect from="cyl.B" to="line_b"/>"#;
    let mut rig = Rig::new(circuit);
    // A light mass on a small cylinder: the oil spring is near 1000 rad/s, ω h ≈ 1.
    rig.mass = 10.0;
    rig.piston_diameter = 0.04;
    rig.rod_diameter = 0.022;
    rig.stroke_max = 0.3;
    rig.x0 = 0.15;
    rig.cylinder_attrs = r#"end_stiffness="8.2e7" end_damping="3e5" efficiency="0.95""#.into();
    let model = rig.model();
    let (aa, ab) = (rig.area_a(), rig.area_b());
    let (va, vb) = model.hydraulics.cylinders[0].params.chamber_volumes(rig.x0);
    let omega = (1.6e9 * (aa * aa / (2e-4 + va) + ab * ab / (2e-4 + vb)) / rig.mass).sqrt();
    let mut data = Data::new(&model);
    let line_a = model.hydraulics.net("line_a").unwrap();
    // Reversal every second: each half cycle runs the piston into an end damper and the
    // pump over the relief. Per 2 s cycle: the largest pressure and speed seen, and whether
    // both end dampers were hit.
    let period = 2.0;
    let cycles = 30;
    let mut peaks: Vec<(f64, f64, bool, bool)> = vec![(0.0, 0.0, false, false); cycles];
    let stroke_max = rig.stroke_max;
    let reverse = |t: f64| {
        spool(if (t % period) < period / 2.0 {
            1.0
        } else {
            -1.0
        })
    };
    run(&model, &mut data, 60.0, reverse, |m, d| {
        let cycle = (((d.time - 1e-9) / period) as usize).min(cycles - 1);
        let p = d.hydraulics.pressure[line_a];
        let (x, v) = slide(m, d);
        for y in d.hydraulics.pressure.iter().chain(&d.hydraulics.force) {
            assert!(
                y.is_finite() && x.is_finite() && v.is_finite(),
                "t = {}",
                d.time
            );
        }
        let e = &mut peaks[cycle];
        e.0 = e.0.max(p.abs());
        e.1 = e.1.max(v.abs());
        e.2 |= x > stroke_max;
        e.3 |= x < 0.0;
    });
    let fold = |r: &[(f64, f64, bool, bool)]| {
        r.iter()
            .fold((0.0f64, 0.0f64), |a, b| (a.0.max(b.0), a.1.max(b.1)))
    };
    let early = fold(&peaks[1..6]);
    let late = fold(&peaks[25..30]);
    println!(
        "stiff circuit: ω = {omega:.0} rad/s (ω h = {:.2}); peaks in cycles 1-5: {:.4e} Pa, {:.4} m/s; cycles 25-29: {:.4e} Pa, {:.4} m/s",
        omega * model.timestep,
        early.0,
        early.1,
        late.0,
        late.1
    );
    assert!(
        omega * model.timestep > 0.9,
        "the test is meant to be stiff"
    );
    assert!(
        peaks[1..].iter().all(|c| c.2 && c.3),
        "every cycle hits both end dampers"
    );
    assert!(late.0 <= 1.01 * early.0 && late.1 <= 1.01 * early.1);
    // And the motion stays physical: no pressure past the relief's full-flow pressure,
    // no speed beyond a few times what the pump flow can drive (with the coupling made
    // explicit this rig reaches ~240 MPa and ~100 m/s).
    assert!(early.0 < 1.1 * 16.5e6, "pressure {}", early.0);
    assert!(early.1 < 3.0, "speed {}", early.1);
    assert_eq!(data.hydraulics.warnings.active_set_not_converged, 0);
}

#[test]
fn fuel_rate_at_constant_load_and_speed_matches_the_bsfc_map_within_1_percent() {
    let speeds = [100.0, 150.0, 200.0, 250.0];
    let torques = [0.0, 200.0, 400.0, 600.0, 800.0];
    let bsfc = [
        [600.0, 300.0, 250.0, 240.0, 245.0],
        [580.0, 280.0, 230.0, 215.0, 220.0],
        [620.0, 295.0, 235.0, 210.0, 212.0],
        [680.0, 320.0, 250.0, 225.0, 228.0],
    ];
    let map: Vec<String> = bsfc.iter().flatten().map(|x| x.to_string()).collect();
    let circuit = format!(
        r#"
    <engine name="diesel" inertia="2" idle_speed="100" rated_speed="220" max_torque="900"
            governor_gain="200" governor_integral_gain="2000" fuel_density="832">
      <fuel_map speeds="{}" torques="{}" bsfc_g_per_kwh="{}"/>
    </engine>
    <tank name="tank"/>
    <pump name="pump" displacement="1.5e-5" efficiency="0.9"/>
    <hose name="supply" volume="1e-3"/>
    <relief name="relief" setting="25e6" rated_flow="5e-3" override="5e5"/>
    <connect from="pump.shaft" to="diesel"/>
    <connect from="pump.in" to="tank"/>
    <connect from="pump.out" to="supply"/>
    <connect from="relief.in" to="supply"/>
    <connect from="relief.out" to="tank"/>
    <hose name="line_a" volume="5e-4"/>
    <hose name="line_b" volume="5e-4"/>
    <connect from="cyl.A" to="line_a"/>
    <connect from="cyl.B" to="line_b"/>"#,
        speeds.map(|x| x.to_string()).join(" "),
        torques.map(|x| x.to_string()).join(" "),
        map.join(" ")
    );
    let rig = Rig::new(&circuit);
    let model = rig.model();
    let mut data = Data::new(&model);
    let throttle = 0.8;
    let mut cmd = spool(0.0);
    cmd.throttle = throttle;
    run(&model, &mut data, 5.0, |_| cmd, |_, _| {});
    let litres0 = data.hydraulics.engine.fuel_used_l;
    let mut integral = 0.0;
    run(
        &model,
        &mut data,
        2.0,
        |_| cmd,
        |m, d| {
            integral += m.timestep * d.hydraulics.engine.fuel_rate_l_per_h / 3600.0;
        },
    );
    let e = data.hydraulics.engine;
    let w_ref = 100.0 + throttle * 120.0;
    assert!(
        (e.speed - w_ref).abs() < 1e-3 * w_ref,
        "speed {} vs {w_ref}",
        e.speed
    );
    // The load: the pump's torque at the relief pressure.
    let dp = data.hydraulics.pressure[model.hydraulics.net("supply").unwrap()];
    let load = 1.5e-5 * dp / 0.9;
    assert!(
        (e.torque - load).abs() < 1e-3 * load,
        "torque {} vs {load}",
        e.torque
    );
    // The map by hand, bilinear.
    let (w, t) = (e.speed, e.torque);
    let i = speeds
        .iter()
        .rposition(|&s| s <= w)
        .unwrap()
        .min(speeds.len() - 2);
    let j = torques
        .iter()
        .rposition(|&s| s <= t)
        .unwrap()
        .min(torques.len() - 2);
    let fx = (w - speeds[i]) / (speeds[i + 1] - speeds[i]);
    let fy = (t - torques[j]) / (torques[j + 1] - torques[j]);
    let g = bsfc[i][j] * (1.0 - fx) * (1.0 - fy)
        + bsfc[i + 1][j] * fx * (1.0 - fy)
        + bsfc[i][j + 1] * (1.0 - fx) * fy
        + bsfc[i + 1][j + 1] * fx * fy;
    // g/kWh × kW = g/h; / (g/L) = L/h.
    let expected = g * (t * w / 1000.0) / 832.0;
    let err = (e.fuel_rate_l_per_h - expected).abs() / expected;
    println!(
        "fuel: {w:.2} rad/s, {t:.1} N·m, map {g:.2} g/kWh: {expected:.4} L/h expected, {:.4} L/h simulated ({err:.2e})",
        e.fuel_rate_l_per_h
    );
    assert!(err < 0.01);
    let used = e.fuel_used_l - litres0;
    assert!(
        (used - integral).abs() < 1e-9 * used.max(1.0),
        "{used} vs {integral}"
    );
    assert!((used - expected * 2.0 / 3600.0).abs() < 0.01 * used);
}
