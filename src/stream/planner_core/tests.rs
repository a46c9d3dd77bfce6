//! The planner core driven by a scripted ring and controllers ([`super::sim`]), the way the
//! publishing loop drives it.

use super::sim::*;
use super::*;

#[test]
fn a_fresh_planner_fills_the_ring_from_row_0_marked_as_a_stream_start() {
    let sim = Sim::streaming();
    let sent: Vec<(u64, u32)> = sim
        .delivered
        .iter()
        .map(|(_, sp)| (sp.seq, sp.stream_start))
        .collect();
    assert_eq!(sent.len(), L as usize);
    assert_eq!(sent[0], (0, 1));
    assert!(sent[1..]
        .iter()
        .enumerate()
        .all(|(i, s)| *s == (i as u64 + 1, 0)));
    assert_eq!(sim.delivered[5].1.joints, joints_of(5));
    assert_eq!(sim.core.resumed_at(), 0);
}

#[test]
fn a_controller_that_never_comes_ends_the_run_after_the_timeout() {
    let mut sim = Sim::new(config(), Peer::Absent);
    let err = sim.error();
    assert!(
        err.starts_with(
            "no controller on deburr/test/setpoints connected within 3 s (waiting to send seq 0)"
        ),
        "{err}"
    );
    assert!(sim.now >= 3_000 * MS && sim.now < 3_100 * MS, "{}", sim.now);
    assert_eq!(
        sim.events,
        vec![PlannerEvent::WaitingForController { seq: 0 }]
    );
}

#[test]
fn a_restarted_planner_resumes_after_the_controllers_last_consumed_seq() {
    let mut sim = Sim::new(config(), Peer::Alive);
    // Within the start grace: nothing planned or sent before the controller's feedback.
    sim.step();
    sim.step();
    assert!(sim.delivered.is_empty() && sim.planned.is_empty());
    sim.feedback.last_consumed_seq = 199;
    sim.feedback.last_executed_seq = 199;
    sim.feedback.job_fingerprint = JOB;
    let fb = sim.feedback;
    sim.core.on_feedback(&fb);
    sim.fill();
    assert_eq!(sim.core.resumed_at(), 200);
    assert_eq!(sim.delivered[0].1.seq, 200);
    assert_eq!(sim.delivered[0].1.stream_start, 1);
    assert_eq!(sim.delivered[0].1.joints, joints_of(200));
    assert_eq!(sim.events, vec![PlannerEvent::Resumed { seq: 200 }]);
}

#[test]
fn a_connected_controller_that_says_nothing_within_the_grace_gets_row_0() {
    let mut sim = Sim::new(config(), Peer::Alive);
    sim.fill();
    while sim.delivered.is_empty() {
        sim.step();
    }
    assert_eq!(sim.delivered[0].1.seq, 0);
    assert!(sim.now >= START_GRACE_NS);
}

#[test]
fn the_job_ends_when_the_controller_has_executed_the_last_row() {
    let mut sim = Sim::streaming();
    sim.take(TOTAL as usize - 1, true);
    assert!(sim.outcome.is_none());
    // Everything is sent; the last one consumed but not yet executed is not the end.
    sim.confirm(TOTAL - 1, Some(TOTAL - 2));
    for _ in 0..10 {
        sim.step();
    }
    assert!(sim.outcome.is_none());
    sim.confirm(TOTAL - 1, Some(TOTAL - 1));
    assert!(sim.run_out().is_ok());
    assert_eq!(sim.core.sent(), TOTAL);
    assert_eq!(sim.core.controller_restarts(), 0);
}

