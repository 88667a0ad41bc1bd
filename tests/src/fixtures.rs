//! Fixtures of the model-level tests: inline machines and the neutral-command run, the
//! zigzag counter ([`Zigzags`]), the hydraulic cylinder rig ([`hydraulics`]) and the
//! free-body integrator of the contact tests ([`contact`]).

use sim_physics::model::Model;
use sim_physics::sim::{Command, Data, step};

/// Compiles a single-file machine written inline in a test.
pub fn model(xml: &str) -> Model {
    match Model::from_xml_str("inline-test.xml", xml) {
        Ok(m) => m,
        Err(e) => panic!("test model does not load: {e}"),
    }
}

/// Steps for `seconds` with a neutral command, calling `each` after every step.
pub fn run(model: &Model, data: &mut Data, seconds: f64, mut each: impl FnMut(&Model, &Data)) {
    let n = (seconds / model.timestep).round() as usize;
    let cmd = Command::default();
    for _ in 0..n {
        step(model, data, &cmd);
        assert!(data.fault.is_none(), "{:?}", data.fault_message(model));
        each(model, data);
    }
}

/// Counts step-to-step zigzags of chosen velocity coordinates: a change that reverses on
/// the next step, both changes larger than `threshold` (m/s or rad/s), the mark of an
/// explicitly coupled force at its stability limit. Feed it `data.v()` after every step.
pub struct Zigzags {
    coords: Vec<usize>,
    threshold: f64,
    prev: Vec<[f64; 2]>,
    /// Per coordinate, in the order given.
    pub counts: Vec<u32>,
}

impl Zigzags {
    pub fn new(coords: Vec<usize>, threshold: f64) -> Zigzags {
        let n = coords.len();
        Zigzags {
            coords,
            threshold,
            prev: vec![[0.0; 2]; n],
            counts: vec![0; n],
        }
    }

    /// Records one step's velocities; counts only when `count` (e.g. after settling).
    pub fn record(&mut self, v: &[f64], count: bool) {
        for (k, &i) in self.coords.iter().enumerate() {
            let [p0, p1] = self.prev[k];
            let (a, b) = (p1 - p0, v[i] - p1);
            if count && a * b < 0.0 && a.abs().min(b.abs()) > self.threshold {
                self.counts[k] += 1;
            }
            self.prev[k] = [p1, v[i]];
        }
    }

    pub fn total(&self) -> u32 {
        self.counts.iter().sum()
    }
}

/// A test rig for the hydraulics tests: a mass on a vertical prismatic slide, pushed by a
/// cylinder from a world pin under it, with the circuit given as XML.
pub mod hydraulics {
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
}

/// A tiny rigid-body integrator for the contact validation tests: free bodies under gravity
/// and the wrenches of `contact::step`, semi-implicit Euler at the solver's 1 ms step. The
/// multibody core gets the same wrenches through `Data::body_force` once the stage is wired.
pub mod contact {
    use nalgebra::{Matrix3, Rotation3, Vector3};
    use sim_physics::contact::{self, Bodies, ContactData, ContactModel};
    use sim_physics::mbs::spatial::{Force, Motion};

    /// A free rigid body, body frame at its centre of mass.
    #[derive(Debug, Clone)]
    pub struct Body {
        pub mass: f64,
        /// Inertia about the centre of mass, body axes.
        pub inertia: Matrix3<f64>,
        pub pos: Vector3<f64>,
        pub rot: Matrix3<f64>,
        /// Velocity of the centre of mass and angular velocity, world.
        pub vel: Vector3<f64>,
        pub omega: Vector3<f64>,
        /// Moves only as the test prescribes (no integration).
        pub kinematic: bool,
    }

    impl Body {
        pub fn free_box(mass: f64, half: Vector3<f64>, pos: Vector3<f64>) -> Body {
            let (a, b, c) = (2.0 * half.x, 2.0 * half.y, 2.0 * half.z);
            let inertia = Matrix3::from_diagonal(&Vector3::new(
                mass * (b * b + c * c) / 12.0,
                mass * (a * a + c * c) / 12.0,
                mass * (a * a + b * b) / 12.0,
            ));
            Body {
                mass,
                inertia,
                pos,
                rot: Matrix3::identity(),
                vel: Vector3::zeros(),
                omega: Vector3::zeros(),
                kinematic: false,
            }
        }

