//! A test rig for the hydraulics tests: a mass on a vertical prismatic slide, pushed by a
//! cylinder from a world pin under it, with the circuit given as XML.
#![allow(dead_code)]

use sim_physics::model::Model;
use sim_physics::sim::{Command, Data, step};

/// The rig's cylinder: bore, rod, stroke range; its pins are `attachment` + stroke apart.
pub struct Rig {
    pub mass: f64,
    pub gravity: f64,
    /// Initial stroke, m.
    pub x0: f64,
    pub v0: f64,
    pub piston_diameter: f64,
    pub rod_diameter: f64,
    pub stroke_max: f64,
    /// Extra `<cylinder>` attributes (friction, leakage, end dampers, ...).
    pub cylinder_attrs: String,
    /// `<hydraulics>` content besides the cylinder `cyl`.
    pub circuit: String,
}

pub const ATTACHMENT: f64 = 0.5;

impl Rig {
    pub fn new(circuit: &str) -> Rig {
        Rig {
            mass: 2000.0,
            gravity: 9.81,
            x0: 0.3,
            v0: 0.0,
            piston_diameter: 0.08,
            rod_diameter: 0.045,
            stroke_max: 2.0,
            cylinder_attrs: String::new(),
            circuit: circuit.to_string(),
        }
    }

    pub fn area_a(&self) -> f64 {
        std::f64::consts::FRAC_PI_4 * self.piston_diameter.powi(2)
    }

    pub fn area_b(&self) -> f64 {
        std::f64::consts::FRAC_PI_4 * (self.piston_diameter.powi(2) - self.rod_diameter.powi(2))
    }

    pub fn xml(&self) -> String {
        format!(
            r#"<machine name="rig">
  <environment>
    <gravity value="0 0 {g}"/>
    <marker name="base" xyz="0 0 0"/>
  </environment>
  <body name="mass">
    <inertial mass="{m}" inertia="10 10 10"/>
    <marker name="eye" xyz="0 0 0"/>
  </body>
  <joint name="slide" type="prismatic" parent="world.base" child="mass" axis="0 0 1" q0="{q0}" v0="{v0}"/>
  <hydraulics>
    <cylinder name="cyl" a="world.base" b="mass.eye" piston_diameter="{d}" rod_diameter="{r}"
              attachment_length="{att}" stroke_max="{smax}" {extra}/>
{circuit}
  </hydraulics>
</machine>"#,
            g = -self.gravity,
            m = self.mass,
            q0 = ATTACHMENT + self.x0,
            v0 = self.v0,
            d = self.piston_diameter,
            r = self.rod_diameter,
            att = ATTACHMENT,
            smax = self.stroke_max,
            extra = self.cylinder_attrs,
            circuit = self.circuit,
        )
    }

    pub fn model(&self) -> Model {
        let xml = self.xml();
        match Model::from_xml_str("rig.xml", &xml) {
            Ok(m) => m,
            Err(e) => panic!("rig does not load: {e}\n{xml}"),
        }
    }
}

/// Steps `seconds` with `command(t)`, checking for faults, calling `each` after each step.
pub fn run(
    model: &Model,
    data: &mut Data,
    seconds: f64,
    mut command: impl FnMut(f64) -> Command,
    mut each: impl FnMut(&Model, &Data),
) {
    let n = (seconds / model.timestep).round() as usize;
    for _ in 0..n {
        let c = command(data.time);
        step(model, data, &c);
        assert!(data.fault.is_none(), "{:?}", data.fault_message(model));
        each(model, data);
    }
}

/// A command with channel 0 at `u`.
pub fn spool(u: f64) -> Command {
    let mut c = Command::default();
    c.channels[0] = u;
    c
}

/// The slide's stroke (position minus the attachment length) and velocity.
pub fn slide(model: &Model, data: &Data) -> (f64, f64) {
    let j = &model.bodies[model.joint_body("slide").unwrap()].joint;
    (data.q()[j.q_adr] - ATTACHMENT, data.v()[j.v_adr])
}