#[test]
fn a_successor_continues_after_the_last_executed_seq_marked_as_a_stream_start() {
    let mut sim = Sim::streaming();
    // The commanded motion trails what was taken by 10 setpoints (a braking reserve).
    sim.exec_lag = 10;
    assert_eq!(sim.take(120, true), (0..120).collect::<Vec<_>>());
    assert_eq!(sim.feedback.last_executed(), Some(109));
    sim.controller_leaves(Peer::Dead);
    sim.fill();
    assert_eq!(
        sim.events,
        vec![PlannerEvent::ControllerWentAway { resume: 110 }]
    );
    sim.successor(true);
    sim.fill();
    let to_successor = sim.sent_to(2);
    assert_eq!(
        to_successor[0], 110,
        "setpoints taken but not executed are sent again"
    );
    assert_eq!(
        sim.delivered
            .iter()
            .find(|(g, _)| *g == 2)
            .unwrap()
            .1
            .stream_start,
        1
    );
    assert_eq!(sim.core.controller_restarts(), 1);
    sim.exec_lag = 0;
    let took = sim.take(TOTAL as usize, true);
    assert_eq!(took, (110..TOTAL).collect::<Vec<_>>());
    assert!(sim.run_out().is_ok());
}

#[test]
fn a_successor_named_by_its_feedback_before_the_old_one_was_missed_gets_a_rewind() {
    let mut sim = Sim::streaming();
    sim.take(100, true);
    // The first controller dies and a second subscribes before any send noticed.
    sim.successor(true);
    sim.fill();
    assert_eq!(
        sim.events,
        vec![PlannerEvent::ControllerTookOver { resume: 100 }]
    );
    assert_eq!(sim.sent_to(2)[0], 100);
    assert_eq!(sim.core.controller_restarts(), 1);
}

#[test]
fn no_successor_within_the_timeout_ends_the_run_naming_the_seq() {
    let mut sim = Sim::streaming();
    sim.take(50, true);
    sim.controller_leaves(Peer::Absent);
    let err = sim.error();
    assert!(
        err.starts_with(
            "no controller on deburr/test/setpoints taking over within 3 s (waiting to send seq 50)"
        ),
        "{err}"
    );
}

#[test]
fn a_controller_that_took_setpoints_without_feedback_stops_the_planner() {
    // Issue 15: a naive controller takes 100 and leaves without ever publishing feedback.
    let mut sim = Sim::streaming();
    assert_eq!(sim.take(100, false), (0..100).collect::<Vec<_>>());
    sim.controller_leaves(Peer::Absent);
    sim.fill();
    let unconfirmed = sim.unaccounted();
    assert_eq!(
        unconfirmed,
        Unconfirmed {
            first: 0,
            certainly_through: Some(99),
            possibly_through: 99 + L,
            confirmed: None,
            published_feedback: false,
        }
    );
    let msg = sim
        .outcome
        .as_ref()
        .unwrap()
        .as_ref()
        .unwrap_err()
        .to_string();
    for part in [
        "went away without confirming setpoints",
        "seqs 0..=99 were certainly taken",
        "seq 163 was delivered into a ring of 64",
        "and 100..=163 may have been",
        "it published no feedback",
        "deburr planner --resume-from SEQ",
        "e.g. 100",
    ] {
        assert!(msg.contains(part), "{part:?} not in {msg}");
    }
    // A successor gets nothing at all from this planner.
    sim.successor(true);
    assert!(sim.sent_to(2).is_empty());
    assert_eq!(sim.core.controller_restarts(), 0);
}

#[test]
fn a_controller_whose_feedback_stopped_short_of_what_it_took_stops_the_planner() {
    let mut sim = Sim::streaming();
    sim.take(50, true);
    sim.take(50, false); // 50..99 taken, feedback still says 49
    sim.controller_leaves(Peer::Dead);
    sim.fill();
    let unconfirmed = sim.unaccounted();
    assert_eq!(unconfirmed.first, 50);
    assert_eq!(unconfirmed.certainly_through, Some(99));
    assert_eq!(unconfirmed.confirmed, Some(49));
}

#[test]
fn the_race_of_a_kill_between_a_take_and_its_feedback_fails_safe() {
    let mut sim = Sim::streaming();
    sim.take(80, true);
    // Seq 80 taken; the process is killed before its feedback was published.
    assert_eq!(sim.take(1, false), vec![80]);
    sim.controller_leaves(Peer::Dead);
    sim.fill();
    let unconfirmed = sim.unaccounted();
    assert_eq!(
        (unconfirmed.first, unconfirmed.certainly_through),
        (80, Some(80))
    );
}

