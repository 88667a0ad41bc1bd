//! `<hydraulics>`: `<fluid>`, volumes and hoses, tanks, signals, valves, restrictors,
//! pumps, the engine, cylinders and motors, and the `<connect>`s between their ports.

use super::El;
use crate::load::error::{ErrorKind, LoadError};
use crate::load::limits::MAX_HYDRAULIC_ELEMENTS;
use crate::load::spec::*;

const HYDRAULICS_CHILDREN: &[&str] = &[
    "fluid",
    "volume",
    "hose",
    "tank",
    "signal",
    "valve",
    "orifice",
    "relief",
    "check",
    "counterbalance",
    "pump",
    "engine",
    "cylinder",
    "motor",
    "connect",
];

/// `<hydraulics>`: the circuit's elements and connections, merged into `spec.hydraulics`.
pub(super) fn read_hydraulics(el: &El<'_>, spec: &mut MachineSpec) -> Result<(), LoadError> {
    use crate::hydraulics::{self as hy, OilModel};
    el.check(&["name"], HYDRAULICS_CHILDREN)?;
    let hs = &mut spec.hydraulics;
    if hs.source.is_none() {
        hs.source = Some(el.source());
    }
    for c in el.children() {
        if hs.elements.len() >= MAX_HYDRAULIC_ELEMENTS
            || hs.connects.len() >= 4 * MAX_HYDRAULIC_ELEMENTS
        {
            return Err(c.err(ErrorKind::Invalid(format!(
                "more than {MAX_HYDRAULIC_ELEMENTS} hydraulic elements or {} connections (the loader's limits)",
                4 * MAX_HYDRAULIC_ELEMENTS
            ))));
        }
        let kind = match c.name() {
            "connect" => {
                c.check(&["from", "to"], &[])?;
                hs.connects.push(ConnectSpec {
                    from: c.str("from")?.trim().to_string(),
                    to: c.str("to")?.trim().to_string(),
                    source: c.source(),
                });
                continue;
            }
            "fluid" => {
                c.check(
                    &[
                        "bulk_modulus",
                        "model",
                        "reference_pressure",
                        "laminar_pressure",
                        "min_pressure",
                    ],
                    &[],
                )?;
                if let Some((_, first)) = &hs.fluid {
                    return Err(c.err(ErrorKind::Invalid(format!(
                        "<fluid> may appear only once in a machine (first at {})",
                        first.at()
                    ))));
                }
                let d = hy::Fluid::default();
                let model = match c.opt_str("model").unwrap_or("constant") {
                    "constant" => OilModel::Constant,
                    "entrained_air" => OilModel::EntrainedAir {
                        reference_pressure: c.positive_or("reference_pressure", 28e6)?,
                    },
                    other => {
                        return Err(c.attr_invalid(
                            "model",
                            format!("oil model '{other}' is not one of constant, entrained_air"),
                        ));
                    }
                };
                if model == OilModel::Constant && c.has("reference_pressure") {
                    return Err(c.attr_invalid(
                        "reference_pressure",
                        "'reference_pressure' belongs to model=\"entrained_air\"".into(),
                    ));
                }
                let fluid = hy::Fluid {
                    bulk_modulus: c.positive_or("bulk_modulus", d.bulk_modulus)?,
                    model,
                    laminar_pressure: c.positive_or("laminar_pressure", d.laminar_pressure)?,
                    min_pressure: c.f64_or("min_pressure", d.min_pressure)?,
                };
                hs.fluid = Some((fluid, c.source()));
                continue;
            }
            "volume" | "hose" => read_volume(&c)?,
            "tank" => {
                c.check(&["name", "pressure"], &[])?;
                HydraulicKind::Tank(c.f64_or("pressure", 0.0)?)
            }
            "signal" => {
                c.check(&["name"], &[])?;
                HydraulicKind::Signal
            }
            "valve" => read_valve(&c)?,
            "orifice" => {
                c.check(
                    &[
                        "name",
                        "cv",
                        "length",
                        "inner_diameter",
                        "friction_factor",
                        "density",
                    ],
                    &[],
                )?;
                let line = ["length", "inner_diameter", "friction_factor", "density"]
                    .into_iter()
                    .find(|a| c.has(a));
                let cv = match (c.has("cv"), line) {
                    (true, Some(a)) => {
                        return Err(c.attr_invalid(
                            a,
                            "give an orifice either 'cv' or a line's 'length' and 'inner_diameter', not both".into(),
                        ));
                    }
                    (true, None) => c.positive("cv")?,
                    (false, _) => hy::restrictor::line_cv(
                        c.positive("length")?,
                        c.positive("inner_diameter")?,
                        c.positive_or("friction_factor", 0.04)?,
                        c.positive_or("density", 870.0)?,
                    ),
                };
                HydraulicKind::Orifice(hy::restrictor::Orifice { cv })
            }
            "counterbalance" => {
                c.check(
                    &["name", "cv", "setting", "pilot_ratio", "opening_range"],
                    &[],
                )?;
                HydraulicKind::Counterbalance(hy::counterbalance::Params {
                    cv: c.positive("cv")?,
                    setting: c.positive("setting")?,
                    pilot_ratio: c.positive("pilot_ratio")?,
                    opening_range: c.positive_or("opening_range", 2e6)?,
                })
            }
            "relief" => {
                c.check(&["name", "setting", "rated_flow", "override"], &[])?;
                HydraulicKind::Relief(hy::relief::Params {
                    setting: c.positive("setting")?,
                    rated_flow: c.positive("rated_flow")?,
                    pressure_override: c.positive("override")?,
                })
            }
            "check" => {
                c.check(&["name", "cv", "cracking_pressure"], &[])?;
                HydraulicKind::Check(hy::check::Params {
                    cv: c.positive("cv")?,
                    cracking_pressure: c.nonneg_or("cracking_pressure", 0.0)?,
                })
            }
            "pump" => read_pump(&c)?,
            "engine" => read_engine(&c)?,
            "cylinder" => read_cylinder(&c)?,
            "motor" => {
                c.check(
                    &[
                        "name",
                        "joint",
                        "coordinate",
                        "displacement",
                        "ratio",
                        "efficiency",
                        "leakage",
                        "viscous_damping",
                        "stick_speed",
                        "port_volume",
                    ],
                    &[],
                )?;
                HydraulicKind::Motor {
                    joint: c.ident("joint")?,
                    coordinate: c.usize_or("coordinate", 0)?,
                    params: hy::motor::Params {
                        displacement: c.positive("displacement")?,
                        ratio: c.positive_or("ratio", 1.0)?,
                        efficiency: c.fraction_or("efficiency", 1.0)?,
                        leakage: c.nonneg_or("leakage", 0.0)?,
                        viscous_damping: c.nonneg_or("viscous_damping", 0.0)?,
                        stick_speed: c.positive_or("stick_speed", 0.1)?,
                        port_volume: c.nonneg_or("port_volume", 0.0)?,
                    },
                }
            }
            other => {
                return Err(c.err(ErrorKind::UnknownElement {
                    found: other.to_string(),
                    allowed: HYDRAULICS_CHILDREN,
                }));
            }
        };
        hs.elements.push(HydraulicElementSpec {
            name: c.ident("name")?,
            kind,
            source: c.source(),
        });
    }
    Ok(())
}

