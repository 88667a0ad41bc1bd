//! Bad hydraulic input is a load error naming the file, line, column, element and what is
//! wrong: port connections, port kinds, non-positive quantities, strokes and friction
//! splines.

use sim_physics::model::{ErrorKind, LoadError, Model};

const FILE: &str = "circuit.xml";

/// A valid machine: a mass on a slide, a cylinder from the world, a closed-centre valve.
const BASE: &str = r#"<machine name="m">
  <body name="arm">
    <inertial mass="100" inertia="1 1 1"/>
    <marker name="eye" xyz="0 0 0"/>
  </body>
  <joint name="slide" type="prismatic" parent="world" child="arm" axis="0 0 1" q0="1.0"/>
  <hydraulics>
    <tank name="tank"/>
    <tank name="supply" pressure="1e7"/>
    <valve name="v" channel="0" tau="0.02" cv="1e-6"/>
    <hose name="la" volume="1e-4"/>
    <hose name="lb" volume="1e-4"/>
    <cylinder name="cyl" a="world" b="arm.eye" piston_diameter="0.05" rod_diameter="0.03" attachment_length="0.5" stroke_max="1.0"/>
    <connect from="v.P" to="supply"/>
    <connect from="v.T" to="tank"/>
    <connect from="v.A" to="la"/>
    <connect from="v.B" to="lb"/>
    <connect from="cyl.A" to="la"/>
    <connect from="cyl.B" to="lb"/>
  </hydraulics>
</machine>
"#;

fn with(from: &str, to: &str) -> String {
    assert!(BASE.contains(from), "{from:?} is not in BASE");
    BASE.replacen(from, to, 1)
}

fn load_err(text: &str) -> LoadError {
    match Model::from_xml_str(FILE, text) {
        Ok(_) => panic!("the model loaded but should not have:\n{text}"),
        Err(e) => e,
    }
}

/// 1-based line and column (characters) of the first occurrence of `needle`.
fn at(text: &str, needle: &str) -> (usize, usize) {
    let i = text
        .find(needle)
        .unwrap_or_else(|| panic!("{needle:?} is not in the text"));
    let before = &text[..i];
    let line_start = before.rfind('\n').map_or(0, |k| k + 1);
    (
        before.matches('\n').count() + 1,
        text[line_start..i].chars().count() + 1,
    )
}

/// The error is at `needle` in `text`, in `element`, its message contains `says`, and its
/// Display starts with `file:line:column: in <element>:`.
#[track_caller]
fn expect(text: &str, needle: &str, element: &str, says: &str) -> LoadError {
    let e = load_err(text);
    let (line, column) = at(text, needle);
    assert_eq!(e.location.file.to_str(), Some(FILE), "{e}");
    assert_eq!(
        (e.location.line, e.location.column),
        (line, column),
        "position of: {e}"
    );
    assert_eq!(e.element, element, "element of: {e}");
    let shown = e.to_string();
    assert!(
        shown.starts_with(&format!("{FILE}:{line}:{column}: in <{element}>: ")),
        "{shown}"
    );
    assert!(shown.contains(says), "{shown:?} should say {says:?}");
    e
}

const H: &str = "machine[m]/hydraulics";

#[test]
fn the_base_circuit_loads() {
    let m = Model::from_xml_str(FILE, BASE).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(m.hydraulics.cylinders.len(), 1);
    assert_eq!(m.hydraulics.free, 2);
}

#[test]
fn unconnected_port_names_the_port_at_its_element() {
    let text = with("    <connect from=\"cyl.B\" to=\"lb\"/>\n", "");
    expect(
        &text,
        "<cylinder",
        &format!("{H}/cylinder[cyl]"),
        "port 'cyl.B' is not connected",
    );
}

