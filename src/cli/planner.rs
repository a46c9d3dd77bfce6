//! `deburr planner`: the streaming planner, publishing setpoints as soon as there is room, either
//! solving the job as it goes or (`--trj FILE`) replaying a pre-recorded, checked trajectory.

use super::common::PlanArgs;
use super::stream_args::{write_atomically, ServiceArgs};
use anyhow::{bail, Context, Result};
use clap::Args;
use deburr::report::Tolerances;
use deburr::stream::planner::{run_planner, PlannerOptions};
use deburr::stream::replay::{ReplayCheck, ReplaySource};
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
    /// speeds over the file's dt, and, where the rows are whole turns of 4 x --points-per-edge,
    /// every pose within the tolerances of its target (--task, --config geometry).
    #[arg(long, value_name = "FILE.trj", conflicts_with_all = ["dt", "turns", "profile"])]
    trj: Option<PathBuf>,
}

impl PlannerCmd {
    /// Runs the streaming planner until the controller consumed the end of the job.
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
        let options = PlannerOptions {
            namespace,
            lookahead,
            max_send_wait: Duration::from_millis(self.max_send_wait_ms),
            controller_timeout: Duration::from_secs_f64(self.controller_timeout_s),
            iox_config: stream.iox_config.clone(),
        };
        let summary = match &self.trj {
            None => run_planner(&mut PlanSource::new(&model, job), &options)?,
            Some(path) => {
                let check = ReplayCheck {
                    path: job.path,
                    task: job.reach.task,
                    tolerances: Tolerances::from(&job.reach),
                };
                let mut source =
                    ReplaySource::from_file(path, &model, &check).with_context(|| {
                        format!(
                            "--trj {}: not replayed (nothing was published)",
                            path.display()
                        )
                    })?;
                eprintln!("planner: {}", replay_summary(path, &source, &model.name));
                run_planner(&mut source, &options)?
            }
        };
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

/// One line saying what the replayed file is and what its checks found.
fn replay_summary(path: &std::path::Path, source: &ReplaySource, robot: &str) -> String {
    use deburr::stream::source::SetpointSource;
    let s = source.stats();
    let margin = s
        .joint_limit_margin_rad
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    let path_check = match source.layout() {
        Some(p) => format!(
            "poses within tolerance of the path ({} turns of 4 x {} rows; max {:.3e} m, {:.3e} rad)",
            p.turns, p.points_per_edge, s.max_position_error_m, s.max_orientation_error_rad
        ),
        None => "poses not compared (the rows are not whole turns of the path layout)".to_string(),
    };
    format!(
        "replaying {}: {} rows at dt {} s for {robot}; checked: joint limits (smallest margin {margin:.3} rad), speeds (largest step {:.3} of max speed x dt), {path_check}",
        path.display(),
        source.total_rows(),
        source.dt(),
        s.max_speed_ratio,
    )
}
