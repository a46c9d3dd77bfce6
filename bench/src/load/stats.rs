//! Exact percentiles of a sample of nanosecond values (sorted, nearest rank).

/// Summary of a sample, ns.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Summary {
    /// Number of values.
    pub count: u64,
    /// Smallest value.
    pub min: u64,
    /// Arithmetic mean.
    pub mean: f64,
    /// Median.
    pub p50: u64,
    /// 99th percentile.
    pub p99: u64,
    /// 99.9th percentile.
    pub p999: u64,
    /// Largest value.
    pub max: u64,
}

/// Sorts `values` and summarises them; all zero for an empty sample.
pub fn summarize(values: &mut [u64]) -> Summary {
    if values.is_empty() {
        return Summary::default();
    }
    values.sort_unstable();
    let n = values.len();
    let rank = |q: f64| values[((q * n as f64).ceil() as usize).clamp(1, n) - 1];
    Summary {
        count: n as u64,
        min: values[0],
        mean: values.iter().map(|&v| v as f64).sum::<f64>() / n as f64,
        p50: rank(0.50),
        p99: rank(0.99),
        p999: rank(0.999),
        max: values[n - 1],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_rank() {
        let mut v: Vec<u64> = (1..=1000).rev().collect();
        let s = summarize(&mut v);
        assert_eq!(
            (s.count, s.min, s.p50, s.p99, s.p999, s.max),
            (1000, 1, 500, 990, 999, 1000)
        );
        assert_eq!(summarize(&mut []), Summary::default());
    }
}
