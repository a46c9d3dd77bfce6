//! The controller's protocol as a plain state machine: no iceoryx2, no clock, no allocation, no
//! log. The tick loop ([`super::controller`]) feeds it and carries out what it returns; the unit
//! tests feed it scripted setpoints.
//!
//! One tick, as the loop drives it:
//!
//! 1. [`ControllerCore::begin_tick`] with the tick's number and time (on the caller's clock: the
//!    ticker's today, a robot's cycle later) and how far the published feedback has got.
//! 2. Before the job has started, [`ControllerCore::wants_buffer_state`]: the loop says whether the
//!    ring holds a setpoint ([`ControllerCore::buffer_state`]), for the prefill.
//! 3. While [`ControllerCore::wants_setpoint`], the loop takes the ring's oldest setpoint and
//!    offers it ([`ControllerCore::offer`]), or says the ring is empty
//!    ([`ControllerCore::ring_empty`]) or the transport failed
//!    ([`ControllerCore::transport_failed`]).
//! 4. [`ControllerCore::end_tick`] returns a [`TickOutput`]: what to command, the record for the
//!    reporter (what was consumed, counted), the feedback to publish, and whether the job ended.
//!
//! The rules it keeps:
//!
//! - **Prefill.** The first setpoint of a job waits in the ring for up to 500 ms (at most half the
//!   lookahead's worth of ticks) so that the first ticks do not run it dry.
//! - **Start.** Before the job has started, only a setpoint flagged `stream_start` may begin it;
//!   anything else was meant for a controller that went away and is dropped without using the
//!   tick.
//! - **Order.** Once started, exactly the next sequence number is accepted: an earlier one is a
//!   duplicate (dropped, counted, without using the tick), a later one is a gap (a fault).
//! - **The braking reserve.** Accepted setpoints enter the [`CommandStage`]: the arm is commanded
//!   a reserve behind them, along the plan at a time scale (the feed in normal running), and
//!   the core takes a setpoint only on ticks the reserve wants one (one per tick at most; at a
//!   lower feed, fewer). Consumed setpoints stay exactly the plan, once each, in order.
//! - **Refusal.** A setpoint the gate refuses ([`super::gate`]) ends the run: the motion stops
//!   within the limits on the reserve, then the run ends in a fault, or, on a failed end-of-job
//!   marker, in the planner's abort.
//! - **Underrun.** A tick whose reserve wanted a setpoint and found the ring empty is an
//!   underrun (counted). The motion slows only when the reserve comes down to the braking
//!   distance: then it stops on the path, rests, and when the reserve is full again ramps back
//!   up (the records say which ticks were slowed and which held).
//! - **Feedback before the next take.** Each take is announced in feedback before the next take:
//!   the loop says, with each tick, how many takes the newest *published* feedback covers, and a
//!   tick whose previous take is not yet covered does not take (a `feedback_hold`, not an
//!   underrun; the motion goes on from the reserve). So at most one take is ever unconfirmed,
//!   and the planner's accounting (see [`super::planner_core`]) never mistakes a live,
//!   conforming controller for one that took setpoints silently. Feedback's
//!   `last_executed_seq` is the last setpoint the commanded motion has reached, announced in the
//!   tick's feedback before the arm is commanded past it.
//! - **Feed override.** The tick's input carries the operator's newest feed (1..100 %); the
//!   scale ramps to it within the limits.
//! - **End.** The run finishes when the commanded motion reaches the end-of-job setpoint. Every
//!   other ending (a refusal, a signal, a transport failure, no setpoint for the idle timeout)
//!   first brings the motion to rest within the limits, then ends the run.
//!
//! The clock: each tick gives its time on the caller's clock (`time_ns`, for the prefill and
//! the idle timeout) and its motion time (`motion_time_ns`, the commanded motion's clock: a
//! robot's cycle, or one plan period per tick in a dry run).

mod command;
#[cfg(test)]
mod motion_tests;
#[cfg(test)]
mod tests;