#[test]
fn a_controller_that_confirmed_every_take_is_followed_without_a_stop() {
    let mut sim = Sim::streaming();
    sim.take(20, true);
    // Delivered up to 83: seq 19 certainly taken, and confirmed.
    assert_eq!(sim.core.ledger().certainly_taken(), Some(19));
    sim.controller_leaves(Peer::Dead);
    sim.fill();
    assert!(sim.outcome.is_none(), "{:?}", sim.outcome);
    sim.successor(true);
    sim.fill();
    assert_eq!(sim.sent_to(2)[0], 20);
}

#[test]
fn resume_from_starts_where_the_operator_says_whatever_feedback_says() {
    let cfg = PlannerConfig {
        resume_from: Some(100),
        ..config()
    };
    let mut sim = Sim::new(cfg, Peer::Alive);
    sim.fill();
    assert_eq!(sim.delivered[0].1.seq, 100);
    assert_eq!(sim.delivered[0].1.stream_start, 1);
    assert_eq!(sim.core.resumed_at(), 100);
    assert!(sim.events.is_empty());
    // A successor after this controller never starts before the operator's seq.
    sim.take(10, true);
    sim.controller_leaves(Peer::Dead);
    sim.fill();
    sim.successor(true);
    sim.fill();
    assert_eq!(sim.sent_to(2)[0], 110);

    let err = PlannerCore::new(
        PlannerConfig {
            resume_from: Some(TOTAL),
            ..config()
        },
        0,
        false,
    )
    .err()
    .unwrap();
    assert_eq!(
        err.to_string(),
        "--resume-from 400: the job has 400 rows (seq 0 to 399); accepted a seq below 400"
    );
}

#[test]
fn a_controller_alive_but_not_consuming_ends_the_run_after_the_timeout() {
    let mut sim = Sim::streaming();
    let err = sim.error();
    assert!(
        err.starts_with("no controller on deburr/test/setpoints consuming setpoints within 3 s (waiting to send seq 64)"),
        "{err}"
    );
    assert!(sim
        .events
        .contains(&PlannerEvent::ControllerStalled { seq: 64 }));
    // Four send waits of 1 s: the first starts the clock, the fourth passes 3 s.
    assert_eq!(sim.now, 5 * SEND_WAIT_NS, "gave up at {} ms", sim.now / MS);
}

#[test]
fn a_failed_reach_ends_the_job_with_a_marker_carrying_the_last_good_joints() {
    let mut sim = Sim::new(config(), Peer::Absent);
    sim.peer = Peer::Alive;
    sim.failing = vec![30];
    sim.fill();
    let last = sim.delivered.last().unwrap().1;
    assert_eq!(last.seq, 30);
    assert_eq!(last.end_of_job, 1);
    assert_eq!(last.status, 1);
    assert_eq!(last.joints, joints_of(29));
    assert_eq!(sim.delivered.len(), 31);
    assert!(
        !sim.planned.contains(&31),
        "nothing planned after the failure"
    );
    sim.take(30, true);
    sim.feedback.set_state(ControllerState::Finished);
    let fb = sim.feedback;
    sim.core.on_feedback(&fb);
    let err = sim.error();
    assert!(
        err.starts_with("row 30 (turn 0, edge 0, index 30) failed"),
        "{err}"
    );
}

#[test]
fn a_failed_first_row_after_a_resume_asks_for_the_row_before_it() {
    let cfg = PlannerConfig {
        resume_from: Some(250),
        ..config()
    };
    let mut sim = Sim::new(cfg, Peer::Alive);
    sim.failing = vec![250];
    sim.fill();
    assert_eq!(sim.planned, vec![250, 249]);
    let marker = sim.delivered[0].1;
    assert_eq!(
        (marker.seq, marker.end_of_job, marker.stream_start),
        (250, 1, 1)
    );
    assert_eq!(marker.joints, joints_of(249));
}

