//! The controller with a robot attached: the controller core's commanded motion streamed to a
//! FANUC robot over Stream Motion (`link`), one position per robot cycle, the robot's cycle the
//! clock.
//!
//! The order of a run, and why:
//!
//! 1. **The job, planned here.** The job the planner streams (the same job options) is planned
//!    in this process, and every row is checked against the controller's own stroke limits
//!    (`convention.first_outside_limits`).
//! 2. **The robot.** The link connects, reads the protocol version and the robot's limit tables
//!    and measures its cycle; the job is sampled at that cycle the way the controller core
//!    commands it at full feed ([`motion_at_cycle`]: its command stage, with the tighter of the
//!    robot's and the model's limits, from rest on the first row to the stop on the last), and
//!    that motion is checked against the tighter limits. A job that does not fit is refused here: nothing is commanded, and
//!    the controller's ports are not even opened (no planner delivers it anything).
//! 3. **The ports, and the first setpoint.** The controller core (with the tighter limits: its
//!    gate and its stop's bounds) ticks at the robot's cycle until it has taken seq 0; seq 0
//!    must be the checked job (its fingerprint and joints), else the run is refused before the
//!    arm moves.
//! 4. **Approach and stream.** The link approaches seq 0 (a jerk-limited joint move), then asks
//!    the job's position for each robot cycle: each ask is one controller-core tick at that
//!    cycle's motion time (so setpoints are consumed as the plan time advances, at the robot's
//!    pace, whatever the drift between host and robot clocks), its command converted and queued
//!    for the robot. While the core holds (an underrun, a feed override, a refusal's stop) its
//!    held position is commanded every cycle. When the core's run ends (the job's end, or any
//!    other ending once the arm is at rest) that position goes out with last-data.
//! 5. **A robot that fails** (an e-stop, not-ready, silence, sends failing) ends the link: the
//!    controller stops commanding, and the run ends with `ending_code` `robot_link` naming the
//!    reason.
//!
//! The tick runs on the calling thread ([`RobotLink::run_here`]): each robot status wakes it;
//! the core's tick, the conversion and the queue to the link thread allocate nothing.

use super::controller::{controller_report, ending_text};
use super::runtime::ControllerRuntime;
use crate::job::{JobSpec, Planner};
use crate::kinematics::{Joints, RobotModel, JOINTS};
use crate::link::client::{LinkError, LinkOptions, LinkOutcome, RobotLink};
use crate::link::limits::AxisLimits;
use crate::link::session::{CyclePosition, CycleSource, StatusView};
use crate::report::mcap::Recorder;
use crate::report::motion::MotionLog;
use crate::report::stream::{ControllerReport, ReporterTotals};
use crate::stream::controller::{run_tick, ControllerOptions, ControllerRun, TickSubscriber};
use crate::stream::controller_core::{
    CommandStage, ControllerConfig, ControllerCore, Ending, RobotStatus, TickInput, TickRecord,
};
use crate::stream::feed::FeedListener;
use crate::stream::feedback::FeedbackRelay;
use crate::stream::signals;
use crossbeam::queue::ArrayQueue;
use deburr_ipc::Setpoint;
use deburr_ipc::{monotonic_ns, IpcError, Ticker};
use std::time::Duration;

/// The robot a controller streams to, and the job it checks against the robot first.
#[derive(Clone, Debug)]
pub struct LinkJob {
    /// How to connect (the robot's address, `$START_MOVE`, the approach).
    pub options: LinkOptions,
    /// The job the planner streams (the same job options), checked against the robot's tables
    /// before anything moves.
    pub job: JobSpec,
    /// The approach's collision check and route (`approach_route`); `None`: the direct joint
    /// move, unchecked.
    pub approach_check: Option<super::approach_route::ApproachCheck>,
}

