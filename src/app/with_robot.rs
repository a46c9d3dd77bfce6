//! A two-process run with its robot: none (the controller's own tick), a robot's link, or the
//! robot emulator started here as a third process on a loopback address, its files in a
//! temporary folder of its own, removed after the run. What `deburr demo` and `deburr soak` run.

use super::approach_route::ApproachCheck;
use super::link_controller::LinkJob;
use super::robot_sim_child::{SimChild, SimEnd, SimSetup};
use super::two_process::{run_both, run_both_linked, PlannerChild, TwoProcessError, TwoProcessRun};
use crate::config::StreamConfig;
use crate::job::{JobSpec, Planner};
use crate::kinematics::RobotModel;
use crate::link::client::{LinkOptions, LinkOutcome};
use crate::report::mcap::Recorder;
use crate::stream::controller::ControllerOptions;
use std::path::PathBuf;
use std::time::Duration;

/// The robot a two-process run streams to.
#[derive(Clone, Debug)]
pub enum RunRobot {
    /// No robot: the controller ticks on its own period.
    None,
    /// A robot's link, at the address in the options.
    Link(LinkOptions),
    /// The robot emulator, started for the run; the link's options with its address replaced
    /// by the emulator's.
    Emulator {
        /// The emulator's cycle, ms (1 or more: a FANUC controller runs at 8, 4 or 2).
        cycle_ms: f64,
        /// The model the emulator emulates (a file or a built-in name).
        robot: PathBuf,
        /// The link's options (its robot address is the emulator's).
        link: LinkOptions,
    },
}

/// The job of a two-process run, as both processes run it.
pub struct RunJob<'a> {
    /// The robot model.
    pub model: &'a RobotModel,
    /// The checked job.
    pub job: JobSpec,
    /// Service, lookahead, period and iceoryx2 config.
    pub stream: &'a StreamConfig,
    /// The controller's options.
    pub options: &'a ControllerOptions,
    /// With a robot: the approach's collision check and route (`None`: the direct joint move,
    /// unchecked).
    pub approach_check: Option<ApproachCheck>,
}

/// What a run with a robot left besides the controller's report.
pub struct RobotEnd {
    /// The link's outcome (None: refused before the stream).
    pub outcome: Option<LinkOutcome>,
    /// The emulator's report and record, with the emulator.
    pub sim: Option<SimEnd>,
}

/// Why a run with the emulator could not start.
#[derive(Debug, thiserror::Error)]
pub enum RobotRunError {
    /// The run itself failed.
    #[error(transparent)]
    Run(#[from] TwoProcessError),
    /// A bad emulator cycle.
    #[error(
        "--sim-cycle-ms {0}: accepted a cycle of 1 ms or more (a FANUC controller: 8, 4 or 2)"
    )]
    SimCycle(f64),
    /// The job has no row to start the emulated arm at.
    #[error("the job has no row")]
    EmptyJob,
    /// The emulator's folder could not be made.
    #[error("a directory for the emulator's files: {path}: {source}", path = .path.display())]
    Folder {
        /// The folder.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// The emulator did not start.
    #[error("{0}")]
    Sim(String),
}

/// Runs the planner `child` and the controller here, streaming to `robot`, the controller's
/// ticks recorded by `recording`. The emulator, if asked for, starts at the job's first row (in
/// its controller's degrees) and is ended and its summary printed after the run.
pub fn run_with_robot(
    child: &PlannerChild,
    run: &RunJob,
    robot: &RunRobot,
    recording: Option<Recorder>,
) -> Result<(TwoProcessRun, Option<RobotEnd>), RobotRunError> {
    let (link, cycle_ms, sim_robot) = match robot {
        RunRobot::None => {
            let r = run_both(child, run.stream, run.model, run.options, recording)?;
            return Ok((r, None));
        }
        RunRobot::Link(options) => (options.clone(), None, None),
        RunRobot::Emulator {
            cycle_ms,
            robot,
            link,
        } => (link.clone(), Some(*cycle_ms), Some(robot.clone())),
    };
    let dir = std::env::temp_dir().join(format!("deburr-robot-sim-{}", std::process::id()));
    let sim = match cycle_ms {
        None => None,
        Some(cycle_ms) => {
            if !(cycle_ms.is_finite() && cycle_ms >= 1.0) {
                return Err(RobotRunError::SimCycle(cycle_ms));
            }
            let first = Planner::new(run.model, run.job)
                .next()
                .ok_or(RobotRunError::EmptyJob)?
                .outcome
                .joints;
            std::fs::create_dir_all(&dir).map_err(|source| RobotRunError::Folder {
                path: dir.clone(),
                source,
            })?;
            let setup = SimSetup {
                exe: child.exe.clone(),
                robot: sim_robot,
                cycle_ms,
                start_move: link.start_move,
                start_deg: run.model.convention.to_controller_deg(&first),
                dir: dir.clone(),
            };
            match SimChild::start(&setup) {
                Ok(s) => Some(s),
                Err(e) => {
                    let _ = std::fs::remove_dir_all(&dir);
                    return Err(RobotRunError::Sim(e));
                }
            }
        }
    };
    let link = LinkJob {
        options: LinkOptions {
            robot: sim.as_ref().map_or(link.robot, |s| s.addr),
            ..link
        },
        job: run.job,
        approach_check: run.approach_check.clone(),
    };
    let result = run_both_linked(child, run.stream, run.model, run.options, &link, recording);
    let sim_end = sim.map(|s| s.finish(Duration::from_secs(5)));
    if let Some(end) = &sim_end {
        eprintln!("{}", end.summary);
    }
    if sim_end.is_some() {
        let _ = std::fs::remove_dir_all(&dir);
    }
    let (r, outcome) = result?;
    Ok((
        r,
        Some(RobotEnd {
            outcome,
            sim: sim_end,
        }),
    ))
}
