//! Tables for engine curves and maps, and the monotone cubic spline of the cylinder
//! friction coefficient. Built once at load time; evaluating allocates nothing.

/// Piecewise-linear `y(x)`, constant beyond the ends. `x` strictly increasing.
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
}

/// Index `i` of the interval `[x_i, x_{i+1}]` holding `t` (clamped to the ends) and the
/// fraction along it.
#[inline]
fn locate(x: &[f64], t: f64) -> (usize, f64) {
    let n = x.len();
    if n < 2 || t <= x[0] {
        return (0, 0.0);
    }
    if t >= x[n - 1] {
        return (n - 2, 1.0);
    }
    let i = x.partition_point(|&v| v <= t) - 1;
    (i, (t - x[i]) / (x[i + 1] - x[i]))
}

impl Curve {
    pub fn constant(y: f64) -> Curve {
        Curve {
            x: vec![0.0],
            y: vec![y],
        }
    }

    #[inline]
    pub fn at(&self, t: f64) -> f64 {
        if self.x.len() == 1 {
            return self.y[0];
        }
        let (i, f) = locate(&self.x, t);
        self.y[i] + f * (self.y[i + 1] - self.y[i])
    }
}

/// Bilinear `z(x, y)` on a grid, clamped at the edges; `z` row-major over `x` then `y`
/// (`z[i * ny + j]` at `x[i]`, `y[j]`).
#[derive(Debug, Clone, PartialEq)]
pub struct Map {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub z: Vec<f64>,
}

impl Map {
    #[inline]
    pub fn at(&self, x: f64, y: f64) -> f64 {
        let ny = self.y.len();
        let (i, fx, i1) = if self.x.len() < 2 {
            (0, 0.0, 0)
        } else {
            let (i, f) = locate(&self.x, x);
            (i, f, i + 1)
        };
        let (j, fy, j1) = if ny < 2 {
            (0, 0.0, 0)
        } else {
            let (j, f) = locate(&self.y, y);
            (j, f, j + 1)
        };
        let z = |a: usize, b: usize| self.z[a * ny + b];
        let lo = z(i, j) + fy * (z(i, j1) - z(i, j));
        let hi = z(i1, j) + fy * (z(i1, j1) - z(i1, j));
        lo + fx * (hi - lo)
    }
}

/// Monotone piecewise-cubic Hermite interpolation (Fritsch-Carlson): between knots the
/// curve never leaves the range of its two end values, so a falling-then-rising set of
/// knots gives a falling-then-rising curve with no overshoot below the minimum. Constant
/// beyond the ends.
#[derive(Debug, Clone, PartialEq)]
pub struct MonotoneSpline {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    /// Knot slopes.
    m: Vec<f64>,
}

impl MonotoneSpline {
    /// `x` strictly increasing, at least one knot.
    pub fn new(x: Vec<f64>, y: Vec<f64>) -> MonotoneSpline {
        let n = x.len();
        let mut m = vec![0.0; n];
        if n >= 2 {
            let d: Vec<f64> = (0..n - 1)
                .map(|i| (y[i + 1] - y[i]) / (x[i + 1] - x[i]))
                .collect();
            m[0] = d[0];
            m[n - 1] = d[n - 2];
            for i in 1..n - 1 {
                m[i] = if d[i - 1] * d[i] <= 0.0 {
                    0.0
                } else {
                    // Weighted harmonic mean (Fritsch-Butland), monotone by construction.
                    let (h0, h1) = (x[i] - x[i - 1], x[i + 1] - x[i]);
                    let (w0, w1) = (2.0 * h1 + h0, h1 + 2.0 * h0);
                    (w0 + w1) / (w0 / d[i - 1] + w1 / d[i])
                };
            }
            // End slopes of opposite sign to the first/last secant would overshoot.
            for (k, di) in [(0, d[0]), (n - 1, d[n - 2])] {
                if m[k] * di <= 0.0 {
                    m[k] = 0.0;
                } else if m[k].abs() > 3.0 * di.abs() {
                    m[k] = 3.0 * di;
                }
            }
        }
        MonotoneSpline { x, y, m }
    }

    #[inline]
    pub fn at(&self, t: f64) -> f64 {
        let n = self.x.len();
        if n == 1 {
            return self.y[0];
        }
        if t <= self.x[0] {
            return self.y[0];
        }
        if t >= self.x[n - 1] {
            return self.y[n - 1];
        }
        let (i, s) = locate(&self.x, t);
        let h = self.x[i + 1] - self.x[i];
        let (s2, s3) = (s * s, s * s * s);
        let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
        let h10 = s3 - 2.0 * s2 + s;
        let h01 = -2.0 * s3 + 3.0 * s2;
        let h11 = s3 - s2;
        h00 * self.y[i] + h10 * h * self.m[i] + h01 * self.y[i + 1] + h11 * h * self.m[i + 1]
    }
}

/// The cubic `STEP(x, x0, x1, h0, h1)` of harvester eq. (25) (the argument order the paper
/// prints): `h0` up to `x0`, `h1` from `x1`, and between them
/// `h0 + (h1 − h0) Δ² (3 − 2Δ)` with `Δ = (x − x0)/(x1 − x0)`, so value and slope are
/// continuous.
#[inline]
pub fn step(x: f64, x0: f64, x1: f64, h0: f64, h1: f64) -> f64 {
    if x <= x0 {
        h0
    } else if x >= x1 {
        h1
    } else {
        let d = (x - x0) / (x1 - x0);
        h0 + (h1 - h0) * d * d * (3.0 - 2.0 * d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn monotone_spline_does_not_overshoot_a_stribeck_valley() {
        let s = MonotoneSpline::new(
            vec![0.0, 0.02, 0.1, 0.5, 1.0],
            vec![1.0, 0.5, 0.2, 0.5, 1.0],
        );
        let mut last = f64::INFINITY;
        for k in 0..=1000 {
            let v = s.at(k as f64 * 1e-4);
            assert!(v <= last + 1e-15 && v >= 0.2 - 1e-15, "{k} {v}");
            last = v;
        }
        for k in 0..=9000 {
            let v = s.at(0.1 + k as f64 * 1e-4);
            assert!(v >= last - 1e-15 && v <= 1.0 + 1e-15, "{k} {v}");
            last = v;
        }
        for (x, y) in s.x.iter().zip(&s.y) {
            assert!((s.at(*x) - y).abs() < 1e-15);
        }
    }

    #[test]
    fn bilinear_map_is_exact_on_the_grid_and_linear_between() {
        let m = Map {
            x: vec![100.0, 200.0],
            y: vec![0.0, 10.0, 20.0],
            z: vec![1.0, 2.0, 3.0, 5.0, 6.0, 7.0],
        };
        assert_eq!(m.at(200.0, 10.0), 6.0);
        assert!((m.at(150.0, 15.0) - 4.5).abs() < 1e-12);
        assert_eq!(m.at(1e9, -5.0), 5.0);
    }

    #[test]
    fn cubic_step_is_continuous_with_flat_ends() {
        assert_eq!(step(-1.0, 0.0, 1.0, 2.0, 5.0), 2.0);
        assert_eq!(step(2.0, 0.0, 1.0, 2.0, 5.0), 5.0);
        assert!((step(0.5, 0.0, 1.0, 2.0, 5.0) - 3.5).abs() < 1e-12);
        let e = 1e-7;
        assert!((step(e, 0.0, 1.0, 0.0, 1.0)).abs() < 1e-12);
        assert!((step(1.0 - e, 0.0, 1.0, 0.0, 1.0) - 1.0).abs() < 1e-12);
    }
}
