//! The link client: a Stream Motion session with a FANUC robot over `fanuc_ucl`'s driver.
//!
//! [`RobotLink::connect`] starts the driver on the link thread, reads the protocol version and
//! the robot's velocity / acceleration / jerk tables (bounded in time), and measures the robot's
//! cycle; [`RobotLink::check_fit`] refuses a job whose motion exceeds the tighter of the robot's
//! and the model's limits; [`RobotLink::run`] refuses an approach longer than allowed, then
//! streams the approach and the job, one position per robot cycle, on a tick thread driven by
//! the robot's statuses, and ends with last-data, or stops and says why. See the parent
//! module's docs for the threads and queues.

use super::limits::{AxisLimits, MaxRatios, MotionCheck};
use super::session::{
    Command, CycleSource, Session, SessionCounts, SessionState, StatusView, READY_FOR_COMMANDS,
    SYSRDY,
};
use super::telemetry::{StatusEvent, Telemetry};
use crate::alloc_count::thread_allocations;
use crate::kinematics::{JointConvention, Joints, RobotModel, JOINTS};
use crate::report::latency::{Latencies, LatencySummary};
use crossbeam::queue::ArrayQueue;
use fanuc_ucl::joints::{JointFormat, JointTemplate};
use fanuc_ucl::stmo::proto::MotionCommandPacket;
use fanuc_ucl::stmo::{JointMovementLimits, StmoStats, StreamMotionDriver, StreamMotionError};
use serde::Serialize;
use std::net::IpAddr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};
use std::thread::{self, JoinHandle, Thread};
use std::time::{Duration, Instant};

/// The only port `fanuc_ucl`'s client sends to: the robot's Stream Motion port.
pub const STMO_PORT: u16 = 60015;

/// Commands the tick may be ahead of the link thread by.
const POSITION_QUEUE: usize = 64;

/// Statuses the tick waits for before it starts counting its allocations (warm-up).
const TICK_WARMUP_STATUSES: u64 = 20;

/// Parses `stmo://ADDR` or `stmo://ADDR:60015` (an IP address) into the robot's address.
pub fn parse_robot_link(text: &str) -> Result<IpAddr, String> {
    let accepted = "accepted: stmo://ADDR or stmo://ADDR:60015 with ADDR an IP address, e.g. stmo://192.168.0.10";
    let rest = text
        .strip_prefix("stmo://")
        .ok_or_else(|| format!("`{text}` is not a robot link; {accepted}"))?;
    if let Ok(ip) = rest.parse::<IpAddr>() {
        return Ok(ip);
    }
    let addr = rest
        .parse::<std::net::SocketAddr>()
        .map_err(|_| format!("`{text}`: `{rest}` is not an IP address; {accepted}"))?;
    if addr.port() != STMO_PORT {
        return Err(format!(
            "`{text}`: port {} is not the Stream Motion port {STMO_PORT}, the only one fanuc_ucl's client sends to; {accepted}",
            addr.port()
        ));
    }
    Ok(addr.ip())
}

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
        }
    }
}

/// Why the link did not start, or refused the job. Nothing was commanded in any of these.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    /// A setting is out of range.
    #[error("{0}")]
    Options(String),
    /// The driver could not open its socket or thread.
    #[error("cannot open the Stream Motion link to {addr}:{STMO_PORT}: {detail}")]
    Connect {
        /// The robot's address.
        addr: IpAddr,
        /// What failed.
        detail: String,
    },
    /// No version reply to the start packet.
    #[error("no robot answered at {addr}:{STMO_PORT} within {secs} s (is the controller's Stream Motion program (J519) running, and the address right?)")]
    NoRobot {
        /// The robot's address.
        addr: IpAddr,
        /// How long we waited.
        secs: f64,
    },
    /// The limit tables did not all come in time.
    #[error("the robot's velocity/acceleration/jerk tables did not all arrive within {secs} s ({received} of 18 replies)")]
    LimitsTimeout {
        /// The bound.
        secs: f64,
        /// Replies that came.
        received: u64,
    },
    /// The robot's cycle could not be measured or does not match the one given.
    #[error("{0}")]
    Cycle(String),
    /// The robot does not take commands.
    #[error("the robot is not ready for commands (status bits {bits:#06b}: {why}); nothing was commanded")]
    NotReady {
        /// Its status bits.
        bits: u8,
        /// Which bit.
        why: &'static str,
    },
    /// The job's motion exceeds the limits.
    #[error(
        "the job is too fast for this robot; refused before the start, nothing was commanded: {0}"
    )]
    TooFast(String),
    /// The arm is farther from the job's start than the approach may go.
    #[error("the arm is too far from the job's first position to approach it (--max-approach-deg {max}): {distances}; nothing was commanded")]
    TooFar {
        /// The allowed distance.
        max: f64,
        /// Each joint's distance, in words.
        distances: String,
    },
    /// The link thread ended unexpectedly.
    #[error("the link thread ended: {0}")]
    LinkThread(String),
}

