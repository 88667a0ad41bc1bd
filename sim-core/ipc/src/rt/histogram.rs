//! A fixed-bin latency histogram in nanoseconds.
//!
//! Bins are log-linear (the HdrHistogram layout with 16 sub-bins per power of two):
//! - values `0..16` ns each have their own 1 ns bin (bins 0..16);
//! - above, every octave `[2^k, 2^(k+1))`, `k >= 4`, is split into 16 equal bins, so a bin
//!   is at most 1/16 = 6.25 % of its lower edge wide;
//! - the last bin (447) starts at `31 << 26` ns = 2.08 s and also takes everything above
//!   (the exact maximum is kept separately).
//!
//! In closed form, for a value `v` with `msb = floor(log2 v)`:
//! `index = v` if `v < 16`, else `shift = msb - 4`, `index = 16 * shift + (v >> shift)`,
//! capped at 447. Bin `i >= 16` has lower edge `(16 + i % 16) << (i / 16 - 1)` ns.
//! `docs/ipc-layout.md` repeats this for non-Rust decoders.

use iceoryx2::prelude::ZeroCopySend;
use std::fmt;

/// log2 of the number of sub-bins per octave.
pub const HIST_SUB_BITS: u32 = 4;
const SUB: usize = 1 << HIST_SUB_BITS;
/// Values at or above `2^HIST_TOP_BITS` ns fall into the last bin.
const HIST_TOP_BITS: u32 = 31;
/// Number of bins: 16 linear + 27 octaves of 16.
pub const HIST_BINS: usize = SUB + (HIST_TOP_BITS - HIST_SUB_BITS) as usize * SUB;

/// The bin a value (ns) falls into.
#[inline]
pub const fn bin_index(ns: u64) -> usize {
    if ns < SUB as u64 {
        return ns as usize;
    }
    let msb = 63 - ns.leading_zeros();
    let shift = msb - HIST_SUB_BITS;
    let idx = SUB * shift as usize + (ns >> shift) as usize;
    if idx >= HIST_BINS { HIST_BINS - 1 } else { idx }
}

/// Smallest value (ns) of bin `i`.
pub const fn bin_lower_ns(i: usize) -> u64 {
    if i < SUB {
        return i as u64;
    }
    let shift = i / SUB - 1;
    ((SUB + i % SUB) as u64) << shift
}

/// One past the largest value (ns) of bin `i`; `u64::MAX` for the last (open) bin.
pub const fn bin_upper_ns(i: usize) -> u64 {
    if i + 1 >= HIST_BINS {
        u64::MAX
    } else {
        bin_lower_ns(i + 1)
    }
}

/// Counts of latencies (ns) in [`HIST_BINS`] fixed bins plus exact count, sum, min and max.
///
/// `#[repr(C)]` so it travels unchanged inside [`crate::DiagnosticsMsg`]. All zero is
/// the empty histogram (`min_ns` and `max_ns` are 0 while `count == 0`).
#[derive(Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
#[type_name("sim_core.LatencyHistogram.v1")]
pub struct LatencyHistogram {
    /// Number of recorded values.
    pub count: u64,
    /// Sum of recorded values, ns (wraps after 584 years of samples).
    pub sum_ns: u64,
    /// Smallest recorded value, ns; 0 when empty.
    pub min_ns: u64,
    /// Largest recorded value, ns; 0 when empty.
    pub max_ns: u64,
    /// Per-bin counts, bins as in the module docs.
    pub bins: [u64; HIST_BINS],
}

/// The usual figures of a [`LatencyHistogram`], ns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct HistogramSummary {
    pub count: u64,
    pub mean: u64,
    pub p50: u64,
    pub p99: u64,
    pub p999: u64,
    pub max: u64,
}

impl Default for LatencyHistogram {
    fn default() -> Self {
        Self::new()
    }
}

impl LatencyHistogram {
    /// An empty histogram.
    pub const fn new() -> Self {
        LatencyHistogram {
            count: 0,
            sum_ns: 0,
            min_ns: 0,
            max_ns: 0,
            bins: [0; HIST_BINS],
        }
    }