fn read_volume(c: &El<'_>) -> Result<HydraulicKind, LoadError> {
    let hose = c.name() == "hose";
    if hose {
        c.check(
            &[
                "name",
                "volume",
                "length",
                "inner_diameter",
                "wall_bulk_modulus",
                "initial_pressure",
            ],
            &[],
        )?;
    } else {
        c.check(
            &["name", "volume", "wall_bulk_modulus", "initial_pressure"],
            &[],
        )?;
    }
    let volume = if hose && (c.has("length") || c.has("inner_diameter")) {
        if c.has("volume") {
            return Err(c.err(ErrorKind::Invalid(
                "give a hose either 'volume' or 'length' and 'inner_diameter', not both".into(),
            )));
        }
        let l = c.positive("length")?;
        let d = c.positive("inner_diameter")?;
        std::f64::consts::FRAC_PI_4 * d * d * l
    } else {
        c.positive("volume")?
    };
    Ok(HydraulicKind::Volume(crate::hydraulics::Volume {
        name: c.ident("name")?,
        volume,
        wall_bulk_modulus: c.opt_positive("wall_bulk_modulus")?,
        initial_pressure: c.opt_f64("initial_pressure")?,
    }))
}

fn read_valve(c: &El<'_>) -> Result<HydraulicKind, LoadError> {
    use crate::hydraulics::valve::{Centre, Params};
    c.check(
        &[
            "name",
            "type",
            "spool",
            "channel",
            "tau",
            "cv",
            "cv_pa",
            "cv_pb",
            "cv_at",
            "cv_bt",
            "cv_centre",
            "deadband",
            "compensated",
            "compensation",
            "margin",
            "ls",
        ],
        &["edge"],
    )?;
    let ty = c.opt_str("type").unwrap_or("4/3");
    if ty != "4/3" {
        return Err(c.attr_invalid(
            "type",
            format!("valve type '{ty}' is not supported (only 4/3)"),
        ));
    }
    let spool = c.opt_str("spool").unwrap_or("closed_centre");
    let centre = Centre::from_name(spool).ok_or_else(|| {
        c.attr_invalid(
            "spool",
            format!("spool '{spool}' is not one of {}", Centre::NAMES.join(", ")),
        )
    })?;
    let all = c.opt_positive("cv")?;
    let path_cv = |name: &'static str| -> Result<f64, LoadError> {
        match (c.opt_positive(name)?, all) {
            (Some(v), _) | (None, Some(v)) => Ok(v),
            (None, None) => Err(c.err(ErrorKind::Invalid(format!(
                "missing '{name}' (or 'cv' for every metering edge)"
            )))),
        }
    };
    let cv_centre = match (centre, c.opt_positive("cv_centre")?) {
        (Centre::Closed, Some(_)) => {
            return Err(c.attr_invalid(
                "cv_centre",
                "'cv_centre' belongs to open_centre and tandem_centre spools".into(),
            ));
        }
        (Centre::Closed, None) => 0.0,
        (_, Some(v)) => v,
        (_, None) => all.ok_or_else(|| {
            c.err(ErrorKind::Invalid(format!(
                "missing 'cv_centre' (or 'cv') for the centre passage of a {spool} spool"
            )))
        })?,
    };
    let deadband = c.f64_or("deadband", 0.0)?;
    if !(0.0..1.0).contains(&deadband) {
        return Err(c.range_err("deadband", deadband, "must be in [0, 1)"));
    }
    let compensated = c.bool_or("compensated", false)?;
    let margin = c.opt_positive("margin")?;
    let compensator_margin = match (compensated, margin) {
        (true, Some(m)) => Some(m),
        (true, None) => return Err(c.err(ErrorKind::MissingAttribute("margin"))),
        (false, Some(_)) => {
            return Err(c.attr_invalid(
                "margin",
                "'margin' belongs to compensated=\"true\" valves".into(),
            ));
        }
        (false, None) => None,
    };
    let post_compensated = match c.opt_str("compensation") {
        None | Some("pre") => false,
        Some("post") => true,
        Some(other) => {
            return Err(c.attr_invalid(
                "compensation",
                format!("compensation '{other}' is not one of pre, post"),
            ));
        }
    };
    let load_sensing = c.bool_or("ls", false)?;
    if post_compensated && (compensator_margin.is_none() || !load_sensing) {
        return Err(c.attr_invalid(
            "compensation",
            "compensation=\"post\" (flow sharing) needs compensated=\"true\" and ls=\"true\": the compensator is loaded by the LS line".into(),
        ));
    }
    let edges = read_edges(c)?;
    Ok(HydraulicKind::Valve(Box::new(Params {
        edges,
        post_compensated,
        channel: c.channel()?,
        tau: c.positive("tau")?,
        centre,
        cv_pa: path_cv("cv_pa")?,
        cv_pb: path_cv("cv_pb")?,
        cv_at: path_cv("cv_at")?,
        cv_bt: path_cv("cv_bt")?,
        cv_centre,
        deadband,
        compensator_margin,
        load_sensing,
    })))
}

