//! The streaming planner's protocol as a plain state machine: no iceoryx2, no clock, no log. The
//! publishing loop ([`super::planner`]) tells it what happened (controller feedback, the result of
//! a send, a planned row, whether a controller is there, the time) and carries out the
//! [`PlannerAction`] it asks for next: plan a row, send a setpoint, wait, finish, or give up.
//!
//! The rules it keeps:
//!
//! - **Start.** With a controller connected, it waits up to 500 ms for its feedback and continues
//!   after the last setpoint that controller consumed (a planner restarted mid-job); otherwise at
//!   row 0; with `--resume-from SEQ` at SEQ (the operator's decision). The first setpoint it
//!   sends, and the first after every rewind, is flagged `stream_start`.
//! - **Backpressure.** One setpoint at a time, sent as soon as the ring has room; a controller
//!   that is connected but does not consume for the controller timeout, or never connects, ends
//!   the run with an error.
//! - **Solving in bursts.** Solved setpoints wait in the planner's own queue (at most
//!   `lookahead` of them) until the ring takes them. Once fewer than `refill_below` are queued,
//!   it solves back up to `lookahead` in one burst, row after row with nothing in between, so
//!   that the reaches run with warm caches instead of one after each wake-up from a 40 ms wait.
//!   The ring itself stays full and paced by its backpressure exactly as without bursts: the
//!   accounting's proof of what a controller took (a delivery into a full ring, below) and the
//!   controller's margin against a stalled planner (a full lookahead) are untouched. (Letting the
//!   ring drain to a low-water mark instead, the planner would read the fill level from
//!   feedback, delivered minus confirmed, which lags a take by the controller's take-to-announce
//!   time; but then nothing is delivered while the ring drains, so a controller killed between
//!   a take and its feedback would no longer be caught: its successor would be sent that
//!   setpoint again.)
//! - **A failed reach** is never published: the job is ended with an end-of-job marker carrying
//!   the last good joints and the failed status, and the run ends in that error once the
//!   controller has finished on it.
//! - **End.** The job is over when the controller's feedback says the commanded motion reached
//!   the last row (`last_executed_seq == total - 1`).
//! - **Another controller** (the one fed went away, or feedback names another process): one
//!   transition, [`PlannerCore`]'s rewind. First the account of the one that went: if it took
//!   setpoints it never confirmed, nothing is rewound (see below). Else the planner waits (up
//!   to the controller timeout) for a successor and starts again after the last setpoint any
//!   controller of this job has *executed* (`last_executed_seq + 1`; setpoints taken but not
//!   executed are sent again), flagged `stream_start`.
//!
//! **Accounting.** The planner never sends a successor a seq that a previous controller may
//! already have consumed without saying so. What it knows ([`Ledger`]): what it delivered, the
//! ring's capacity L (no safe overflow: sends wait), and what feedback confirmed. A delivery of
//! seq S proves every seq up to S - L was taken. A controller that goes away having certainly
//! taken seqs beyond its last confirmed one (or any, when it never confirmed one), or that was
//! delivered setpoints and never published feedback at all, makes the planner stop with
//! [`PlannerError::Unaccounted`], naming the seqs and how to go on: `deburr planner
//! --resume-from SEQ`, SEQ being the first setpoint the arm has not executed.
//!
//! deburr's own controller publishes its first feedback before it subscribes to the setpoints,
//! and announces each take in published feedback before it takes the next (its tick holds
//! otherwise), so in normal operation it is never caught by this rule. The race: killed after a
//! take and before that take's feedback is out (the feedback thread publishes it about 50 us
//! later, a few milliseconds when the host starves it; the controller's report measures it as
//! `take_to_announce_ns`), it leaves one seq taken and unconfirmed; once the planner has
//! delivered that seq + L, it knows, and stops instead of sending it to a successor. That is the
//! safe side: the arm may have executed it. The loop reads the newest feedback before it reports
//! a failed send, so confirmations published while the send waited are counted.
//! The accounting lives in the planner process: a planner restarted without `--resume-from`
//! knows only what a connected controller's feedback tells it.