#[test]
fn doubly_connected_port_names_both_connections() {
    let text = with(
        "    <connect from=\"cyl.B\" to=\"lb\"/>\n",
        "    <connect from=\"cyl.B\" to=\"lb\"/>\n    <connect from=\"cyl.B\" to=\"la\"/>\n",
    );
    let (l, c) = at(&text, "<connect from=\"cyl.B\" to=\"lb\"");
    expect(
        &text,
        "<connect from=\"cyl.B\" to=\"la\"",
        &format!("{H}/connect"),
        &format!("port 'cyl.B' is connected twice (first at {FILE}:{l}:{c})"),
    );
}

#[test]
fn node_element_connected_to_nothing_is_an_error() {
    let text = with(
        "    <hose name=\"lb\" volume=\"1e-4\"/>\n",
        "    <hose name=\"lb\" volume=\"1e-4\"/>\n    <hose name=\"spare\" volume=\"1e-4\"/>\n",
    );
    expect(
        &text,
        "<hose name=\"spare\"",
        &format!("{H}/hose[spare]"),
        "volume 'spare' is connected to nothing",
    );
}

#[test]
fn incompatible_port_kinds_are_rejected_at_the_connection() {
    let text = with(
        "cv=\"1e-6\"/>",
        "cv=\"1e-6\" ls=\"true\"/>\n    <connect from=\"v.LS\" to=\"la\"/>",
    );
    expect(
        &text,
        "<connect from=\"v.LS\"",
        &format!("{H}/connect"),
        "cannot connect signal port 'v.LS' to oil port 'la'",
    );
    // A pump's shaft is not oil either.
    let text = with(
        "    <connect from=\"v.P\" to=\"supply\"/>",
        "    <pump name=\"p\" displacement=\"1e-5\"/>\n    <connect from=\"p.in\" to=\"tank\"/>\n    <connect from=\"p.out\" to=\"la\"/>\n    <connect from=\"p.shaft\" to=\"lb\"/>\n    <connect from=\"v.P\" to=\"supply\"/>",
    );
    expect(
        &text,
        "<connect from=\"p.shaft\"",
        &format!("{H}/connect"),
        "cannot connect shaft port 'p.shaft' to oil port 'lb'",
    );
}

#[test]
fn unknown_elements_and_ports_in_connections_list_what_exists() {
    let text = with("from=\"cyl.B\"", "from=\"cylinder.B\"");
    let e = expect(
        &text,
        "<connect from=\"cylinder.B\"",
        &format!("{H}/connect"),
        "unknown hydraulic element 'cylinder'",
    );
    assert!(matches!(e.kind, ErrorKind::UnknownName { .. }));
    let text = with("from=\"cyl.B\"", "from=\"cyl.C\"");
    expect(
        &text,
        "<connect from=\"cyl.C\"",
        &format!("{H}/connect"),
        "unknown port 'cyl.C'; known: cyl.A, cyl.B",
    );
    let text = with(
        "to=\"lb\"/>\n    <connect from=\"cyl.A\"",
        "to=\"lb.x\"/>\n    <connect from=\"cyl.A\"",
    );
    expect(
        &text,
        "<connect from=\"v.B\" to=\"lb.x\"",
        &format!("{H}/connect"),
        "'lb' is a volume and has no ports",
    );
    let text = with("from=\"cyl.B\"", "from=\"cyl\"");
    expect(
        &text,
        "<connect from=\"cyl\"",
        &format!("{H}/connect"),
        "'cyl' is a cylinder: name one of its ports (cyl.A, cyl.B)",
    );
}

#[test]
fn a_node_without_volume_is_rejected() {
    // The valve's B port straight onto a relief valve's inlet: nothing holds any oil.
    let text = with(
        "    <connect from=\"v.B\" to=\"lb\"/>",
        "    <relief name=\"r\" setting=\"2e7\" rated_flow=\"1e-3\" override=\"1e6\"/>\n    <connect from=\"v.B\" to=\"r.in\"/>\n    <connect from=\"r.out\" to=\"tank\"/>",
    );
    expect(
        &text,
        "<connect from=\"v.B\" to=\"r.in\"",
        &format!("{H}/connect"),
        "the oil node joining v.B + r.in has no volume",
    );
}

