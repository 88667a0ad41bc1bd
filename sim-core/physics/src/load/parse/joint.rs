//! `<joint>` with its `<limit>`s and `<spring>`s (tree and cut joints), and `<driver>`.

use super::El;
use crate::load::error::{ErrorKind, LoadError};
use crate::load::limits::MAX_LENGTH;
use crate::load::spec::*;
use nalgebra::Vector3;

pub(super) fn read_joint(j: &El<'_>) -> Result<JointSpec, LoadError> {
    j.check(
        &[
            "name", "type", "parent", "child", "axis", "axis2", "q0", "v0", "cut", "alpha", "xi",
            "omega", "length",
        ],
        &["limit", "spring"],
    )?;
    let name = j.ident("name")?;
    let type_name = j.str("type")?;
    let kind = JointKind::from_name(type_name).ok_or_else(|| {
        j.err(ErrorKind::Invalid(format!(
            "joint type '{type_name}' is not one of {}",
            JointKind::NAMES.join(", ")
        )))
    })?;
    let cut = j.bool_or("cut", false)?;
    if cut && kind == JointKind::Free {
        return Err(j.err(ErrorKind::Invalid(
            "a free joint constrains nothing and cannot be a cut joint".into(),
        )));
    }
    if !cut && kind == JointKind::Distance {
        return Err(j.err(ErrorKind::Invalid(
            "a distance joint exists only as a cut joint (cut=\"true\")".into(),
        )));
    }
    if !cut && (j.has("alpha") || j.has("xi") || j.has("omega") || j.has("length")) {
        return Err(j.err(ErrorKind::Invalid(
            "'alpha', 'xi', 'omega' and 'length' belong to cut joints only".into(),
        )));
    }
    let axis = j.axis_or("axis", Vector3::z())?;
    let axis2_default = if kind == JointKind::Universal {
        Vector3::y()
    } else {
        Vector3::x()
    };
    let axis2 = j.axis_or("axis2", axis2_default)?;
    if kind == JointKind::Universal && axis.cross(&axis2).norm() < 1e-6 {
        return Err(j.err(ErrorKind::Invalid(
            "a universal joint's 'axis' and 'axis2' must not be parallel".into(),
        )));
    }
    let nq = if cut { 0 } else { kind.nq() };
    let nv = if cut { 0 } else { kind.nv() };
    let q0 = match j.list("q0")? {
        None => Vec::new(),
        Some(v) if v.len() == nq => v,
        Some(v) => {
            return Err(j.err(ErrorKind::WrongLength {
                attribute: "q0".into(),
                expected: nq,
                found: v.len(),
            }));
        }
    };
    let v0 = match j.list("v0")? {
        None => Vec::new(),
        Some(v) if v.len() == nv => v,
        Some(v) => {
            return Err(j.err(ErrorKind::WrongLength {
                attribute: "v0".into(),
                expected: nv,
                found: v.len(),
            }));
        }
    };
    // Bounded so that the initial configuration is one the step can start from: positions
    // within the loader's MAX_LENGTH (angles too), speeds below the runaway speed.
    if let Some(&x) = q0.iter().find(|x| x.abs() > MAX_LENGTH) {
        return Err(j.range_err(
            "q0",
            x,
            "each coordinate must lie within ±1e4 m or rad (the loader's MAX_LENGTH)",
        ));
    }
    if let Some(&x) = v0.iter().find(|x| x.abs() > crate::data::RUNAWAY_SPEED) {
        return Err(j.range_err(
            "v0",
            x,
            "each velocity must lie within ±1e4 m/s or rad/s (the loader's bound, the step's runaway speed)",
        ));
    }
    let scalar = !cut && kind.scalar_coordinates();
    let ncoord = if scalar { nv } else { 0 };
    let mut limits = vec![None; ncoord];
    let mut springs = vec![None; ncoord];
    for c in j.children() {
        if !scalar {
            return Err(c.err(ErrorKind::Invalid(format!(
                "<{}> needs a tree joint with scalar coordinates (revolute, prismatic, cylindrical, universal)",
                c.name()
            ))));
        }
        let coord = c.usize_or("coordinate", 0)?;
        if coord >= ncoord {
            return Err(c.err(ErrorKind::OutOfRange {
                attribute: "coordinate".into(),
                value: coord as f64,
                requirement: "must name one of the joint's coordinates (from 0)",
            }));
        }
        match c.name() {
            "limit" => {
                c.check(
                    &["coordinate", "lower", "upper", "stiffness", "damping"],
                    &[],
                )?;
                let lower = c.f64("lower")?;
                let upper = c.f64("upper")?;
                if lower >= upper {
                    return Err(c.err(ErrorKind::Invalid(format!(
                        "lower limit {lower} is not below upper limit {upper}"
                    ))));
                }
                if limits[coord].is_some() {
                    return Err(c.err(ErrorKind::Invalid(
                        "a second <limit> for the same coordinate".into(),
                    )));
                }
                limits[coord] = Some(LimitSpec {
                    lower,
                    upper,
                    stiffness: c.positive("stiffness")?,
                    damping: c.nonneg_or("damping", 0.0)?,
                });
            }
            _ => {
                c.check(&["coordinate", "stiffness", "damping", "rest"], &[])?;
                if springs[coord].is_some() {
                    return Err(c.err(ErrorKind::Invalid(
                        "a second <spring> for the same coordinate".into(),
                    )));
                }
                springs[coord] = Some(JointSpringSpec {
                    stiffness: c.nonneg_or("stiffness", 0.0)?,
                    damping: c.nonneg_or("damping", 0.0)?,
                    rest: c.f64_or("rest", 0.0)?,
                });
            }
        }
    }
    let length = j.opt_f64("length")?;
    Ok(JointSpec {
        name,
        kind,
        parent: j.str("parent")?.trim().to_string(),
        child: j.str("child")?.trim().to_string(),
        axis,
        axis2,
        q0,
        v0,
        cut,
        penalty: read_penalty(j)?,
        length: j.check_opt("length", length, |x| x > 0.0, "must be > 0")?,
        limits,
        springs,
        source: j.source(),
    })
}

pub(super) fn read_driver(child: &El<'_>) -> Result<DriverSpec, LoadError> {
    child.check(
        &[
            "name",
            "joint",
            "coordinate",
            "speed",
            "alpha",
            "xi",
            "omega",
        ],
        &[],
    )?;
    Ok(DriverSpec {
        name: child.ident("name")?,
        joint: child.ident("joint")?,
        coordinate: child.usize_or("coordinate", 0)?,
        speed: child.f64_or("speed", 0.0)?,
        penalty: read_penalty(child)?,
        source: child.source(),
    })
}

pub(super) fn read_penalty(s: &El<'_>) -> Result<PenaltySpec, LoadError> {
    let xi = s.opt_f64("xi")?;
    Ok(PenaltySpec {
        alpha: s.opt_positive("alpha")?,
        xi: s.check_opt("xi", xi, |x| x >= 0.0, "must be >= 0")?,
        omega: s.opt_positive("omega")?,
    })
}
