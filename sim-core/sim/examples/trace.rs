// scratch: trace one seeded operator run, phase by phase (not committed)
use sim_physics::step::{Data, step};
use sim_session::operator::Operator;
use sim_session::variability::{Variability, VariedOperator};
use std::path::Path;
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let arm = a.get(1).cloned().unwrap_or("small".into());
    let bucket = a.get(2).cloned().unwrap_or("large".into());
    let seed: u64 = a.get(3).and_then(|s| s.parse().ok()).unwrap_or(4);
    let secs: f64 = a.get(4).and_then(|s| s.parse().ok()).unwrap_or(120.0);
    let model = sim_session::load_model(
        Path::new("models/excavator"),
        &[("arm_cylinder".into(), arm), ("bucket".into(), bucket)],
    )
    .expect("model");
    let mut data = Data::new(&model);
    let mut op = VariedOperator::new(
        Operator::for_model(&model).expect("op"),
        Variability::default(),
        seed,
    );
    let steps = (secs / model.timestep) as u64;
    let mut last_phase = usize::MAX;
    let qi: Vec<usize> = ["slew", "boom_pin", "arm_pin", "bucket_pin"]
        .iter()
        .map(|j| model.bodies[model.joint_body(j).unwrap()].joint.q_adr)
        .collect();
    let mut maxdepth = 0.0f64;
    let mut mindepth = 0.0f64;
    for _ in 0..steps {
        op.sense(&data);
        let c = op.command(data.q(), data.time);
        step(&model, &mut data, &c);
        let s = data.contact.soil.as_ref().unwrap();
        let sm = model.contact.soil.as_ref().unwrap();
        let b = sm.bucket.body;
        let mid = 0.5 * (sm.bucket.edge_a + sm.bucket.edge_b);
        let lip = data.body_pos[b] + data.body_rot[b] * mid;
        let g0 = sm.bed.height_at(lip.x, lip.y);
        let g = s.bed.height_at(lip.x, lip.y);
        mindepth = mindepth.min(lip.z - g0);
        if s.cutting {
            maxdepth = maxdepth.max(s.cut_depth);
        }
        let p = op.operator.phase_index();
        if p != last_phase {
            let q = data.q();
            println!(
                "{:7.2} {:10} cyc {} to {} st {} q [{:6.3} {:6.3} {:6.3} {:6.3}] p {:4.0} d {:5.0} cut {:.2} lipz min {:.2} now {:.2} bed-ground0 {:.2} lip ({:.2},{:.2}) lam0 {:.0}",
                data.time,
                op.operator.phase().name,
                op.operator.cycles,
                op.operator.timeouts,
                op.operator.stalls,
                q[qi[0]],
                q[qi[1]],
                q[qi[2]],
                q[qi[3]],
                s.payload_mass,
                s.delivered_mass,
                maxdepth,
                mindepth,
                lip.z - g0,
                g - g0,
                lip.x,
                lip.y,
                s.lambda.iter().map(|x| x.abs()).sum::<f64>() / 1000.0
            );
            last_phase = p;
            maxdepth = 0.0;
            mindepth = 0.0;
        }
    }
}
