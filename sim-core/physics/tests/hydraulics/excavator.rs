//! The hydraulic excavator of `benches/models/excavator_hydraulic`: the oil balance over a
//! 30 s work cycle, each function moving the commanded way, the oil-spring frequencies the
//! mechanism sees, and the arm-cylinder variants' fuel use.

use sim_physics::model::{Loader, Model};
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

/// Each function out and back one after the other, then combined moves; 2 s on, 0.5 s off.
fn cycle(t: f64) -> Command {
    let mut c = Command {
        throttle: 0.9,
        ..Command::default()
    };
    let seg = (t / 2.5) as usize;
    let s = if (t % 2.5) < 2.0 { 1.0 } else { 0.0 };
    match seg % 12 {
        0 => c.channels[1] = s,
        1 => c.channels[2] = s,
        2 => c.channels[3] = s,
        3 => c.channels[0] = s,
        4 => c.channels[1] = -s,
        5 => c.channels[2] = -s,
        6 => c.channels[3] = -s,
        7 => c.channels[0] = -s,
        8 => {
            c.channels[1] = 0.6 * s;
            c.channels[2] = 0.6 * s;
        }
        9 => {
            c.channels[1] = -0.6 * s;
            c.channels[3] = 0.7 * s;
        }
        10 => {
            c.channels[0] = 0.5 * s;
            c.channels[2] = -0.5 * s;
        }
        _ => {}
    }
    c
}

fn run(model: &Model, data: &mut Data, seconds: f64, command: impl Fn(f64) -> Command) {
    let n = (seconds / model.timestep).round() as usize;
    for _ in 0..n {
        let c = command(data.time);
        step(model, data, &c);
        assert!(data.fault.is_none(), "{:?}", data.fault_message(model));
    }
}

#[test]
fn excavator_oil_balance_closes_within_0_1_percent_over_a_30_s_cycle() {
    let model = excavator();
    let c = &model.hydraulics;
    let mut data = Data::new(&model);
    let x0 = data.hydraulics.stroke.clone();
    run(&model, &mut data, 30.0, cycle);
    let o = data.hydraulics.oil;
    let rel = o.residual().abs() / o.pumped;
    println!(
        "30 s cycle: pumped {:.4} L = returned {:.4} + leaked {:.4} + stored {:.4} + displaced {:.4} − cavitation {:.4} L; residual {:.2e} of pumped; {:.1} % of steps cavitating somewhere; internal leakage {:.4} L",
        o.pumped * 1e3,
        o.returned * 1e3,
        o.leaked * 1e3,
        o.stored * 1e3,
        o.displaced * 1e3,
        o.cavitation * 1e3,
        rel,
        100.0 * data.hydraulics.warnings.cavitating_steps as f64 / data.steps as f64,
        o.leaked_internal * 1e3,
    );
    assert!(o.pumped > 0.01, "the cycle pumps oil: {}", o.pumped);
    assert!(
        rel < 1e-3,
        "oil balance off by {rel:.3e} of the pumped volume"
    );
    // The vapour the floor made is a small part, so the balance is the circuit's own.
    assert!(
        o.cavitation < 1e-2 * o.pumped,
        "cavitation {}",
        o.cavitation
    );
    // Displaced oil is the chambers' geometric volume change.
    let geometric: f64 = (0..c.cylinders.len())
        .map(|k| {
            let (aa, ab) = c.actuator_areas(k);
            (aa - ab) * (data.hydraulics.stroke[k] - x0[k])
        })
        .sum();
    assert!(
        (o.displaced - geometric).abs() < 1e-9 + 1e-6 * geometric.abs(),
        "displaced {} vs chamber volume change {geometric}",
        o.displaced
    );
    assert_eq!(data.hydraulics.warnings.active_set_not_converged, 0);
    let solves = data.hydraulics.warnings.pressure_solves as f64 / data.steps as f64;
    println!("  pressure solves per step: {solves:.3}");
}

