//! Every class of model error the loader reports, with the file, line, column and element
//! path it must name; and a property test that mutated models never make the loader panic.

use proptest::prelude::*;
use sim_physics::model::{ErrorKind, LoadError, Loader, Model};
use std::fs;
use std::path::{Path, PathBuf};

const FILE: &str = "errors.xml";

/// A valid machine whose lines 1-6 the tests below edit or extend (close it with `END`).
const ARM: &str = r#"<machine name="m">
  <body name="arm">
    <inertial mass="2" com="0.5 0 0" inertia="0.01 0.2 0.2"/>
    <marker name="tip" xyz="1 0 0"/>
  </body>
  <joint name="shoulder" type="revolute" parent="world" child="arm" axis="0 1 0"/>
"#;
const END: &str = "</machine>\n";

/// A body that the tests attach (or fail to attach) at line 7.
const HAND: &str = r#"  <body name="hand"><inertial mass="1" inertia="0.01 0.01 0.01"/></body>
"#;

fn arm_with(from: &str, to: &str) -> String {
    assert!(ARM.contains(from), "{from:?} is not in ARM");
    ARM.replace(from, to) + END
}

fn load_err(text: &str) -> LoadError {
    match Model::from_xml_str(FILE, text) {
        Ok(_) => panic!("the model loaded but should not have:\n{text}"),
        Err(e) => e,
    }
}

/// 1-based line and column (in characters) of the first occurrence of `needle`.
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

/// The error is at `line:column` of `file`, in `element`, and says so in its Display.
#[track_caller]
fn assert_at(e: &LoadError, file: &Path, (line, column): (usize, usize), element: &str) {
    assert_eq!(e.location.file, file, "file of: {e}");
    assert_eq!(
        (e.location.line, e.location.column),
        (line, column),
        "line and column of: {e}"
    );
    assert_eq!(e.element, element, "element of: {e}");
    let shown = e.to_string();
    let prefix = format!("{}:{line}:{column}: in <{element}>: ", file.display());
    assert!(
        shown.starts_with(&prefix),
        "{shown:?} should start with {prefix:?}"
    );
}

/// A fresh directory under the system temp dir, removed again on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new(test: &str) -> TempDir {
        let dir = std::env::temp_dir().join(format!(
            "sim-core-model-errors-{test}-{}",
            std::process::id()
        ));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).expect("create temp dir");
        TempDir(dir)
    }

    fn write(&self, rel: &str, text: &str) -> PathBuf {
        let path = self.0.join(rel);
        fs::create_dir_all(path.parent().expect("parent")).expect("create dir");
        fs::write(&path, text).expect("write file");
        path
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = fs::remove_dir_all(&self.0);
    }
}

/// A folder machine: a fixed `base` component and a `bucket` slot with two variants.
const MACHINE_XML: &str = r#"<machine name="digger">
  <component name="base" path="base"/>
  <slot name="bucket" default="small">
    <variant name="small" path="buckets/small"/>
    <variant name="large" path="buckets/large"/>
  </slot>
</machine>
"#;
const BASE_XML: &str = r#"<component name="base">
  <body name="cab">
    <inertial mass="100" inertia="10 10 10"/>
    <marker name="pin" xyz="1 0 0"/>
  </body>
  <joint name="slew" type="revolute" parent="world" child="cab" axis="0 0 1"/>
</component>
"#;

fn bucket_xml(mass: f64) -> String {
    format!(
        r#"<component name="bucket">
  <body name="bucket">
    <inertial mass="{mass}" inertia="1 1 1"/>
  </body>
  <joint name="tilt" type="revolute" parent="cab.pin" child="bucket" axis="0 1 0"/>
</component>
"#
    )
}

fn digger(test: &str) -> TempDir {
    let dir = TempDir::new(test);
    dir.write("machine.xml", MACHINE_XML);
    dir.write("base/component.xml", BASE_XML);
    dir.write("buckets/small/component.xml", &bucket_xml(1.0));
    dir.write("buckets/large/component.xml", &bucket_xml(3.0));
    dir
}

#[test]
fn the_arm_used_by_these_tests_loads() {
    let m = Model::from_xml_str(FILE, &(ARM.to_string() + END)).expect("ARM loads");
    assert_eq!((m.body_count(), m.nv), (1, 1));
    let m = Model::from_xml_str(
        FILE,
        &(ARM.to_string()
            + HAND
            + "  <joint name=\"wrist\" type=\"revolute\" parent=\"arm.tip\" child=\"hand\"/>\n"
            + END),
    )
    .expect("ARM with HAND loads");
    assert_eq!((m.body_count(), m.nv), (2, 2));
}