#[test]
fn feedback_of_another_job_is_refused() {
    let mut sim = Sim::new(config(), Peer::Alive);
    sim.feedback.job_fingerprint = 0x07e4;
    sim.feedback.last_consumed_seq = 3;
    let fb = sim.feedback;
    sim.core.on_feedback(&fb);
    let err = sim.error();
    assert!(err.contains("is executing another job"), "{err}");
}

#[test]
fn a_successor_that_announces_itself_before_subscribing_is_one_restart() {
    // The planner noticed the death first: the successor's feedback opens its account, its
    // subscription starts the stream.
    let mut sim = Sim::streaming();
    sim.take(30, true);
    sim.controller_leaves(Peer::Dead);
    sim.fill();
    sim.successor(true);
    sim.peer = Peer::Absent; // announced, not yet subscribed
    for _ in 0..5 {
        sim.step();
    }
    assert!(sim.sent_to(2).is_empty());
    sim.peer = Peer::Alive;
    sim.fill();
    assert_eq!(sim.sent_to(2)[0], 30);
    assert_eq!(sim.core.controller_restarts(), 1);

    // The successor's feedback came first: a rewind, then sends wait for its subscription
    // instead of counting it as gone.
    let mut sim = Sim::streaming();
    sim.take(30, true);
    sim.successor(true);
    sim.peer = Peer::Absent;
    // The rewind's first burst solves L rows, then the sends begin.
    for _ in 0..L + 5 {
        sim.step();
    }
    assert!(sim.sent_to(2).is_empty());
    sim.peer = Peer::Alive;
    sim.fill();
    assert_eq!(sim.sent_to(2)[0], 30);
    assert_eq!(sim.core.controller_restarts(), 1);
    assert_eq!(
        sim.events,
        vec![
            PlannerEvent::ControllerTookOver { resume: 30 },
            PlannerEvent::WaitingForController { seq: 30 }
        ]
    );
}

#[test]
fn a_controller_that_never_said_a_word_stops_the_planner_even_when_nothing_is_certain() {
    // Ten taken of a full ring of 64 and gone before the planner refilled: no delivery proves a
    // take, but a controller that published no feedback at all may have consumed any of them.
    let mut sim = Sim::streaming();
    sim.ring.drain(..10);
    sim.controller_leaves(Peer::Absent);
    sim.fill();
    let unconfirmed = sim.unaccounted();
    assert_eq!(
        unconfirmed,
        Unconfirmed {
            first: 0,
            certainly_through: None,
            possibly_through: 63,
            confirmed: None,
            published_feedback: false,
        }
    );
    let msg = sim
        .outcome
        .as_ref()
        .unwrap()
        .as_ref()
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains(
            "seqs 0..=63 were delivered and may have been taken, but it published no feedback"
        ),
        "{msg}"
    );
}

#[test]
fn a_failed_first_row_ends_the_job_when_the_controller_finishes_on_the_marker() {
    let mut sim = Sim::new(config(), Peer::Absent);
    sim.peer = Peer::Alive;
    sim.failing = vec![0];
    sim.fill();
    assert_eq!(sim.delivered.len(), 1);
    let marker = sim.delivered[0].1;
    assert_eq!((marker.seq, marker.end_of_job, marker.status), (0, 1, 1));
    // The controller refused it as the planner's abort: finished, nothing consumed.
    sim.feedback.set_state(ControllerState::Finished);
    let fb = sim.feedback;
    sim.core.on_feedback(&fb);
    let err = sim.error();
    assert!(
        err.starts_with("row 0 (turn 0, edge 0, index 0) failed"),
        "{err}"
    );
}

/// Runs the job to its end with a controller that takes and confirms one setpoint at a time,
/// checking after each take that the ring was topped up again (one delivery per take).
fn run_confirming_each_take(sim: &mut Sim) {
    let mut took = 0u64;
    while (took as usize) < TOTAL as usize {
        assert_eq!(sim.take(1, true).len(), 1);
        took += 1;
        let expected = (L + took).min(TOTAL);
        assert_eq!(sim.delivered.len() as u64, expected, "after {took} takes");
    }
    sim.confirm(TOTAL - 1, Some(TOTAL - 1));
    assert!(sim.run_out().is_ok());
}

