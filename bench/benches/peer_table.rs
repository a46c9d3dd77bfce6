//! Prints the peer comparison: deburr's reach, the seed profile's reach, `k`'s JacobianIkSolver
//! and ik-geo's closed form on the same poses of the path (100 and 1000 points per edge), each
//! call timed on its own, with the worst pose error of each solver's answers by deburr's forward
//! kinematics. Run with `cargo bench -p deburr-bench --bench peer_table`.

use deburr_bench::{compare, format_table, PathCase};

fn main() {
    // `cargo bench` passes `--bench`; `cargo test --benches` passes nothing: run briefly then.
    let benching = std::env::args().any(|a| a == "--bench");
    println!("{}\n", machine());
    for (points_per_edge, passes) in [(100, 200), (1000, 20)] {
        let passes = if benching { passes } else { 1 };
        let case = match PathCase::new(points_per_edge) {
            Ok(case) => case,
            Err(e) => {
                eprintln!(
                    "peer_table: the path at {points_per_edge} points per edge did not plan: {e}"
                );
                std::process::exit(1);
            }
        };
        match compare(&case, passes) {
            Ok(lines) => println!("{}", format_table(&case, &lines)),
            Err(e) => {
                eprintln!("peer_table: {e}");
                std::process::exit(1);
            }
        }
    }
}

/// The CPU, the number of CPUs and the load average, which the figures depend on.
fn machine() -> String {
    let cpuinfo = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let model = cpuinfo
        .lines()
        .find_map(|l| l.strip_prefix("model name"))
        .map_or("unknown CPU", |v| v.trim_start_matches([' ', '\t', ':']));
    let cpus = std::thread::available_parallelism().map_or(0, |n| n.get());
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    let load: Vec<&str> = load.split_whitespace().take(3).collect();
    format!(
        "{model}, {cpus} CPUs, load average {} (other work on the machine slows every solver)",
        load.join(" ")
    )
}
