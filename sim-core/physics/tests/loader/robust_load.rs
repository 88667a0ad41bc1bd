//! Issue 18 ("Robustness: nothing a file, a request or a peer sends can stop the solver"),
//! findings 1-3, in process: every poisonous model of the issue, written by the test in a
//! temporary folder, ends in a clean error naming the path (or loads and steps 1 s), and a
//! seeded mutator turns the real machines of `models/` into hundreds of broken ones, each of
//! which must fail to load with an error or step 1 s without a panic.
//!
//! Loads that could hang (a FIFO, a device, a huge file) run on a helper thread with a
//! generous deadline, so that a regression fails the test instead of hanging the run. No
//! test asserts how long something took.

use sim_physics::load::limits;
use sim_physics::load::{LoadError, Loader};
use sim_physics::model::Model;
use sim_physics::step::{Command, Data, step};
use std::fs;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::Duration;

/// A generous bound for one load: only a hang reaches it.
const DEADLINE: Duration = Duration::from_secs(300);

struct TempDir(PathBuf);

impl TempDir {
    fn new(test: &str) -> TempDir {
        let dir =
            std::env::temp_dir().join(format!("sim-robust-load-{test}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).expect("create temp dir");
        TempDir(dir)
    }

    fn write(&self, rel: &str, text: impl AsRef<[u8]>) -> PathBuf {
        let path = self.0.join(rel);
        fs::create_dir_all(path.parent().expect("parent")).expect("create dir");
        fs::write(&path, text).expect("write file");
        path
    }

    fn path(&self, rel: &str) -> PathBuf {
        self.0.join(rel)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = fs::remove_dir_all(&self.0);
    }
}

/// Runs `f` on a helper thread and returns its result; fails the test if it takes longer
/// than [`DEADLINE`] (a read without end would otherwise hang the whole test run).
fn finishes<T: Send + 'static>(what: &str, f: impl FnOnce() -> T + Send + 'static) -> T {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(f());
    });
    match rx.recv_timeout(DEADLINE) {
        Ok(v) => v,
        Err(_) => panic!("{what}: did not finish within {DEADLINE:?} (a hang)"),
    }
}

/// Loads `path` on a helper thread.
fn load(path: &Path) -> Result<Model, Box<LoadError>> {
    let p = path.to_path_buf();
    finishes(&format!("loading {}", path.display()), move || {
        Loader::new(&p).load().map_err(Box::new)
    })
}

/// The error of a load that must fail; it must name `names` (a path) and contain each of
/// `needles`.
fn refused(path: &Path, names: &Path, needles: &[&str]) -> String {
    let e = match load(path) {
        Ok(_) => panic!("{} loaded but must be refused", path.display()),
        Err(e) => e.to_string(),
    };
    assert!(
        e.contains(&names.display().to_string()),
        "the error does not name {}: {e}",
        names.display()
    );
    for n in needles {
        assert!(e.contains(n), "the error does not say {n:?}: {e}");
    }
    e
}

/// Steps 1 s of simulated time with the channels pushed; returns the data. A fault is
/// allowed, a panic is not.
fn step_one_second(model: &Model) -> Data {
    let mut data = Data::new(model);
    let mut cmd = Command::default();
    for (k, c) in cmd.channels.iter_mut().enumerate().take(6) {
        *c = if k % 2 == 0 { 0.6 } else { -0.6 };
    }
    cmd.throttle = 1.0;
    let n = (1.0 / model.timestep).ceil() as usize;
    for _ in 0..n.min(20_000) {
        step(model, &mut data, &cmd);
        if data.fault.is_some() {
            break;
        }
    }
    data
}

/// The world geometry of [`ball`] unless a test gives its own: a 4 m square floor.
const FLOOR: &str = r#"    <collision name="floor" shape="box" size="4 4 1" xyz="0 0 -0.5"/>"#;

