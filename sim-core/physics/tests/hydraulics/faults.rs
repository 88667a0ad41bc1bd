//! Run-time malfunctions (issue 21 item 2) on the hydraulic excavator of
//! `benches/models/excavator_hydraulic`: one test per kind with its physical effect checked
//! against a hand calculation (the orifice law, continuity of the cylinder flow, the pump's
//! `Q = ε D ω`, the relief's `Q = G (Δp − p_set)`, the engine's full-load curve), and its
//! clearing.
//!
//! The laws are the model's own published ones: eq. (19) of the harvester paper (orifice
//! `Q = Cv √Δp`, Cv of a hole `Cd A √(2/ρ)` with Cd ≈ 0.61 for a sharp-edged orifice,
//! Merritt, *Hydraulic Control Systems*, 1967, §3.3), the cylinder continuity `Q = A ẋ`
//! (excavator paper eq. 11) and the pump flow `Q = ε D ω` (harvester paper eq. 22).

use sim_physics::hydraulics::Malfunction;
use sim_physics::model::Model;
use sim_physics::sim::{Command, Data, step};

const PATH: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../benches/models/excavator_hydraulic"
);

fn excavator() -> Model {
    match Model::load(PATH) {
        Ok(m) => m,
        Err(e) => panic!("{e}"),
    }
}

fn lever(boom: f64, bucket: f64) -> Command {
    let mut c = Command {
        throttle: 0.9,
        ..Command::default()
    };
    c.channels[1] = boom;
    c.channels[3] = bucket;
    c
}

/// Steps for `seconds` under `cmd`, calling `each` after every step.
fn run(model: &Model, data: &mut Data, seconds: f64, cmd: Command, mut each: impl FnMut(&Data)) {
    let n = (seconds / model.timestep).round() as usize;
    for _ in 0..n {
        step(model, data, &cmd);
        assert!(data.fault.is_none(), "{:?}", data.fault_message(model));
        each(data);
    }
}

/// Settled at neutral: 2 s with the engine at 90 % throttle and the boom held by its oil.
fn settled(model: &Model) -> Data {
    let mut data = Data::new(model);
    run(model, &mut data, 2.0, lever(0.0, 0.0), |_| {});
    data
}

#[test]
fn hose_burst_on_the_boom_piston_line_sinks_the_boom_by_the_orifice_flow() {
    let model = excavator();
    let c = &model.hydraulics;
    let net = c.net("boom_a").expect("boom_a");
    let tank = c.net("tank").expect("tank");
    let boom = c.cylinder("boom_cyl_left").expect("boom cylinder");
    let (a_piston, a_rod) = c.actuator_areas(boom);
    let mut data = settled(&model);
    let held = data.hydraulics.stroke[boom];
    run(&model, &mut data, 1.0, lever(0.0, 0.0), |_| {});
    let drift = data.hydraulics.stroke[boom] - held;
    assert!(
        drift.abs() < 1e-4,
        "the healthy boom holds: drift {drift} m in 1 s"
    );

    // A 3 mm hole: Cv = Cd A √(2/ρ) = 0.61 · 7.07e-6 m² · √(2/870 kg/m³) = 2.07e-7.
    let cv = 0.61 * std::f64::consts::PI * 0.0015f64.powi(2) * (2.0f64 / 870.0).sqrt();
    assert!((cv - 2.07e-7).abs() < 0.01e-7, "{cv}");
    data.hydraulics
        .faults
        .inject(c, Malfunction::HoseBurst { net, cv })
        .expect("burst");
    let start = data.hydraulics.stroke[boom];
    let mut worst_law = 0.0f64;
    let mut samples = Vec::new();
    run(&model, &mut data, 1.0, lever(0.0, 0.0), |d| {
        let q = d.hydraulics.faults.burst_flow[net];
        let dp = d.hydraulics.pressure[net] - d.hydraulics.pressure[tank];
        if dp > 1e6 {
            worst_law = worst_law.max((q / (cv * dp.sqrt()) - 1.0).abs());
        }
        samples.push((q, d.hydraulics.stroke_rate[boom], dp));
    });
    let sunk = start - data.hydraulics.stroke[boom];
    // Over the last half second: the two piston chambers give up what the burst takes.
    let tail = &samples[samples.len() / 2..];
    let q_mean = tail.iter().map(|s| s.0).sum::<f64>() / tail.len() as f64;
    let v_mean = tail.iter().map(|s| s.1).sum::<f64>() / tail.len() as f64;
    let dp_mean = tail.iter().map(|s| s.2).sum::<f64>() / tail.len() as f64;
    let continuity = -2.0 * a_piston * v_mean / q_mean;
    println!(
        "burst cv {cv:.3e}: boom line {:.2} MPa, leak {:.3} L/min (Cv √Δp {:.3} L/min, worst {:.2} %), \
         sink {:.1} mm/s, 2 A ẋ / Q = {continuity:.4}, sunk {:.1} mm in 1 s (rod area {a_rod:.5})",
        dp_mean * 1e-6,
        q_mean * 6e4,
        cv * dp_mean.sqrt() * 6e4,
        worst_law * 100.0,
        -v_mean * 1e3,
        sunk * 1e3
    );
    assert!(sunk > 5e-3, "the boom sinks after the burst: {sunk} m");
    assert!(
        worst_law < 0.03,
        "leak flow off the orifice law by {:.2} %",
        worst_law * 100.0
    );
    assert!(
        (continuity - 1.0).abs() < 0.05,
        "the chambers' flow 2 A ẋ is {continuity} of the leak"
    );
    assert!(
        data.hydraulics.oil.residual().abs() < 1e-3 * data.hydraulics.oil.returned.abs().max(1e-6)
    );

    // Cleared: no leak, and the boom holds again.
    data.hydraulics
        .faults
        .clear(Malfunction::HoseBurst { net, cv: 0.0 })
        .expect("clear");
    run(&model, &mut data, 0.5, lever(0.0, 0.0), |_| {});
    let held = data.hydraulics.stroke[boom];
    run(&model, &mut data, 1.0, lever(0.0, 0.0), |d| {
        assert_eq!(d.hydraulics.faults.burst_flow[net], 0.0)
    });
    let drift = data.hydraulics.stroke[boom] - held;
    assert!(
        drift.abs() < 2e-4,
        "cleared, the boom holds: drift {drift} m in 1 s"
    );
}

