//! The engine and the pump regulator of the excavator (`models/excavator`): idle fuel,
//! full-load fuel at the rated point, and the pump's torque limiter against the engine's
//! available torque with every section at full demand. References: fuel 2-4 L/h at idle for
//! a 20-t excavator (spec sheets of the class, FACTS.md); the rated point 123 kW at
//! 2000 rpm (the published net rating of the class, e.g. the Komatsu PC210LC-11) and the
//! engine's own BSFC map.

use sim_physics::hydraulics::engine::EngineState;
use sim_physics::model::Model;
use sim_physics::sim::{Command, Data, step};

const PATH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/excavator");

fn excavator() -> Model {
    match Model::load(PATH) {
        Ok(m) => m,
        Err(e) => panic!("{e}"),
    }
}

#[test]
fn idle_fuel_of_the_excavator_is_2_to_4_litres_per_hour() {
    let model = excavator();
    let mut data = Data::new(&model);
    let cmd = Command::default();
    let n = (20.0 / model.timestep) as usize;
    let mut used0 = 0.0;
    for i in 0..n {
        step(&model, &mut data, &cmd);
        assert!(data.fault.is_none(), "{:?}", data.fault_message(&model));
        if i == n / 2 {
            used0 = data.hydraulics.engine.fuel_used_l;
        }
    }
    let e = data.hydraulics.engine;
    let rate = (e.fuel_used_l - used0) / 10.0 * 3600.0;
    println!(
        "idle: {:.1} rad/s, brake {:.1} N·m (friction {:.1}, accessories {:.1}, pumps {:.2}), {rate:.2} L/h",
        e.speed, e.torque, e.friction_torque, e.accessory_torque, e.load_torque
    );
    assert!((2.0..=4.0).contains(&rate), "idle fuel {rate} L/h");
    let idle = model.hydraulics.engine.as_ref().unwrap().params.idle_speed;
    assert!(
        (e.speed - idle).abs() < 0.01 * idle,
        "idle speed {}",
        e.speed
    );
}

#[test]
fn full_load_fuel_at_the_rated_point_is_bsfc_times_rated_power_within_5_percent() {
    let model = excavator();
    let engine = model.hydraulics.engine.as_ref().unwrap();
    let p = &engine.params;
    // The engine alone, throttle 1, loaded by an absorber that takes everything the engine
    // has to give (what a torque-limited pump does at full demand).
    // Spun up unloaded first (from idle the absorber would hold it at idle: at full load
    // the engine has no torque left to accelerate).
    let mut s = engine.initial_state();
    let h = model.timestep;
    for _ in 0..(3.0 / h) as usize {
        engine.advance(&mut s, 1.0, 0.0, h);
    }
    for _ in 0..(10.0 / h) as usize {
        let load = s.available_torque;
        engine.advance(&mut s, 1.0, load, h);
    }
    let power = s.torque * s.speed;
    let rated = p.max_torque.at(p.rated_speed) * p.rated_speed;
    let bsfc = p.bsfc.at(s.speed, s.torque);
    let expected = bsfc * power / 1e3 / p.fuel_density; // L/h
    let err = (s.fuel_rate_l_per_h - expected).abs() / expected;
    println!(
        "full load: {:.1} rad/s, {:.0} N·m, {:.1} kW (rated {:.1} kW), boost {:.3}; {bsfc:.0} g/kWh; {:.2} L/h vs {expected:.2} L/h ({err:.2e})",
        s.speed,
        s.torque,
        power / 1e3,
        rated / 1e3,
        s.boost,
        s.fuel_rate_l_per_h
    );
    assert!(s.boost > 0.99, "the turbo is at full boost: {}", s.boost);
    assert!(
        (power - rated).abs() < 0.05 * rated,
        "power {power} vs rated {rated}"
    );
    assert!((power - 123e3).abs() < 0.05 * 123e3, "the class's 123 kW");
    assert!(err < 0.05);
    // The BSFC times the rated power itself, the reference of the issue.
    let at_rated = p.bsfc.at(p.rated_speed, p.max_torque.at(p.rated_speed)) * rated / 1e3 / 832.0;
    assert!(
        (s.fuel_rate_l_per_h - at_rated).abs() < 0.05 * at_rated,
        "{} vs {at_rated}",
        s.fuel_rate_l_per_h
    );
}

