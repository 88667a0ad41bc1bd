//! A regular grid of terrain heights: the ground the tires roll on, the static terrain that
//! contact geometry is built from, and the soil bed that the bucket lowers.
//!
//! (grid, world point) => (height, normal)
//!
//! Samples sit on a regular grid in the world x-y plane, heights along world z (the model
//! files put gravity along -z). Sample `(i, j)` (i along x, j along y) is at
//! `origin + (i dx, j dy)` and is stored at `heights[j * nx + i]`. Between samples the surface
//! is bilinear; outside the grid it is the nearest edge value continued flat.

use nalgebra::Vector3;
use std::fmt;

/// What is wrong with a grid description.
#[derive(Debug, Clone, PartialEq)]
pub enum HeightGridError {
    /// Fewer than 2 samples along an axis.
    TooFewSamples { nx: usize, ny: usize },
    /// `heights` does not hold `nx * ny` numbers.
    WrongSampleCount {
        nx: usize,
        ny: usize,
        expected: usize,
        found: usize,
    },
    /// A spacing that is not finite and positive.
    BadSpacing { dx: f64, dy: f64 },
    /// A height that is NaN or infinite, at this sample.
    NonFiniteHeight { index: usize },
}

impl fmt::Display for HeightGridError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            HeightGridError::TooFewSamples { nx, ny } => write!(
                f,
                "a heightfield needs at least 2 samples along each axis, found {nx} x {ny}"
            ),
            HeightGridError::WrongSampleCount {
                nx,
                ny,
                expected,
                found,
            } => write!(
                f,
                "a {nx} x {ny} heightfield needs {expected} heights, found {found}"
            ),
            HeightGridError::BadSpacing { dx, dy } => write!(
                f,
                "heightfield spacing must be finite and > 0, found dx = {dx}, dy = {dy}"
            ),
            HeightGridError::NonFiniteHeight { index } => {
                write!(
                    f,
                    "heightfield height number {index} is not a finite number"
                )
            }
        }
    }
}

impl std::error::Error for HeightGridError {}

/// A regular height grid in world coordinates.
#[derive(Debug, Clone, PartialEq)]
pub struct HeightGrid {
    pub nx: usize,
    pub ny: usize,
    pub dx: f64,
    pub dy: f64,
    /// World x, y of sample (0, 0).
    pub origin: [f64; 2],
    /// Row-major by y: `heights[j * nx + i]`, world z.
    pub heights: Vec<f64>,
}

impl HeightGrid {
    /// Checks the sample count, spacing and values.
    pub fn new(
        nx: usize,
        ny: usize,
        dx: f64,
        dy: f64,
        origin: [f64; 2],
        heights: Vec<f64>,
    ) -> Result<HeightGrid, HeightGridError> {
        if nx < 2 || ny < 2 {
            return Err(HeightGridError::TooFewSamples { nx, ny });
        }
        let expected = nx.saturating_mul(ny);
        if heights.len() != expected {
            return Err(HeightGridError::WrongSampleCount {
                nx,
                ny,
                expected,
                found: heights.len(),
            });
        }
        if !(dx.is_finite() && dy.is_finite() && dx > 0.0 && dy > 0.0) {
            return Err(HeightGridError::BadSpacing { dx, dy });
        }
        if let Some(index) = heights.iter().position(|h| !h.is_finite()) {
            return Err(HeightGridError::NonFiniteHeight { index });
        }
        Ok(HeightGrid {
            nx,
            ny,
            dx,
            dy,
            origin,
            heights,
        })
    }

    /// A flat grid at height `z` covering `[x0, x0 + (nx-1) dx] x [y0, y0 + (ny-1) dy]`.
    pub fn flat(
        nx: usize,
        ny: usize,
        dx: f64,
        dy: f64,
        origin: [f64; 2],
        z: f64,
    ) -> Result<HeightGrid, HeightGridError> {
        HeightGrid::new(nx, ny, dx, dy, origin, vec![z; nx.saturating_mul(ny)])
    }

    /// Extent along x and y, m.
    pub fn size(&self) -> [f64; 2] {
        [
            (self.nx - 1) as f64 * self.dx,
            (self.ny - 1) as f64 * self.dy,
        ]
    }

    /// World x, y of sample `(i, j)`.
    #[inline]
    pub fn sample_xy(&self, i: usize, j: usize) -> [f64; 2] {
        [
            self.origin[0] + i as f64 * self.dx,
            self.origin[1] + j as f64 * self.dy,
        ]
    }

    #[inline]
    pub fn at(&self, i: usize, j: usize) -> f64 {
        self.heights[j * self.nx + i]
    }