mod actions;
mod error;
mod ledger;
#[cfg(test)]
mod sim;
#[cfg(test)]
mod tests;

pub use actions::{
    default_refill_below, PlannerAction, PlannerConfig, PlannerEvent, SendOutcome, Waiting,
    START_GRACE_NS,
};
pub use error::PlannerError;
pub use ledger::{Ledger, Unconfirmed};

use super::source::setpoint_of;
use crate::job::PlannedRow;
use crate::kinematics::JOINTS;
use deburr_ipc::{ControllerFeedback, ControllerState, Setpoint};
use std::collections::VecDeque;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    /// Waiting (until then, ns) for the connected controller's feedback.
    Starting { until_ns: u64 },
    /// Planning and sending.
    Streaming,
    /// The controller went away (at `since_ns`); waiting for a successor.
    AwaitingSuccessor { since_ns: u64 },
}

const EVENT_SLOTS: usize = 4;

/// The streaming planner's state machine.
pub struct PlannerCore {
    cfg: PlannerConfig,
    phase: Phase,
    /// The next row to plan.
    next_seq: u64,
    mark_start: bool,
    /// Solved setpoints waiting to be sent, oldest first (capacity `lookahead`, reserved once).
    queue: VecDeque<Setpoint>,
    /// In a burst: planning until the queue is full.
    refilling: bool,
    bursts: u64,
    planned: u64,
    /// A failed row's end-of-job marker, waiting for the row before it (its joints).
    marker: Option<Setpoint>,
    last_good: Option<(u64, [f64; JOINTS])>,
    failure: Option<PlannerError>,
    retry_after_wait: bool,
    waiting_since_ns: Option<u64>,
    ledger: Ledger,
    consumed_up_to: Option<u64>,
    executed_up_to: Option<u64>,
    resumed_at: u64,
    sent: u64,
    controller_restarts: u64,
    finished: bool,
    give_up: Option<PlannerError>,
    events: [Option<PlannerEvent>; EVENT_SLOTS],
}

impl PlannerCore {
    /// A core at time `now_ns`; `controller_connected`: a controller is there already.
    pub fn new(
        cfg: PlannerConfig,
        now_ns: u64,
        controller_connected: bool,
    ) -> Result<Self, PlannerError> {
        if cfg.refill_below == 0 || cfg.refill_below > cfg.lookahead {
            return Err(PlannerError::InvalidRefillMark {
                refill_below: cfg.refill_below,
                lookahead: cfg.lookahead,
            });
        }
        if let Some(seq) = cfg.resume_from {
            if seq >= cfg.total_rows {
                return Err(PlannerError::ResumeBeyondEnd {
                    seq,
                    total: cfg.total_rows,
                });
            }
        }
        let lookahead = cfg.lookahead;
        let mut core = PlannerCore {
            phase: Phase::Streaming,
            next_seq: 0,
            mark_start: true,
            queue: VecDeque::with_capacity(usize::try_from(lookahead).unwrap_or(usize::MAX)),
            refilling: false,
            bursts: 0,
            planned: 0,
            marker: None,
            last_good: None,
            failure: None,
            retry_after_wait: false,
            waiting_since_ns: None,
            ledger: Ledger::new(lookahead),
            consumed_up_to: None,
            executed_up_to: None,
            resumed_at: 0,
            sent: 0,
            controller_restarts: 0,
            finished: false,
            give_up: None,
            events: [None; EVENT_SLOTS],
            cfg,
        };
        match core.cfg.resume_from {
            Some(seq) => core.start_at(seq),
            None if controller_connected => {
                core.phase = Phase::Starting {
                    until_ns: now_ns.saturating_add(START_GRACE_NS),
                }
            }
            None => core.start_at(0),
        }
        Ok(core)
    }

    /// The row the stream started at.
    pub fn resumed_at(&self) -> u64 {
        self.resumed_at
    }

    /// The next seq to send.
    pub fn next_seq(&self) -> u64 {
        self.queue.front().map_or(self.next_seq, |sp| sp.seq)
    }

