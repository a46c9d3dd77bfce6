//! `deburr check`: reads any trajectory file and reports limit and speed violations, and, where
//! the rows follow the default path layout, the error against the targets.

use super::common::{load_model, task_values};
use anyhow::Result;
use clap::Args;
use deburr::job::BlockPath;
use deburr::kinematics::TaskMode;
use deburr::report::{trajectory_stats, Tolerances};
use deburr::trj;
use std::path::PathBuf;
use std::process::ExitCode;

/// Options of `deburr check`.
#[derive(Args)]
pub struct CheckCmd {
    /// The trajectory file to check.
    file: PathBuf,
    /// Robot model TOML file [default: the built-in M-16iB].
    #[arg(long, value_name = "FILE")]
    robot: Option<PathBuf>,
    /// Rows per edge of the path layout the rows are compared with.
    #[arg(
        long,
        value_name = "N",
        default_value_t = 100,
        value_parser = clap::value_parser!(u32).range(1..)
    )]
    points_per_edge: u32,
    /// Task mode the errors are measured in.
    #[arg(long, value_parser = task_values(), default_value = "full")]
    task: TaskMode,
}

impl CheckCmd {
    /// Checks the file; exit 1 on any violation.
    pub fn run(self) -> Result<ExitCode> {
        let model = load_model(self.robot.as_deref())?;
        let t = trj::read_file(&self.file, None)?;
        let per_turn = 4 * self.points_per_edge as usize;
        let layout = (self.points_per_edge > 0
            && !t.rows.is_empty()
            && t.rows.len() % per_turn == 0)
            .then(|| BlockPath {
                points_per_edge: self.points_per_edge,
                turns: (t.rows.len() / per_turn) as u32,
                ..BlockPath::default()
            });
        let s = trajectory_stats(
            &model,
            &t.rows,
            t.dt,
            layout.as_ref().map(|p| (p, self.task)),
            Tolerances::default(),
        );
        println!(
            "{}: {} rows, dt {} s, robot {}",
            self.file.display(),
            s.rows,
            t.dt,
            model.name
        );
        let margins: Vec<String> = s
            .joint_limit_margin_rad
            .iter()
            .map(|m| format!("{m:.3}"))
            .collect();
        println!("  joint limit margin rad  {}", margins.join("  "));
        match s.first_limit_violation {
            Some(row) => println!(
                "  LIMIT VIOLATION         {} rows outside the joint limits, first at line {}",
                s.limit_violations,
                row + 2
            ),
            None => println!("  joint limits            ok"),
        }
        let (row, joint) = s.max_speed_at;
        println!(
            "  largest joint step      {:.3} of max speed x dt (joint {}, line {})",
            s.max_speed_ratio,
            joint + 1,
            row + 2
        );
        if s.speed_violations > 0 {
            println!(
                "  SPEED VIOLATION         {} steps faster than a joint's max speed",
                s.speed_violations
            );
        }
        if layout.is_some() {
            println!(
                "  position error          max {:.3e} m (line {})  mean {:.3e} m",
                s.max_position_error_m,
                s.worst_position_row + 2,
                s.mean_position_error_m
            );
            println!(
                "  orientation error       max {:.3e} rad (line {})  mean {:.3e} rad",
                s.max_orientation_error_rad,
                s.worst_orientation_row + 2,
                s.mean_orientation_error_rad
            );
            if s.rows_out_of_tolerance > 0 {
                println!(
                    "  TOLERANCE VIOLATION     {} rows beyond 1e-4 m or 1e-3 rad of their targets",
                    s.rows_out_of_tolerance
                );
            }
        } else {
            println!(
                "  path errors             not compared: {} rows is not a whole number of turns of 4 x {} rows",
                s.rows, self.points_per_edge
            );
        }
        let violations = s.limit_violations + s.speed_violations + s.rows_out_of_tolerance;
        if violations > 0 {
            let mut kinds = Vec::new();
            if let Some(row) = s.first_limit_violation {
                kinds.push(format!(
                    "{} rows outside the joint limits (LIMIT VIOLATION, first at line {})",
                    s.limit_violations,
                    row + 2
                ));
            }
            if s.speed_violations > 0 {
                kinds.push(format!(
                    "{} steps faster than a joint's max speed (SPEED VIOLATION, largest {:.3} x at line {})",
                    s.speed_violations,
                    s.max_speed_ratio,
                    s.max_speed_at.0 + 2
                ));
            }
            if s.rows_out_of_tolerance > 0 {
                kinds.push(format!(
                    "{} rows beyond 1e-4 m or 1e-3 rad of their targets (TOLERANCE VIOLATION, worst at line {})",
                    s.rows_out_of_tolerance,
                    s.worst_position_row + 2
                ));
            }
            eprintln!("error: {}: {}", self.file.display(), kinds.join("; "));
            return Ok(ExitCode::FAILURE);
        }
        println!("  verdict                 ok");
        Ok(ExitCode::SUCCESS)
    }
}