/// What the link thread found that ended the stream (besides the session's own ending).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LinkEnd {
    /// Sends failed several cycles in a row (fanuc_ucl marked the connection errored).
    SendFailed,
    /// The driver's I/O thread is gone.
    DriverGone,
    /// The driver's queue ran empty mid-stream and it held the arm dead for a cycle.
    FellBehind {
        /// Hold fillers sent mid-stream.
        fillers: u64,
    },
}

impl std::fmt::Display for LinkEnd {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LinkEnd::SendFailed => write!(f, "commands could not be sent to the robot (several cycles in a row)"),
            LinkEnd::DriverGone => write!(f, "the Stream Motion driver's I/O thread ended"),
            LinkEnd::FellBehind { fillers } => write!(
                f,
                "the link fell behind the robot: the driver held the arm dead for {fillers} cycle(s) (its queue ran empty mid-stream)"
            ),
        }
    }
}

/// The link's counters and histograms, for the report.
#[derive(Clone, Debug, Default, Serialize)]
pub struct LinkReport {
    /// Stream Motion protocol version the robot reported.
    pub protocol_version: u32,
    /// The robot's cycle, microseconds.
    pub cycle_us: u64,
    /// `$START_MOVE` told to the driver.
    pub start_move: u8,
    /// Commands kept ahead.
    pub lead: u32,
    /// Robot cycles the session saw (statuses, in order).
    pub robot_cycles: u64,
    /// Statuses lost (gaps in the sequence).
    pub statuses_lost: u64,
    /// Statuses that came out of date.
    pub statuses_stale: u64,
    /// Positions produced (approach and job).
    pub commands: u64,
    /// Of those, the approach's.
    pub approach_cycles: u64,
    /// Motion commands on the wire (the driver's refills and fillers included).
    pub commands_sent: u64,
    /// The driver's counters.
    pub driver: DriverCounts,
    /// Largest velocity, acceleration and jerk ratios of the commanded motion (against the
    /// tighter of robot and model limits, at the robot's cycle).
    pub commanded_max_ratio: MaxRatios,
    /// Status received to the command for its cycle sent, ns.
    pub turnaround_ns: LatencySummary,
    /// Status inter-arrival (the robot's cycle as seen here), ns.
    pub cycle_time_ns: LatencySummary,
    /// Heap allocations on the tick thread after warm-up (None without the counting allocator).
    pub tick_allocations: Option<u64>,
    /// The job's last position was executed.
    pub finished: bool,
    /// How the link ended, in words.
    pub ending: String,
}

/// `fanuc_ucl`'s driver counters that matter here.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct DriverCounts {
    /// Statuses it never received.
    pub lost_statuses: u64,
    /// Cycles it did not answer one by one.
    pub missed_status_cycles: u64,
    /// Commands it sent to refill lost cycles.
    pub catchup_commands: u64,
    /// Statuses it ignored as stale.
    pub stale_statuses: u64,
    /// Hold fillers mid-stream (the queue ran empty: a dead stop).
    pub mid_stream_fillers: u64,
    /// Hold fillers outside a stream.
    pub idle_holds: u64,
    /// Times it believes the robot's queue ran dry.
    pub underruns: u64,
    /// Sends that failed.
    pub send_failures: u64,
    /// Cycles it left unanswered because it believed the robot's queue full.
    pub overflow_skips: u64,
    /// Sends it retried.
    pub send_retries: u64,
}

