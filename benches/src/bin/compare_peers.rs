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

/// One model of the comparison and the constant command it runs under.
struct Case {
    name: &'static str,
    path: PathBuf,
    channels: Vec<f64>,
}

fn cases() -> Vec<Case> {
    vec![
        Case {
            name: "excavator",
            path: excavator_path(),
            // Slew, boom up, arm in, bucket curl.
            channels: vec![0.5, 0.05, -0.05, 0.05],
        },
        Case {
            name: "harvester_like",
            path: harvester_like_path(),
            // Slew, lift, fold, telescope, rotator, tilt, steering.
            channels: vec![0.5, 0.2, -0.3, 0.0, 0.3, 0.0, 0.0],
        },
    ]
}

fn command_of(channels: &[f64]) -> Command {
    let mut c = Command::default();
    for (d, s) in c.channels.iter_mut().zip(channels) {
        *d = *s;
    }
    c
}

/// Runs `python3 args...`; the last stdout line parsed as JSON, or a message saying what
/// went wrong and how to fix it.
fn python_json(args: &[&str]) -> Result<Value, String> {
    let out = match Process::new("python3").args(args).output() {
        Ok(o) => o,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(format!(
                "python3 not found: install Python 3, then `{INSTALL}`"
            ));
        }
        Err(e) => return Err(format!("could not run python3: {e}")),
    };
    let stderr = String::from_utf8_lossy(&out.stderr);
    if !out.status.success() {
        let tail: Vec<&str> = stderr.lines().rev().take(3).collect();
        let tail: Vec<&str> = tail.into_iter().rev().collect();
        if stderr.contains("ModuleNotFoundError") || stderr.contains("No module named") {
            return Err(format!(
                "a Python package is missing ({}): `{INSTALL}`",
                tail.last().unwrap_or(&"").trim()
            ));
        }
        return Err(format!(
            "python3 failed ({}): {}",
            out.status,
            tail.join(" | ")
        ));
    }
    let stdout = String::from_utf8_lossy(&out.stdout);
    let line = stdout
        .lines()
        .rev()
        .find(|l| !l.trim().is_empty())
        .ok_or("no output")?;
    serde_json::from_str(line).map_err(|e| format!("bad JSON ({e}): {line}"))
}

fn f(v: &Value, key: &str) -> Option<f64> {
    v.get(key).and_then(Value::as_f64)
}

fn fmt_us(x: Option<f64>) -> String {
    x.map_or("-".into(), |x| format!("{x:.2}"))
}

fn fmt_ratio(ours: f64, theirs: Option<f64>) -> String {
    theirs
        .filter(|t| *t > 0.0)
        .map_or("-".into(), |t| format!("{:.2}", ours / t))
}

/// The start of every inline MuJoCo script: imports, and MuJoCo 4's warning log kept off
/// `./MUJOCO_LOG.TXT` (as `benches/peers/mujoco_step.py` does).
const MJ_PRELUDE: &str = r#"
import json, sys
import numpy as np
import mujoco
if hasattr(mujoco, "MjLogConfig"):
    try:
        c = mujoco.MjLogConfig.get(); c.logto_file = False; c.set()
    except Exception:
        pass
"#;

/// Runs MuJoCo for `n` steps from qpos0 and returns body world positions and the scalar
/// joint positions, for the equivalence check.
const MJ_TRACE: &str = r#"
m = mujoco.MjModel.from_xml_path(sys.argv[1])
d = mujoco.MjData(m)
n = int(sys.argv[2])
names = [s for s in sys.argv[3].split(",") if s]
mujoco.mj_resetData(m, d)
mujoco.mj_forward(m, d)
for _ in range(n):
    mujoco.mj_step(m, d)
mujoco.mj_kinematics(m, d)
print(json.dumps({
    "xpos": {m.body(i).name: d.xpos[i].tolist() for i in range(1, m.nbody)},
    "qpos": {s: float(d.qpos[m.jnt_qposadr[m.joint(s).id]]) for s in names},
    "finite": bool(np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))),
}))
"#;

