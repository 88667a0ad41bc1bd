//! `sim foxglove`, the live Foxglove WebSocket bridge, over real processes: a real-time
//! `sim solver` (the hydraulic excavator) driven by `sim script`, the bridge at 50 Hz, and
//! an independent client written from Foxglove's ws-protocol spec with the PyPI
//! `websockets` package (`tests/python/foxglove_client.py`; `.ci/run` installs it, and under
//! CI=true a missing package fails the test). Checked: the subprotocol, the advertised
//! topics, encodings and schema names; the frame rate against `--rate` (within 30 %);
//! every body's transform against the state this test received itself over iceoryx2 at the
//! same step (the `signals` frame of the same log time names the step's `seq`), within
//! 1e-9; the scene; a bad request answered by a status; and a client that never reads (64
//! subscriptions) not holding up the others: its frames are dropped, not queued.

use crate::SIM;
use sim_testkit::process::*;
use std::collections::HashMap;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const MODEL: &str = "benches/models/excavator_hydraulic";
const RATE: f64 = 50.0;

/// A state's body positions and quaternions (w, x, y, z).
type BodyPoses = (Vec<[f64; 3]>, Vec<[f64; 4]>);

/// Why the Python client cannot run (`None`: it can).
fn python_websockets_missing() -> Option<String> {
    match Command::new("python3")
        .args(["-c", "import websockets"])
        .output()
    {
        Ok(o) if o.status.success() => None,
        Ok(o) => Some(String::from_utf8_lossy(&o.stderr).trim().to_owned()),
        Err(e) => Some(format!("python3: {e}")),
    }
}

/// A client that subscribes to tf 64 times over and then never reads: what it is sent piles
/// up in the socket buffers, then in its queue, then is dropped.
fn stalled_client(
    url: &str,
) -> tungstenite::WebSocket<tungstenite::stream::MaybeTlsStream<std::net::TcpStream>> {
    use tungstenite::client::IntoClientRequest;
    let mut req = url.into_client_request().expect("request");
    req.headers_mut().insert(
        "Sec-WebSocket-Protocol",
        "foxglove.websocket.v1".parse().expect("header"),
    );
    let (mut ws, resp) = tungstenite::connect(req).expect("the stalled client connects");
    assert_eq!(
        resp.headers()
            .get("Sec-WebSocket-Protocol")
            .and_then(|v| v.to_str().ok()),
        Some("foxglove.websocket.v1")
    );
    let subs: Vec<String> = (0..64)
        .map(|i| format!("{{\"id\":{i},\"channelId\":1}}"))
        .collect();
    ws.send(tungstenite::Message::text(format!(
        "{{\"op\":\"subscribe\",\"subscriptions\":[{}]}}",
        subs.join(",")
    )))
    .expect("subscribe");
    ws
}

