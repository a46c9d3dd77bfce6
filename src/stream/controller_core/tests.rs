//! The controller core driven by scripted rings, the way the tick loop drives it.

use super::*;
use std::collections::VecDeque;

const PERIOD_NS: u64 = 40_000_000;
const JOB: u64 = 0xdeb0_0001;
const T0: [f64; 6] = [1.8639, -0.70875, -3.381, -0.73032, 1.8847, 2.0493];

fn config() -> ControllerConfig {
    ControllerConfig {
        period_ns: PERIOD_NS,
        lookahead: 64,
        speed_check_period_s: 0.04,
        idle_timeout_ns: 2_000_000_000, // 50 ticks
        controller_id: 4242,
        feed_percent: 100,
    }
}

fn core() -> ControllerCore {
    ControllerCore::new(&RobotModel::m16ib(), config())
}

/// Setpoint `seq` of a 100-row job, a small step along joint 1 per seq.
fn sp(seq: u64) -> Setpoint {
    let mut joints = T0;
    joints[0] += seq as f64 * 1e-3;
    let mut s = Setpoint {
        seq,
        publish_time_ns: 1_000 + seq,
        total_rows: 100,
        job_fingerprint: JOB,
        joints,
        ..Setpoint::default()
    };
    s.set_end_of_job(seq == 99);
    s
}

fn start(seq: u64) -> Setpoint {
    let mut s = sp(seq);
    s.set_stream_start(true);
    s
}

/// The loop around the core: the ring as a queue, feedback published at once unless told not to.
struct Harness {
    core: ControllerCore,
    ring: VecDeque<Setpoint>,
    tick: u64,
    announced: u64,
    publish_feedback: bool,
    took: Vec<u64>,
}

impl Harness {
    fn new() -> Self {
        Harness {
            core: core(),
            ring: VecDeque::new(),
            tick: 0,
            announced: 0,
            publish_feedback: true,
            took: Vec::new(),
        }
    }

    fn push(&mut self, sps: impl IntoIterator<Item = Setpoint>) {
        self.ring.extend(sps);
    }

    /// One tick; returns its output.
    fn tick(&mut self) -> TickOutput {
        self.tick_with_stop(false)
    }

    fn tick_with_stop(&mut self, stop: bool) -> TickOutput {
        let index = self.tick;
        self.tick += 1;
        self.core.begin_tick(TickInput {
            index,
            time_ns: (index + 1) * PERIOD_NS,
            lateness_ns: 10,
            skipped: 0,
            announced_consumed: self.announced,
            motion_time_ns: index * PERIOD_NS,
            feed_percent: None,
        });
        if self.core.wants_buffer_state() {
            self.core.buffer_state(!self.ring.is_empty());
        }
        while self.core.wants_setpoint() {
            match self.ring.pop_front() {
                Some(s) => {
                    self.took.push(s.seq);
                    self.core.offer(&s, 5_000 + s.seq)
                }
                None => self.core.ring_empty(),
            }
        }
        let out = self.core.end_tick(stop);
        if self.publish_feedback {
            self.announced = out.feedback.consumed;
        }
        out
    }

    /// Ticks until something is consumed (at most `limit` ticks); returns the tick's output.
    fn until_consumed(&mut self, limit: u64) -> TickOutput {
        for _ in 0..limit {
            let out = self.tick();
            if out.record.consumed.is_some() || out.ending.is_some() {
                return out;
            }
        }
        panic!("nothing consumed within {limit} ticks");
    }

    /// A job started at `first` (prefill over, `first` consumed).
    fn started_at(first: u64) -> Self {
        let mut h = Harness::new();
        h.push([start(first)]);
        let out = h.until_consumed(100);
        assert_eq!(out.record.consumed.map(|s| s.seq), Some(first));
        h
    }
}