    /// Bursts: refills of the queue of solved setpoints, from below the low-water mark back up
    /// to `lookahead` (or the end of the job), the first fill of each stream included.
    pub fn bursts(&self) -> u64 {
        self.bursts
    }

    /// Rows planned (re-planned rows after a rewind included).
    pub fn planned(&self) -> u64 {
        self.planned
    }

    /// Solved setpoints waiting to be sent.
    pub fn queued(&self) -> usize {
        self.queue.len()
    }

    /// Setpoints delivered (re-sends after a controller change included).
    pub fn sent(&self) -> u64 {
        self.sent
    }

    /// Times another controller took over.
    pub fn controller_restarts(&self) -> u64 {
        self.controller_restarts
    }

    /// The current controller's account.
    pub fn ledger(&self) -> &Ledger {
        &self.ledger
    }

    /// The oldest event not yet taken.
    pub fn take_event(&mut self) -> Option<PlannerEvent> {
        let first = self.events.iter().position(Option::is_some)?;
        self.events[first].take()
    }

    fn event(&mut self, e: PlannerEvent) {
        if let Some(slot) = self.events.iter_mut().find(|s| s.is_none()) {
            *slot = Some(e);
        }
    }

    fn start_at(&mut self, seq: u64) {
        self.resumed_at = seq;
        self.rewind(seq);
        if seq > 0 && self.cfg.resume_from.is_none() {
            self.event(PlannerEvent::Resumed { seq });
        }
    }

    /// The one rewind: the stream (re)starts at `seq` for the controller there now, flagged
    /// `stream_start` (its account was opened when the one before it was settled).
    fn rewind(&mut self, seq: u64) {
        self.phase = Phase::Streaming;
        self.next_seq = seq;
        self.mark_start = true;
        self.queue.clear();
        self.refilling = false;
        self.marker = None;
        self.failure = None;
        self.retry_after_wait = false;
        self.waiting_since_ns = None;
    }

    /// Where a successor starts: after the last setpoint any controller of this job executed,
    /// never before where this planner started.
    fn successor_resume(&self) -> u64 {
        self.executed_up_to
            .map_or(0, |e| e + 1)
            .max(self.resumed_at)
            .min(self.cfg.total_rows.saturating_sub(1))
    }

    /// The controller fed so far is gone (or replaced): its account decides between stopping
    /// and rewinding for a successor. Returns whether the stream may go on.
    fn settle_departed(&mut self) -> bool {
        if let Some(unconfirmed) = self.ledger.unconfirmed() {
            self.give_up = Some(PlannerError::Unaccounted {
                service: self.cfg.service.clone(),
                lookahead: self.cfg.lookahead,
                unconfirmed,
            });
            return false;
        }
        true
    }

