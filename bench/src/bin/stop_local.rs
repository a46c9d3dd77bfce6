//! `stop_local`: the controlled stop from full feed, with the time scale's bounds from the limits
//! where the arm is (the controller's own, `CommandStage`) and with the design's bounds of before
//! (`with_design_bounds`), side by side on one plan in one run. The plan is one turn of the job
//! on the model at each feed; the stage takes one setpoint per tick at a robot cycle; a stop is
//! begun at every `--every`-th setpoint of the turn (from a clone of the running stage) and
//! measured to rest: its duration, the plan time and the tool path it covers, and the worst
//! limit ratio of the commanded motion (finite differences at the cycle, the run from the start
//! of the turn to rest).
//!
//! ```text
//! cargo run --release -p deburr-bench --bin stop_local -- --robot deploy/robots/m16ib20.toml \
//!     --feed 66.6,150
//! ```

use clap::Parser;
use deburr::job::{BlockPath, JobSpec, Planner};
use deburr::kinematics::{forward, Joints, RobotModel};
use deburr::motion::{JointLimits, RatioMeter};
use deburr::stream::{setpoint_of, CommandStage, MotionState, StopReason};
use std::path::PathBuf;
use std::process::ExitCode;

/// The command line.
#[derive(Parser)]
#[command(about = "The controlled stop from full feed: local bounds against the design's")]
struct Args {
    /// Robot model TOML file.
    #[arg(long)]
    robot: PathBuf,
    /// Feeds, mm/s.
    #[arg(long, value_delimiter = ',', default_values_t = [66.6, 150.0])]
    feed: Vec<f64>,
    /// Time step of the plan, s.
    #[arg(long, default_value_t = 0.04)]
    dt: f64,
    /// The robot cycle the stage is ticked at, ms.
    #[arg(long, default_value_t = 4)]
    cycle_ms: u64,
    /// A stop begins at every N-th setpoint.
    #[arg(long, default_value_t = 10)]
    every: usize,
}

/// One stop, measured to rest.
struct Stop {
    /// Real seconds from the stop to rest.
    time_s: f64,
    /// Plan seconds covered.
    plan_s: f64,
    /// Tool path covered, mm.
    tool_mm: f64,
    /// Worst limit ratio of the commanded motion, the run to rest.
    ratio: f64,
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
    if args.every == 0 || args.cycle_ms == 0 || args.dt.is_nan() || args.dt <= 0.0 {
        eprintln!("error: --every and --cycle-ms need at least 1, --dt more than 0");
        return ExitCode::FAILURE;
    }
    println!(
        "| feed mm/s | bounds | stops | stop s (min / median / max) | plan s (min / median / max) | tool mm (median / max) | worst ratio |"
    );
    println!("|---|---|---|---|---|---|---|");
    for &feed in &args.feed {
        let defaults = JobSpec::default();
        let job = JobSpec {
            path: BlockPath {
                feed_mm_s: Some(feed),
                turns: 1,
                ..BlockPath::default()
            },
            dt: args.dt,
            initial_guess: model.start_guess.unwrap_or(defaults.initial_guess),
            ..defaults
        };
        let rows: Vec<_> = Planner::new(&model, job).collect();
        let total = rows.len() as u64;
        let setpoints: Vec<_> = rows
            .iter()
            .map(|row| {
                let mut sp = setpoint_of(row, total, 0xdeb0_0023);
                sp.set_stream_start(row.row == 0);
                sp
            })
            .collect();
        for design in [true, false] {
            let stops = run(&model, &setpoints, &args, design);
            print_row(
                feed,
                if design { "design (before)" } else { "local" },
                &stops,
            );
        }
    }
    ExitCode::SUCCESS
}

/// The stage as the controller makes it, with the design's bounds or the local ones.
fn stage(model: &RobotModel, dt: f64, design: bool) -> CommandStage {
    let stage = CommandStage::new(model, dt, 1.0);
    if design {
        stage.with_design_bounds()
    } else {
        stage
    }
}