#[test]
fn prefill_waits_half_a_second_then_takes_one_setpoint_per_tick() {
    let mut h = Harness::new();
    // 500 ms at 40 ms: 13 ticks (less than half the lookahead of 64).
    assert_eq!(h.core.prefill_ticks, 13);
    let out = h.tick();
    assert!(out.record.consumed.is_none() && !out.record.underrun);
    assert_eq!(out.feedback.state(), Ok(ControllerState::Waiting));
    h.push([start(0)]);
    h.push((1..20).map(sp));
    let mut consumed_at = Vec::new();
    for _ in 0..20 {
        let out = h.tick();
        if let Some(s) = out.record.consumed {
            consumed_at.push((out.record.tick, s.seq));
        }
        assert!(!out.record.underrun, "{:?}", out.record);
    }
    // Setpoints arrived before tick 1; the first is taken 13 ticks later, then one per tick.
    assert_eq!(consumed_at.first(), Some(&(14, 0)));
    assert_eq!(consumed_at.len(), 7);
    assert!(consumed_at
        .windows(2)
        .all(|w| w[1] == (w[0].0 + 1, w[0].1 + 1)));
}

#[test]
fn prefill_is_capped_at_half_the_lookahead() {
    let core = ControllerCore::new(
        &RobotModel::m16ib(),
        ControllerConfig {
            period_ns: 2_000_000,
            lookahead: 64,
            ..config()
        },
    );
    // 500 ms at 2 ms would be 250 ticks: the ring of 64 would run dry long before.
    assert_eq!(core.prefill_ticks, 32);
}

#[test]
fn a_job_starts_only_at_a_stream_start_and_what_came_before_uses_no_tick() {
    let mut h = Harness::new();
    // Left over from a planner that rewound for another controller: not a start.
    h.push([sp(7), sp(8), start(3), sp(4)]);
    let out = h.until_consumed(100);
    assert_eq!(out.record.consumed.map(|s| s.seq), Some(3));
    assert_eq!(out.record.duplicates, 2, "dropped in the same tick");
    assert_eq!(out.feedback.last_consumed(), Some(3));
    assert_eq!(out.feedback.state(), Ok(ControllerState::Running));
    let out = h.tick();
    assert_eq!(out.record.consumed.map(|s| s.seq), Some(4));
}

#[test]
fn duplicates_are_dropped_without_using_the_tick() {
    let mut h = Harness::started_at(0);
    h.push([sp(0), start(0), sp(1), sp(1), sp(2)]);
    let out = h.tick();
    assert_eq!(out.record.consumed.map(|s| s.seq), Some(1));
    assert_eq!(out.record.duplicates, 2);
    let out = h.tick();
    assert_eq!(out.record.consumed.map(|s| s.seq), Some(2));
    assert_eq!(out.record.duplicates, 1);
    assert!(out.ending.is_none());
}

/// While the reserve fills (here: two setpoints of about 25), the arm rests on the first
/// setpoint, so a refusal then ends the run at once.
#[test]
fn a_gap_is_a_fault_and_the_arm_rests_where_it_was() {
    let mut h = Harness::started_at(0);
    h.push([sp(1), sp(3)]);
    h.tick();
    let out = h.tick();
    assert_eq!(
        out.ending,
        Some(Ending::Fault {
            seq: 3,
            why: Rejection::Gap { expected: 2 }
        })
    );
    assert_eq!(
        out.record.rejected,
        Some((3, Rejection::Gap { expected: 2 }))
    );
    assert!(!out.record.underrun, "a refusal is not an underrun");
    assert_eq!(
        out.record.motion,
        MotionState::Held(StopReason::Refused {
            seq: 3,
            why: Rejection::Gap { expected: 2 }
        })
    );
    assert_eq!(out.command.map(|c| c.joints), Some(sp(0).joints));
    assert_eq!(out.feedback.state(), Ok(ControllerState::Holding));
    assert_eq!(out.feedback.last_consumed(), Some(1));
    assert_eq!(out.ending.unwrap().code(), "refused");
}

