//! The instructor console in a real browser (issue 21 item 4): a solver, the `instructor`
//! process and headless Chromium (Debian's `chromium`), the page driven through the Chrome
//! DevTools Protocol (a small client over tungstenite): load and start the excavator
//! scenario, press "hose burst boom", see the boom piston pressure fall and the burst in
//! the event log, read the live score and compare it with the instructor's report and with
//! the penalty the test's own timing gives; a screenshot of the console is saved in the
//! test's output folder and checked. Without Chromium the test prints why it skips, and
//! fails under CI=true (`.ci/run` installs it).

//!
//! A test binary of the `instructor` package, so that `cargo test --workspace` builds the
//! `instructor` binary with everything else (`CARGO_BIN_EXE_instructor`); the `sim` binary
//! is found beside it (`sim_beside`).

use serde_json::{Value, json};
use sim_testkit::process::{Client, PATIENCE, Proc, prefix, sim_beside, workspace_root};
use std::io::{Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use tungstenite::{Message, WebSocket, stream::MaybeTlsStream};

/// Chromium's binary: `CHROMIUM`, else the Debian names on PATH.
fn chromium() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var_os("PATH")?;
    for dir in std::env::split_paths(&path) {
        for name in ["chromium", "chromium-browser", "google-chrome"] {
            let p = dir.join(name);
            if p.is_file() {
                return Some(p);
            }
        }
    }
    None
}

/// A GET of `path` on `addr`: the body (its `Content-Length`, or to the end: Chromium's
/// DevTools server keeps the connection open).
fn http_get(addr: &str, path: &str) -> String {
    let mut s = TcpStream::connect(addr).unwrap_or_else(|e| panic!("connect {addr}: {e}"));
    s.set_read_timeout(Some(Duration::from_secs(30))).ok();
    write!(
        s,
        "GET {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n"
    )
    .expect("send");
    let mut r = Vec::new();
    let mut buf = [0u8; 8192];
    loop {
        let n = s.read(&mut buf).expect("read response");
        r.extend_from_slice(&buf[..n]);
        let text = String::from_utf8_lossy(&r);
        if let Some((head, body)) = text.split_once("\r\n\r\n") {
            let len = head.lines().find_map(|l| {
                let (k, v) = l.split_once(':')?;
                k.eq_ignore_ascii_case("content-length")
                    .then(|| v.trim().parse::<usize>().ok())?
            });
            if n == 0 || len.is_some_and(|len| body.len() >= len) {
                return body.to_owned();
            }
        }
        assert!(n > 0, "no HTTP response from {addr}{path}: {text}");
    }
}

/// A DevTools client on one page target.
struct Cdp {
    ws: WebSocket<MaybeTlsStream<TcpStream>>,
    next: u64,
}

impl Cdp {
    fn call(&mut self, method: &str, params: Value) -> Value {
        self.next += 1;
        let id = self.next;
        let msg = json!({"id": id, "method": method, "params": params}).to_string();
        self.ws.send(Message::text(msg)).expect("send to chromium");
        let end = Instant::now() + PATIENCE;
        loop {
            assert!(Instant::now() < end, "no answer to {method}");
            let m = self.ws.read().expect("read from chromium");
            let Message::Text(t) = m else { continue };
            let v: Value = serde_json::from_str(t.as_str()).expect("chromium's JSON");
            if v["id"].as_u64() == Some(id) {
                assert!(v.get("error").is_none(), "{method}: {v}");
                return v["result"].clone();
            }
        }
    }

    /// The value of a JavaScript expression in the page (promises awaited).
    fn eval(&mut self, expr: &str) -> Value {
        let r = self.call(
            "Runtime.evaluate",
            json!({"expression": expr, "returnByValue": true, "awaitPromise": true}),
        );
        assert!(r.get("exceptionDetails").is_none(), "{expr}: {r}");
        r["result"]["value"].clone()
    }

