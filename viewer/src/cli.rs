//! The viewer's command line (`clap` derive). Every value is checked and every error names
//! the flag (exit status 2); nothing here panics on what a user types.

use clap::Parser;
use sim_ipc::cli::clap_args::{LogArgs, Meta, number_in, slot_variant};
use std::path::{Path, PathBuf};

/// Which camera the scene starts with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum CameraMode {
    /// Orbit around the machine (drag to turn, wheel to zoom).
    Orbit,
    /// From the operator's seat, looking ahead along the upper structure.
    Seat,
}

/// What the viewer is asked to do.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// Service prefix of the solver instance.
    pub prefix: String,
    /// The machine the solver runs (for the geometry and the variant groups).
    pub model: PathBuf,
    /// `(slot, variant)` choices the solver was started with.
    pub variants: Vec<(String, String)>,
    /// Render one frame off-screen into this PNG and exit.
    pub screenshot: Option<PathBuf>,
    /// Image or window size, pixels.
    pub size: (u32, u32),
    pub camera: CameraMode,
    /// Fixed orbit camera: eye and target, world frame, m.
    pub eye: Option<[f32; 3]>,
    pub target: Option<[f32; 3]>,
    /// Colour-coded bodies ([`crate::scene::pick_colour`]), no lighting, no panels: for
    /// tests that find a body's pixels.
    pub pick: bool,
    /// The site and the terrain only, lit as in the window, no machine and no panels: for
    /// tests that look at the bed.
    pub site_only: bool,
    /// How long `--screenshot` waits for a first state, s.
    pub wait_s: f64,
    /// How long `--screenshot` takes states before drawing (plots, real-time factor), s.
    pub history_s: f64,
    /// Choices to apply through the configurator once the solver answers (the same code
    /// path as its Apply button).
    pub select: Vec<(String, String)>,
    /// Exit after this many seconds (the window), printing the frame rate.
    pub seconds: Option<f64>,
    /// Swap buffers on the display's vertical blank (default on).
    pub vsync: bool,
    /// Frame-rate cap of the window (0: none); a display without vertical blank (Xvfb)
    /// would otherwise draw as fast as the CPU allows.
    pub max_fps: f64,
    /// Multisampling of the window (0, 2, 4, 8). Off by default: on a software renderer
    /// (Mesa llvmpipe, Xvfb) 4x costs a large part of the frame rate.
    pub msaa: u8,
    pub quiet: bool,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            prefix: sim_ipc::DEFAULT_PREFIX.to_owned(),
            model: sim_physics::load::default_model(),
            variants: Vec::new(),
            screenshot: None,
            size: (1280, 720),
            camera: CameraMode::Orbit,
            eye: None,
            target: None,
            pick: false,
            site_only: false,
            wait_s: 10.0,
            history_s: 0.5,
            select: Vec::new(),
            seconds: None,
            vsync: true,
            max_fps: 60.0,
            msaa: 0,
            quiet: false,
        }
    }
}