/// The `<edge path=".." stroke=".." opening=".."/>` children of a valve: at most one curve
/// per metering edge.
fn read_edges(c: &El<'_>) -> Result<[Option<crate::hydraulics::valve::EdgeCurve>; 4], LoadError> {
    use crate::hydraulics::valve::EdgeCurve;
    const PATHS: [&str; 4] = ["pa", "pb", "at", "bt"];
    let mut edges = [None; 4];
    for e in c.children_named("edge") {
        e.check(&["path", "stroke", "opening"], &[])?;
        let path = e.str("path")?;
        let k = PATHS.iter().position(|p| *p == path).ok_or_else(|| {
            e.attr_invalid(
                "path",
                format!("path '{path}' is not one of {}", PATHS.join(", ")),
            )
        })?;
        if edges[k].is_some() {
            return Err(e.attr_invalid(
                "path",
                format!("path '{path}' has a curve already: one <edge> per metering edge"),
            ));
        }
        let stroke = e
            .list("stroke")?
            .ok_or_else(|| e.err(ErrorKind::MissingAttribute("stroke")))?;
        let opening = e
            .list("opening")?
            .ok_or_else(|| e.err(ErrorKind::MissingAttribute("opening")))?;
        let curve = EdgeCurve::new(&stroke, &opening).map_err(|m| {
            e.err(ErrorKind::Invalid(format!(
                "edge curve of path '{path}': {m}"
            )))
        })?;
        edges[k] = Some(curve);
    }
    Ok(edges)
}

