//! A tiny rigid-body integrator for the contact validation tests: free bodies under gravity
//! and the wrenches of `contact::step`, semi-implicit Euler at the solver's 1 ms step. The
//! multibody core gets the same wrenches through `Data::body_force` once the stage is wired.

#![allow(dead_code)]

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
