//! Ten trenching cycles of the scripted operator on the default excavator: each pass cuts a
//! fresh face (a lane of its own, a layer deeper once the lanes are cut; see
//! `sim_session::operator::Face`), so the payload per cycle stays steady instead of
//! falling as the path re-sweeps its own hole (issue 15: by the fifth pass the old cycle
//! carried 0-49 kg). Prints the chamber pressures of the crowd and curl cylinders while the
//! bucket is in the cut and the fill factor of each pass.

use sim_physics::model::Loader;
use sim_physics::sim::{Data, step};
use sim_session::operator::Operator;

#[test]
fn ten_cycles_carry_a_steady_payload_each() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/excavator");
    let m = Loader::new(path).load().expect("loads");
    let cyl = |name: &str| {
        m.hydraulics
            .cylinders
            .iter()
            .find(|c| c.name == name)
            .expect(name)
    };
    let (arm, bucket) = (cyl("arm_cyl"), cyl("bucket_cyl"));
    let mut d = Data::new(&m);
    let mut op = Operator::trench(&m).unwrap();
    let mut delivered_at = vec![0.0];
    let mut peak_payload = vec![0.0f64];
    // Peak piston-side pressures while the bucket is in the cut (crowd = arm cylinder's
    // piston side, curl = bucket cylinder's piston side), per cycle.
    let mut crowd = vec![0.0f64];
    let mut curl = vec![0.0f64];
    let mut last = 0;
    let mut timed_out: Vec<(u32, &str)> = Vec::new();
    while op.cycles < 10 && d.time < 250.0 {
        let (before, phase) = (op.timeouts, op.phase().name);
        let c = op.command(d.q(), d.time);
        if op.timeouts > before {
            timed_out.push((op.cycles, phase));
        }
        step(&m, &mut d, &c);
        assert!(d.fault.is_none(), "{:?}", d.fault_message(&m));
        let s = d.contact.soil.as_ref().unwrap();
        if op.cycles != last {
            last = op.cycles;
            delivered_at.push(s.delivered_mass);
            peak_payload.push(0.0);
            crowd.push(0.0);
            curl.push(0.0);
        }
        let n = op.cycles as usize;
        peak_payload[n] = peak_payload[n].max(s.payload_mass);
        if matches!(op.phase().name, "penetrate" | "drag" | "crowd" | "fill") {
            crowd[n] = crowd[n].max(d.hydraulics.pressure[arm.a]);
            curl[n] = curl[n].max(d.hydraulics.pressure[bucket.a]);
        }
    }
    assert_eq!(op.cycles, 10, "ten cycles in {:.1} s", d.time);
    let s = d.contact.soil.as_ref().unwrap();
    // Heaped capacity of the medium bucket (0.525 m³, models/excavator/README.md) × the
    // sand's 2000 kg/m³ (the excavator paper).
    let heaped = 0.525 * 2000.0;
    let per: Vec<f64> = delivered_at.windows(2).map(|w| w[1] - w[0]).collect();
    for (k, p) in per.iter().enumerate() {
        println!(
            "cycle {k}: delivered {p:5.0} kg (peak payload {:5.0} kg, fill factor {:4.0} %), \
             crowd {:4.1} MPa, curl {:4.1} MPa",
            peak_payload[k],
            100.0 * peak_payload[k] / heaped,
            crowd[k] / 1e6,
            curl[k] / 1e6
        );
    }
    println!(
        "{:.1} s, {} timeouts {timed_out:?}, collisions {:?}",
        d.time, op.timeouts, d.contact.counts
    );
    let mean = per.iter().sum::<f64>() / per.len() as f64;
    assert!(mean > 100.0, "mean payload {mean:.0} kg");
    for (k, p) in per.iter().enumerate() {
        assert!(
            (p - mean).abs() <= 0.2 * mean,
            "cycle {k}: {p:.0} kg against the mean {mean:.0} kg (±20 %): {per:?}"
        );
    }
    assert_eq!(d.contact.counts, [0, 0, 0], "collisions");
    assert!(
        s.ledger_error().abs() <= 1e-3 * s.removed_mass.max(1.0),
        "ledger"
    );
}
