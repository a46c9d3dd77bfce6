//! The streaming planner process as a whole: where its setpoints come from (the job solved as it
//! goes, or a checked pre-recorded `.trj` file), then the publishing loop.

use crate::job::check::Tolerances;
use crate::job::JobSpec;
use crate::kinematics::RobotModel;
use crate::stream::planner::{run_planner, PlannerOptions, PlannerSummary};
use crate::stream::planner_core::PlannerError;
use crate::stream::replay::{ReplayCheck, ReplayError, ReplaySource};
use crate::stream::source::{PlanSource, SetpointSource};
use std::path::Path;

/// Where the streaming planner's setpoints come from.
#[derive(Clone, Copy, Debug)]
pub enum PlannerInput<'p> {
    /// The job, solved row by row as the stream goes.
    Solve,
    /// A pre-recorded trajectory, checked before anything is published.
    Replay(&'p Path),
}

/// Why a streaming planner run failed.
#[derive(Debug, thiserror::Error)]
pub enum PlannerRunError {
    /// The file to replay failed its checks: nothing was published.
    #[error("not replayed (nothing was published)")]
    Replay(#[from] ReplayError),
    /// The stream stopped without finishing the job.
    #[error(transparent)]
    Stream(#[from] PlannerError),
}

/// Streams `job` (or the replayed file, checked against the job's path and tolerances) until
/// the controller has executed its end. A replay prints one line saying what was checked.
pub fn run_streaming_planner(
    model: &RobotModel,
    job: JobSpec,
    input: PlannerInput<'_>,
    options: &PlannerOptions,
) -> Result<PlannerSummary, PlannerRunError> {
    let summary = match input {
        PlannerInput::Solve => run_planner(&mut PlanSource::new(model, job), options)?,
        PlannerInput::Replay(path) => {
            let check = ReplayCheck {
                path: job.path,
                timing: job.timing,
                task: job.reach.task,
                tolerances: Tolerances::from(&job.reach),
            };
            let mut source = ReplaySource::from_file(path, model, &check)?;
            eprintln!("planner: {}", replay_summary(path, &source, &model.name));
            run_planner(&mut source, options)?
        }
    };
    tracing::info!(
        sent = summary.sent,
        resumed_at = summary.resumed_at,
        "the controller executed the end of the job"
    );
    Ok(summary)
}

/// One line saying what the replayed file is and what its checks found.
fn replay_summary(path: &Path, source: &ReplaySource, robot: &str) -> String {
    let s = source.stats();
    let margin = s
        .joint_limit_margin_rad
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    let path_check = match source.layout() {
        Some(p) => format!(
            "poses within tolerance of the path ({} turns of {} rows; max {:.3e} m, {:.3e} rad)",
            p.turns,
            p.turn_rows_words(),
            s.max_position_error_m,
            s.max_orientation_error_rad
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
