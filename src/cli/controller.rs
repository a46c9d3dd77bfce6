//! `deburr controller`: the controller-side client, one checked setpoint per period; with
//! `--robot-link`, streaming to a FANUC robot, one position per robot cycle.

use super::common::{load_model, PlanArgs};
use super::stream_args::{ControllerArgs, LinkArgs, ServiceArgs};
use anyhow::{bail, Result};
use clap::Args;
use deburr::app::{run_linked_controller, LinkJob};
use deburr::report::mcap::is_mcap;
use std::process::ExitCode;
use std::time::Duration;

/// Options of `deburr controller`.
#[derive(Args)]
pub struct ControllerCmd {
    #[command(flatten)]
    service: ServiceArgs,
    #[command(flatten)]
    controller: ControllerArgs,
    /// The job (with --robot-link: the planner's job, planned here and checked against the
    /// robot's limit tables before anything moves), its robot model (whose limits and speeds
    /// every setpoint is checked against) and job config (its `[stream]` table; the flags
    /// override it).
    #[command(flatten)]
    plan: PlanArgs,
    /// Check each step against the speed limits over this many ms instead of the period (a
    /// faster-than-real-time dry run of a plan made for a longer dt; never with a robot attached).
    #[arg(
        long,
        value_name = "MS",
        allow_negative_numbers = true,
        conflicts_with = "robot_link"
    )]
    speed_check_period_ms: Option<f64>,
    #[command(flatten)]
    link: LinkArgs,
}

impl ControllerCmd {
    /// Runs the controller until the end of the job.
    pub fn run(self) -> Result<ExitCode> {
        let cfg = self.plan.resolve_config()?;
        let speed_check = match self.speed_check_period_ms {
            Some(ms) if ms.is_finite() && ms > 0.0 => Some(Duration::from_secs_f64(ms / 1000.0)),
            Some(ms) => {
                bail!("--speed-check-period-ms {ms}: accepted a number of milliseconds above 0")
            }
            None => None,
        };
        let stream = self.service.stream(&cfg, self.controller.period_ms)?;
        let options = self.controller.options_for(&stream, speed_check)?;
        let recording_of = |model: &_, job| self.controller.recording(model, job, &options);
        let (report, mut totals) = match self.link.options(&cfg)? {
            None if self.controller.record.as_deref().is_some_and(is_mcap) => {
                let (model, job) = self.plan.resolve()?;
                let recording = recording_of(&model, Some(&job))?;
                deburr::app::run_controller(&model, &options, true, recording)?
            }
            None => {
                let model = load_model(cfg.robot.as_deref(), cfg.profile)?;
                deburr::app::run_controller(&model, &options, true, None)?
            }
            Some(link_options) => {
                let (model, job) = self.plan.resolve()?;
                let recording = recording_of(&model, Some(&job))?;
                let link = LinkJob {
                    options: link_options,
                    approach_check: Some(self.link.approach.check(&cfg, &model, &job)?),
                    job,
                };
                let (report, totals, outcome) =
                    run_linked_controller(&model, &options, &link, true, recording)?;
                if let (Some(dir), Some(outcome)) = (&self.controller.hgrm_dir, &outcome) {
                    deburr::app::write_link_hgrm(dir, outcome)?;
                }
                (report, totals)
            }
        };
        self.controller.outputs().write(&report, &mut totals)?;
        if !report.finished {
            bail!("the job did not finish: {}", report.ending);
        }
        Ok(ExitCode::SUCCESS)
    }
}