#[test]
fn non_positive_volumes_are_out_of_range_at_the_attribute() {
    let text = with("name=\"la\" volume=\"1e-4\"", "name=\"la\" volume=\"0\"");
    let e = expect(
        &text,
        "volume=\"0\"",
        &format!("{H}/hose[la]"),
        "attribute 'volume': 0 is out of range (must be > 0)",
    );
    assert!(matches!(e.kind, ErrorKind::OutOfRange { .. }));
    let text = with(
        "name=\"la\" volume=\"1e-4\"",
        "name=\"la\" length=\"2\" inner_diameter=\"-0.01\"",
    );
    expect(
        &text,
        "inner_diameter=",
        &format!("{H}/hose[la]"),
        "attribute 'inner_diameter': -0.01 is out of range (must be > 0)",
    );
}

#[test]
fn non_positive_areas_are_rejected() {
    let text = with("piston_diameter=\"0.05\"", "piston_diameter=\"-0.05\"");
    expect(
        &text,
        "piston_diameter=",
        &format!("{H}/cylinder[cyl]"),
        "attribute 'piston_diameter': -0.05 is out of range (must be > 0)",
    );
    let text = with("rod_diameter=\"0.03\"", "rod_diameter=\"0.05\"");
    expect(
        &text,
        "rod_diameter=",
        &format!("{H}/cylinder[cyl]"),
        "the rod-side area would be <= 0",
    );
    let text = with(
        "    <connect from=\"v.P\" to=\"supply\"/>",
        "    <motor name=\"mot\" joint=\"slide\" displacement=\"0\"/>\n    <connect from=\"v.P\" to=\"supply\"/>",
    );
    expect(
        &text,
        "displacement=\"0\"",
        &format!("{H}/motor[mot]"),
        "attribute 'displacement': 0 is out of range (must be > 0)",
    );
}

#[test]
fn non_positive_cv_is_rejected_on_valves_orifices_and_checks() {
    let text = with("cv=\"1e-6\"", "cv=\"0\"");
    expect(
        &text,
        "cv=\"0\"",
        &format!("{H}/valve[v]"),
        "attribute 'cv': 0 is out of range (must be > 0)",
    );
    let text = with("cv=\"1e-6\"", "cv=\"1e-6\" cv_bt=\"-2e-6\"");
    expect(
        &text,
        "cv_bt=",
        &format!("{H}/valve[v]"),
        "attribute 'cv_bt': -0.000002 is out of range (must be > 0)",
    );
    let text = with(
        "    <connect from=\"v.P\" to=\"supply\"/>",
        "    <orifice name=\"o\" cv=\"-1\"/>\n    <connect from=\"v.P\" to=\"supply\"/>",
    );
    expect(
        &text,
        "cv=\"-1\"",
        &format!("{H}/orifice[o]"),
        "attribute 'cv': -1 is out of range (must be > 0)",
    );
    // A valve without any Cv for an edge.
    let text = with(
        "cv=\"1e-6\"",
        "cv_pa=\"1e-6\" cv_pb=\"1e-6\" cv_at=\"1e-6\"",
    );
    expect(
        &text,
        "<valve",
        &format!("{H}/valve[v]"),
        "missing 'cv_bt' (or 'cv' for every metering edge)",
    );
}

