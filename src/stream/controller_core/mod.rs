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
//! - **Refusal.** A setpoint the gate refuses ([`super::gate`]) ends the run: a fault, or, on a
//!   failed end-of-job marker, the planner's abort. The arm holds the last good setpoint.
//! - **Underrun.** A started tick with nothing to take holds and counts an underrun.
//! - **Feedback before the next take.** Each take is announced in feedback before the next take:
//!   the loop says, with each tick, how many takes the newest *published* feedback covers, and a
//!   tick whose previous take is not yet covered holds without taking (a `feedback_hold`, not an
//!   underrun). So at most one take is ever unconfirmed, and the planner's accounting (see
//!   [`super::planner_core`]) never mistakes a live, conforming controller for one that took
//!   setpoints silently.
//! - **End.** The end-of-job setpoint finishes the job; no setpoint for the idle timeout (waiting
//!   for the first, or holding) ends it too.
//!
//! Between "consumed" and "commanded" sits the [`CommandStage`] (today: command the last accepted
//! setpoint), the slot for issue 11's braking reserve and time scale.

mod command;
#[cfg(test)]
mod tests;

pub use command::{Command, CommandStage};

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
    /// Time over which a step is checked against the joint speed limits (normally the period), s.
    pub speed_check_period_s: f64,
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
    /// Whole periods overrun before this tick.
    pub skipped: u64,
    /// `consumed` of the newest feedback that has been published (by the feedback thread).
    pub announced_consumed: u64,
}

/// What one tick did, handed to the reporter.
#[derive(Clone, Copy, Debug, Default)]
pub struct TickRecord {
    /// Tick number from 0.
    pub tick: u64,
    /// Wake-up minus deadline, ns.
    pub lateness_ns: u64,
    /// Whole periods overrun before this tick.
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
    /// A setpoint was refused: the arm holds the last good one.
    Fault {
        /// Sequence number of the refused setpoint.
        seq: u64,
        /// Why it was refused.
        why: Rejection,
    },
    /// No setpoint for the idle timeout.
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
    end: Option<Ending>,
    ended: bool,
}

impl ControllerCore {
    /// A core for `model` (the gate's limits), before its first tick.
    pub fn new(model: &RobotModel, config: ControllerConfig) -> Self {
        let period_ns = config.period_ns.max(1);
        ControllerCore {
            gate: SetpointGate::new(model, config.speed_check_period_s),
            command: CommandStage::new(),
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
            end: None,
            ended: false,
        }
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
            ..TickRecord::default()
        };
        self.end = None;
        self.phase = if input.announced_consumed < self.feedback.consumed {
            // The previous take is not announced yet: taking another would leave two
            // unconfirmed. Hold this tick.
            self.record.feedback_hold = true;
            Phase::Decided
        } else if self.started() {
            Phase::Taking
        } else {
            Phase::BufferState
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
                if sp.end_of_job == 1 {
                    self.end = Some(Ending::Finished);
                }
                self.phase = Phase::Decided;
            }
            Verdict::Duplicate => self.record.duplicates += 1,
            Verdict::Reject(why) => {
                self.record.rejected = Some((sp.seq, why));
                self.end = Some(match why {
                    Rejection::FailedReach { .. } if sp.end_of_job == 1 => {
                        Ending::PlannerAborted { seq: sp.seq, why }
                    }
                    _ => Ending::Fault { seq: sp.seq, why },
                });
                self.phase = Phase::Decided;
            }
        }
    }

    /// The ring is empty.
    pub fn ring_empty(&mut self) {
        self.phase = Phase::Decided;
    }

    /// The transport failed: the run ends.
    pub fn transport_failed(&mut self, error: IpcError) {
        self.end = Some(Ending::Ipc(error));
        self.phase = Phase::Decided;
    }

    /// Ends the tick: what to command, record and publish, and whether the run is over
    /// (`stop_requested`: SIGINT or SIGTERM arrived).
    pub fn end_tick(&mut self, stop_requested: bool) -> TickOutput {
        self.phase = Phase::Idle;
        let started = self.started();
        let rec = &mut self.record;
        rec.underrun =
            started && rec.consumed.is_none() && self.end.is_none() && !rec.feedback_hold;
        if rec.consumed.is_some() {
            self.idle_since_ns = Some(self.input.time_ns);
        }

        let fb = &mut self.feedback;
        fb.tick = self.input.index;
        fb.underruns += rec.underrun as u64;
        if let Some(sp) = &rec.consumed {
            fb.last_consumed_seq = sp.seq;
            fb.consumed += 1;
            fb.job_fingerprint = sp.job_fingerprint;
        }
        let command = self.command.advance();
        fb.last_executed_seq = self.command.executed().unwrap_or(NO_SEQ_CONSUMED);
        let state = match (&self.end, started, rec.underrun || rec.feedback_hold) {
            (Some(Ending::Finished), _, _) | (Some(Ending::PlannerAborted { .. }), _, _) => {
                ControllerState::Finished
            }
            (Some(_), _, _) => ControllerState::Holding,
            (None, false, _) => ControllerState::Waiting,
            (None, true, true) => ControllerState::Holding,
            (None, true, false) => ControllerState::Running,
        };
        fb.set_state(state);
        fb.publish_time_ns = 0;

        let idle_ns = self
            .input
            .time_ns
            .saturating_sub(self.idle_since_ns.unwrap_or(self.input.time_ns));
        let ending = match self.end.take() {
            Some(end) => Some(end),
            None if stop_requested => Some(Ending::Interrupted),
            None if idle_ns >= self.idle_timeout_ns => Some(Ending::IdleTimeout { started }),
            None => None,
        };
        self.ended = ending.is_some();
        TickOutput {
            command,
            record: self.record,
            feedback: self.feedback,
            ending,
        }
    }
}