/// viewer - the simulator's visualization process
///
/// Subscribes to {prefix}/state and {prefix}/diagnostics of a running `sim solver` and shows
/// the machine, a HUD, live plots and the variant configurator (Apply reloads the solver
/// through {prefix}/control). Waits for a solver that is not running yet and follows
/// restarts.
#[derive(Debug, Parser)]
#[command(name = "viewer", version, args_conflicts_with_subcommands = true)]
pub struct Cli {
    #[command(subcommand)]
    pub meta: Option<Meta>,
    #[command(flatten)]
    pub log: LogArgs,
    /// Service prefix
    #[arg(short, long, value_name = "P", default_value = sim_ipc::DEFAULT_PREFIX, value_parser = prefix)]
    pub prefix: String,
    /// Machine folder the solver runs [default: models/excavator]
    #[arg(short, long, value_name = "PATH")]
    pub model: Option<PathBuf>,
    /// Variant the solver was started with, repeatable
    #[arg(long, value_name = "SLOT=NAME", value_parser = slot_variant)]
    pub variant: Vec<(String, String)>,
    /// Render one frame of the newest state off-screen into FILE (PNG), exit
    #[arg(long, value_name = "FILE")]
    pub screenshot: Option<PathBuf>,
    /// Window / image size in pixels
    #[arg(long, value_name = "WxH", default_value = "1280x720", value_parser = size)]
    pub size: (u32, u32),
    /// Starting camera (key C switches)
    #[arg(long, value_enum, default_value_t = CameraMode::Orbit)]
    pub camera: CameraMode,
    /// Orbit camera position, m (world frame)
    #[arg(long, value_name = "X,Y,Z", value_parser = triple, allow_hyphen_values = true)]
    pub eye: Option<[f32; 3]>,
    /// Orbit camera target, m
    #[arg(long, value_name = "X,Y,Z", value_parser = triple, allow_hyphen_values = true)]
    pub target: Option<[f32; 3]>,
    /// Colour-coded moving bodies, no lighting, site or panels (tests)
    #[arg(long)]
    pub pick: bool,
    /// The site and the soil bed only, no machine or panels (tests)
    #[arg(long)]
    pub site_only: bool,
    /// --screenshot: wait at most S s for a first state
    #[arg(long, allow_negative_numbers = true, value_name = "S", default_value_t = 10.0, value_parser = number_in(0.0, 3600.0))]
    pub wait: f64,
    /// --screenshot: take states for S s before drawing
    #[arg(long, allow_negative_numbers = true, value_name = "S", default_value_t = 0.5, value_parser = number_in(0.0, 3600.0))]
    pub history: f64,
    /// Apply this variant through the configurator at start, repeatable
    #[arg(long, value_name = "SLOT=NAME", value_parser = slot_variant)]
    pub select: Vec<(String, String)>,
    /// Close the window after S s and print the frame rate
    #[arg(short, long, allow_negative_numbers = true, value_name = "S", value_parser = number_in(0.0, 1e7))]
    pub seconds: Option<f64>,
    /// Do not wait for the display's vertical blank
    #[arg(long)]
    pub no_vsync: bool,
    /// Frame-rate cap, 0 = none
    #[arg(long, allow_negative_numbers = true, value_name = "F", default_value_t = 60.0, value_parser = number_in(0.0, 1000.0))]
    pub max_fps: f64,
    /// Window multisampling 0, 2, 4 or 8
    #[arg(long, value_name = "N", default_value = "0", value_parser = ["0", "2", "4", "8"])]
    pub msaa: String,
    /// No banner
    #[arg(short, long)]
    pub quiet: bool,
}

impl Cli {
    pub fn into_options(self) -> Options {
        Options {
            prefix: self.prefix,
            model: self.model.unwrap_or_else(sim_physics::load::default_model),
            variants: self.variant,
            screenshot: self.screenshot,
            size: self.size,
            camera: self.camera,
            eye: self.eye,
            target: self.target,
            pick: self.pick,
            site_only: self.site_only,
            wait_s: self.wait,
            history_s: self.history,
            select: self.select,
            seconds: self.seconds,
            vsync: !self.no_vsync,
            max_fps: self.max_fps,
            msaa: self.msaa.parse().unwrap_or(0),
            quiet: self.quiet,
        }
    }
}

fn prefix(p: &str) -> Result<String, String> {
    if p.trim().is_empty() {
        Err("empty".to_owned())
    } else {
        Ok(p.to_owned())
    }
}

fn triple(arg: &str) -> Result<[f32; 3], String> {
    let v: Vec<f32> = arg
        .split(',')
        .map(|x| x.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("'{arg}' is not X,Y,Z"))?;
    match v.as_slice() {
        [x, y, z] if v.iter().all(|c| c.is_finite()) => Ok([*x, *y, *z]),
        _ => Err(format!("'{arg}' is not three finite numbers X,Y,Z")),
    }
}

