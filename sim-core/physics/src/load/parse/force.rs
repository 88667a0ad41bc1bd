//! Force elements: `<spring_damper>`, `<force>`/`<torque>` (with a `<schedule>`) and
//! `<servo>`.

use super::El;
use crate::load::error::{ErrorKind, LoadError};
use crate::load::spec::*;

pub(super) fn read_spring_damper(child: &El<'_>) -> Result<SpringDamperSpec, LoadError> {
    child.check(
        &["name", "a", "b", "stiffness", "damping", "rest_length"],
        &[],
    )?;
    Ok(SpringDamperSpec {
        name: child.ident("name")?,
        a: child.str("a")?.trim().to_string(),
        b: child.str("b")?.trim().to_string(),
        stiffness: child.nonneg_or("stiffness", 0.0)?,
        damping: child.nonneg_or("damping", 0.0)?,
        rest_length: {
            let v = child.opt_f64("rest_length")?;
            child.check_opt("rest_length", v, |x| x >= 0.0, "must be >= 0")?
        },
        source: child.source(),
    })
}

/// `<force>` or `<torque>`.
pub(super) fn read_load(child: &El<'_>) -> Result<LoadSpec, LoadError> {
    child.check(&["name", "marker", "value", "frame"], &["schedule"])?;
    let local = match child.opt_str("frame").unwrap_or("world") {
        "world" => false,
        "local" => true,
        other => {
            return Err(child.err(ErrorKind::Invalid(format!(
                "frame '{other}' is not world or local"
            ))));
        }
    };
    let schedule = match child.optional_child("schedule")? {
        None => None,
        Some(s) => Some(read_schedule(&s)?),
    };
    Ok(LoadSpec {
        name: child.ident("name")?,
        marker: child.str("marker")?.trim().to_string(),
        torque: child.name() == "torque",
        value: child
            .vec3("value")?
            .ok_or_else(|| child.err(ErrorKind::MissingAttribute("value")))?,
        local,
        schedule,
        source: child.source(),
    })
}

fn read_schedule(s: &El<'_>) -> Result<ScheduleSpec, LoadError> {
    s.check(&["times", "values"], &[])?;
    let times = s
        .list("times")?
        .ok_or_else(|| s.err(ErrorKind::MissingAttribute("times")))?;
    let values = s
        .list("values")?
        .ok_or_else(|| s.err(ErrorKind::MissingAttribute("values")))?;
    if times.is_empty() {
        return Err(s.err(ErrorKind::Invalid("'times' is empty".into())));
    }
    if times.len() != values.len() {
        return Err(s.err(ErrorKind::WrongLength {
            attribute: "values".into(),
            expected: times.len(),
            found: values.len(),
        }));
    }
    if times.windows(2).any(|w| w[1] <= w[0]) {
        return Err(s.err(ErrorKind::Invalid(
            "'times' must be strictly increasing".into(),
        )));
    }
    Ok(ScheduleSpec { times, values })
}

pub(super) fn read_servo(child: &El<'_>) -> Result<ServoSpec, LoadError> {
    child.check(
        &[
            "name",
            "joint",
            "coordinate",
            "channel",
            "max_speed",
            "gain",
            "max_effort",
        ],
        &[],
    )?;
    let channel = child.usize_or("channel", 0)?;
    if channel >= crate::data::MAX_CHANNELS {
        return Err(child.err(ErrorKind::OutOfRange {
            attribute: "channel".into(),
            value: channel as f64,
            requirement: "must be below MAX_CHANNELS (16)",
        }));
    }
    Ok(ServoSpec {
        name: child.ident("name")?,
        joint: child.ident("joint")?,
        coordinate: child.usize_or("coordinate", 0)?,
        channel,
        max_speed: child.positive("max_speed")?,
        gain: child.positive("gain")?,
        max_effort: child.positive("max_effort")?,
        source: child.source(),
    })
}