/// Runs the turn once at full feed, and from a clone at every `every`-th setpoint a stop to rest.
fn run(
    model: &RobotModel,
    setpoints: &[deburr_ipc::Setpoint],
    args: &Args,
    design: bool,
) -> Vec<Stop> {
    let cycle_ns = args.cycle_ms * 1_000_000;
    let limits = JointLimits::of(model);
    let mut main = stage(model, args.dt, design);
    let mut meter = RatioMeter::new(limits, cycle_ns as f64 / 1e9);
    let mut next = 0usize;
    let mut time_ns = 0u64;
    let mut stops = Vec::new();
    // Stops from full feed only: away from the turn's start and end.
    let mut trigger = args.every.max(30);
    let last_trigger = setpoints.len().saturating_sub(40);
    while !main.finished() && trigger < last_trigger {
        let mut world = World {
            stage: &mut main,
            meter: &mut meter,
            next: &mut next,
            time_ns: &mut time_ns,
        };
        let command = world.tick(setpoints, cycle_ns);
        if command.is_some_and(|c| c.plan_seq >= trigger as f64) {
            trigger += args.every;
            let (mut stage, mut meter, mut next, mut time_ns) =
                (main.clone(), meter, next, time_ns);
            let from = main.command().expect("running");
            stage.stop(StopReason::Interrupted);
            let mut world = World {
                stage: &mut stage,
                meter: &mut meter,
                next: &mut next,
                time_ns: &mut time_ns,
            };
            let mut ticks = 0u64;
            let mut tool_mm = 0.0;
            let mut at = forward(model, &Joints::from(from.joints)).position;
            let to = loop {
                let c = world.tick(setpoints, cycle_ns).expect("running");
                ticks += 1;
                let p = forward(model, &Joints::from(c.joints)).position;
                tool_mm += (p - at).norm() * 1e3;
                at = p;
                if matches!(world.stage.state(), MotionState::Held(_)) || ticks > 100_000 {
                    break c;
                }
            };
            stops.push(Stop {
                time_s: ticks as f64 * cycle_ns as f64 / 1e9,
                plan_s: (to.plan_seq - from.plan_seq) * args.dt,
                tool_mm,
                ratio: meter.ratios().worst(),
            });
        }
    }
    stops
}

/// A stage being ticked: takes at most one setpoint a tick, as the controller's core does.
struct World<'a> {
    stage: &'a mut CommandStage,
    meter: &'a mut RatioMeter,
    next: &'a mut usize,
    time_ns: &'a mut u64,
}

impl World<'_> {
    fn tick(
        &mut self,
        setpoints: &[deburr_ipc::Setpoint],
        cycle_ns: u64,
    ) -> Option<deburr::stream::Command> {
        if self.stage.wants() {
            if let Some(sp) = setpoints.get(*self.next) {
                self.stage.take(sp);
                *self.next += 1;
            }
        }
        let command = self.stage.advance(*self.time_ns);
        *self.time_ns += cycle_ns;
        if let Some(c) = command {
            self.meter.push(&Joints::from(c.joints));
        }
        command
    }
}

fn print_row(feed: f64, bounds: &str, stops: &[Stop]) {
    let sorted = |f: fn(&Stop) -> f64| {
        let mut v: Vec<f64> = stops.iter().map(f).collect();
        v.sort_by(f64::total_cmp);
        v
    };
    let (time, plan, tool) = (
        sorted(|s| s.time_s),
        sorted(|s| s.plan_s),
        sorted(|s| s.tool_mm),
    );
    if stops.is_empty() {
        println!("| {feed} | {bounds} | 0 | - | - | - | - |");
        return;
    }
    let mid = stops.len() / 2;
    let n = stops.len() - 1;
    let worst = stops.iter().map(|s| s.ratio).fold(0.0, f64::max);
    println!(
        "| {feed} | {bounds} | {} | {:.3} / {:.3} / {:.3} | {:.3} / {:.3} / {:.3} | {:.1} / {:.1} | {worst:.3} |",
        stops.len(),
        time[0],
        time[mid],
        time[n],
        plan[0],
        plan[mid],
        plan[n],
        tool[mid],
        tool[n],
    );
}
