//! `deburr check`: reads any trajectory file and reports limit, speed, acceleration and jerk
//! violations (at the file's dt and after servo-rate interpolation), and, where the rows follow
//! the default path layout, the error against the targets.

use super::common::{load_model, task_values, TrajectoryArgs};
use anyhow::Result;
use clap::Args;
use deburr::job::Profile;
use deburr::kinematics::TaskMode;
use deburr::offline;
use std::process::ExitCode;

/// Options of `deburr check`.
#[derive(Args)]
pub struct CheckCmd {
    #[command(flatten)]
    input: TrajectoryArgs,
    /// Task mode the errors are measured in.
    #[arg(long, value_parser = task_values(), default_value = "full")]
    task: TaskMode,
}

impl CheckCmd {
    /// Checks the file; exit 1 on any violation.
    pub fn run(self) -> Result<ExitCode> {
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
        print!("{}", report.text());
        if let Some(violations) = report.violations() {
            eprintln!("error: {violations}");
            return Ok(ExitCode::FAILURE);
        }
        Ok(ExitCode::SUCCESS)
    }
}
