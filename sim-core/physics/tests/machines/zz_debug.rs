use sim_physics::model::Loader;
use sim_physics::sim::{Data, step};
use sim_session::operator::Operator;
#[test]
#[ignore = "diagnostic: ZA, ZB variants, ZW waypoint file, ZT trace period, ZC cycles"]
fn zz_debug() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/excavator");
    let b = std::env::var("ZB").unwrap_or("medium".into());
    let a = std::env::var("ZA").unwrap_or("medium".into());
    let m = Loader::new(path).variant("bucket", &b).variant("arm_cylinder", &a).load().unwrap();
    let mut d = Data::new(&m);
    let mut cy = sim_session::operator::Cycle::trench();
    if let Ok(f) = std::env::var("ZW") {
        let txt = std::fs::read_to_string(f).unwrap();
        cy.waypoints.clear();
        for line in txt.lines().filter(|l| !l.trim().is_empty() && !l.starts_with('#')) {
            let w: Vec<&str> = line.split_whitespace().collect();
            let t: Vec<Option<f64>> = w[4..8].iter().map(|x| if *x == "-" { None } else { Some(x.parse().unwrap()) }).collect();
            cy.waypoints.push(sim_session::operator::Waypoint { name: Box::leak(w[0].to_string().into_boxed_str()), face: w[1] == "f", dwell: w[2].parse().unwrap(), timeout: w[3].parse().unwrap(), target: Box::leak(t.into_boxed_slice()) });
        }
    }
    let mut op = Operator::new(&m, cy).unwrap();
    let cyls: Vec<(String, usize, usize)> = m.hydraulics.cylinders.iter().map(|c| (c.name.clone(), c.a, c.b)).collect();
    let mut phase = op.phase_index();
    let mut t0 = 0.0;
    let mut pmax = vec![0.0f64; cyls.len() * 2];
    let ncyc: u32 = std::env::var("ZC").ok().and_then(|s| s.parse().ok()).unwrap_or(1);
    let mut to = 0;
    let mut zz = sim_testkit::fixtures::Zigzags::new((0..7).collect(), 1e-3);
    let mut zlast = 0;
    while op.cycles < ncyc && d.time < 40.0 * ncyc as f64 {
        let cmd = op.command(d.q(), d.time);
        step(&m, &mut d, &cmd);
        zz.record(d.v(), true);
        for (k, (_, a, b)) in cyls.iter().enumerate() {
            pmax[2 * k] = pmax[2 * k].max(d.hydraulics.pressure[*a]);
            pmax[2 * k + 1] = pmax[2 * k + 1].max(d.hydraulics.pressure[*b]);
        }
        let every = std::env::var("ZT").ok().and_then(|s| s.parse::<f64>().ok()).unwrap_or(0.0);
        if every > 0.0 && ((d.time / every).round() * every - d.time).abs() < 5e-4 {
            let sm = m.contact.soil.as_ref().unwrap();
            let s = d.contact.soil.as_ref().unwrap();
            let bk = sm.bucket.body;
            let lip = d.body_pos[bk] + d.body_rot[bk] * (0.5 * (sm.bucket.edge_a + sm.bucket.edge_b));
            let bed = s.bed.height_at(lip.x, lip.y);
            let qi = |n: &str| d.q()[m.bodies[m.joint_body(n).unwrap()].joint.q_adr];
            eprintln!("  t {:6.2} {:>9} q {:6.3} {:6.3} {:6.3} {:6.3} lip x {:5.2} y {:5.2} r {:5.2} z {:5.2} bed {:5.2} cut {} F {:6.1} {:6.1} body {:6.1} {:6.1} kN pay {:5.0} arm pA {:4.1} pB {:4.1} bkt pA {:4.1} pB {:4.1} zz {} lam {:?} act {:?} v {:?}",
              d.time, op.phase().name, qi("slew"), qi("boom_pin"), qi("arm_pin"), qi("bucket_pin"), lip.x, lip.y, lip.xy().norm(), lip.z, bed, s.cutting as u8,
              s.force.x / 1e3, s.force.z / 1e3, s.body_force.x / 1e3, s.body_force.z / 1e3, s.payload_mass,
              d.hydraulics.pressure[cyls[3].1] / 1e6, d.hydraulics.pressure[cyls[3].2] / 1e6, d.hydraulics.pressure[cyls[2].1] / 1e6, d.hydraulics.pressure[cyls[2].2] / 1e6, zz.total(), s.lambda.iter().map(|l| (l / 100.0).round() / 10.0).collect::<Vec<_>>(), s.rows.iter().map(|r| if r.active { (r.bound/100.0).round()/10.0 } else { -1.0 }).collect::<Vec<_>>(), d.v()[..8].iter().map(|x| (x*1e3).round()/1e3).collect::<Vec<_>>());
        }
        if op.phase_index() != phase || op.timeouts != to {
            let s = d.contact.soil.as_ref().unwrap();
            eprintln!("{:>9} {:5.2}-{:5.2} to={} payload {:6.0} deliv {:6.0} zz {} cav {} pmax MPa {:?}", op.cycle().waypoints[phase].name, t0, d.time, op.timeouts - to, s.payload_mass, s.delivered_mass, zz.total() - zlast, d.hydraulics.warnings.cavitating_steps,
              pmax.iter().map(|p| (p / 1e5).round() / 10.0).collect::<Vec<_>>());
            phase = op.phase_index(); t0 = d.time; to = op.timeouts; zlast = zz.total();
            pmax.iter_mut().for_each(|p| *p = 0.0);
        }
    }
}
