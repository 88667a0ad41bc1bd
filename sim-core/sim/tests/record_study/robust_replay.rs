//! Crafted and broken recordings through `sim replay` as a real process (issue 18, finding
//! 4): chunks nested 10 000 and 100 000 deep, a string declared 4 GiB long, records
//! longer than the file, a state at step 2^62, a FIFO, a directory and a device as the
//! file, a FIFO as the recorded model. Each run is under a 2 GB address-space limit
//! (`ulimit -v`) and a bounded wait (the test kills a hung process and fails); each must
//! end with its message, exit status 1 and no signal. And the Python reader of the
//! documentation (`tests/python/read_recording.py`) on a cut recording: every complete
//! message back, the cut reported, no traceback.
//!
//! The MCAP bytes are made here: the magic, then records (opcode u8, length u64 LE, body);
//! a chunk (opcode 0x06) holds records, so a chunk whose records are a chunk nests.

use sim::record::{self, replay};
use sim_ipc::{Message, StateMsg};
use sim_testkit::process::workspace_root;
use std::collections::BTreeMap;
use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const MODEL: &str = "benches/models/excavator_hydraulic";
/// A hung `sim replay` is killed after this and the test fails (a bound, not a timing).
const PATIENCE: Duration = Duration::from_secs(120);
const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("robust_replay_{}_{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

fn record(op: u8, body: &[u8]) -> Vec<u8> {
    let mut r = Vec::with_capacity(9 + body.len());
    r.push(op);
    r.extend_from_slice(&(body.len() as u64).to_le_bytes());
    r.extend_from_slice(body);
    r
}

fn string(s: &[u8]) -> Vec<u8> {
    let mut b = (s.len() as u32).to_le_bytes().to_vec();
    b.extend_from_slice(s);
    b
}

/// A Header record (profile "", library "crafted").
fn header() -> Vec<u8> {
    let mut b = string(b"");
    b.extend(string(b"crafted"));
    record(0x01, &b)
}

/// The body of an uncompressed chunk holding `records`.
fn chunk_body(records: &[u8]) -> Vec<u8> {
    let mut b = Vec::with_capacity(40 + records.len());
    b.extend_from_slice(&0u64.to_le_bytes()); // message start time
    b.extend_from_slice(&0u64.to_le_bytes()); // message end time
    b.extend_from_slice(&(records.len() as u64).to_le_bytes()); // uncompressed size
    b.extend_from_slice(&0u32.to_le_bytes()); // uncompressed CRC (0: none)
    b.extend(string(b"")); // compression
    b.extend_from_slice(&(records.len() as u64).to_le_bytes()); // compressed size
    b.extend_from_slice(records);
    b
}

/// A file of `depth` chunks each inside the previous, a channel record innermost. Every
/// chunk's bytes are its header and then the next chunk, so the headers are written
/// outermost first, each with the length of all that follows it.
fn nested_chunks(depth: usize) -> Vec<u8> {
    let mut channel = 1u16.to_le_bytes().to_vec();
    channel.extend_from_slice(&0u16.to_le_bytes());
    channel.extend(string(b"x/state"));
    channel.extend(string(b"cdr"));
    channel.extend_from_slice(&0u32.to_le_bytes());
    let inner = record(0x04, &channel);
    let chunk_header = chunk_body(&[]).len() as u64;
    let mut f = MAGIC.to_vec();
    f.extend(header());
    for level in (0..depth as u64).rev() {
        // The records of this chunk: `level` chunks more, then the channel record.
        let records = inner.len() as u64 + level * (9 + chunk_header);
        let mut h = chunk_body(&[]);
        h[16..24].copy_from_slice(&records.to_le_bytes());
        let n = h.len();
        h[n - 8..].copy_from_slice(&records.to_le_bytes());
        f.push(0x06);
        f.extend_from_slice(&(chunk_header + records).to_le_bytes());
        f.extend_from_slice(&h);
    }
    f.extend(inner);
    f
}

/// `sim replay ARGS` under `ulimit -v 2000000` (2 GB of address space) in the workspace
/// root, killed and failed after [`PATIENCE`]; (exit status, stdout + stderr).
fn replay_bounded(args: &[&str]) -> (std::process::ExitStatus, String) {
    static RUNS: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
    let run = RUNS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let out = std::env::temp_dir().join(format!("robust_replay_{}_{run}.out", std::process::id()));
    let mut child = Command::new("sh")
        .arg("-c")
        .arg("ulimit -v 2000000 && exec \"$0\" replay \"$@\"")
        .arg(env!("CARGO_BIN_EXE_sim"))
        .args(args)
        .current_dir(workspace_root())
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(&out).expect("output file"))
        .stderr(std::fs::File::create(out.with_extension("err")).expect("output file"))
        .spawn()
        .expect("start sh");
    let end = Instant::now() + PATIENCE;
    let status = loop {
        if let Some(s) = child.try_wait().expect("try_wait") {
            break s;
        }
        if Instant::now() > end {
            let _ = child.kill();
            let _ = child.wait();
            panic!(
                "`sim replay {}` did not end within {PATIENCE:?}: it hangs",
                args.join(" ")
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let text = format!(
        "{}{}",
        std::fs::read_to_string(&out).unwrap_or_default(),
        std::fs::read_to_string(out.with_extension("err")).unwrap_or_default()
    );
    let _ = std::fs::remove_file(&out);
    let _ = std::fs::remove_file(out.with_extension("err"));
    (status, text)
}

/// `sim replay ARGS` ends by itself with exit status 1 (no signal: no stack overflow, no
/// abort on a failed allocation) and says `needle`.
fn assert_refused(args: &[&str], needle: &str) -> String {
    let (status, text) = replay_bounded(args);
    assert_eq!(
        status.signal(),
        None,
        "`sim replay {}` was killed by a signal: {text}",
        args.join(" ")
    );
    assert_eq!(
        status.code(),
        Some(1),
        "`sim replay {}`: {text}",
        args.join(" ")
    );
    assert!(
        text.contains(needle),
        "`sim replay {}` should say '{needle}': {text}",
        args.join(" ")
    );
    println!("sim replay {}: {}", args.join(" "), text.trim());
    text
}

fn mkfifo(path: &Path) {
    let c = std::ffi::CString::new(path.to_str().expect("utf-8 path")).expect("no NUL");
    // SAFETY: a valid NUL-terminated path.
    let rc = unsafe { libc::mkfifo(c.as_ptr(), 0o600) };
    assert_eq!(rc, 0, "mkfifo {}", path.display());
}

fn model_path() -> String {
    workspace_root().join(MODEL).to_string_lossy().into_owned()
}

/// A state of the recorded model's shape.
fn state(model: &sim_physics::model::Model, seq: u64, step: u64) -> StateMsg {
    let mut st = StateMsg::new();
    st.seq = seq;
    st.step_count = step;
    st.sim_time = step as f64 * model.timestep;
    st.body_count = model.bodies.len().min(sim_ipc::MAX_BODIES) as u32;
    st.nq = model.nq as u32;
    st.nv = model.nv as u32;
    st
}

/// A finished recording naming `model` with `states`.
fn write_recording(path: &Path, model: &str, states: &[StateMsg]) {
    let mut meta = BTreeMap::new();
    meta.insert("model".to_owned(), model.to_owned());
    let mut w = record::file::Writer::create(path, "x", &meta).expect("create");
    for (k, s) in states.iter().enumerate() {
        w.state(s, k as u64 + 1, k as u64 + 1).expect("state");
    }
    w.finish(&BTreeMap::new()).expect("finish");
}

#[test]
fn chunks_nested_10_000_and_100_000_deep_are_refused_without_recursion() {
    let dir = temp_dir("nested");
    for depth in [10_000usize, 100_000] {
        let f = dir.join(format!("nested_{depth}.mcap"));
        std::fs::write(&f, nested_chunks(depth)).expect("write");
        let text = assert_refused(&[f.to_str().expect("path")], "MCAP chunks do not nest");
        assert!(
            text.contains(&f.display().to_string()),
            "names the file: {text}"
        );
    }
    // The bytes are the same as chunks built one inside the other.
    assert_eq!(
        nested_chunks(2),
        [
            MAGIC.to_vec(),
            header(),
            record(
                0x06,
                &chunk_body(&record(
                    0x06,
                    &chunk_body(&nested_chunks(0)[8 + header().len()..])
                ))
            )
        ]
        .concat()
    );
    // One level is what other writers make: read.
    let f = dir.join("nested_1.mcap");
    std::fs::write(&f, nested_chunks(1)).expect("write");
    let r = record::read(&f).expect("a chunk holding a channel reads");
    assert!(r.states.is_empty() && r.truncated.is_some());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn declared_lengths_beyond_the_record_or_the_file_allocate_nothing() {
    let dir = temp_dir("lengths");
    let file = |name: &str, records: &[Vec<u8>]| {
        let p = dir.join(name);
        let mut b = MAGIC.to_vec();
        b.extend(header());
        for r in records {
            b.extend_from_slice(r);
        }
        std::fs::write(&p, b).expect("write");
        p
    };
    // A metadata record whose name says 4 GiB - 1 bytes, in a record of 12.
    let mut meta = u32::MAX.to_le_bytes().to_vec();
    meta.extend_from_slice(b"sim_rec\0");
    let p = file("string.mcap", &[record(0x0C, &meta)]);
    assert_refused(&[p.to_str().expect("path")], "a field of 4294967295 bytes");

    // The same inside a chunk, as a channel's topic.
    let mut ch = 1u16.to_le_bytes().to_vec();
    ch.extend_from_slice(&0u16.to_le_bytes());
    ch.extend_from_slice(&u32::MAX.to_le_bytes());
    let p = file(
        "topic.mcap",
        &[record(0x06, &chunk_body(&record(0x04, &ch)))],
    );
    assert_refused(&[p.to_str().expect("path")], "channel record at byte");

    // A message record declaring 2^64 - 1 bytes: the file is cut there, nothing read.
    let mut big = vec![0x05u8];
    big.extend_from_slice(&u64::MAX.to_le_bytes());
    big.extend_from_slice(&[0u8; 64]);
    let p = file("long_record.mcap", &[big]);
    assert_refused(&[p.to_str().expect("path")], "names no model");
    let r = record::read(&p).expect("read");
    assert!(
        r.truncated
            .as_deref()
            .is_some_and(|t| t.contains("cut inside a record"))
    );

    // A chunk declaring 2^64 - 1 bytes with records of nearly as many: read up to the end
    // of the file, no overflow.
    let mut body = chunk_body(&[]);
    let n = body.len();
    body[n - 8..].copy_from_slice(&(u64::MAX - 100).to_le_bytes());
    let mut chunk = vec![0x06u8];
    chunk.extend_from_slice(&u64::MAX.to_le_bytes());
    chunk.extend_from_slice(&body);
    let p = file("long_chunk.mcap", &[chunk]);
    assert_refused(
        &[p.to_str().expect("path"), "--model", &model_path()],
        "holds no state messages",
    );
    let r = record::read(&p).expect("read");
    assert!(
        r.truncated
            .as_deref()
            .is_some_and(|t| t.contains("cut inside a record"))
    );

    // An lz4 chunk: refused with the reason (this build decompresses zstd only).
    let mut body = chunk_body(&[]);
    body.splice(28..32, string(b"lz4"));
    let p = file("lz4.mcap", &[record(0x06, &body)]);
    assert_refused(
        &[p.to_str().expect("path")],
        "a chunk compressed with 'lz4'",
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_state_at_step_2_pow_62_is_an_error_not_a_loop() {
    let dir = temp_dir("steps");
    let model = sim_physics::model::Model::load(workspace_root().join(MODEL)).expect("model");
    let f = dir.join("far.mcap");
    write_recording(&f, &model_path(), &[state(&model, 1, 1 << 62)]);
    let text = assert_refused(
        &[f.to_str().expect("path")],
        "more steps than the recording can account for",
    );
    assert!(
        text.contains("state seq 1 is at step 4611686018427387904"),
        "{text}"
    );
    // The study's command timeline is bounded the same way (it would allocate a command
    // per step).
    let rec = record::read(&f).expect("read");
    assert_eq!(
        replay::step_budget(&rec),
        replay::STEPS_PER_STATE + replay::STEP_SLACK
    );
    match replay::command_timeline(&rec) {
        Err(replay::ReplayError::TooManySteps { step, budget, .. }) => {
            assert_eq!((step, budget), (1 << 62, replay::step_budget(&rec)));
        }
        other => panic!("{:?}", other.map(|v| v.len())),
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_fifo_a_directory_or_a_device_is_refused_before_it_is_opened() {
    let dir = temp_dir("kinds");
    let fifo = dir.join("pipe.mcap");
    mkfifo(&fifo);
    // Nobody writes to the FIFO: opening it for reading would block for ever.
    let text = assert_refused(&[fifo.to_str().expect("path")], "is a FIFO (named pipe)");
    assert!(text.contains("not a regular file"), "{text}");
    assert!(text.contains(&fifo.display().to_string()), "{text}");
    assert_refused(&[dir.to_str().expect("path")], "is a directory");
    assert_refused(&["/dev/zero"], "/dev/zero: is a character device");

    // The recorded model path: a FIFO, and a model folder whose machine.xml is one.
    let model = sim_physics::model::Model::load(workspace_root().join(MODEL)).expect("model");
    let model_fifo = dir.join("model.xml");
    mkfifo(&model_fifo);
    let f = dir.join("fifo_model.mcap");
    write_recording(
        &f,
        model_fifo.to_str().expect("path"),
        &[state(&model, 1, 1)],
    );
    let text = assert_refused(&[f.to_str().expect("path")], "is a FIFO (named pipe)");
    assert!(text.contains("model "), "{text}");
    let folder = dir.join("machine");
    std::fs::create_dir_all(&folder).expect("dir");
    mkfifo(&folder.join("machine.xml"));
    let f = dir.join("fifo_folder.mcap");
    write_recording(&f, folder.to_str().expect("path"), &[state(&model, 1, 1)]);
    let text = assert_refused(&[f.to_str().expect("path")], "machine.xml: is a FIFO");
    assert!(text.contains("not loaded"), "{text}");
    // `--model` given on the command line is checked the same way.
    let ok = dir.join("ok.mcap");
    write_recording(&ok, &model_path(), &[state(&model, 1, 1)]);
    assert_refused(
        &[
            ok.to_str().expect("path"),
            "--model",
            model_fifo.to_str().expect("path"),
        ],
        "is a FIFO (named pipe)",
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `read_recording.py FILE [--stream]`: (exit status, stdout, stderr); `None` (printed)
/// when Python has no `mcap` and CI is not set.
fn python_read(file: &Path, stream: bool) -> Option<(bool, String, String)> {
    let probe = Command::new("python3").args(["-c", "import mcap"]).output();
    let why = match probe {
        Ok(o) if o.status.success() => None,
        Ok(o) => Some(String::from_utf8_lossy(&o.stderr).trim().to_owned()),
        Err(e) => Some(format!("python3: {e}")),
    };
    if let Some(why) = why {
        assert!(
            std::env::var("CI").as_deref() != Ok("true"),
            "CI=true but the Python reader cannot run: {why} (.ci/run installs mcap)"
        );
        println!("SKIPPED the Python reader: {why} (`pip install mcap`)");
        return None;
    }
    let script = workspace_root().join("tests/python/read_recording.py");
    let mut cmd = Command::new("python3");
    cmd.arg(script).arg(file);
    if stream {
        cmd.arg("--stream");
    }
    let o = cmd.output().expect("python3");
    Some((
        o.status.success(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    ))
}

#[test]
fn the_python_reader_returns_the_messages_of_a_cut_recording() {
    let dir = temp_dir("python");
    let model = sim_physics::model::Model::load(workspace_root().join(MODEL)).expect("model");
    let full = dir.join("full.mcap");
    let states: Vec<StateMsg> = (1..=40).map(|k| state(&model, k, k)).collect();
    write_recording(&full, &model_path(), &states);
    let bytes = std::fs::read(&full).expect("read");
    // Cut inside a state record (as a killed recorder or a full disk leaves it), and cut
    // in the footer, after every message.
    let cuts = [
        ("mid_record", bytes.len() * 5 / 8),
        ("in_footer", bytes.len() - 30),
    ];
    for (tag, at) in cuts {
        let cut = dir.join(format!("cut_{tag}.mcap"));
        std::fs::write(&cut, &bytes[..at]).expect("write cut");
        let r = record::read(&cut).expect("the Rust reader reads a cut file");
        assert!(r.truncated.is_some(), "{tag}");
        let n = r.states.len();
        assert!(n > 10, "{tag}: {n} states");
        for stream in [false, true] {
            let Some((ok, out, err)) = python_read(&cut, stream) else {
                let _ = std::fs::remove_dir_all(&dir);
                return;
            };
            println!("python {tag} stream={stream}: {out}");
            assert!(
                ok,
                "read_recording.py failed on the {tag} cut: {out}\n{err}"
            );
            assert!(!err.contains("Traceback"), "{err}");
            let json: serde_json::Value = serde_json::from_str(out.trim()).expect("JSON");
            assert_eq!(json["messages"], serde_json::json!(n), "{tag}: {out}");
            assert_eq!(json["complete_message_records"], serde_json::json!(n));
            assert_eq!(json["state_last_seq"], serde_json::json!(n));
            assert!(json["error"].is_string(), "the cut is reported: {out}");
            if !stream {
                assert_eq!(json["metadata"]["sim_recording"]["model"], model_path());
                if json["ros2_decoder"] == "mcap_ros2" {
                    assert_eq!(json["ros2_checked"], serde_json::json!(n), "{out}");
                    assert_eq!(json["ros2_mismatches"], serde_json::json!(0));
                }
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
