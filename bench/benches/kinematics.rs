//! Criterion benchmarks of the kinematic core.
fn main() {}
