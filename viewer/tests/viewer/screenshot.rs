//! `viewer --screenshot` under Xvfb with the real solver: the picture is not blank, and the
//! bucket's pixels (colour-coded picking) are where the state puts the bucket.

use crate::support::*;

use sim_physics::model::Model;

/// The camera of the picking shot.
const EYE: [f64; 3] = [10.0, -12.0, 7.0];
const TARGET: [f64; 3] = [2.5, 0.0, 1.0];
const SIZE: (u32, u32) = (640, 480);

fn triple(v: [f64; 3]) -> String {
    format!("{},{},{}", v[0], v[1], v[2])
}

/// `bucket_centre X Y Z` from the viewer's report line.
fn reported_centre(out: &str) -> [f64; 3] {
    let line = out
        .lines()
        .find(|l| l.contains("bucket_centre"))
        .unwrap_or_else(|| panic!("no bucket_centre in:\n{out}"));
    let nums: Vec<f64> = line
        .split("bucket_centre")
        .nth(1)
        .unwrap_or("")
        .split_whitespace()
        .map(|x| x.parse().expect("number"))
        .collect();
    [nums[0], nums[1], nums[2]]
}

#[test]
fn screenshot_is_not_blank_and_the_bucket_is_where_the_state_says() {
    let Some(x) = display_or_skip("screenshot_is_not_blank_and_the_bucket_is_where_the_state_says")
    else {
        return;
    };
    let prefix = prefix("shot");
    let mut client = Client::new(&prefix);
    let mut solver = spawn_solver(&prefix, &["--watchdog-ms", "100"]);
    client.wait_state(
        "from the solver",
        || solver.assert_running(),
        |s| s.step_count > 10,
    );

    // Swing the upper structure away from its start, so "where the state says" is not
    // where the model starts; then let go (the watchdog puts the valves to neutral).
    let model = Model::load(workspace_root().join("models/excavator")).expect("model");
    let slew_body = model.joint_body("slew").expect("slew joint");
    let slew_q = model.bodies[slew_body].joint.q_adr;
    let end = std::time::Instant::now() + PATIENCE;
    loop {
        client.send(&[(0, 1.0)], 0.8);
        let s = client.newest_state(|| solver.assert_running());
        if s.q[slew_q] > 0.9 {
            break;
        }
        assert!(std::time::Instant::now() < end, "the upper did not turn");
        solver.assert_running();
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    let still = client.wait_state(
        "at rest after the watchdog",
        || solver.assert_running(),
        |s| s.safety_state != 0 && s.v[..s.nv as usize].iter().all(|v| v.abs() < 0.02),
    );

    // The picking shot.
    let pick_png = temp_file("pick.png");
    let mut v = spawn_viewer(
        &prefix,
        &[
            "--screenshot",
            pick_png.to_str().expect("utf-8 temp path"),
            "--pick",
            "--size",
            &format!("{}x{}", SIZE.0, SIZE.1),
            "--eye",
            &triple(EYE),
            "--target",
            &triple(TARGET),
        ],
        &x.display,
    );
    let status = v.wait();
    assert!(status.success(), "viewer failed: {status}\n{}", v.output());
    let out = v.stdout();
    assert!(out.contains("of state seq"), "{out}");
    let centre = reported_centre(&out);

    // The viewer drew the state the test sees: the bucket's visual centre from the test's
    // own reading of the state and the model.
    let after = client.newest_state(|| solver.assert_running());
    let bucket = model.body_index("bucket").expect("bucket body");
    let visual = &model.bodies[bucket].visuals[0];
    let p = after.body_position[bucket];
    let q = after.body_quaternion[bucket];
    let pose = nalgebra::Isometry3::from_parts(
        nalgebra::Translation3::new(p[0], p[1], p[2]),
        nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            q[0], q[1], q[2], q[3],
        )),
    );
    let expected = pose * visual.pose * nalgebra::Point3::origin();
    let d = (nalgebra::Point3::from(centre) - expected).norm();
    assert!(
        d < 0.05,
        "viewer's bucket {centre:?} vs state's {expected} ({d} m)"
    );
    // ... and not where it was before the swing.
    let p0 = still.body_position[bucket];
    assert!(
        p0[1].abs() > 1.0,
        "the bucket did not swing sideways: {p0:?}"
    );

    // Its pixels are where the camera projects it.
    let img = Image::read(&pick_png);
    assert_eq!((img.width, img.height), SIZE);
    let colour = viewer::scene::pick_colour(bucket);
    let (n, cx, cy) = img.region(colour, 8);
    assert!(n > 100, "only {n} bucket pixels of colour {colour:?}");
    let (px, py) = project(
        centre,
        EYE,
        TARGET,
        viewer::scene::FOV_Y_DEG as f64,
        SIZE.0,
        SIZE.1,
    )
    .expect("bucket in front of the camera");
    let off = ((cx - px).powi(2) + (cy - py).powi(2)).sqrt();
    println!(
        "bucket: {n} pixels, centroid ({cx:.1}, {cy:.1}), projected centre ({px:.1}, {py:.1}), \
         {off:.1} px apart"
    );
    assert!(
        off < 20.0,
        "bucket pixels {off:.1} px from where the state puts it"
    );
    // The big bodies show in their colours too.
    for name in ["upper", "boom", "arm", "carriage"] {
        let i = model.body_index(name).expect("body");
        let (n, _, _) = img.region(viewer::scene::pick_colour(i), 8);
        assert!(n > 100, "body {name}: {n} pixels");
    }

    // The ordinary shot: scene, HUD and plots.
    let png = temp_file("full.png");
    let mut v = spawn_viewer(
        &prefix,
        &[
            "--screenshot",
            png.to_str().expect("utf-8"),
            "--size",
            "1280x720",
        ],
        &x.display,
    );
    assert!(v.wait().success(), "{}", v.output());
    let img = Image::read(&png);
    let colours = img.distinct_colours();
    println!("full screenshot: {colours} distinct colours");
    assert!(
        colours > 200,
        "a blank-looking screenshot: {colours} colours"
    );
    // The scene's sky shows right of the panel, above the plots.
    let sky = img.pixel(1200, 40);
    assert!(sky[2] > sky[0], "no sky at the top right: {sky:?}");

    let _ = std::fs::remove_file(&pick_png);
    let _ = std::fs::remove_file(&png);
    assert!(solver.terminate().success(), "{}", solver.output());
}

