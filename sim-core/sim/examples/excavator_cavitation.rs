//! Where the excavator cavitates: runs the scripted trenching operator on excavator
//! variants and prints, per variant, the counted warnings, the steps in which a make-up
//! check opened after the mechanism's step, and per line how often the pressure solve held
//! it at the cavitation floor ("floored"), how often it was lifted to the floor after the
//! step ("lifted": no make-up check, or more demand than the check passes) and its lowest
//! pressure.
//!
//! ```sh
//! cargo run --release -p sim --example excavator_cavitation            # all nine, 30 s
//! cargo run --release -p sim --example excavator_cavitation -- small medium 30
//! ```
//! (arguments: arm cylinder, bucket, seconds)

use sim_physics::load::Loader;
use sim_physics::sim::{Data, step};
use sim_session::operator::Operator;

fn run(arm: &str, bucket: &str, seconds: f64) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/excavator");
    let m = Loader::new(path)
        .variant("bucket", bucket)
        .variant("arm_cylinder", arm)
        .load()
        .unwrap_or_else(|e| panic!("{e}"));
    let mut d = Data::new(&m);
    let mut op = Operator::trench(&m).unwrap();
    let mut lowest = vec![f64::INFINITY; m.hydraulics.free];
    while d.time < seconds - 0.5 * m.timestep && d.fault.is_none() {
        let cmd = op.command(d.q(), d.time);
        step(&m, &mut d, &cmd);
        for (l, p) in lowest.iter_mut().zip(&d.hydraulics.pressure) {
            *l = l.min(*p);
        }
    }
    let h = &d.hydraulics;
    let (hw, o) = (&h.warnings, h.oil);
    let warnings = d.nonzero_warnings();
    println!(
        "arm_cylinder={arm:6} bucket={bucket:6}: {:.1} s, {} cycle(s), warnings [{}], {} steps made up after the step, vapour {:.3} L, oil residual {:.1e} of pumped{}",
        d.time,
        op.cycles,
        warnings.join("; "),
        hw.make_up_steps,
        o.cavitation * 1e3,
        o.residual().abs() / o.pumped.max(1e-12),
        d.fault_message(&m)
            .map(|f| format!(", FAULT {f}"))
            .unwrap_or_default(),
    );
    for ((net, n), low) in m.hydraulics.nets.iter().zip(&h.net_cavitation).zip(&lowest) {
        if n.floored_steps + n.lifted_steps > 0 || *low < -1e4 {
            println!(
                "    {:100} floored {:4}  lifted {:4}  lowest {:6.1} kPa",
                net.name,
                n.floored_steps,
                n.lifted_steps,
                low / 1e3
            );
        }
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let seconds = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(30.0);
    if args.len() >= 2 {
        run(&args[0], &args[1], seconds);
        return;
    }
    let sizes = ["small", "medium", "large"];
    for arm in sizes {
        for bucket in sizes {
            run(arm, bucket, seconds);
        }
    }
}
