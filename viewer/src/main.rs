//! `viewer`: the visualization process (see the crate doc of [`viewer`]).

use clap::{CommandFactory, Parser};
use sim_ipc::cli::clap_args::{run_meta, usage_error};
use std::process::ExitCode;
use viewer::cli::{Cli, check_choices};

fn main() -> ExitCode {
    let cli = Cli::parse();
    cli.log.init(Cli::command());
    if let Some(m) = &cli.meta {
        return match run_meta(Cli::command(), m) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("viewer: {e}");
                ExitCode::FAILURE
            }
        };
    }
    let opts = cli.into_options();
    for choices in [&opts.variants, &opts.select] {
        if let Err(e) = check_choices(&opts.model, choices) {
            usage_error(Cli::command(), e);
        }
    }
    let result = match opts.screenshot.clone() {
        Some(path) => viewer::app::screenshot(opts, &path).map(|shot| {
            let mut line = format!("viewer: screenshot {}", path.display());
            match (shot.seq, shot.sim_time) {
                (Some(seq), Some(t)) => line += &format!(" of state seq {seq} at t={t:.3} s"),
                _ => line += " of the waiting screen (no state arrived)",
            }
            if let Some(c) = shot.bucket_centre {
                line += &format!(" bucket_centre {:.4} {:.4} {:.4}", c[0], c[1], c[2]);
            }
            println!("{line}");
            let mut t = format!(
                "viewer: terrain {}; mesh {}",
                shot.terrain,
                if shot.terrain_drawn {
                    "drawn"
                } else {
                    "not drawn"
                }
            );
            if let Some((generation, changed, digest)) = shot.terrain_bed {
                t += &format!(
                    "; generation {generation}, {changed} cells changed, digest {digest:016x}"
                );
            }
            println!("{t}");
            for p in &shot.plots {
                let r = |r: three_d::egui::Rect| {
                    format!(
                        "{:.0},{:.0},{:.0},{:.0}",
                        r.min.x, r.min.y, r.max.x, r.max.y
                    )
                };
                println!(
                    "viewer: plot '{}' frame {} legend {} lines {}",
                    p.title,
                    r(p.plot),
                    r(p.legend),
                    p.names.join(" | ")
                );
            }
            let hud: Vec<String> = shot.hud.iter().map(|(l, v)| format!("{l}: {v}")).collect();
            println!("viewer: hud {}", hud.join(" | "));
            if let Some(t) = shot.run_ended {
                println!("viewer: run ended at t={t:.3} s; its last frame drawn");
            }
        }),
        None => {
            if !opts.quiet {
                // A log line on stderr, not stdout: the launcher's status line owns stdout.
                tracing::info!(
                    "viewer: showing '{}' ({}); drag to orbit, wheel to zoom, C for the seat view",
                    opts.prefix,
                    opts.model.display()
                );
            }
            viewer::app::run_window(opts)
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("viewer: {e}");
            ExitCode::FAILURE
        }
    }
}