/// Largest body-position and scalar-joint differences between the engines after `n`
/// steps, each with where it is.
struct Agreement {
    steps: usize,
    body: (f64, String),
    joint: (f64, String),
}

fn trace_check(
    model: &Model,
    command: &Command,
    mjcf: &Path,
    n: usize,
) -> Result<Agreement, String> {
    let joints = export::mjcf_scalar_joints(model);
    let names: Vec<&str> = joints.iter().map(|(s, _)| s.as_str()).collect();
    let arg_n = n.to_string();
    let names_arg = names.join(",");
    let trace = format!("{MJ_PRELUDE}{MJ_TRACE}");
    let mj = python_json(&["-c", &trace, &mjcf.to_string_lossy(), &arg_n, &names_arg])?;
    let mut data = Data::new(model);
    for _ in 0..n {
        step(model, &mut data, command);
    }
    if let Some(m) = data.fault_message(model) {
        return Err(format!("our run faulted: {m}"));
    }
    if mj.get("finite").and_then(Value::as_bool) != Some(true) {
        return Err("MuJoCo's state is not finite".into());
    }
    let mut body = (0.0, String::new());
    for (i, b) in model.bodies.iter().enumerate().skip(1) {
        let p = mj
            .pointer(&format!("/xpos/{}", b.name))
            .and_then(Value::as_array)
            .ok_or_else(|| format!("MuJoCo has no body '{}'", b.name))?;
        let d: f64 = (0..3)
            .map(|k| (p[k].as_f64().unwrap_or(f64::NAN) - data.body_pos[i][k]).powi(2))
            .sum::<f64>()
            .sqrt();
        if d > body.0 || d.is_nan() {
            body = (d, b.name.clone());
        }
    }
    let mut joint = (0.0, String::new());
    for (name, qi) in &joints {
        let x = mj
            .pointer(&format!("/qpos/{name}"))
            .and_then(Value::as_f64)
            .unwrap_or(f64::NAN);
        let d = (x - data.q()[*qi]).abs();
        if d > joint.0 || d.is_nan() {
            joint = (d, name.clone());
        }
    }
    Ok(Agreement {
        steps: n,
        body,
        joint,
    })
}

/// Everything measured on one model.
struct Row {
    name: String,
    bodies: usize,
    nv: usize,
    loop_rows: usize,
    ours: StepTiming,
    mujoco: Result<Value, String>,
    pinocchio: Result<Value, String>,
}

/// Runs MuJoCo along a control file from qpos0 and reports how the floating base stands,
/// how closely the servos follow, and the contacts: the check that the machine stands on
/// the ground in MuJoCo as on ours.
const MJ_STAND: &str = r#"
m = mujoco.MjModel.from_xml_path(sys.argv[1])
d = mujoco.MjData(m)
ctrl = np.fromfile(sys.argv[2], dtype="<f8").reshape(-1, m.nu)
n, every, base = int(sys.argv[3]), int(sys.argv[4]), sys.argv[5]
joints = [m.joint(a).id for a in sys.argv[6].split(",")]
qadr = [m.jnt_qposadr[j] for j in joints]
bid = m.body(base).id
mujoco.mj_resetData(m, d)
mujoco.mj_forward(m, d)
track, ncon, pairs, base_pos = 0.0, [], {}, []
for k in range(n):
    d.ctrl[:] = ctrl[k]
    mujoco.mj_step(m, d)
    track = max(track, float(np.max(np.abs(d.qpos[qadr] - ctrl[k][:len(qadr)]))))
    if (k + 1) % every == 0:
        base_pos.append(d.xpos[bid].tolist())
        ncon.append(int(d.ncon))
        for c in d.contact[:d.ncon]:
            key = "%s|%s" % (m.geom(c.geom1).name, m.geom(c.geom2).name)
            pairs[key] = pairs.get(key, 0) + 1
print(json.dumps({
    "base": base_pos, "ncon": ncon, "pairs": pairs, "track_max": track,
    "finite": bool(np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))),
    "ngeom": int(m.ngeom), "nu": int(m.nu),
}))
"#;