    /// Takes in the controller's feedback.
    pub fn on_feedback(&mut self, fb: &ControllerFeedback) {
        if self.give_up.is_some() || self.finished {
            return;
        }
        if fb.job_fingerprint != 0 && fb.job_fingerprint != self.cfg.fingerprint {
            self.give_up = Some(PlannerError::OtherJob {
                service: self.cfg.service.clone(),
                theirs: fb.job_fingerprint,
                ours: self.cfg.fingerprint,
            });
            return;
        }
        if self.ledger.is_other_controller(fb) {
            match self.phase {
                Phase::Streaming => {
                    // A new controller took over before a send noticed the old one had gone:
                    // what was sent since may have gone to either, so settle the old one's
                    // account and restart the stream, flagged, so the newcomer ignores what it
                    // was handed meanwhile.
                    if !self.settle_departed() {
                        return;
                    }
                    self.ledger = Ledger::new(self.cfg.lookahead);
                    let resume = self.successor_resume();
                    self.controller_restarts += 1;
                    self.rewind(resume);
                    self.event(PlannerEvent::ControllerTookOver { resume });
                }
                // A successor announcing itself (deburr's does before it subscribes): its
                // account starts here; the stream starts when it is there.
                Phase::AwaitingSuccessor { .. } | Phase::Starting { .. } => {
                    self.ledger = Ledger::new(self.cfg.lookahead)
                }
            }
        }
        if let Some(c) = fb.last_consumed() {
            self.consumed_up_to = Some(self.consumed_up_to.map_or(c, |old| old.max(c)));
            // Executed beyond consumed would contradict itself: never trust more than consumed.
            if let Some(e) = fb.last_executed().map(|e| e.min(c)) {
                self.executed_up_to = Some(self.executed_up_to.map_or(e, |old| old.max(e)));
            }
        }
        let ours = fb.job_fingerprint == self.cfg.fingerprint;
        let last = self.cfg.total_rows.saturating_sub(1);
        let executed_the_end =
            ours && fb.last_executed() == Some(last) && fb.last_consumed() == Some(last);
        // On a failure marker the controller finishes without consuming it; if it was the
        // first setpoint, it has no job fingerprint yet.
        let finished_on_the_marker = self.failure.is_some()
            && (ours || fb.job_fingerprint == 0)
            && fb.state() == Ok(ControllerState::Finished);
        if executed_the_end || finished_on_the_marker {
            self.finished = true;
            return;
        }
        if let Phase::Starting { .. } = self.phase {
            // The connected controller says where the job is: continue after what it has.
            self.start_at(self.consumed_up_to.map_or(0, |c| c + 1));
        }
        self.ledger.feedback(fb);
    }

    /// Whether a controller is subscribed (asked for by [`Waiting::Successor`] and
    /// [`Waiting::EndOfJob`]).
    pub fn on_presence(&mut self, present: bool, now_ns: u64) {
        if self.give_up.is_some() || self.finished {
            return;
        }
        match self.phase {
            Phase::AwaitingSuccessor { .. } if present => {
                let resume = self.successor_resume();
                self.controller_restarts += 1;
                self.rewind(resume);
            }
            Phase::Streaming if !present => self.went_away(now_ns),
            _ => {}
        }
    }

    /// The controller fed so far went away.
    fn went_away(&mut self, now_ns: u64) {
        self.queue.clear();
        self.refilling = false;
        if !self.settle_departed() {
            return;
        }
        self.ledger = Ledger::new(self.cfg.lookahead);
        let resume = self.successor_resume();
        self.phase = Phase::AwaitingSuccessor { since_ns: now_ns };
        self.event(PlannerEvent::ControllerWentAway { resume });
    }

    /// The row asked for by [`PlannerAction::Plan`] (`None`: the source had no such row).
    pub fn on_row(&mut self, row: Option<&PlannedRow>) {
        let Some(row) = row else {
            self.give_up = Some(PlannerError::SourceEnded {
                row: self.next_seq,
                total: self.cfg.total_rows,
            });
            return;
        };
        self.planned += 1;
        let joints: [f64; JOINTS] = std::array::from_fn(|i| row.outcome.joints[i]);
        if let Some(mut marker) = self.marker.take() {
            // The row before the failed one: the marker carries its joints.
            marker.joints = joints;
            self.queue.push_back(marker);
            return;
        }
        let mut sp = setpoint_of(row, self.cfg.total_rows, self.cfg.fingerprint);
        if row.is_good() {
            self.last_good = Some((row.row, joints));
            self.queue.push_back(sp);
            self.next_seq = row.row + 1;
            return;
        }
        // End the job without the failed joints: the marker carries the last good ones.
        sp.set_end_of_job(true);
        self.failure = Some(PlannerError::ReachFailed {
            row: row.row,
            turn: row.place.turn,
            edge: row.place.edge,
            index: row.place.index_in_edge,
            status: row.outcome.status.as_str(),
        });
        match self.last_good {
            Some((r, prev)) if r + 1 == row.row => {
                sp.joints = prev;
                self.queue.push_back(sp);
            }
            _ if row.row == 0 => self.queue.push_back(sp),
            _ => self.marker = Some(sp),
        }
    }