#[test]
fn a_refused_setpoint_faults_and_a_failed_end_marker_is_the_planners_abort() {
    let mut h = Harness::started_at(0);
    let mut fast = sp(1);
    fast.joints[3] += 0.5; // 350 deg/s x 40 ms = 0.244 rad at most
    h.push([fast]);
    let out = h.tick();
    assert!(matches!(
        out.ending,
        Some(Ending::Fault {
            seq: 1,
            why: Rejection::TooFast { joint: 3, .. }
        })
    ));
    assert_eq!(out.command.map(|c| c.at_seq), Some(0));

    let mut h = Harness::started_at(0);
    let mut marker = sp(1);
    marker.status = 1; // budget exhausted
    marker.set_end_of_job(true);
    h.push([marker]);
    let out = h.tick();
    assert_eq!(
        out.ending,
        Some(Ending::PlannerAborted {
            seq: 1,
            why: Rejection::FailedReach { code: 1 }
        })
    );
    assert_eq!(out.feedback.state(), Ok(ControllerState::Finished));
    assert_eq!(out.ending.unwrap().code(), "planner_aborted");
}

#[test]
fn an_underrun_is_counted_and_taking_resumes_when_setpoints_return() {
    let mut h = Harness::started_at(0);
    for i in 1..=3 {
        let out = h.tick();
        assert!(out.record.underrun);
        assert_eq!(out.feedback.underruns, i);
        assert_eq!(out.feedback.state(), Ok(ControllerState::Holding));
        // The reserve is still filling: the arm rests on the first setpoint.
        assert_eq!(
            out.command.map(|c| (c.at_seq, c.joints)),
            Some((0, sp(0).joints))
        );
        assert_eq!(out.record.motion, MotionState::Filling);
        assert!(out.ending.is_none());
    }
    h.push([sp(1), sp(2)]);
    let out = h.tick();
    assert!(!out.record.underrun);
    assert_eq!(out.record.consumed.map(|s| s.seq), Some(1));
    assert_eq!(out.feedback.state(), Ok(ControllerState::Running));
    assert_eq!(out.feedback.underruns, 3);
    assert_eq!(out.command.map(|c| c.at_seq), Some(0));
}

/// The end of the job in the reserve: the motion starts (it needs no more reserve; from rest,
/// as the job started mid-way at seq 97), runs to the last setpoint, and the run finishes when
/// the command is on it.
#[test]
fn the_end_of_job_setpoint_finishes_the_run_once_the_motion_reaches_it() {
    let mut h = Harness::started_at(97);
    h.push([sp(98), sp(99)]);
    assert!(h.tick().ending.is_none());
    let out = h.tick();
    assert_eq!(out.record.consumed.map(|s| s.seq), Some(99));
    assert!(out.ending.is_none(), "consumed, not yet reached");
    assert_eq!(out.feedback.last_executed(), Some(97));
    let mut ticks = 0;
    let out = loop {
        let out = h.tick();
        assert!(out.record.consumed.is_none() && !out.record.underrun);
        ticks += 1;
        if out.ending.is_some() {
            break out;
        }
        assert!(ticks < 100, "the motion did not reach the end");
    };
    assert_eq!(out.command.map(|c| c.joints), Some(sp(99).joints));
    assert_eq!(out.record.motion, MotionState::AtEnd);
    assert_eq!(out.ending, Some(Ending::Finished));
    assert_eq!(out.feedback.state(), Ok(ControllerState::Finished));
    assert_eq!(out.feedback.last_consumed(), Some(99));
    assert_eq!(out.feedback.last_executed(), Some(99));
    assert_eq!(out.feedback.consumed, 3);
    assert_eq!(out.feedback.job_fingerprint, JOB);
    assert_eq!(out.feedback.controller_id, 4242);
}

