//! The solver `step` performs no heap allocation after `Data::new`: a counting global
//! allocator watches 10 000 steps of the default excavator with every servo moving, the loop
//! projections active, a joint limit engaged and bad command values being rejected.

use sim_physics::model::Model;
use sim_physics::sim::{Command, Data, step};
use sim_testkit::alloc::watched;

#[test]
fn step_allocates_nothing_over_10000_steps_of_the_excavator() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/excavator");
    let model = Model::load(path).expect("default excavator loads");
    let mut data = Data::new(&model);
    // The counter works: an allocation under watch is seen.
    let (_, seen) = watched(|| std::hint::black_box(vec![1u8; 16]));
    assert!(seen >= 1, "the counting allocator does not count");

    let ((), allocations) = watched(|| {
        let mut cmd = Command::default();
        for i in 0..10_000 {
            let t = i as f64 * model.timestep;
            cmd.channels[0] = (0.7 * t).sin();
            cmd.channels[1] = (0.5 * t).sin();
            cmd.channels[2] = (0.9 * t).cos();
            // Drives the bucket into its stop and back.
            cmd.channels[3] = if (t % 4.0) < 2.0 { 1.0 } else { -1.0 };
            cmd.channels[5] = if i % 100 == 0 { f64::NAN } else { 3.0 };
            step(&model, &mut data, &cmd);
        }
    });
    assert!(data.fault.is_none(), "{:?}", data.fault_message(&model));
    assert!(data.warnings.command_nonfinite >= 100 && data.warnings.command_clamped > 0);
    assert_eq!(allocations, 0, "step allocated {allocations} times");
}

#[test]
fn step_allocates_nothing_over_10000_steps_of_the_hydraulic_excavator() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../benches/models/excavator_hydraulic"
    );
    let model = Model::load(path).expect("hydraulic excavator loads");
    let mut data = Data::new(&model);
    let ((), allocations) = watched(|| {
        let mut cmd = Command::default();
        for i in 0..10_000 {
            let t = i as f64 * model.timestep;
            cmd.throttle = 0.6 + 0.3 * (0.2 * t).sin();
            cmd.channels[0] = (0.7 * t).sin();
            cmd.channels[1] = (0.5 * t).sin();
            cmd.channels[2] = (0.9 * t).cos();
            // Drives the bucket cylinder into its end damper and back.
            cmd.channels[3] = if (t % 4.0) < 2.0 { 1.0 } else { -1.0 };
            cmd.channels[5] = if i % 100 == 0 { f64::NAN } else { 3.0 };
            step(&model, &mut data, &cmd);
        }
    });
    assert!(data.fault.is_none(), "{:?}", data.fault_message(&model));
    assert!(data.hydraulics.oil.pumped > 0.0 && data.hydraulics.engine.fuel_used_l > 0.0);
    assert_eq!(allocations, 0, "step allocated {allocations} times");
}

#[test]
fn step_allocates_nothing_over_20000_steps_of_the_harvester_gripping_its_log() {
    use sim_session::operator::Operator;
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/harvester");
    let model = Model::load(path).expect("harvester loads");
    let mut data = Data::new(&model);
    let mut op = Operator::for_model(&model).expect("crane cycle");
    // Commands prepared outside the watch would hide nothing: the operator allocates
    // nothing either, so the whole loop is watched (tires, grip and log contact, the
    // crane hydraulics, two closed loops and the grip link).
    let ((), allocations) = watched(|| {
        for _ in 0..20_000 {
            let c = op.command(data.q(), data.time);
            step(&model, &mut data, &c);
        }
    });
    assert!(data.fault.is_none(), "{:?}", data.fault_message(&model));
    // 20 s in, the log hangs in the closed grip: the grip-log pairs carry it.
    let gripping: f64 = model
        .contact
        .pairs
        .iter()
        .zip(&data.contact.response)
        .filter(|(p, _)| p.name.starts_with("grip-log"))
        .map(|(_, r)| r.normal)
        .sum();
    assert!(gripping > 1000.0, "grip force {gripping} N at 20 s");
    assert_eq!(allocations, 0, "step allocated {allocations} times");
}