impl From<StmoStats> for DriverCounts {
    fn from(s: StmoStats) -> Self {
        DriverCounts {
            lost_statuses: s.lost_statuses,
            missed_status_cycles: s.missed_status_cycles,
            catchup_commands: s.catchup_commands,
            stale_statuses: s.stale_statuses,
            mid_stream_fillers: s.mid_stream_fillers,
            idle_holds: s.idle_holds,
            underruns: s.underruns,
            send_failures: s.send_failures,
            overflow_skips: s.overflow_skips,
            send_retries: s.send_retries,
        }
    }
}

/// How a run ended.
pub struct LinkOutcome {
    /// The session's final state (Finished, or Stopped with the reason).
    pub state: SessionState,
    /// What the link thread found, if it ended the stream.
    pub link_end: Option<LinkEnd>,
    /// Counters and histograms.
    pub report: LinkReport,
    /// The turnaround histogram.
    pub turnaround: Latencies,
    /// The status inter-arrival histogram.
    pub cycle_time: Latencies,
}

impl LinkOutcome {
    /// The job's last position was executed.
    pub fn finished(&self) -> bool {
        self.state == SessionState::Finished && self.link_end.is_none()
    }
}

/// The worst of each derivative over a job at the robot's cycle.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct FitReport {
    /// Largest ratios against the tighter limits.
    pub max_ratio: MaxRatios,
    /// (axis 0-based, job cycle) of the largest velocity, acceleration, jerk ratio.
    pub worst_at: [(usize, u64); 3],
    /// Job cycles checked.
    pub cycles: u64,
}

enum Control {
    Stream,
    Close,
}

enum FromLink {
    Started,
    Limits(JointMovementLimits),
    Failed(LinkError),
}

/// Shared between the tick, the link thread and the caller while streaming.
struct Shared {
    telemetry: Arc<Telemetry>,
    positions: ArrayQueue<Command>,
    outcome: ArrayQueue<SessionState>,
    abort: AtomicBool,
}

/// What the link thread hands back.
struct LinkThreadEnd {
    link_end: Option<LinkEnd>,
    stats: StmoStats,
    turnaround: Latencies,
    cycle_time: Latencies,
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
            robot_limits: robot_limits(&tables),
            cycle: Duration::ZERO,
            version: telemetry.version(),
            shared,
            control: Some(control),
            thread: Some(thread),
            options,
            latest: None,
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

    /// The robot's cycle from its statuses: the mean inter-arrival over those received so far,
    /// rounded to 0.5 ms (or checked against the one given in the options).
    fn measure_cycle(&mut self) -> Result<Duration, LinkError> {
        let deadline = Instant::now() + Duration::from_millis(500);
        let mut first: Option<StatusEvent> = None;
        let mut last: Option<StatusEvent> = None;
        loop {
            while let Some(ev) = self.shared.telemetry.next_status() {
                first.get_or_insert(ev);
                last = Some(ev);
            }
            if let (Some(a), Some(b)) = (first, last) {
                if b.view.seq.wrapping_sub(a.view.seq) >= 10 {
                    break;
                }
            }
            if Instant::now() > deadline {
                return Err(LinkError::Cycle(
                    "the robot sent too few statuses to measure its cycle (fewer than 10 in 0.5 s after its tables)".into(),
                ));
            }
            thread::sleep(Duration::from_millis(5));
        }
        let (a, b) = (first.expect("measured"), last.expect("measured"));
        self.latest = Some(b);
        let cycles = b.view.seq.wrapping_sub(a.view.seq) as f64;
        let measured = (b.received_ns.saturating_sub(a.received_ns)) as f64 / cycles / 1e9;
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
        fit(&self.convention, &self.limits(), self.cycle, motion)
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

    /// Approaches the job's first position and streams the job from `source`, one position
    /// per robot cycle, ending with last-data; or refuses (nothing commanded) when the robot is
    /// not ready or the arm is farther from the start than `max_approach_deg`. Returns when the
    /// robot executed the last position, or the link stopped (the outcome says which and why).
    pub fn run<S: CycleSource + 'static>(mut self, source: S) -> Result<LinkOutcome, LinkError> {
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
        let (session, first) = Session::new(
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
        let approach_cycles = session.approach().cycles();
        let link_thread = self.thread.as_ref().expect("connected").thread().clone();
        let tick = {
            let shared = Arc::clone(&self.shared);
            let silence = self.options.silence;
            thread::Builder::new()
                .name("deburr-link-tick".into())
                .spawn(move || tick_loop(session, &shared, link_thread, silence))
                .map_err(|e| LinkError::LinkThread(e.to_string()))?
        };
        if let Some(control) = &self.control {
            let _ = control.send(Control::Stream);
        }
        self.thread.as_ref().expect("connected").thread().unpark();
        let tick_end = tick.join();
        self.control.take();
        let link = self.thread.take().expect("connected").join();
        let (tick_end, link) = match (tick_end, link) {
            (Ok(t), Ok(l)) => (t, l),
            _ => return Err(LinkError::LinkThread("a link thread panicked".into())),
        };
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
            approach_cycles,
            commands_sent: self.shared.telemetry.commands_sent.load(Ordering::Relaxed),
            driver: link.stats.into(),
            commanded_max_ratio: tick_end.ratios,
            turnaround_ns: link.turnaround.summary(),
            cycle_time_ns: link.cycle_time.summary(),
            tick_allocations: tick_end.allocations,
            finished,
            ending,
        };
        Ok(LinkOutcome {
            state,
            link_end: link.link_end,
            report,
            turnaround: link.turnaround,
            cycle_time: link.cycle_time,
        })
    }
}

