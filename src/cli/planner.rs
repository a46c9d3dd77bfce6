//! `deburr planner`: the streaming planner, publishing setpoints as soon as there is room, either
//! solving the job as it goes or (`--trj FILE`) replaying a pre-recorded, checked trajectory.

use super::common::PlanArgs;
use super::stream_args::ServiceArgs;
use anyhow::{bail, Result};
use clap::Args;
use deburr::app::write_atomically;
use deburr::app::{run_streaming_planner, PlannerInput, PlannerRunError};
use deburr::stream::PlannerOptions;
use deburr::stream::{default_refill_below, PlannerError};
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
    #[arg(
        long,
        value_name = "S",
        default_value_t = 60.0,
        allow_negative_numbers = true
    )]
    controller_timeout_s: f64,
    /// Longest single wait in ms on a full buffer before the controller's health is re-examined.
    #[arg(long, value_name = "MS", default_value_t = 1000)]
    max_send_wait_ms: u64,
    /// Write the planner's summary (sent, resumed_at, allocations) as JSON.
    #[arg(long, value_name = "FILE.json")]
    report: Option<PathBuf>,
    /// Stream this pre-recorded .trj file instead of solving. It is checked before anything is
    /// published: the strict reader with the model's joint limits, every step within the joint
    /// speeds over the file's dt, and, where the rows are whole turns of the layout (the feed
    /// timing's at --feed-mm-s, or 4 x --points-per-edge with --timing smooth or uniform), every
    /// pose within the tolerances of its target (--task, --config geometry).
    #[arg(long, value_name = "FILE.trj", conflicts_with_all = ["dt", "turns", "profile"])]
    trj: Option<PathBuf>,
    /// Start the stream at this seq, flagged as a stream start, whatever the controller's
    /// feedback says: after the planner stopped because a controller went away with setpoints
    /// it never confirmed, SEQ is the first setpoint the arm has not executed (the operator's
    /// decision).
    #[arg(long, value_name = "SEQ")]
    resume_from: Option<u64>,
    /// Solve in bursts: once fewer than N solved setpoints wait to be sent, solve back up to the
    /// lookahead in one go, so the reaches run back to back with warm caches (the ring is kept
    /// full as ever); N = the lookahead solves one row after each send [1 to the lookahead;
    /// default: half of it].
    #[arg(long, value_name = "N")]
    refill_below: Option<usize>,
    /// Do not warm up before a burst (by default the first row's reach is done once, untimed,
    /// so that the setpoints' solve times are those of warm reaches; the warm-up's own time
    /// goes to the --report).
    #[arg(long)]
    no_warm_up: bool,
}

impl PlannerCmd {
    /// Runs the streaming planner until the controller executed the end of the job.
    pub fn run(self) -> Result<ExitCode> {
        let (model, job) = self.plan.resolve()?;
        let stream = self.service.stream(&self.plan.resolve_config()?, None)?;
        let (namespace, lookahead) = (stream.namespace()?, stream.lookahead);
        if !(self.controller_timeout_s.is_finite() && self.controller_timeout_s > 0.0) {
            bail!(
                "--controller-timeout-s {}: accepted a number of seconds above 0",
                self.controller_timeout_s
            );
        }
        if self.max_send_wait_ms == 0 {
            bail!("--max-send-wait-ms 0: accepted 1 or more milliseconds");
        }
        let refill_below = match self.refill_below {
            None => default_refill_below(lookahead as u64) as usize,
            Some(n) if (1..=lookahead).contains(&n) => n,
            Some(n) => bail!(PlannerError::InvalidRefillMark {
                refill_below: n as u64,
                lookahead: lookahead as u64,
            }),
        };
        let options = PlannerOptions {
            namespace,
            lookahead,
            max_send_wait: Duration::from_millis(self.max_send_wait_ms),
            controller_timeout: Duration::from_secs_f64(self.controller_timeout_s),
            iox_config: stream.iox_config.clone(),
            resume_from: self.resume_from,
            refill_below,
            warm_up: !self.no_warm_up,
        };
        let input = match &self.trj {
            None => PlannerInput::Solve,
            Some(path) => PlannerInput::Replay(path),
        };
        let summary = run_streaming_planner(&model, job, input, &options).map_err(|e| {
            match (&e, &self.trj) {
                (PlannerRunError::Replay(_), Some(path)) => {
                    anyhow::Error::new(e).context(format!("--trj {}", path.display()))
                }
                _ => e.into(),
            }
        })?;
        if let Some(path) = &self.report {
            write_atomically(path, serde_json::to_string_pretty(&summary)?.as_bytes())?;
        }
        Ok(ExitCode::SUCCESS)
    }
}