fn read_pump(c: &El<'_>) -> Result<HydraulicKind, LoadError> {
    use crate::hydraulics::pump::{Control, Drive, Params, TorqueControl};
    c.check(
        &[
            "name",
            "type",
            "displacement",
            "speed",
            "ratio",
            "leakage",
            "efficiency",
            "margin",
            "tau",
            "max_pressure",
            "torque_limit",
            "speed_sensing",
        ],
        &[],
    )?;
    let control = match c.opt_str("type").unwrap_or("fixed") {
        "fixed" => {
            for a in ["margin", "tau", "max_pressure"] {
                if c.has(a) {
                    return Err(
                        c.attr_invalid(a, format!("'{a}' belongs to type=\"load_sensing\" pumps"))
                    );
                }
            }
            Control::Fixed
        }
        "load_sensing" => Control::LoadSensing {
            margin: c.positive("margin")?,
            tau: c.positive_or("tau", 0.05)?,
            max_pressure: c.positive("max_pressure")?,
        },
        other => {
            return Err(c.attr_invalid(
                "type",
                format!("pump type '{other}' is not one of fixed, load_sensing"),
            ));
        }
    };
    let drive = match c.opt_positive("speed")? {
        Some(speed) => {
            if c.has("ratio") {
                return Err(c.attr_invalid(
                    "ratio",
                    "a pump with a fixed 'speed' has no engine drive 'ratio'".into(),
                ));
            }
            for a in ["torque_limit", "speed_sensing"] {
                if c.has(a) {
                    return Err(c.attr_invalid(
                        a,
                        format!("'{a}' limits the torque on an engine: a pump with a fixed 'speed' has none"),
                    ));
                }
            }
            Drive::Fixed { speed }
        }
        None => Drive::Engine {
            ratio: c.positive_or("ratio", 1.0)?,
        },
    };
    Ok(HydraulicKind::Pump(Params {
        displacement: c.positive("displacement")?,
        drive,
        control,
        leakage: c.nonneg_or("leakage", 0.0)?,
        efficiency: c.fraction_or("efficiency", 1.0)?,
        torque_control: TorqueControl {
            torque_limit: c.opt_positive("torque_limit")?,
            speed_sensing: c.bool_or("speed_sensing", false)?,
        },
    }))
}

/// Strictly increasing numbers from one attribute.
fn increasing(c: &El<'_>, name: &'static str) -> Result<Vec<f64>, LoadError> {
    let v = c
        .list(name)?
        .ok_or_else(|| c.err(ErrorKind::MissingAttribute(name)))?;
    if v.is_empty() {
        return Err(c.attr_invalid(name, format!("'{name}' is empty")));
    }
    if v.windows(2).any(|w| w[1] <= w[0]) {
        return Err(c.attr_invalid(name, format!("'{name}' must be strictly increasing")));
    }
    Ok(v)
}

