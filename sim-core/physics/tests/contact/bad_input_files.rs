//! Bad contact input in model files on disk, as a user writes them: an empty mesh, a flat
//! hull, a zero-extent shape, negative soil parameters. Each load error names the model
//! file, the line of the element, the element and what is wrong.

use sim_physics::model::Model;
use std::path::PathBuf;

/// A folder with `machine.xml` (the `env` lines at line 4, the `body` lines at line 9)
/// and the given extra files.
pub(crate) fn write(tag: &str, env: &str, body: &str, files: &[(&str, &str)]) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("contact_bad_{tag}_{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    for (name, text) in files {
        std::fs::write(dir.join(name), text).expect("write");
    }
    let text = format!(
        r#"<machine name="m">
  <environment>
    <gravity value="0 0 -9.81"/>
{env}
    <terrain name="ground" nx="2" ny="2" dx="10" dy="10" origin="-5 -5" height="0"/>
  </environment>
  <body name="block">
    <inertial mass="10" inertia="1 1 1"/>
{body}
  </body>
  <joint name="float" type="free" parent="world" child="block" q0="0 0 1 1 0 0 0"/>
</machine>
"#
    );
    std::fs::write(dir.join("machine.xml"), text).expect("write");
    dir
}

pub(crate) fn load_err(dir: &PathBuf) -> String {
    let e = match Model::load(dir) {
        Ok(_) => panic!("{} loaded", dir.display()),
        Err(e) => e.to_string(),
    };
    println!("{e}");
    let _ = std::fs::remove_dir_all(dir);
    e
}

#[test]
fn an_empty_mesh_names_the_mesh_file_the_model_file_line_and_element() {
    let dir = write(
        "empty",
        r#"    <collision name="bin" shape="mesh" file="empty.obj"/>"#,
        "",
        &[("empty.obj", "# exported with no faces\nv 0 0 0\n")],
    );
    let e = load_err(&dir);
    assert!(e.contains("machine.xml:4:"), "{e}");
    assert!(e.contains("collision[bin]"), "{e}");
    assert!(e.contains("empty.obj"), "{e}");
    assert!(e.contains("has no triangles"), "{e}");
}

#[test]
fn a_flat_hull_on_a_body_names_the_line_and_says_degenerate() {
    let dir = write(
        "flat",
        "",
        r#"    <collision name="plate" shape="mesh" file="flat.obj"/>"#,
        &[(
            "flat.obj",
            "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n",
        )],
    );
    let e = load_err(&dir);
    assert!(e.contains("machine.xml:9:"), "{e}");
    assert!(e.contains("plate"), "{e}");
    assert!(e.contains("degenerate convex hull"), "{e}");
}

#[test]
fn zero_extent_shapes_name_the_line_and_the_attribute() {
    for (tag, shape, what) in [
        ("box", r#"shape="box" size="1 0 1""#, "size"),
        ("sphere", r#"shape="sphere" radius="0""#, "radius"),
        (
            "capsule",
            r#"shape="capsule" radius="0.1" length="-1""#,
            "length",
        ),
    ] {
        let dir = write(
            tag,
            "",
            &format!(r#"    <collision name="c" {shape}/>"#),
            &[],
        );
        let e = load_err(&dir);
        assert!(e.contains("machine.xml:9:"), "{tag}: {e}");
        assert!(e.contains(what), "{tag}: {e}");
    }
}

#[test]
fn negative_soil_parameters_name_the_line_and_the_parameter() {
    for (attr, value) in [
        ("cohesion", "-5"),
        ("density", "-2000"),
        ("friction_angle", "-0.1"),
        ("surcharge", "-1"),
    ] {
        let soil = format!(
            r#"    <soil density="2000" friction_angle="0.6" tool_friction_angle="0.38" max_depth="1" nx="4" ny="4" dx="0.5" dy="0.5" origin="0 0" height="0" {attr}="{value}"/>"#
        )
        .replacen(&format!(r#" {attr}="2000""#), "", 1)
        .replacen(&format!(r#" {attr}="0.6""#), "", 1);
        let dir = write(attr, &soil, "", &[]);
        let e = load_err(&dir);
        assert!(e.contains("machine.xml:4:"), "{attr}: {e}");
        assert!(e.contains(attr) && e.contains(value), "{attr}: {e}");
    }
}
