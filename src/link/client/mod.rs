//! The link client: a Stream Motion session with a FANUC robot over `fanuc_ucl`'s driver.
//!
//! [`RobotLink::connect`] starts the driver on the link thread, reads the protocol version and
//! the robot's velocity / acceleration / jerk tables (bounded in time), and measures the robot's
//! cycle; [`RobotLink::check_fit`] refuses a job whose motion exceeds the tighter of the robot's
//! and the model's limits; [`RobotLink::run`] refuses an approach longer than allowed, then
//! streams the approach and the job, one position per robot cycle, on a tick thread driven by
//! the robot's statuses, and ends with last-data, or stops and says why. See the parent
//! module's docs for the threads and queues.

mod error;
mod report;
mod threads;

pub use error::LinkError;

pub use report::{DriverCounts, LinkEnd, LinkOutcome, LinkReport};

use super::approach::{ApproachRequest, ApproachRouter, ApproachSummary};
use super::limits::{check_motion, AxisLimits, FitReport};
use super::session::{CycleSource, Session, SessionState, StatusView, READY_FOR_COMMANDS, SYSRDY};
use super::telemetry::{StatusEvent, Telemetry};
use crate::kinematics::{JointConvention, Joints, RobotModel, JOINTS};
use crossbeam::queue::ArrayQueue;
use std::net::IpAddr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};
use std::thread::{self, JoinHandle};
use std::time::{Duration, Instant};
mod address;
pub use address::{parse_robot_link, STMO_PORT};
use threads::{link_thread, tick_loop, Control, FromLink, LinkThreadEnd, Shared};

/// Commands the tick may be ahead of the link thread by.
const POSITION_QUEUE: usize = 64;

/// How the link is set up.
#[derive(Clone, Debug)]
pub struct LinkOptions {
    /// The robot controller's address (port 60015).
    pub robot: IpAddr,
    /// The robot's `$STMO.$START_MOVE` (1..=10); the driver models the robot's queue with it.
    pub start_move: u8,
    /// The approach's speed: percent of the (tighter) limits, in (0, 100].
    pub approach_pct: f64,
    /// Refuse to approach when a joint is farther than this from the job's first position
    /// (controller degrees); `None` = no limit.
    pub max_approach_deg: Option<f64>,
    /// Commands kept queued in the driver ahead of the robot (robot cycles); at least
    /// `start_move + 2` is used, since the driver refills up to `start_move` lost cycles at
    /// once from this queue, and answers the current one too.
    pub lead: u32,
    /// No status for this long: the robot went silent, stop.
    pub silence: Duration,
    /// How long the robot may take to answer the start packet.
    pub connect_timeout: Duration,
    /// How long reading the robot's limit tables may take (fanuc_ucl's own read has no bound).
    pub limits_timeout: Duration,
    /// The robot's cycle, if known; otherwise measured from its statuses.
    pub cycle: Option<Duration>,
    /// SCHED_FIFO priority (1-99) for the driver's I/O thread and the tick, if wanted.
    pub rt_priority: Option<u8>,
}

impl LinkOptions {
    /// The defaults for a robot at `robot`: START_MOVE 1, approach at 10 %, no approach limit,
    /// 3 commands ahead (START_MOVE + 2), 100 ms of silence, 2 s to answer, 3 s for the tables.
    pub fn new(robot: IpAddr) -> LinkOptions {
        LinkOptions {
            robot,
            start_move: 1,
            approach_pct: 10.0,
            max_approach_deg: None,
            lead: 3,
            silence: Duration::from_millis(100),
            connect_timeout: Duration::from_secs(2),
            limits_timeout: Duration::from_secs(3),
            cycle: None,
            rt_priority: None,
        }
    }
}

/// A Stream Motion link, connected and started, the robot's tables read; nothing commanded yet.
pub struct RobotLink {
    options: LinkOptions,
    convention: JointConvention,
    model_limits: AxisLimits,
    robot_limits: AxisLimits,
    cycle: Duration,
    version: u32,
    shared: Arc<Shared>,
    control: Option<mpsc::Sender<Control>>,
    thread: Option<JoinHandle<LinkThreadEnd>>,
    latest: Option<StatusEvent>,
    approach_cycles: u64,
    router: Option<ApproachRouter>,
    approach_summary: Option<ApproachSummary>,
}