        pub fn ball(mass: f64, radius: f64, pos: Vector3<f64>) -> Body {
            let i = 0.4 * mass * radius * radius;
            Body {
                inertia: Matrix3::from_diagonal_element(i),
                ..Body::free_box(mass, Vector3::repeat(radius), pos)
            }
        }

        pub fn kinematic(pos: Vector3<f64>, rot: Matrix3<f64>) -> Body {
            Body {
                kinematic: true,
                rot,
                ..Body::free_box(1.0, Vector3::repeat(1.0), pos)
            }
        }

        /// The twist in the simulator's convention: angular velocity and the velocity of the
        /// body point at the world origin.
        pub fn twist(&self) -> Motion {
            Motion {
                ang: self.omega,
                lin: self.vel - self.omega.cross(&self.pos),
            }
        }

        /// Semi-implicit Euler with the wrench about the world origin plus gravity.
        pub fn integrate(&mut self, w: &Force, gravity: &Vector3<f64>, h: f64) {
            if self.kinematic {
                self.pos += self.vel * h;
                if self.omega.norm() > 0.0 {
                    self.rot = Rotation3::new(self.omega * h).matrix() * self.rot;
                }
                return;
            }
            let f = w.lin;
            let torque_com = w.ang - self.pos.cross(&f);
            self.vel += (f / self.mass + gravity) * h;
            let iw = self.rot * self.inertia * self.rot.transpose();
            let gyro = self.omega.cross(&(iw * self.omega));
            self.omega += iw.try_inverse().unwrap() * (torque_com - gyro) * h;
            self.pos += self.vel * h;
            let r = Rotation3::new(self.omega * h).matrix() * self.rot;
            self.rot = Rotation3::from_matrix(&r).into_inner();
        }
    }

    /// Body slices as `Data` holds them, body 0 the world.
    pub struct World {
        pub bodies: Vec<Body>,
        pub rot: Vec<Matrix3<f64>>,
        pub pos: Vec<Vector3<f64>>,
        pub twist: Vec<Motion>,
        pub force: Vec<Force>,
        pub gravity: Vector3<f64>,
        pub time: f64,
    }

    impl World {
        pub fn new(bodies: Vec<Body>, gravity: Vector3<f64>) -> World {
            let n = bodies.len() + 1;
            let mut w = World {
                bodies,
                rot: vec![Matrix3::identity(); n],
                pos: vec![Vector3::zeros(); n],
                twist: vec![Motion::ZERO; n],
                force: vec![Force::ZERO; n],
                gravity,
                time: 0.0,
            };
            w.sync();
            w
        }

        fn sync(&mut self) {
            for (i, b) in self.bodies.iter().enumerate() {
                self.rot[i + 1] = b.rot;
                self.pos[i + 1] = b.pos;
                self.twist[i + 1] = b.twist();
            }
        }

        /// Body `i` (1-based, as the contact model indexes it).
        pub fn body(&self, i: usize) -> &Body {
            &self.bodies[i - 1]
        }

        pub fn body_mut(&mut self, i: usize) -> &mut Body {
            &mut self.bodies[i - 1]
        }

        /// Contact stage, then integration. `extra` adds test loads (body index, wrench).
        pub fn step(
            &mut self,
            model: &ContactModel,
            data: &mut ContactData,
            h: f64,
            extra: &[(usize, Force)],
        ) {
            self.sync();
            self.force.fill(Force::ZERO);
            let bodies = Bodies {
                rot: &self.rot,
                pos: &self.pos,
                twist: &self.twist,
            };
            contact::step(model, data, &bodies, self.time, h, &mut self.force);
            for (i, w) in extra {
                self.force[*i].add(w);
            }
            for (i, b) in self.bodies.iter_mut().enumerate() {
                b.integrate(&self.force[i + 1], &self.gravity, h);
            }
            self.time += h;
            self.sync();
        }
    }
}
