use sim_core::app::script::trench_command;
use sim_core::model::Loader;
use sim_core::sim::{Data, step};
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mut l = Loader::new("models/excavator");
    for v in args.iter().skip(1) {
        l = l.variant_arg(v).unwrap();
    }
    let model = match l.load() {
        Ok(m) => m,
        Err(e) => {
            eprintln!("{e}");
            return;
        }
    };
    let mut d = Data::new(&model);
    let edge = model.markers.iter().position(|m| m.name == "cutting_edge");
    let cb = model.body_index("carriage").unwrap_or(1);
    let t0 = std::time::Instant::now();
    let n: usize = std::env::var("N")
        .ok()
        .and_then(|x| x.parse().ok())
        .unwrap_or(13000);
    let mut peakf: f64 = 0.0;
    let mut op = sim_core::app::operator::Operator::trench(&model).unwrap();
    for k in 0..n {
        let c = if std::env::var("OPEN").is_ok() {
            trench_command(d.time)
        } else {
            op.command(d.q(), d.time)
        };
        step(&model, &mut d, &c);
        if !d.hydraulics.force.is_empty() {
            peakf = peakf.max(d.hydraulics.force[2].abs());
        }
        if false {
            let j = |n: &str| d.q()[model.bodies[model.joint_body(n).unwrap()].joint.q_adr];
            println!(
                "Q t {:.2} slew {:.3} boom {:.3} arm {:.3} bucket {:.3}",
                d.time,
                j("slew"),
                j("boom_pin"),
                j("arm_pin"),
                j("bucket_pin")
            );
        }
        if k % 500 == 0 {
            let e = edge
                .map(|m| d.marker_position(&model, m))
                .unwrap_or_default();
            let s = d.contact.soil.as_ref();
            println!(
                "t {:5.2} edge {:6.2} {:6.2} {:6.2} carr {:6.3} {:6.3} {:6.3} pay {:6.0} deliv {:6.0} spill {:6.0} dep {:4.2} tilt {:4.0} counts {:?} eng {:.0} fuel {:.3} {:?}",
                d.time,
                e.x,
                e.y,
                e.z,
                d.body_pos[cb].x,
                d.body_pos[cb].y,
                d.body_pos[cb].z,
                s.map_or(0.0, |s| s.payload_mass),
                s.map_or(0.0, |s| s.delivered_mass),
                s.map_or(0.0, |s| s.spilled_mass),
                s.map_or(0.0, |s| s.cut_depth),
                s.map_or(0.0, |s| s.tilt.to_degrees()),
                d.contact.counts,
                d.hydraulics.engine.speed,
                d.hydraulics.engine.fuel_used_kg,
                d.fault.map(|_| d.fault_message(&model))
            );
        }
    }
    println!(
        "cycles {} timeouts {} phase {}",
        op.cycles,
        op.timeouts,
        op.phase().name
    );
    println!(
        "{:.2} us/step; peak |F| of actuator 2: {:.0} N; actuators {:?}",
        t0.elapsed().as_secs_f64() * 1e6 / n as f64,
        peakf,
        model
            .hydraulics
            .cylinders
            .iter()
            .map(|c| c.name.clone())
            .collect::<Vec<_>>()
    );
}