    /// Cell and fractions of a world point, clamped to the grid.
    #[inline]
    fn locate(&self, x: f64, y: f64) -> (usize, usize, f64, f64) {
        let u = ((x - self.origin[0]) / self.dx).clamp(0.0, (self.nx - 1) as f64);
        let v = ((y - self.origin[1]) / self.dy).clamp(0.0, (self.ny - 1) as f64);
        let i = (u as usize).min(self.nx - 2);
        let j = (v as usize).min(self.ny - 2);
        (i, j, u - i as f64, v - j as f64)
    }

    /// Whether world `(x, y)` lies over the grid.
    #[inline]
    pub fn contains(&self, x: f64, y: f64) -> bool {
        let [sx, sy] = self.size();
        let (u, v) = (x - self.origin[0], y - self.origin[1]);
        (0.0..=sx).contains(&u) && (0.0..=sy).contains(&v)
    }

    /// Bilinear height at world `(x, y)`.
    #[inline]
    pub fn height_at(&self, x: f64, y: f64) -> f64 {
        let (i, j, fu, fv) = self.locate(x, y);
        let (h00, h10) = (self.at(i, j), self.at(i + 1, j));
        let (h01, h11) = (self.at(i, j + 1), self.at(i + 1, j + 1));
        (1.0 - fv) * ((1.0 - fu) * h00 + fu * h10) + fv * ((1.0 - fu) * h01 + fu * h11)
    }

    /// Height and upward unit normal of the bilinear surface at world `(x, y)`.
    #[inline]
    pub fn height_normal_at(&self, x: f64, y: f64) -> (f64, Vector3<f64>) {
        let (i, j, fu, fv) = self.locate(x, y);
        let (h00, h10) = (self.at(i, j), self.at(i + 1, j));
        let (h01, h11) = (self.at(i, j + 1), self.at(i + 1, j + 1));
        let h = (1.0 - fv) * ((1.0 - fu) * h00 + fu * h10) + fv * ((1.0 - fu) * h01 + fu * h11);
        let dhdx = ((1.0 - fv) * (h10 - h00) + fv * (h11 - h01)) / self.dx;
        let dhdy = ((1.0 - fu) * (h01 - h00) + fu * (h11 - h10)) / self.dy;
        let n = Vector3::new(-dhdx, -dhdy, 1.0);
        (h, n / n.norm())
    }

    /// Volume between the surface and the plane `z = base`, counting each sample as a
    /// `dx x dy` column (the convention the soil bed uses for removed volume).
    pub fn column_volume(&self, base: f64) -> f64 {
        self.heights.iter().map(|h| h - base).sum::<f64>() * self.dx * self.dy
    }

    /// Lowest and highest sample.
    pub fn height_range(&self) -> (f64, f64) {
        self.heights
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &h| {
                (lo.min(h), hi.max(h))
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrong_sample_count_is_rejected_with_both_counts() {
        let e = HeightGrid::new(3, 4, 0.5, 0.5, [0.0, 0.0], vec![0.0; 11]).unwrap_err();
        assert_eq!(
            e,
            HeightGridError::WrongSampleCount {
                nx: 3,
                ny: 4,
                expected: 12,
                found: 11
            }
        );
        assert!(e.to_string().contains("needs 12 heights, found 11"), "{e}");
        assert!(HeightGrid::new(1, 4, 0.5, 0.5, [0.0, 0.0], vec![0.0; 4]).is_err());
        assert!(HeightGrid::new(2, 2, 0.0, 0.5, [0.0, 0.0], vec![0.0; 4]).is_err());
        assert!(
            HeightGrid::new(2, 2, 1.0, 0.5, [0.0, 0.0], vec![0.0, f64::NAN, 0.0, 0.0]).is_err()
        );
    }

    #[test]
    fn bilinear_height_and_normal_of_a_plane_are_exact() {
        // z = 0.1 x - 0.2 y + 1
        let (nx, ny) = (5, 4);
        let mut h = Vec::new();
        for j in 0..ny {
            for i in 0..nx {
                h.push(0.1 * (i as f64 * 0.5) - 0.2 * (j as f64 * 0.25 - 1.0) + 1.0);
            }
        }
        let g = HeightGrid::new(nx, ny, 0.5, 0.25, [0.0, -1.0], h).unwrap();
        let (z, n) = g.height_normal_at(1.3, -0.6);
        assert!((z - (0.13 + 0.12 + 1.0)).abs() < 1e-12);
        let e = Vector3::new(-0.1, 0.2, 1.0).normalize();
        assert!((n - e).norm() < 1e-12);
    }
}