#[test]
fn unknown_element_names_file_line_and_element() {
    let text = arm_with(
        r#"<marker name="tip" xyz="1 0 0"/>"#,
        r#"<geom name="tip" xyz="1 0 0"/>"#,
    );
    let e = load_err(&text);
    assert!(
        matches!(&e.kind, ErrorKind::UnknownElement { found, allowed }
            if found == "geom" && allowed.contains(&"marker")),
        "{e}"
    );
    assert_eq!(at(&text, "<geom"), (4, 5));
    assert_at(
        &e,
        Path::new(FILE),
        (4, 5),
        "machine[m]/body[arm]/geom[tip]",
    );
}

#[test]
fn unknown_attribute_names_file_line_and_element() {
    let text = arm_with(
        r#"inertia="0.01 0.2 0.2"/>"#,
        r#"inertia="0.01 0.2 0.2" colour="red"/>"#,
    );
    let e = load_err(&text);
    assert!(
        matches!(&e.kind, ErrorKind::UnknownAttribute { found, .. } if found == "colour"),
        "{e}"
    );
    assert_eq!(at(&text, "colour"), (3, 61));
    assert_at(
        &e,
        Path::new(FILE),
        (3, 61),
        "machine[m]/body[arm]/inertial",
    );
}

#[test]
fn missing_attribute_names_the_element_that_lacks_it() {
    let text = arm_with(r#" type="revolute""#, "");
    let e = load_err(&text);
    assert_eq!(e.kind, ErrorKind::MissingAttribute("type"), "{e}");
    assert_eq!(at(&text, "<joint"), (6, 3));
    assert_at(&e, Path::new(FILE), (6, 3), "machine[m]/joint[shoulder]");
}

#[test]
fn non_numeric_number_names_the_attribute_and_its_column() {
    let text = arm_with(r#"mass="2""#, r#"mass="heavy""#);
    let e = load_err(&text);
    assert_eq!(
        e.kind,
        ErrorKind::NotANumber {
            attribute: "mass".into(),
            value: "heavy".into()
        },
        "{e}"
    );
    assert_eq!(at(&text, "mass="), (3, 15));
    assert_at(
        &e,
        Path::new(FILE),
        (3, 15),
        "machine[m]/body[arm]/inertial",
    );
}

#[test]
fn non_finite_numbers_nan_and_inf_are_rejected_where_written() {
    for (attr, from, to, bad) in [
        ("com", r#"com="0.5 0 0""#, r#"com="0.5 nan 0""#, "nan"),
        ("mass", r#"mass="2""#, r#"mass="inf""#, "inf"),
        ("mass", r#"mass="2""#, r#"mass="-Infinity""#, "-Infinity"),
        ("mass", r#"mass="2""#, r#"mass="1e999""#, "1e999"),
    ] {
        let text = arm_with(from, to);
        let e = load_err(&text);
        assert_eq!(
            e.kind,
            ErrorKind::NonFinite {
                attribute: attr.into(),
                value: bad.into()
            },
            "{e}"
        );
        let pos = at(&text, &format!("{attr}="));
        assert_eq!(pos.0, 3);
        assert_at(&e, Path::new(FILE), pos, "machine[m]/body[arm]/inertial");
    }
}

#[test]
fn wrong_vector_length_says_expected_and_found_counts() {
    let text = arm_with(r#"xyz="1 0 0""#, r#"xyz="1 0""#);
    let e = load_err(&text);
    assert_eq!(
        e.kind,
        ErrorKind::WrongLength {
            attribute: "xyz".into(),
            expected: 3,
            found: 2
        },
        "{e}"
    );
    assert_eq!(at(&text, "xyz="), (4, 24));
    assert_at(
        &e,
        Path::new(FILE),
        (4, 24),
        "machine[m]/body[arm]/marker[tip]",
    );

    // Inertia takes 6 or 3 numbers.
    let text = arm_with(r#"inertia="0.01 0.2 0.2""#, r#"inertia="0.01 0.2 0.2 0""#);
    let e = load_err(&text);
    assert_eq!(
        e.kind,
        ErrorKind::WrongLength {
            attribute: "inertia".into(),
            expected: 6,
            found: 4
        },
        "{e}"
    );
    assert_at(
        &e,
        Path::new(FILE),
        at(&text, "inertia="),
        "machine[m]/body[arm]/inertial",
    );
}

#[test]
fn unknown_body_name_names_the_joint_that_refers_to_it() {
    let text = arm_with(r#"child="arm""#, r#"child="arn""#);
    let e = load_err(&text);
    assert!(
        matches!(&e.kind, ErrorKind::UnknownName { what: "body", name, known }
            if name == "arn" && known == &["arm".to_string()]),
        "{e}"
    );
    assert_eq!(at(&text, "<joint"), (6, 3));
    assert_at(&e, Path::new(FILE), (6, 3), "machine[m]/joint[shoulder]");
}

#[test]
fn unknown_marker_names_the_reference_and_the_known_markers() {
    let text = ARM.to_string()
        + HAND
        + "  <joint name=\"wrist\" type=\"revolute\" parent=\"arm.tpi\" child=\"hand\"/>\n"
        + END;
    let e = load_err(&text);
    assert!(
        matches!(&e.kind, ErrorKind::UnknownName { what: "parent marker", name, known }
            if name == "arm.tpi" && known == &["arm.tip".to_string()]),
        "{e}"
    );
    assert_eq!(at(&text, "<joint name=\"wrist\""), (8, 3));
    assert_at(&e, Path::new(FILE), (8, 3), "machine[m]/joint[wrist]");

    // A world marker that the environment does not declare.
    let text = arm_with(r#"parent="world""#, r#"parent="world.nowhere""#);
    let e = load_err(&text);
    assert!(
        matches!(&e.kind, ErrorKind::UnknownName { what: "parent marker", name, .. }
            if name == "world.nowhere"),
        "{e}"
    );
    assert_at(&e, Path::new(FILE), (6, 3), "machine[m]/joint[shoulder]");
}

#[test]
fn duplicate_body_name_in_one_file_names_both_places() {
    let text = ARM.to_string() + &HAND.replace("hand", "arm") + END;
    let e = load_err(&text);
    assert!(
        matches!(&e.kind, ErrorKind::DuplicateName { what: "body", name, first }
            if name == "arm" && first == "errors.xml:2:3"),
        "{e}"
    );
    assert_eq!(at(&text, "<body name=\"arm\"><"), (7, 3));
    assert_at(&e, Path::new(FILE), (7, 3), "machine[m]/body[arm]");
}

#[test]
fn duplicate_body_name_across_two_component_files_names_both_files() {
    let dir = digger("duplicate_body_across_components");
    // The small bucket also defines a body called `cab`.
    let small = bucket_xml(1.0).replace(
        "</component>",
        "  <body name=\"cab\"><inertial mass=\"1\" inertia=\"1 1 1\"/></body>\n</component>",
    );
    let small_path = dir.write("buckets/small/component.xml", &small);
    let e = Loader::new(&dir.0).load().expect_err("duplicate cab");
    let first = format!("{}:2:3", dir.0.join("base/component.xml").display());
    assert!(
        matches!(&e.kind, ErrorKind::DuplicateName { what: "body", name, first: f }
            if name == "cab" && *f == first),
        "{e}"
    );
    assert_eq!(at(&small, "<body name=\"cab\""), (6, 3));
    assert_at(&e, &small_path, (6, 3), "component[bucket]/body[cab]");
}

#[test]
fn duplicate_marker_on_a_body_names_the_second_marker() {
    let text = arm_with(
        r#"<marker name="tip" xyz="1 0 0"/>"#,
        r#"<marker name="tip" xyz="1 0 0"/><marker name="tip" xyz="0 0 1"/>"#,
    );
    let e = load_err(&text);
    assert!(
        matches!(&e.kind, ErrorKind::DuplicateName { what: "marker", name, first }
            if name == "tip" && first == "errors.xml:4:5"),
        "{e}"
    );
    assert_eq!(at(&text, r#"<marker name="tip" xyz="0 0 1""#), (4, 37));
    assert_at(
        &e,
        Path::new(FILE),
        (4, 37),
        "machine[m]/body[arm]/marker[tip]",
    );
}

#[test]
fn body_with_two_tree_parent_joints_is_a_joint_cycle_naming_both_joints() {
    let text = ARM.to_string()
        + HAND
        + "  <joint name=\"wrist\" type=\"revolute\" parent=\"arm.tip\" child=\"hand\"/>\n"
        + "  <joint name=\"strap\" type=\"spherical\" parent=\"world\" child=\"hand\"/>\n"
        + END;
    let e = load_err(&text);
    assert_eq!(
        e.kind,
        ErrorKind::JointCycle {
            body: "hand".into(),
            joints: vec!["wrist".into(), "strap".into()]
        },
        "{e}"
    );
    assert!(e.to_string().contains("cut=\"true\""), "{e}");
    assert_eq!(at(&text, "<joint name=\"strap\""), (9, 3));
    assert_at(&e, Path::new(FILE), (9, 3), "machine[m]/joint[strap]");
}

#[test]
fn pure_cycle_of_bodies_not_connected_to_world_is_a_joint_cycle() {
    let text = ARM.to_string()
        + "  <body name=\"a\"><inertial mass=\"1\" inertia=\"1 1 1\"/></body>\n"
        + "  <body name=\"b\"><inertial mass=\"1\" inertia=\"1 1 1\"/></body>\n"
        + "  <joint name=\"ab\" type=\"revolute\" parent=\"a\" child=\"b\"/>\n"
        + "  <joint name=\"ba\" type=\"revolute\" parent=\"b\" child=\"a\"/>\n"
        + END;
    let e = load_err(&text);
    assert_eq!(
        e.kind,
        ErrorKind::JointCycle {
            body: "a".into(),
            joints: vec!["ba".into(), "ab".into()]
        },
        "{e}"
    );
    assert_eq!(at(&text, "<joint name=\"ba\""), (10, 3));
    assert_at(&e, Path::new(FILE), (10, 3), "machine[m]/joint[ba]");
}

#[test]
fn unattached_body_names_the_body() {
    let text = ARM.to_string() + HAND + END;
    let e = load_err(&text);
    assert_eq!(
        e.kind,
        ErrorKind::Unattached {
            body: "hand".into()
        },
        "{e}"
    );
    assert_eq!(at(&text, "<body name=\"hand\""), (7, 3));
    assert_at(&e, Path::new(FILE), (7, 3), "machine[m]/body[hand]");
}

#[test]
fn non_positive_mass_is_out_of_range_at_the_inertial_element() {
    for mass in ["0", "-1"] {
        let text = arm_with(r#"mass="2""#, &format!(r#"mass="{mass}""#));
        let e = load_err(&text);
        assert!(
            matches!(&e.kind, ErrorKind::OutOfRange { attribute, value, .. }
                if attribute == "mass" && *value == mass.parse::<f64>().unwrap()),
            "{e}"
        );
        assert_eq!(at(&text, "<inertial"), (3, 5));
        assert_at(&e, Path::new(FILE), (3, 5), "machine[m]/body[arm]/inertial");
    }
}

#[test]
fn inertia_not_positive_definite_is_rejected_in_both_forms() {
    for (inertia, smallest) in [("1 1 -1", -1.0), ("1 1 1 2 0 0", -1.0), ("1 0 1", 0.0)] {
        let text = arm_with(
            r#"inertia="0.01 0.2 0.2""#,
            &format!(r#"inertia="{inertia}""#),
        );
        let e = load_err(&text);
        match &e.kind {
            ErrorKind::InertiaNotPositiveDefinite { eigenvalues } => {
                assert!((eigenvalues[0] - smallest).abs() < 1e-12, "{e}")
            }
            _ => panic!("{inertia}: {e}"),
        }
        assert_at(&e, Path::new(FILE), (3, 5), "machine[m]/body[arm]/inertial");
    }
}

#[test]
fn inertia_violating_the_triangle_inequality_is_rejected() {
    let text = arm_with(r#"inertia="0.01 0.2 0.2""#, r#"inertia="1 1 3""#);
    let e = load_err(&text);
    assert_eq!(
        e.kind,
        ErrorKind::TriangleInequality {
            moments: [1.0, 1.0, 3.0]
        },
        "{e}"
    );
    assert_at(&e, Path::new(FILE), (3, 5), "machine[m]/body[arm]/inertial");
    // The limiting case (a thin rod, 1 + 1 = 2) is a real body.
    let text = arm_with(r#"inertia="0.01 0.2 0.2""#, r#"inertia="1 1 2""#);
    Model::from_xml_str(FILE, &text).expect("a flat plate's moments are allowed");
}

#[test]
fn variant_choice_replaces_the_slot_component() {
    let dir = digger("variant_choice");
    let small = Loader::new(&dir.0).load().expect("default variant");
    let large = Loader::new(&dir.0)
        .variant_arg("bucket=large")
        .expect("slot=variant")
        .load()
        .expect("large variant");
    let bucket = |m: &Model| m.bodies[m.body_index("bucket").unwrap()].mass;
    assert_eq!((bucket(&small), bucket(&large)), (1.0, 3.0));
    assert_eq!(small.slots[0].chosen, "small");
    assert_eq!(large.slots[0].chosen, "large");
    assert_eq!(
        large.bodies[large.body_index("bucket").unwrap()].component,
        "bucket"
    );
}

#[test]
fn unknown_variant_names_the_slot_and_its_variants() {
    let dir = digger("unknown_variant");
    let e = Loader::new(&dir.0)
        .variant_arg("bucket=huge")
        .expect("slot=variant")
        .load()
        .expect_err("no huge bucket");
    assert_eq!(
        e.kind,
        ErrorKind::UnknownVariant {
            slot: "bucket".into(),
            variant: "huge".into(),
            known: vec!["small".into(), "large".into()]
        },
        "{e}"
    );
    assert_eq!(at(MACHINE_XML, "<slot"), (3, 3));
    assert_at(
        &e,
        &dir.0.join("machine.xml"),
        (3, 3),
        "machine[digger]/slot[bucket]",
    );
}

#[test]
fn unknown_slot_names_the_machine_and_its_slots() {
    let dir = digger("unknown_slot");
    let e = Loader::new(&dir.0)
        .variant("bukket", "large")
        .load()
        .expect_err("no bukket slot");
    assert_eq!(
        e.kind,
        ErrorKind::UnknownSlot {
            slot: "bukket".into(),
            known: vec!["bucket".into()]
        },
        "{e}"
    );
    assert_at(&e, &dir.0.join("machine.xml"), (1, 1), "machine[digger]");
}

#[test]
fn malformed_xml_unclosed_tag_names_the_line_where_it_shows() {
    // <inertial> opened but never closed: found at the </body> that does not match.
    let text = arm_with(r#"inertia="0.01 0.2 0.2"/>"#, r#"inertia="0.01 0.2 0.2">"#);
    let e = load_err(&text);
    assert!(
        matches!(&e.kind, ErrorKind::Syntax(s) if s.contains("inertial")),
        "{e}"
    );
    assert_eq!(at(&text, "</body>"), (5, 3));
    assert_at(&e, Path::new(FILE), (5, 3), "machine[m]/body[arm]/inertial");

    // The root never closed: named at its opening tag.
    let text = ARM.to_string();
    let e = load_err(&text);
    assert!(
        matches!(&e.kind, ErrorKind::Syntax(s) if s.contains("never closed")),
        "{e}"
    );
    assert_at(&e, Path::new(FILE), (1, 1), "machine[m]");

    // A start tag cut off by the end of the file: named where the tag begins.
    let text = ARM.to_string() + "  <body name=\"hand\"\n";
    let e = load_err(&text);
    assert!(matches!(&e.kind, ErrorKind::Syntax(_)), "{e}");
    assert_eq!(at(&text, "<body name=\"hand\""), (7, 3));
    assert_at(&e, Path::new(FILE), (7, 3), "machine[m]");
}

#[test]
fn a_file_that_does_not_exist_is_an_io_error_naming_the_path() {
    let dir = TempDir::new("missing_file");
    let missing = dir.0.join("no-such-machine.xml");
    let e = Model::load(&missing).expect_err("no file");
    assert!(matches!(e.kind, ErrorKind::Io(_)), "{e}");
    assert_eq!(e.location.file, missing);
    assert_eq!((e.location.line, e.location.column), (0, 0));
    assert!(
        e.to_string()
            .starts_with(&format!("{}: ", missing.display())),
        "{e}"
    );

    // A component folder that is not there: the error names its component.xml.
    let d = digger("missing_component");
    fs::remove_dir_all(d.0.join("base")).unwrap();
    let e = Loader::new(&d.0).load().expect_err("no base");
    let want = d.0.join("base").join("component.xml");
    assert!(matches!(e.kind, ErrorKind::Io(_)), "{e}");
    assert_eq!(e.location.file, want);
    assert!(e.to_string().contains(&want.display().to_string()), "{e}");
}

#[test]
fn rpy_and_quat_both_given_is_rejected_at_the_marker() {
    let text = arm_with(
        r#"<marker name="tip" xyz="1 0 0"/>"#,
        r#"<marker name="tip" xyz="1 0 0" rpy="0 0 1" quat="1 0 0 0"/>"#,
    );
    let e = load_err(&text);
    assert!(
        matches!(&e.kind, ErrorKind::Invalid(s) if s.contains("'rpy' or 'quat'")),
        "{e}"
    );
    assert_at(
        &e,
        Path::new(FILE),
        (4, 5),
        "machine[m]/body[arm]/marker[tip]",
    );
}

#[test]
fn lower_limit_not_below_upper_limit_is_rejected_at_the_limit() {
    for (lower, upper) in [("1", "-1"), ("0.5", "0.5")] {
        let text = arm_with(
            r#"axis="0 1 0"/>"#,
            &format!(
                r#"axis="0 1 0"><limit lower="{lower}" upper="{upper}" stiffness="1e4"/></joint>"#
            ),
        );
        let e = load_err(&text);
        assert!(
            matches!(&e.kind, ErrorKind::Invalid(s) if s.contains("not below upper limit")),
            "{e}"
        );
        let pos = at(&text, "<limit");
        assert_eq!(pos, (6, 82));
        assert_at(&e, Path::new(FILE), pos, "machine[m]/joint[shoulder]/limit");
    }
}

#[test]
fn duplicate_attribute_names_the_second_occurrence() {
    let text = arm_with(r#"mass="2""#, r#"mass="2" mass="3""#);
    let e = load_err(&text);
    assert!(
        matches!(&e.kind, ErrorKind::Syntax(s) if s.contains("duplicated")),
        "{e}"
    );
    assert_eq!(at(&text, r#"mass="3""#), (3, 24));
    assert_at(
        &e,
        Path::new(FILE),
        (3, 24),
        "machine[m]/body[arm]/inertial",
    );
}

#[test]
fn column_counts_characters_not_bytes() {
    let text = arm_with(
        r#"<marker name="tip" xyz="1 0 0"/>"#,
        r#"<!-- ø --><marker name="tip" xyz="1 0 0" größe="1"/>"#,
    );
    let e = load_err(&text);
    assert!(matches!(&e.kind, ErrorKind::UnknownAttribute { .. }), "{e}");
    assert_eq!(at(&text, "größe"), (4, 46));
    assert_at(
        &e,
        Path::new(FILE),
        (4, 46),
        "machine[m]/body[arm]/marker[tip]",
    );
}

#[test]
fn deeply_nested_elements_are_rejected_without_overflowing_the_stack() {
    let n = 100_000;
    let text = format!(
        "<machine name=\"m\">\n{}{}</machine>\n",
        "<a>".repeat(n),
        "</a>".repeat(n)
    );
    let e = load_err(&text);
    assert!(
        matches!(&e.kind, ErrorKind::Syntax(s) if s.contains("nested")),
        "{e}"
    );
    assert_eq!(e.location.line, 2);
}

#[test]
fn machine_without_degrees_of_freedom_names_a_line() {
    let text = arm_with(r#"type="revolute""#, r#"type="fixed""#);
    let e = load_err(&text);
    assert!(
        matches!(&e.kind, ErrorKind::Invalid(s) if s.contains("no degree of freedom")),
        "{e}"
    );
    assert_at(&e, Path::new(FILE), (2, 3), "machine[m]/body[arm]");

    let text = "<machine name=\"empty\">\n</machine>\n";
    let e = load_err(text);
    assert!(
        matches!(&e.kind, ErrorKind::Invalid(s) if s.contains("no body")),
        "{e}"
    );
    assert_at(&e, Path::new(FILE), (1, 1), "machine[empty]");
}

#[test]
fn huge_direction_components_still_give_unit_axes_and_rotations() {
    let text = arm_with(r#"axis="0 1 0""#, r#"axis="0 1e300 1e300""#).replace(
        r#"<marker name="tip" xyz="1 0 0"/>"#,
        r#"<marker name="tip" xyz="1 0 0" quat="1e300 0 0 1e300"/>"#,
    );
    let m = Model::from_xml_str(FILE, &text).expect("loads");
    let axis = m.bodies[1].joint.axis;
    assert!((axis.norm() - 1.0).abs() < 1e-12, "{axis:?}");
    let q = m.markers[0].pose.rotation;
    assert!(
        (q.angle() - std::f64::consts::FRAC_PI_2).abs() < 1e-12,
        "{q:?}"
    );
}

// ---------------------------------------------------------------------------------------
// Property: mutated models load or fail with a located error, and never panic.

/// A small valid machine with a closed loop, a spring_damper, a servo and more.
const FUZZ_BASE: &str = r#"<?xml version="1.0"?>
<machine name="fuzz">
  <solver timestep="0.001" integrator="rk4" projection="true" alpha="1e6" xi="1" omega="10"/>
  <environment>
    <gravity value="0 0 -9.81"/>
    <marker name="D" xyz="0.7 0 0" rpy="0 0 0"/>
  </environment>
  <body name="crank">
    <inertial mass="1" com="0.1 0 0" inertia="1e-4 0.0033 0.0033"/>
    <marker name="tip" xyz="0.2 0 0" quat="1 0 0 0"/>
    <visual shape="box" size="0.2 0.02 0.02" xyz="0.1 0 0" rgba="0.8 0.2 0.2 1"/>
  </body>
  <body name="coupler">
    <inertial mass="2" com="0.3 0 0" inertia="1e-4 0.06 0.06 0 0 0"/>
    <marker name="tip" xyz="0.6 0 0"/>
    <collision shape="capsule" radius="0.02" length="0.6" rpy="0 1.5708 0"/>
  </body>
  <body name="rocker">
    <inertial mass="1.5" com="0.25 0 0" inertia="1e-4 0.03 0.03"/>
    <marker name="tip" xyz="0.5 0 0"/>
  </body>
  <body name="puck">
    <inertial mass="0.5" inertia="1e-3 1e-3 1e-3"/>
  </body>
  <joint name="crank_pin" type="revolute" parent="world" child="crank" axis="0 -1 0" q0="0.3">
    <limit lower="-3" upper="3" stiffness="1e4" damping="10"/>
    <spring stiffness="1" damping="0.1" rest="0"/>
  </joint>
  <joint name="coupler_pin" type="revolute" parent="crank.tip" child="coupler" axis="0 -1 0" q0="0.5"/>
  <joint name="rocker_pin" type="revolute" parent="world.D" child="rocker" axis="0 -1 0" q0="1.2"/>
  <joint name="closing_pin" type="revolute" parent="coupler.tip" child="rocker.tip" axis="0 -1 0" cut="true" xi="0.7"/>
  <joint name="float" type="free" parent="world" child="puck" q0="0 0 1 1 0 0 0" v0="0 0 0 0 0 1"/>
  <spring_damper name="shock" a="world.D" b="coupler.tip" stiffness="100" damping="5"/>
  <force name="push" marker="coupler.tip" value="0 0 -10" frame="local">
    <schedule times="0 1" values="0 1"/>
  </force>
  <torque name="twist" marker="puck" value="0 0 0.1"/>
  <servo name="crank_servo" joint="crank_pin" channel="0" max_speed="1" gain="50" max_effort="100"/>
  <driver name="rocker_motor" joint="rocker_pin" speed="0.1"/>
</machine>
"#;

const ELEMENT_NAMES: &[&str] = &[
    "machine",
    "component",
    "slot",
    "variant",
    "environment",
    "solver",
    "gravity",
    "body",
    "inertial",
    "marker",
    "visual",
    "collision",
    "joint",
    "limit",
    "spring",
    "spring_damper",
    "force",
    "torque",
    "schedule",
    "servo",
    "driver",
];

const GARBAGE_NUMBERS: &[&str] = &[
    "nan",
    "NaN",
    "inf",
    "-inf",
    "1e308",
    "-1e308",
    "1e-320",
    "-5",
    "0",
    "-0",
    "abc",
    "",
    "1e999",
    "--1",
    "0x10",
    "1,2",
    "99999999999999999999999",
    "1 2 3 4 5 6 7 8",
    "1e300 1e300 1e300",
];

#[derive(Debug, Clone)]
enum Mutation {
    DeleteSpan(usize, usize),
    DuplicateAttribute(usize),
    ReplaceNumber(usize, &'static str),
    SwapElementNames(usize, usize),
    RenameElement(usize, &'static str),
    Truncate(usize),
    InsertBytes(usize, Vec<u8>),
    InsertText(usize, String),
    DuplicateLine(usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    // Weighted towards the mutations that keep the XML well-formed, so that most cases
    // reach the typed checks rather than stopping at a syntax error.
    prop_oneof![
        2 => (any::<usize>(), 1..40usize).prop_map(|(a, n)| Mutation::DeleteSpan(a, n)),
        2 => any::<usize>().prop_map(Mutation::DuplicateAttribute),
        4 => (any::<usize>(), prop::sample::select(GARBAGE_NUMBERS))
            .prop_map(|(k, g)| Mutation::ReplaceNumber(k, g)),
        2 => (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Mutation::SwapElementNames(a, b)),
        2 => (any::<usize>(), prop::sample::select(ELEMENT_NAMES))
            .prop_map(|(k, n)| Mutation::RenameElement(k, n)),
        1 => any::<usize>().prop_map(Mutation::Truncate),
        1 => (any::<usize>(), prop::collection::vec(any::<u8>(), 1..8))
            .prop_map(|(a, b)| Mutation::InsertBytes(a, b)),
        2 => (
            any::<usize>(),
            prop_oneof![
                "\\PC{1,6}",
                "[<>\"'&=/!?;# a-z0-9\\-\\.\\[\\]]{1,8}",
                Just("\u{0}".to_string()),
                Just("\u{feff}".to_string()),
                Just("é😀".to_string()),
                Just("<!--".to_string()),
                Just("<![CDATA[x]]>".to_string()),
                Just("&#x0;".to_string()),
                Just("&lt;".to_string()),
                Just("<?pi x?>".to_string()),
                Just("<!DOCTYPE m>".to_string()),
            ]
        )
            .prop_map(|(a, s)| Mutation::InsertText(a, s)),
        3 => any::<usize>().prop_map(Mutation::DuplicateLine),
    ]
}

/// The char boundary at or before `i % (len + 1)`.
fn boundary(s: &str, i: usize) -> usize {
    let mut i = i % (s.len() + 1);
    while !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// Byte ranges of attribute values (between the quotes of `="..."`).
fn attribute_values(s: &str) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut from = 0;
    while let Some(i) = s[from..].find("=\"") {
        let start = from + i + 2;
        match s[start..].find('"') {
            Some(j) => {
                out.push((start, start + j));
                from = start + j + 1;
            }
            None => break,
        }
    }
    out
}

/// Byte ranges of number-like tokens inside attribute values.
fn numbers(s: &str) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    for (a, b) in attribute_values(s) {
        let v = &s[a..b];
        let mut k = 0;
        for tok in v.split(' ') {
            if tok
                .chars()
                .next()
                .is_some_and(|c| c.is_ascii_digit() || c == '-' || c == '.')
            {
                out.push((a + k, a + k + tok.len()));
            }
            k += tok.len() + 1;
        }
    }
    out
}

/// Byte ranges of element names in start tags.
fn element_names(s: &str) -> Vec<(usize, usize)> {
    let b = s.as_bytes();
    let mut out = Vec::new();
    for i in 0..b.len() {
        if b[i] == b'<' && b.get(i + 1).is_some_and(|c| c.is_ascii_alphabetic()) {
            let end = (i + 1..b.len())
                .find(|&k| !(b[k].is_ascii_alphanumeric() || b[k] == b'_'))
                .unwrap_or(b.len());
            out.push((i + 1, end));
        }
    }
    out
}

fn apply(text: &mut String, m: &Mutation) {
    match m {
        Mutation::DeleteSpan(at, n) => {
            let a = boundary(text, *at);
            let b = boundary(text, a + n);
            if b > a {
                text.replace_range(a..b, "");
            }
        }
        Mutation::DuplicateAttribute(k) => {
            let vals = attribute_values(text);
            if vals.is_empty() {
                return;
            }
            let (vs, ve) = vals[k % vals.len()];
            // The attribute name runs back from `="` to the previous space.
            let name_start = text[..vs - 2].rfind(' ').map_or(0, |i| i + 1);
            let attr = format!(" {}", &text[name_start..=ve]);
            text.insert_str(ve + 1, &attr);
        }
        Mutation::ReplaceNumber(k, garbage) => {
            let nums = numbers(text);
            if nums.is_empty() {
                return;
            }
            let (a, b) = nums[k % nums.len()];
            text.replace_range(a..b, garbage);
        }
        Mutation::SwapElementNames(i, j) => {
            let names = element_names(text);
            if names.len() < 2 {
                return;
            }
            let (x, y) = (names[i % names.len()], names[j % names.len()]);
            let (first, second) = if x.0 < y.0 { (x, y) } else { (y, x) };
            if first == second {
                return;
            }
            let n1 = text[first.0..first.1].to_string();
            let n2 = text[second.0..second.1].to_string();
            text.replace_range(second.0..second.1, &n1);
            text.replace_range(first.0..first.1, &n2);
        }
        Mutation::RenameElement(k, name) => {
            let names = element_names(text);
            if names.is_empty() {
                return;
            }
            let (a, b) = names[k % names.len()];
            text.replace_range(a..b, name);
        }
        Mutation::Truncate(at) => {
            let a = boundary(text, *at);
            text.truncate(a);
        }
        Mutation::InsertBytes(at, bytes) => {
            let a = boundary(text, *at);
            text.insert_str(a, &String::from_utf8_lossy(bytes));
        }
        Mutation::InsertText(at, s) => {
            let a = boundary(text, *at);
            text.insert_str(a, s);
        }
        Mutation::DuplicateLine(k) => {
            let lines: Vec<&str> = text.split_inclusive('\n').collect();
            if lines.is_empty() {
                return;
            }
            let k = k % lines.len();
            let mut out = String::with_capacity(text.len() * 2);
            for (i, l) in lines.iter().enumerate() {
                out.push_str(l);
                if i == k {
                    out.push_str(l);
                    if !l.ends_with('\n') {
                        out.push('\n');
                    }
                }
            }
            *text = out;
        }
    }
}

#[test]
fn the_fuzz_base_machine_loads() {
    let m = Model::from_xml_str("fuzz.xml", FUZZ_BASE).expect("FUZZ_BASE loads");
    assert_eq!((m.body_count(), m.nv, m.nc), (4, 9, 6));
    assert_eq!(
        (m.servos.len(), m.spring_dampers.len(), m.loops.len()),
        (1, 1, 1)
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(384))]

    #[test]
    fn mutated_models_never_panic_and_errors_are_located(
        mutations in prop::collection::vec(mutation(), 1..4)
    ) {
        let mut text = FUZZ_BASE.to_string();
        for m in &mutations {
            apply(&mut text, m);
        }
        let result = std::panic::catch_unwind(|| {
            Model::from_xml_str("fuzz.xml", &text).map_err(Box::new)
        });
        prop_assert!(result.is_ok(), "the loader panicked on:\n{}", text);
        if let Ok(Err(e)) = result {
            let lines = text.lines().count();
            if !matches!(e.kind, ErrorKind::Io(_)) {
                prop_assert!(e.location.line >= 1, "no line: {} in:\n{}", e, text);
                prop_assert!(e.location.column >= 1, "no column: {} in:\n{}", e, text);
            }
            prop_assert!(
                e.location.line <= lines + 1,
                "line {} past the {} lines: {} in:\n{}", e.location.line, lines, e, text
            );
            prop_assert!(e.to_string().contains("fuzz.xml"), "{}", e);
        }
    }
}