pub use command::{
    Command, CommandStage, MotionState, ReserveInfo, StopReason, PLAN_ACCEL_JERK_SHARE,
    PLAN_SPEED_SHARE,
};

use super::gate::{Rejection, SetpointGate, Verdict};
use crate::kinematics::RobotModel;
use deburr_ipc::{ControllerFeedback, ControllerState, IpcError, Setpoint, NO_SEQ_CONSUMED};

/// How long the first setpoint waits in the ring before the job starts (at most half the
/// lookahead's worth of ticks).
pub const PREFILL_NS: u64 = 500_000_000;

/// The settings of a controller core.
#[derive(Clone, Copy, Debug)]
pub struct ControllerConfig {
    /// Tick period, ns.
    pub period_ns: u64,
    /// Capacity of the ring (the lookahead).
    pub lookahead: usize,
    /// Time over which a step is checked against the joint speed and acceleration limits
    /// (normally the period), s; also the plan's time between setpoints in motion time.
    pub speed_check_period_s: f64,
    /// The feed the run starts at, % (1..=100).
    pub feed_percent: u8,
    /// Give up after this long without consuming a setpoint, ns.
    pub idle_timeout_ns: u64,
    /// The controller's id in its feedback (the process id).
    pub controller_id: u32,
}

/// One tick as the loop sees it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TickInput {
    /// Tick number from 0 (ticks skipped by an overrun count too).
    pub index: u64,
    /// The tick's time on the caller's clock, ns (the ticker's deadline).
    pub time_ns: u64,
    /// Wake-up minus deadline, ns.
    pub lateness_ns: u64,
    /// Ticks skipped before this one (their deadlines had passed when the loop asked).
    pub skipped: u64,
    /// `consumed` of the newest feedback that has been published (by the feedback thread).
    pub announced_consumed: u64,
    /// The commanded motion's time at this tick, ns: real time, or one plan period per tick in
    /// a dry run (a robot link gives its cycle's).
    pub motion_time_ns: u64,
    /// The operator's newest feed override, % (`None`: none given since the start).
    pub feed_percent: Option<u8>,
}

/// What one tick did, handed to the reporter.
#[derive(Clone, Copy, Debug, Default)]
pub struct TickRecord {
    /// Tick number from 0.
    pub tick: u64,
    /// Wake-up minus deadline, ns.
    pub lateness_ns: u64,
    /// Ticks skipped before this one (their deadlines had passed when the loop asked).
    pub skipped: u64,
    /// The setpoint taken this tick.
    pub consumed: Option<Setpoint>,
    /// Consumption minus publish time of the taken setpoint, ns.
    pub age_ns: u64,
    /// No valid setpoint while the job runs: the last good one is held.
    pub underrun: bool,
    /// The previous take was not yet announced in published feedback: the tick held instead of
    /// taking.
    pub feedback_hold: bool,
    /// Duplicates dropped this tick.
    pub duplicates: u32,
    /// A refused setpoint: its sequence number and why.
    pub rejected: Option<(u64, Rejection)>,
    /// The tick's motion time, ns.
    pub motion_time_ns: u64,
    /// What the arm is told this tick (`None` before the first setpoint).
    pub command: Option<Command>,
    /// What the commanded motion does.
    pub motion: MotionState,
    /// The feed aimed at, %.
    pub feed_percent: u8,
    /// The feed changed this tick (an override took effect).
    pub feed_changed: bool,
    /// The scale arrived at the feed this tick, after a change or a stop.
    pub feed_reached: bool,
    /// The feedback this tick hands to the feedback thread to publish (for the recording).
    pub feedback: ControllerFeedback,
    /// With a robot attached: the robot's status this tick answers (filled in by the link's
    /// loop, never by the core; once per status).
    pub robot: Option<RobotStatus>,
}