#[test]
fn turbo_lag_limits_the_torque_rise_after_a_load_step() {
    let model = excavator();
    let engine = model.hydraulics.engine.as_ref().unwrap();
    let p = &engine.params;
    let b = p.boost.expect("the excavator's engine has a turbo");
    let h = model.timestep;
    let mut s: EngineState = engine.initial_state();
    for _ in 0..(3.0 / h) as usize {
        engine.advance(&mut s, 1.0, 0.0, h);
    }
    // A load step of the full-load torque: the torque is boost-limited at first and reaches
    // 1 − e⁻¹ of the boosted part in about τ_b.
    let full = p.max_torque.at(s.speed);
    let t0 = s.torque;
    let mut after_tau = 0.0;
    for i in 0..(3.0 * b.time_constant / h) as usize {
        engine.advance(&mut s, 1.0, full, h);
        if i == 0 {
            let first = s.torque;
            println!("load step: brake {t0:.0} -> {first:.0} N·m in the first step");
            assert!(first < (b.base_fraction + 0.15) * full + s.friction_torque);
        }
        if (i + 1) as f64 * h >= b.time_constant && after_tau == 0.0 {
            after_tau = s.torque;
        }
    }
    println!(
        "after τ_b: {after_tau:.0} N·m of {full:.0}; after 3 τ_b {:.0}",
        s.torque
    );
    assert!(after_tau < 0.95 * full && after_tau > b.base_fraction * full);
}

#[test]
fn governor_droop_lowers_the_speed_by_the_droop_at_rated_torque() {
    let model = excavator();
    let engine = model.hydraulics.engine.as_ref().unwrap();
    let p = &engine.params;
    let h = model.timestep;
    let mut s = engine.initial_state();
    // Half the rated torque (well inside the torque curve): ω = ω_set (1 − δ T_b/T_rated).
    let t_rated = p.max_torque.at(p.rated_speed);
    let load = 0.5 * t_rated;
    for _ in 0..(10.0 / h) as usize {
        let pumps = load - s.accessory_torque;
        engine.advance(&mut s, 1.0, pumps, h);
    }
    let expected = p.rated_speed * (1.0 - p.droop * s.torque / t_rated);
    println!(
        "droop: {:.3} rad/s vs {expected:.3} at {:.0} N·m",
        s.speed, s.torque
    );
    assert!((s.speed - expected).abs() < 1e-3 * expected);
    assert!((s.torque - load).abs() < 0.01 * load);
}

#[test]
fn pump_torque_never_exceeds_the_engines_available_torque_with_every_section_at_full_demand() {
    let model = excavator();
    let mut data = Data::new(&model);
    let mut cmd = Command {
        throttle: 1.0,
        ..Command::default()
    };
    let h = model.timestep;
    let (mut worst, mut peak_load, mut min_speed) = (f64::MIN, 0.0f64, f64::MAX);
    let mut limited_steps = 0;
    for i in 0..(8.0 / h) as usize {
        // 1 s to spin up, then all four levers full: in, then out after 3.5 s.
        let t = i as f64 * h;
        let s = if t < 1.0 {
            0.0
        } else if t < 4.5 {
            1.0
        } else {
            -1.0
        };
        for c in 0..4 {
            cmd.channels[c] = s;
        }
        let available = data.hydraulics.engine.available_torque;
        step(&model, &mut data, &cmd);
        assert!(data.fault.is_none(), "{:?}", data.fault_message(&model));
        let e = data.hydraulics.engine;
        worst = worst.max(e.load_torque - available);
        peak_load = peak_load.max(e.load_torque);
        if t > 1.5 {
            min_speed = min_speed.min(e.speed);
        }
        if e.load_torque > 0.98 * available {
            limited_steps += 1;
        }
    }
    println!(
        "all sections full: pump torque peak {peak_load:.0} N·m, worst excess over available {worst:.2} N·m, {limited_steps} steps at the limit, engine speed ≥ {min_speed:.1} rad/s"
    );
    assert!(limited_steps > 0, "the limiter is reached");
    assert!(worst <= 1e-6 * peak_load, "excess {worst} N·m");
    let full = model
        .hydraulics
        .engine
        .as_ref()
        .unwrap()
        .params
        .max_torque
        .at(150.0);
    assert!(
        peak_load <= full,
        "{peak_load} > the torque curve's peak {full}"
    );
    assert!(
        min_speed > 0.8 * 209.0,
        "the engine holds its speed: {min_speed}"
    );
}
