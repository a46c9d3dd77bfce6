//! Shared by the `load` and `ipc_latency` benchmark binaries (each includes this directory with
//! `#[path]`, so it is not part of the `deburr-bench` library): child processes that never
//! outlive the benchmark, the CPU load (stress-ng or a built-in busy loop), SIGINT/SIGTERM
//! handling, exact percentiles, the machine description, and `cyclictest`.
//!
//! Each binary uses only part of this module, hence the `dead_code` allowance.
#![allow(dead_code)]

pub mod children;
pub mod cyclictest;
pub mod interrupt;
pub mod machine;
pub mod readme;
pub mod stats;
pub mod stress;

/// Microseconds with one decimal from nanoseconds, for tables.
pub fn us(ns: u64) -> String {
    format!("{:.1}", ns as f64 / 1000.0)
}

/// Milliseconds with one decimal from nanoseconds, for tables.
pub fn ms(ns: u64) -> String {
    format!("{:.1}", ns as f64 / 1e6)
}

/// The command line that produced a table, as a user would type it.
pub fn command_line(bin: &str) -> String {
    let args: Vec<String> = std::env::args().skip(1).collect();
    format!(
        "cargo run --release -p deburr-bench --bin {bin} -- {}",
        args.join(" ")
    )
    .trim_end()
    .trim_end_matches(" --")
    .to_owned()
}

/// Online CPUs of this machine (not `available_parallelism`, which shrinks to the calling
/// thread's affinity mask once it is pinned).
pub fn online_cpus() -> usize {
    // SAFETY: sysconf has no preconditions.
    let n = unsafe { libc::sysconf(libc::_SC_NPROCESSORS_ONLN) };
    usize::try_from(n).unwrap_or(1).max(1)
}