/// A robot's status as a linked controller's tick saw it (the link's loop fills it in).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RobotStatus {
    /// The robot's cycle counter.
    pub seq: u32,
    /// Its status bits (Stream Motion's: ready for commands 0x01, SYSRDY 0x04, in motion 0x08).
    pub bits: u8,
    /// Its joint positions, the controller's degrees.
    pub joints_deg: [f64; 6],
    /// When it was received, ns since the Unix epoch.
    pub received_unix_ns: u64,
}

/// How the run ended.
#[derive(Clone, Debug, PartialEq)]
pub enum Ending {
    /// The end-of-job setpoint was consumed.
    Finished,
    /// The planner ended the job with a failure marker at this seq.
    PlannerAborted {
        /// Sequence number of the marker.
        seq: u64,
        /// Why the planner's reach failed.
        why: Rejection,
    },
    /// A setpoint was refused: the arm was stopped on the reserve.
    Fault {
        /// Sequence number of the refused setpoint.
        seq: u64,
        /// Why it was refused.
        why: Rejection,
    },
    /// No setpoint for the idle timeout (while one was wanted).
    IdleTimeout {
        /// Whether any setpoint was consumed before.
        started: bool,
    },
    /// The transport failed.
    Ipc(IpcError),
    /// SIGINT or SIGTERM.
    Interrupted,
}

impl Ending {
    /// The machine-readable code of the ending (the report's `ending_code`).
    pub fn code(&self) -> &'static str {
        match self {
            Ending::Finished => "finished",
            Ending::PlannerAborted { .. } => "planner_aborted",
            Ending::Fault { .. } => "refused",
            Ending::IdleTimeout { started: false } => "no_planner",
            Ending::IdleTimeout { started: true } => "planner_gone",
            Ending::Ipc(_) => "transport_failure",
            Ending::Interrupted => "interrupted",
        }
    }

    /// Every code [`Ending::code`] can return.
    pub const CODES: [&'static str; 7] = [
        "finished",
        "planner_aborted",
        "refused",
        "no_planner",
        "planner_gone",
        "transport_failure",
        "interrupted",
    ];
}

/// What one tick decided.
#[derive(Clone, Debug)]
pub struct TickOutput {
    /// What to command (`None` before the first setpoint).
    pub command: Option<Command>,
    /// What to record and report.
    pub record: TickRecord,
    /// The feedback to publish (its `publish_time_ns` is stamped by the publisher).
    pub feedback: ControllerFeedback,
    /// Set when the run is over.
    pub ending: Option<Ending>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    /// Between ticks (or after the end).
    Idle,
    /// Not started: waiting to hear whether the ring holds a setpoint.
    BufferState,
    /// Taking: the next offered setpoint is judged.
    Taking,
    /// This tick is decided; only `end_tick` remains.
    Decided,
}

/// The controller's state machine.
pub struct ControllerCore {
    gate: SetpointGate,
    command: CommandStage,
    period_ns: u64,
    prefill_ticks: u64,
    idle_timeout_ns: u64,
    feedback: ControllerFeedback,
    primed_since: Option<u64>,
    idle_since_ns: Option<u64>,
    phase: Phase,
    input: TickInput,
    record: TickRecord,
    /// The tick's reserve wanted a setpoint.
    wanted: bool,
    /// How the run will end, once the motion is at rest.
    pending: Option<Ending>,
    feed_percent: u8,
    /// The scale has been at the feed since it last changed (or stopped).
    feed_settled: bool,
    ended: bool,
}

impl ControllerCore {
    /// A core for `model` (the gate's limits), before its first tick.
    pub fn new(model: &RobotModel, config: ControllerConfig) -> Self {
        let period_ns = config.period_ns.max(1);
        let feed_percent = config.feed_percent.clamp(1, 100);
        ControllerCore {
            gate: SetpointGate::new(model, config.speed_check_period_s),
            command: CommandStage::new(
                model,
                config.speed_check_period_s,
                f64::from(feed_percent) / 100.0,
            ),
            period_ns,
            prefill_ticks: PREFILL_NS
                .div_ceil(period_ns)
                .min(config.lookahead as u64 / 2),
            idle_timeout_ns: config.idle_timeout_ns,
            feedback: ControllerFeedback {
                controller_id: config.controller_id,
                ..ControllerFeedback::default()
            },
            primed_since: None,
            idle_since_ns: None,
            phase: Phase::Idle,
            input: TickInput::default(),
            record: TickRecord::default(),
            wanted: false,
            pending: None,
            feed_percent,
            feed_settled: true,
            ended: false,
        }
    }