/// Why a controller with a robot did not run. Nothing was commanded in any of these.
#[derive(Debug, thiserror::Error)]
pub enum LinkRunError {
    /// The link did not start, or refused the job (too fast, too far, not ready).
    #[error(transparent)]
    Link(#[from] LinkError),
    /// The controller's ports could not be opened.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// The job could not be planned here for the check.
    #[error("the job could not be planned for the robot check: {0}")]
    Plan(String),
    /// A row of the job is outside the controller's stroke limits.
    #[error("the job leaves the robot controller's joint stroke at row {row}: J{joint} at {value_deg:.3} deg (the model's [controller] limits); refused before the start, nothing was commanded")]
    OutsideStroke {
        /// The row.
        row: usize,
        /// The joint, 1-based.
        joint: usize,
        /// Its value in the controller's convention, degrees.
        value_deg: f64,
    },
    /// The job's motion at the robot's cycle collides (or comes closer than the margin).
    #[error("the job's motion at the robot's cycle collides: {0}; refused before the start, nothing was commanded")]
    Collision(crate::geometry::Collision),
    /// The stream is not the job that was checked.
    #[error("the planner streams another job than the one checked against the robot ({0}); start the controller with the planner's job options; refused before the start, nothing was commanded")]
    NotTheJob(String),
}

/// The model with its speed, acceleration and jerk limits brought down to `limits` (per
/// controller axis, joint i is axis i, as [`AxisLimits::of_model`] takes them).
pub fn tightened_model(model: &RobotModel, limits: &AxisLimits) -> RobotModel {
    let mut m = model.clone();
    for (i, j) in m.joints.iter_mut().enumerate() {
        j.max_speed = j.max_speed.min(limits.velocity[i].to_radians());
        j.max_accel = j.max_accel.min(limits.acceleration[i].to_radians());
        j.max_jerk = j.max_jerk.min(limits.jerk[i].to_radians());
    }
    m
}

/// The job's motion at the robot's cycle as the controller core commands it at full feed with
/// the stream on time: its command stage for `model` (the same reserve, time scale and C2
/// interpolant) given the rows as they are wanted and advanced every `cycle`, from rest on row
/// 0 to rest on the last (the end of a job is a stop on its last setpoint).
pub fn motion_at_cycle(
    model: &RobotModel,
    rows: &[Joints],
    dt: f64,
    cycle: Duration,
) -> Vec<Joints> {
    let cycle_ns = cycle.as_nanos().max(1) as u64;
    let job_cycles = rows.len() as f64 * dt / cycle.as_secs_f64();
    let mut out = Vec::with_capacity(job_cycles as usize + 64);
    let mut stage = CommandStage::new(model, dt, 1.0);
    let total = rows.len() as u64;
    let mut next = 0usize;
    // A stop takes a few seconds at most; far past that, something is wrong: end the sample.
    let most = (job_cycles * 4.0) as u64 + 100_000;
    for k in 0..most {
        while next < rows.len() && stage.wants() {
            let mut sp = Setpoint {
                seq: next as u64,
                total_rows: total,
                joints: std::array::from_fn(|i| rows[next][i]),
                ..Setpoint::default()
            };
            sp.set_end_of_job(next + 1 == rows.len());
            sp.set_stream_start(next == 0);
            stage.take(&sp);
            next += 1;
        }
        let Some(c) = stage.advance(k * cycle_ns) else {
            break;
        };
        out.push(Joints::from(c.joints));
        if stage.finished() {
            break;
        }
    }
    out
}

/// Now, ns since the Unix epoch (the link's receive times are on that clock).
fn unix_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

/// What the tick keeps between robot cycles, read back after the run.
struct TickState {
    /// When the status that asks for the next ticks arrived (ns since the Unix epoch).
    status_unix_ns: u64,
    ending: Option<Ending>,
    lost_records: u64,
    ticks: u64,
    last: [f64; JOINTS],
    /// The robot's newest status not yet in a tick's record.
    status: Option<RobotStatus>,
}

/// The controller core as the link's source of positions: one core tick per robot cycle.
struct CoreSource<'a> {
    core: &'a mut ControllerCore,
    subscriber: &'a TickSubscriber,
    relay: &'a FeedbackRelay,
    feed: &'a FeedListener,
    records: &'a ArrayQueue<TickRecord>,
    cycle_ns: u64,
    state: &'a mut TickState,
}

impl CoreSource<'_> {
    /// One core tick at robot cycle `self.state.ticks`: the commanded position, and whether the
    /// run ended.
    fn tick(&mut self) -> CyclePosition {
        let input = TickInput {
            index: self.state.ticks,
            time_ns: monotonic_ns(),
            // The tick's lateness: the robot's status received to this tick run.
            lateness_ns: match self.state.status_unix_ns {
                0 => 0,
                at => unix_ns().saturating_sub(at),
            },
            skipped: 0,
            announced_consumed: self.relay.announced_consumed(),
            motion_time_ns: self.state.ticks.saturating_mul(self.cycle_ns),
            feed_percent: self.feed.latest(),
        };
        self.state.ticks += 1;
        let (out, took_at_ns) =
            run_tick(self.core, input, self.subscriber, signals::stop_requested());
        // Announced before the arm is commanded past it (the link sends it `lead` cycles on).
        let took = out.record.consumed.map(|_| took_at_ns);
        self.relay.handoff(out.feedback, took);
        let mut record = out.record;
        record.robot = self.state.status.take();
        if self.records.push(record).is_err() {
            self.state.lost_records += 1;
        }
        if let Some(c) = out.command {
            self.state.last = c.joints;
        }
        if out.ending.is_some() {
            self.state.ending = out.ending;
        }
        CyclePosition {
            joints: Joints::from(self.state.last),
            last: self.state.ending.is_some(),
        }
    }
}