/// The full step against MuJoCo's rigid step with contacts.
struct FullRow {
    ours: StepFigures,
    mujoco: Result<Value, String>,
}

/// Our full excavator under the operator, timed as `step_time`'s `excavator_full` row, and
/// MuJoCo on the rigid MJCF with the contact site following the same run's joint path.
fn full_step(root: &Path, out_dir: &Path, mj_script: &Path) -> Result<FullRow, String> {
    let path = excavator_full_path();
    let model = Model::load(&path).map_err(|e| format!("does not load: {e}"))?;
    let warmup = 1000;
    let rows = warmup + REPEATS * STEPS;
    println!(
        "## excavator_full ({}): {} bodies, nv {}, {} loop rows, {} contact pairs, {} hydraulic \
         pressure nodes, soil {}; the scripted operator's trenching cycle",
        path.strip_prefix(root).unwrap_or(&path).display(),
        model.body_count(),
        model.nv,
        model.loops.iter().map(|c| c.rows).sum::<usize>(),
        model.contact.pairs.len(),
        model.hydraulics.free,
        if model.contact.soil.is_some() {
            "yes"
        } else {
            "no"
        }
    );
    // The joint path MuJoCo follows: our run over the warm-up and every timed repeat.
    let run: OperatedRun = operated::record(&model, rows, 1000)?;
    if let Some(f) = &run.fault {
        return Err(format!("our operated run faulted: {f}"));
    }
    let exported = operated::contact_mjcf(&model)?;
    let mjcf = out_dir.join("excavator_full_contact.xml");
    let ctrl = out_dir.join("excavator_full_ctrl.f64");
    std::fs::write(&mjcf, &exported.xml)
        .map_err(|e| format!("cannot write {}: {e}", mjcf.display()))?;
    operated::write_f64(&ctrl, &run.targets)?;

    // Ours, exactly as step_time measures excavator_full.
    let mut op = sim_session::operator::Operator::trench(&model).map_err(|e| e.to_string())?;
    let ours = time_repeats(&model, false, |data| op.command(data.q(), data.time));
    println!(
        "ours (full step: multibody + hydraulics + contact + soil): {:.2} µs/step median of \
         {REPEATS} x {STEPS} repeats, best {:.2}, single steps p50 {:.2} p99 {:.2}",
        ours.median_us, ours.best_us, ours.p50_us, ours.p99_us
    );

    let rel = |p: &Path| p.strip_prefix(root).unwrap_or(p).display().to_string();
    println!(
        "$ python3 benches/peers/mujoco_step.py {} --steps {STEPS} --repeats {REPEATS} \
         --warmup {warmup} --ctrl {}",
        rel(&mjcf),
        rel(&ctrl)
    );
    let (steps, repeats, warm) = (STEPS.to_string(), REPEATS.to_string(), warmup.to_string());
    let mujoco = python_json(&[
        &mj_script.to_string_lossy(),
        &mjcf.to_string_lossy(),
        "--steps",
        &steps,
        "--repeats",
        &repeats,
        "--warmup",
        &warm,
        "--ctrl",
        &ctrl.to_string_lossy(),
    ]);
    match &mujoco {
        Ok(v) => {
            println!(
                "MuJoCo {} (rigid + contacts, servos on our joint path): nbody {}, nv {}, \
                 {}, rollout {} µs/step (min {}), python loop {} µs/step, contacts at the end \
                 {}, constraint rows {}, warnings {}",
                v.get("version").and_then(Value::as_str).unwrap_or("?"),
                f(v, "nbody").unwrap_or(f64::NAN),
                f(v, "nv").unwrap_or(f64::NAN),
                if v.get("finite").and_then(Value::as_bool) == Some(true) {
                    "finite"
                } else {
                    "NOT FINITE"
                },
                fmt_us(f(v, "us_per_step_rollout_median")),
                fmt_us(f(v, "us_per_step_rollout_min")),
                fmt_us(f(v, "us_per_step_pyloop_median")),
                f(v, "ncon_end").unwrap_or(f64::NAN),
                f(v, "nefc_end").unwrap_or(f64::NAN),
                v.get("warnings").map_or("-".into(), Value::to_string)
            );
            for n in &exported.notes {
                println!("  MJCF differs: {n}");
            }
            stand_check(&model, &run, &mjcf, &ctrl, warmup + STEPS);
        }
        Err(e) => println!("MuJoCo: not measured: {e}"),
    }
    Ok(FullRow { ours, mujoco })
}