fn read_engine(c: &El<'_>) -> Result<HydraulicKind, LoadError> {
    use crate::hydraulics::interp::{Curve, Map};
    c.check(
        &[
            "name",
            "inertia",
            "idle_speed",
            "rated_speed",
            "max_torque",
            "governor_gain",
            "governor_integral_gain",
            "damping",
            "fuel_density",
            "droop",
            "displacement",
            "stroke",
            "fmep_constant",
            "fmep_speed",
            "fmep_piston_speed",
            "fan_power",
            "accessory_torque",
            "boost_base_fraction",
            "boost_time_constant",
        ],
        &["torque_curve", "fuel_map"],
    )?;
    let idle = c.positive("idle_speed")?;
    let rated = c.positive("rated_speed")?;
    if rated <= idle {
        return Err(c.err(ErrorKind::Invalid(format!(
            "rated_speed {rated} is not above idle_speed {idle}"
        ))));
    }
    let max_torque = match (
        c.optional_child("torque_curve")?,
        c.opt_positive("max_torque")?,
    ) {
        (Some(_), Some(_)) => {
            return Err(c.err(ErrorKind::Invalid(
                "give either 'max_torque' or a <torque_curve>, not both".into(),
            )));
        }
        (None, Some(t)) => Curve::constant(t),
        (None, None) => {
            return Err(c.err(ErrorKind::Invalid(
                "missing 'max_torque' (or a <torque_curve>)".into(),
            )));
        }
        (Some(t), None) => {
            t.check(&["speeds", "torques"], &[])?;
            let x = increasing(&t, "speeds")?;
            let y = t
                .list_of("torques", &[x.len()])?
                .ok_or_else(|| t.err(ErrorKind::MissingAttribute("torques")))?;
            if y.iter().any(|&v| v < 0.0) {
                return Err(t.attr_invalid("torques", "torques must be >= 0".into()));
            }
            Curve { x, y }
        }
    };
    let map = c
        .optional_child("fuel_map")?
        .ok_or_else(|| c.err(ErrorKind::MissingElement("fuel_map")))?;
    map.check(&["speeds", "torques", "bsfc_g_per_kwh"], &[])?;
    let x = increasing(&map, "speeds")?;
    let y = increasing(&map, "torques")?;
    let z = map
        .list_of("bsfc_g_per_kwh", &[x.len() * y.len()])?
        .ok_or_else(|| map.err(ErrorKind::MissingAttribute("bsfc_g_per_kwh")))?;
    if z.iter().any(|&v| v <= 0.0) {
        return Err(map.attr_invalid(
            "bsfc_g_per_kwh",
            "every fuel consumption must be > 0".into(),
        ));
    }
    use crate::hydraulics::engine::{Accessories, Boost, Friction};
    let friction = match (c.opt_positive("displacement")?, c.opt_positive("stroke")?) {
        (Some(displacement), Some(stroke)) => Some(Friction {
            displacement,
            stroke,
            constant: c.nonneg_or("fmep_constant", 75e3)?,
            speed_coefficient: c.nonneg_or("fmep_speed", 48e3)?,
            piston_speed_coefficient: c.nonneg_or("fmep_piston_speed", 400.0)?,
        }),
        (None, None) => {
            for a in ["fmep_constant", "fmep_speed", "fmep_piston_speed"] {
                if c.has(a) {
                    return Err(c.attr_invalid(
                        a,
                        format!("'{a}' needs the engine's 'displacement' and 'stroke'"),
                    ));
                }
            }
            None
        }
        (Some(_), None) => return Err(c.err(ErrorKind::MissingAttribute("stroke"))),
        (None, Some(_)) => return Err(c.err(ErrorKind::MissingAttribute("displacement"))),
    };
    let boost = match (
        c.opt_positive("boost_base_fraction")?,
        c.opt_positive("boost_time_constant")?,
    ) {
        (Some(f), Some(tau)) => {
            if f > 1.0 {
                return Err(c.attr_invalid(
                    "boost_base_fraction",
                    format!("boost_base_fraction {f} is not in (0, 1]"),
                ));
            }
            Some(Boost {
                base_fraction: f,
                time_constant: tau,
            })
        }
        (None, None) => None,
        (Some(_), None) => {
            return Err(c.err(ErrorKind::MissingAttribute("boost_time_constant")));
        }
        (None, Some(_)) => {
            return Err(c.err(ErrorKind::MissingAttribute("boost_base_fraction")));
        }
    };
    let droop = c.nonneg_or("droop", 0.0)?;
    if droop >= 0.5 {
        return Err(c.attr_invalid("droop", format!("droop {droop} is not below 0.5")));
    }
    Ok(HydraulicKind::Engine(crate::hydraulics::engine::Params {
        droop,
        friction,
        boost,
        accessories: Accessories {
            fan_power: c.nonneg_or("fan_power", 0.0)?,
            torque: c.nonneg_or("accessory_torque", 0.0)?,
        },
        inertia: c.positive("inertia")?,
        idle_speed: idle,
        rated_speed: rated,
        max_torque,
        governor_gain: c.positive("governor_gain")?,
        governor_integral_gain: c.nonneg_or("governor_integral_gain", 0.0)?,
        damping: c.nonneg_or("damping", 0.0)?,
        fuel_density: c.positive_or("fuel_density", 832.0)?,
        bsfc: Map { x, y, z },
    }))
}