impl Drop for RobotLink {
    fn drop(&mut self) {
        self.shutdown();
    }
}

/// The job's fit against `limits`: Ok, or the report and which derivative (0 velocity,
/// 1 acceleration, 2 jerk) is over.
fn fit(
    convention: &JointConvention,
    limits: &AxisLimits,
    cycle: Duration,
    motion: impl IntoIterator<Item = Joints>,
) -> Result<FitReport, (FitReport, usize)> {
    let mut motion = motion.into_iter();
    let Some(first) = motion.next() else {
        return Ok(FitReport {
            max_ratio: MaxRatios::default(),
            worst_at: [(0, 0); 3],
            cycles: 0,
        });
    };
    let start = convention.to_controller_deg(&first);
    let mut check = MotionCheck::new(*limits, cycle.as_secs_f64(), start);
    let mut worst = [(0.0f64, 0usize, 0u64); 3];
    let mut k = 0u64;
    let mut last = start;
    let note = |k: u64, r: super::limits::CycleRatios, worst: &mut [(f64, usize, u64); 3]| {
        for (w, (ratio, axis)) in worst.iter_mut().zip([r.velocity, r.acceleration, r.jerk]) {
            if ratio > w.0 || ratio.is_nan() {
                *w = (ratio, axis, k);
            }
        }
    };
    for q in motion {
        k += 1;
        last = convention.to_controller_deg(&q);
        let r = check.push(last);
        note(k, r, &mut worst);
    }
    // The robot holds the last position afterwards: the stop must be within the limits too.
    for extra in 1..=3 {
        let r = check.push(last);
        note(k + extra, r, &mut worst);
    }
    let report = FitReport {
        max_ratio: MaxRatios {
            velocity: worst[0].0,
            acceleration: worst[1].0,
            jerk: worst[2].0,
        },
        worst_at: [
            (worst[0].1, worst[0].2),
            (worst[1].1, worst[1].2),
            (worst[2].1, worst[2].2),
        ],
        cycles: k + 1,
    };
    match worst.iter().position(|w| !(w.0 <= 1.0 + 1e-9)) {
        None => Ok(report),
        Some(what) => Err((report, what)),
    }
}

