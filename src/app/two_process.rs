//! The two-process run `deburr demo` and `deburr soak` share: the planner as a child process,
//! the controller in this process for the whole job, then a bounded wait for the planner's exit.

use super::controller::run_controller;
use crate::config::StreamConfig;
use crate::kinematics::RobotModel;
use crate::report::mcap::Recorder;
use crate::report::soak::PlannerExit;
use crate::report::stream::{ControllerReport, ReporterTotals};
use crate::stream::controller::ControllerOptions;
use crate::stream::rt;
use std::ffi::OsString;
use std::path::PathBuf;
use std::process::{Child, Command};
use std::time::{Duration, Instant};

/// How long the planner may take to exit once the controller has consumed the end of the job.
const PLANNER_EXIT_WAIT: Duration = Duration::from_secs(10);

/// The planner child: the `deburr` executable and its plan options as arguments.
#[derive(Clone, Debug)]
pub struct PlannerChild {
    /// The `deburr` executable (the caller's own, for the command line).
    pub exe: PathBuf,
    /// The plan options (`--points-per-edge`, `--config`, ...), as given to the caller.
    pub plan_args: Vec<OsString>,
}

impl PlannerChild {
    /// The child's command line for the `[stream]` settings `stream`.
    pub fn command(&self, stream: &StreamConfig) -> Command {
        let mut cmd = Command::new(&self.exe);
        cmd.arg("planner");
        cmd.args(&self.plan_args);
        cmd.arg("--service").arg(&stream.service);
        cmd.arg("--lookahead").arg(stream.lookahead.to_string());
        if let Some(iox) = &stream.iox_config {
            cmd.arg("--iox-config").arg(iox);
        }
        cmd
    }

    /// Starts the child for `stream`.
    fn spawn(&self, stream: &StreamConfig) -> Result<std::process::Child, TwoProcessError> {
        self.command(stream)
            .spawn()
            .map_err(|source| TwoProcessError::Spawn {
                exe: self.exe.clone(),
                source,
            })
    }
}

/// The planner child's JSON report (`--report`), in a file of this process's own in the
/// temporary folder, removed when this drops: what the demo's planner line is read from.
pub struct PlannerReportFile {
    path: PathBuf,
}

impl PlannerReportFile {
    /// Has `child` write its report to a new file of this process's.
    pub fn attach(child: &mut PlannerChild) -> PlannerReportFile {
        let path =
            std::env::temp_dir().join(format!("deburr-demo-planner-{}.json", std::process::id()));
        child.plan_args.push("--report".into());
        child.plan_args.push(path.clone().into());
        PlannerReportFile { path }
    }

    /// The planner's bursts and warm-up as one line of the demo's summary, if it wrote them.
    pub fn bursts_line(&self) -> Option<String> {
        let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&self.path).ok()?).ok()?;
        let n = |k: &str| v[k].as_u64().unwrap_or(0);
        let (bursts, planned) = (n("bursts"), n("planned"));
        let w = &v["warm_up"];
        let us = |k: &str| w[k].as_u64().unwrap_or(0) as f64 / 1000.0;
        Some(format!(
            "planner             {planned} rows solved in {bursts} bursts ({:.1} rows a burst, refill below {} queued); warm-up before each burst mean {:.1} us  max {:.1} us",
            planned as f64 / bursts.max(1) as f64,
            n("refill_below"),
            us("mean_ns"),
            us("max_ns"),
        ))
    }
}

impl Drop for PlannerReportFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// What a two-process run gives back.
pub struct TwoProcessRun {
    /// The controller's report.
    pub report: ControllerReport,
    /// The reporter's totals (consumed rows, histograms).
    pub totals: ReporterTotals,
    /// How the planner child ended.
    pub planner: PlannerExit,
}

