//! The soil bed over `{prefix}/terrain` with real processes (issue 15 item 6): a subscriber
//! that joins a running solver late has the whole bed from the rolling keyframes, equal to
//! the model's bed; it then sees the cells the bucket cuts as change messages while the
//! scripted operator (`sim script`, another process) digs; a second subscriber joining after
//! the cut gets the trench whole; one that stops reading while the bucket cuts loses
//! messages (the solver never waits for it), notices the gap and has the whole bed again from
//! the keyframes; and every copy is the solver's own bed, bit for bit (the digest the solver
//! prints in its summary).

use crate::SIM;
use sim_ipc::terrain::{TerrainView, digest};
use sim_physics::model::Model;
use sim_testkit::process::*;

/// Cells of `v` more than 1 cm below the starting bed `h0` (row-major, as the view).
fn lowered(v: &TerrainView, h0: &[f64]) -> Vec<usize> {
    v.heights
        .iter()
        .zip(h0)
        .enumerate()
        .filter(|(_, (h, h0))| **h < **h0 - 0.01)
        .map(|(c, _)| c)
        .collect()
}

#[test]
fn a_late_subscriber_gets_the_whole_bed_then_the_cut_cells_and_both_match_the_solver() {
    let prefix = prefix("terrain");
    let model = Model::load(workspace_root().join("models/excavator")).expect("model");
    let bed0 = &model
        .contact
        .soil
        .as_ref()
        .expect("the site's sand pit")
        .bed;
    let h0: Vec<f64> = (0..bed0.ny)
        .flat_map(|j| (0..bed0.nx).map(move |i| (i, j)))
        .map(|(i, j)| bed0.at(i, j))
        .collect();
    let mut solver = Proc::solver(SIM, &prefix, &[]);
    let client = Client::new(&prefix);
    client.wait_state(
        "from the solver",
        || solver.assert_running(),
        |s| s.sim_time > 1.0,
    );

    // Joins a second into the run: the keyframes it missed are not replayed (no history),
    // the rolling ones give it the bed.
    let mut early = TerrainWatcher::new(&prefix);
    early.wait(
        "complete after joining late",
        || solver.assert_running(),
        TerrainView::complete,
    );
    let g = early.view.grid.expect("a grid");
    assert_eq!(
        (g.nx, g.ny, g.dx, g.dy, g.origin),
        (bed0.nx, bed0.ny, bed0.dx, bed0.dy, bed0.origin)
    );
    assert_eq!(
        early.view.digest(),
        digest(h0.iter().copied()),
        "the model's bed"
    );
    let parts = g.parts() as u64;
    let keyframes = early.view.messages - early.view.change_messages;
    println!(
        "late join: whole bed ({} cells) after {keyframes} keyframe messages of {parts} parts",
        g.cells()
    );
    assert!(
        keyframes <= parts + 1,
        "{keyframes} keyframe messages for {parts} parts"
    );
    assert_eq!(early.view.generation, 1);

    // A subscriber that stops reading during the cut (a stalled viewer): its queue of 32
    // overflows, it loses messages, and the solver does not wait for it.
    let mut stalled = TerrainWatcher::new(&prefix);
    stalled.wait(
        "complete before it stalls",
        || solver.assert_running(),
        TerrainView::complete,
    );

    // The scripted operator's first pass: penetrate and fill lower the sand under the edge.
    let mut script = Proc::script(SIM, &prefix, &["--seconds", "10"]);
    early.wait(
        "cells lowered by the bucket",
        || {
            solver.assert_running();
        },
        |v| lowered(v, &h0).len() >= 5,
    );
    // Received all along (the queue holds 32 messages).
    early.follow(&mut script, &mut solver);
    assert_eq!(early.view.lost, 0, "no terrain message lost");
    assert!(early.view.change_messages > 0);
    let cut = lowered(&early.view, &h0);
    let deepest = cut
        .iter()
        .map(|&c| h0[c] - early.view.heights[c])
        .fold(0.0, f64::max);
    // Where: in the pit ahead of the machine, along its centre line (the cycle digs straight
    // ahead: the slew is at 0 during penetrate and fill).
    let (mut sx, mut sy) = (0.0, 0.0);
    for &c in &cut {
        sx += g.origin[0] + (c % g.nx) as f64 * g.dx;
        sy += g.origin[1] + (c / g.nx) as f64 * g.dy;
    }
    let (cx, cy) = (sx / cut.len() as f64, sy / cut.len() as f64);
    println!(
        "cut: {} cells lowered by up to {deepest:.3} m, centroid ({cx:.2}, {cy:.2}) m; {} \
         change messages, {} cells",
        cut.len(),
        early.view.change_messages,
        early.view.changed_cells
    );
    assert!(early.view.changed_cells >= cut.len() as u64);
    assert!(cy.abs() < 0.5, "trench centroid off the centre line: {cy}");
    assert!((5.0..10.0).contains(&cx), "trench outside the pit: {cx}");

    // Joining after the cut: the trench comes whole from the keyframes.
    let mut late = TerrainWatcher::new(&prefix);
    late.wait(
        "complete after the cut",
        || solver.assert_running(),
        TerrainView::complete,
    );
    assert_eq!(late.view.change_messages, 0, "the bed is at rest");
    assert_eq!(late.view.digest(), early.view.digest());
    assert_eq!(lowered(&late.view, &h0), cut);

    // The stalled one reads again: it saw the gap, waits for a whole keyframe, and has the
    // same bed.
    stalled.wait(
        "complete again after the stall",
        || solver.assert_running(),
        |v| v.lost > 0 && v.complete(),
    );
    println!(
        "stalled subscriber: {} messages lost, whole again ({} messages applied in all)",
        stalled.view.lost, stalled.view.messages
    );
    assert_eq!(stalled.view.digest(), early.view.digest());

    // All are the solver's own bed.
    early.poll();
    assert!(solver.terminate().success(), "{}", solver.output());
    let out = solver.stdout();
    assert_eq!(
        summary_terrain_digest(&out),
        Some(early.view.digest()),
        "the solver's bed differs from the subscribers':\n{out}"
    );
}