/// The robot's tables as axis limits: the smallest entry of each (every Cartesian speed, with and
/// without payload), the strictest the robot applies anywhere.
fn robot_limits(tables: &JointMovementLimits) -> AxisLimits {
    let pick = |i: usize, f: &dyn Fn(&fanuc_ucl::stmo::JointMovementLimit) -> f64| {
        tables.joints[i].as_ref().map_or(f64::INFINITY, f)
    };
    let strictest = |t: &fanuc_ucl::stmo::AxisMotionConstraint| {
        t.no_payload
            .iter()
            .chain(t.max_payload.iter())
            .map(|v| *v as f64)
            .filter(|v| *v > 0.0)
            .fold(f64::INFINITY, f64::min)
    };
    AxisLimits {
        velocity: std::array::from_fn(|i| pick(i, &|j| strictest(&j.velocity))),
        acceleration: std::array::from_fn(|i| pick(i, &|j| strictest(&j.acceleration))),
        jerk: std::array::from_fn(|i| pick(i, &|j| strictest(&j.jerk))),
    }
}

/// What the tick hands back.
struct TickEnd {
    state: SessionState,
    counts: SessionCounts,
    ratios: MaxRatios,
    allocations: Option<u64>,
}

/// The tick: woken by each robot status (the driver's thread unparks it), runs the session and
/// hands its commands to the link thread. No allocation, lock, log or I/O in the loop.
fn tick_loop<S: CycleSource>(
    mut session: Session<S>,
    shared: &Shared,
    link: Thread,
    silence: Duration,
) -> TickEnd {
    let telemetry = &shared.telemetry;
    telemetry.set_tick(thread::current());
    let mut push = |c: Command| shared.positions.push(c).is_ok();
    let mut state = session.start(&mut push);
    link.unpark();
    let mut last_status = Instant::now();
    let mut seen = 0u64;
    let mut counted_from: Option<u64> = None;
    let running = |s: SessionState| matches!(s, SessionState::Running | SessionState::Ending);
    while running(state) {
        let mut any = false;
        while let Some(ev) = telemetry.next_status() {
            any = true;
            seen += 1;
            last_status = Instant::now();
            state = session.on_status(&ev.view, &mut push);
            if !running(state) {
                break;
            }
        }
        if any {
            link.unpark();
            if seen >= TICK_WARMUP_STATUSES && counted_from.is_none() {
                counted_from = thread_allocations();
            }
        }
        if running(state) && last_status.elapsed() > silence {
            state = session.on_silence(last_status.elapsed());
        }
        if shared.abort.load(Ordering::Acquire) {
            break;
        }
        if running(state) {
            thread::park_timeout(silence / 8);
        }
    }
    let allocations = counted_from.and_then(|from| thread_allocations().map(|now| now - from));
    let _ = shared.outcome.push(state);
    link.unpark();
    TickEnd {
        state,
        counts: session.counts(),
        ratios: session.commanded_ratios(),
        allocations,
    }
}