/// The chamber wall's bulk modulus: `cylinder_bulk_modulus` as given (default 210e9, the
/// steel modulus of excavator Table 1), or from the tube's `wall_thickness` t: a thin-walled
/// closed tube of bore D in steel (E = `wall_modulus`, default 210e9; ν = 0.3) swells by
/// `ΔV/V = (p D / (t E)) (5/4 − ν)` (hoop plus axial strain), so `B_wall = t E / (D (5/4 − ν))`.
fn cylinder_wall_modulus(c: &El<'_>, bore: f64) -> Result<f64, LoadError> {
    match c.opt_positive("wall_thickness")? {
        Some(t) => {
            if c.has("cylinder_bulk_modulus") {
                return Err(c.attr_invalid(
                    "cylinder_bulk_modulus",
                    "give either 'cylinder_bulk_modulus' or the tube's 'wall_thickness', not both"
                        .into(),
                ));
            }
            let e = c.positive_or("wall_modulus", 210e9)?;
            Ok(t * e / (bore * (1.25 - 0.3)))
        }
        None => {
            if c.has("wall_modulus") {
                return Err(c.attr_invalid(
                    "wall_modulus",
                    "'wall_modulus' needs the tube's 'wall_thickness'".into(),
                ));
            }
            c.positive_or("cylinder_bulk_modulus", 210e9)
        }
    }
}

