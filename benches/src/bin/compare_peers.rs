//! Our `step` side by side with MuJoCo's `mj_step` and Pinocchio's ABA / CRBA+NLE on the
//! same machines (the default excavator and the harvester-like benchmark model).
//!
//! ```sh
//! cargo run --release -p sim-benches --bin compare_peers
//! cargo run --release -p sim-benches --bin compare_peers -- --steps 5000 --repeats 3 --model excavator
//! ```
//!
//! For each model: our step timed in-process (warm-up, then repeats of a constant non-zero
//! servo command, median µs/step); the model exported to MJCF (the same command baked into
//! the actuators, see `sim_benches::export`) and timed by `benches/peers/mujoco_step.py`;
//! the open tree exported to URDF and timed by `benches/peers/pinocchio_aba.py`. Then an
//! equivalence check: both engines run 1 s from the initial state under that command and
//! every body's world position is compared. Files go to `target/peers/`. A missing Python
//! or package is reported with the install command and the rest goes on.
//!
//! `excavator_full` (issue 5): our full step of `models/excavator` (hydraulics, contact,
//! soil) under the scripted operator, timed as `step_time`'s `excavator_full` row
//! ([`time_repeats`]), against MuJoCo stepping the rigid MJCF of the same machine with its
//! contact site (track shoes on the ground, the hopper, the pole, the configured pairs
//! only; the carriage on its free joint) while following our run's joint path on position
//! servos ([`sim_benches::operated`]). The ratio is ours_full / mujoco_rigid_with_contacts.
//! Its counts are `step_time`'s (`REPEATS` × `STEPS` after 1000 warm-up steps, for both
//! engines); `--steps`, `--repeats` and `--warmup` apply to the other models.

use nalgebra::Vector3;
use serde_json::Value;
use sim_benches::export::{self, MjcfOptions};
use sim_benches::operated::{self, OperatedRun};
use sim_benches::{
    REPEATS, STEPS, StepFigures, StepTiming, excavator_full_path, excavator_path,
    harvester_like_path, time_repeats, time_steps, workspace_root,
};
use sim_physics::model::Model;
use sim_physics::sim::{Command, Data, step};
use std::path::{Path, PathBuf};
use std::process::Command as Process;

const INSTALL: &str = "pip install -r benches/peers/requirements.txt";

/// compare_peers - this engine's step beside MuJoCo, Pinocchio and others on the same models
#[derive(clap::Parser)]
#[command(name = "compare_peers", version)]
struct Args {
    /// Steps per timed repeat (at least 1)
    #[arg(long, value_name = "N", default_value_t = 20000)]
    steps: usize,
    /// Timed repeats (at least 1)
    #[arg(long, value_name = "N", default_value_t = 5)]
    repeats: usize,
    /// Untimed steps before timing
    #[arg(long, value_name = "N", default_value_t = 1000)]
    warmup: usize,
    /// Steps of the trajectory cross-check
    #[arg(long, value_name = "N", default_value_t = 1000)]
    check_steps: usize,
    /// Models to compare, repeatable [default: all three]
    #[arg(long = "model", value_name = "NAME", value_parser = ["excavator", "harvester_like", "excavator_full"])]
    models: Vec<String>,
}