#[test]
fn rows_are_solved_in_bursts_from_below_the_mark_back_up_to_the_lookahead() {
    // The default mark (half of 64): the queue of solved setpoints is filled back up to 64 once
    // fewer than 32 wait, so 33 rows are solved back to back; the ring stays full, paced by the
    // controller as without bursts.
    let mut sim = Sim::streaming();
    run_confirming_each_take(&mut sim);
    // The first burst fills the queue, then 33 rows per burst (whenever 31 are left queued,
    // the ring's first fill included) until the job's 400 rows are solved (336 = 10 x 33 + 6).
    let mut expected = vec![64];
    expected.extend([33; 10]);
    expected.push(6);
    assert_eq!(sim.runs(b'P'), expected);
    // Between two bursts, 33 sends: the queue's 64 less the 31 below the mark.
    let sends = sim.runs(b'S');
    assert!(
        sends[..sends.len() - 1].iter().all(|&n| n == 33),
        "{sends:?}"
    );
    assert_eq!(sim.core.bursts(), 12);
    let mut starts = vec![0];
    starts.extend((0..11).map(|k| 64 + 33 * k));
    assert_eq!(
        sim.burst_starts, starts,
        "each burst's first row is flagged"
    );
    assert_eq!(sim.core.planned(), TOTAL);
    let seqs: Vec<u64> = sim.delivered.iter().map(|(_, sp)| sp.seq).collect();
    assert_eq!(seqs, (0..TOTAL).collect::<Vec<_>>());
    let starts = sim.delivered.iter().filter(|(_, sp)| sp.stream_start == 1);
    assert_eq!(
        starts.count(),
        1,
        "only the first setpoint starts the stream"
    );
}

#[test]
fn a_mark_at_the_lookahead_solves_one_row_after_each_send() {
    let mut sim = Sim::new(burst_config(L), Peer::Absent);
    sim.peer = Peer::Alive;
    sim.fill();
    run_confirming_each_take(&mut sim);
    let runs = sim.runs(b'P');
    assert_eq!(&runs[..2], &[64, 1]);
    assert!(runs[1..].iter().all(|&n| n == 1), "{runs:?}");
    assert_eq!(sim.core.bursts(), 1 + (TOTAL - L));
}

#[test]
fn a_rewind_drops_the_queued_rows_and_solves_again_from_the_successors_seq() {
    let mut sim = Sim::streaming();
    sim.take(100, true);
    // 164 delivered; the queue holds solved rows beyond them.
    assert!(sim.core.queued() > 0 && sim.core.next_seq() == 164);
    sim.controller_leaves(Peer::Dead);
    sim.fill();
    sim.successor(true);
    sim.fill();
    let to_successor = sim.sent_to(2);
    assert_eq!(to_successor, (100..164).collect::<Vec<_>>());
    let first = sim.delivered.iter().find(|(g, _)| *g == 2).unwrap().1;
    assert_eq!((first.stream_start, first.joints), (1, joints_of(100)));
    assert!(sim
        .delivered
        .iter()
        .filter(|(g, _)| *g == 2)
        .skip(1)
        .all(|(_, sp)| sp.stream_start == 0 && sp.joints == joints_of(sp.seq)));
    let took = sim.take(TOTAL as usize, true);
    assert_eq!(took, (100..TOTAL).collect::<Vec<_>>());
}

#[test]
fn a_refill_mark_outside_1_to_the_lookahead_is_refused() {
    for mark in [0, L + 1] {
        let err = PlannerCore::new(burst_config(mark), 0, false)
            .err()
            .expect("refused");
        assert_eq!(
            err.to_string(),
            format!("--refill-below {mark}: accepted 1 to 64 (the lookahead): the planner solves a burst once fewer solved setpoints than this wait to be sent")
        );
    }
    assert!(PlannerCore::new(burst_config(1), 0, false).is_ok());
}
