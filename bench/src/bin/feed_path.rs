//! `feed_path`: the input of the independent time-optimal bench (`bench/feed_toppra.py`): the
//! joint path of each edge of the job's first turn on a fine grid of its arc length (solved
//! precisely, full task, from the job's own first row), the joints' limits and the planning
//! targets, and what deburr's feed-timed law makes of the job at each feed (each edge's rows,
//! duration and jerk window). Written as JSON to stdout.
//!
//! ```text
//! cargo run --release -p deburr-bench --bin feed_path -- --robot deploy/robots/m16ib20.toml \
//!     --feed 66.6,150,300 > /tmp/path.json
//! ```

use clap::Parser;
use deburr::job::{BlockPath, JobSpec, Spacing, TARGET_RATIO, TARGET_SPEED_RATIO};
use deburr::kinematics::{reach, ReachConfig, ReachStatus, RobotModel, TaskMode};
use serde_json::json;
use std::path::PathBuf;
use std::process::ExitCode;

/// The command line.
#[derive(Parser)]
#[command(about = "The job's joint path, limits and feed-timed durations, as JSON")]
struct Args {
    /// Robot model TOML file.
    #[arg(long)]
    robot: PathBuf,
    /// Feeds, mm/s.
    #[arg(long, value_delimiter = ',', default_values_t = [66.6])]
    feed: Vec<f64>,
    /// Grid points per edge of the joint path.
    #[arg(long, default_value_t = 400)]
    grid: usize,
    /// Time step of the plans, s.
    #[arg(long, default_value_t = 0.04)]
    dt: f64,
}

fn main() -> ExitCode {
    let args = Args::parse();
    let text = match std::fs::read_to_string(&args.robot) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: cannot read {}: {e}", args.robot.display());
            return ExitCode::FAILURE;
        }
    };
    let model = match RobotModel::from_toml_str(&text, &args.robot.display().to_string()) {
        Ok(m) => m,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    };
    let defaults = JobSpec::default();
    let job_at = |feed: Option<f64>| {
        JobSpec {
            path: BlockPath {
                feed_mm_s: feed,
                ..BlockPath::default()
            },
            dt: args.dt,
            reach: ReachConfig {
                task: TaskMode::Full,
                ..ReachConfig::default()
            },
            initial_guess: model.start_guess.unwrap_or(defaults.initial_guess),
            ..defaults
        }
        .configured(&model)
    };
    let job = job_at(None);
    let precise = ReachConfig {
        gain: 1.0,
        position_tolerance: 1e-10,
        orientation_tolerance: 1e-10,
        max_iterations: 100,
        ..job.reach
    };
    let path = BlockPath {
        spacing: Spacing::Uniform,
        ..job.path
    };
    let mut q = job.first_guess();
    let mut edges = Vec::new();
    for e in 0..4u32 {
        let length = path.edge_arc(e).length();
        let mut points = Vec::with_capacity(args.grid + 1);
        for i in 0..=args.grid {
            let u = i as f64 / args.grid as f64;
            let outcome = reach(&model, &precise, &path.target_on_edge(e, u), &q);
            if outcome.status != ReachStatus::Converged {
                eprintln!("error: edge {e} at {u}: {:?}", outcome.status);
                return ExitCode::FAILURE;
            }
            q = outcome.joints;
            points.push(q.as_slice().to_vec());
        }
        edges.push(json!({ "length_m": length, "q": points }));
    }
    let plans: Vec<_> = args
        .feed
        .iter()
        .map(|&feed| {
            let spaced = job_at(Some(feed)).path_for(&model);
            let Spacing::Feed(law) = spaced.spacing else {
                unreachable!("a feed gives the feed-timed law")
            };
            json!({
                "feed_mm_s": feed,
                "rows": law.edges.iter().map(|e| e.rows).collect::<Vec<_>>(),
                "edge_s": law.edges.iter().map(|e| e.duration_s()).collect::<Vec<_>>(),
                "topp_s": law.edges.iter().map(|e| e.profile.duration()).collect::<Vec<_>>(),
                "jerk_window_s": law.edges.iter().map(|e| e.filter_s).collect::<Vec<_>>(),
                "accel_share": law.edges.iter().map(|e| e.accel_share).collect::<Vec<_>>(),
                "turn_s": spaced.rows_per_turn() as f64 * args.dt,
            })
        })
        .collect();
    let out = json!({
        "robot": model.name,
        "dt": args.dt,
        "speed_rad_s": model.max_speeds().as_slice(),
        "accel_rad_s2": model.max_accels().as_slice(),
        "jerk_rad_s3": model.max_jerks().as_slice(),
        "speed_target": TARGET_SPEED_RATIO,
        "accel_target": TARGET_RATIO,
        "edges": edges,
        "plans": plans,
    });
    println!("{out}");
    ExitCode::SUCCESS
}
