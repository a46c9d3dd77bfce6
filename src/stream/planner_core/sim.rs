//! The scripted world the planner core's tests drive it in: a ring of L setpoints, one
//! controller at a time (alive, dead or gone), a deterministic source, and time that advances by
//! the poll interval and the send waits. No processes, no clock.

use super::*;
use crate::job::RowPlace;
use crate::kinematics::{Joints, ReachOutcome, ReachStatus, Target};
use nalgebra::{Matrix3, Vector3};
use std::collections::VecDeque;

pub(super) const TOTAL: u64 = 400;
pub(super) const L: u64 = 64;
pub(super) const JOB: u64 = 0x0b5e_55ed;
pub(super) const MS: u64 = 1_000_000;
pub(super) const POLL_NS: u64 = 2 * MS;
pub(super) const SEND_WAIT_NS: u64 = 1_000 * MS;

pub(super) fn config() -> PlannerConfig {
    PlannerConfig {
        service: "deburr/test/setpoints".into(),
        total_rows: TOTAL,
        fingerprint: JOB,
        lookahead: L,
        controller_timeout_ns: 3_000 * MS,
        resume_from: None,
        refill_below: default_refill_below(L),
    }
}

/// [`config`] with another low-water mark for the queue of solved setpoints.
pub(super) fn burst_config(refill_below: u64) -> PlannerConfig {
    PlannerConfig {
        refill_below,
        ..config()
    }
}

pub(super) fn joints_of(row: u64) -> [f64; 6] {
    [row as f64 * 1e-3, -0.7, -3.3, -0.7, 1.8, 2.0]
}

/// A deterministic source: row r has `joints_of(r)`; rows in `failing` fail their reach.
pub(super) fn planned(row: u64, failing: &[u64]) -> PlannedRow {
    PlannedRow {
        row,
        place: RowPlace {
            turn: 0,
            edge: (row / 100) as u32,
            index_in_edge: (row % 100) as u32,
        },
        target: Target {
            position: Vector3::zeros(),
            rotation: Matrix3::identity(),
        },
        outcome: ReachOutcome {
            joints: Joints::from_column_slice(&joints_of(row)),
            iterations: 2,
            position_error: 1e-6,
            orientation_error: 1e-5,
            status: if failing.contains(&row) {
                ReachStatus::BudgetExhausted
            } else {
                ReachStatus::Converged
            },
        },
        solve_ns: 700,
        polish_iterations: 0,
        evaluations: 0,
    }
}

/// The controller side of the script.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Peer {
    /// No controller subscribed.
    Absent,
    /// Subscribed and alive.
    Alive,
    /// Its process died (its ring stays until the planner notices).
    Dead,
}

/// The loop around the core, with a ring of L setpoints and one controller at a time.
pub(super) struct Sim {
    pub(super) core: PlannerCore,
    pub(super) now: u64,
    pub(super) ring: VecDeque<Setpoint>,
    pub(super) peer: Peer,
    pub(super) failing: Vec<u64>,
    /// Every setpoint delivered, in order, with the controller generation it went to.
    pub(super) delivered: Vec<(u32, Setpoint)>,
    pub(super) generation: u32,
    pub(super) planned: Vec<u64>,
    /// The rows planned first in a burst.
    pub(super) burst_starts: Vec<u64>,
    pub(super) feedback: ControllerFeedback,
    /// The scripted controller's next seq (None before it started).
    pub(super) expected: Option<u64>,
    /// How far the commanded motion trails what was taken (a braking reserve), in setpoints.
    pub(super) exec_lag: u64,
    pub(super) events: Vec<PlannerEvent>,
    pub(super) outcome: Option<Result<(), PlannerError>>,
    /// What the core did, in order: `P` planned a row, `S` delivered a setpoint.
    pub(super) log: Vec<u8>,
}

impl Sim {
    pub(super) fn new(cfg: PlannerConfig, peer: Peer) -> Sim {
        let core = PlannerCore::new(cfg, 0, peer == Peer::Alive).expect("valid config");
        Sim {
            core,
            now: 0,
            ring: VecDeque::new(),
            peer,
            failing: Vec::new(),
            delivered: Vec::new(),
            generation: 1,
            planned: Vec::new(),
            burst_starts: Vec::new(),
            feedback: ControllerFeedback {
                controller_id: 1001,
                ..ControllerFeedback::default()
            },
            expected: None,
            exec_lag: 0,
            events: Vec::new(),
            outcome: None,
            log: Vec::new(),
        }
    }

    /// A fresh planner (row 0) and a controller that subscribed, the ring filled.
    pub(super) fn streaming() -> Sim {
        let mut sim = Sim::new(config(), Peer::Absent);
        sim.peer = Peer::Alive;
        sim.fill();
        sim
    }

    /// What the planner's unaccounted stop names (panics if it did not stop so).
    pub(super) fn unaccounted(&self) -> Unconfirmed {
        match &self.outcome {
            Some(Err(PlannerError::Unaccounted { unconfirmed, .. })) => *unconfirmed,
            other => panic!("expected an unaccounted stop, got {other:?}"),
        }
    }

    /// Runs until the core gives up and returns its message (panics if it finished).
    pub(super) fn error(&mut self) -> String {
        match self.run_out() {
            Err(e) => e.to_string(),
            Ok(()) => panic!("expected the planner to give up"),
        }
    }

