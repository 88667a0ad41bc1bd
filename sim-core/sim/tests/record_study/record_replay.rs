//! Recording and replay over real processes: `sim record` next to a real-time `sim solver`
//! driven by `sim script` (the hydraulic excavator, and `models/excavator` on its soil
//! site), stopped by SIGTERM (complete file) and a second recorder killed
//! with SIGKILL (cut file); the file read back by this crate and by the Python `mcap`
//! package (`tests/python/read_recording.py`, skipped with the reason when `import mcap`
//! fails; `.ci/run` installs it); `sim replay` reproducing every recorded state bit for
//! bit; a file cut in the middle reading back up to its last complete message; bad files
//! and wrong models answered with a clear message.

use crate::SIM;
use sim::record::{self, replay, schema};
use sim_testkit::process::output_text as text;
use sim_testkit::process::*;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

/// `sim ARGS...` run to its end in the workspace root, its output captured.
fn sim(args: &[&str]) -> std::process::Output {
    sim_testkit::process::run(SIM, args)
}

const MODEL: &str = "benches/models/excavator_hydraulic";
const VARIANT: &str = "arm_cylinder=large";

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("record_test_{}_{tag}", std::process::id()));
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// `read_recording.py`'s JSON, or `None` (printed) when Python has no `mcap`.
fn python_read(file: &Path, stream: bool) -> Option<String> {
    let probe = Command::new("python3").args(["-c", "import mcap"]).output();
    match probe {
        Ok(o) if o.status.success() => {}
        Ok(o) => {
            println!(
                "SKIPPED the Python reader: {} (`pip install mcap`)",
                String::from_utf8_lossy(&o.stderr).trim()
            );
            return None;
        }
        Err(e) => {
            println!("SKIPPED the Python reader: python3: {e}");
            return None;
        }
    }
    let script = python_script("read_recording.py");
    let mut cmd = Command::new("python3");
    cmd.arg(script).arg(file);
    if stream {
        cmd.arg("--stream");
    }
    let o = cmd.output().expect("python3");
    assert!(o.status.success(), "{}", text(&o));
    Some(String::from_utf8_lossy(&o.stdout).into_owned())
}

/// The integer after `"key": ` in flat JSON.
fn json_int(json: &str, key: &str) -> u64 {
    let at = json
        .find(&format!("\"{key}\": "))
        .unwrap_or_else(|| panic!("{key} missing in {json}"))
        + key.len()
        + 4;
    json[at..]
        .split(|c: char| !c.is_ascii_digit())
        .next()
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("{key} in {json}"))
}

fn states_equal(a: &[(u64, sim_ipc::StateMsg)], b: &[(u64, sim_ipc::StateMsg)]) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|((_, x), (_, y))| schema::bytes_of(x) == schema::bytes_of(y))
}

/// No compared state differs, and every recorded state is compared unless the recorder
/// lost states around two command switches (which the replay cannot place: it says so and
/// stops comparing there). Losses depend on scheduling; pinned with `SCHED_FIFO` as here
/// the recorder loses none in practice.
fn assert_reproduced(rep: &replay::ReplayReport, what: &str) {
    assert!(rep.first_mismatch.is_none(), "{what}: {rep:?}");
    assert_eq!(rep.states_identical, rep.states_compared, "{what}");
    match &rep.stopped_early {
        None => assert_eq!(rep.states_compared, rep.states_recorded, "{what}"),
        Some(why) => {
            println!("{what}: {why}");
            assert!(why.contains("were not recorded"), "{what}: {why}");
            assert!(rep.states_compared > 1000, "{what}: {rep:?}");
        }
    }
    println!(
        "{what}: {} of {} states reproduced bit for bit, {} gaps ({} searched), {} steps in \
         {:.3} s",
        rep.states_identical,
        rep.states_recorded,
        rep.gaps,
        rep.gaps_searched,
        rep.steps,
        rep.wall_s
    );
}