#[test]
fn stuck_boom_spool_keeps_the_boom_moving_after_the_lever_returns_to_neutral() {
    let model = excavator();
    let c = &model.hydraulics;
    let valve = c.valve("valve_boom").expect("valve");
    let boom = c.cylinder("boom_cyl_left").expect("boom cylinder");
    let (a_piston, _) = c.actuator_areas(boom);
    let pa = c.link("valve_boom.PA").expect("PA edge");
    // Healthy: lever up 1 s, then neutral; the boom stops.
    let mut healthy = settled(&model);
    run(&model, &mut healthy, 1.0, lever(1.0, 0.0), |_| {});
    run(&model, &mut healthy, 0.5, lever(0.0, 0.0), |_| {});
    let v_healthy = healthy.hydraulics.stroke_rate[boom];

    let mut data = settled(&model);
    run(&model, &mut data, 1.0, lever(1.0, 0.0), |_| {});
    let v_lever = data.hydraulics.stroke_rate[boom];
    let u = data.hydraulics.spool[valve];
    data.hydraulics
        .faults
        .inject(c, Malfunction::SpoolStuck { valve })
        .expect("stuck");
    let mut tail = Vec::new();
    run(&model, &mut data, 0.5, lever(0.0, 0.0), |d| {
        tail.push((d.hydraulics.stroke_rate[boom], d.hydraulics.link_flow[pa]))
    });
    let v_stuck = data.hydraulics.stroke_rate[boom];
    let q = tail[tail.len() - 1].1;
    // Continuity: the meter-in flow fills the two piston chambers.
    let continuity = 2.0 * a_piston * v_stuck / q;
    println!(
        "stuck spool at U = {u:.3}: boom {:.1} mm/s with the lever up, {:.1} mm/s 0.5 s after neutral \
         (healthy {:.2} mm/s); meter-in {:.1} L/min, 2 A ẋ / Q = {continuity:.4}",
        v_lever * 1e3,
        v_stuck * 1e3,
        v_healthy * 1e3,
        q * 6e4
    );
    assert!(u > 0.95, "spool open before the fault: {u}");
    assert_eq!(data.hydraulics.spool[valve], u, "the spool stays put");
    assert!(v_healthy.abs() < 1e-3, "healthy boom stops: {v_healthy}");
    assert!(
        v_stuck > 0.8 * v_lever,
        "stuck: the boom keeps rising ({v_stuck} vs {v_lever} m/s)"
    );
    assert!((continuity - 1.0).abs() < 0.05, "{continuity}");
    data.hydraulics
        .faults
        .clear(Malfunction::SpoolStuck { valve })
        .expect("clear");
    run(&model, &mut data, 0.5, lever(0.0, 0.0), |_| {});
    assert!(data.hydraulics.spool[valve].abs() < 1e-3);
    assert!(data.hydraulics.stroke_rate[boom].abs() < 1e-3);
}