#[test]
fn excavator_circuit_lookups_name_the_right_elements() {
    let model = excavator();
    let c = &model.hydraulics;
    for name in ["relief", "slew_relief_ab", "makeup_arm_piston"] {
        let e = c
            .element(name)
            .unwrap_or_else(|| panic!("no element {name}"));
        assert_eq!(c.links[e.index].name, name);
        assert_eq!(c.link(name), Some(e.index));
    }
    let boom = c.cylinder("boom_cyl_left").expect("boom cylinder");
    assert_eq!(c.cylinders[boom].name, "boom_cyl_left");
    // Both boom cylinders share their nodes.
    assert_eq!(c.net("boom_cyl_left.A"), c.net("boom_cyl_right.A"));
    assert_eq!(c.net("boom_cyl_left.A"), c.net("boom_a"));
    assert_eq!(c.free, 9);
    let slew = c.motor("slew_motor").expect("slew motor");
    assert_eq!(slew, c.cylinders.len());
}

#[test]
fn excavator_idles_at_ls_standby_and_every_function_moves_the_commanded_way() {
    let model = excavator();
    let c = &model.hydraulics;
    let mut data = Data::new(&model);
    let idle = |_t: f64| Command {
        throttle: 0.5,
        ..Command::default()
    };
    run(&model, &mut data, 1.0, idle);
    let supply = data.hydraulics.pressure_at(c, "supply").unwrap();
    println!("stand-by supply pressure {supply:.0} Pa");
    assert!((supply - 2e6).abs() < 0.05 * 2e6, "stand-by {supply}");
    for (channel, joint) in [
        (0, "slew"),
        (1, "boom_pin"),
        (2, "arm_pin"),
        (3, "bucket_pin"),
    ] {
        let j = &model.bodies[model.joint_body(joint).unwrap()].joint;
        for sign in [1.0, -1.0] {
            let mut d = data.clone();
            let q0 = d.q()[j.q_adr];
            run(&model, &mut d, 0.8, |_| {
                let mut cmd = Command {
                    throttle: 0.9,
                    ..Command::default()
                };
                cmd.channels[channel] = sign;
                cmd
            });
            let dq = d.q()[j.q_adr] - q0;
            println!("channel {channel} at {sign:+}: {joint} moves {dq:+.4} rad in 0.8 s");
            assert!(dq * sign > 0.02, "{joint} moved {dq} for command {sign}");
        }
    }
}

#[test]
fn excavator_oil_springs_stay_below_the_explicit_coupling_limit() {
    // The coupling is implicit, so this is not what keeps the step stable; it says how far
    // from the explicit limit ω h = 2 the excavator-sized masses are, over a 30 s cycle.
    let model = excavator();
    let h = model.timestep;
    let names: Vec<&str> = model
        .hydraulics
        .cylinders
        .iter()
        .map(|c| c.name.as_str())
        .chain(model.hydraulics.motors.iter().map(|m| m.name.as_str()))
        .collect();
    let mut data = Data::new(&model);
    let mut worst = vec![0.0f64; names.len()];
    for _ in 0..30_000 {
        let c = cycle(data.time);
        step(&model, &mut data, &c);
        assert!(data.fault.is_none(), "{:?}", data.fault_message(&model));
        for (a, w) in worst.iter_mut().enumerate() {
            let wh = data.hydraulics.oil_spring_omega_h(a, h);
            assert!(wh.is_finite());
            *w = w.max(wh);
        }
    }
    for (n, w) in names.iter().zip(&worst) {
        println!("{n}: largest ω h over the cycle {w:.3}");
    }
    assert!(worst.iter().all(|&w| w > 0.0 && w < 1.0), "{worst:?}");
}

#[test]
fn arm_cylinder_variants_use_different_fuel_for_the_same_arm_command() {
    let mut used = Vec::new();
    for variant in ["small", "table1", "large"] {
        let model = match Loader::new(PATH).variant("arm_cylinder", variant).load() {
            Ok(m) => m,
            Err(e) => panic!("{e}"),
        };
        let mut data = Data::new(&model);
        run(&model, &mut data, 4.0, |t| {
            let mut c = Command {
                throttle: 0.9,
                ..Command::default()
            };
            c.channels[2] = if t < 2.0 { -1.0 } else { 1.0 };
            c
        });
        let e = data.hydraulics.engine;
        println!(
            "arm cylinder {variant}: {:.4} L of fuel in 4 s of arm in/out",
            e.fuel_used_l
        );
        assert!(e.fuel_used_l > 0.0 && e.fuel_used_l.is_finite());
        used.push(e.fuel_used_l);
    }
    assert!(used[0] != used[1] && used[1] != used[2]);
}
