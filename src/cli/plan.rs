//! `deburr plan`: solves the whole job offline, writes the .trj file and prints a summary.

use super::common::PlanArgs;
use anyhow::{bail, Context, Result};
use clap::Args;
use deburr::job::{JobSpec, PlannedRow, Planner};
use deburr::kinematics::{Joints, RobotModel};
use deburr::report::{trajectory_stats, Latencies, LatencySummary, Tolerances, TrajectoryStats};
use deburr::trj;
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use std::path::PathBuf;
use std::process::ExitCode;

/// The most rows `deburr plan` accepts (about 0.5 GB of joints in memory, 0.8 GB of file).
const MAX_PLAN_ROWS: u64 = 10_000_000;

/// Options of `deburr plan`.
#[derive(Args)]
pub struct PlanCmd {
    #[command(flatten)]
    plan: PlanArgs,
    /// The trajectory file to write.
    #[arg(long, value_name = "FILE.trj", default_value = "full_path.trj")]
    out: PathBuf,
    /// Also write the summary as JSON.
    #[arg(long, value_name = "FILE.json")]
    report: Option<PathBuf>,
}

/// Iteration counts of the reaches.
#[derive(Serialize)]
struct Iterations {
    mean: f64,
    max: u32,
}

/// The plan summary, printed and written by `--report`.
#[derive(Serialize)]
struct PlanReport {
    robot: String,
    profile: String,
    task: String,
    points_per_edge: u32,
    turns: u32,
    dt: f64,
    out: String,
    rows: usize,
    reach_errors: usize,
    failed_row: Option<u64>,
    max_position_error_m: f64,
    mean_position_error_m: f64,
    max_orientation_error_rad: f64,
    mean_orientation_error_rad: f64,
    iterations: Iterations,
    max_speed_ratio: f64,
    joint_limit_margin_rad: [f64; 6],
    solve_ns: LatencySummary,
    trajectory: TrajectoryStats,
}

impl PlanCmd {
    /// Runs the planner over the job.
    pub fn run(self) -> Result<ExitCode> {
        let (model, job) = self.plan.resolve()?;
        let total = job.path.rows();
        if total > MAX_PLAN_ROWS {
            bail!(
                "--points-per-edge {} x 4 edges x --turns {} = {total} rows: deburr plan keeps every row in memory and writes one file, so it accepts at most {MAX_PLAN_ROWS} rows",
                job.path.points_per_edge,
                job.path.turns
            );
        }
        let header_dt: f64 = format!("{:.5}", job.dt).parse()?;
        if header_dt != job.dt {
            bail!(
                "--dt {}: the .trj header keeps the time step to 5 decimals (`%10.5f`), so it must be a multiple of 0.00001 s, at least 0.00001 s",
                job.dt
            );
        }
        let bar = ProgressBar::new(total);
        bar.set_style(
            ProgressStyle::with_template("{bar:40} {pos}/{len} rows {elapsed_precise} eta {eta}")
                .expect("static progress template"),
        );
        let mut rows: Vec<Joints> = Vec::with_capacity(total as usize);
        let mut solve = Latencies::new();
        let (mut iter_sum, mut iter_max) = (0u64, 0u32);
        let mut failure: Option<PlannedRow> = None;
        for planned in Planner::new(&model, job) {
            if !planned.is_good() {
                failure = Some(planned);
                break;
            }
            if planned.solve_ns > 0 {
                solve.record(planned.solve_ns);
            }
            iter_sum += planned.outcome.iterations as u64;
            iter_max = iter_max.max(planned.outcome.iterations);
            rows.push(planned.outcome.joints);
            if planned.row % 256 == 0 {
                bar.set_position(planned.row);
            }
        }
        bar.finish_and_clear();

        // A failed plan keeps the job's row count in its header, so no reader takes the
        // truncated file for a complete plan.
        let header_rows = if failure.is_some() {
            total as usize
        } else {
            rows.len()
        };
        write_plan(&self.out, header_rows, job.dt, &rows)?;
        let report = summarise(
            &model,
            &job,
            &self,
            &rows,
            &solve,
            iter_sum,
            iter_max,
            failure.map(|f| f.row),
        );
        print_summary(&report);
        if let Some(path) = &self.report {
            let json = serde_json::to_string_pretty(&report).expect("report serialises");
            std::fs::write(path, json + "\n")
                .with_context(|| format!("cannot write report {}", path.display()))?;
        }
        if let Some(f) = failure {
            bail!(
                "row {} (turn {}, edge {}, index {}) failed: {} after {} iterations, position error {:.3e} m, orientation error {:.3e} rad; {} holds only the {} good rows before it (its header keeps the job's {} rows, so it does not pass for a complete plan)",
                f.row,
                f.place.turn,
                f.place.edge,
                f.place.index_in_edge,
                f.outcome.status.as_str(),
                f.outcome.iterations,
                f.outcome.position_error,
                f.outcome.orientation_error,
                self.out.display(),
                rows.len(),
                total
            );
        }
        if report.max_speed_ratio > 1.0 {
            let (row, joint) = report.trajectory.max_speed_at;
            bail!(
                "the plan is too fast for its dt of {} s: joint {} steps {:.2} x its max speed x dt into row {row} ({} steps in all); {} is written but must not be streamed at this dt: use more --points-per-edge or a longer --dt",
                job.dt,
                joint + 1,
                report.max_speed_ratio,
                report.trajectory.speed_violations,
                self.out.display()
            );
        }
        Ok(ExitCode::SUCCESS)
    }
}

