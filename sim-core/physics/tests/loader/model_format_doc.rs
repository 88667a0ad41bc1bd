//! The complete example in `docs/model-format.md` loads, has the structure the document
//! says, and runs.

use sim_physics::model::Model;
use sim_physics::sim::{Command, Data, step};

const MARKER: &str = "<!-- example: complete -->";

/// The fenced ```xml block that contains the example marker.
fn complete_example() -> String {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/model-format.md");
    let doc = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let mut blocks = doc.split("```xml\n").skip(1).filter_map(|rest| {
        let block = &rest[..rest.find("\n```").expect("unterminated ```xml block")];
        block.contains(MARKER).then(|| block.to_string())
    });
    let block = blocks
        .next()
        .expect("no ```xml block with the example marker");
    assert!(blocks.next().is_none(), "more than one complete example");
    assert!(
        block.trim_start().starts_with(MARKER),
        "the marker must be the block's first line"
    );
    block
}

#[test]
fn complete_example_in_model_format_doc_loads_with_the_documented_structure() {
    let model = Model::from_xml_str("model-format.md", &complete_example())
        .unwrap_or_else(|e| panic!("the documented example does not load: {e}"));
    assert_eq!(model.name, "demo_linkage");
    assert_eq!(model.body_count(), 4);
    assert_eq!((model.nq, model.nv), (4, 4));
    assert_eq!(model.loops.len(), 1);
    assert_eq!(
        model.loops[0].rows, 5,
        "a revolute cut joint has 5 equations"
    );
    assert_eq!(model.drivers.len(), 1);
    assert_eq!(model.nc, 6, "5 cut-joint rows and 1 driver row");
    assert_eq!(model.servos.len(), 1);
    assert_eq!(model.spring_dampers.len(), 1);
    assert_eq!(model.loads.len(), 1);
    assert_eq!(model.joint_limits.len(), 1);
    // Depth-first body order from the world: cab, crank, coupler, rocker.
    let names: Vec<&str> = model.bodies[1..].iter().map(|b| b.name.as_str()).collect();
    assert_eq!(names, ["cab", "crank", "coupler", "rocker"]);
    // The strut's rest length is its length at q0.
    assert!(model.spring_dampers[0].rest_length > 0.0);
}

#[test]
fn complete_example_in_model_format_doc_runs_1000_steps_without_fault() {
    let model = Model::from_xml_str("model-format.md", &complete_example()).expect("loads");
    let mut data = Data::new(&model);
    assert!(data.energy().is_finite());
    let mut cmd = Command::default();
    cmd.channels[0] = 1.0; // slew at the servo's full speed
    for _ in 0..1000 {
        step(&model, &mut data, &cmd);
        assert!(
            data.fault.is_none(),
            "fault at t = {}: {:?}",
            data.time,
            data.fault_message(&model)
        );
        assert!(data.energy().is_finite(), "energy at t = {}", data.time);
    }
    assert!((data.time - 1.0).abs() < 1e-9);
    // The driver turns the crank at 0.3 rad/s from q0 = 0.8.
    let crank = &model.bodies[model.joint_body("crank_pin").unwrap()].joint;
    let angle = data.q()[crank.q_adr];
    assert!((angle - 1.1).abs() < 1e-3, "crank angle {angle}");
    // The parallelogram stays closed and the servo turns the cab.
    assert!(
        data.loop_violation_length < 1e-6,
        "{}",
        data.loop_violation_length
    );
    let slew = &model.bodies[model.joint_body("slew").unwrap()].joint;
    let rate = data.v()[slew.v_adr];
    assert!((rate - 0.5).abs() < 0.05, "slew rate {rate}");
}