#[test]
fn pump_losing_half_its_displacement_halves_the_boom_speed_it_can_feed() {
    let model = excavator();
    let c = &model.hydraulics;
    let boom = c.cylinder("boom_cyl_left").expect("boom cylinder");
    let (a_piston, _) = c.actuator_areas(boom);
    let pump = c.pump("pump").expect("pump");
    let d = c.pumps[pump].params.displacement;
    let mut data = settled(&model);
    data.hydraulics
        .faults
        .inject(c, Malfunction::PumpDisplacement { pump, factor: 0.5 })
        .expect("pump");
    run(&model, &mut data, 1.5, lever(1.0, 0.0), |_| {});
    let w = data.hydraulics.engine.speed;
    let q = data.hydraulics.pump_flow[pump];
    let v = data.hydraulics.stroke_rate[boom];
    // Saturated pump: Q = 0.5 D ω (harvester eq. 22), all of it to the two boom cylinders.
    let q_hand = 0.5 * d * w;
    let v_hand = q_hand / (2.0 * a_piston);
    println!(
        "pump at 0.5 D: {:.1} L/min at {:.1} rad/s (0.5 D ω = {:.1} L/min), boom {:.1} mm/s (hand {:.1} mm/s), ε {:.3}",
        q * 6e4,
        w,
        q_hand * 6e4,
        v * 1e3,
        v_hand * 1e3,
        data.hydraulics.pump_displacement[pump]
    );
    assert!((q / q_hand - 1.0).abs() < 0.01, "pump flow {q} vs {q_hand}");
    assert!(
        (v / v_hand - 1.0).abs() < 0.05,
        "boom speed {v} vs {v_hand}"
    );
    data.hydraulics
        .faults
        .clear(Malfunction::PumpDisplacement { pump, factor: 0.0 })
        .expect("clear");
    run(&model, &mut data, 0.5, lever(1.0, 0.0), |_| {});
    let v_healthy = data.hydraulics.stroke_rate[boom];
    println!("cleared: boom {:.1} mm/s", v_healthy * 1e3);
    assert!(
        v_healthy > 1.3 * v,
        "cleared, the boom is faster: {v_healthy} vs {v}"
    );
}

#[test]
fn relief_set_at_half_caps_the_supply_at_half_its_setting() {
    let model = excavator();
    let c = &model.hydraulics;
    let link = c.link("relief").expect("relief");
    let supply = c.net("supply").expect("supply");
    let sim_physics::hydraulics::LinkLaw::Relief(r) = c.links[link].law else {
        panic!("not a relief")
    };
    // Healthy: the bucket curled into its stop takes the LS pump to its 30 MPa cut-off.
    let mut data = settled(&model);
    let mut p_healthy = 0.0f64;
    run(&model, &mut data, 3.0, lever(0.0, 1.0), |d| {
        p_healthy = p_healthy.max(d.hydraulics.pressure[supply])
    });
    let mut data = settled(&model);
    data.hydraulics
        .faults
        .inject(c, Malfunction::ReliefSetting { link, factor: 0.5 })
        .expect("relief");
    let mut p_max = 0.0f64;
    let mut worst = 0.0f64;
    run(&model, &mut data, 3.0, lever(0.0, 1.0), |d| {
        let p = d.hydraulics.pressure[supply];
        p_max = p_max.max(p);
        let q = d.hydraulics.link_flow[link];
        if q > 1e-4 {
            // Q = G (Δp − 0.5 p_set).
            worst = worst.max((q / (r.gain() * (p - 0.5 * r.setting)) - 1.0).abs());
        }
    });
    let q = data.hydraulics.link_flow[link];
    println!(
        "relief at 0.5 × {:.0} MPa: supply max {:.2} MPa (healthy {:.2} MPa), relief flow {:.1} L/min, law off by {:.2} %",
        r.setting * 1e-6,
        p_max * 1e-6,
        p_healthy * 1e-6,
        q * 6e4,
        worst * 100.0
    );
    assert!(p_healthy > 28e6, "healthy stall pressure {p_healthy}");
    assert!(q > 1e-4, "the relief passes the pump flow: {q}");
    // The override above 16 MPa is at most the pump's flow over G: 4.9e-3 / 5e-9 = 0.98 MPa.
    assert!(p_max < 0.5 * r.setting + 1.0e6, "{p_max}");
    assert!(worst < 0.01, "relief law off by {worst}");
    data.hydraulics
        .faults
        .clear(Malfunction::ReliefSetting { link, factor: 0.0 })
        .expect("clear");
    run(&model, &mut data, 1.0, lever(0.0, 1.0), |_| {});
    assert!(data.hydraulics.link_flow[link].abs() < 1e-6);
    assert!(data.hydraulics.pressure[supply] > 28e6);
}