fn write_plan(path: &std::path::Path, header_rows: usize, dt: f64, rows: &[Joints]) -> Result<()> {
    if header_rows == rows.len() {
        return Ok(trj::write_file(path, dt, rows)?);
    }
    let mut text = trj::format_header(header_rows, dt);
    for q in rows {
        trj::push_row(&mut text, q);
    }
    std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))
}

#[allow(clippy::too_many_arguments)]
fn summarise(
    model: &RobotModel,
    job: &JobSpec,
    cmd: &PlanCmd,
    rows: &[Joints],
    solve: &Latencies,
    iter_sum: u64,
    iter_max: u32,
    failed_row: Option<u64>,
) -> PlanReport {
    let written: Vec<Joints> = rows.iter().map(trj::as_written).collect();
    let tolerances = Tolerances {
        position_m: job.reach.position_tolerance,
        orientation_rad: job.reach.orientation_tolerance,
    };
    let stats = trajectory_stats(
        model,
        &written,
        job.dt,
        Some((&job.path, job.reach.task)),
        tolerances,
    );
    PlanReport {
        robot: model.name.clone(),
        profile: job.profile.to_string(),
        task: job.reach.task.to_string(),
        points_per_edge: job.path.points_per_edge,
        turns: job.path.turns,
        dt: job.dt,
        out: cmd.out.display().to_string(),
        rows: rows.len(),
        reach_errors: failed_row.is_some() as usize,
        failed_row,
        max_position_error_m: stats.max_position_error_m,
        mean_position_error_m: stats.mean_position_error_m,
        max_orientation_error_rad: stats.max_orientation_error_rad,
        mean_orientation_error_rad: stats.mean_orientation_error_rad,
        iterations: Iterations {
            mean: if rows.is_empty() {
                0.0
            } else {
                iter_sum as f64 / rows.len() as f64
            },
            max: iter_max,
        },
        max_speed_ratio: stats.max_speed_ratio,
        joint_limit_margin_rad: stats.joint_limit_margin_rad,
        solve_ns: solve.summary(),
        trajectory: stats,
    }
}

fn print_summary(r: &PlanReport) {
    println!(
        "plan of {} ({} profile, {} task): {} rows written to {}",
        r.robot, r.profile, r.task, r.rows, r.out
    );
    println!("  reach errors            {}", r.reach_errors);
    println!(
        "  position error          max {:.3e} m   mean {:.3e} m (by FK of the angles as written)",
        r.max_position_error_m, r.mean_position_error_m
    );
    println!(
        "  orientation error       max {:.3e} rad mean {:.3e} rad",
        r.max_orientation_error_rad, r.mean_orientation_error_rad
    );
    println!(
        "  iterations              mean {:.2}  max {}",
        r.iterations.mean, r.iterations.max
    );
    println!(
        "  largest joint step      {:.3} of max speed x dt (joint {}, row {})",
        r.max_speed_ratio,
        r.trajectory.max_speed_at.1 + 1,
        r.trajectory.max_speed_at.0
    );
    let margins: Vec<String> = r
        .joint_limit_margin_rad
        .iter()
        .map(|m| format!("{m:.3}"))
        .collect();
    println!("  joint limit margin rad  {}", margins.join("  "));
    let s = &r.solve_ns;
    println!(
        "  reach solve time ns     p50 {}  p99 {}  p99.9 {}  max {}",
        s.p50, s.p99, s.p999, s.max
    );
}
