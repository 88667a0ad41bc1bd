//! The console's web server: a std `TcpListener`, one thread a connection. `GET /` and its
//! script and style (compiled into the binary from `web/`: the page needs no internet),
//! `GET /report.md` (the session report), `GET /api/snapshot` (the page's JSON, for
//! scripts), and `GET /ws`, the WebSocket (tungstenite) on which the page receives a
//! snapshot every 100 ms and sends its requests (one JSON object each).

use crate::station::{Cmd, Shared};
use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::sync::mpsc::Sender;
use std::time::Duration;
use tungstenite::Message;

const INDEX: &str = include_str!("../web/index.html");
const SCRIPT: &str = include_str!("../web/app.js");
const STYLE: &str = include_str!("../web/style.css");

/// Longest request head read, bytes.
const MAX_HEAD: usize = 16 * 1024;

/// Serves connections until the listener fails.
pub fn serve(listener: TcpListener, shared: Shared, tx: Sender<Cmd>) {
    for stream in listener.incoming() {
        let stream = match stream {
            Ok(s) => s,
            Err(e) => {
                tracing::warn!("accept: {e}");
                continue;
            }
        };
        let (shared, tx) = (shared.clone(), tx.clone());
        let spawned = std::thread::Builder::new()
            .name("http".into())
            .spawn(move || {
                if let Err(e) = connection(stream, &shared, &tx) {
                    tracing::debug!("connection: {e}");
                }
            });
        if let Err(e) = spawned {
            tracing::warn!("cannot start a connection thread: {e}");
        }
    }
}

/// The request line's path, read with `peek` so that a WebSocket upgrade is left whole for
/// tungstenite's handshake.
fn peek_path(stream: &TcpStream) -> std::io::Result<Option<String>> {
    let mut buf = vec![0u8; MAX_HEAD];
    stream.set_read_timeout(Some(Duration::from_secs(10)))?;
    for _ in 0..200 {
        let n = stream.peek(&mut buf)?;
        if n == 0 {
            return Ok(None);
        }
        let head = &buf[..n];
        if head.windows(4).any(|w| w == b"\r\n\r\n") || n == MAX_HEAD {
            let text = String::from_utf8_lossy(head);
            let line = text.lines().next().unwrap_or("");
            let mut parts = line.split_whitespace();
            return Ok(match (parts.next(), parts.next()) {
                (Some(_method), Some(path)) => Some(path.to_owned()),
                _ => None,
            });
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    Ok(None)
}

fn connection(mut stream: TcpStream, shared: &Shared, tx: &Sender<Cmd>) -> std::io::Result<()> {
    let Some(path) = peek_path(&stream)? else {
        return Ok(());
    };
    let path = path.split('?').next().unwrap_or("").to_owned();
    if path == "/ws" {
        return websocket(stream, shared, tx);
    }
    // Consume the head (a GET has no body we read).
    let mut buf = vec![0u8; MAX_HEAD];
    let mut head = Vec::new();
    while !head.windows(4).any(|w| w == b"\r\n\r\n") && head.len() < MAX_HEAD {
        let n = stream.read(&mut buf)?;
        if n == 0 {
            break;
        }
        head.extend_from_slice(&buf[..n]);
    }
    let (status, kind, body, extra): (&str, &str, Vec<u8>, &str) = match path.as_str() {
        "/" | "/index.html" => ("200 OK", "text/html; charset=utf-8", INDEX.into(), ""),
        "/app.js" => (
            "200 OK",
            "text/javascript; charset=utf-8",
            SCRIPT.into(),
            "",
        ),
        "/style.css" => ("200 OK", "text/css; charset=utf-8", STYLE.into(), ""),
        "/report.md" => (
            "200 OK",
            "text/markdown; charset=utf-8",
            shared.report().into_bytes(),
            "Content-Disposition: attachment; filename=\"session-report.md\"\r\n",
        ),
        "/api/snapshot" => (
            "200 OK",
            "application/json",
            shared.snapshot().into_bytes(),
            "",
        ),
        _ => (
            "404 Not Found",
            "text/plain; charset=utf-8",
            b"not found\n".to_vec(),
            "",
        ),
    };
    let head = format!(
        "HTTP/1.1 {status}\r\nContent-Type: {kind}\r\nContent-Length: {}\r\nCache-Control: no-store\r\n{extra}Connection: close\r\n\r\n",
        body.len()
    );
    stream.write_all(head.as_bytes())?;
    stream.write_all(&body)?;
    stream.flush()
}

/// The page's WebSocket: a snapshot every 100 ms out, requests in.
fn websocket(stream: TcpStream, shared: &Shared, tx: &Sender<Cmd>) -> std::io::Result<()> {
    let mut ws = match tungstenite::accept(stream) {
        Ok(ws) => ws,
        Err(e) => return Err(std::io::Error::other(format!("handshake: {e}"))),
    };
    ws.get_ref()
        .set_read_timeout(Some(Duration::from_millis(100)))?;
    let mut sent = u64::MAX;
    loop {
        match ws.read() {
            Ok(Message::Text(t)) => match Cmd::parse(t.as_str()) {
                Ok(cmd) => {
                    if tx.send(cmd).is_err() {
                        return Ok(());
                    }
                }
                Err(e) => shared.note(format!("request refused: {e}")),
            },
            Ok(Message::Close(_)) => return Ok(()),
            Ok(_) => {}
            Err(tungstenite::Error::Io(e))
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) => {}
            Err(tungstenite::Error::ConnectionClosed | tungstenite::Error::AlreadyClosed) => {
                return Ok(());
            }
            Err(e) => return Err(std::io::Error::other(e.to_string())),
        }
        let (version, snap) = shared.snapshot_versioned();
        if version != sent {
            sent = version;
            if let Err(e) = ws.send(Message::text(snap)) {
                return match e {
                    tungstenite::Error::ConnectionClosed | tungstenite::Error::AlreadyClosed => {
                        Ok(())
                    }
                    e => Err(std::io::Error::other(e.to_string())),
                };
            }
        }
    }
}