impl RobotLink {
    /// Connects to the robot, starts Stream Motion, reads the protocol version and the limit
    /// tables, and measures the robot's cycle. Nothing is commanded.
    pub fn connect(model: &RobotModel, options: LinkOptions) -> Result<RobotLink, LinkError> {
        if !(1..=10).contains(&options.start_move) {
            return Err(LinkError::Options(format!(
                "--start-move {}: the robot's $STMO.$START_MOVE is 1 to 10",
                options.start_move
            )));
        }
        if !(options.approach_pct > 0.0 && options.approach_pct <= 100.0) {
            return Err(LinkError::Options(format!(
                "--approach-speed {}: accepted a percentage of the limits above 0 and up to 100",
                options.approach_pct
            )));
        }
        if let Some(p) = options.rt_priority {
            if !(1..=99).contains(&p) {
                return Err(LinkError::Options(format!(
                    "rt priority {p}: SCHED_FIFO priorities are 1 to 99"
                )));
            }
        }
        if let Some(max) = options.max_approach_deg {
            if !(max.is_finite() && max >= 0.0) {
                return Err(LinkError::Options(format!(
                    "--max-approach-deg {max}: accepted a number of degrees of 0 or more"
                )));
            }
        }
        let mut options = options;
        options.lead = options.lead.max(options.start_move as u32 + 2);
        let telemetry = Telemetry::new();
        let shared = Arc::new(Shared {
            telemetry: Arc::clone(&telemetry),
            positions: ArrayQueue::new(POSITION_QUEUE),
            outcome: ArrayQueue::new(1),
            abort: AtomicBool::new(false),
        });
        let (to_caller, from_link) = mpsc::channel();
        let (control, control_rx) = mpsc::channel();
        let thread = {
            let shared = Arc::clone(&shared);
            let options = options.clone();
            thread::Builder::new()
                .name("deburr-link".into())
                .spawn(move || link_thread(options, shared, to_caller, control_rx))
                .map_err(|e| LinkError::LinkThread(e.to_string()))?
        };
        let addr = options.robot;
        let wait = options.connect_timeout + Duration::from_secs(2);
        match from_link.recv_timeout(wait) {
            Ok(FromLink::Started) => {}
            Ok(FromLink::Failed(e)) => return Err(e),
            Ok(FromLink::Limits(_)) => {
                unreachable!("the link thread starts before it reads limits")
            }
            Err(_) => {
                return Err(LinkError::NoRobot {
                    addr,
                    secs: wait.as_secs_f64(),
                })
            }
        }
        let tables = match from_link.recv_timeout(options.limits_timeout) {
            Ok(FromLink::Limits(t)) => t,
            Ok(FromLink::Failed(e)) => return Err(e),
            Ok(FromLink::Started) => unreachable!("started once"),
            Err(_) => {
                // fanuc_ucl's read cannot be interrupted: leave its thread to end with the
                // process (it disconnects at once if the read ever returns).
                shared.abort.store(true, Ordering::Release);
                drop(control);
                return Err(LinkError::LimitsTimeout {
                    secs: options.limits_timeout.as_secs_f64(),
                    received: telemetry.limit_tables_received.load(Ordering::Relaxed),
                });
            }
        };
        let mut link = RobotLink {
            convention: model.convention,
            model_limits: AxisLimits::of_model(model),
            robot_limits: AxisLimits::of_tables(&tables),
            cycle: Duration::ZERO,
            version: telemetry.version(),
            shared,
            control: Some(control),
            thread: Some(thread),
            options,
            latest: None,
            approach_cycles: 0,
            router: None,
            approach_summary: None,
        };
        link.cycle = link.measure_cycle()?;
        Ok(link)
    }

    /// The Stream Motion protocol version the robot reported.
    pub fn protocol_version(&self) -> u32 {
        self.version
    }

    /// The robot's own limits: the smallest entry of each table (every Cartesian speed, with and
    /// without payload), the strictest the robot applies.
    pub fn robot_limits(&self) -> &AxisLimits {
        &self.robot_limits
    }

    /// The model's limits, per controller axis.
    pub fn model_limits(&self) -> &AxisLimits {
        &self.model_limits
    }

    /// The tighter of the robot's and the model's limits: what the job must fit in.
    pub fn limits(&self) -> AxisLimits {
        self.robot_limits.tighter(&self.model_limits)
    }

    /// The robot's cycle.
    pub fn cycle(&self) -> Duration {
        self.cycle
    }

