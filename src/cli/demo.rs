//! `deburr demo`: the main job on its defaults. Starts the planner as a child process and runs
//! the controller in the foreground for the whole job, then prints the report.

use super::common::PlanArgs;
use super::stream_args::{ControllerArgs, ServiceArgs};
use anyhow::{bail, Context, Result};
use clap::Args;
use deburr::job::{JobSpec, StreamConfig};
use deburr::kinematics::RobotModel;
use deburr::report::soak::PlannerExit;
use deburr::report::stream::{ControllerReport, ReporterTotals};
use deburr::stream::controller::ControllerOptions;
use std::process::{Child, Command, ExitCode};
use std::time::{Duration, Instant};

/// Options of `deburr demo`.
#[derive(Args)]
pub struct DemoCmd {
    #[command(flatten)]
    plan: PlanArgs,
    #[command(flatten)]
    service: ServiceArgs,
    #[command(flatten)]
    controller: ControllerArgs,
}

/// The planner child's command line for these plan options and `[stream]` settings.
pub fn planner_command(plan: &PlanArgs, stream: &StreamConfig) -> Result<Command> {
    let exe = std::env::current_exe()
        .context("cannot find the deburr executable to start the planner")?;
    let mut cmd = Command::new(exe);
    cmd.arg("planner");
    cmd.args(plan_arguments(plan));
    cmd.arg("--service").arg(&stream.service);
    cmd.arg("--lookahead").arg(stream.lookahead.to_string());
    if let Some(iox) = &stream.iox_config {
        cmd.arg("--iox-config").arg(iox);
    }
    Ok(cmd)
}

/// The plan options as command-line arguments, for a child process.
pub fn plan_arguments(plan: &PlanArgs) -> Vec<std::ffi::OsString> {
    let mut args: Vec<std::ffi::OsString> = Vec::new();
    let mut push = |flag: &str, value: String| {
        args.push(flag.into());
        args.push(value.into());
    };
    if let Some(v) = plan.points_per_edge {
        push("--points-per-edge", v.to_string());
    }
    if let Some(v) = plan.turns {
        push("--turns", v.to_string());
    }
    if let Some(v) = plan.dt {
        push("--dt", v.to_string());
    }
    if let Some(v) = plan.task {
        push("--task", v.to_string());
    }
    if let Some(v) = plan.profile {
        push("--profile", v.to_string());
    }
    if let Some(v) = &plan.robot {
        args.push("--robot".into());
        args.push(v.into());
    }
    if let Some(v) = &plan.config {
        args.push("--config".into());
        args.push(v.into());
    }
    args
}

/// How long the planner may take to exit once the controller has consumed the end of the job.
const PLANNER_EXIT_WAIT: Duration = Duration::from_secs(10);

/// Starts the planner child, runs the controller in this process for the whole job, then waits
/// (bounded) for the planner: the report, the reporter's totals and how the planner ended.
pub fn run_both(
    plan: &PlanArgs,
    stream: &StreamConfig,
    model: &RobotModel,
    options: &ControllerOptions,
) -> Result<(ControllerReport, ReporterTotals, PlannerExit)> {
    let mut planner = planner_command(plan, stream)?
        .spawn()
        .context("cannot start the planner process")?;
    if let Some(rt) = options.rt {
        // The planner child keeps off the real-time tick's CPU (its threads inherit this).
        deburr::stream::rt::keep_off_cpu(planner.id() as i32, deburr::stream::rt::tick_cpu(rt));
    }
    let result = deburr::stream::run_controller(model, options, true);
    let planner_exit = match &result {
        Ok((report, _)) if report.finished => wait_for_planner(&mut planner),
        _ => {
            stop_child(&mut planner);
            PlannerExit::Failed("was stopped: the controller did not finish the job".into())
        }
    };
    let (report, totals) = result?;
    Ok((report, totals, planner_exit))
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
pub fn stop_child(child: &mut Child) {
    if let Ok(None) = child.try_wait() {
        let _ = child.kill();
    }
    let _ = child.wait();
}

/// The speed-check period of a dry run: the plan's dt when the stream runs faster than it.
pub fn dry_run_speed_check(period: Duration, dt: f64) -> Option<Duration> {
    let dt = Duration::from_secs_f64(dt);
    (period < dt).then(|| {
        eprintln!(
            "demo: dry run {:.1}x faster than real time: steps are checked against the speed limits over the plan's dt of {} ms",
            dt.as_secs_f64() / period.as_secs_f64(),
            dt.as_secs_f64() * 1000.0
        );
        dt
    })
}

/// What a run of both processes needs: the model, the job, its stream settings and the
/// controller's options (speed checks over the plan's dt when the stream runs faster).
pub struct TwoProcessJob {
    /// The robot model.
    pub model: RobotModel,
    /// The checked job.
    pub job: JobSpec,
    /// Service, lookahead, period and iceoryx2 config.
    pub stream: StreamConfig,
    /// The controller's options.
    pub options: ControllerOptions,
}

/// Resolves plan, service and controller options (flag > job config > default) for both processes.
pub fn two_process_job(
    plan: &PlanArgs,
    service: &ServiceArgs,
    controller: &ControllerArgs,
) -> Result<TwoProcessJob> {
    let (model, job) = plan.resolve()?;
    let stream = service.stream(&plan.resolve_config()?, controller.period_ms)?;
    let options = controller.options_for(&stream, dry_run_speed_check(stream.period(), job.dt))?;
    Ok(TwoProcessJob {
        model,
        job,
        stream,
        options,
    })
}

impl DemoCmd {
    /// Runs planner and controller for the whole job.
    pub fn run(self) -> Result<ExitCode> {
        let TwoProcessJob {
            model,
            job,
            stream,
            options,
        } = two_process_job(&self.plan, &self.service, &self.controller)?;
        let period = stream.period();
        eprintln!(
            "demo: {} setpoints at {} ms ({:.1} s) on {}",
            job.path.rows(),
            stream.period_ms,
            job.path.rows() as f64 * period.as_secs_f64(),
            options.namespace.as_str()
        );
        let (report, totals, planner_exit) = run_both(&self.plan, &stream, &model, &options)?;
        self.controller.write_outputs(&report, &totals)?;
        if !report.finished {
            bail!("the job did not finish: {}", report.ending);
        }
        match planner_exit {
            PlannerExit::Success => Ok(ExitCode::SUCCESS),
            PlannerExit::Failed(how) => bail!("the planner process {how}"),
        }
    }
}