    /// One action of the core, carried out.
    pub(super) fn step(&mut self) {
        assert!(
            self.outcome.is_none(),
            "the run is over: {:?}",
            self.outcome
        );
        match self.core.next_action(self.now) {
            PlannerAction::Plan {
                row,
                first_of_burst,
            } => {
                self.planned.push(row);
                if first_of_burst {
                    self.burst_starts.push(row);
                }
                self.log.push(b'P');
                let r = (row < TOTAL).then(|| planned(row, &self.failing));
                self.core.on_row(r.as_ref());
            }
            PlannerAction::Send(sp) => {
                let outcome = match self.peer {
                    Peer::Absent => SendOutcome::NotConnected,
                    _ if (self.ring.len() as u64) < L => {
                        self.ring.push_back(sp);
                        self.delivered.push((self.generation, sp));
                        self.log.push(b'S');
                        SendOutcome::Delivered
                    }
                    Peer::Dead => {
                        self.now += 50 * MS;
                        SendOutcome::ControllerGone
                    }
                    Peer::Alive => {
                        self.now += SEND_WAIT_NS;
                        SendOutcome::ControllerStalled
                    }
                };
                self.core.on_send(outcome, self.now);
            }
            PlannerAction::Wait(w) => {
                self.now += POLL_NS;
                if matches!(w, Waiting::Successor | Waiting::EndOfJob) {
                    self.core.on_presence(self.peer == Peer::Alive, self.now);
                }
            }
            PlannerAction::Finished => self.outcome = Some(Ok(())),
            PlannerAction::GiveUp(e) => self.outcome = Some(Err(e)),
        }
        while let Some(e) = self.core.take_event() {
            self.events.push(e);
        }
    }

    /// Steps until the ring is full or the run needs the controller.
    pub(super) fn fill(&mut self) {
        for _ in 0..10_000 {
            if self.outcome.is_some() {
                return;
            }
            let full = self.ring.len() as u64 == L;
            let waiting = match self.core.phase {
                Phase::Starting { .. } => true,
                Phase::AwaitingSuccessor { .. } => self.peer != Peer::Alive,
                Phase::Streaming => false,
            };
            if (full && self.peer == Peer::Alive) || waiting || self.core.finished {
                return;
            }
            if self.core.queue.is_empty()
                && self.core.failure.is_some()
                && self.core.marker.is_none()
            {
                return;
            }
            if self.core.next_seq >= TOTAL && self.core.queue.is_empty() {
                return;
            }
            self.step();
        }
        panic!("the planner did not settle");
    }

    /// The controller takes `n` setpoints from the ring (starting only at a stream start, as
    /// deburr's does), publishing feedback after each take if `confirm`.
    pub(super) fn take(&mut self, n: usize, confirm: bool) -> Vec<u64> {
        let mut took = Vec::new();
        while took.len() < n {
            let Some(sp) = self.ring.pop_front() else {
                self.fill();
                if self.ring.is_empty() {
                    break;
                }
                continue;
            };
            match self.expected {
                None if sp.stream_start == 0 => continue,
                Some(next) if sp.seq < next => continue,
                Some(next) => assert_eq!(sp.seq, next, "a gap in the stream"),
                None => {}
            }
            self.expected = Some(sp.seq + 1);
            took.push(sp.seq);
            if confirm {
                self.confirm(sp.seq, sp.seq.checked_sub(self.exec_lag));
            }
            self.fill();
        }
        took
    }

    /// Publishes feedback: consumed up to `consumed`, executed up to `executed`.
    pub(super) fn confirm(&mut self, consumed: u64, executed: Option<u64>) {
        self.feedback.last_consumed_seq = consumed;
        self.feedback.last_executed_seq = executed.unwrap_or(deburr_ipc::NO_SEQ_CONSUMED);
        self.feedback.consumed += 1;
        self.feedback.job_fingerprint = JOB;
        self.feedback.set_state(ControllerState::Running);
        let fb = self.feedback;
        self.core.on_feedback(&fb);
    }

    /// The controller dies (`Dead`) or leaves cleanly (`Absent`); its ring goes with it.
    pub(super) fn controller_leaves(&mut self, how: Peer) {
        self.peer = how;
        if how == Peer::Absent {
            self.ring.clear();
        }
    }

    /// A successor subscribes with an empty ring, publishing its first feedback at once if
    /// `announce` (as deburr's controller does before subscribing).
    pub(super) fn successor(&mut self, announce: bool) {
        self.ring.clear();
        self.peer = Peer::Alive;
        self.generation += 1;
        self.expected = None;
        self.feedback = ControllerFeedback {
            controller_id: 1000 + self.generation,
            ..ControllerFeedback::default()
        };
        if announce {
            let fb = self.feedback;
            self.core.on_feedback(&fb);
        }
    }

    /// Runs until the core finishes or gives up.
    pub(super) fn run_out(&mut self) -> &Result<(), PlannerError> {
        for _ in 0..100_000 {
            if self.outcome.is_some() {
                break;
            }
            self.step();
        }
        self.outcome.as_ref().expect("the run ended")
    }

    /// The lengths of the runs of `P` (rows planned back to back) and of `S` in the log.
    pub(super) fn runs(&self, what: u8) -> Vec<usize> {
        self.log
            .chunk_by(|a, b| a == b)
            .filter(|run| run[0] == what)
            .map(<[u8]>::len)
            .collect()
    }

    pub(super) fn sent_to(&self, generation: u32) -> Vec<u64> {
        self.delivered
            .iter()
            .filter(|(g, _)| *g == generation)
            .map(|(_, sp)| sp.seq)
            .collect()
    }
}