fn size(arg: &str) -> Result<(u32, u32), String> {
    let refuse = || format!("'{arg}' is not WIDTHxHEIGHT (16..=8192 each)");
    let (w, h) = arg.split_once(['x', 'X']).ok_or_else(refuse)?;
    let w: u32 = w.trim().parse().map_err(|_| refuse())?;
    let h: u32 = h.trim().parse().map_err(|_| refuse())?;
    if (16..=8192).contains(&w) && (16..=8192).contains(&h) {
        Ok((w, h))
    } else {
        Err(refuse())
    }
}

/// Checks `--variant` and `--select` choices against the model's slots: `Err` names the
/// unknown slot or variant and lists the valid ones. A model that does not load is left to
/// the viewer's own loading (it says why).
pub fn check_choices(model: &Path, choices: &[(String, String)]) -> Result<(), String> {
    if choices.is_empty() {
        return Ok(());
    }
    let Ok(spec) = sim_physics::load::Loader::new(model).load_spec() else {
        return Ok(());
    };
    for (slot, variant) in choices {
        let Some(d) = spec.slots.iter().find(|d| d.name == *slot) else {
            let known: Vec<&str> = spec.slots.iter().map(|d| d.name.as_str()).collect();
            return Err(format!(
                "{slot}={variant}: the model has no slot '{slot}'; slots: {}",
                known.join(", ")
            ));
        };
        if !d.variants.iter().any(|(n, _)| n == variant) {
            let known: Vec<&str> = d.variants.iter().map(|(n, _)| n.as_str()).collect();
            return Err(format!(
                "{slot}={variant}: slot '{slot}' has no variant '{variant}'; variants: {}",
                known.join(", ")
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<Options, clap::Error> {
        Cli::try_parse_from(std::iter::once("viewer").chain(s.split_whitespace()))
            .map(Cli::into_options)
    }

    #[test]
    fn every_flag_parses_and_bad_values_name_the_flag() {
        use clap::CommandFactory;
        Cli::command().debug_assert();
        let o = parse(
            "--prefix p1 --variant bucket=large --screenshot a.png --size=640x480 \
             --camera seat --eye 1,2,3 --target 0,0,1 --pick --wait 3 --select bucket=small \
             --seconds 5 --no-vsync -q",
        )
        .unwrap();
        assert_eq!(o.prefix, "p1");
        assert_eq!(o.variants, [("bucket".into(), "large".into())]);
        assert_eq!(o.size, (640, 480));
        assert_eq!(o.camera, CameraMode::Seat);
        assert_eq!(o.eye, Some([1.0, 2.0, 3.0]));
        assert!(o.pick && o.quiet && !o.vsync);
        assert_eq!(o.select, [("bucket".into(), "small".into())]);
        assert_eq!(parse("--eye -1,2,3").unwrap().eye, Some([-1.0, 2.0, 3.0]));
        assert_eq!(parse("-h").unwrap_err().exit_code(), 0);
        for (bad, needle) in [
            ("--size 10x10", "--size"),
            ("--size big", "--size"),
            ("--eye 1,2", "--eye"),
            ("--eye 1,2,nan", "--eye"),
            ("--camera top", "--camera"),
            ("--variant bucket", "--variant"),
            ("--select =x", "--select"),
            ("--wait -1", "--wait"),
            ("--msaa 3", "--msaa"),
            ("--prefix", "a value is required"),
            ("--bogus", "unexpected argument"),
            ("--scren x.png", "--screenshot"),
        ] {
            let e = parse(bad).unwrap_err();
            assert_eq!(e.exit_code(), 2, "{bad}: {e}");
            assert!(e.to_string().contains(needle), "{bad}: {e}");
        }
        let m = sim_physics::load::default_model();
        assert!(check_choices(&m, &[("bucket".into(), "large".into())]).is_ok());
        let e = check_choices(&m, &[("bucket".into(), "huge".into())]).unwrap_err();
        assert!(
            e.contains("no variant 'huge'") && e.contains("large"),
            "{e}"
        );
    }
}
