//! `plan_time`: the whole plan of the default job (the full task, smooth timing, 4 turns)
//! timed `--runs` times in a row, with the quietest run, the 10th percentile and the median of
//! each size. On a shared host a stall only ever makes a run slower, so the quietest of a few
//! hundred is the figure two builds can be compared by when run in turns (criterion's mean of
//! the same plan moves by 10 % between two runs of one build there).
//!
//! ```text
//! cargo run --release -p deburr-bench --bin plan_time -- [--runs 300] [--points-per-edge 100,1000]
//! ```

use clap::Parser;
use deburr::job::Planner;
use deburr::kinematics::RobotModel;
use std::hint::black_box;
use std::process::ExitCode;
use std::time::Instant;

/// The command line.
#[derive(Parser)]
#[command(about = "Time the default job's whole plan, quietest run first")]
struct Args {
    /// Plans timed per size.
    #[arg(long, default_value_t = 300, value_parser = clap::value_parser!(u32).range(1..=100_000))]
    runs: u32,
    /// Rows per edge of each size planned (4 turns of 4 edges each).
    #[arg(long, value_delimiter = ',', default_values_t = [100, 1000],
          value_parser = clap::value_parser!(u32).range(2..=100_000))]
    points_per_edge: Vec<u32>,
}

fn main() -> ExitCode {
    let args = Args::parse();
    let model = RobotModel::m16ib();
    println!("| rows | runs | quietest | p10 | median | a row, quietest |");
    println!("|---:|---:|---:|---:|---:|---:|");
    for &points_per_edge in &args.points_per_edge {
        let job = deburr_bench::job(points_per_edge, 4);
        let rows = job.path.rows();
        let mut ns = Vec::with_capacity(args.runs as usize);
        for _ in 0..args.runs {
            let started = Instant::now();
            let good = Planner::new(&model, black_box(job))
                .filter(|r| r.is_good())
                .count() as u64;
            ns.push(started.elapsed().as_nanos() as u64);
            if good != rows {
                eprintln!(
                    "plan_time: {good} of {rows} rows converged at {points_per_edge} per edge"
                );
                return ExitCode::FAILURE;
            }
        }
        let timings = deburr_bench::Timings::from_unsorted(ns);
        let ms = |q: f64| timings.quantile(q) as f64 * 1e-6;
        println!(
            "| {rows} | {} | {:.3} ms | {:.3} ms | {:.3} ms | {:.0} ns |",
            args.runs,
            ms(0.0),
            ms(0.1),
            ms(0.5),
            timings.quantile(0.0) as f64 / rows as f64
        );
    }
    ExitCode::SUCCESS
}
