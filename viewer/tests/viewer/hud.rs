//! Issue 19's viewer items, seen in `viewer --screenshot` under Xvfb with the real solver:
//! the plots' lines named by the model and their legends outside the plot frames; the HUD's
//! figures chosen per machine (the excavator's cycle time, payload and delivered mass; the
//! harvester's crane reach, slew, grip and log height, no soil figures); and the last frame
//! kept, marked "run ended", once the solver stops.

use crate::support::*;
use sim_physics::model::Model;
use viewer::plots::PlotNames;

/// A plot as the viewer reports it: title, frame and legend (x0, y0, x1, y1 in pixels),
/// line names.
#[derive(Debug)]
struct Reported {
    title: String,
    frame: [f64; 4],
    legend: [f64; 4],
    names: Vec<String>,
}

fn rect(s: &str) -> [f64; 4] {
    let v: Vec<f64> = s.split(',').map(|x| x.parse().expect("number")).collect();
    [v[0], v[1], v[2], v[3]]
}

fn plots(out: &str) -> Vec<Reported> {
    out.lines()
        .filter_map(|l| l.strip_prefix("viewer: plot '"))
        .map(|l| {
            let (title, rest) = l.split_once("' frame ").expect("frame");
            let (frame, rest) = rest.split_once(" legend ").expect("legend");
            let (legend, names) = rest.split_once(" lines ").expect("lines");
            Reported {
                title: title.to_owned(),
                frame: rect(frame),
                legend: rect(legend),
                names: names.split(" | ").map(str::to_owned).collect(),
            }
        })
        .collect()
}

/// The HUD's (label, value) lines as the viewer reports them.
fn hud(out: &str) -> Vec<(String, String)> {
    let line = out
        .lines()
        .find_map(|l| l.strip_prefix("viewer: hud "))
        .unwrap_or_else(|| panic!("no hud line in:\n{out}"));
    line.split(" | ")
        .filter_map(|x| x.split_once(": "))
        .map(|(a, b)| (a.to_owned(), b.to_owned()))
        .collect()
}

fn shot(prefix: &str, display: &str, name: &str, args: &[&str]) -> (Image, String) {
    let png = temp_file(name);
    let mut a = vec![
        "--screenshot",
        png.to_str().expect("utf-8"),
        "--size",
        "1280x720",
    ];
    a.extend_from_slice(args);
    let mut v = spawn_viewer(prefix, &a, display);
    let status = v.wait();
    assert!(status.success(), "viewer failed: {status}\n{}", v.output());
    let img = Image::read(&png);
    let _ = std::fs::remove_file(&png);
    (img, v.stdout())
}

/// Pixels of `rect` within `tol` of `colour`.
fn count(img: &Image, r: [f64; 4], colour: [u8; 3], tol: u8) -> usize {
    let mut n = 0;
    for y in r[1].max(0.0) as u32..(r[3] as u32).min(img.height) {
        for x in r[0].max(0.0) as u32..(r[2] as u32).min(img.width) {
            let p = img.pixel(x, y);
            if (0..3).all(|k| p[k].abs_diff(colour[k]) <= tol) {
                n += 1;
            }
        }
    }
    n
}

