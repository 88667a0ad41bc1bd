//! Spatial vectors in "static" world coordinates, the kinematic basis of the semi-recursive
//! method (García de Jalón's formulation behind both seed papers).
//!
//! A body's twist is its angular velocity `ω` and the velocity `v_O` of the body point that
//! momentarily coincides with the world origin. In these coordinates twists add along the
//! tree (`V_child = V_parent + Σ b_k ż_k`), so the columns `b_k` of the velocity
//! transformation `R` (harvester eq. 12) are the same for every descendant of a joint, and
//! `R^T M R` (eq. 15) reduces to a backward sum of body inertias. Forces pair with twists as
//! wrenches: the moment about the world origin and the force.

use nalgebra::{Matrix3, Vector3};

/// A twist or a joint column of `R`: angular part and origin-point linear part.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Motion {
    pub ang: Vector3<f64>,
    pub lin: Vector3<f64>,
}

/// A wrench: moment about the world origin and force. Also a constraint-row covector.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Force {
    pub ang: Vector3<f64>,
    pub lin: Vector3<f64>,
}

/// Rigid-body inertia about the world origin, world axes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inertia {
    pub mass: f64,
    /// Mass times the centre of mass position.
    pub first_moment: Vector3<f64>,
    /// Rotational inertia about the world origin.
    pub about_origin: Matrix3<f64>,
}

impl Default for Inertia {
    fn default() -> Self {
        Inertia::ZERO
    }
}

impl Motion {
    pub const ZERO: Motion = Motion {
        ang: Vector3::new(0.0, 0.0, 0.0),
        lin: Vector3::new(0.0, 0.0, 0.0),
    };

    /// Rotation about a unit axis `u` through the point `o`.
    #[inline]
    pub fn rotation(u: Vector3<f64>, o: &Vector3<f64>) -> Motion {
        Motion {
            ang: u,
            lin: o.cross(&u),
        }
    }

    /// Translation along `u`.
    #[inline]
    pub fn translation(u: Vector3<f64>) -> Motion {
        Motion {
            ang: Vector3::zeros(),
            lin: u,
        }
    }

    /// Velocity of the body point at world position `p`.
    #[inline]
    pub fn point_velocity(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.lin + self.ang.cross(p)
    }

    /// Motion cross product `self ×m m`: the rate of change of a motion vector `m`
    /// fixed in a body moving with twist `self`.
    #[inline]
    pub fn cross_motion(&self, m: &Motion) -> Motion {
        Motion {
            ang: self.ang.cross(&m.ang),
            lin: self.ang.cross(&m.lin) + self.lin.cross(&m.ang),
        }
    }

    /// Force cross product `self ×f f`.
    #[inline]
    pub fn cross_force(&self, f: &Force) -> Force {
        Force {
            ang: self.ang.cross(&f.ang) + self.lin.cross(&f.lin),
            lin: self.ang.cross(&f.lin),
        }
    }

    /// Power of a wrench on this twist (or a covector row times this column).
    #[inline]
    pub fn dot(&self, f: &Force) -> f64 {
        self.ang.dot(&f.ang) + self.lin.dot(&f.lin)
    }

    #[inline]
    pub fn scaled(&self, s: f64) -> Motion {
        Motion {
            ang: self.ang * s,
            lin: self.lin * s,
        }
    }

    #[inline]
    pub fn add_scaled(&mut self, m: &Motion, s: f64) {
        self.ang += m.ang * s;
        self.lin += m.lin * s;
    }

    #[inline]
    pub fn is_finite(&self) -> bool {
        self.ang
            .iter()
            .chain(self.lin.iter())
            .all(|x| x.is_finite())
    }
}

impl Force {
    pub const ZERO: Force = Force {
        ang: Vector3::new(0.0, 0.0, 0.0),
        lin: Vector3::new(0.0, 0.0, 0.0),
    };

    /// A force `f` acting at the world point `p`.
    #[inline]
    pub fn at_point(f: Vector3<f64>, p: &Vector3<f64>) -> Force {
        Force {
            ang: p.cross(&f),
            lin: f,
        }
    }

    /// A pure torque.
    #[inline]
    pub fn torque(t: Vector3<f64>) -> Force {
        Force {
            ang: t,
            lin: Vector3::zeros(),
        }
    }

    /// Covector of `e · v_p`, the velocity of the body point `p` along `e`.
    #[inline]
    pub fn point_along(p: &Vector3<f64>, e: &Vector3<f64>) -> Force {
        Force {
            ang: p.cross(e),
            lin: *e,
        }
    }

    #[inline]
    pub fn add(&mut self, f: &Force) {
        self.ang += f.ang;
        self.lin += f.lin;
    }

    #[inline]
    pub fn sub(&mut self, f: &Force) {
        self.ang -= f.ang;
        self.lin -= f.lin;
    }

    #[inline]
    pub fn neg(&self) -> Force {
        Force {
            ang: -self.ang,
            lin: -self.lin,
        }
    }
}

impl Inertia {
    pub const ZERO: Inertia = Inertia {
        mass: 0.0,
        first_moment: Vector3::new(0.0, 0.0, 0.0),
        about_origin: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    };

    /// From mass, world centre of mass and the inertia about the centre in world axes.
    #[inline]
    pub fn from_com(mass: f64, com: &Vector3<f64>, inertia_com: &Matrix3<f64>) -> Inertia {
        let c = com;
        // Parallel axis: J_O = J_c + m (|c|² I - c cᵀ).
        let cc = c.dot(c);
        let mut j = *inertia_com;
        j[(0, 0)] += mass * (cc - c.x * c.x);
        j[(1, 1)] += mass * (cc - c.y * c.y);
        j[(2, 2)] += mass * (cc - c.z * c.z);
        let (xy, xz, yz) = (mass * c.x * c.y, mass * c.x * c.z, mass * c.y * c.z);
        j[(0, 1)] -= xy;
        j[(1, 0)] -= xy;
        j[(0, 2)] -= xz;
        j[(2, 0)] -= xz;
        j[(1, 2)] -= yz;
        j[(2, 1)] -= yz;
        Inertia {
            mass,
            first_moment: c * mass,
            about_origin: j,
        }
    }

    /// Momentum wrench `M̄ V`.
    #[inline]
    pub fn mul(&self, m: &Motion) -> Force {
        Force {
            ang: self.about_origin * m.ang + self.first_moment.cross(&m.lin),
            lin: m.lin * self.mass - self.first_moment.cross(&m.ang),
        }
    }

    #[inline]
    pub fn add(&mut self, o: &Inertia) {
        self.mass += o.mass;
        self.first_moment += o.first_moment;
        self.about_origin += o.about_origin;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inertia_mul_matches_kinetic_energy_of_com_form() {
        let m = 3.0;
        let c = Vector3::new(0.4, -1.2, 2.0);
        let jc = Matrix3::new(2.0, 0.1, 0.0, 0.1, 3.0, 0.2, 0.0, 0.2, 4.0);
        let inertia = Inertia::from_com(m, &c, &jc);
        let v = Motion {
            ang: Vector3::new(0.3, -0.7, 1.1),
            lin: Vector3::new(-2.0, 0.5, 0.25),
        };
        let vc = v.point_velocity(&c);
        let t_ref = 0.5 * m * vc.dot(&vc) + 0.5 * v.ang.dot(&(jc * v.ang));
        let t = 0.5 * v.dot(&inertia.mul(&v));
        assert!((t - t_ref).abs() < 1e-12 * t_ref.abs(), "{t} vs {t_ref}");
    }
}