    /// The robot's latest status (where the arm is now), if one came.
    pub fn latest_status(&mut self) -> Option<StatusView> {
        while let Some(ev) = self.shared.telemetry.next_status() {
            self.latest = Some(ev);
        }
        self.latest.map(|e| e.view)
    }

    /// The robot's cycle from its statuses: by the robot's own clock (the time stamps of 20
    /// consecutive statuses, per status), or where the stamps say nothing (standing still, or
    /// out of 0.5-100 ms a cycle) the median inter-arrival; rounded to 0.5 ms, or checked
    /// against the one given in the options. The robot's clock first: a host that runs this
    /// process late stretches arrivals (seen: statuses of an 8 ms robot 13.5 ms apart in the
    /// median on a loaded 2-core guest), and commands sized for a longer cycle than the robot's
    /// break its limits.
    fn measure_cycle(&mut self) -> Result<Duration, LinkError> {
        let deadline = Instant::now() + Duration::from_millis(500);
        let mut previous: Option<StatusEvent> = None;
        let mut first: Option<StatusEvent> = None;
        let mut intervals: Vec<u64> = Vec::with_capacity(256);
        while intervals.len() < 20 {
            while let Some(ev) = self.shared.telemetry.next_status() {
                if let Some(p) = previous {
                    if ev.view.seq == p.view.seq.wrapping_add(1) {
                        intervals.push(ev.received_ns.saturating_sub(p.received_ns));
                    }
                }
                first.get_or_insert(ev);
                previous = Some(ev);
                self.latest = Some(ev);
            }
            if intervals.len() >= 20 {
                break;
            }
            if Instant::now() > deadline {
                return Err(LinkError::Cycle(format!(
                    "the robot sent too few statuses to measure its cycle ({} intervals of consecutive statuses in 0.5 s after its tables; 20 are needed)",
                    intervals.len()
                )));
            }
            thread::sleep(Duration::from_millis(5));
        }
        let by_clock = first
            .zip(previous)
            .and_then(|(a, b)| b.view.cycle_since(&a.view));
        // The median: a host that runs late stretches some intervals and squeezes the next,
        // and leaves most of them alone.
        intervals.sort_unstable();
        let measured = by_clock.unwrap_or(intervals[intervals.len() / 2] as f64 / 1e9);
        match self.options.cycle {
            Some(given) => {
                let g = given.as_secs_f64();
                if (measured - g).abs() > 0.15 * g {
                    return Err(LinkError::Cycle(format!(
                        "the robot's statuses come every {:.3} ms, not every {:.3} ms as configured",
                        measured * 1e3,
                        g * 1e3
                    )));
                }
                Ok(given)
            }
            None => {
                let half_ms = (measured * 2000.0).round().max(1.0);
                Ok(Duration::from_secs_f64(half_ms / 2000.0))
            }
        }
    }

    /// Checks the job's motion (its positions at the robot's cycle, from job cycle 0, in the
    /// model's DH radians) against the tighter of the robot's and the model's limits, including
    /// the hold after its last position. Err names the derivative, the joint, the cycle and both
    /// limits.
    pub fn check_fit(
        &self,
        motion: impl IntoIterator<Item = Joints>,
    ) -> Result<FitReport, LinkError> {
        check_motion(&self.convention, &self.limits(), self.cycle, motion)
            .map_err(|(report, what)| self.too_fast(&report, what))
    }

    fn too_fast(&self, report: &FitReport, what: usize) -> LinkError {
        let names = ["velocity", "acceleration", "jerk"];
        let units = ["deg/s", "deg/s^2", "deg/s^3"];
        let ratios = [
            report.max_ratio.velocity,
            report.max_ratio.acceleration,
            report.max_ratio.jerk,
        ];
        let (axis, cycle) = report.worst_at[what];
        let pick = |l: &AxisLimits| [l.velocity[axis], l.acceleration[axis], l.jerk[axis]][what];
        let tight = pick(&self.limits());
        LinkError::TooFast(format!(
            "J{} {} reaches {:.3} x its limit {:.1} {} at job cycle {cycle} (robot's table {:.1}, model {:.1}); largest ratios velocity {:.3}, acceleration {:.3}, jerk {:.3}",
            axis + 1,
            names[what],
            ratios[what],
            tight,
            units[what],
            pick(&self.robot_limits),
            pick(&self.model_limits),
            ratios[0],
            ratios[1],
            ratios[2]
        ))
    }