#[test]
fn no_planner_within_the_idle_timeout_ends_the_run() {
    let mut h = Harness::new();
    for _ in 0..49 {
        assert!(h.tick().ending.is_none());
    }
    let out = h.tick();
    assert_eq!(out.ending, Some(Ending::IdleTimeout { started: false }));
    assert_eq!(out.ending.unwrap().code(), "no_planner");
    assert_eq!(out.feedback.state(), Ok(ControllerState::Waiting));
}

#[test]
fn holding_for_the_idle_timeout_after_the_start_ends_the_run() {
    let mut h = Harness::started_at(0);
    // Duplicates are no progress either.
    h.push([sp(0)]);
    for _ in 0..49 {
        assert!(h.tick().ending.is_none());
    }
    let out = h.tick();
    assert_eq!(out.ending, Some(Ending::IdleTimeout { started: true }));
    assert_eq!(out.feedback.underruns, 50);
}

#[test]
fn a_take_waits_until_the_previous_one_is_announced() {
    let mut h = Harness::started_at(0);
    h.publish_feedback = false;
    h.push((1..5).map(sp));
    let out = h.tick();
    assert_eq!(out.record.consumed.map(|s| s.seq), Some(1));
    // The feedback of seq 1 has not been published: no second unconfirmed take.
    for _ in 0..3 {
        let out = h.tick();
        assert!(out.record.feedback_hold && out.record.consumed.is_none());
        assert!(!out.record.underrun, "setpoints are there: not an underrun");
        assert_eq!(out.feedback.state(), Ok(ControllerState::Holding));
        assert_eq!(out.feedback.underruns, 0);
    }
    assert_eq!(h.took, vec![0, 1], "nothing taken from the ring while held");
    h.announced = 2;
    let out = h.tick();
    assert_eq!(out.record.consumed.map(|s| s.seq), Some(2));
    assert!(!out.record.feedback_hold);
}

#[test]
fn feedback_says_what_was_taken_and_what_the_motion_reached() {
    let mut h = Harness::new();
    let fb = h.core.feedback();
    assert_eq!((fb.last_consumed(), fb.last_executed()), (None, None));
    assert_eq!(fb.controller_id, 4242);
    h.push([start(10), sp(11)]);
    let out = h.until_consumed(100);
    assert_eq!(out.feedback.last_consumed(), Some(10));
    // The arm is told the first setpoint at once: it has reached it.
    assert_eq!(out.feedback.last_executed(), Some(10));
    assert_eq!(out.feedback.tick, out.record.tick);
    assert_eq!(out.record.age_ns, 5_010 - 1_010);
    let out = h.tick();
    // Taken, and in the reserve ahead of the commanded motion.
    assert_eq!(
        (out.feedback.last_consumed(), out.feedback.last_executed()),
        (Some(11), Some(10))
    );
}

#[test]
fn a_stop_request_or_a_transport_failure_ends_the_run() {
    let mut h = Harness::started_at(0);
    h.push([sp(1)]);
    let out = h.tick_with_stop(true);
    assert_eq!(
        out.record.consumed.map(|s| s.seq),
        Some(1),
        "the tick completes"
    );
    assert_eq!(out.ending, Some(Ending::Interrupted));

    let mut core = core();
    core.begin_tick(TickInput::default());
    assert!(core.wants_buffer_state());
    core.transport_failed(IpcError::NoController {
        service: "x/setpoints".into(),
    });
    assert!(!core.wants_setpoint());
    let out = core.end_tick(false);
    assert!(matches!(out.ending, Some(Ending::Ipc(_))));
    assert_eq!(out.ending.unwrap().code(), "transport_failure");
}

#[test]
fn every_ending_has_a_listed_code() {
    let why = Rejection::Malformed;
    for e in [
        Ending::Finished,
        Ending::PlannerAborted { seq: 1, why },
        Ending::Fault { seq: 1, why },
        Ending::IdleTimeout { started: false },
        Ending::IdleTimeout { started: true },
        Ending::Interrupted,
    ] {
        assert!(Ending::CODES.contains(&e.code()), "{e:?}");
    }
}
