//! `deburr soak`: the operator's check before a real robot moves. Runs the continuous turns with
//! the real processes (the planner as a child process, the controller in the foreground), then
//! judges the run: every setpoint consumed once and in order, no underrun, forward kinematics of
//! every consumed setpoint within the tolerances of its target, resident memory flat. Prints the
//! verdict table and exits non-zero on any failure.

use super::common::PlanArgs;
use super::demo::{planner_child, run_two_process, two_process_job, RobotArgs, TwoProcessJob};
use super::stream_args::{ControllerArgs, ServiceArgs};
use anyhow::{bail, Result};
use clap::Args;
use deburr::app::write_atomically;
use deburr::app::TwoProcessRun;
use deburr::report::{judge, robot_checks, PlannerExit, SoakReport};
use std::path::Path;
use std::process::ExitCode;

/// Options of `deburr soak`.
#[derive(Args)]
pub struct SoakCmd {
    #[command(flatten)]
    plan: PlanArgs,
    #[command(flatten)]
    service: ServiceArgs,
    #[command(flatten)]
    controller: ControllerArgs,
    #[command(flatten)]
    robot: RobotArgs,
}

impl SoakCmd {
    /// Runs the soak and prints the verdict; exit 1 if any check failed.
    pub fn run(self) -> Result<ExitCode> {
        let TwoProcessJob {
            model,
            job,
            stream,
            options,
        } = two_process_job(&self.plan, &self.service, &self.controller)?;
        if job.path.turns < 2 {
            bail!(
                "--turns {}: a soak needs at least 2 turns (resident memory is compared after the first turn and at the end)",
                job.path.turns
            );
        }
        let period = stream.period();
        // `--report` is the soak report (which holds the controller's); the rest as `controller`.
        let soak_report = self.controller.report.clone();
        let outputs = ControllerArgs {
            report: None,
            ..self.controller.clone()
        };
        eprintln!(
            "soak: {} setpoints ({} turns of {}) at {} ms ({:.1} s) on {}",
            job.path.rows(),
            job.path.turns,
            job.path.turn_rows_words(),
            stream.period_ms,
            job.path.rows() as f64 * period.as_secs_f64(),
            options.namespace.as_str()
        );
        let tp = TwoProcessJob {
            model,
            job,
            stream,
            options,
        };
        let recording = self
            .controller
            .recording(&tp.model, Some(&tp.job), &tp.options)?;
        let child = planner_child(&self.plan)?;
        let (
            TwoProcessRun {
                report,
                mut totals,
                planner: planner_exit,
            },
            robot,
        ) = run_two_process(&self.plan, &child, &tp, &self.robot, recording)?;
        let (model, job) = (tp.model, tp.job);
        outputs.outputs().write(&report, &mut totals)?;
        let mut verdict = judge(&model, &job, &report, &totals, &planner_exit);
        if let Some(sim) = robot.as_ref().and_then(|r| r.sim.as_ref()) {
            let outcome = robot.as_ref().and_then(|r| r.outcome.as_ref());
            let approach = outcome.map_or(0, |o| o.report.approach_cycles as usize);
            let finished = outcome.is_some_and(|o| o.finished());
            let record = sim.record.as_ref().map(|t| t.rows.as_slice());
            verdict.checks.extend(robot_checks(
                &model,
                &job,
                &sim.report,
                record,
                approach,
                finished,
            ));
            verdict.passed = verdict.checks.iter().all(|c| c.passed);
        }
        print!("{}", verdict.table());
        if let Some(path) = &soak_report {
            let planner_words = match &planner_exit {
                PlannerExit::Success => "exited 0".to_string(),
                PlannerExit::Failed(how) => how.clone(),
            };
            let json = SoakReport::new(&job, &verdict, &planner_words, &report);
            write_report(path, &json)?;
        }
        Ok(if verdict.passed {
            ExitCode::SUCCESS
        } else {
            ExitCode::FAILURE
        })
    }
}

fn write_report(path: &Path, report: &SoakReport) -> Result<()> {
    let json = serde_json::to_string_pretty(report).expect("the soak report serialises");
    Ok(write_atomically(path, json.as_bytes())?)
}
