//! `deburr planner`: the streaming planner, publishing setpoints as soon as there is room.

use super::common::PlanArgs;
use super::stream_args::{write_atomically, ServiceArgs};
use anyhow::{bail, Result};
use clap::Args;
use deburr::stream::planner::{run_planner, PlannerOptions};
use deburr::stream::source::PlanSource;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

/// Options of `deburr planner`.
#[derive(Args)]
pub struct PlannerCmd {
    #[command(flatten)]
    plan: PlanArgs,
    #[command(flatten)]
    service: ServiceArgs,
    /// Seconds to wait for a controller (at start, or after one went away) before giving up.
    #[arg(long, value_name = "S", default_value_t = 60.0)]
    controller_timeout_s: f64,
    /// Longest single wait in ms on a full buffer before the controller's health is re-examined.
    #[arg(long, value_name = "MS", default_value_t = 1000)]
    max_send_wait_ms: u64,
    /// Write the planner's summary (sent, resumed_at, allocations) as JSON.
    #[arg(long, value_name = "FILE.json")]
    report: Option<PathBuf>,
}

impl PlannerCmd {
    /// Runs the streaming planner until the controller consumed the end of the job.
    pub fn run(self) -> Result<ExitCode> {
        let (model, job) = self.plan.resolve()?;
        let (namespace, lookahead) = self.service.resolve()?;
        if !(self.controller_timeout_s.is_finite() && self.controller_timeout_s > 0.0) {
            bail!(
                "--controller-timeout-s {}: accepted a number of seconds above 0",
                self.controller_timeout_s
            );
        }
        if self.max_send_wait_ms == 0 {
            bail!("--max-send-wait-ms 0: accepted 1 or more milliseconds");
        }
        let options = PlannerOptions {
            namespace,
            lookahead,
            max_send_wait: Duration::from_millis(self.max_send_wait_ms),
            controller_timeout: Duration::from_secs_f64(self.controller_timeout_s),
            iox_config: self.service.iox_config.clone(),
        };
        let mut source = PlanSource::new(&model, job);
        let summary = run_planner(&mut source, &options)?;
        tracing::info!(
            sent = summary.sent,
            resumed_at = summary.resumed_at,
            "the controller consumed the end of the job"
        );
        if let Some(path) = &self.report {
            write_atomically(path, serde_json::to_string_pretty(&summary)?.as_bytes())?;
        }
        Ok(ExitCode::SUCCESS)
    }
}
