//! The nine excavator variants (bucket small/medium/large × arm cylinder small/medium/large)
//! through one trenching cycle of the scripted operator: each completes it without a safety
//! event or a counted warning (no line cavitates) and delivers sand to the hopper; a bigger
//! bucket carries more; a smaller arm cylinder cycles faster (the trade-off of the excavator
//! paper's Fig. 7).

use sim_core::app::operator::Operator;
use sim_core::model::Loader;
use sim_core::sim::{Data, step};

struct Run {
    delivered: f64,
    peak_payload: f64,
    peak_arm_force: f64,
    cycle_s: f64,
}

fn run(bucket: &str, arm: &str) -> Run {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/excavator");
    let m = Loader::new(path)
        .variant("bucket", bucket)
        .variant("arm_cylinder", arm)
        .load()
        .expect("variant loads");
    let arm_cyl = m
        .hydraulics
        .cylinders
        .iter()
        .position(|c| c.name == "arm_cyl")
        .expect("arm cylinder");
    let mut d = Data::new(&m);
    let mut op = Operator::trench(&m).unwrap();
    let (mut peak_payload, mut peak_arm_force) = (0.0f64, 0.0f64);
    while op.cycles == 0 && d.time < 40.0 {
        let cmd = op.command(d.q(), d.time);
        step(&m, &mut d, &cmd);
        peak_payload = peak_payload.max(d.contact.soil.as_ref().unwrap().payload_mass);
        // The pick force: the arm cylinder's pull while the bucket is in the soil.
        if matches!(op.phase().name, "penetrate" | "fill") {
            peak_arm_force = peak_arm_force.max(d.hydraulics.force[arm_cyl].abs());
        }
    }
    let tag = format!("bucket {bucket}, arm cylinder {arm}");
    assert!(d.fault.is_none(), "{tag}: {:?}", d.fault_message(&m));
    assert_eq!(op.cycles, 1, "{tag}: no full cycle in 40 s");
    assert_eq!(op.timeouts, 0, "{tag}: a phase timed out");
    assert_eq!(d.contact.counts, [0, 0, 0], "{tag}: collisions");
    let (w, hw) = (&d.warnings, &d.hydraulics.warnings);
    let cavitating: Vec<&str> = m
        .hydraulics
        .nets
        .iter()
        .zip(&d.hydraulics.net_cavitation)
        .filter(|(_, n)| n.floored_steps + n.lifted_steps > 0)
        .map(|(net, _)| net.name.as_str())
        .collect();
    assert_eq!(
        (
            w.projection_not_converged,
            w.command_nonfinite,
            hw.active_set_not_converged,
            hw.cavitating_steps
        ),
        (0, 0, 0, 0),
        "{tag}: warnings (cavitating: {cavitating:?})"
    );
    let s = d.contact.soil.as_ref().unwrap();
    assert!(
        s.ledger_error().abs() <= 1e-3 * s.removed_mass.max(1.0),
        "{tag}: ledger"
    );
    Run {
        delivered: s.delivered_mass,
        peak_payload,
        peak_arm_force,
        cycle_s: d.time,
    }
}

#[test]
fn all_nine_variants_complete_the_cycle_deliver_and_order_by_bucket_and_cylinder() {
    let sizes = ["small", "medium", "large"];
    let mut runs = Vec::new();
    for b in sizes {
        for a in sizes {
            let r = run(b, a);
            println!(
                "bucket {b:6} arm cylinder {a:6}: payload {:5.0} kg, delivered {:5.0} kg, peak arm force {:6.1} kN, cycle {:.1} s",
                r.peak_payload,
                r.delivered,
                r.peak_arm_force / 1e3,
                r.cycle_s
            );
            assert!(
                r.delivered > 0.8 * r.peak_payload && r.delivered > 100.0,
                "bucket {b}, arm {a}: delivered {} of {} kg",
                r.delivered,
                r.peak_payload
            );
            runs.push(r);
        }
    }
    let at = |b: usize, a: usize| &runs[3 * b + a];
    for (a, name) in sizes.iter().enumerate() {
        assert!(
            at(0, a).peak_payload < at(1, a).peak_payload
                && at(1, a).peak_payload < at(2, a).peak_payload,
            "payload must grow with the bucket (arm cylinder {name})"
        );
    }
    // At the same spool opening a smaller arm cylinder moves faster: the cycle is shorter.
    // (Its pull in the nominal cut is the soil's demand, not its capacity, so it is not
    // ordered by bore here; at stall the bigger bore pulls harder: the study test
    // `a_2x2_sweep_has_a_row_per_combination_and_the_bigger_arm_cylinder_picks_harder`
    // pushes the arm into its end stop.)
    for (b, name) in sizes.iter().enumerate() {
        assert!(
            at(b, 0).cycle_s < at(b, 1).cycle_s && at(b, 1).cycle_s < at(b, 2).cycle_s,
            "cycle time must grow with the arm cylinder (bucket {name})"
        );
    }
}