    /// Evaluates `expr` every 50 ms until it is true (an exception counts as false).
    fn wait(&mut self, what: &str, expr: &str, mut tick: impl FnMut()) {
        let end = Instant::now() + PATIENCE;
        // False while the page is still loading (an element not there yet).
        let guarded =
            format!("(() => {{ try {{ return ({expr}); }} catch (e) {{ return false; }} }})()");
        while self.eval(&guarded) != Value::Bool(true) {
            assert!(
                Instant::now() < end,
                "the page never showed {what} ({expr})"
            );
            tick();
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    fn number(&mut self, id: &str) -> f64 {
        let v = self.eval(&format!("document.getElementById('{id}').dataset.value"));
        v.as_str()
            .and_then(|s| s.parse().ok())
            .unwrap_or_else(|| panic!("#{id} shows no number: {v}"))
    }
}

/// Standard base64 (the screenshot's PNG).
fn base64_decode(s: &str) -> Vec<u8> {
    let val = |c: u8| match c {
        b'A'..=b'Z' => Some(c - b'A'),
        b'a'..=b'z' => Some(c - b'a' + 26),
        b'0'..=b'9' => Some(c - b'0' + 52),
        b'+' => Some(62),
        b'/' => Some(63),
        _ => None,
    };
    let (mut out, mut acc, mut bits) = (Vec::new(), 0u32, 0);
    for v in s.bytes().filter_map(val) {
        acc = (acc << 6) | v as u32;
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
        }
    }
    out
}

/// Distinct colours of a PNG and its size.
fn png_colours(path: &Path) -> (u32, u32, usize) {
    let file = std::fs::File::open(path).expect("open screenshot");
    let decoder = png::Decoder::new(std::io::BufReader::new(file));
    let mut reader = decoder.read_info().expect("screenshot is a PNG");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("PNG frame");
    let px = match info.color_type {
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        other => panic!("screenshot colour type {other:?}"),
    };
    let mut colours: Vec<[u8; 3]> = buf[..info.buffer_size()]
        .chunks(px)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    colours.sort_unstable();
    colours.dedup();
    (info.width, info.height, colours.len())
}

/// The score in a session report (`| **score** | **96.02** of 100 |`).
fn report_score(report: &str) -> f64 {
    report
        .lines()
        .find(|l| l.starts_with("| **score** |"))
        .and_then(|l| l.split("**").nth(3))
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("no score in the report:\n{report}"))
}