#[test]
fn engine_derate_caps_the_brake_torque_at_the_fraction_of_the_full_load_curve() {
    let model = excavator();
    let c = &model.hydraulics;
    let e = c.engine.as_ref().expect("engine");
    let pump = c.pump("pump").expect("pump");
    let mut boom_and_bucket = lever(1.0, 1.0);
    boom_and_bucket.throttle = 1.0;
    let pump_power = |d: &Data| {
        let p = &c.pumps[pump];
        d.hydraulics.pump_flow[pump]
            * (d.hydraulics.pressure[p.outlet] - d.hydraulics.pressure[p.inlet])
    };
    let mut healthy = settled(&model);
    let mut p_healthy = 0.0f64;
    run(&model, &mut healthy, 3.0, boom_and_bucket, |d| {
        p_healthy = p_healthy.max(pump_power(d))
    });
    let factor = 0.25;
    let mut data = settled(&model);
    data.hydraulics
        .faults
        .inject(c, Malfunction::EngineDerate { factor })
        .expect("derate");
    let mut p_max = 0.0f64;
    let mut over = 0.0f64;
    let w_start = data.hydraulics.engine.speed;
    let mut w_start_step = w_start;
    let mut energy = 0.0;
    let h = model.timestep;
    run(&model, &mut data, 3.0, boom_and_bucket, |d| {
        p_max = p_max.max(pump_power(d));
        energy += h * pump_power(d);
        // Brake torque ≤ factor · T_max(ω at the step's start) (no turbo model here).
        let cap = factor * e.params.max_torque.at(w_start_step).max(0.0);
        over = over.max(d.hydraulics.engine.torque - cap);
        w_start_step = d.hydraulics.engine.speed;
    });
    // The most the derated engine can give: 0.25 · max(T ω) over the curve = 0.25 · 590 N·m ·
    // 209 rad/s = 30.8 kW (the torque curve of the model, at rated speed).
    let p_cap = factor * 590.0 * 209.0;
    // Energy: the pumps get at most the derated engine's work plus what the flywheel gives
    // up as it lugs down, ½ J (ω0² − ω²).
    let w_end = data.hydraulics.engine.speed;
    let flywheel = 0.5 * e.params.inertia * (w_start * w_start - w_end * w_end);
    let bound = 3.0 * p_cap + flywheel;
    println!(
        "derate {factor}: pump power peak {:.1} kW, mean {:.1} kW over 3 s (healthy peak {:.1} kW; cap {:.1} kW;          energy {:.1} kJ ≤ cap·t + flywheel {:.1} kJ), engine {w_start:.0} -> {w_end:.0} rad/s, torque over the cap by {over:.2e} N·m",
        p_max * 1e-3,
        energy / 3.0 * 1e-3,
        p_healthy * 1e-3,
        p_cap * 1e-3,
        energy * 1e-3,
        bound * 1e-3,
    );
    assert!(
        over <= 1e-9,
        "brake torque above the derated curve by {over} N·m"
    );
    assert!(p_healthy > 2.0 * p_cap, "healthy power {p_healthy} W");
    assert!(energy <= bound, "pump energy {energy} J above {bound} J");
    assert!(energy / 3.0 < p_cap, "mean pump power {} W", energy / 3.0);
    data.hydraulics
        .faults
        .clear(Malfunction::EngineDerate { factor: 0.0 })
        .expect("clear");
    run(&model, &mut data, 3.0, lever(0.0, 0.0), |_| {});
    let w = data.hydraulics.engine.speed;
    assert!(
        (w - e.params.reference_speed(0.9)).abs() < 5.0,
        "cleared: {w} rad/s"
    );
}