    /// Adds one value (ns). No allocation, no branch on the data beyond the bin choice.
    #[inline]
    pub fn record(&mut self, ns: u64) {
        let first = self.count == 0;
        self.bins[bin_index(ns)] += 1;
        self.count += 1;
        self.sum_ns = self.sum_ns.wrapping_add(ns);
        if first || ns < self.min_ns {
            self.min_ns = ns;
        }
        if first || ns > self.max_ns {
            self.max_ns = ns;
        }
    }

    /// Empties the histogram.
    pub fn reset(&mut self) {
        *self = Self::new();
    }

    /// Adds every value of `other`.
    pub fn merge(&mut self, other: &LatencyHistogram) {
        if other.count == 0 {
            return;
        }
        if self.count == 0 {
            *self = *other;
            return;
        }
        for (a, b) in self.bins.iter_mut().zip(other.bins.iter()) {
            *a += b;
        }
        self.count += other.count;
        self.sum_ns = self.sum_ns.wrapping_add(other.sum_ns);
        self.min_ns = self.min_ns.min(other.min_ns);
        self.max_ns = self.max_ns.max(other.max_ns);
    }

    /// Smallest recorded value, `None` when empty.
    pub fn min(&self) -> Option<u64> {
        (self.count > 0).then_some(self.min_ns)
    }

    /// Largest recorded value, `None` when empty.
    pub fn max(&self) -> Option<u64> {
        (self.count > 0).then_some(self.max_ns)
    }

    /// Mean, rounded down; `None` when empty.
    pub fn mean(&self) -> Option<u64> {
        (self.count > 0).then(|| self.sum_ns / self.count)
    }

    /// The value at quantile `q` (0..=1, e.g. 0.99), `None` when empty.
    ///
    /// The answer is the largest value of the bin holding the `ceil(q * count)`-th smallest
    /// sample, clamped to the exact min and max: never below the true quantile and less than
    /// 6.25 % above it. `q = 1` returns the exact maximum.
    pub fn quantile(&self, q: f64) -> Option<u64> {
        if self.count == 0 {
            return None;
        }
        let q = if q.is_nan() { 1.0 } else { q.clamp(0.0, 1.0) };
        let rank = ((q * self.count as f64).ceil() as u64).clamp(1, self.count);
        if rank == self.count {
            return Some(self.max_ns);
        }
        let mut seen = 0u64;
        for (i, &c) in self.bins.iter().enumerate() {
            seen += c;
            if seen >= rank {
                let top = bin_upper_ns(i).saturating_sub(1);
                return Some(top.clamp(self.min_ns, self.max_ns));
            }
        }
        Some(self.max_ns)
    }

    /// p50.
    pub fn p50(&self) -> Option<u64> {
        self.quantile(0.5)
    }

    /// p99.
    pub fn p99(&self) -> Option<u64> {
        self.quantile(0.99)
    }

    /// p99.9.
    pub fn p999(&self) -> Option<u64> {
        self.quantile(0.999)
    }

    /// Count, mean, p50, p99, p99.9 and max (all zero when empty).
    pub fn summary(&self) -> HistogramSummary {
        HistogramSummary {
            count: self.count,
            mean: self.mean().unwrap_or(0),
            p50: self.p50().unwrap_or(0),
            p99: self.p99().unwrap_or(0),
            p999: self.p999().unwrap_or(0),
            max: self.max().unwrap_or(0),
        }
    }
}