fn main() {
    let mut args = <Args as clap::Parser>::parse();
    args.steps = args.steps.max(1);
    args.repeats = args.repeats.max(1);
    if args.models.is_empty() {
        args.models = ["excavator", "harvester_like", "excavator_full"]
            .map(String::from)
            .to_vec();
    }
    let extra: Vec<String> = std::env::args().skip(1).collect();
    println!(
        "$ cargo run --release -p sim-benches --bin compare_peers{}",
        if extra.is_empty() {
            String::new()
        } else {
            format!(" -- {}", extra.join(" "))
        }
    );
    println!(
        "# {} ({} logical CPUs), single thread; ours: warm-up {} steps, {} x {} steps, median; \
         peers: the same counts",
        cpu_name(),
        std::thread::available_parallelism().map_or(0, |n| n.get()),
        args.warmup,
        args.repeats,
        args.steps
    );
    let root = workspace_root();
    let bench_dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mj_script = bench_dir.join("peers/mujoco_step.py");
    let pin_script = bench_dir.join("peers/pinocchio_aba.py");
    let out_dir = root.join("target/peers");
    if let Err(e) = std::fs::create_dir_all(&out_dir) {
        eprintln!("cannot create {}: {e}", out_dir.display());
        std::process::exit(1);
    }
    let (steps, repeats, warmup) = (
        args.steps.to_string(),
        args.repeats.to_string(),
        args.warmup.to_string(),
    );

    let mut rows = Vec::new();
    for case in cases()
        .into_iter()
        .filter(|c| args.models.iter().any(|m| m == c.name))
    {
        println!();
        let model = match Model::load(&case.path) {
            Ok(m) => m,
            Err(e) => {
                println!("## {}: does not load: {e}", case.name);
                continue;
            }
        };
        let command = command_of(&case.channels);
        let loop_rows: usize = model.loops.iter().map(|c| c.rows).sum();
        println!(
            "## {} ({}): {} bodies, nq {}, nv {}, {} loop rows, {} servos; command {:?}",
            case.name,
            case.path
                .strip_prefix(&root)
                .unwrap_or(&case.path)
                .display(),
            model.body_count(),
            model.nq,
            model.nv,
            loop_rows,
            model.servos.len(),
            case.channels
        );
        let ours = time_steps(&model, &command, args.warmup, args.steps, args.repeats);
        println!(
            "ours: {:.2} µs/step median, {:.2} min (repeats {:?}); {}; loop violation at the end {:.1e} m",
            ours.median_us,
            ours.min_us,
            ours.us_per_step
                .iter()
                .map(|x| (x * 100.0).round() / 100.0)
                .collect::<Vec<_>>(),
            if ours.ok {
                "no fault".to_string()
            } else {
                format!("FAULT: {}", ours.fault.clone().unwrap_or_default())
            },
            ours.max_loop_violation
        );

        // MuJoCo.
        let mjcf = out_dir.join(format!("{}.xml", case.name));
        let exported = export::to_mjcf_with(
            &model,
            &MjcfOptions {
                command: Some(command),
                ..MjcfOptions::default()
            },
        );
        let mujoco = std::fs::write(&mjcf, &exported.xml)
            .map_err(|e| format!("cannot write {}: {e}", mjcf.display()))
            .and_then(|_| {
                let rel = mjcf.strip_prefix(&root).unwrap_or(&mjcf);
                println!(
                    "$ python3 benches/peers/mujoco_step.py {} --steps {steps} --repeats {repeats} --warmup {warmup}",
                    rel.display()
                );
                python_json(&[
                    &mj_script.to_string_lossy(),
                    &mjcf.to_string_lossy(),
                    "--steps",
                    &steps,
                    "--repeats",
                    &repeats,
                    "--warmup",
                    &warmup,
                ])
            });
        match &mujoco {
            Ok(v) => {
                let nbody = f(v, "nbody").unwrap_or(f64::NAN) as usize;
                let nv = f(v, "nv").unwrap_or(f64::NAN) as usize;
                let finite = v.get("finite").and_then(Value::as_bool) == Some(true);
                println!(
                    "MuJoCo {}: nbody {} (ours {} + world){}, nv {} (ours {}){}, neq {}, {}, \
                     rollout {} µs/step, batch {} µs/step, equality residual at the end {}",
                    v.get("version").and_then(Value::as_str).unwrap_or("?"),
                    nbody,
                    model.body_count(),
                    if nbody == model.bodies.len() {
                        ""
                    } else {
                        " MISMATCH"
                    },
                    nv,
                    model.nv,
                    if nv == model.nv { "" } else { " MISMATCH" },
                    f(v, "neq").unwrap_or(f64::NAN),
                    if finite { "finite" } else { "NOT FINITE" },
                    fmt_us(f(v, "us_per_step_rollout_median")),
                    fmt_us(f(v, "us_per_step_batch_median")),
                    f(v, "eq_residual_end").map_or("-".into(), |x| format!("{x:.1e} m"))
                );
                for n in &exported.notes {
                    println!("  MJCF differs: {n}");
                }
                match trace_check(&model, &command, &mjcf, args.check_steps) {
                    Ok(a) => println!(
                        "  equivalence after {} steps ({:.1} s) from the initial state: largest \
                         body position difference {:.2e} m ({}), largest joint coordinate \
                         difference {:.2e} ({})",
                        a.steps,
                        a.steps as f64 * model.timestep,
                        a.body.0,
                        a.body.1,
                        a.joint.0,
                        a.joint.1
                    ),
                    Err(e) => println!("  equivalence check skipped: {e}"),
                }
            }
            Err(e) => println!("MuJoCo: not measured: {e}"),
        }

        // Pinocchio.
        let urdf = out_dir.join(format!("{}.urdf", case.name));
        let free = export::floating_base(&model).is_some();
        let pinocchio = std::fs::write(&urdf, export::to_urdf_tree(&model))
            .map_err(|e| format!("cannot write {}: {e}", urdf.display()))
            .and_then(|_| {
                let rel = urdf.strip_prefix(&root).unwrap_or(&urdf);
                let ff = if free { " --free-flyer" } else { "" };
                println!(
                    "$ python3 benches/peers/pinocchio_aba.py {}{ff} --calls {steps} --repeats {repeats}",
                    rel.display()
                );
                let mut a: Vec<String> = vec![
                    pin_script.to_string_lossy().into(),
                    urdf.to_string_lossy().into(),
                    "--calls".into(),
                    steps.clone(),
                    "--repeats".into(),
                    repeats.clone(),
                ];
                if free {
                    a.push("--free-flyer".into());
                }
                let refs: Vec<&str> = a.iter().map(String::as_str).collect();
                python_json(&refs)
            });
        match &pinocchio {
            Ok(v) => {
                let nv = f(v, "nv").unwrap_or(f64::NAN) as usize;
                println!(
                    "Pinocchio {}: open tree, nv {} (ours {}){}, ABA batched {} µs, ABA python \
                     loop {} µs, CRBA+NLE python loop {} µs",
                    v.get("version").and_then(Value::as_str).unwrap_or("?"),
                    nv,
                    model.nv,
                    if nv == model.nv { "" } else { " MISMATCH" },
                    fmt_us(f(v, "us_per_aba_batched_median")),
                    fmt_us(f(v, "us_per_aba_median")),
                    fmt_us(f(v, "us_per_crba_nle_median"))
                );
            }
            Err(e) => println!("Pinocchio: not measured: {e}"),
        }
        rows.push(Row {
            name: case.name.into(),
            bodies: model.body_count(),
            nv: model.nv,
            loop_rows,
            ours,
            mujoco,
            pinocchio,
        });
    }

    let full = if args.models.iter().any(|m| m == "excavator_full") {
        println!();
        match full_step(&root, &out_dir, &mj_script) {
            Ok(r) => Some(r),
            Err(e) => {
                println!("excavator_full: not measured: {e}");
                None
            }
        }
    } else {
        None
    };

    println!();
    println!("## Summary (µs per call, median; ratio = ours / peer, below 1 means ours is faster)");
    if !rows.is_empty() {
        println!();
        println!(
            "| model | bodies | nv | loop rows | ours step | MuJoCo rollout | ratio | MuJoCo batch | ratio | Pinocchio ABA batched | ratio | Pinocchio CRBA+NLE | ratio |"
        );
        println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|");
        for r in &rows {
            let mj = |k: &str| r.mujoco.as_ref().ok().and_then(|v| f(v, k));
            let pn = |k: &str| r.pinocchio.as_ref().ok().and_then(|v| f(v, k));
            let ours = r.ours.median_us;
            let (roll, batch) = (
                mj("us_per_step_rollout_median"),
                mj("us_per_step_batch_median"),
            );
            let (aba, crba) = (
                pn("us_per_aba_batched_median"),
                pn("us_per_crba_nle_median"),
            );
            println!(
                "| {} | {} | {} | {} | {:.2}{} | {} | {} | {} | {} | {} | {} | {} | {} |",
                r.name,
                r.bodies,
                r.nv,
                r.loop_rows,
                ours,
                if r.ours.ok { "" } else { " (FAULT)" },
                fmt_us(roll),
                fmt_ratio(ours, roll),
                fmt_us(batch),
                fmt_ratio(ours, batch),
                fmt_us(aba),
                fmt_ratio(ours, aba),
                fmt_us(crba),
                fmt_ratio(ours, crba)
            );
        }
        println!();
        println!(
            "ours step and MuJoCo mj_step: one full time step of the closed-loop machine (forces, \
             dynamics with the loop constraints, integration; ours also projects onto the loops). \
             Pinocchio: forward dynamics of the open tree only (no loops, no forces, no \
             integration); ABA batched runs in C++ (abaInParallel, 1 thread), CRBA+NLE is a Python \
             loop of crba + nonLinearEffects (binding overhead included, no Cholesky solve)."
        );
    }
    if let Some(r) = &full {
        let roll = r
            .mujoco
            .as_ref()
            .ok()
            .and_then(|v| f(v, "us_per_step_rollout_median"));
        println!();
        println!(
            "| model | ours full step | MuJoCo rigid with contacts (rollout) | ratio ours_full / mujoco_rigid_with_contacts |"
        );
        println!("|---|---|---|---|");
        println!(
            "| excavator_full | {:.2} | {} | {} |",
            r.ours.median_us,
            fmt_us(roll),
            fmt_ratio(r.ours.median_us, roll)
        );
        println!();
        println!(
            "ours full step: models/excavator, multibody + hydraulics + contact + soil under the \
             scripted operator, median of {REPEATS} x {STEPS} steps running on (step_time's \
             excavator_full row). MuJoCo: the same bodies, joints and loop with the contact \
             pairs of machine.xml (tracks on the ground, hopper, pole), no hydraulics or soil, \
             following our run's joint path on servos (PD with velocity feed-forward), the \
             carriage free on its contacts; rollout repeats run on along that path. Goal ratio \
             <= 1.0."
        );
    }
    if rows
        .iter()
        .any(|r| r.mujoco.is_err() || r.pinocchio.is_err())
        || full.as_ref().is_some_and(|r| r.mujoco.is_err())
    {
        println!("Some peers were not measured; to install them: `{INSTALL}`");
    }
}