/// The Foxglove channels as the Python `mcap` package reads them (`read_recording.py`'s
/// JSON): schema names and encodings, the file chunk-compressed (zstd) and indexed, and
/// the values against the recorded states: the last `foxglove.FrameTransforms` message's
/// bucket transform is the state's bucket pose of the same log time, its named joint and
/// cylinder fields the state's coordinate and stroke; the first `foxglove.SceneUpdate`
/// has an entity per body with shapes, locked to the body's frame, and the bed.
fn check_foxglove(json: &str, prefix: &str, r: &record::Recording) {
    use sim::record::foxglove::path_name;
    let v: serde_json::Value = serde_json::from_str(json).expect("read_recording.py JSON");
    let n = r.states.len() as u64;
    for (topic, schema, count) in [
        ("tf", "foxglove.FrameTransforms", Some(n)),
        ("scene", "foxglove.SceneUpdate", None),
        ("signals", "sim_core.Signals", Some(n)),
    ] {
        let c = &v["channels"][format!("{prefix}/{topic}")];
        assert_eq!(c["schema"], schema, "{topic}: {c}");
        assert_eq!(c["schema_encoding"], "jsonschema", "{topic}");
        assert_eq!(c["message_encoding"], "json", "{topic}");
        match count {
            Some(k) => assert_eq!(c["count"], k, "{topic}"),
            None => assert!(c["count"].as_u64().is_some_and(|k| k >= 1), "{topic}: {c}"),
        }
    }
    // Compressed chunks, and the summary Foxglove seeks with.
    assert!(
        r.chunks > 0 && r.zstd_chunks == r.chunks,
        "{} {}",
        r.chunks,
        r.zstd_chunks
    );
    let sum = &v["summary"];
    assert_eq!(
        sum["chunk_compressions"],
        serde_json::json!(["zstd"]),
        "{json}"
    );
    assert_eq!(sum["chunk_indexes"], r.chunks, "{sum}");
    assert!(
        sum["message_index_offsets"]
            .as_u64()
            .is_some_and(|k| k >= r.chunks)
    );
    assert_eq!(sum["statistics_messages"], v["messages"]);

    let model = replay::recording_model(r, None, None).expect("model");
    let bucket = model.body_index("bucket").expect("a bucket body");
    let tf = &v["json_last"]["foxglove.FrameTransforms"];
    let t = tf["log_time"].as_u64().expect("log time");
    let (_, st) = r
        .states
        .iter()
        .find(|(lt, _)| *lt == t)
        .expect("the state of the last transforms");
    let transforms = tf["message"]["transforms"].as_array().expect("transforms");
    assert_eq!(transforms.len(), model.bodies.len() - 1);
    let b = transforms
        .iter()
        .find(|x| x["child_frame_id"] == "bucket")
        .expect("the bucket's transform");
    assert_eq!(b["parent_frame_id"], "world");
    let f = |x: &serde_json::Value| x.as_f64().expect("a number");
    for (k, axis) in ["x", "y", "z"].iter().enumerate() {
        let (got, want) = (f(&b["translation"][axis]), st.body_position[bucket][k]);
        assert!((got - want).abs() <= 1e-9, "bucket {axis}: {got} vs {want}");
    }
    for (k, axis) in ["w", "x", "y", "z"].iter().enumerate() {
        let (got, want) = (f(&b["rotation"][axis]), st.body_quaternion[bucket][k]);
        assert!(
            (got - want).abs() <= 1e-9,
            "bucket rotation {axis}: {got} vs {want}"
        );
    }
    let sig = &v["json_last"]["sim_core.Signals"]["message"];
    let (_, ss) = r
        .states
        .iter()
        .find(|(_, s)| serde_json::json!(s.seq) == sig["seq"])
        .expect("the state of the last signals");
    let joint = &model.bodies[bucket].joint;
    let got = f(&sig["joint_position"][path_name(&joint.name)]);
    assert!(
        (got - ss.q[joint.q_adr]).abs() <= 1e-9,
        "{} {got}",
        joint.name
    );
    let cyl = &model.hydraulics.cylinders[0].name;
    let got = f(&sig["cylinder_stroke"][path_name(cyl)]);
    assert!((got - ss.cylinder_stroke[0]).abs() <= 1e-9, "{cyl} {got}");
    println!(
        "foxglove: bucket at {:?}, {} = {got}",
        st.body_position[bucket], cyl
    );

    let scene = v["scene_first"]["entities"].as_array().expect("entities");
    let e = scene
        .iter()
        .find(|e| e["id"] == "bucket")
        .expect("the bucket's entity");
    assert_eq!(e["frame_id"], "bucket");
    assert_eq!(e["frame_locked"], true);
    let shapes: usize = ["cubes", "spheres", "cylinders", "lines"]
        .iter()
        .map(|k| e[k].as_array().map_or(0, Vec::len))
        .sum();
    assert!(shapes >= 1, "{e}");
}

