//! The configurator's choice reaches the solver: `viewer --select bucket=large` goes through
//! the same code as the Apply button, the solver answers that it loaded the large bucket and
//! starts its state over on the new model, and the viewer draws the wider bucket.

use crate::support::*;

/// From above and behind the machine, so the bucket's width shows.
const EYE: &str = "2.0,0.5,14.0";
const TARGET: &str = "7.0,0.0,-1.0";

fn bucket_pixels(png: &std::path::Path, bucket: usize) -> usize {
    Image::read(png)
        .region(viewer::scene::pick_colour(bucket), 8)
        .0
}

#[test]
fn choosing_a_bucket_in_the_configurator_reloads_the_solver_with_it() {
    let Some(x) =
        display_or_skip("choosing_a_bucket_in_the_configurator_reloads_the_solver_with_it")
    else {
        return;
    };
    let prefix = prefix("config");
    let client = Client::new(&prefix);
    let mut solver = spawn_solver(&prefix, &[]);
    let before = client.wait_state(
        "from the solver",
        || solver.assert_running(),
        |s| s.step_count > 500,
    );
    let model =
        sim_physics::model::Model::load(workspace_root().join("models/excavator")).expect("model");
    let bucket = model.body_index("bucket").expect("bucket body");
    // A screenshot; while the viewer runs, the test watches the state for the step count
    // going back (the solver starting over on a reloaded model).
    let shot = |name: &str, extra: &[&str]| {
        let png = temp_file(name);
        let mut a = vec![
            "--screenshot",
            png.to_str().expect("utf-8"),
            "--pick",
            "--size",
            "640x480",
            "--eye",
            EYE,
            "--target",
            TARGET,
        ];
        a.extend_from_slice(extra);
        let mut v = spawn_viewer(&prefix, &a, &x.display);
        let mut last_step = 0u64;
        let mut restarted_at = None;
        let end = std::time::Instant::now() + PATIENCE;
        let status = loop {
            while let Some(s) = client.states.receive().expect("receive state") {
                if s.step_count < last_step {
                    restarted_at = Some(s.step_count);
                }
                last_step = s.step_count;
            }
            if let Some(st) = v.try_wait() {
                break st;
            }
            assert!(
                std::time::Instant::now() < end,
                "viewer hangs\n{}",
                v.output()
            );
            std::thread::sleep(std::time::Duration::from_millis(2));
        };
        assert!(status.success(), "viewer failed: {status}\n{}", v.output());
        (png, v.stdout(), restarted_at)
    };

    let (medium_png, _, none) = shot("medium.png", &[]);
    assert_eq!(none, None, "the solver restarted on its own");
    let (large_png, out, restarted) = shot("large.png", &["--select", "bucket=large"]);

    // The solver's own answer, relayed by the viewer: it loaded the large bucket (with
    // every other group as the panel shows it).
    let answer = out
        .lines()
        .find(|l| l.contains("-> solver: loaded excavator ("))
        .unwrap_or_else(|| panic!("no reload answer in:\n{out}"));
    assert!(answer.contains("bucket=large"), "{answer}");
    // The state starts over on the reloaded model: its step count went back while the
    // viewer ran, and the same solver process keeps stepping.
    assert!(restarted.is_some(), "the state never started over\n{out}");
    solver.assert_running();
    let later = client.wait_state(
        "after the reload",
        || solver.assert_running(),
        |s| s.step_count > 100,
    );
    assert!(later.seq > before.seq);
    // ... and the viewer now draws the 1.2 m bucket instead of the 0.9 m one.
    let (m, l) = (
        bucket_pixels(&medium_png, bucket),
        bucket_pixels(&large_png, bucket),
    );
    println!("bucket pixels: medium {m}, large {l}");
    assert!(m > 100, "medium bucket not visible: {m} pixels");
    assert!(
        l as f64 > 1.15 * m as f64,
        "large bucket not wider: {l} vs {m} pixels"
    );

    // A variant the model does not have is refused before the viewer starts, named with
    // the slot's variants, as a usage error (exit 2), and the solver is not touched.
    let golden = std::process::Command::new(env!("CARGO_BIN_EXE_viewer"))
        .args(["--prefix", &prefix, "--select", "bucket=golden"])
        .output()
        .expect("run the viewer");
    let err = String::from_utf8_lossy(&golden.stderr);
    assert_eq!(golden.status.code(), Some(2), "{err}");
    assert!(
        err.contains("has no variant 'golden'") && err.contains("small, medium, large"),
        "{err}"
    );
    solver.assert_running();

    for p in [medium_png, large_png, temp_file("golden.png")] {
        let _ = std::fs::remove_file(p);
    }
    assert!(solver.terminate().success(), "{}", solver.output());
}
