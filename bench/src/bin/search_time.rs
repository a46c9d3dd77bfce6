//! `search_time`: the branch and spin search (issue 22) timed alone and uncached, beside the
//! whole plan it configures (search, ramp analysis and rows, as `deburr plan` runs them once a
//! process), for both models and both tasks, with the search's share of the plan.
//!
//! ```text
//! cargo run --release -p deburr-bench --bin search_time -- [--runs 20]
//! ```

use clap::Parser;
use deburr::job::{search, JobSpec, Planner};
use deburr::kinematics::{Joints, RobotModel, TaskMode};
use std::hint::black_box;
use std::process::ExitCode;
use std::time::Instant;

/// The command line.
#[derive(Parser)]
#[command(about = "Time the branch search alone and the plan it configures, quietest run first")]
struct Args {
    /// Runs of each measurement.
    #[arg(long, default_value_t = 20, value_parser = clap::value_parser!(u32).range(1..=10_000))]
    runs: u32,
}

/// The quietest and the median of `runs` timings of `f`, ms.
fn timed(runs: u32, mut f: impl FnMut() -> bool) -> Option<(f64, f64)> {
    let mut ms = Vec::with_capacity(runs as usize);
    for _ in 0..runs {
        let started = Instant::now();
        if !f() {
            return None;
        }
        ms.push(started.elapsed().as_secs_f64() * 1e3);
    }
    ms.sort_by(f64::total_cmp);
    Some((ms[0], ms[ms.len() / 2]))
}

fn main() -> ExitCode {
    let args = Args::parse();
    let seed = RobotModel::m16ib();
    let real = RobotModel::from_toml_str(
        include_str!("../../../deploy/robots/m16ib20.toml"),
        "deploy/robots/m16ib20.toml",
    )
    .expect("the shipped model parses");
    let cases: [(&RobotModel, TaskMode, [f64; 3], u32); 5] = [
        (&seed, TaskMode::Full, [0.0, 1.0, 0.3], 4),
        (&seed, TaskMode::FreeSpin, [0.0, 1.0, 0.3], 4),
        (&real, TaskMode::Full, [0.0, 1.0, 0.3], 4),
        (&real, TaskMode::FreeSpin, [0.0, 1.2, 0.0], 4),
        (&real, TaskMode::FreeSpin, [0.0, 1.2, 0.0], 40),
    ];
    println!("| robot | task | block centre | turns | search alone, quietest / median | whole plan (first in a process), quietest / median | search's share |");
    println!("|---|---|---|---:|---:|---:|---:|");
    for (model, task, centre, turns) in cases {
        let mut job: JobSpec = deburr_bench::job(100, turns);
        job.reach.task = task;
        job.path.centre = centre;
        if let Some(guess) = model.start_guess {
            job.initial_guess = guess;
        }
        let Some(alone) = timed(args.runs, || search(model, black_box(&job)).is_ok()) else {
            eprintln!(
                "search_time: the search refused {} {task} at {centre:?}",
                model.name
            );
            return ExitCode::FAILURE;
        };
        // The plan as a fresh process runs it: the search and the ramp analysis are remembered
        // per process, so each run plans a job of its own (the guess moved by a few nanoradians:
        // the same branch, the same rows to within the reach's tolerance).
        let mut nudge = 0.0;
        let rows = job.path.rows();
        let whole = timed(args.runs, || {
            nudge += 1e-9;
            let mut fresh = job;
            fresh.initial_guess += Joints::repeat(nudge);
            Planner::new(model, black_box(fresh))
                .filter(|r| r.is_good())
                .count() as u64
                == rows
        });
        let Some(whole) = whole else {
            eprintln!(
                "search_time: a row of {} {task} at {centre:?} failed",
                model.name
            );
            return ExitCode::FAILURE;
        };
        println!(
            "| {} | {task} | {centre:?} | {turns} | {:.1} / {:.1} ms | {:.1} / {:.1} ms | {:.0} % |",
            model.name,
            alone.0,
            alone.1,
            whole.0,
            whole.1,
            100.0 * alone.0 / whole.0
        );
    }
    ExitCode::SUCCESS
}