#[test]
fn without_a_solver_the_screenshot_shows_the_waiting_screen() {
    let Some(x) = display_or_skip("without_a_solver_the_screenshot_shows_the_waiting_screen")
    else {
        return;
    };
    let prefix = prefix("nosolver");
    let png = temp_file("waiting.png");
    let mut v = spawn_viewer(
        &prefix,
        &[
            "--screenshot",
            png.to_str().expect("utf-8"),
            "--wait",
            "0.5",
            "--size",
            "800x600",
        ],
        &x.display,
    );
    assert!(v.wait().success(), "{}", v.output());
    assert!(v.stdout().contains("waiting screen"), "{}", v.output());
    assert!(Image::read(&png).distinct_colours() > 20);
    let _ = std::fs::remove_file(&png);
}

#[test]
fn without_a_display_the_viewer_says_why_and_does_not_panic() {
    let prefix = prefix("nodisplay");
    for args in [vec!["--screenshot", "/tmp/never.png"], vec![]] {
        let mut a = vec!["--prefix", prefix.as_str()];
        a.extend(args);
        let mut v = Proc::spawn_on(
            "viewer",
            std::path::Path::new(env!("CARGO_BIN_EXE_viewer")),
            &a,
            None,
        );
        let status = v.wait();
        assert_eq!(status.code(), Some(1), "{}", v.output());
        assert!(v.stderr().contains("no display"), "{}", v.output());
        assert!(!v.stderr().contains("panicked"), "{}", v.output());
    }
    let mut v = Proc::spawn_on(
        "viewer",
        std::path::Path::new(env!("CARGO_BIN_EXE_viewer")),
        &["--size", "huge"],
        None,
    );
    assert_eq!(v.wait().code(), Some(2), "{}", v.output());
}
