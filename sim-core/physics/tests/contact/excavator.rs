//! The excavator on its site (models/excavator): contact, tracks, soil and counted pairs
//! wired through the loader into `sim::step`.

use sim_physics::model::{Loader, Model};
use sim_physics::sim::{Command, Data, step};
use sim_session::operator::Operator;

fn excavator() -> Model {
    Loader::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../models/excavator"
    ))
    .load()
    .expect("the excavator loads")
}

fn q_of(model: &Model, data: &Data, joint: &str) -> f64 {
    let b = model.joint_body(joint).expect("joint exists");
    data.q()[model.bodies[b].joint.q_adr]
}

fn yaw(data: &Data, body: usize) -> f64 {
    let r = &data.body_rot[body];
    r[(1, 0)].atan2(r[(0, 0)])
}

#[test]
fn the_site_compiles_into_pairs_counters_soil_and_a_hopper() {
    let m = excavator();
    let c = &m.contact;
    assert_eq!(c.counters, ["bucket-hopper", "hopper", "pole"]);
    // 4 track shoes on the ground, bucket-hopper, arm and boom against the hopper, and
    // boom, arm, bucket and upper against the pole.
    assert_eq!(c.pairs.len(), 4 + 1 + 2 + 4);
    assert!(c.pair_index("bucket-hopper").is_some());
    let soil = c.soil.as_ref().expect("the site has a sand pit");
    assert_eq!(soil.soil.params.density, 2000.0);
    assert_eq!(soil.bucket.body, m.body_index("bucket").unwrap());
    assert!(soil.hopper.is_some());
    let names: Vec<&str> = c.geoms.iter().map(|g| g.name.as_str()).collect();
    for n in [
        "world.ground",
        "world.hopper",
        "world.pole",
        "track_left.front",
        "bucket.collision0",
    ] {
        assert!(names.contains(&n), "{n} missing from {names:?}");
    }
}

#[test]
fn the_machine_stands_on_its_tracks_without_creep() {
    let m = excavator();
    let mut d = Data::new(&m);
    let cb = m.body_index("carriage").unwrap();
    let idle = Command::default();
    for _ in 0..2000 {
        step(&m, &mut d, &idle);
    }
    let p2 = d.body_pos[cb];
    for _ in 0..8000 {
        step(&m, &mut d, &idle);
    }
    assert!(d.fault.is_none(), "{:?}", d.fault_message(&m));
    let p10 = d.body_pos[cb];
    // Standing: the shoes carry the machine a few mm into the ground, and it stays there.
    let sink = 0.4 - p10.z;
    assert!(sink > 0.0 && sink < 0.02, "sink {sink} m");
    assert!((p10 - p2).norm() < 1e-3, "creep {:?} -> {:?}", p2, p10);
    assert!(d.contact.active_pairs >= 4);
}

#[test]
fn the_upper_structure_slews_against_the_grip_of_the_tracks() {
    let m = excavator();
    let mut d = Data::new(&m);
    let cb = m.body_index("carriage").unwrap();
    let mut c = Command::default();
    c.channels[0] = 1.0;
    for _ in 0..3000 {
        step(&m, &mut d, &c);
    }
    assert!(d.fault.is_none(), "{:?}", d.fault_message(&m));
    let slew = q_of(&m, &d, "slew");
    assert!(slew > 1.5, "slewed {slew} rad in 3 s");
    assert!(yaw(&d, cb).abs() < 0.01, "carriage turned {}", yaw(&d, cb));
}

#[test]
fn one_trenching_cycle_digs_sand_and_delivers_it_to_the_hopper_conserving_mass() {
    let m = excavator();
    let mut d = Data::new(&m);
    let mut op = Operator::trench(&m).unwrap();
    let mut peak_payload: f64 = 0.0;
    while op.cycles == 0 && d.time < 40.0 {
        let cmd = op.command(d.q(), d.time);
        step(&m, &mut d, &cmd);
        peak_payload = peak_payload.max(d.contact.soil.as_ref().unwrap().payload_mass);
    }
    assert_eq!(op.cycles, 1, "the cycle did not end in 40 s");
    assert_eq!(op.timeouts, 0);
    assert!(d.fault.is_none(), "{:?}", d.fault_message(&m));
    let s = d.contact.soil.as_ref().unwrap();
    assert!(peak_payload > 300.0, "payload {peak_payload} kg");
    assert!(
        s.delivered_mass > 300.0,
        "delivered {} kg",
        s.delivered_mass
    );
    assert!(
        s.ledger_error().abs() <= 1e-3 * s.removed_mass,
        "ledger error {} kg of {} kg removed",
        s.ledger_error(),
        s.removed_mass
    );
    // The bed lost what the ledger says left it: bed + bucket + hopper + off the site =
    // the initial bed (soil put back on the bed, loose, is counted in the bed's mass).
    let sm = m.contact.soil.as_ref().unwrap();
    assert!(
        s.mass_error(sm).abs() <= 1e-6 * s.removed_mass.max(1.0),
        "mass error {} kg",
        s.mass_error(sm)
    );
    // The operator's cycle touches neither the hopper nor the pole.
    assert_eq!(d.contact.counts, [0, 0, 0]);
    assert_eq!(d.warnings.projection_not_converged, 0);
}