    /// What came of sending the setpoint of [`PlannerAction::Send`].
    pub fn on_send(&mut self, outcome: SendOutcome, now_ns: u64) {
        let Some(&sp) = self.queue.front() else {
            return;
        };
        let timeout = self.cfg.controller_timeout_ns;
        match outcome {
            SendOutcome::Delivered => {
                self.ledger.delivered(sp.seq);
                self.queue.pop_front();
                self.mark_start = false;
                self.waiting_since_ns = None;
                self.sent += 1;
            }
            // A controller that left cleanly (its subscriber is gone) is handled as a dead one;
            // one that was never delivered anything has not connected yet.
            SendOutcome::NotConnected | SendOutcome::ControllerGone
                if self.ledger.delivered_any() || outcome == SendOutcome::ControllerGone =>
            {
                self.went_away(now_ns)
            }
            SendOutcome::NotConnected | SendOutcome::ControllerGone => {
                let since = match self.waiting_since_ns {
                    Some(since) => since,
                    None => {
                        self.event(PlannerEvent::WaitingForController { seq: sp.seq });
                        *self.waiting_since_ns.insert(now_ns)
                    }
                };
                if now_ns.saturating_sub(since) > timeout {
                    self.give_up = Some(self.no_controller("connected", sp.seq));
                }
                self.retry_after_wait = true;
            }
            SendOutcome::ControllerStalled => {
                let since = *self.waiting_since_ns.get_or_insert(now_ns);
                self.event(PlannerEvent::ControllerStalled { seq: sp.seq });
                if now_ns.saturating_sub(since) > timeout {
                    self.give_up = Some(self.no_controller("consuming setpoints", sp.seq));
                }
            }
        }
    }

    fn no_controller(&self, what: &'static str, seq: u64) -> PlannerError {
        PlannerError::NoController {
            service: self.cfg.service.clone(),
            what,
            timeout_s: self.cfg.controller_timeout_ns as f64 / 1e9,
            seq,
        }
    }

    /// What to do next, at time `now_ns`.
    pub fn next_action(&mut self, now_ns: u64) -> PlannerAction {
        if let Some(e) = self.give_up.take() {
            self.finished = true;
            return PlannerAction::GiveUp(e);
        }
        if self.finished {
            return match self.failure.take() {
                Some(failure) => PlannerAction::GiveUp(failure),
                None => PlannerAction::Finished,
            };
        }
        match self.phase {
            Phase::Starting { until_ns } if now_ns < until_ns => {
                return PlannerAction::Wait(Waiting::StartFeedback)
            }
            Phase::Starting { .. } => self.start_at(self.consumed_up_to.map_or(0, |c| c + 1)),
            Phase::AwaitingSuccessor { since_ns } => {
                if now_ns.saturating_sub(since_ns) > self.cfg.controller_timeout_ns {
                    self.finished = true;
                    return PlannerAction::GiveUp(
                        self.no_controller("taking over", self.successor_resume()),
                    );
                }
                return PlannerAction::Wait(Waiting::Successor);
            }
            Phase::Streaming => {}
        }
        if let Some(marker) = &self.marker {
            return PlannerAction::Plan {
                row: marker.seq - 1,
                first_of_burst: false,
            };
        }
        if self.retry_after_wait {
            self.retry_after_wait = false;
            return PlannerAction::Wait(Waiting::Connection);
        }
        if self.failure.is_none() && self.next_seq < self.cfg.total_rows {
            let queued = self.queue.len() as u64;
            let first_of_burst = !self.refilling && queued < self.cfg.refill_below;
            if first_of_burst {
                self.refilling = true;
                self.bursts += 1;
            }
            if self.refilling && queued < self.cfg.lookahead {
                return PlannerAction::Plan {
                    row: self.next_seq,
                    first_of_burst,
                };
            }
        }
        self.refilling = false;
        if let Some(&front) = self.queue.front() {
            let mut sp = front;
            sp.set_stream_start(self.mark_start);
            return PlannerAction::Send(sp);
        }
        PlannerAction::Wait(Waiting::EndOfJob)
    }
}
