//! What the viewer's tests add to sim-testkit's process harness (re-exported here): the
//! `viewer` binary of this package and the `sim` beside it, PNG reading and the camera
//! projection written out independently of three-d. The Xvfb display of a test, the child
//! processes and the client on the solver's services are sim-testkit's.

pub use sim_testkit::process::*;
use std::path::{Path, PathBuf};

/// The `viewer` binary of this package.
pub const VIEWER: &str = env!("CARGO_BIN_EXE_viewer");

/// The `sim` binary beside the viewer's (built once if this test run did not build it).
pub fn sim_binary() -> PathBuf {
    sim_beside(VIEWER)
}

/// `sim solver --prefix P ARGS...`, without a display.
pub fn spawn_solver(prefix: &str, args: &[&str]) -> Proc {
    let mut a = vec!["solver", "--prefix", prefix];
    a.extend_from_slice(args);
    Proc::spawn_on("solver", sim_binary(), &a, None)
}

/// `viewer --prefix P ARGS...` on `display`.
pub fn spawn_viewer(prefix: &str, args: &[&str], display: &str) -> Proc {
    let mut a = vec!["--prefix", prefix];
    a.extend_from_slice(args);
    Proc::spawn_on("viewer", VIEWER, &a, Some(display))
}

/// A decoded PNG as RGB rows, top row first.
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<u8>,
}

impl Image {
    pub fn read(path: &Path) -> Image {
        let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let decoder = png::Decoder::new(std::io::BufReader::new(file));
        let mut reader = decoder.read_info().expect("png header");
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).expect("png frame");
        assert_eq!(info.bit_depth, png::BitDepth::Eight);
        let channels = match info.color_type {
            png::ColorType::Rgb => 3,
            png::ColorType::Rgba => 4,
            other => panic!("unexpected PNG colour type {other:?}"),
        };
        let rgb = buf[..info.buffer_size()]
            .chunks_exact(channels)
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect();
        Image {
            width: info.width,
            height: info.height,
            rgb,
        }
    }

    pub fn pixel(&self, x: u32, y: u32) -> [u8; 3] {
        let i = 3 * (y * self.width + x) as usize;
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }

    /// Pixels within `tol` per channel of `c`: count and centroid (x right, y down).
    pub fn region(&self, c: [u8; 3], tol: u8) -> (usize, f64, f64) {
        let (mut n, mut sx, mut sy) = (0usize, 0.0, 0.0);
        for y in 0..self.height {
            for x in 0..self.width {
                let p = self.pixel(x, y);
                if p.iter().zip(c).all(|(a, b)| a.abs_diff(b) <= tol) {
                    n += 1;
                    sx += x as f64;
                    sy += y as f64;
                }
            }
        }
        if n == 0 {
            (0, f64::NAN, f64::NAN)
        } else {
            (n, sx / n as f64, sy / n as f64)
        }
    }

    /// Distinct colours (a blank or single-colour image has one or two).
    pub fn distinct_colours(&self) -> usize {
        let mut set = std::collections::HashSet::new();
        for p in self.rgb.chunks_exact(3) {
            set.insert([p[0], p[1], p[2]]);
        }
        set.len()
    }
}

/// Where a world point lands in a `w`×`h` image of a perspective camera at `eye` looking at
/// `target` with z up and a vertical field of view of `fov_y_deg` (OpenGL conventions:
/// right-handed look-at, symmetric frustum), in pixels from the top left. Written out here,
/// not taken from three-d, so the test checks the renderer rather than repeating it.
pub fn project(
    p: [f64; 3],
    eye: [f64; 3],
    target: [f64; 3],
    fov_y_deg: f64,
    w: u32,
    h: u32,
) -> Option<(f64, f64)> {
    use nalgebra::Vector3;
    let e = Vector3::from(eye);
    let f = (Vector3::from(target) - e).normalize();
    let r = f.cross(&Vector3::z()).normalize();
    let u = r.cross(&f);
    let d = Vector3::from(p) - e;
    let (x, y, z) = (d.dot(&r), d.dot(&u), d.dot(&f));
    if z <= 0.0 {
        return None;
    }
    let t = (fov_y_deg.to_radians() / 2.0).tan();
    let aspect = w as f64 / h as f64;
    let ndc_x = x / (z * t * aspect);
    let ndc_y = y / (z * t);
    Some((
        (ndc_x + 1.0) / 2.0 * w as f64,
        (1.0 - ndc_y) / 2.0 * h as f64,
    ))
}
