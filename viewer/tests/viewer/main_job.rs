//! The main job (`sim` with no subcommand) starts the viewer when a display is available,
//! stops it with the rest at the end of the cycle, and starts none with `--no-viewer`.

use crate::support::*;

#[test]
fn the_main_job_starts_the_viewer_on_a_display_and_stops_it_at_the_end() {
    let Some(x) =
        display_or_skip("the_main_job_starts_the_viewer_on_a_display_and_stops_it_at_the_end")
    else {
        return;
    };
    let sim = sim_binary();
    // The launcher takes the viewer from beside `sim`: both are in this test run's target.
    assert!(sim.with_file_name("viewer").is_file());
    let prefix = prefix("mainjob");
    let mut job = Proc::spawn_on(
        "sim",
        &sim,
        &["--prefix", &prefix, "--no-pin", "--cycles", "1"],
        Some(&x.display),
    );
    // While the job runs, the viewer's node is up on the instance's services.
    let client = Client::new(&prefix);
    client.wait_state(
        "from the job's solver",
        || job.assert_running(),
        |s| s.step_count > 100,
    );
    let status = job.wait();
    let out = job.stdout();
    assert!(status.success(), "{status}\n{}", job.output());
    assert!(out.contains("sim: viewer: started"), "{out}");
    assert!(out.contains("sim: the trenching cycle is done"), "{out}");
    assert!(
        !out.contains("the viewer ended"),
        "the viewer died during the run:\n{out}"
    );
    drop(client);
    // The viewer went with the others: nothing of the instance is left.
    assert_eq!(ipc_services(&prefix), Vec::<String>::new());

    let prefix = prefix + "_nv";
    let mut job = Proc::spawn_on(
        "sim",
        &sim,
        &[
            "--prefix",
            &prefix,
            "--no-pin",
            "--cycles",
            "1",
            "--no-viewer",
        ],
        Some(&x.display),
    );
    assert!(job.wait().success(), "{}", job.output());
    assert!(
        job.stdout()
            .contains("sim: viewer: none started (--no-viewer)"),
        "{}",
        job.output()
    );
}

fn ipc_services(prefix: &str) -> Vec<String> {
    sim_ipc::list_services(prefix).expect("list services")
}