#[test]
fn plots_are_named_by_the_model_with_legends_outside_their_frames() {
    let Some(x) = display_or_skip("plots_are_named_by_the_model_with_legends_outside_their_frames")
    else {
        return;
    };
    let model = Model::load(workspace_root().join("models/excavator")).expect("model");
    let names = PlotNames::from_model(&model);
    let prefix = prefix("plots");
    let mut client = Client::new(&prefix);
    // The viewer first: it sees the run from its start, so it times the first cycle.
    let png = temp_file("plots.png");
    let mut v = spawn_viewer(
        &prefix,
        &[
            "--screenshot",
            png.to_str().expect("utf-8"),
            "--size",
            "1280x720",
            "--history",
            "2.0",
        ],
        &x.display,
    );
    let mut solver = spawn_solver(&prefix, &["--watchdog-ms", "500"]);
    client.wait_state(
        "from the solver",
        || solver.assert_running(),
        |s| s.step_count > 10,
    );
    // A command on the boom channel, so the spool plot has lines.
    for _ in 0..50 {
        client.send(&[(1, 0.3)], 0.8);
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let status = v.wait();
    assert!(status.success(), "viewer failed: {status}\n{}", v.output());
    let out = v.stdout();
    let img = Image::read(&png);
    let _ = std::fs::remove_file(&png);
    let reported = plots(&out);
    let titles: Vec<&str> = reported.iter().map(|p| p.title.as_str()).collect();
    assert_eq!(
        titles,
        [
            "cylinder forces",
            "chamber pressures",
            "spool references",
            "engine speed"
        ],
        "{out}"
    );
    let find = |t: &str| reported.iter().find(|p| p.title == t).expect("plot");
    assert_eq!(find("cylinder forces").names, names.actuators, "{out}");
    let chambers: Vec<String> = names.pressures.iter().map(|(_, n)| n.clone()).collect();
    assert_eq!(find("chamber pressures").names, chambers, "{out}");
    assert_eq!(find("spool references").names, names.channels, "{out}");
    assert!(find("spool references").names.contains(&"boom".to_owned()));
    for p in &reported {
        assert!(
            p.names
                .iter()
                .all(|n| !n.starts_with("volume ") && !n.starts_with("channel ")),
            "{p:?}"
        );
        // The legend is below the frame and does not overlap it.
        let (f, l) = (p.frame, p.legend);
        assert!(l[1] >= f[3] - 0.5, "legend over the plot: {p:?}");
        assert!(
            f[3] - f[1] >= 60.0,
            "a plot frame of {} px: {p:?}",
            f[3] - f[1]
        );
        assert!(l[3] <= 720.5, "legend off the window: {p:?}");
        // Its entries are drawn there: a swatch in each line's colour.
        let n: usize = viewer::ui::PALETTE
            .iter()
            .take(p.names.len())
            .map(|c| count(&img, l, [c.r(), c.g(), c.b()], 6))
            .sum();
        println!(
            "{}: frame {:.0} px high, legend {:.0} px below it, {n} pixels of the lines' \
             colours in the legend",
            p.title,
            f[3] - f[1],
            l[3] - l[1]
        );
        let swatch = (viewer::ui::SWATCH as usize - 1).pow(2);
        assert!(
            n >= p.names.len().min(viewer::ui::PALETTE.len()) * swatch,
            "{n} swatch pixels in {l:?} for {}",
            p.title
        );
    }
    // The excavator's HUD: the soil figures and a measured cycle.
    let h = hud(&out);
    let get = |k: &str| h.iter().find(|(a, _)| a == k).map(|(_, b)| b.clone());
    assert!(
        get("payload").is_some() && get("delivered").is_some(),
        "{h:?}"
    );
    let cycle = get("cycle time").expect("cycle time");
    // The viewer saw the run's start: the cycle under way is timed from it (no "--").
    assert!(cycle.starts_with("first under way, "), "{cycle}");
    assert!(get("crane reach").is_none(), "{h:?}");
    assert!(solver.terminate().success(), "{}", solver.output());
}

#[test]
fn the_harvesters_hud_shows_its_crane_not_soil() {
    let Some(x) = display_or_skip("the_harvesters_hud_shows_its_crane_not_soil") else {
        return;
    };
    let prefix = prefix("harvhud");
    let client = Client::new(&prefix);
    let mut solver = spawn_solver(&prefix, &["--model", "models/harvester"]);
    let st = client.wait_state(
        "from the solver",
        || solver.assert_running(),
        |s| s.step_count > 10,
    );
    let (_, out) = shot(
        &prefix,
        &x.display,
        "harvester.png",
        &["--model", "models/harvester"],
    );
    let h = hud(&out);
    let get = |k: &str| h.iter().find(|(a, _)| a == k).map(|(_, b)| b.clone());
    for k in ["payload", "delivered", "cycle time"] {
        assert!(get(k).is_none(), "{k} on the harvester's HUD: {h:?}");
    }
    // The crane's reach, from the test's own reading of the state: head to slew axis.
    let model = Model::load(workspace_root().join("models/harvester")).expect("model");
    let head = model.body_index("head").expect("head");
    let column = model.joint_body("slew").expect("slew");
    let (p, q) = (st.body_position[column], st.body_position[head]);
    let reach = ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)).sqrt();
    let shown: f64 = get("crane reach")
        .expect("crane reach")
        .trim_end_matches(" m")
        .parse()
        .expect("metres");
    println!("crane reach shown {shown} m, from the state {reach:.2} m");
    // The crane is at rest (no commands): the reach the test read is the one shown.
    assert!((shown - reach).abs() < 0.05, "{shown} vs {reach}");
    assert!(
        get("log height").is_some() && get("grip arm").is_some(),
        "{h:?}"
    );
    let forces = plots(&out);
    assert!(
        forces[0].names.iter().any(|n| n == "lift_cyl"),
        "{:?}",
        forces[0]
    );
    assert!(solver.terminate().success(), "{}", solver.output());
}