fn read_cylinder(c: &El<'_>) -> Result<HydraulicKind, LoadError> {
    use crate::hydraulics::cylinder::{Params, default_friction};
    use crate::hydraulics::interp::MonotoneSpline;
    c.check(
        &[
            "name",
            "a",
            "b",
            "piston_diameter",
            "rod_diameter",
            "piston_length",
            "attachment_length",
            "stroke_min",
            "stroke_max",
            "cylinder_bulk_modulus",
            "wall_thickness",
            "wall_modulus",
            "oil_bulk_modulus",
            "efficiency",
            "leakage",
            "leakage_pressure",
            "end_stiffness",
            "end_damping",
            "end_ramp",
            "viscous_damping",
            "stick_velocity",
            "dead_volume_a",
            "dead_volume_b",
        ],
        &["friction"],
    )?;
    let piston = c.positive("piston_diameter")?;
    let rod = c.positive("rod_diameter")?;
    if rod >= piston {
        return Err(c.attr_invalid(
            "rod_diameter",
            format!(
                "rod_diameter {rod} is not below piston_diameter {piston}: the rod-side area would be <= 0"
            ),
        ));
    }
    let stroke_min = c.nonneg_or("stroke_min", 0.0)?;
    let stroke_max = c.positive("stroke_max")?;
    if stroke_min >= stroke_max {
        return Err(c.attr_invalid(
            "stroke_min",
            format!("stroke_min {stroke_min} is not below stroke_max {stroke_max}"),
        ));
    }
    let piston_length = c.nonneg_or("piston_length", 0.0)?;
    let attachment_length = c.positive("attachment_length")?;
    if piston_length >= attachment_length {
        return Err(c.attr_invalid(
            "piston_length",
            format!(
                "piston_length {piston_length} does not fit in attachment_length {attachment_length}"
            ),
        ));
    }
    let leakage = c.nonneg_or("leakage", 0.0)?;
    let leakage_pressure = match c.opt_positive("leakage_pressure")? {
        Some(p) => p,
        None if leakage > 0.0 => {
            return Err(c.err(ErrorKind::Invalid(
                "'leakage' needs the 'leakage_pressure' it is rated at".into(),
            )));
        }
        None => 1.0,
    };
    let friction = match c.optional_child("friction")? {
        None => default_friction(),
        Some(f) => {
            f.check(&["velocities", "coefficients"], &[])?;
            let v = increasing(&f, "velocities")?;
            if v[0] != 0.0 {
                return Err(f.attr_invalid(
                    "velocities",
                    "the friction spline's velocities must start at 0".into(),
                ));
            }
            let k = f
                .list_of("coefficients", &[v.len()])?
                .ok_or_else(|| f.err(ErrorKind::MissingAttribute("coefficients")))?;
            if k.iter().any(|&x| x < 0.0) {
                return Err(
                    f.attr_invalid("coefficients", "friction coefficients must be >= 0".into())
                );
            }
            // A Stribeck curve: falling to one minimum, rising after it.
            let i_min = k
                .iter()
                .enumerate()
                .fold(0, |m, (i, x)| if *x < k[m] { i } else { m });
            if let Some(w) = (0..i_min).find(|&i| k[i + 1] > k[i]) {
                return Err(f.attr_invalid(
                    "coefficients",
                    format!(
                        "the friction spline is not monotone where it must be: it rises from {} to {} between {} and {} m/s, before its minimum at {} m/s (it must fall to one minimum, then rise)",
                        k[w], k[w + 1], v[w], v[w + 1], v[i_min]
                    ),
                ));
            }
            if let Some(w) = (i_min..k.len() - 1).find(|&i| k[i + 1] < k[i]) {
                return Err(f.attr_invalid(
                    "coefficients",
                    format!(
                        "the friction spline is not monotone where it must be: it falls from {} to {} between {} and {} m/s, after its minimum at {} m/s (it must fall to one minimum, then rise)",
                        k[w], k[w + 1], v[w], v[w + 1], v[i_min]
                    ),
                ));
            }
            MonotoneSpline::new(v, k)
        }
    };
    let area_a = std::f64::consts::FRAC_PI_4 * piston * piston;
    let area_b = std::f64::consts::FRAC_PI_4 * (piston * piston - rod * rod);
    Ok(HydraulicKind::Cylinder {
        a: c.str("a")?.trim().to_string(),
        b: c.str("b")?.trim().to_string(),
        params: Params {
            piston_diameter: piston,
            rod_diameter: rod,
            piston_length,
            attachment_length,
            stroke_min,
            stroke_max,
            cylinder_bulk_modulus: cylinder_wall_modulus(c, piston)?,
            oil_bulk_modulus: c.opt_positive("oil_bulk_modulus")?,
            efficiency: c.fraction_or("efficiency", 1.0)?,
            leakage,
            leakage_pressure,
            end_stiffness: c.nonneg_or("end_stiffness", 0.0)?,
            end_damping: c.nonneg_or("end_damping", 0.0)?,
            end_ramp: c.positive_or("end_ramp", 1e-3)?,
            viscous_damping: c.nonneg_or("viscous_damping", 0.0)?,
            friction,
            stick_velocity: c.positive_or("stick_velocity", 1e-3)?,
            dead_volume_a: c.positive_or("dead_volume_a", 0.01 * area_a)?,
            dead_volume_b: c.positive_or("dead_volume_b", 0.01 * area_b)?,
        },
    })
}
