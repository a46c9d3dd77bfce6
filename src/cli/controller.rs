//! `deburr controller`: the controller-side client, one checked setpoint per period.

use super::common::load_model;
use super::stream_args::{ControllerArgs, ServiceArgs};
use anyhow::{bail, Result};
use clap::Args;
use deburr::job::JobConfig;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

/// Options of `deburr controller`.
#[derive(Args)]
pub struct ControllerCmd {
    #[command(flatten)]
    service: ServiceArgs,
    #[command(flatten)]
    controller: ControllerArgs,
    /// Robot model whose limits and speeds every setpoint is checked against.
    #[arg(long, value_name = "FILE")]
    robot: Option<PathBuf>,
    /// Check each step against the speed limits over this many ms instead of the period (a
    /// faster-than-real-time dry run of a plan made for a longer dt; never with a robot attached).
    #[arg(long, value_name = "MS", allow_negative_numbers = true)]
    speed_check_period_ms: Option<f64>,
    /// Job config TOML file: its robot model and `[stream]` table (the flags override it).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
}

impl ControllerCmd {
    /// Runs the controller until the end of the job.
    pub fn run(self) -> Result<ExitCode> {
        let cfg = JobConfig::load(self.config.as_deref())?;
        let model = match &self.robot {
            Some(path) => load_model(Some(path))?,
            None => cfg.robot_model()?,
        };
        let speed_check = match self.speed_check_period_ms {
            Some(ms) if ms.is_finite() && ms > 0.0 => Some(Duration::from_secs_f64(ms / 1000.0)),
            Some(ms) => {
                bail!("--speed-check-period-ms {ms}: accepted a number of milliseconds above 0")
            }
            None => None,
        };
        let stream = self.service.stream(&cfg, self.controller.period_ms)?;
        let options = self.controller.options_for(&stream, speed_check)?;
        let (report, totals) = deburr::app::run_controller(&model, &options, true)?;
        self.controller.outputs().write(&report, &totals)?;
        if !report.finished {
            bail!("the job did not finish: {}", report.ending);
        }
        Ok(ExitCode::SUCCESS)
    }
}
