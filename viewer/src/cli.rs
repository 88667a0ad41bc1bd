//! The viewer's command line. Every value is checked and every error names the flag; nothing
//! here panics on what a user types.

use sim_ipc::cli::ArgError;
use std::path::PathBuf;

/// Which camera the scene starts with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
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

/// The usage text.
pub const HELP: &str = "\
viewer - the simulator's visualization process

Subscribes to {prefix}/state and {prefix}/diagnostics of a running `sim solver` and shows the
machine, a HUD, live plots and the variant configurator (Apply reloads the solver through
{prefix}/control). Waits for a solver that is not running yet and follows restarts.

USAGE:
    viewer [OPTIONS]

OPTIONS:
    --prefix P            service prefix (default: sim)
    --model PATH          machine folder the solver runs (default: models/excavator)
    --variant SLOT=NAME   variant the solver was started with, repeatable
    --screenshot FILE     render one frame of the newest state off-screen into FILE (PNG), exit
    --size WxH            window / image size in pixels (default: 1280x720)
    --camera orbit|seat   starting camera (default: orbit; key C switches)
    --eye X,Y,Z           orbit camera position, m (world frame)
    --target X,Y,Z        orbit camera target, m
    --pick                colour-coded moving bodies, no lighting, site or panels (tests)
    --site-only           the site and the soil bed only, no machine or panels (tests)
    --wait S              --screenshot: wait at most S s for a first state (default: 10)
    --history S           --screenshot: take states for S s before drawing (default: 0.5)
    --select SLOT=NAME    apply this variant through the configurator at start, repeatable
    --seconds S           close the window after S s and print the frame rate
    --no-vsync            do not wait for the display's vertical blank
    --max-fps F           frame-rate cap, 0 = none (default: 60)
    --msaa N              window multisampling 0, 2, 4 or 8 (default: 0)
    --quiet               no banner
";

/// A command line the viewer refuses (exit status 2).
#[derive(Debug, Clone, PartialEq)]
pub enum CliError {
    /// A flag without its value, or a number out of its range.
    Arg(ArgError),
    /// `--prefix ""`.
    EmptyPrefix,
    /// A value not of the form the flag takes (`expected`).
    BadValue {
        flag: String,
        value: String,
        expected: &'static str,
    },
    Unknown {
        arg: String,
    },
}

impl std::fmt::Display for CliError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CliError::Arg(e) => write!(f, "{e}"),
            CliError::EmptyPrefix => write!(f, "--prefix: empty"),
            CliError::BadValue {
                flag,
                value,
                expected,
            } => write!(f, "{flag}: '{value}' is not {expected}"),
            CliError::Unknown { arg } => write!(f, "unknown argument '{arg}' (see viewer --help)"),
        }
    }
}

impl std::error::Error for CliError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            CliError::Arg(e) => Some(e),
            _ => None,
        }
    }
}

impl From<ArgError> for CliError {
    fn from(e: ArgError) -> Self {
        CliError::Arg(e)
    }
}

fn bad(flag: &str, value: &str, expected: &'static str) -> CliError {
    CliError::BadValue {
        flag: flag.to_owned(),
        value: value.to_owned(),
        expected,
    }
}

/// The parsed command line, or the help text.
#[derive(Debug, Clone, PartialEq)]
pub enum Parsed {
    Run(Box<Options>),
    Help,
}

fn slot_variant(flag: &str, arg: &str) -> Result<(String, String), CliError> {
    match arg.split_once('=') {
        Some((s, v)) if !s.trim().is_empty() && !v.trim().is_empty() => {
            Ok((s.trim().to_owned(), v.trim().to_owned()))
        }
        _ => Err(bad(flag, arg, "SLOT=NAME")),
    }
}