#[test]
fn engine_stall_runs_the_engine_down_without_fuel_and_it_restarts_when_cleared() {
    let model = excavator();
    let c = &model.hydraulics;
    let e = c.engine.as_ref().expect("engine");
    let pump = c.pump("pump").expect("pump");
    let mut data = settled(&model);
    let w0 = data.hydraulics.engine.speed;
    data.hydraulics
        .faults
        .inject(c, Malfunction::EngineStall)
        .expect("stall");
    // First step: no combustion torque, so J ω̇ = −(load + friction + accessories), the
    // engine's own law with the indicated torque 0 (hand: ω1 = (J/h ω0 − rest)/(J/h + b)).
    let s0 = data.hydraulics.engine;
    run(&model, &mut data, model.timestep, lever(0.0, 0.0), |_| {});
    let p = &e.params;
    let jh = p.inertia / model.timestep;
    let rest = data.hydraulics.engine.load_torque + p.accessory_torque(w0) + p.friction_torque(w0);
    let w1 = (jh * s0.speed - rest) / (jh + p.damping);
    assert!((data.hydraulics.engine.speed - w1).abs() < 1e-9 * w1.abs().max(1.0));
    // Under the boom's load the pump's torque stops it (this engine model has no friction).
    run(&model, &mut data, 3.0, lever(1.0, 0.0), |d| {
        assert_eq!(d.hydraulics.engine.fuel_rate_kg_per_s, 0.0)
    });
    println!(
        "stall from {w0:.1} rad/s: {:.2} rad/s after 3 s, pump {:.3} L/min",
        data.hydraulics.engine.speed,
        data.hydraulics.pump_flow[pump] * 6e4
    );
    assert!(data.hydraulics.engine.speed < 0.05 * w0);
    assert!(data.hydraulics.pump_flow[pump].abs() < 0.05 * c.pumps[pump].params.displacement * w0);
    data.hydraulics
        .faults
        .clear(Malfunction::EngineStall)
        .expect("clear");
    run(&model, &mut data, 3.0, lever(0.0, 0.0), |_| {});
    let w = data.hydraulics.engine.speed;
    assert!(
        (w - p.reference_speed(0.9)).abs() < 5.0,
        "restarted: {w} rad/s"
    );
    run(&model, &mut data, 0.5, lever(1.0, 0.0), |_| {});
    assert!(
        data.hydraulics.engine.fuel_rate_kg_per_s > 0.0,
        "burns fuel again"
    );
}

#[test]
fn malfunctions_refuse_bad_targets_and_values_and_clear_on_reset() {
    use sim_physics::hydraulics::MalfunctionError;
    let model = excavator();
    let c = &model.hydraulics;
    let mut data = Data::new(&model);
    let f = &mut data.hydraulics.faults;
    let tank = c.net("tank").expect("tank");
    assert_eq!(
        f.inject(
            c,
            Malfunction::HoseBurst {
                net: tank,
                cv: 1e-7
            }
        ),
        Err(MalfunctionError::NoSuchTarget),
        "a tank cannot burst"
    );
    assert_eq!(
        f.inject(
            c,
            Malfunction::HoseBurst {
                net: 0,
                cv: f64::NAN
            }
        ),
        Err(MalfunctionError::BadValue)
    );
    let not_relief = c.link("valve_boom.PA").expect("edge");
    assert_eq!(
        f.inject(
            c,
            Malfunction::ReliefSetting {
                link: not_relief,
                factor: 0.5
            }
        ),
        Err(MalfunctionError::NoSuchTarget)
    );
    assert_eq!(
        f.inject(
            c,
            Malfunction::PumpDisplacement {
                pump: 0,
                factor: 1.5
            }
        ),
        Err(MalfunctionError::BadValue)
    );
    assert_eq!(
        f.inject(c, Malfunction::SpoolStuck { valve: 99 }),
        Err(MalfunctionError::NoSuchTarget)
    );
    assert!(!f.any());
    f.inject(c, Malfunction::EngineStall).expect("stall");
    f.inject(c, Malfunction::SpoolStuck { valve: 1 })
        .expect("stuck");
    assert!(f.any());
    data.reset(&model);
    assert!(
        !data.hydraulics.faults.any(),
        "reset clears the malfunctions"
    );
}