impl fmt::Debug for LatencyHistogram {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = self.summary();
        f.debug_struct("LatencyHistogram")
            .field("count", &s.count)
            .field("min_ns", &self.min())
            .field("p50_ns", &s.p50)
            .field("p99_ns", &s.p99)
            .field("p999_ns", &s.p999)
            .field("max_ns", &s.max)
            .finish_non_exhaustive()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bins_tile_the_range_without_gaps() {
        assert_eq!(HIST_BINS, 448);
        assert_eq!(bin_lower_ns(0), 0);
        for i in 0..HIST_BINS - 1 {
            let (lo, up) = (bin_lower_ns(i), bin_upper_ns(i));
            assert!(up > lo, "bin {i}");
            assert_eq!(bin_index(lo), i, "lower edge of bin {i}");
            assert_eq!(bin_index(up - 1), i, "top of bin {i}");
            assert_eq!(bin_index(up), i + 1, "upper edge of bin {i}");
            if lo >= 16 {
                // At most 1/16 of the lower edge wide.
                assert!((up - lo) * 16 <= lo, "bin {i} [{lo}, {up}) too wide");
            }
        }
        assert_eq!(bin_index(u64::MAX), HIST_BINS - 1);
        assert_eq!(bin_lower_ns(HIST_BINS - 1), 31 << 26);
    }

    #[test]
    fn empty_histogram_has_no_quantiles() {
        let h = LatencyHistogram::new();
        assert_eq!(h.p50(), None);
        assert_eq!(h.max(), None);
        assert_eq!(h.summary(), HistogramSummary::default());
    }

    #[test]
    fn quantiles_of_a_uniform_ramp() {
        // 1..=10_000 µs in ns: the true p50 is 5000 µs, p99 9900 µs, p99.9 9990 µs.
        let mut h = LatencyHistogram::new();
        for us in 1..=10_000u64 {
            h.record(us * 1000);
        }
        assert_eq!(h.count, 10_000);
        assert_eq!(h.min(), Some(1000));
        assert_eq!(h.max(), Some(10_000_000));
        assert_eq!(h.mean(), Some(5_000_500));
        for (q, truth) in [(0.5, 5_000_000u64), (0.99, 9_900_000), (0.999, 9_990_000)] {
            let got = h.quantile(q).unwrap();
            assert!(got >= truth, "q {q}: {got} < {truth}");
            assert!(
                got * 16 < truth * 17,
                "q {q}: {got} more than 6.25 % above {truth}"
            );
        }
        assert_eq!(h.quantile(1.0), Some(10_000_000));
        assert_eq!(h.quantile(0.0), h.quantile(1e-9));
    }

    #[test]
    fn a_rare_tail_shows_in_p999_not_in_p99() {
        let mut h = LatencyHistogram::new();
        // 0.2 % of the samples are 400 times slower.
        for _ in 0..9_980 {
            h.record(50_000);
        }
        for _ in 0..20 {
            h.record(20_000_000);
        }
        let p99 = h.p99().unwrap();
        assert!((50_000..53_125).contains(&p99), "{p99}");
        assert_eq!(h.p999().unwrap(), 20_000_000);
        assert_eq!(h.max(), Some(20_000_000));
    }

    #[test]
    fn single_value_quantiles_are_exact() {
        let mut h = LatencyHistogram::new();
        h.record(123_456);
        for q in [0.0, 0.5, 0.99, 1.0] {
            assert_eq!(h.quantile(q), Some(123_456));
        }
    }

    #[test]
    fn huge_values_are_kept_in_the_last_bin_and_the_max() {
        let mut h = LatencyHistogram::new();
        h.record(u64::MAX / 2);
        assert_eq!(h.bins[HIST_BINS - 1], 1);
        assert_eq!(h.max(), Some(u64::MAX / 2));
    }

    #[test]
    fn merge_equals_recording_both() {
        let (mut a, mut b, mut both) = (
            LatencyHistogram::new(),
            LatencyHistogram::new(),
            LatencyHistogram::new(),
        );
        for v in [5u64, 900, 70_000, 3_000_000] {
            a.record(v);
            both.record(v);
        }
        for v in [1u64, 80_000, 1 << 40] {
            b.record(v);
            both.record(v);
        }
        let mut empty = LatencyHistogram::new();
        empty.merge(&a);
        assert_eq!(empty, a);
        a.merge(&LatencyHistogram::new());
        a.merge(&b);
        assert_eq!(a, both);
        a.reset();
        assert_eq!(a, LatencyHistogram::new());
    }
}