/// Prints how the carriage stands in MuJoCo against ours after `n` steps of the path.
fn stand_check(model: &Model, run: &OperatedRun, mjcf: &Path, ctrl: &Path, n: usize) {
    let Some(base) = export::floating_base(model) else {
        println!("  stand check skipped: no floating base");
        return;
    };
    let joints = sim_session::operator::JOINTS.join(",");
    let (n_arg, every) = (n.to_string(), run.sample_every.to_string());
    let stand = format!("{MJ_PRELUDE}{MJ_STAND}");
    let mj = match python_json(&[
        "-c",
        &stand,
        &mjcf.to_string_lossy(),
        &ctrl.to_string_lossy(),
        &n_arg,
        &every,
        &model.bodies[base].name,
        &joints,
    ]) {
        Ok(v) => v,
        Err(e) => {
            println!("  stand check skipped: {e}");
            return;
        }
    };
    let xyz = |v: &Value| -> Option<Vector3<f64>> {
        let a = v.as_array()?;
        Some(Vector3::new(
            a.first()?.as_f64()?,
            a.get(1)?.as_f64()?,
            a.get(2)?.as_f64()?,
        ))
    };
    let theirs: Vec<Vector3<f64>> = mj
        .get("base")
        .and_then(Value::as_array)
        .map(|a| a.iter().filter_map(xyz).collect())
        .unwrap_or_default();
    let ours = &run.base[..theirs.len().min(run.base.len())];
    let z = |p: &[Vector3<f64>]| {
        p.iter()
            .map(|x| x.z)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), z| {
                (a.min(z), b.max(z))
            })
    };
    let drift = |p: &[Vector3<f64>]| {
        p.last()
            .zip(p.first())
            .map_or(f64::NAN, |(l, f)| (l.xy() - f.xy()).norm())
    };
    let (mz, oz) = (z(&theirs), z(ours));
    let ncon: Vec<u64> = mj
        .get("ncon")
        .and_then(Value::as_array)
        .map(|a| a.iter().filter_map(Value::as_u64).collect())
        .unwrap_or_default();
    println!(
        "  standing over {} steps ({:.0} s), sampled every {} steps: carriage z {:.4}..{:.4} m \
         in MuJoCo, {:.4}..{:.4} m ours; horizontal drift {:.3} m MuJoCo, {:.3} m ours; \
         servo tracking error up to {:.3} rad; contacts per sample {}..{}; {}",
        n,
        n as f64 * model.timestep,
        run.sample_every,
        mz.0,
        mz.1,
        oz.0,
        oz.1,
        drift(&theirs),
        drift(ours),
        f(&mj, "track_max").unwrap_or(f64::NAN),
        ncon.iter().min().copied().unwrap_or(0),
        ncon.iter().max().copied().unwrap_or(0),
        if mj.get("finite").and_then(Value::as_bool) == Some(true) {
            "finite"
        } else {
            "NOT FINITE"
        }
    );
    if let Some(p) = mj.get("pairs").and_then(Value::as_object) {
        let mut v: Vec<(&String, u64)> = p
            .iter()
            .map(|(k, n)| (k, n.as_u64().unwrap_or(0)))
            .collect();
        v.sort();
        let list: Vec<String> = v.iter().map(|(k, n)| format!("{k} {n}")).collect();
        println!(
            "  MuJoCo contacts by geom pair, summed over the samples: {}",
            list.join(", ")
        );
    }
}

fn cpu_name() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|s| s.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into())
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