#[test]
fn non_positive_bulk_moduli_are_rejected() {
    let text = with(
        "  <hydraulics>\n",
        "  <hydraulics>\n    <fluid bulk_modulus=\"0\"/>\n",
    );
    expect(
        &text,
        "bulk_modulus=\"0\"",
        &format!("{H}/fluid"),
        "attribute 'bulk_modulus': 0 is out of range (must be > 0)",
    );
    let text = with(
        "name=\"la\" volume=\"1e-4\"",
        "name=\"la\" volume=\"1e-4\" wall_bulk_modulus=\"-1e9\"",
    );
    expect(
        &text,
        "wall_bulk_modulus=",
        &format!("{H}/hose[la]"),
        "attribute 'wall_bulk_modulus': -1000000000 is out of range (must be > 0)",
    );
    let text = with(
        "stroke_max=\"1.0\"",
        "stroke_max=\"1.0\" oil_bulk_modulus=\"0\"",
    );
    expect(
        &text,
        "oil_bulk_modulus=",
        &format!("{H}/cylinder[cyl]"),
        "attribute 'oil_bulk_modulus': 0 is out of range (must be > 0)",
    );
    let text = with(
        "stroke_max=\"1.0\"",
        "stroke_max=\"1.0\" cylinder_bulk_modulus=\"-210e9\"",
    );
    expect(
        &text,
        "cylinder_bulk_modulus=",
        &format!("{H}/cylinder[cyl]"),
        "attribute 'cylinder_bulk_modulus'",
    );
}

#[test]
fn min_stroke_not_below_max_stroke_is_rejected() {
    let text = with(
        "stroke_max=\"1.0\"",
        "stroke_min=\"1.0\" stroke_max=\"1.0\"",
    );
    expect(
        &text,
        "stroke_min=",
        &format!("{H}/cylinder[cyl]"),
        "stroke_min 1 is not below stroke_max 1",
    );
}

#[test]
fn a_cylinder_starting_outside_its_stroke_is_rejected() {
    // Pins 1.0 m apart at q0 with a 2.0 m attachment length: stroke -1 m.
    let text = with("attachment_length=\"0.5\"", "attachment_length=\"2.0\"");
    expect(
        &text,
        "<cylinder",
        &format!("{H}/cylinder[cyl]"),
        "cylinder 'cyl': its pins are 1.0000 m apart at q0, a stroke of -1.0000 m outside [0, 1]",
    );
}

fn friction(velocities: &str, coefficients: &str) -> String {
    with(
        "stroke_max=\"1.0\"/>",
        &format!(
            "stroke_max=\"1.0\">\n      <friction velocities=\"{velocities}\" coefficients=\"{coefficients}\"/>\n    </cylinder>"
        ),
    )
}

#[test]
fn friction_spline_not_monotone_where_it_must_be_is_rejected() {
    let el = format!("{H}/cylinder[cyl]/friction");
    // Rising before the minimum.
    let text = friction("0 0.1 0.2 1", "1 0.5 0.7 0.3");
    expect(
        &text,
        "coefficients=",
        &el,
        "the friction spline is not monotone where it must be: it rises from 0.5 to 0.7 between 0.1 and 0.2 m/s, before its minimum at 1 m/s",
    );
    // Falling after the minimum.
    let text = friction("0 0.1 0.5 1", "1 0.2 0.6 0.4");
    expect(
        &text,
        "coefficients=",
        &el,
        "it falls from 0.6 to 0.4 between 0.5 and 1 m/s, after its minimum at 0.1 m/s",
    );
    // Velocities not increasing.
    let text = friction("0 0.2 0.1 1", "1 0.2 0.5 0.9");
    expect(
        &text,
        "velocities=",
        &el,
        "'velocities' must be strictly increasing",
    );
    // Not starting at rest, and negative coefficients.
    let text = friction("0.1 0.2 1", "1 0.2 0.9");
    expect(&text, "velocities=", &el, "must start at 0");
    let text = friction("0 0.1 1", "1 -0.2 0.9");
    expect(
        &text,
        "coefficients=",
        &el,
        "friction coefficients must be >= 0",
    );
    // A valley is fine.
    let ok = friction("0 0.02 0.1 0.5 1", "1 0.5 0.2 0.5 0.9");
    Model::from_xml_str(FILE, &ok).unwrap_or_else(|e| panic!("{e}"));
}