impl CycleSource for CoreSource<'_> {
    fn status_received(&mut self, received_unix_ns: u64, status: &StatusView) {
        self.state.status_unix_ns = received_unix_ns;
        self.state.status = Some(RobotStatus {
            seq: status.seq,
            bits: status.bits,
            joints_deg: status.joints_deg,
            received_unix_ns,
        });
    }

    fn position(&mut self, k: u64) -> CyclePosition {
        if k == 0 || self.state.ending.is_some() {
            // Job cycle 0 is seq 0, where the core rests (taken before the approach); after the
            // run's end nothing more is asked (the last position went out with last-data).
            return CyclePosition {
                joints: Joints::from(self.state.last),
                last: self.state.ending.is_some(),
            };
        }
        self.tick()
    }
}

/// Runs a whole controller streaming to a robot (see the module docs). Returns the report
/// (with its `link` section) and the reporter's totals (with `recording`, the MCAP recorder,
/// to be finished with the report); Err when the run was refused before anything was
/// commanded.
pub fn run_linked_controller(
    model: &RobotModel,
    options: &ControllerOptions,
    link: &LinkJob,
    status_line: bool,
    recording: Option<Recorder>,
) -> Result<(ControllerReport, ReporterTotals, Option<LinkOutcome>), LinkRunError> {
    // 1. The job, planned here.
    let mut rows: Vec<Joints> = Vec::with_capacity(link.job.path.rows() as usize);
    for planned in Planner::new(model, link.job) {
        if !planned.is_good() {
            return Err(LinkRunError::Plan(format!(
                "the reach fails at row {} ({})",
                planned.row,
                planned.outcome.status.as_str()
            )));
        }
        rows.push(planned.outcome.joints);
    }
    for (row, q) in rows.iter().enumerate() {
        if let Some((joint, value_deg)) = model.convention.first_outside_limits(q) {
            return Err(LinkRunError::OutsideStroke {
                row,
                joint: joint + 1,
                value_deg,
            });
        }
    }
    // 2. The robot: its tables, its cycle, the fit.
    let mut robot = RobotLink::connect(model, link.options.clone())?;
    if let Some(check) = &link.approach_check {
        robot.route_approach_with(super::approach_route::approach_router(model, check));
    }
    let cycle = robot.cycle();
    let tight = tightened_model(model, &robot.limits());
    let motion = motion_at_cycle(&tight, &rows, link.job.dt, cycle);
    robot.check_fit(motion.iter().copied())?;
    if let Some(check) = &link.approach_check {
        super::approach_route::check_job_motion(check, &motion, cycle.as_secs_f64(), link.job.dt)
            .map_err(LinkRunError::Collision)?;
    }
    let fingerprint = link.job.fingerprint(model);
    let first_row = rows[0];
    drop(motion);
    drop(rows);

    // 3. The ports, the reporter, the feedback and feed threads.
    let cycle_ns = u64::try_from(cycle.as_nanos()).unwrap_or(u64::MAX).max(1);
    let motion_log = MotionLog::new(&tight, cycle.as_secs_f64(), options.keep_commanded);
    // From here on every return ends the runtime's threads (its drop guard).
    let runtime = ControllerRuntime::start(options, motion_log, status_line, recording)?;
    let mut core = ControllerCore::new(
        &tight,
        ControllerConfig {
            period_ns: cycle_ns,
            lookahead: options.lookahead,
            speed_check_period_s: link.job.dt,
            idle_timeout_ns: u64::try_from(options.idle_timeout.as_nanos()).unwrap_or(u64::MAX),
            controller_id: std::process::id(),
            feed_percent: options.feed_percent,
        },
    );
    let mut state = TickState {
        status_unix_ns: 0,
        ending: None,
        lost_records: 0,
        ticks: 0,
        last: first_row.into(),
        status: None,
    };

    // The first setpoint: core ticks at the robot's cycle (the arm not commanded yet).
    let mut ticker = Ticker::new(cycle);
    let mut refused: Option<LinkRunError> = None;
    let mut source = CoreSource {
        core: &mut core,
        subscriber: &runtime.subscriber,
        relay: runtime.relay(),
        feed: runtime.feed(),
        records: &runtime.queue,
        cycle_ns,
        state: &mut state,
    };
    while source.core.stage().command().is_none() && source.state.ending.is_none() {
        ticker.wait();
        source.tick();
    }
    if let Some(first) = source.core.stage().command() {
        let got = Joints::from(first.joints);
        let seen = source.core.feedback().job_fingerprint;
        if seen != fingerprint {
            refused = Some(LinkRunError::NotTheJob(format!(
                "job fingerprint {seen:#018x}, checked {fingerprint:#018x}"
            )));
        } else if (got - first_row).amax() > 1e-9 {
            refused = Some(LinkRunError::NotTheJob(format!(
                "seq 0 is {:.3e} rad from the checked job's first row",
                (got - first_row).amax()
            )));
        }
    }

    // 4. Approach and stream (unless refused or the core ended before the first setpoint).
    let outcome = if refused.is_none() && source.state.ending.is_none() {
        match robot.run_here(source) {
            Ok(o) => Some(o),
            Err(e) => {
                refused = Some(e.into());
                None
            }
        }
    } else {
        robot.close();
        None
    };
    let rt_outcome = runtime.rt.clone();
    let done = runtime.finish();
    let totals = done.totals;
    if let Some(e) = refused {
        return Err(e);
    }

    // 5. The report.
    let robot_failed = outcome.as_ref().is_some_and(|o| !o.finished());
    let ending = state.ending.clone().unwrap_or(Ending::Interrupted);
    let run = ControllerRun {
        ending: ending.clone(),
        rt: rt_outcome,
        lost_records: state.lost_records,
        tick_loop_allocations: outcome.as_ref().and_then(|o| o.report.tick_allocations),
        tick_loop_locks: outcome.as_ref().and_then(|o| o.report.tick_locks),
        period_ns: cycle_ns,
        feedback: done.feedback,
        feed: done.feed,
        reserve: core.stage().reserve(),
        motion_dt_s: cycle.as_secs_f64(),
    };
    let mut report = controller_report(&run, &totals, options);
    if let Some(o) = &outcome {
        if robot_failed {
            report.finished = false;
            report.ending = format!(
                "robot link: {}; the controller stopped commanding",
                o.report.ending
            );
            report.ending_code = "robot_link".into();
        } else if state.ending.is_none() {
            report.ending = ending_text(&ending, &totals, options);
        }
        report.link = Some(crate::report::LinkSection::new(
            &o.report,
            &o.cycle_time,
            &o.turnaround,
            &o.status_to_queued,
        ));
    }
    Ok((report, totals, outcome))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tighter_limits_come_down_and_never_up() {
        let model = RobotModel::m16ib();
        let mut robot = AxisLimits::of_model(&model);
        robot.velocity[3] /= 2.0;
        robot.jerk[0] *= 3.0;
        let tight = tightened_model(&model, &robot);
        assert!((tight.joints[3].max_speed - model.joints[3].max_speed / 2.0).abs() < 1e-12);
        assert_eq!(tight.joints[0].max_jerk, model.joints[0].max_jerk);
        assert_eq!(tight.joints[1].max_accel, model.joints[1].max_accel);
    }

    #[test]
    fn the_motion_at_the_robots_cycle_runs_from_the_first_row_to_a_stop_on_the_last() {
        // 80 rows 40 ms apart at a constant 0.025 rad/s: the job ends in motion.
        let rows: Vec<Joints> = (0..80)
            .map(|k| Joints::from_element(k as f64 * 0.001))
            .collect();
        let model = RobotModel::m16ib();
        let m = motion_at_cycle(&model, &rows, 0.04, Duration::from_millis(8));
        // 79 periods of 40 ms at 8 ms would be 395 cycles at the feed; the stop takes longer.
        assert!(m.len() > 396, "{}", m.len());
        assert_eq!(m[0], rows[0]);
        assert_eq!(*m.last().unwrap(), rows[79], "it ends on the last row");
        // Forward only, and at rest at the end: the last steps a small part of the cruise's.
        let step = |i: usize| m[i + 1][0] - m[i][0];
        assert!((0..m.len() - 1).all(|i| step(i) >= -1e-15));
        let cruise = step(m.len() / 2);
        assert!(cruise > 1e-4, "{cruise}");
        assert!(
            step(m.len() - 2) < cruise * 1e-3,
            "{} of {cruise}",
            step(m.len() - 2)
        );
    }
}