/// Why a two-process run could not be carried out.
#[derive(Debug, thiserror::Error)]
pub enum TwoProcessError {
    /// The planner child did not start.
    #[error("cannot start the planner process {exe}: {source}", exe = .exe.display())]
    Spawn {
        /// The executable.
        exe: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// The controller's services could not be opened or failed.
    #[error(transparent)]
    Ipc(#[from] deburr_ipc::IpcError),
    /// The controller with a robot refused to start (nothing was commanded).
    #[error(transparent)]
    Link(#[from] super::link_controller::LinkRunError),
}

/// As [`run_both`], the controller streaming to a robot (`link`); the link's outcome too.
pub fn run_both_linked(
    planner: &PlannerChild,
    stream: &StreamConfig,
    model: &RobotModel,
    options: &ControllerOptions,
    link: &super::link_controller::LinkJob,
    recording: Option<Recorder>,
) -> Result<(TwoProcessRun, Option<crate::link::client::LinkOutcome>), TwoProcessError> {
    let mut child = planner.spawn(stream)?;
    let result =
        super::link_controller::run_linked_controller(model, options, link, true, recording);
    let planner_exit = match &result {
        Ok((report, _, _)) if report.finished => wait_for_planner(&mut child),
        _ => {
            stop_child(&mut child);
            PlannerExit::Failed("was stopped: the controller did not finish the job".into())
        }
    };
    let (report, totals, outcome) = result?;
    Ok((
        TwoProcessRun {
            report,
            totals,
            planner: planner_exit,
        },
        outcome,
    ))
}

/// Starts the planner child, runs the controller in this process for the whole job, then waits
/// (bounded) for the planner; a controller that did not finish stops the child.
pub fn run_both(
    planner: &PlannerChild,
    stream: &StreamConfig,
    model: &RobotModel,
    options: &ControllerOptions,
    recording: Option<Recorder>,
) -> Result<TwoProcessRun, TwoProcessError> {
    let mut child = planner.spawn(stream)?;
    if let Some(request) = options.rt {
        // The planner child keeps off the real-time tick's CPU (its threads inherit this).
        rt::keep_off_cpu(child.id() as i32, rt::tick_cpu(request));
    }
    let result = run_controller(model, options, true, recording);
    let planner_exit = match &result {
        Ok((report, _)) if report.finished => wait_for_planner(&mut child),
        _ => {
            stop_child(&mut child);
            PlannerExit::Failed("was stopped: the controller did not finish the job".into())
        }
    };
    let (report, totals) = result?;
    Ok(TwoProcessRun {
        report,
        totals,
        planner: planner_exit,
    })
}

/// Waits (bounded) for the planner to exit after the end of the job.
fn wait_for_planner(planner: &mut Child) -> PlannerExit {
    let since = Instant::now();
    loop {
        match planner.try_wait() {
            Ok(Some(status)) if status.success() => return PlannerExit::Success,
            Ok(Some(status)) => return PlannerExit::Failed(format!("ended with {status}")),
            Ok(None) if since.elapsed() > PLANNER_EXIT_WAIT => {
                stop_child(planner);
                return PlannerExit::Failed(format!(
                    "had not exited {} s after the end of the job and was killed",
                    PLANNER_EXIT_WAIT.as_secs()
                ));
            }
            Ok(None) => std::thread::sleep(Duration::from_millis(10)),
            Err(e) => return PlannerExit::Failed(format!("could not be waited for: {e}")),
        }
    }
}

/// Kills and reaps a child that is still running.
fn stop_child(child: &mut Child) {
    if let Ok(None) = child.try_wait() {
        let _ = child.kill();
    }
    let _ = child.wait();
}

/// The speed-check period of a dry run: the plan's `dt` when the stream's period is shorter
/// (steps are then checked over the time the plan was made for), else `None` (the period).
pub fn dry_run_speed_check(period: Duration, dt: f64) -> Option<Duration> {
    let dt = Duration::from_secs_f64(dt);
    (period < dt).then_some(dt)
}