#[test]
fn foxglove_clients_see_the_live_machine_at_the_rate_with_the_solvers_numbers() {
    let missing = python_websockets_missing();
    if let Some(why) = &missing {
        assert!(
            std::env::var("CI").as_deref() != Ok("true"),
            "CI=true but the Python Foxglove client cannot run: {why} (.ci/run installs websockets)"
        );
    }
    let prefix = prefix("foxglove");
    let mut solver = Proc::solver(SIM, &prefix, &["--model", MODEL, "--core", "1"]);
    let observer = Observer::new(&prefix);
    observer.wait_state("from the solver", || solver.assert_running(), |_| true);
    let rate = RATE.to_string();
    let mut bridge = Proc::spawn(
        "foxglove",
        SIM,
        &[
            "foxglove",
            "--prefix",
            &prefix,
            "--model",
            MODEL,
            "--listen",
            "127.0.0.1:0",
            "--rate",
            &rate,
        ],
    );
    bridge.wait_stdout("serving ws://");
    let banner = bridge.stdout();
    let url = banner
        .split_whitespace()
        .find(|w| w.starts_with("ws://"))
        .expect("the URL in the banner")
        .to_owned();
    println!("{}", banner.trim());
    // Without the subprotocol: refused at the handshake.
    assert!(
        tungstenite::connect(url.as_str()).is_err(),
        "a client without foxglove.websocket.v1 is refused"
    );
    let stalled = stalled_client(&url);
    let mut script = Proc::script(SIM, &prefix, &["--seconds", "30"]);
    // The machine moving before the client looks.
    std::thread::sleep(Duration::from_millis(1500));

    if let Some(why) = missing {
        println!("SKIPPED the Python Foxglove client: {why} (`pip install websockets`)");
        return;
    }
    // The test's own states, by seq, while the client records ~1.5 s.
    let out_file = temp_file("foxglove_client.json");
    let script_py = workspace_root().join("tests/python/foxglove_client.py");
    let mut py = Command::new("python3")
        .arg(&script_py)
        .args([url.as_str(), "1.5", "tf", "signals", "scene"])
        .stdout(Stdio::from(
            std::fs::File::create(&out_file).expect("client output file"),
        ))
        .stderr(Stdio::piped())
        .spawn()
        .expect("python3");
    let mut states: HashMap<u64, BodyPoses> = HashMap::new();
    let start = Instant::now();
    let status = loop {
        while let Some(s) = observer.states.receive().expect("receive state") {
            let n = s.body_count as usize;
            states.insert(
                s.seq,
                (
                    s.body_position[..n].to_vec(),
                    s.body_quaternion[..n].to_vec(),
                ),
            );
        }
        if let Some(st) = py.try_wait().expect("python3") {
            break st;
        }
        assert!(
            start.elapsed() < PATIENCE,
            "the Python client did not finish"
        );
        std::thread::sleep(Duration::from_millis(1));
    };
    let mut err = String::new();
    if let Some(mut e) = py.stderr.take() {
        use std::io::Read;
        let _ = e.read_to_string(&mut err);
    }
    assert!(status.success(), "foxglove_client.py: {err}");
    let text = std::fs::read_to_string(&out_file).expect("client output");
    let _ = std::fs::remove_file(&out_file);
    let v: serde_json::Value = serde_json::from_str(&text).expect("the client's JSON");
    script.kill();
    drop(stalled);

    // Protocol: the subprotocol, serverInfo, the three channels as advertised.
    assert_eq!(v["subprotocol"], "foxglove.websocket.v1");
    assert_eq!(v["server_info"]["op"], "serverInfo");
    let channels = v["channels"].as_array().expect("channels");
    let want = [
        ("tf", "foxglove.FrameTransforms"),
        ("scene", "foxglove.SceneUpdate"),
        ("signals", "sim_core.Signals"),
    ];
    assert_eq!(channels.len(), want.len(), "{channels:?}");
    for (suffix, schema) in want {
        let topic = format!("{prefix}/{suffix}");
        let c = channels
            .iter()
            .find(|c| c["topic"] == topic.as_str())
            .unwrap_or_else(|| panic!("{topic} advertised: {channels:?}"));
        assert_eq!(c["schemaName"], schema);
        assert_eq!(c["encoding"], "json");
        assert_eq!(c["schemaEncoding"], "jsonschema");
        assert_eq!(c["schema_is_json"], true);
    }
    assert!(
        v["errors"].as_array().is_some_and(Vec::is_empty),
        "{}",
        v["errors"]
    );
    assert_eq!(v["bad_request_status"]["op"], "status");
    assert_eq!(v["bad_request_status"]["level"], 1);

    let frames = v["frames"].as_array().expect("frames");
    let of = |suffix: &str| -> Vec<&serde_json::Value> {
        let topic = format!("{prefix}/{suffix}");
        frames
            .iter()
            .filter(|f| f["topic"] == topic.as_str())
            .collect()
    };
    let (tf, signals, scene) = (of("tf"), of("signals"), of("scene"));

    // The rate: by the log times and by the client's clock.
    let t = |f: &serde_json::Value| f["log_time"].as_u64().expect("log_time");
    assert!(tf.len() >= 10, "{} tf frames", tf.len());
    let span = (t(tf[tf.len() - 1]) - t(tf[0])) as f64 * 1e-9;
    let by_log = (tf.len() - 1) as f64 / span;
    let wall = |f: &serde_json::Value| f["wall"].as_f64().expect("wall");
    let by_wall = (tf.len() - 1) as f64 / (wall(tf[tf.len() - 1]) - wall(tf[0]));
    println!(
        "{} tf, {} signals, {} scene frames; tf at {by_log:.1} Hz by log time, {by_wall:.1} Hz \
         by the client's clock (--rate {RATE})",
        tf.len(),
        signals.len(),
        scene.len()
    );
    for r in [by_log, by_wall] {
        assert!((r - RATE).abs() <= 0.3 * RATE, "{r:.1} Hz, --rate {RATE}");
    }

    // The scene: the bucket's entity locked to its frame.
    assert!(!scene.is_empty(), "the scene on subscribing");
    let entities = scene[0]["message"]["entities"]
        .as_array()
        .expect("entities");
    let bucket = entities
        .iter()
        .find(|e| e["id"] == "bucket")
        .expect("the bucket's entity");
    assert_eq!(bucket["frame_id"], "bucket");
    assert_eq!(bucket["frame_locked"], true);

    // Every body's transform against the state of the same step, received by this test.
    let model = sim_session::load_model(&workspace_root().join(MODEL), &[]).expect("model");
    let seq_at: HashMap<u64, u64> = signals
        .iter()
        .map(|f| (t(f), f["message"]["seq"].as_u64().expect("seq")))
        .collect();
    let (mut matched, mut worst) = (0usize, 0.0f64);
    // Per body: its first pose compared and how far it moved from it since.
    let mut first: HashMap<String, [f64; 7]> = HashMap::new();
    let mut moved: HashMap<String, f64> = HashMap::new();
    for f in &tf {
        let Some(seq) = seq_at.get(&t(f)) else {
            continue;
        };
        let Some((pos, quat)) = states.get(seq) else {
            continue;
        };
        matched += 1;
        let list = f["message"]["transforms"].as_array().expect("transforms");
        assert_eq!(list.len(), model.bodies.len() - 1);
        for tr in list {
            let name = tr["child_frame_id"].as_str().expect("child_frame_id");
            let i = model
                .bodies
                .iter()
                .position(|b| b.name == name)
                .unwrap_or_else(|| panic!("{name} is a body of the model"));
            assert_eq!(tr["parent_frame_id"], "world");
            let ns = tr["timestamp"]["sec"].as_u64().expect("sec") * 1_000_000_000
                + tr["timestamp"]["nsec"].as_u64().expect("nsec");
            assert_eq!(ns, t(f), "the transform's stamp is the log time");
            let x = |v: &serde_json::Value, k: &str| v[k].as_f64().expect("number");
            let got_p = ["x", "y", "z"].map(|k| x(&tr["translation"], k));
            let got_q = ["w", "x", "y", "z"].map(|k| x(&tr["rotation"], k));
            for k in 0..3 {
                worst = worst.max((got_p[k] - pos[i][k]).abs());
            }
            for k in 0..4 {
                worst = worst.max((got_q[k] - quat[i][k]).abs());
            }
            let pose = [
                got_p[0], got_p[1], got_p[2], got_q[0], got_q[1], got_q[2], got_q[3],
            ];
            let p0 = *first.entry(name.to_owned()).or_insert(pose);
            let d = (0..7).map(|k| (pose[k] - p0[k]).abs()).fold(0.0, f64::max);
            let m = moved.entry(name.to_owned()).or_insert(0.0);
            *m = m.max(d);
        }
    }
    println!(
        "{matched} of {} tf frames matched to a state received by the test; largest \
         difference {worst:e}",
        tf.len()
    );
    assert!(
        matched >= 10,
        "{matched} frames matched to the test's states"
    );
    assert!(
        worst <= 1e-9,
        "a transform differs from the state by {worst:e}"
    );
    // The machine moved meanwhile (the script's cycle), so the comparison is of a moving
    // machine: some body's pose changed by more than 1 mm or 1e-3 of its quaternion.
    let (body, most) = moved
        .iter()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .map(|(n, d)| (n.clone(), *d))
        .expect("bodies compared");
    println!("moved most over the frames compared: {body}, by {most:.3e} (m or quaternion)");
    assert!(most > 1e-3, "the machine did not move: {most:e}");

    // The stalled client did not hold up the client above (its rate is checked); the
    // bridge dropped its frames instead of queueing them.
    let status = bridge.terminate();
    let out = bridge.stdout();
    assert!(status.success(), "{}", bridge.stderr());
    assert!(out.contains("stopped by SIGTERM"), "{out}");
    let summary = out.lines().last().unwrap_or("");
    let dropped: u64 = summary
        .split(", ")
        .find_map(|w| w.trim().strip_suffix(" dropped for slow clients"))
        .and_then(|n| n.trim().parse().ok())
        .unwrap_or_else(|| panic!("the dropped count in {summary}"));
    println!("{summary}");
    for line in bridge.stderr().lines().filter(|l| l.contains("client")) {
        println!("bridge: {line}");
    }
    assert!(
        dropped > 0,
        "the stalled client's frames were queued, not dropped"
    );
    solver.terminate();
}