/// The link thread: owns the driver (which allocates per batch and runs its own I/O thread),
/// connects and reads the tables, then turns the tick's commands into batches for the driver
/// and keeps its status channel drained, until the session ends or the link fails.
fn link_thread(
    options: LinkOptions,
    shared: Arc<Shared>,
    to_caller: mpsc::Sender<FromLink>,
    control: mpsc::Receiver<Control>,
) -> LinkThreadEnd {
    let addr = options.robot;
    let mut end = LinkThreadEnd {
        link_end: None,
        stats: StmoStats::default(),
        turnaround: Latencies::new(),
        cycle_time: Latencies::new(),
    };
    let mut driver = StreamMotionDriver::new_with_telemetry(
        addr,
        options.start_move,
        false,
        shared.telemetry.sink(),
    );
    // fanuc_ucl picks a free local port and then binds it: another process may take it between
    // the two, so try a few times.
    let mut connected = Err(StreamMotionError::NotConnected);
    for _ in 0..5 {
        connected = driver.connect(&[], &[]);
        if connected.is_ok() {
            break;
        }
        thread::sleep(Duration::from_millis(20));
    }
    if let Err(e) = connected {
        let _ = to_caller.send(FromLink::Failed(LinkError::Connect {
            addr,
            detail: e.to_string(),
        }));
        return end;
    }
    if driver.start(options.connect_timeout.as_secs_f32()).is_err() {
        let _ = to_caller.send(FromLink::Failed(LinkError::NoRobot {
            addr,
            secs: options.connect_timeout.as_secs_f64(),
        }));
        driver.disconnect();
        return end;
    }
    let _ = to_caller.send(FromLink::Started);
    match driver.fetch_movement_limits(0) {
        Ok(tables) => {
            let _ = to_caller.send(FromLink::Limits(tables));
        }
        Err(e) => {
            let _ = to_caller.send(FromLink::Failed(LinkError::Connect {
                addr,
                detail: format!("reading the limit tables: {e}"),
            }));
            driver.disconnect();
            return end;
        }
    }
    // Wait for the caller's decision, keeping fanuc_ucl's status channel drained.
    loop {
        if shared.abort.load(Ordering::Acquire) {
            driver.disconnect();
            return end;
        }
        match control.recv_timeout(Duration::from_millis(10)) {
            Ok(Control::Stream) => break,
            Ok(Control::Close) | Err(mpsc::RecvTimeoutError::Disconnected) => {
                driver.disconnect();
                end.stats = driver.stats();
                return end;
            }
            Err(mpsc::RecvTimeoutError::Timeout) => driver.refresh(),
        }
    }
    let mut batch: Vec<MotionCommandPacket> = Vec::with_capacity(16);
    let mut stream_over = false;
    loop {
        while let Some(c) = shared.positions.pop() {
            let mut packet = MotionCommandPacket::try_from_joints(
                JointFormat::FanucDeg,
                JointTemplate::SIX,
                c.deg,
            )
            .expect("six joint values make a joint command");
            packet.set_last_command(c.last);
            batch.push(packet);
            stream_over |= c.last;
        }
        if !batch.is_empty() {
            let commands = std::mem::replace(&mut batch, Vec::with_capacity(16));
            if driver.command_motion_with(commands, !stream_over).is_err() {
                end.link_end = Some(LinkEnd::DriverGone);
            }
        }
        driver.refresh();
        while let Some(ns) = shared.telemetry.next_turnaround() {
            end.turnaround.record(ns);
        }
        while let Some(ns) = shared.telemetry.next_cycle_time() {
            end.cycle_time.record(ns);
        }
        let stats = driver.stats();
        if end.link_end.is_none() {
            if driver.has_connection_errored() {
                end.link_end = Some(LinkEnd::SendFailed);
            } else if !driver.is_connected() {
                end.link_end = Some(LinkEnd::DriverGone);
            } else if stats.mid_stream_fillers > 0 {
                end.link_end = Some(LinkEnd::FellBehind {
                    fillers: stats.mid_stream_fillers,
                });
            }
        }
        if end.link_end.is_some() {
            shared.abort.store(true, Ordering::Release);
        }
        if shared.outcome.pop().is_some() {
            break;
        }
        thread::park_timeout(Duration::from_millis(2));
    }
    driver.disconnect();
    end.stats = driver.stats();
    end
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

    #[test]
    fn a_job_over_a_limit_names_the_derivative_joint_and_cycle() {
        let limits = AxisLimits::of_model(&RobotModel::m16ib());
        let dt = Duration::from_millis(8);
        // J5 at 400 deg/s for 20 cycles after a gentle start: over its 340 deg/s.
        let mut q = Joints::zeros();
        let mut rows = vec![q];
        for k in 1..200u32 {
            let v = 400f64.to_radians() * (k.min(100) as f64 / 100.0);
            q[4] += v * 0.008;
            rows.push(q);
        }
        let (report, what) = fit(&JointConvention::IDENTITY, &limits, dt, rows).unwrap_err();
        assert_eq!(what, 0);
        assert_eq!(report.worst_at[0].0, 4);
        assert!(report.max_ratio.velocity > 1.1, "{report:?}");
        // A slow ramp fits, its stop included.
        let rows: Vec<Joints> = (0..500)
            .map(|k| {
                let x = k as f64 / 499.0;
                Joints::from([
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                    0.2 * (0.5 - 0.5 * (std::f64::consts::PI * x).cos()),
                    0.0,
                ])
            })
            .collect();
        let ok = fit(&JointConvention::IDENTITY, &limits, dt, rows).unwrap();
        assert!(ok.max_ratio.jerk < 1.0 && ok.cycles == 500, "{ok:?}");
    }
}