    /// The command stage (the braking reserve and the time scale).
    pub fn stage(&self) -> &CommandStage {
        &self.command
    }

    /// The feed aimed at, %.
    pub fn feed_percent(&self) -> u8 {
        self.feed_percent
    }

    /// Whether a setpoint has been accepted (the job has started).
    pub fn started(&self) -> bool {
        self.gate.expected_seq().is_some()
    }

    /// The feedback of the last finished tick (or the initial one: waiting, nothing consumed).
    pub fn feedback(&self) -> ControllerFeedback {
        self.feedback
    }

    /// Starts a tick.
    pub fn begin_tick(&mut self, input: TickInput) {
        debug_assert!(!self.ended, "a tick after the end of the run");
        self.input = input;
        self.idle_since_ns
            .get_or_insert(input.time_ns.saturating_sub(self.period_ns));
        self.record = TickRecord {
            tick: input.index,
            lateness_ns: input.lateness_ns,
            skipped: input.skipped,
            motion_time_ns: input.motion_time_ns,
            ..TickRecord::default()
        };
        if let Some(percent) = input.feed_percent {
            let percent = percent.clamp(1, 100);
            if percent != self.feed_percent {
                self.feed_percent = percent;
                self.command.set_feed(f64::from(percent) / 100.0);
                self.record.feed_changed = true;
                self.feed_settled = false;
            }
        }
        self.wanted = false;
        let taking = self.pending.is_none() && self.command.wants();
        self.phase = if input.announced_consumed < self.feedback.consumed {
            // The previous take is not announced yet: taking another would leave two
            // unconfirmed. No take this tick.
            self.record.feedback_hold = true;
            Phase::Decided
        } else if !self.started() && self.pending.is_none() {
            Phase::BufferState
        } else if taking {
            self.wanted = true;
            Phase::Taking
        } else {
            Phase::Decided
        };
    }

    /// Whether the loop must say if the ring holds a setpoint (before the job starts).
    pub fn wants_buffer_state(&self) -> bool {
        self.phase == Phase::BufferState
    }

    /// Whether the ring holds a setpoint; starts taking once the prefill has passed.
    pub fn buffer_state(&mut self, has_setpoints: bool) {
        debug_assert_eq!(self.phase, Phase::BufferState);
        self.phase = Phase::Decided;
        if has_setpoints {
            let since = *self.primed_since.get_or_insert(self.input.index);
            if self.input.index - since >= self.prefill_ticks {
                self.phase = Phase::Taking;
                self.wanted = true;
            }
        }
    }

    /// Whether the core wants the ring's next setpoint this tick.
    pub fn wants_setpoint(&self) -> bool {
        self.phase == Phase::Taking
    }

    /// The ring's oldest setpoint, taken by the loop at `received_ns` (the publisher's clock).
    pub fn offer(&mut self, sp: &Setpoint, received_ns: u64) {
        debug_assert_eq!(self.phase, Phase::Taking);
        match self.gate.check(sp) {
            Verdict::Accept => {
                self.gate.accept(sp);
                self.command.take(sp);
                self.record.consumed = Some(*sp);
                self.record.age_ns = received_ns.saturating_sub(sp.publish_time_ns);
                self.phase = Phase::Decided;
            }
            Verdict::Duplicate => self.record.duplicates += 1,
            Verdict::Reject(why) => {
                self.record.rejected = Some((sp.seq, why));
                let (ending, reason) = match why {
                    Rejection::FailedReach { .. } if sp.end_of_job == 1 => (
                        Ending::PlannerAborted { seq: sp.seq, why },
                        StopReason::PlannerAborted { seq: sp.seq },
                    ),
                    _ => (
                        Ending::Fault { seq: sp.seq, why },
                        StopReason::Refused { seq: sp.seq, why },
                    ),
                };
                self.end_after_stop(ending, reason);
                self.phase = Phase::Decided;
            }
        }
    }