    /// Stops the stream and closes the link without commanding anything.
    pub fn close(mut self) {
        self.shutdown();
    }

    fn shutdown(&mut self) {
        if let Some(control) = self.control.take() {
            let _ = control.send(Control::Close);
        }
        if let Some(thread) = self.thread.take() {
            thread.thread().unpark();
            let _ = thread.join();
        }
    }

    /// Has `router` decide the approach before anything moves (else it is the direct joint
    /// move): it is given where the arm is and the job's first position, and its refusal ends
    /// the run with nothing commanded.
    pub fn route_approach_with(&mut self, router: ApproachRouter) {
        self.router = Some(router);
    }

    /// Approaches the job's first position and streams the job from `source`, one position
    /// per robot cycle, ending with last-data; or refuses (nothing commanded) when the robot is
    /// not ready or the arm is farther from the start than `max_approach_deg`. Returns when the
    /// robot executed the last position, or the link stopped (the outcome says which and why).
    /// The tick runs on a thread of its own.
    pub fn run<S: CycleSource + Send + 'static>(
        mut self,
        source: S,
    ) -> Result<LinkOutcome, LinkError> {
        let session = self.begin(source)?;
        let link_thread = self.thread.as_ref().expect("connected").thread().clone();
        let tick = {
            let shared = Arc::clone(&self.shared);
            let silence = self.options.silence;
            let rt = self.options.rt_priority;
            thread::Builder::new()
                .name("deburr-link-tick".into())
                .spawn(move || tick_loop(session, &shared, link_thread, silence, rt))
                .map_err(|e| LinkError::LinkThread(e.to_string()))?
        };
        self.stream();
        let tick_end = tick
            .join()
            .map_err(|_| LinkError::LinkThread("the tick thread panicked".into()))?;
        self.end(tick_end)
    }

    /// As [`RobotLink::run`], with the tick on the calling thread (a source that must stay on
    /// the thread that made it, e.g. one holding iceoryx2 ports). SCHED_FIFO is asked for the
    /// calling thread only when `rt_priority` is set in the options (else it keeps its own).
    pub fn run_here<S: CycleSource>(mut self, source: S) -> Result<LinkOutcome, LinkError> {
        let session = self.begin(source)?;
        let link_thread = self.thread.as_ref().expect("connected").thread().clone();
        self.stream();
        let tick_end = tick_loop(
            session,
            &self.shared,
            link_thread,
            self.options.silence,
            self.options.rt_priority,
        );
        self.end(tick_end)
    }

    /// The checks before anything is commanded, and the session.
    fn begin<S: CycleSource>(&mut self, source: S) -> Result<Session<S>, LinkError> {
        let Some(status) = self.latest_status() else {
            self.shutdown();
            return Err(LinkError::LinkThread("no status from the robot".into()));
        };
        if status.bits & SYSRDY == 0 {
            self.shutdown();
            return Err(LinkError::NotReady {
                bits: status.bits,
                why: "SYSRDY cleared: e-stop or servo power off",
            });
        }
        if status.bits & READY_FOR_COMMANDS == 0 {
            self.shutdown();
            return Err(LinkError::NotReady {
                bits: status.bits,
                why: "ready-for-commands cleared",
            });
        }
        let limits = self.limits();
        let approach_limits = limits.scaled(self.options.approach_pct / 100.0);
        let (mut session, first) = Session::new(
            self.convention,
            source,
            &status,
            &approach_limits,
            limits,
            self.cycle,
            self.options.lead,
            self.options.start_move as u32,
        );
        if let Some(max) = self.options.max_approach_deg {
            let to = self.convention.to_controller_deg(&first.joints);
            let d: [f64; JOINTS] = std::array::from_fn(|i| (to[i] - status.joints_deg[i]).abs());
            if d.iter().any(|v| *v > max) {
                let distances = (0..JOINTS)
                    .map(|i| {
                        let mark = if d[i] > max { " (too far)" } else { "" };
                        format!("J{} {:.3} deg{mark}", i + 1, d[i])
                    })
                    .collect::<Vec<_>>()
                    .join(", ");
                self.shutdown();
                return Err(LinkError::TooFar { max, distances });
            }
        }
        if let Some(router) = self.router.as_mut() {
            let request = ApproachRequest {
                from_deg: status.joints_deg,
                to_deg: self.convention.to_controller_deg(&first.joints),
                limits: approach_limits,
                cycle: self.cycle,
            };
            let routed = router(&request).and_then(|r| {
                session.set_approach(r.approach)?;
                Ok(r.summary)
            });
            // The check took robot cycles: start from the robot's latest status, the arm still
            // where the approach starts.
            let routed = routed.and_then(|summary| {
                let now = self.latest_status().ok_or("no status from the robot")?;
                session.resync(&now)?;
                Ok(summary)
            });
            match routed {
                Ok(summary) => self.approach_summary = Some(summary),
                Err(why) => {
                    self.shutdown();
                    return Err(LinkError::ApproachRefused(why));
                }
            }
        }
        self.approach_cycles = session.approach().cycles();
        Ok(session)
    }

    /// Tells the link thread to stream.
    fn stream(&self) {
        if let Some(control) = &self.control {
            let _ = control.send(Control::Stream);
        }
        self.thread.as_ref().expect("connected").thread().unpark();
    }

    /// Waits for the link thread and puts the outcome together.
    fn end(mut self, tick_end: threads::TickEnd) -> Result<LinkOutcome, LinkError> {
        self.control.take();
        let link = self
            .thread
            .take()
            .expect("connected")
            .join()
            .map_err(|_| LinkError::LinkThread("the link thread panicked".into()))?;
        let state = tick_end.state;
        let finished = state == SessionState::Finished && link.link_end.is_none();
        let ending = match (link.link_end, state) {
            (Some(end), _) => end.to_string(),
            (None, SessionState::Finished) => {
                "finished: the robot executed the job's last position (last-data)".to_string()
            }
            (None, SessionState::Stopped(why)) => why.to_string(),
            (None, other) => format!("ended while {other:?}"),
        };
        // A pause of the tick past what the robot's queue holds explains an unfinished job
        // better than the robot's words for it.
        let queue_lasts = self.cycle * u32::from(self.options.start_move);
        let ending = if !finished
            && tick_end.longest_pause > queue_lasts.max(self.options.silence / 4)
        {
            format!(
                "{ending} (the host did not run this process for {} ms during the job, longer than the robot's queue of START_MOVE {} cycles lasts: a host stall)",
                tick_end.longest_pause.as_millis(),
                self.options.start_move
            )
        } else {
            ending
        };
        let counts = tick_end.counts;
        let report = LinkReport {
            protocol_version: self.version,
            cycle_us: self.cycle.as_micros() as u64,
            start_move: self.options.start_move,
            lead: self.options.lead,
            robot_cycles: counts.statuses,
            statuses_lost: counts.lost,
            statuses_stale: counts.stale,
            commands: counts.commands,
            approach_cycles: self.approach_cycles,
            approach: self.approach_summary.take(),
            commands_sent: self.shared.telemetry.commands_sent.load(Ordering::Relaxed),
            driver: link.stats.into(),
            commanded_max_ratio: tick_end.ratios,
            turnaround_ns: link.turnaround.summary(),
            cycle_time_ns: link.cycle_time.summary(),
            status_to_queued_ns: link.status_to_queued.summary(),
            tick_allocations: tick_end.allocations,
            tick_locks: tick_end.locks,
            tick_longest_pause_us: tick_end.longest_pause.as_micros() as u64,
            rt_refused: tick_end.rt_refused.or(link.rt_refused),
            finished,
            ending,
        };
        Ok(LinkOutcome {
            state,
            link_end: link.link_end,
            report,
            turnaround: link.turnaround,
            cycle_time: link.cycle_time,
            status_to_queued: link.status_to_queued,
        })
    }
}

impl Drop for RobotLink {
    fn drop(&mut self) {
        self.shutdown();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn robot_links_parse_and_other_ports_are_refused() {
        assert_eq!(
            parse_robot_link("stmo://192.168.0.10"),
            Ok("192.168.0.10".parse().unwrap())
        );
        assert_eq!(
            parse_robot_link("stmo://127.0.0.2:60015"),
            Ok("127.0.0.2".parse().unwrap())
        );
        let e = parse_robot_link("stmo://127.0.0.2:60016").unwrap_err();
        assert!(e.contains("port 60016") && e.contains("60015"), "{e}");
        let e = parse_robot_link("udp://127.0.0.2").unwrap_err();
        assert!(e.contains("stmo://ADDR"), "{e}");
        let e = parse_robot_link("stmo://robot.local").unwrap_err();
        assert!(e.contains("not an IP address"), "{e}");
    }
}