/// A one-body machine: a ball on a free joint above the world's geometry `env` (which the
/// ball's contact pair needs), with `solver` attributes.
fn ball(solver: &str, env: &str) -> String {
    format!(
        r#"<machine name="ball">
  <solver {solver}/>
  <environment>
    <marker name="start" xyz="0 0 0.6"/>
{env}
    <contact>
      <material name="m" stiffness="1e5" damping="2e3" friction="coulomb" mu="0.5"/>
    </contact>
  </environment>
  <body name="ball">
    <inertial mass="1" inertia="0.004 0.004 0.004"/>
    <collision name="s" shape="sphere" radius="0.1"/>
  </body>
  <joint name="j" type="free" parent="world.start" child="ball"/>
  <contact>
    <pair name="p" a="ball" b="world" material="m"/>
  </contact>
</machine>
"#
    )
}

// ---------------------------------------------------------------------------------------
// Finding 1: models that loaded and then killed the solver.

/// Issue 18, finding 1: a collision box of size 1e300 was accepted and the next step
/// panicked inside parry (`epa3.rs:100`). Now refused at the attribute; a box at the limit
/// (1e4 m) loads and steps 1 s without a fault.
#[test]
fn a_collision_box_beyond_the_size_limit_is_refused_and_one_at_it_steps() {
    let d = TempDir::new("box");
    let f = d.write(
        "huge.xml",
        ball(
            r#"timestep="0.001""#,
            r#"    <collision name="floor" shape="box" size="1e300 1e300 1" xyz="0 0 -0.5"/>"#,
        ),
    );
    let e = refused(&f, &f, &["size", "1e4"]);
    assert!(e.contains(":5:"), "{e}");

    let f = d.write(
        "limit.xml",
        ball(
            r#"timestep="0.001""#,
            r#"    <collision name="floor" shape="box" size="1e4 1e4 1" xyz="0 0 -0.5"/>"#,
        ),
    );
    let model = load(&f).unwrap_or_else(|e| panic!("{e}"));
    let data = step_one_second(&model);
    assert!(data.fault.is_none(), "{:?}", data.fault_message(&model));
    assert!(data.time > 0.99);
    // On the box, not through it (the free joint's z is from the start marker at 0.6 m).
    let z = 0.6 + data.q()[2];
    assert!(z > 0.05 && z < 0.6, "{:?}", data.q());

    for shape in [
        r#"shape="sphere" radius="1e300""#,
        r#"shape="cylinder" radius="0.1" length="1e300""#,
        r#"shape="capsule" radius="1e-300" length="1""#,
        r#"shape="box" size="1 1 1" xyz="1e300 0 0""#,
    ] {
        let f = d.write(
            "shape.xml",
            ball(
                r#"timestep="0.001""#,
                &format!(r#"    <collision name="floor" {shape}/>"#),
            ),
        );
        refused(&f, &f, &["(the loader's"]);
    }
}

/// Issue 18, finding 1: a terrain of 100 000 × 100 000 (or 30 000²) aborted the process on
/// allocation failure, `nx = ny = u64::MAX` killed the control thread. Now the cell count
/// is checked (with `checked_mul`) before anything is allocated.
#[test]
fn a_terrain_grid_beyond_the_cell_limit_is_refused_before_allocating() {
    let d = TempDir::new("grid");
    let max = u64::MAX.to_string();
    for (nx, ny) in [
        ("100000", "100000"),
        ("30000", "30000"),
        (max.as_str(), max.as_str()),
        ("2", max.as_str()),
        ("4000001", "2"),
    ] {
        let f = d.write(
            "grid.xml",
            ball(
                r#"timestep="0.001""#,
                &format!(
                    r#"    <terrain name="ground" nx="{nx}" ny="{ny}" dx="0.001" dy="0.001" origin="-1 -1" height="0"/>"#
                ),
            ),
        );
        refused(&f, &f, &["cells", "MAX_GRID_CELLS"]);
    }
    // Larger than usize: not an integer at all.
    let f = d.write(
        "grid.xml",
        ball(
            r#"timestep="0.001""#,
            r#"    <terrain name="ground" nx="99999999999999999999999" ny="3" dx="1" dy="1" height="0"/>"#,
        ),
    );
    refused(&f, &f, &["nx", "not a non-negative integer"]);
    // The same cap for the soil bed, and a spacing that would make the grid degenerate.
    let f = d.write(
        "grid.xml",
        ball(
            r#"timestep="0.001""#,
            r#"    <soil nx="100000" ny="100000" dx="0.1" dy="0.1" height="0"/>"#,
        ),
    );
    refused(&f, &f, &["cells"]);
    let f = d.write(
        "grid.xml",
        ball(
            r#"timestep="0.001""#,
            r#"    <terrain name="ground" nx="3" ny="3" dx="1e-300" dy="1" height="0"/>"#,
        ),
    );
    refused(&f, &f, &["dx", "MIN_GRID_SPACING"]);
    // A grid within the limits loads and the ball stands on it.
    let f = d.write(
        "grid.xml",
        ball(
            r#"timestep="0.001""#,
            r#"    <terrain name="ground" nx="2000" ny="2000" dx="0.01" dy="0.01" origin="-10 -10" height="0"/>"#,
        ),
    );
    let model = load(&f).unwrap_or_else(|e| panic!("{e}"));
    let data = step_one_second(&model);
    assert!(data.fault.is_none(), "{:?}", data.fault_message(&model));
}

/// Issue 18, finding 1: `timestep="1e-300"` was accepted: an offline run hung, the live
/// solver froze in time without a warning. Now the step lies in [1e-6, 0.1] s.
#[test]
fn a_timestep_outside_its_bounds_is_refused() {
    let d = TempDir::new("timestep");
    for h in ["1e-300", "1e-7", "0.2", "1e300"] {
        let f = d.write("h.xml", ball(&format!(r#"timestep="{h}""#), FLOOR));
        refused(&f, &f, &["timestep", "MIN_TIMESTEP"]);
    }
    let f = d.write(
        "h.xml",
        ball(r#"projection_iterations="1000000000""#, FLOOR),
    );
    refused(&f, &f, &["projection_iterations"]);
    // The bounds themselves load.
    for h in ["1e-6", "0.1"] {
        let f = d.write("h.xml", ball(&format!(r#"timestep="{h}""#), FLOOR));
        let m = load(&f).unwrap_or_else(|e| panic!("{h}: {e}"));
        assert_eq!(m.timestep, h.parse::<f64>().unwrap());
    }
}

/// Issue 18, finding 1: other quantities that could make the step panic, hang or allocate
/// without bound: masses and inertias, positions, initial coordinates.
#[test]
fn masses_inertias_positions_and_initial_coordinates_are_bounded() {
    let d = TempDir::new("ranges");
    let base = ball(r#"timestep="0.001""#, FLOOR);
    for (from, to, needle) in [
        (r#"mass="1""#, r#"mass="1e300""#, "mass"),
        (r#"mass="1""#, r#"mass="1e-300""#, "mass"),
        (
            r#"inertia="0.004 0.004 0.004""#,
            r#"inertia="1e300 1e300 1e300""#,
            "inertia",
        ),
        (r#"xyz="0 0 0.6""#, r#"xyz="0 0 1e300""#, "xyz"),
        (
            r#"child="ball"/>"#,
            r#"child="ball" q0="1e300 0 0 1 0 0 0"/>"#,
            "q0",
        ),
        (
            r#"child="ball"/>"#,
            r#"child="ball" v0="0 0 1e300 0 0 0"/>"#,
            "v0",
        ),
    ] {
        assert!(base.contains(from), "{from}");
        let f = d.write("r.xml", base.replace(from, to));
        refused(&f, &f, &[needle, "the loader's"]);
    }
}

// ---------------------------------------------------------------------------------------
// Finding 2: unbounded reads.

fn mkfifo(path: &Path) {
    let st = std::process::Command::new("mkfifo")
        .arg(path)
        .status()
        .expect("run mkfifo");
    assert!(st.success(), "mkfifo {}", path.display());
}

/// A small excavator-free machine in a folder, with an environment file, a component and
/// a terrain height file, for pointing each of them at something that is not a file.
fn folder_machine(d: &TempDir) -> PathBuf {
    d.write(
        "m/machine.xml",
        r#"<machine name="m">
  <environment file="environment.xml"/>
  <component name="arm" path="arm"/>
</machine>
"#,
    );
    d.write(
        "m/environment.xml",
        r#"<environment name="site">
  <terrain name="ground" nx="2" ny="2" dx="10" dy="10" origin="-5 -5" file="ground.txt"/>
  <collision name="bin" shape="mesh" file="bin.obj"/>
</environment>
"#,
    );
    d.write("m/ground.txt", "0 0\n0 0\n");
    d.write(
        "m/bin.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n",
    );
    d.write(
        "m/arm/component.xml",
        r#"<component name="arm">
  <body name="arm">
    <inertial mass="2" com="0.5 0 0" inertia="0.01 0.2 0.2"/>
  </body>
  <joint name="shoulder" type="revolute" parent="world" child="arm" axis="0 1 0"/>
</component>
"#,
    );
    let m = d.path("m");
    load(&m).unwrap_or_else(|e| panic!("the base machine must load: {e}"));
    m
}

/// Issue 18, finding 2: `machine.xml`, an environment or component file, or the terrain
/// height file pointing at `/dev/zero` or `/dev/urandom` was read until memory ran out; a
/// FIFO hung the loader. Now every file goes through one reader that refuses anything but
/// a regular file, by kind, before reading a byte.
#[test]
fn devices_fifos_and_directories_are_refused_by_kind_for_every_file_a_model_names() {
    let d = TempDir::new("kinds");
    let m = folder_machine(&d);
    let files = [
        "machine.xml",
        "environment.xml",
        "arm/component.xml",
        "ground.txt",
        "bin.obj",
    ];
    for rel in files {
        let path = m.join(rel);
        let original = fs::read(&path).unwrap();
        for (kind, needle) in [
            ("/dev/zero", "character device"),
            ("/dev/urandom", "character device"),
            ("fifo", "FIFO"),
            ("dir", "directory"),
        ] {
            fs::remove_file(&path).unwrap();
            match kind {
                "fifo" => mkfifo(&path),
                "dir" => fs::create_dir(&path).unwrap(),
                dev => std::os::unix::fs::symlink(dev, &path).unwrap(),
            }
            let e = refused(&m, &path, &[needle, "not a regular file"]);
            assert!(!e.contains('\0'), "{e}");
            if kind == "dir" {
                fs::remove_dir(&path).unwrap();
            } else {
                fs::remove_file(&path).unwrap();
            }
            fs::write(&path, &original).unwrap();
        }
    }
    load(&m).expect("restored");
}

/// Issue 18, finding 2: 200 MB of newlines took 2.26 GB to load. Now refused by its size
/// before it is read (64 MiB for an XML file; the height file has its own bound).
#[test]
fn a_200_mb_file_of_newlines_is_refused_by_size() {
    let d = TempDir::new("newlines");
    let f = d.path("machine.xml");
    {
        use std::io::Write;
        let mut w = std::io::BufWriter::new(fs::File::create(&f).unwrap());
        let chunk = vec![b'\n'; 1 << 20];
        for _ in 0..200 {
            w.write_all(&chunk).unwrap();
        }
    }
    refused(&f, &f, &["larger than the limit", "67108864"]);
    // Just over the limit is refused too; the loader never reads the rest.
    let g = d.path("over.xml");
    let mut text = ball(r#"timestep="0.001""#, FLOOR);
    text.push_str(&" ".repeat(limits::MAX_XML_BYTES as usize + 1 - text.len()));
    fs::write(&g, &text).unwrap();
    refused(&g, &g, &["larger than the limit"]);
    let _ = fs::remove_file(&f);
}

/// Issue 18, finding 2: 200 000 world markers (7 MB) took 682 s to load: a linear search
/// of the markers read so far for each new one's name. Now an index: it must finish (the
/// helper thread fails the test long before CI's patience runs out) and load them all.
#[test]
fn two_hundred_thousand_world_markers_load() {
    let d = TempDir::new("markers");
    let mut s = String::from("<machine name=\"markers\">\n  <environment>\n");
    for k in 0..200_000 {
        s.push_str(&format!(
            "    <marker name=\"m{k}\" xyz=\"{}.{:02} 0 0\"/>\n",
            k % 100,
            k % 97
        ));
    }
    s.push_str("  </environment>\n");
    s.push_str(
        "  <body name=\"b\"><inertial mass=\"1\" inertia=\"0.1 0.1 0.1\"/></body>\n  <joint name=\"j\" type=\"revolute\" parent=\"world.m199999\" child=\"b\"/>\n</machine>\n",
    );
    assert!(s.len() > 7_000_000, "{}", s.len());
    let f = d.write("machine.xml", &s);
    let model = load(&f).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(model.markers.len(), 200_000);
    let data = step_one_second(&model);
    assert!(data.fault.is_none());

    // A duplicate among them is still found, naming both places.
    let dup = s.replace("name=\"m150000\"", "name=\"m7\"");
    let f = d.write("dup.xml", &dup);
    refused(&f, &f, &["duplicate world marker name 'm7'", ":10:"]);
}

/// The element cap (1 000 000 per file) refuses a file of more elements, at the element
/// that crosses it.
#[test]
fn more_elements_than_the_file_limit_are_refused() {
    let d = TempDir::new("elements");
    let mut s = String::with_capacity(26 * limits::MAX_ELEMENTS + 200);
    s.push_str("<machine name=\"e\">\n<environment>\n");
    for _ in 0..limits::MAX_ELEMENTS {
        s.push_str("<gravity value=\"0 0 1\"/>\n");
    }
    s.push_str("</environment>\n</machine>\n");
    let f = d.write("machine.xml", &s);
    refused(&f, &f, &["more than 1000000 elements"]);
}

// ---------------------------------------------------------------------------------------
// Finding 3: error texts that leaked file contents.

/// Issue 18, finding 3: loading `/etc/passwd` through the control service returned its
/// first ~100 bytes in the answer. Now the message names the path and the reason only.
#[test]
fn errors_never_echo_the_contents_of_a_file_that_is_not_this_formats_xml() {
    let e = refused(
        Path::new("/etc/passwd"),
        Path::new("/etc/passwd"),
        &["not an XML file"],
    );
    assert!(!e.contains("root:"), "{e}");
    assert!(e.len() < 200, "{e}");

    let d = TempDir::new("leaks");
    let secret = "root:x:0:0:hunter2";
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("binary.xml", (0..=255u8).collect(), "not an XML file"),
        ("utf16.xml", vec![0xff, 0xfe, b'<', 0, b'm', 0], "UTF-16"),
        (
            "latin1.xml",
            format!("<machine name=\"m\">\n<!-- {secret} \u{0} -->\n")
                .into_bytes()
                .into_iter()
                .chain([0xe9, 0xff])
                .collect(),
            "not UTF-8",
        ),
        (
            "text.xml",
            format!("<machine name=\"m\">{secret}</machine>").into_bytes(),
            "unexpected text",
        ),
        (
            "html.xml",
            format!("<html><body>{secret}</body></html>").into_bytes(),
            "unexpected text",
        ),
        (
            "entity.xml",
            "<machine name=\"&hunter2;\"/>".to_string().into_bytes(),
            "unknown entity",
        ),
        (
            "tag.xml",
            format!("<machine name=\"m\"><{secret}/></machine>").into_bytes(),
            "not a name",
        ),
        (
            "attr.xml",
            format!("<machine name=\"m\" {secret}=\"1\"/>").into_bytes(),
            "not a name",
        ),
        (
            "endtag.xml",
            "<machine name=\"m\"><body></root:x:0:0:hunter2></machine>"
                .to_string()
                .into_bytes(),
            "expected </body>",
        ),
        (
            "doctype.xml",
            "<!DOCTYPE m [<!ENTITY x \"root:x:0:0:hunter2\">]><machine name=\"&x;\"/>"
                .to_string()
                .into_bytes(),
            "unknown entity",
        ),
    ];
    for (name, bytes, needle) in cases {
        let f = d.write(name, &bytes);
        let e = refused(&f, &f, &[needle]);
        assert!(
            !e.contains("hunter2") && !e.contains("root:"),
            "{name}: {e}"
        );
    }
    // A height file that is not numbers: the line is named, not quoted.
    let m = folder_machine(&d);
    fs::write(m.join("ground.txt"), format!("0 0\n{secret}\n")).unwrap();
    let e = refused(&m, &m.join("environment.xml"), &["ground.txt", "line 2"]);
    assert!(!e.contains("hunter2"), "{e}");
    // Nor is a mesh line.
    fs::write(m.join("ground.txt"), "0 0\n0 0\n").unwrap();
    fs::write(m.join("bin.obj"), format!("v 0 0 0\nv {secret} 1 2\n")).unwrap();
    let e = refused(&m, &m.join("environment.xml"), &["bin.obj"]);
    assert!(!e.contains("hunter2"), "{e}");
    // A value of a valid model is quoted, but at most 40 characters of it.
    let long = "z".repeat(500);
    let f = d.write("long.xml", ball(&format!(r#"timestep="{long}""#), FLOOR));
    let e = refused(&f, &f, &["is not a number", "…"]);
    assert!(!e.contains(&"z".repeat(41)), "{e}");
}

// ---------------------------------------------------------------------------------------
// The generator: the real machines, broken on purpose.

/// SplitMix64: a seeded, deterministic source for the mutator.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }

    fn pick<'a, T>(&mut self, v: &'a [T]) -> &'a T {
        &v[self.below(v.len())]
    }
}

/// The values a mutated number takes: the extremes of the issue and their neighbours.
const EXTREMES: &[&str] = &[
    "0",
    "-0",
    "-1",
    "1e300",
    "-1e300",
    "NaN",
    "inf",
    "-inf",
    "1e-300",
    "-1e-300",
    "1e308",
    "18446744073709551615",
    "99999999999999999999999",
    "4294967296",
    "100000",
    "1e9",
    "1e-9",
    "0.5",
];

/// Byte ranges of attribute values (between the quotes of `="..."`).
fn attribute_values(s: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i + 1 < s.len() {
        if s[i] == b'=' && s[i + 1] == b'"' {
            let start = i + 2;
            match s[start..].iter().position(|&c| c == b'"') {
                Some(j) => {
                    out.push((start, start + j));
                    i = start + j + 1;
                    continue;
                }
                None => break,
            }
        }
        i += 1;
    }
    out
}

/// Byte ranges of number-like tokens inside attribute values (and, in files that are not
/// XML, anywhere).
fn numbers(s: &[u8], xml: bool) -> Vec<(usize, usize)> {
    let spans = if xml {
        attribute_values(s)
    } else {
        vec![(0, s.len())]
    };
    let mut out = Vec::new();
    for (a, b) in spans {
        let mut k = a;
        while k < b {
            let start = k;
            while k < b && !s[k].is_ascii_whitespace() && s[k] != b',' {
                k += 1;
            }
            let tok = &s[start..k];
            if tok
                .first()
                .is_some_and(|c| c.is_ascii_digit() || *c == b'-' || *c == b'.')
                && tok
                    .iter()
                    .all(|c| c.is_ascii_digit() || b"-.eE+".contains(c))
            {
                out.push((start, k));
            }
            k += 1;
        }
    }
    out
}

/// Byte ranges of self-closing elements `<name .../>`.
fn empty_elements(s: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    for i in 0..s.len() {
        if s[i] == b'<'
            && s.get(i + 1).is_some_and(|c| c.is_ascii_alphabetic())
            && let Some(j) = s[i..].iter().position(|&c| c == b'>')
            && s[i + j - 1] == b'/'
        {
            out.push((i, i + j + 1));
        }
    }
    out
}

/// Applies one mutation, returning what it did (for a failure's message).
fn mutate(text: &mut Vec<u8>, xml: bool, rng: &mut Rng) -> String {
    let len = text.len();
    match rng.below(10) {
        0..=3 => {
            let nums = numbers(text, xml);
            if nums.is_empty() {
                return "no number to replace".into();
            }
            let (a, b) = *rng.pick(&nums);
            let v = *rng.pick(EXTREMES);
            let old = String::from_utf8_lossy(&text[a..b]).into_owned();
            text.splice(a..b, v.bytes());
            format!("number '{old}' at byte {a} -> '{v}'")
        }
        4 => {
            let vals = attribute_values(text);
            if vals.is_empty() {
                return "no attribute value to replace".into();
            }
            let (a, b) = *rng.pick(&vals);
            let v = *rng.pick(&[
                "",
                " ",
                "world",
                "1e300 1e300 1e300",
                "0 0 0",
                "true",
                "x.y.z",
            ]);
            let old = String::from_utf8_lossy(&text[a..b]).into_owned();
            text.splice(a..b, v.bytes());
            format!("attribute value '{old}' at byte {a} -> '{v}'")
        }
        5 => {
            let els = empty_elements(text);
            if els.is_empty() {
                return "no element to duplicate".into();
            }
            let (a, b) = *rng.pick(&els);
            let times = *rng.pick(&[1usize, 2, 50]);
            let el = text[a..b].to_vec();
            let mut ins = Vec::new();
            for _ in 0..times {
                ins.push(b'\n');
                ins.extend_from_slice(&el);
            }
            text.splice(b..b, ins);
            format!("element at byte {a} duplicated {times} times")
        }
        6 => {
            let els = empty_elements(text);
            if els.is_empty() {
                return "no element to delete".into();
            }
            let (a, b) = *rng.pick(&els);
            text.drain(a..b);
            format!("element at byte {a}..{b} deleted")
        }
        7 => {
            let at = rng.below(len + 1);
            text.truncate(at);
            format!("truncated at byte {at}")
        }
        _ => {
            let at = rng.below(len + 1);
            let n = 1 + rng.below(8);
            let bytes: Vec<u8> = (0..n).map(|_| rng.next() as u8).collect();
            text.splice(at..at, bytes.iter().copied());
            format!("garbage {bytes:?} inserted at byte {at}")
        }
    }
}

fn copy_tree(from: &Path, to: &Path) {
    fs::create_dir_all(to).unwrap();
    for e in fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let (src, dst) = (e.path(), to.join(e.file_name()));
        if e.file_type().unwrap().is_dir() {
            copy_tree(&src, &dst);
        } else {
            fs::copy(&src, &dst).unwrap();
        }
    }
}

/// The files of a machine folder that the mutator edits: its XML files, height files and
/// meshes.
fn model_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            model_files(&p, out);
        } else if p
            .extension()
            .is_some_and(|x| x == "xml" || x == "txt" || x == "obj")
        {
            out.push(p);
        }
    }
    out.sort();
}

enum Outcome {
    Refused(String),
    Stepped { faulted: bool },
}

fn run_case(dir: &Path) -> Outcome {
    match Loader::new(dir).load() {
        Err(e) => Outcome::Refused(e.to_string()),
        Ok(model) => {
            let data = step_one_second(&model);
            assert!(
                data.fault.is_some() || data.time >= 1.0 - 1e-9 || data.steps >= 20_000,
                "stopped at t = {} after {} steps without a fault",
                data.time,
                data.steps
            );
            Outcome::Stepped {
                faulted: data.fault.is_some(),
            }
        }
    }
}

/// Issue 18, all three findings at once: 600 mutated copies of `models/excavator` and
/// `models/harvester` (numbers replaced by 0, -1, ±1e300, NaN, inf, 1e-300, huge
/// integers; values replaced; elements duplicated and deleted; files truncated; garbage
/// bytes inserted; one to three mutations of one file each). Each must load with an error
/// naming a file of the machine, or step 1 s (a fault is allowed); a panic anywhere fails
/// the test with the mutation that caused it. The limits bound the memory of every case.
/// The mutated machines run in a child process of this test binary under an address-space
/// limit of 4 GiB (`ulimit -v`), so that a case that tried to allocate without bound fails
/// the test (an allocation failure aborts the child) instead of exhausting the machine.
#[test]
fn mutated_models_load_with_an_error_or_step_one_second_without_a_panic() {
    if std::env::var_os("SIM_MUTATED_MODELS_CHILD").is_some() {
        return mutated_models_in_this_process();
    }
    let exe = std::env::current_exe().expect("the test binary");
    let out = std::process::Command::new("sh")
        .arg("-c")
        .arg("ulimit -v 4194304 && exec \"$0\" \"$@\"")
        .arg(&exe)
        .args([
            "--exact",
            "robust_load::mutated_models_load_with_an_error_or_step_one_second_without_a_panic",
            "--nocapture",
            "--test-threads=1",
        ])
        .env("SIM_MUTATED_MODELS_CHILD", "1")
        .output()
        .expect("run the test binary under ulimit -v");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    println!("{text}");
    assert!(
        out.status.success(),
        "the mutated models failed under a 4 GiB address-space limit ({}):\n{text}",
        out.status
    );
    assert!(
        text.contains("1 passed"),
        "the child ran no mutated-model test:\n{text}"
    );
}

fn mutated_models_in_this_process() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models");
    let d = TempDir::new("mutated");
    let mut machines = Vec::new();
    for name in ["excavator", "harvester"] {
        let dir = d.path(name);
        copy_tree(&root.join(name), &dir);
        let mut files = Vec::new();
        model_files(&dir, &mut files);
        let originals: Vec<Vec<u8>> = files.iter().map(|f| fs::read(f).unwrap()).collect();
        load(&dir).unwrap_or_else(|e| panic!("{name} must load unmutated: {e}"));
        machines.push((dir, files, originals));
    }
    let mut rng = Rng(0x5eed_0018);
    let cases = 600;
    let (mut refused_n, mut stepped, mut faulted) = (0, 0, 0);
    let mut failures = Vec::new();
    for case in 0..cases {
        let (dir, files, originals) = &machines[case % 2];
        // The machine, environment and component files most often; height files and meshes
        // now and then.
        let k = rng.below(files.len());
        let file = &files[k];
        let xml = file.extension().is_some_and(|x| x == "xml");
        let mut text = originals[k].clone();
        let mut what = Vec::new();
        for _ in 0..1 + rng.below(3) {
            what.push(mutate(&mut text, xml, &mut rng));
        }
        fs::write(file, &text).unwrap();
        let desc = format!(
            "case {case}, {}: {}",
            file.strip_prefix(&d.0).unwrap_or(file).display(),
            what.join("; ")
        );
        let dir2 = dir.clone();
        let result = finishes(&desc, move || {
            catch_unwind(AssertUnwindSafe(|| run_case(&dir2))).map_err(|p| {
                p.downcast_ref::<String>()
                    .cloned()
                    .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default()
            })
        });
        match result {
            Err(panic) => failures.push(format!("{desc}: PANICKED: {panic}")),
            Ok(Outcome::Refused(e)) => {
                refused_n += 1;
                if !e.contains(&dir.display().to_string()) {
                    failures.push(format!(
                        "{desc}: the error names no file of the machine: {e}"
                    ));
                }
                if e.len() > 2000 {
                    failures.push(format!("{desc}: a {} byte error", e.len()));
                }
            }
            Ok(Outcome::Stepped { faulted: f }) => {
                stepped += 1;
                faulted += f as usize;
            }
        }
        fs::write(file, &originals[k]).unwrap();
    }
    println!(
        "{cases} mutated models: {refused_n} refused, {stepped} stepped 1 s ({faulted} of them faulted)"
    );
    assert!(
        failures.is_empty(),
        "{} of {cases} cases failed:\n{}",
        failures.len(),
        failures
            .iter()
            .take(20)
            .cloned()
            .collect::<Vec<_>>()
            .join("\n")
    );
    assert!(
        refused_n > 50 && stepped > 50,
        "{refused_n} refused, {stepped} stepped"
    );
}
