//! `deburr check`: reads any trajectory file and reports limit, speed, acceleration and jerk
//! violations (at the file's dt and after servo-rate interpolation), and, where the rows follow
//! the default path layout, the error against the targets. A recording (`.mcap`) is checked by
//! the setpoints it took, and what the arm was told by its motion against the limits.

use super::collision_args::CollisionArgs;
use super::common::{load_model, task_values, TrajectoryArgs};
use anyhow::Result;
use clap::Args;
use deburr::config::JobConfig;
use deburr::job::Profile;
use deburr::kinematics::TaskMode;
use deburr::motion::motion_check;
use deburr::offline;
use deburr::report::mcap::{is_mcap, read_recording};
use std::path::PathBuf;
use std::process::ExitCode;

/// Options of `deburr check`.
#[derive(Args)]
pub struct CheckCmd {
    #[command(flatten)]
    input: TrajectoryArgs,
    /// Task mode the errors are measured in.
    #[arg(long, value_parser = task_values(), default_value = "full")]
    task: TaskMode,
    #[command(flatten)]
    collision: CollisionArgs,
    /// A job config whose `[cell]` (floor and obstacles) the collision check uses.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
}

impl CheckCmd {
    /// Checks the file; exit 1 on any violation.
    pub fn run(self) -> Result<ExitCode> {
        self.collision.validate()?;
        let input = &self.input;
        let model = load_model(input.robot.as_deref(), Profile::Exact)?;
        let t = input.read()?;
        let report = offline::check_trajectory(
            &input.file,
            &t,
            &model,
            &input.path(),
            self.task,
            input.timing(),
        );
        let cell = JobConfig::load(self.config.as_deref())?.cell;
        let clearance = self.collision.check(
            &model,
            input.robot.as_deref(),
            &input.path(),
            &cell,
            &t.rows,
            t.dt,
        )?;
        print!("{}{}", report.text(), clearance.text());
        let mut violations = report.violations();
        if is_mcap(&input.file) {
            // A run's recording also holds what the arm was told: its motion against the limits.
            let recording = read_recording(&input.file)?;
            if recording.commanded.len() > 1 {
                let dt = recording.commanded_dt_s;
                let m = motion_check(&model, &recording.commanded, dt);
                println!(
                    "  commanded motion        {} commands {} s apart: {}",
                    recording.commanded.len(),
                    dt,
                    m.at_dt.line()
                );
                let words = m.violations();
                if !words.is_empty() {
                    let words = format!("the commanded motion: {}", words.join("; "));
                    violations =
                        Some(violations.map_or(words.clone(), |f| format!("{f}; {words}")));
                }
            }
        }
        let mut failed = false;
        if let Some(violations) = violations {
            eprintln!("error: {violations}");
            failed = true;
        }
        if let Some(collides) = clearance.violations() {
            eprintln!("error: {collides}");
            failed = true;
        }
        if failed {
            return Ok(ExitCode::FAILURE);
        }
        Ok(ExitCode::SUCCESS)
    }
}