/// The contact lines of `docs/model-format.md` ("Contact, terrain, soil, bucket and
/// tires"): its environment and its machine-side elements, put in a machine that has the
/// bodies they name, with the hopper mesh they load.
#[test]
fn contact_example_in_model_format_doc_loads_in_a_machine_and_steps() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/model-format.md");
    let doc = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let marker = "<!-- example: contact -->";
    let start = doc.find(marker).expect("no contact example marker") + marker.len();
    let block = &doc[start..start + doc[start..].find("\n```").expect("unterminated block")];
    let split = "<!-- machine.xml or any component file -->";
    let (env, items) = block.split_at(block.find(split).expect("no machine-side part"));
    let body = |name: &str, shape: &str| {
        format!(
            r#"  <body name="{name}">
    <inertial mass="500" inertia="50 50 50"/>
    {shape}
  </body>
"#
        )
    };
    let shoe = r#"<collision name="shoe" shape="box" size="4 0.6 0.5"/>"#;
    let small = r#"<collision name="shell" shape="box" size="0.5 0.5 0.5"/>"#;
    let mut bodies = String::new();
    // The wheel's axle where its 0.65 m tire just touches the ground with the shoes on it.
    bodies += &body("carriage", r#"<marker name="axle" xyz="2.5 0 0.4"/>"#);
    bodies += &body("track_left", shoe);
    bodies += &body("track_right", shoe);
    for b in ["upper", "boom", "arm", "bucket"] {
        bodies += &body(b, small);
    }
    bodies += &body("wheel_fl", "");
    let text = format!(
        r#"<machine name="contact_doc">
{env}
{bodies}
  <joint name="float" type="free" parent="world" child="carriage" q0="0 0 0.3 1 0 0 0"/>
  <joint name="left" type="fixed" parent="carriage" child="track_left"/>
  <joint name="right" type="fixed" parent="carriage" child="track_right"/>
  <joint name="slew" type="revolute" parent="carriage" child="upper" axis="0 0 1"/>
  <joint name="boom_pin" type="fixed" parent="upper" child="boom"/>
  <joint name="arm_pin" type="fixed" parent="boom" child="arm"/>
  <joint name="bucket_pin" type="fixed" parent="arm" child="bucket"/>
  <joint name="axle" type="revolute" parent="carriage.axle" child="wheel_fl" axis="0 1 0"/>
{items}
</machine>"#
    );
    let dir = std::env::temp_dir().join(format!("model_format_contact_{}", std::process::id()));
    std::fs::create_dir_all(dir.join("site")).expect("temp dir");
    // The hopper: a closed box mesh of 2.4 × 2.4 × 1.2 m.
    let mut obj = String::new();
    for z in [0.0, 1.2] {
        for (x, y) in [(4.2, 4.8), (6.6, 4.8), (6.6, 7.2), (4.2, 7.2)] {
            obj += &format!("v {x} {y} {z}\n");
        }
    }
    obj += "f 1 3 2\nf 1 4 3\nf 5 6 7\nf 5 7 8\nf 1 2 6\nf 1 6 5\n\
            f 2 3 7\nf 2 7 6\nf 3 4 8\nf 3 8 7\nf 4 1 5\nf 4 5 8\n";
    std::fs::write(dir.join("site/hopper.obj"), obj).expect("write the hopper");
    let model = Model::from_xml_str(dir.join("machine.xml"), &text)
        .unwrap_or_else(|e| panic!("the documented contact lines do not load: {e}\n{text}"));
    let c = &model.contact;
    assert_eq!(c.material_names, ["track_ground", "steel"]);
    assert_eq!(c.counters, ["pole"]);
    assert!((c.release_gap - 0.01).abs() < 1e-15);
    let pairs: std::collections::BTreeMap<&str, usize> =
        c.pairs.iter().fold(Default::default(), |mut m, p| {
            // Compiled pair names: "pair/body.shape-body.shape".
            let name = p.name.split('/').next().unwrap_or_default();
            *m.entry(name).or_default() += 1;
            m
        });
    assert_eq!(
        pairs.keys().copied().collect::<Vec<_>>(),
        ["pole", "tracks"]
    );
    assert_eq!(pairs["tracks"], 2, "one pair a track body");
    assert_eq!(
        pairs["pole"], 4,
        "boom, arm, bucket and upper against the pole"
    );
    assert!(c.ground.is_some(), "the terrain");
    assert_eq!(c.tires.len(), 1);
    let soil = c.soil.as_ref().expect("the soil");
    assert_eq!(Some(soil.bucket.body), model.body_index("bucket"));
    assert!((soil.bucket.heaped_capacity - 0.85).abs() < 1e-15);
    assert!(soil.hopper.is_some(), "the hopper");
    let mut data = Data::new(&model);
    for _ in 0..2000 {
        step(&model, &mut data, &Command::default());
    }
    assert!(data.fault.is_none(), "{:?}", data.fault_message(&model));
    // The machine settles on its track shoes (0.5 m boxes, the ground at z = 0) and the
    // tire, and stays there.
    let z = data.body_pos[1].z;
    assert!((0.2..0.3).contains(&z), "carriage at z = {z}");
    let v = data.v()[..6].iter().fold(0.0f64, |a, x| a.max(x.abs()));
    assert!(v < 0.01, "carriage still moving: {v}");
    assert_eq!(data.contact.counts, [0], "nothing near the pole");
    let _ = std::fs::remove_dir_all(&dir);
}