#[test]
fn a_live_session_is_recorded_read_by_python_and_replayed_bit_for_bit() {
    let prefix = prefix("record");
    let dir = temp_dir("live");
    let file = dir.join("live.mcap");
    let killed = dir.join("killed.mcap");
    let interrupted = dir.join("interrupted.mcap");
    let (f, k) = (file.to_string_lossy(), killed.to_string_lossy());
    let i = interrupted.to_string_lossy();
    let rec_args = |out: &str| {
        vec![
            "record".to_owned(),
            "--prefix".to_owned(),
            prefix.clone(),
            "--out".to_owned(),
            out.to_owned(),
            "--model".to_owned(),
            MODEL.to_owned(),
            "--variant".to_owned(),
            VARIANT.to_owned(),
            "--core".to_owned(),
            "1".to_owned(),
            "--priority".to_owned(),
            "60".to_owned(),
        ]
    };
    let a1 = rec_args(&f);
    let a2 = rec_args(&k);
    let a3 = rec_args(&i);
    let mut recorder = Proc::spawn(
        "record",
        SIM,
        &a1.iter().map(String::as_str).collect::<Vec<_>>(),
    );
    let mut doomed = Proc::spawn(
        "record",
        SIM,
        &a2.iter().map(String::as_str).collect::<Vec<_>>(),
    );
    recorder.wait_stdout("recording");
    let mut ctrl_c = Proc::spawn(
        "record",
        SIM,
        &a3.iter().map(String::as_str).collect::<Vec<_>>(),
    );
    doomed.wait_stdout("recording");
    ctrl_c.wait_stdout("recording");
    let mut solver = Proc::solver(
        SIM,
        &prefix,
        &["--model", MODEL, "--variant", VARIANT, "--core", "1"],
    );
    let client = Client::new(&prefix);
    client.wait_state("from the solver", || solver.assert_running(), |_| true);
    let mut script = Proc::script(SIM, &prefix, &["--seconds", "3"]);
    assert!(script.wait().success(), "{}", script.stderr());
    std::thread::sleep(Duration::from_millis(300));
    doomed.kill();
    ctrl_c.signal(libc::SIGINT);
    assert!(ctrl_c.wait().success(), "{}", ctrl_c.stderr());
    assert!(
        ctrl_c.stdout().contains("stopped by SIGINT"),
        "{}",
        ctrl_c.stdout()
    );
    assert!(recorder.terminate().success(), "{}", recorder.stderr());
    let out = recorder.stdout();
    println!("{out}");
    assert!(out.contains("stopped by SIGTERM"), "{out}");
    solver.terminate();

    // Read back by this crate: complete, and the counts the recorder printed.
    let r = record::read(&file).expect("read the recording");
    assert!(r.truncated.is_none(), "{:?}", r.truncated);
    let end = r.end.as_ref().expect("end metadata");
    assert_eq!(end["states"], r.states.len().to_string());
    assert_eq!(end["commands"], r.commands.len().to_string());
    assert!(out.contains(&format!(
        "{} commands, {} states",
        r.commands.len(),
        r.states.len()
    )));
    assert!(
        r.commands.len() > 200,
        "{} commands in 3 s",
        r.commands.len()
    );
    assert!(r.states.len() > 2000, "{} states", r.states.len());
    assert_eq!(r.metadata["variants"], VARIANT);
    assert!(r.metadata["model"].ends_with("excavator_hydraulic"));
    println!(
        "recorded {} commands, {} states, {} bytes; {} states lost before receipt",
        r.commands.len(),
        r.states.len(),
        r.bytes,
        end["states_lost"]
    );

    // Read back by the Python `mcap` package, decoding from the schema in the file.
    if let Some(json) = python_read(&file, false) {
        println!("python: {json}");
        for (topic, schema, count) in [
            ("command", "sim_core/msg/CommandMsg", r.commands.len()),
            ("state", "sim_core/msg/StateMsg", r.states.len()),
        ] {
            let key = format!(
                "\"{prefix}/{topic}\": {{\"schema\": \"{schema}\", \"schema_encoding\": \"ros2msg\", \"message_encoding\": \"cdr\""
            );
            assert!(json.contains(&key), "{key} not in {json}");
            let at = json.find(&key).unwrap_or(0);
            assert_eq!(json_int(&json[at..], "count"), count as u64, "{topic}");
        }
        assert!(json.contains("\"error\": null"), "{json}");
        assert!(json.contains("\"state_seq_increasing\": true"), "{json}");
        let last = &r.states.last().expect("a state").1;
        assert_eq!(json_int(&json, "state_last_seq"), last.seq);
        assert_eq!(json_int(&json, "state_last_q0_bits"), last.q[0].to_bits());
        assert!(json.contains("\"sim_recording\": {"), "{json}");
        check_foxglove(&json, &prefix, &r);
        // Decoded as ROS 2 messages (what Foxglove does), every field equal.
        if json.contains("\"ros2_decoder\": \"mcap_ros2\"") {
            assert_eq!(
                json_int(&json, "ros2_checked"),
                (r.commands.len() + r.states.len()) as u64
            );
            assert_eq!(json_int(&json, "ros2_mismatches"), 0, "{json}");
        } else {
            println!("SKIPPED the ROS 2 decoding check (`pip install mcap-ros2-support`)");
        }
    }

    // Replayed by `sim replay`: every state bit for bit.
    let o = sim(&["replay", &f]);
    println!("{}", text(&o));
    assert!(o.status.success(), "{}", text(&o));
    let so = String::from_utf8_lossy(&o.stdout);
    assert!(!so.contains("MISMATCH"), "{}", text(&o));
    if end["states_lost"] == "0" {
        assert!(so.contains("identical: the replay reproduces every recorded state"));
    }
    // And in this process, for the figures.
    let model = replay::recording_model(&r, None, None).expect("model");
    let rep = replay::replay(&r, &model).expect("replay");
    assert_reproduced(&rep, "live recording");
    assert!(rep.steps > 2000);

    // Ctrl-C: complete too.
    let ir = record::read(&interrupted).expect("read the interrupted recording");
    assert!(ir.truncated.is_none() && ir.end.is_some());
    assert!(ir.states.len() > 2000, "{} states", ir.states.len());

    // The killed recorder: no footer, every message up to its last poll, replayable.
    let kr = record::read(&killed).expect("read the killed recording");
    assert!(kr.truncated.is_some() && kr.end.is_none());
    assert!(kr.states.len() > 2000, "{} states", kr.states.len());
    let krep = replay::replay(&kr, &model).expect("replay the killed recording");
    assert_reproduced(&krep, "killed recording");

    // A copy cut in the middle of a record reads back up to its last complete message.
    let bytes = std::fs::read(&file).expect("read bytes");
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 3 / 5 + 123]).expect("write cut");
    let cr = record::read(&cut).expect("read the cut recording");
    let why = cr.truncated.clone().expect("cut is truncated");
    assert!(why.contains("cut inside a record"), "{why}");
    let n = cr.states.len();
    assert!(n > 100);
    assert!(states_equal(&cr.states, &r.states[..n]));
    if let Some(json) = python_read(&cut, true) {
        println!("python, cut file: {json}");
        // Every message of the complete chunks, on every channel (the Foxglove ones
        // carry one message per state each, the scene one more).
        let v: serde_json::Value = serde_json::from_str(&json).expect("JSON");
        assert_eq!(
            v["channels"][format!("{prefix}/state")]["count"],
            cr.states.len() as u64,
            "{json}"
        );
        assert_eq!(
            v["channels"][format!("{prefix}/command")]["count"],
            cr.commands.len() as u64
        );
        assert_eq!(v["messages"], v["complete_message_records"], "{json}");
    }
    let o = sim(&["replay", &cut.to_string_lossy()]);
    assert!(o.status.success(), "{}", text(&o));
    let so = String::from_utf8_lossy(&o.stdout);
    assert!(
        so.contains("truncated recording") && !so.contains("MISMATCH"),
        "{}",
        text(&o)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The excavator on its soil site (`models/excavator`: contact pairs, sand pit,
/// hopper): the recorded states carry payload, delivered mass and collision counts, and the
/// replay reproduces them bit for bit.
#[test]
fn a_live_session_on_the_soil_site_replays_bit_for_bit() {
    let prefix = prefix("site");
    let dir = temp_dir("site");
    let file = dir.join("site.mcap");
    let f = file.to_string_lossy();
    let args = [
        "record",
        "--prefix",
        &prefix,
        "--out",
        &f,
        "--core",
        "1",
        "--priority",
        "60",
    ];
    let mut recorder = Proc::spawn("record", SIM, &args);
    recorder.wait_stdout("recording");
    let mut solver = Proc::solver(SIM, &prefix, &["--core", "1"]);
    let client = Client::new(&prefix);
    client.wait_state("from the solver", || solver.assert_running(), |_| true);
    // The closed-loop operator (it steers by the joint angles in the state), so the dump
    // over the hopper does not depend on how fast the processes run on a loaded machine.
    let mut script = Proc::script(
        SIM,
        &prefix,
        &[
            "--model",
            "models/excavator",
            "--cycles",
            "1",
            "--seconds",
            "40",
        ],
    );
    assert!(script.wait().success(), "{}", script.stderr());
    std::thread::sleep(Duration::from_millis(200));
    assert!(recorder.terminate().success(), "{}", recorder.stderr());
    solver.terminate();
    let r = record::read(&file).expect("read");
    let last = r.states.last().expect("a state").1;
    println!(
        "site: {} states, payload {:.0} kg, delivered {:.0} kg, collisions {:?}",
        r.states.len(),
        last.payload_mass,
        last.delivered_mass,
        &last.pair_collisions[..last.pair_count as usize]
    );
    assert!(last.pair_count > 0);
    assert!(
        r.states.iter().any(|(_, s)| s.payload_mass > 0.0),
        "the bucket never held soil"
    );
    assert!(
        last.delivered_mass > 0.0,
        "nothing delivered in one trenching cycle"
    );
    // The Foxglove channels: a transform and a signals message per state, and the scene
    // at the start and again with the bed as the terrain service publishes it (once it is
    // complete, then whenever it changed, at most once a second).
    let count = |t: &str| r.other_messages.get(&format!("{prefix}/{t}")).copied();
    assert_eq!(count("tf"), Some(r.states.len() as u64));
    assert_eq!(count("signals"), Some(r.states.len() as u64));
    let scenes = count("scene").unwrap_or(0);
    println!("site: {scenes} scene updates");
    assert!(
        scenes >= 2,
        "{scenes} scene updates: no bed update while digging"
    );
    let model = replay::recording_model(&r, None, None).expect("model");
    let rep = replay::replay(&r, &model).expect("replay");
    assert_reproduced(&rep, "site recording");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_recordings_and_wrong_models_get_clear_messages() {
    let dir = temp_dir("bad");
    let not_mcap = dir.join("notes.mcap");
    std::fs::write(&not_mcap, "just some text, not a recording\n").expect("write");
    let o = sim(&["replay", &not_mcap.to_string_lossy()]);
    assert!(!o.status.success());
    assert!(text(&o).contains("not an MCAP file"), "{}", text(&o));

    let o = sim(&["replay", &dir.join("missing.mcap").to_string_lossy()]);
    assert!(!o.status.success());
    assert!(text(&o).contains("No such file"), "{}", text(&o));

    let o = sim(&["replay"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("needs a recording FILE"), "{}", text(&o));

    // A file with channels and metadata but no message yet (a recorder stopped at once).
    let empty = dir.join("empty.mcap");
    let mut meta = std::collections::BTreeMap::new();
    meta.insert("model".to_owned(), MODEL.to_owned());
    let w = record::file::Writer::create(&empty, "x", &meta).expect("create");
    w.finish(&Default::default()).expect("finish");
    let o = sim(&["replay", &empty.to_string_lossy()]);
    assert!(!o.status.success());
    assert!(text(&o).contains("holds no state messages"), "{}", text(&o));

    // States from one model replayed on another.
    let wrong = dir.join("wrong.mcap");
    let mut w = record::file::Writer::create(&wrong, "x", &meta).expect("create");
    let model = sim_physics::model::Model::load(workspace_root().join(MODEL)).expect("model");
    use sim_ipc::Message;
    let mut st = sim_ipc::StateMsg::new();
    st.seq = 1;
    st.step_count = 1;
    st.body_count = model.bodies.len() as u32 + 1;
    w.state(&st, 1, 1).expect("state");
    w.finish(&Default::default()).expect("finish");
    let o = sim(&["replay", &wrong.to_string_lossy()]);
    assert!(!o.status.success());
    assert!(
        text(&o).contains("replay with the recorded --model"),
        "{}",
        text(&o)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The solver loop's command path and step run in this process (the same calls as
/// `app::solver`: gate, step, seat, `fill_state`) with a command every 10 steps, then
/// states dropped as a recorder that fell behind would lose them: the replay still
/// reproduces every state it has, finding each hidden command switch by search, and a gap
/// with two switches is reported instead of guessed.
#[test]
fn replay_finds_the_command_switch_hidden_in_lost_states() {
    use sim_ipc::{CommandMsg, Message, StateMsg};
    use sim_session::command::CommandGate;
    use sim_session::state::{SeatTracker, StateInputs, fill_state};
    let model = sim_session::load_model(
        &workspace_root().join(MODEL),
        &[("arm_cylinder".to_owned(), "small".to_owned())],
    )
    .expect("model");
    let mut data = sim_physics::sim::Data::new(&model);
    let mut seat = SeatTracker::new(&model);
    let mut gate = CommandGate::new(250_000_000);
    let mut rec = record::Recording::default();
    let mut seq = 0;
    for k in 1..=1500u64 {
        let now = k * 1_000_000;
        if k % 10 == 3 {
            seq += 1;
            let mut c = CommandMsg::new();
            c.seq = seq;
            c.send_time_ns = now - 5000;
            let t = k as f64 * 1e-3;
            c.channels[1] = (t * 2.0).sin();
            c.channels[2] = (t * 3.0).cos();
            c.throttle = 0.8;
            rec.commands.push((now, c));
            gate.take(&c, now);
        }
        let (cmd, safety) = gate.effective(now);
        sim_physics::sim::step(&model, &mut data, &cmd);
        seat.update(&model, &data);
        let mut st = StateMsg::new();
        let inputs = StateInputs {
            seq: k,
            stamp_ns: now + 1000,
            safety,
            gate: &gate,
            seat: &seat.motion,
        };
        fill_state(&mut st, &model, &data, &inputs);
        rec.states.push((now, st));
    }
    assert!(data.fault.is_none());
    let full = replay::replay(&rec, &model).expect("replay");
    assert!(full.identical(), "{full:?}");
    assert_eq!(full.gaps, 0);

    // Lose states 200..=206 (one switch, at step 203) and 505..=511 (none inside).
    let mut lossy = rec.clone();
    lossy
        .states
        .retain(|(_, s)| !(200..=206).contains(&s.seq) && !(505..=511).contains(&s.seq));
    let rep = replay::replay(&lossy, &model).expect("replay");
    assert!(rep.identical(), "{rep:?}");
    assert_eq!((rep.gaps, rep.gaps_searched), (2, 1));

    // Lose 300..=325: commands switch at 303, 313 and 323 inside: reported, not guessed.
    let mut blind = rec.clone();
    blind.states.retain(|(_, s)| !(300..=325).contains(&s.seq));
    let rep = replay::replay(&blind, &model).expect("replay");
    assert!(rep.first_mismatch.is_none(), "{rep:?}");
    let why = rep.stopped_early.expect("stops at the ambiguous gap");
    assert!(why.contains("states seq 300..325"), "{why}");
    assert_eq!(rep.states_identical, 299);

    // A recording that starts after the first command: refused, with the reason.
    let mut late = rec.clone();
    late.states.retain(|(_, s)| s.seq > 100);
    let e = replay::replay(&late, &model).unwrap_err();
    assert!(
        e.to_string()
            .contains("start the recorder before the input"),
        "{e}"
    );
}
