//! Latency histograms (HdrHistogram), their percentile summary and their percentile
//! distribution (the shape a JSON report carries for `deburr plot latency`).

use hdrhistogram::Histogram;
use serde::{Deserialize, Serialize};

/// Percentiles of one latency histogram, in nanoseconds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct LatencySummary {
    /// Number of recorded values.
    pub count: u64,
    /// Median.
    pub p50: u64,
    /// 90th percentile.
    pub p90: u64,
    /// 99th percentile.
    pub p99: u64,
    /// 99.9th percentile.
    pub p999: u64,
    /// Largest value.
    pub max: u64,
}

/// One point of a percentile distribution: `(quantile, value_ns)`, the quantile a fraction in
/// `0..=1` (0.999 is the 99.9th percentile), the value the highest latency at or below it; in
/// JSON a pair `[0.999, 4771839]`.
pub type QuantileValue = (f64, u64);

/// Ticks per halving of `1 - quantile` in [`Latencies::distribution`] (HdrHistogram's default
/// percentile output uses 5).
pub const DISTRIBUTION_TICKS_PER_HALF: u32 = 5;

/// A histogram as a JSON report carries it: the summary's fields (`count`, `p50`, `p90`, `p99`,
/// `p999`, `max`) and, for plots, the percentile distribution `[[quantile, value_ns], ...]`
/// (quantiles rising from 0 to 1, the last point `[1.0, max]`; empty when nothing was recorded).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct HistogramReport {
    /// The percentile summary, flattened into the same JSON object.
    #[serde(flatten)]
    pub summary: LatencySummary,
    /// The percentile distribution; absent in older reports (plots then use the summary).
    #[serde(default)]
    pub distribution: Vec<QuantileValue>,
}

/// A histogram of nanosecond latencies from 1 ns to 100 s at three significant digits.
pub struct Latencies {
    histogram: Histogram<u64>,
}

impl Default for Latencies {
    fn default() -> Self {
        Latencies::new()
    }
}

impl From<Histogram<u64>> for Latencies {
    /// Latencies recorded elsewhere (e.g. by the controller's feedback thread), in ns.
    fn from(histogram: Histogram<u64>) -> Self {
        Latencies { histogram }
    }
}

impl Latencies {
    /// An empty histogram.
    pub fn new() -> Self {
        Latencies {
            histogram: Histogram::new_with_bounds(1, 100_000_000_000, 3)
                .expect("static histogram bounds are valid"),
        }
    }

    /// Records one value, saturating at the histogram's top.
    pub fn record(&mut self, ns: u64) {
        self.histogram.saturating_record(ns.max(1));
    }

    /// The underlying histogram (for .hgrm output and plots).
    pub fn histogram(&self) -> &Histogram<u64> {
        &self.histogram
    }

    /// The percentile summary.
    pub fn summary(&self) -> LatencySummary {
        let h = &self.histogram;
        if h.is_empty() {
            return LatencySummary::default();
        }
        LatencySummary {
            count: h.len(),
            p50: h.value_at_quantile(0.5),
            p90: h.value_at_quantile(0.9),
            p99: h.value_at_quantile(0.99),
            p999: h.value_at_quantile(0.999),
            max: h.max(),
        }
    }

    /// The percentile distribution in the HdrHistogram convention: quantile ticks that halve
    /// the distance to 1 every `DISTRIBUTION_TICKS_PER_HALF` ticks, each with the highest
    /// value at or below it, up to the data's resolution `1 - 1/count`, then `(1.0, max)`.
    pub fn distribution(&self) -> Vec<QuantileValue> {
        let h = &self.histogram;
        if h.is_empty() {
            return Vec::new();
        }
        let resolution = 1.0 - 1.0 / h.len() as f64;
        let mut points: Vec<QuantileValue> = Vec::new();
        for v in h.iter_quantiles(DISTRIBUTION_TICKS_PER_HALF) {
            let q = v.quantile_iterated_to();
            if q >= 1.0 {
                break;
            }
            if q <= resolution || points.is_empty() {
                points.push((q, v.value_iterated_to()));
            }
        }
        points.push((1.0, h.max()));
        points
    }

    /// The summary and the distribution, as a JSON report carries them.
    pub fn report(&self) -> HistogramReport {
        HistogramReport {
            summary: self.summary(),
            distribution: self.distribution(),
        }
    }
}
