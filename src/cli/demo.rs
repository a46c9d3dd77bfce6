//! `deburr demo`: the main job on its defaults. Starts the planner as a child process and runs
//! the controller in the foreground for the whole job, then prints the report
//! (`deburr::app::two_process` does the run) and, beside the streamed reach, the same job's
//! reach solved offline in this process right after the stream.

use super::common::PlanArgs;
use super::stream_args::{ControllerArgs, LinkArgs, ServiceArgs};
use anyhow::{bail, Context, Result};
use clap::Args;
use deburr::app::{
    self, PlannerChild, PlannerReportFile, RobotEnd, RunJob, RunRobot, TwoProcessRun,
};
use deburr::config::StreamConfig;
use deburr::job::JobSpec;
use deburr::kinematics::RobotModel;
use deburr::offline;
use deburr::report::mcap::Recorder;
use deburr::report::ControllerReport;
use deburr::report::PlannerExit;
use deburr::stream::ControllerOptions;
use deburr::stream::PlannerError;
use std::process::ExitCode;
use std::time::Duration;

/// Options of `deburr demo`.
#[derive(Args)]
pub struct DemoCmd {
    #[command(flatten)]
    plan: PlanArgs,
    #[command(flatten)]
    service: ServiceArgs,
    #[command(flatten)]
    controller: ControllerArgs,
    /// The planner's low-water mark: solve a burst once fewer than N solved setpoints wait to be
    /// sent (`deburr planner --refill-below`) [default: half the lookahead].
    #[arg(long, value_name = "N")]
    refill_below: Option<usize>,
    #[command(flatten)]
    robot: RobotArgs,
}

/// The robot of `demo` and `soak`: none, the emulator as a third process, or a robot's link.
#[derive(Args, Clone, Debug)]
pub struct RobotArgs {
    /// Stream to the robot emulator (`deburr robot-sim`), started as a third process on a
    /// loopback address; its cycle drives the controller's tick.
    #[arg(long, conflicts_with = "robot_link")]
    pub robot_sim: bool,
    /// The emulator's cycle with --robot-sim, ms.
    #[arg(long, value_name = "MS", default_value_t = 8.0)]
    pub sim_cycle_ms: f64,
    #[command(flatten)]
    pub link: LinkArgs,
}

/// Runs planner and controller (`deburr::app::run_with_robot`), streaming to the robot `robot`
/// says (none, the emulator, a robot's link), the controller's ticks recorded by `recording`
/// (`--record FILE.mcap`).
pub fn run_two_process(
    plan: &PlanArgs,
    child: &PlannerChild,
    tp: &TwoProcessJob,
    robot: &RobotArgs,
    recording: Option<Recorder>,
) -> Result<(TwoProcessRun, Option<RobotEnd>)> {
    let cfg = plan.resolve_config()?;
    let choice = if robot.robot_sim {
        RunRobot::Emulator {
            cycle_ms: robot.sim_cycle_ms,
            robot: cfg.robot_source(),
            link: robot.link.options_for(&cfg, [127, 0, 0, 1].into()),
        }
    } else {
        match robot.link.options(&cfg)? {
            Some(options) => RunRobot::Link(options),
            None => RunRobot::None,
        }
    };
    let approach_check = match choice {
        RunRobot::None => None,
        _ => Some(robot.link.approach.check(&cfg, &tp.model, &tp.job)?),
    };
    let run = RunJob {
        model: &tp.model,
        job: tp.job,
        stream: &tp.stream,
        options: &tp.options,
        approach_check,
    };
    Ok(app::run_with_robot(child, &run, &choice, recording)?)
}

/// The planner child for these plan options: this executable, the options as given.
pub fn planner_child(plan: &PlanArgs) -> Result<PlannerChild> {
    let exe = std::env::current_exe()
        .context("cannot find the deburr executable to start the planner")?;
    Ok(PlannerChild {
        exe,
        plan_args: plan_arguments(plan),
    })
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
    if let Some(v) = plan.timing {
        push("--timing", v.to_string());
    }
    if let Some(v) = plan.feed_mm_s {
        push("--feed-mm-s", v.to_string());
    }
    if let Some([x, y, z]) = plan.block_centre {
        // One argument: a negative coordinate must not read as a flag.
        args.push(format!("--block-centre={x},{y},{z}").into());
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

/// The speed-check period of a dry run (the plan's dt when the stream runs faster than it),
/// said on stderr.
fn dry_run_speed_check(period: Duration, dt: f64) -> Option<Duration> {
    let check = app::dry_run_speed_check(period, dt);
    if let Some(dt) = check {
        eprintln!(
            "demo: dry run {:.1}x faster than real time: steps are checked against the speed limits over the plan's dt of {} ms",
            dt.as_secs_f64() / period.as_secs_f64(),
            dt.as_secs_f64() * 1000.0
        );
    }
    check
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

/// One line comparing the streamed reach's p50 with the same job's reach solved offline (as
/// `deburr plan` solves it, back to back) in this process right after the stream.
fn offline_beside_streamed(model: &RobotModel, job: JobSpec, report: &ControllerReport) -> String {
    let streamed = report.histograms.solve_ns.summary;
    match offline::plan(model, job, |_| {}) {
        Ok(plan) => {
            let offline = plan.solve.summary();
            format!(
                "reach solve p50     streamed {:.2} us, offline {:.2} us (the same job solved back to back in this process after the stream): {:.2}x; streamed p99.9 {:.2} us",
                streamed.p50 as f64 / 1000.0,
                offline.p50 as f64 / 1000.0,
                streamed.p50 as f64 / offline.p50.max(1) as f64,
                streamed.p999 as f64 / 1000.0,
            )
        }
        Err(e) => format!("reach solve offline: not measured ({e})"),
    }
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
        if let Some(n) = self.refill_below {
            if !(1..=stream.lookahead).contains(&n) {
                bail!(PlannerError::InvalidRefillMark {
                    refill_below: n as u64,
                    lookahead: stream.lookahead as u64,
                });
            }
        }
        let mut child = planner_child(&self.plan)?;
        if let Some(n) = self.refill_below {
            child.plan_args.push("--refill-below".into());
            child.plan_args.push(n.to_string().into());
        }
        let planner_report = PlannerReportFile::attach(&mut child);
        eprintln!(
            "demo: {} setpoints at {} ms ({:.1} s) on {}",
            job.path.rows(),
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
        let (
            TwoProcessRun {
                report,
                mut totals,
                planner: planner_exit,
            },
            robot,
        ) = run_two_process(&self.plan, &child, &tp, &self.robot, recording)?;
        self.controller.outputs().write(&report, &mut totals)?;
        if let (Some(dir), Some(Some(outcome))) = (
            &self.controller.hgrm_dir,
            robot.as_ref().map(|r| r.outcome.as_ref()),
        ) {
            deburr::app::write_link_hgrm(dir, outcome)?;
        }
        if let Some(line) = planner_report.bursts_line() {
            println!("{line}");
        }
        println!("{}", offline_beside_streamed(&tp.model, tp.job, &report));
        if !report.finished {
            bail!("the job did not finish: {}", report.ending);
        }
        match planner_exit {
            PlannerExit::Success => Ok(ExitCode::SUCCESS),
            PlannerExit::Failed(how) => bail!("the planner process {how}"),
        }
    }
}