fn triple(flag: &str, arg: &str) -> Result<[f32; 3], CliError> {
    let v: Vec<f32> = arg
        .split(',')
        .map(|x| x.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .map_err(|_| bad(flag, arg, "X,Y,Z"))?;
    match v.as_slice() {
        [x, y, z] if v.iter().all(|c| c.is_finite()) => Ok([*x, *y, *z]),
        _ => Err(bad(flag, arg, "three finite numbers X,Y,Z")),
    }
}

fn size(flag: &str, arg: &str) -> Result<(u32, u32), CliError> {
    let refuse = || bad(flag, arg, "WIDTHxHEIGHT (16..=8192 each)");
    let (w, h) = arg.split_once(['x', 'X']).ok_or_else(refuse)?;
    let w: u32 = w.trim().parse().map_err(|_| refuse())?;
    let h: u32 = h.trim().parse().map_err(|_| refuse())?;
    if (16..=8192).contains(&w) && (16..=8192).contains(&h) {
        Ok((w, h))
    } else {
        Err(refuse())
    }
}

fn number(flag: &str, arg: &str, lo: f64, hi: f64) -> Result<f64, CliError> {
    arg.trim()
        .parse::<f64>()
        .ok()
        .filter(|x| x.is_finite() && *x >= lo && *x <= hi)
        .ok_or_else(|| {
            CliError::Arg(ArgError::OutOfRange {
                flag: flag.to_owned(),
                value: arg.to_owned(),
                lo,
                hi,
            })
        })
}

/// Parses the arguments after the program name.
pub fn parse(args: &[String]) -> Result<Parsed, CliError> {
    let mut o = Options::default();
    let mut it = args.iter();
    while let Some(flag) = it.next() {
        let f = flag.as_str();
        let mut value = || {
            it.next()
                .cloned()
                .ok_or_else(|| CliError::Arg(ArgError::MissingValue { flag: f.to_owned() }))
        };
        match f {
            "-h" | "--help" => return Ok(Parsed::Help),
            "--prefix" => {
                let p = value()?;
                if p.trim().is_empty() {
                    return Err(CliError::EmptyPrefix);
                }
                o.prefix = p;
            }
            "--model" => o.model = PathBuf::from(value()?),
            "--variant" => o.variants.push(slot_variant(f, &value()?)?),
            "--screenshot" => o.screenshot = Some(PathBuf::from(value()?)),
            "--size" => o.size = size(f, &value()?)?,
            "--camera" => {
                o.camera = match value()?.as_str() {
                    "orbit" => CameraMode::Orbit,
                    "seat" => CameraMode::Seat,
                    other => return Err(bad(f, other, "orbit or seat")),
                }
            }
            "--eye" => o.eye = Some(triple(f, &value()?)?),
            "--target" => o.target = Some(triple(f, &value()?)?),
            "--pick" => o.pick = true,
            "--site-only" => o.site_only = true,
            "--wait" => o.wait_s = number(f, &value()?, 0.0, 3600.0)?,
            "--history" => o.history_s = number(f, &value()?, 0.0, 3600.0)?,
            "--select" => o.select.push(slot_variant(f, &value()?)?),
            "--seconds" => o.seconds = Some(number(f, &value()?, 0.0, 1e7)?),
            "--no-vsync" => o.vsync = false,
            "--max-fps" => o.max_fps = number(f, &value()?, 0.0, 1000.0)?,
            "--msaa" => {
                o.msaa = match value()?.as_str() {
                    "0" => 0,
                    "2" => 2,
                    "4" => 4,
                    "8" => 8,
                    other => return Err(bad(f, other, "0, 2, 4 or 8")),
                }
            }
            "--quiet" => o.quiet = true,
            other => {
                return Err(CliError::Unknown {
                    arg: other.to_owned(),
                });
            }
        }
    }
    Ok(Parsed::Run(Box::new(o)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(s: &str) -> Vec<String> {
        s.split_whitespace().map(String::from).collect()
    }

    #[test]
    fn every_flag_parses_and_bad_values_name_the_flag() {
        let Parsed::Run(o) = parse(&args(
            "--prefix p1 --variant bucket=large --screenshot a.png --size 640x480 \
             --camera seat --eye 1,2,3 --target 0,0,1 --pick --wait 3 --select bucket=small \
             --seconds 5 --no-vsync --quiet",
        ))
        .unwrap() else {
            panic!("help")
        };
        assert_eq!(o.prefix, "p1");
        assert_eq!(o.variants, [("bucket".into(), "large".into())]);
        assert_eq!(o.size, (640, 480));
        assert_eq!(o.camera, CameraMode::Seat);
        assert_eq!(o.eye, Some([1.0, 2.0, 3.0]));
        assert!(o.pick && o.quiet && !o.vsync);
        assert_eq!(o.select, [("bucket".into(), "small".into())]);
        assert_eq!(parse(&args("-h")).unwrap(), Parsed::Help);
        for (bad, needle) in [
            ("--size 10x10", "--size"),
            ("--size big", "--size"),
            ("--eye 1,2", "--eye"),
            ("--eye 1,2,nan", "--eye"),
            ("--camera top", "--camera"),
            ("--variant bucket", "--variant"),
            ("--select =x", "--select"),
            ("--wait -1", "--wait"),
            ("--prefix", "needs a value"),
            ("--bogus", "unknown argument"),
        ] {
            let e = parse(&args(bad)).unwrap_err().to_string();
            assert!(e.contains(needle), "{bad}: {e}");
        }
    }
}
