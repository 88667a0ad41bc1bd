//! The hydraulic example in `docs/model-format.md` loads with the documented structure and
//! lifts its mass.

use sim_physics::model::Model;
use sim_physics::sim::{Command, Data, step};

const MARKER: &str = "<!-- example: hydraulics -->";

fn example() -> String {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/model-format.md");
    let doc = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let mut blocks = doc.split("```xml\n").skip(1).filter_map(|rest| {
        let block = &rest[..rest.find("\n```").expect("unterminated ```xml block")];
        block.contains(MARKER).then(|| block.to_string())
    });
    let block = blocks
        .next()
        .expect("no ```xml block with the hydraulics marker");
    assert!(blocks.next().is_none(), "more than one hydraulics example");
    block
}

#[test]
fn hydraulic_example_in_model_format_doc_loads_and_lifts_its_mass() {
    let model = Model::from_xml_str("model-format.md", &example())
        .unwrap_or_else(|e| panic!("the documented example does not load: {e}"));
    let c = &model.hydraulics;
    assert_eq!(
        (c.cylinders.len(), c.pumps.len(), c.valves.len()),
        (1, 1, 1)
    );
    assert!(c.engine.is_some());
    // Supply, line A, line B, and the tank.
    assert_eq!((c.free, c.nets.len()), (3, 4));
    let mut data = Data::new(&model);
    let x0 = data.hydraulics.stroke[0];
    let mut cmd = Command::default();
    for i in 0..3000 {
        cmd.channels[0] = if i < 2000 { 1.0 } else { 0.0 };
        step(&model, &mut data, &cmd);
        assert!(data.fault.is_none(), "{:?}", data.fault_message(&model));
    }
    let h = &data.hydraulics;
    let x = h.stroke[0];
    println!(
        "lifted {:.3} m; holding at {:.0} / {:.0} Pa; engine {:.1} rad/s, {:.5} L of fuel",
        x - x0,
        h.pressure_at(c, "line_a").unwrap_or(0.0),
        h.pressure_at(c, "line_b").unwrap_or(0.0),
        h.engine.speed,
        h.engine.fuel_used_l
    );
    assert!(x - x0 > 0.1, "the mass rose {}", x - x0);
    assert!(x < 0.6 + 0.01);
    // Held by the closed valve: the chambers' net force carries the weight, to within the
    // 5 % friction band of a 0.95 cylinder coefficient (the rod side keeps what the
    // meter-out edge trapped while the spool closed).
    let (aa, ab) = c.actuator_areas(0);
    let pa = h.pressure_at(c, "line_a").unwrap_or(0.0);
    let pb = h.pressure_at(c, "line_b").unwrap_or(0.0);
    let net = pa * aa - pb * ab;
    let weight = 500.0 * 9.81;
    assert!(
        (net - weight).abs() <= 0.0501 * net.abs(),
        "{net} vs {weight}"
    );
    assert!(h.engine.fuel_used_l > 0.0);
}