#[test]
fn the_last_frame_stays_marked_run_ended_when_the_solver_stops() {
    let Some(x) = display_or_skip("the_last_frame_stays_marked_run_ended_when_the_solver_stops")
    else {
        return;
    };
    let prefix = prefix("ended");
    let client = Client::new(&prefix);
    let mut solver = spawn_solver(&prefix, &["--watchdog-ms", "100"]);
    client.wait_state(
        "from the solver",
        || solver.assert_running(),
        |s| s.step_count > 10,
    );
    let png = temp_file("ended.png");
    let mut v = spawn_viewer(
        &prefix,
        &[
            "--screenshot",
            png.to_str().expect("utf-8"),
            "--size",
            "1280x720",
            "--history",
            "4",
        ],
        &x.display,
    );
    // Once the viewer reads the states, the solver stops: the run ends under its eyes.
    let node = sim_ipc::node("ended_test").expect("node");
    let service = sim_ipc::open_state(&node, &prefix).expect("state service");
    let end = std::time::Instant::now() + PATIENCE;
    while !sim_ipc::subscribers_of(&service)
        .iter()
        .any(|h| h.pid == v.pid())
    {
        v.assert_running();
        assert!(
            std::time::Instant::now() < end,
            "the viewer never subscribed"
        );
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    std::thread::sleep(std::time::Duration::from_millis(300));
    assert!(solver.terminate().success(), "{}", solver.output());
    let status = v.wait();
    assert!(status.success(), "{}", v.output());
    let out = v.stdout();
    assert!(out.contains("viewer: run ended at t="), "{out}");
    let img = Image::read(&png);
    let _ = std::fs::remove_file(&png);
    // The band along the top of the scene (right of the 300-point panel).
    let fill = viewer::ui::RUN_ENDED_FILL;
    let band = count(
        &img,
        [300.0, 0.0, 1280.0, viewer::ui::RUN_ENDED_H as f64],
        [fill.r(), fill.g(), fill.b()],
        6,
    );
    // ... and below it the last frame: the scene, not a blank or a notice.
    let mut colours = std::collections::HashSet::new();
    for y in 60..400 {
        for xx in 320..1260 {
            colours.insert(img.pixel(xx, y));
        }
    }
    println!(
        "run-ended band: {band} pixels; scene below it: {} colours",
        colours.len()
    );
    assert!(band > 10_000, "no run-ended band: {band} pixels");
    assert!(
        colours.len() > 100,
        "the last frame is gone: {} colours",
        colours.len()
    );
    drop(client);
}