#[test]
fn tanks_at_different_pressures_may_not_be_joined() {
    let text = with(
        "    <connect from=\"v.T\" to=\"tank\"/>",
        "    <connect from=\"v.T\" to=\"tank\"/>\n    <connect from=\"supply\" to=\"tank\"/>",
    );
    expect(
        &text,
        "<connect from=\"supply\"",
        &format!("{H}/connect"),
        "this joins tanks 'supply' (10000000 Pa) and 'tank' (0 Pa) into one node",
    );
}

#[test]
fn an_ls_signal_needs_a_valve_and_a_pump() {
    let text = with(
        "cv=\"1e-6\"/>",
        "cv=\"1e-6\" ls=\"true\"/>\n    <signal name=\"ls\"/>\n    <connect from=\"v.LS\" to=\"ls\"/>",
    );
    expect(
        &text,
        "<connect from=\"v.LS\"",
        &format!("{H}/connect"),
        "needs at least one valve with ls=\"true\" and one load-sensing pump",
    );
}

#[test]
fn a_pump_shaft_without_an_engine_is_rejected() {
    let text = with(
        "    <connect from=\"v.P\" to=\"supply\"/>",
        "    <pump name=\"p1\" displacement=\"1e-5\"/>\n    <pump name=\"p2\" displacement=\"1e-5\"/>\n    <hose name=\"pl\" volume=\"1e-4\"/>\n    <connect from=\"p1.in\" to=\"tank\"/>\n    <connect from=\"p2.in\" to=\"tank\"/>\n    <connect from=\"p1.out\" to=\"pl\"/>\n    <connect from=\"p2.out\" to=\"pl\"/>\n    <connect from=\"p1.shaft\" to=\"p2.shaft\"/>\n    <connect from=\"v.P\" to=\"supply\"/>",
    );
    let text = text.replace(
        "    <connect from=\"v.P\" to=\"supply\"/>",
        "    <relief name=\"r\" setting=\"2e7\" rated_flow=\"1e-3\" override=\"1e6\"/>\n    <connect from=\"r.in\" to=\"pl\"/>\n    <connect from=\"r.out\" to=\"tank\"/>\n    <connect from=\"v.P\" to=\"supply\"/>",
    );
    expect(
        &text,
        "<connect from=\"p1.shaft\"",
        &format!("{H}/connect"),
        "the shaft of p1.shaft, p2.shaft is connected to no engine",
    );
}

#[test]
fn duplicate_hydraulic_element_names_name_the_first() {
    let text = with("<hose name=\"lb\"", "<hose name=\"la\"");
    let (l, c) = at(&text, "<hose name=\"la\"");
    expect(
        &text,
        "<hose name=\"la\" volume=\"1e-4\"/>\n    <cylinder",
        &format!("{H}/hose[la]"),
        &format!("duplicate hydraulic element name 'la' (first defined at {FILE}:{l}:{c})"),
    );
}

#[test]
fn hydraulics_with_the_rk4_integrator_are_rejected() {
    let text = with(
        "<machine name=\"m\">\n",
        "<machine name=\"m\">\n  <solver integrator=\"rk4\"/>\n",
    );
    expect(
        &text,
        "<hydraulics>",
        H,
        "hydraulics need integrator=\"semi_implicit_euler\"",
    );
}

#[test]
fn unknown_hydraulic_elements_and_attributes_are_rejected() {
    let text = with("<hose name=\"lb\"", "<pipe name=\"lb\"");
    expect(
        &text,
        "<pipe",
        &format!("{H}/pipe[lb]"),
        "unknown element <pipe>",
    );
    let text = with("tau=\"0.02\"", "tau=\"0.02\" spool_speed=\"3\"");
    expect(
        &text,
        "spool_speed=",
        &format!("{H}/valve[v]"),
        "unknown attribute 'spool_speed'",
    );
}
