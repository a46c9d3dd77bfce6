//! `deburr-bench`: shared set-up for the benchmarks (poses along the deburring path).
