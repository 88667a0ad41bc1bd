//! `instructor`: the instructor console (issue 21 item 4). One process serves a web page on a
//! configured address (loopback by default), talks to the page over a WebSocket and to the
//! solver over iceoryx2 (`--prefix`): it subscribes the state (and the commands, for the
//! trainee's levers), sends control requests (load, variants, reset, pause, resume, faults)
//! and runs a scenario's scheduled events and scoring rules on the live state stream
//! (`sim_session::scenario`, `sim_session::scoring`). docs/instructor.md, "Console".

mod http;
mod station;

use clap::Parser;
use sim_ipc::cli::clap_args::LogArgs;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::ExitCode;

/// The instructor console: a web page over the solver's iceoryx2 services.
#[derive(Debug, Parser)]
#[command(name = "instructor", version)]
struct Cli {
    /// Address of the web page (HTTP and its WebSocket). Loopback by default: anyone who
    /// reaches the address can drive the simulator (no authentication); give another
    /// interface (e.g. 0.0.0.0:8080) only on a network you trust
    #[arg(short, long, value_name = "ADDR", default_value = "127.0.0.1:8080")]
    listen: SocketAddr,
    /// Service prefix of the solver instance
    #[arg(short, long, value_name = "P", default_value = "sim")]
    prefix: String,
    /// Folder of the scenario files the page offers (every *.xml in it)
    #[arg(long, value_name = "DIR", default_value = "models/scenarios")]
    scenarios: PathBuf,
    /// Load this scenario (a file name in --scenarios) into the solver at start
    #[arg(long, value_name = "FILE")]
    load: Option<String>,
    /// How long to wait for the solver's answer to a control request, s
    #[arg(long, value_name = "S", default_value_t = 20.0)]
    timeout: f64,
    #[command(flatten)]
    log: LogArgs,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    cli.log
        .init(<Cli as clap::CommandFactory>::command().name("instructor"));
    let listener = match std::net::TcpListener::bind(cli.listen) {
        Ok(l) => l,
        Err(e) => {
            eprintln!("instructor: cannot listen on {}: {e}", cli.listen);
            return ExitCode::FAILURE;
        }
    };
    let addr = listener.local_addr().unwrap_or(cli.listen);
    let shared = station::Shared::new();
    let (tx, rx) = std::sync::mpsc::channel();
    let config = station::Config {
        prefix: cli.prefix.clone(),
        scenarios: cli.scenarios.clone(),
        timeout: std::time::Duration::from_secs_f64(cli.timeout.clamp(0.1, 600.0)),
    };
    if let Some(f) = cli.load {
        let _ = tx.send(station::Cmd::Load(f));
    }
    let st = shared.clone();
    let station = std::thread::Builder::new()
        .name("station".into())
        .spawn(move || station::run(config, st, rx));
    let station = match station {
        Ok(h) => h,
        Err(e) => {
            eprintln!("instructor: cannot start the station thread: {e}");
            return ExitCode::FAILURE;
        }
    };
    if !addr.ip().is_loopback() {
        tracing::warn!(
            "listening on {addr}, not loopback: whoever reaches it can start scenarios and inject faults"
        );
    }
    // The line the tests and the docs' command wait for.
    println!(
        "instructor: console at http://{addr}/ (solver prefix '{}')",
        cli.prefix
    );
    http::serve(listener, shared.clone(), tx);
    let _ = station.join();
    ExitCode::SUCCESS
}