#[test]
fn over_slewing_past_the_hopper_hits_the_pole_once() {
    let m = excavator();
    let mut d = Data::new(&m);
    let pole = m.contact.counter_index("pole").unwrap();
    // The cycle up to the hopper, then the slew lever held on.
    let mut op = Operator::trench(&m).unwrap();
    while op.phase().name != "dump" && d.time < 30.0 {
        let cmd = op.command(d.q(), d.time);
        step(&m, &mut d, &cmd);
    }
    assert_eq!(d.contact.counts[pole], 0);
    let mut c = Command::default();
    c.channels[0] = 0.7;
    let mut first = None;
    for k in 0..4000 {
        step(&m, &mut d, &c);
        if first.is_none() && d.contact.counts[pole] > 0 {
            first = Some(k);
            // The operator feels the hit and lets go of the slew lever.
            c.channels[0] = 0.0;
        }
    }
    assert!(d.fault.is_none(), "{:?}", d.fault_message(&m));
    assert!(first.is_some(), "the pole was never hit");
    // One impact, one collision: resting against the pole or rocking within the release
    // gap after it counts no more.
    assert_eq!(d.contact.counts[pole], 1);
    let ev = d.contact.events.recent().find(|e| {
        m.contact.pairs[e.pair as usize].counter == Some(pole)
            && e.kind == sim_physics::contact::EventKind::Begin
    });
    let ev = ev.expect("a begin event on a pole pair");
    assert!(ev.impact_speed > 0.05, "impact speed {}", ev.impact_speed);
}

/// The excavator folder copied with one extra line in `machine.xml`.
fn excavator_with(extra: &str, tag: &str) -> Model {
    let src = std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../models/excavator"
    ));
    let dst = std::env::temp_dir().join(format!("excavator_{tag}_{}", std::process::id()));
    copy_dir(src, &dst);
    let machine = dst.join("machine.xml");
    let text = std::fs::read_to_string(&machine).unwrap();
    std::fs::write(
        &machine,
        text.replace("</machine>", &format!("{extra}\n</machine>")),
    )
    .unwrap();
    Model::load(&dst).expect("the modified excavator loads")
}

fn copy_dir(src: &std::path::Path, dst: &std::path::Path) {
    std::fs::create_dir_all(dst).unwrap();
    for e in std::fs::read_dir(src).unwrap() {
        let e = e.unwrap();
        let to = dst.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &to);
        } else {
            std::fs::copy(e.path(), &to).unwrap();
        }
    }
}

/// Carriage displacement and largest tilt (rad) after 3 s with `force` N along world x on
/// the boom foot from t = 0.5 s on: a digging reaction as the upper structure passes it to
/// the carriage (on the bucket itself, 250 kN would overpower the bucket drive first).
fn pushed(force: f64, tag: &str) -> (f64, f64) {
    let extra = format!(
        r#"<force name="push" marker="upper.boom_foot" value="{force} 0 0" frame="world"><schedule times="0.5 0.8" values="0 1"/></force>"#
    );
    let m = excavator_with(&extra, tag);
    let mut d = Data::new(&m);
    let cb = m.body_index("carriage").unwrap();
    let p0 = d.body_pos[cb];
    let mut tilt: f64 = 0.0;
    for _ in 0..3000 {
        step(&m, &mut d, &Command::default());
        tilt = tilt.max(d.body_rot[cb][(2, 2)].clamp(-1.0, 1.0).acos());
    }
    assert!(d.fault.is_none(), "{:?}", d.fault_message(&m));
    ((d.body_pos[cb] - p0).norm(), tilt)
}

#[test]
fn a_moderate_digging_reaction_is_held_by_the_tracks_and_a_large_one_slides_the_machine() {
    // 20 kN: well inside the tracks' grip (μ_s m g ≈ 0.7 · 200 kN).
    let (moved, tilt) = pushed(-2e4, "held");
    assert!(moved < 2e-3, "moved {moved} m under 20 kN");
    assert!(tilt < 0.01, "tilted {tilt} rad under 20 kN");
    // 250 kN: beyond the Coulomb limit, the machine slides (and pitches on its tracks).
    let (moved, _) = pushed(-2.5e5, "slides");
    assert!(moved > 0.1, "moved only {moved} m under 250 kN");
}

/// Largest and final tilt (rad) of the carriage under a pitching moment `torque` N·m about
/// world y on the upper structure, ramped in from 0.5 s, held to 1.2 s and ramped out by
/// 1.5 s, then 2.5 s on the tracks: the moment a digging reaction puts on the machine.
fn pitched(torque: f64, tag: &str) -> (f64, f64) {
    let extra = format!(
        r#"<torque name="pitch" marker="upper.boom_foot" value="0 {torque} 0" frame="world"><schedule times="0.5 0.8 1.2 1.5" values="0 1 1 0"/></torque>"#
    );
    let m = excavator_with(&extra, tag);
    let mut d = Data::new(&m);
    let cb = m.body_index("carriage").unwrap();
    let tilt = |d: &Data| d.body_rot[cb][(2, 2)].clamp(-1.0, 1.0).acos();
    let mut peak: f64 = 0.0;
    for _ in 0..4000 {
        step(&m, &mut d, &Command::default());
        peak = peak.max(tilt(&d));
    }
    assert!(d.fault.is_none(), "{tag}: {:?}", d.fault_message(&m));
    (peak, tilt(&d))
}

#[test]
fn a_moderate_pitching_moment_is_held_and_a_large_one_tips_the_machine_onto_a_track_edge() {
    let (peak, end) = pitched(5e4, "pitch_held");
    println!("50 kN m: peak tilt {peak:.4} rad, end {end:.4} rad");
    assert!(peak < 0.01, "tilted {peak} rad under 50 kN m");
    // Beyond the weight's moment about the front track edge (about 20 t × 9.81 × 2 m;
    // 400 kN m tilts it by 0.04 rad) the rear lifts off; released,
    // the machine falls back onto its tracks.
    let (peak, end) = pitched(6e5, "pitch_tips");
    println!("600 kN m: peak tilt {peak:.4} rad, end {end:.4} rad");
    assert!(peak > 0.1, "tilted only {peak} rad under 600 kN m");
    assert!(end < 0.01, "did not come back onto its tracks: {end} rad");
}