#[test]
fn the_console_in_chromium_runs_the_scenario_bursts_the_boom_hose_and_scores_the_reaction() {
    let Some(browser) = chromium() else {
        assert!(
            std::env::var("CI").as_deref() != Ok("true"),
            "CI=true and no chromium: .ci/run installs the Debian package"
        );
        eprintln!("skipped: no chromium on PATH (apt-get install chromium)");
        return;
    };
    let instructor = PathBuf::from(env!("CARGO_BIN_EXE_instructor"));
    let sim = sim_beside(&instructor);
    let prefix = prefix("console");
    let mut client = Client::new(&prefix);
    let mut solver = Proc::solver(&sim, &prefix, &[]);
    let mut console = Proc::spawn(
        "instructor",
        &instructor,
        &["--prefix", &prefix, "--listen", "127.0.0.1:0"],
    );
    console.wait_stdout("console at http://");
    let addr = console
        .stdout()
        .split("http://")
        .nth(1)
        .and_then(|s| s.split('/').next())
        .expect("the console's address")
        .to_owned();

    let out = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("console");
    std::fs::create_dir_all(&out).expect("output folder");
    let profile = out.join(format!("chromium-profile-{}", std::process::id()));
    let url = format!("http://{addr}/");
    let mut chrome = Proc::spawn_with(
        "chromium",
        &browser,
        &[
            "--headless=new",
            "--no-sandbox",
            "--disable-gpu",
            "--no-first-run",
            "--remote-debugging-port=0",
            "--remote-allow-origins=*",
            &format!("--user-data-dir={}", profile.display()),
            "--window-size=1400,1250",
            &url,
        ],
        |cmd| {
            // Its own process group: the browser and its helpers are ended together.
            std::os::unix::process::CommandExt::process_group(cmd, 0);
        },
    );
    // "DevTools listening on ws://127.0.0.1:PORT/devtools/browser/ID" on its stderr.
    let end = Instant::now() + PATIENCE;
    let port = loop {
        let err = chrome.stderr();
        if let Some(rest) = err.split("DevTools listening on ws://").nth(1) {
            let hostport = rest.split('/').next().unwrap_or("");
            break hostport.to_owned();
        }
        assert!(
            Instant::now() < end,
            "chromium printed no DevTools address:\n{err}"
        );
        chrome.assert_running();
        std::thread::sleep(Duration::from_millis(100));
    };
    let target = loop {
        let list: Value = serde_json::from_str(&http_get(&port, "/json/list")).unwrap_or_default();
        let page = list.as_array().and_then(|a| {
            a.iter()
                .find(|t| {
                    t["type"] == "page" && t["url"].as_str().is_some_and(|u| u.starts_with(&url))
                })
                .and_then(|t| t["webSocketDebuggerUrl"].as_str().map(str::to_owned))
        });
        if let Some(p) = page {
            break p;
        }
        assert!(Instant::now() < end, "no page target in chromium: {list}");
        std::thread::sleep(Duration::from_millis(100));
    };
    let (ws, _) = tungstenite::connect(&target).expect("connect to the page's DevTools");
    let mut page = Cdp { ws, next: 0 };

    let mut alive = || {
        solver.assert_running();
        console.assert_running();
    };
    page.wait(
        "the solver connected",
        "document.getElementById('conn').className === 'ok'",
        &mut alive,
    );
    page.eval(
        "document.getElementById('scenario').value = 'excavator_trench_burst.xml';\
         document.getElementById('load').click(); true",
    );
    page.wait(
        "the scenario loaded",
        "document.body.dataset.phase === 'loaded'",
        &mut alive,
    );
    page.eval("document.getElementById('start').click(); true");
    page.wait(
        "the scenario running 1.5 s",
        "document.body.dataset.phase === 'running' && \
         Number(document.getElementById('session_time').dataset.value) > 1.5",
        &mut alive,
    );
    let held = page.number("p_boom");
    assert!(
        held > 2e6,
        "the boom piston holds the boom's weight: {held} Pa shown"
    );

    // The trainee (this test) holds the slew lever at 0.06 (off the 5 % neutral band; a
    // step whose third difference, at most 3 × 0.06 / 0.05³ = 1440 1/s³, stays below the
    // scenario's jerk limit of 2000) while the instructor bursts the boom hose, and
    // returns it to neutral 2 s after the burst.
    let lever = [(0usize, 0.06)];
    client.send_until("lever on", &lever, 0.5, &mut alive, |_| true);
    page.eval(
        "[...document.querySelectorAll('button[data-fault]')]\
         .find(b => b.dataset.fault === 'hose burst boom').click(); true",
    );
    let burst = 1u32 << (sim_ipc::MalfunctionKind::HoseBurst as u32);
    let s_fault = client.send_until("the burst in force", &lever, 0.5, &mut alive, |s| {
        s.malfunctions & burst != 0
    });
    client.send_until("2 s after the burst", &lever, 0.5, &mut alive, |s| {
        s.sim_time >= s_fault.sim_time + 2.0
    });
    // The time the solver took the neutral command (the first state naming its seq).
    let seq = client.send(&[], 0.5);
    let s_taken = client.send_until("neutral taken", &[], 0.5, &mut alive, |s| {
        s.last_command_seq >= seq
    });
    client.send_until("neutral 1 s", &[], 0.5, &mut alive, |s| {
        s.sim_time >= s_taken.sim_time + 1.0
    });
    page.wait(
        "the boom pressure fallen",
        "Number(document.getElementById('p_boom').dataset.value) < 0.5e6",
        &mut alive,
    );
    let fallen = page.number("p_boom");
    let log = page.eval("document.getElementById('log').innerText");
    let log = log.as_str().unwrap_or("").to_owned();
    assert!(
        log.contains("injected hose_burst on boom_piston"),
        "the burst is in the page's event log:\n{log}"
    );
    assert!(
        log.contains("penalty 'time to neutral after a fault'"),
        "the slow reaction is in the page's event log:\n{log}"
    );
    let malf = page.eval("document.getElementById('malfunctions').textContent");
    assert_eq!(malf, json!("hose_burst"));

    // Pause (the score stops), then the page's score, the report it downloads and the
    // process's snapshot agree; the reaction took r ≈ 2 s, from the first state with the
    // burst in force to the first one of a step that took the neutral command, in the
    // solver's time: (r − 1 s) · 4 points off 100 (the scenario's rule), to a few steps.
    page.eval("document.getElementById('pause').click(); true");
    page.wait(
        "paused",
        "document.body.dataset.phase === 'paused'",
        &mut alive,
    );
    std::thread::sleep(Duration::from_millis(300));
    let score = page.number("score");
    let report = page.eval("fetch(document.getElementById('report').href).then(r => r.text())");
    let report = report.as_str().expect("the report's text").to_owned();
    let snapshot: Value =
        serde_json::from_str(&http_get(&addr, "/api/snapshot")).expect("the snapshot's JSON");
    let r = s_taken.sim_time - s_fault.sim_time;
    let expected = 100.0 - (r - 1.0) * 4.0;
    // A state the console's subscriber lost (its queue holds 16; a loaded machine stalls
    // it) is scored with the next one's levers and malfunctions: each such step may move
    // the reaction by one step, 4 points/s · 1 ms.
    let missed = snapshot["scenario"]["missed_steps"]
        .as_u64()
        .expect("missed_steps");
    let tolerance = 0.02 + 4.0 * 1e-3 * missed as f64;
    println!(
        "console: boom piston {:.2} MPa -> {:.3} MPa after the burst; reaction {r:.3} s; \
         score on the page {score:.3}, expected {expected:.3}, report {:.2}; {missed} states \
         not seen by the console",
        held / 1e6,
        fallen / 1e6,
        report_score(&report)
    );
    assert_eq!(snapshot["score"].as_f64(), Some(score), "page and process");
    assert_eq!(
        report_score(&report),
        (score * 100.0).round() / 100.0,
        "the report's score is the page's:\n{report}"
    );
    assert!(
        report.contains("injected hose_burst on boom_piston"),
        "{report}"
    );
    assert!(
        (score - expected).abs() <= tolerance,
        "score {score}, expected {expected} for a {r} s reaction ({missed} states lost)"
    );
    assert!(score < 100.0, "the slow reaction cost points: {score}");

    // The screenshot: the whole page as Chromium renders it.
    let shot = page.call("Page.captureScreenshot", json!({"format": "png"}));
    let png = base64_decode(shot["data"].as_str().expect("screenshot data"));
    let file = out.join("console.png");
    std::fs::write(&file, &png).expect("write the screenshot");
    let (w, h, colours) = png_colours(&file);
    println!(
        "console: screenshot {} ({w}x{h}, {} bytes, {colours} colours)",
        file.display(),
        png.len()
    );
    assert!(w >= 800 && h >= 600, "screenshot {w}x{h}");
    assert!(
        png.len() > 20_000,
        "a console screenshot of {} bytes",
        png.len()
    );
    assert!(colours > 50, "the screenshot has {colours} colours");
    if let Ok(dest) = std::env::var("CONSOLE_SCREENSHOT") {
        std::fs::copy(&file, workspace_root().join(dest)).expect("copy the screenshot");
    }
    drop(page);
    // SAFETY: a signal to the process group this test started (chromium's own).
    unsafe { libc::kill(-chrome.pid(), libc::SIGKILL) };
    chrome.kill();
    let _ = std::fs::remove_dir_all(&profile);
}