    /// The ring is empty.
    pub fn ring_empty(&mut self) {
        self.phase = Phase::Decided;
    }

    /// The transport failed: the motion stops, then the run ends.
    pub fn transport_failed(&mut self, error: IpcError) {
        self.end_after_stop(Ending::Ipc(error), StopReason::TransportFailed);
        self.phase = Phase::Decided;
    }

    /// The run ends in `ending` once the motion has come to rest (the first cause stays).
    fn end_after_stop(&mut self, ending: Ending, reason: StopReason) {
        if self.pending.is_none() {
            self.pending = Some(ending);
            self.command.stop(reason);
        }
    }

    /// Ends the tick: what to command, record and publish, and whether the run is over
    /// (`stop_requested`: SIGINT or SIGTERM arrived).
    pub fn end_tick(&mut self, stop_requested: bool) -> TickOutput {
        self.phase = Phase::Idle;
        let started = self.started();
        let rec = &mut self.record;
        rec.underrun = started
            && self.wanted
            && rec.consumed.is_none()
            && rec.rejected.is_none()
            && self.pending.is_none();
        // Progress: a take, or a started tick whose reserve wanted nothing.
        let progress = rec.consumed.is_some() || (started && !self.wanted && !rec.feedback_hold);
        if progress {
            self.idle_since_ns = Some(self.input.time_ns);
        }
        let idle_ns = self
            .input
            .time_ns
            .saturating_sub(self.idle_since_ns.unwrap_or(self.input.time_ns));
        if stop_requested {
            self.end_after_stop(Ending::Interrupted, StopReason::Interrupted);
        } else if idle_ns >= self.idle_timeout_ns {
            self.end_after_stop(Ending::IdleTimeout { started }, StopReason::IdleTimeout);
        }

        let command = self.command.advance(self.input.motion_time_ns);
        let motion = self.command.state();
        let ending = if self.command.finished() {
            Some(Ending::Finished)
        } else if self.command.at_rest() {
            self.pending.take()
        } else {
            None
        };
        let reached = !self.feed_settled && self.command.at_feed();
        if reached || motion.slowed() || motion.held() {
            self.feed_settled = reached;
        }

        let rec = &mut self.record;
        rec.command = command;
        rec.motion = motion;
        rec.feed_percent = self.feed_percent;
        rec.feed_reached = reached;
        let fb = &mut self.feedback;
        fb.tick = self.input.index;
        fb.underruns += rec.underrun as u64;
        if let Some(sp) = &rec.consumed {
            fb.last_consumed_seq = sp.seq;
            fb.consumed += 1;
            fb.job_fingerprint = sp.job_fingerprint;
        }
        fb.last_executed_seq = self.command.executed().unwrap_or(NO_SEQ_CONSUMED);
        let stopping =
            self.pending.is_some() || motion.held() || matches!(motion, MotionState::Braking(_));
        let state = match (&ending, started) {
            (Some(Ending::Finished), _) | (Some(Ending::PlannerAborted { .. }), _) => {
                ControllerState::Finished
            }
            (_, false) => ControllerState::Waiting,
            (Some(_), true) => ControllerState::Holding,
            (None, true) if stopping || rec.underrun || rec.feedback_hold => {
                ControllerState::Holding
            }
            (None, true) => ControllerState::Running,
        };
        fb.set_state(state);
        fb.publish_time_ns = 0;

        self.ended = ending.is_some();
        self.record.feedback = self.feedback;
        TickOutput {
            command,
            record: self.record,
            feedback: self.feedback,
            ending,
        }
    }
}
