//! The protocol cores allocate nothing per step: the library's counting allocator as this test's
//! global allocator shows that a controller core ticking through a whole job (prefill,
//! duplicates, underruns, a stop on its braking reserve and the ramp back up, a feed override;
//! and, in a run of its own, a refused setpoint's stop) and a planner core streaming one (planning each row with the real
//! planner, the sends' outcomes scripted) make no heap allocation once warmed up. A control
//! allocation inside the same window shows the counter counts.

use crate::common;

use common::alloc::allocations_in;
use deburr::job::JobSpec;
use deburr::kinematics::RobotModel;
use deburr::stream::{
    default_refill_below, PlannerAction, PlannerConfig, PlannerCore, SendOutcome,
};
use deburr::stream::{setpoint_of, PlanSource, SetpointSource};
use deburr::stream::{ControllerConfig, ControllerCore, Ending, TickInput};
use deburr_ipc::{ControllerFeedback, Setpoint};
use std::collections::VecDeque;
use std::hint::black_box;

fn job() -> JobSpec {
    JobSpec::default()
}

/// The ring's contents of the default job, made before counting: a duplicate every 50 rows, a
/// missing delivery (an underrun) every 300, a planner gone for 80 ticks after row 1000 (the
/// motion brakes on the reserve, rests, and ramps back up), and with `bad` that row jumping
/// J4 by 0.3 rad (refused: a stop on the reserve, then the fault).
fn ring_of_the_job(model: &RobotModel, bad: Option<u64>) -> VecDeque<Option<Setpoint>> {
    let mut source = PlanSource::new(model, job());
    let total = source.total_rows();
    let fingerprint = source.fingerprint();
    let mut ring: VecDeque<Option<Setpoint>> = VecDeque::new();
    while let Some(row) = source.next_row() {
        let mut sp = setpoint_of(&row, total, fingerprint);
        sp.set_stream_start(row.row == 0);
        if bad == Some(row.row) {
            sp.joints[3] += 0.3;
        }
        ring.push_back(Some(sp));
        if row.row % 50 == 49 {
            ring.push_back(Some(sp));
        }
        if row.row % 300 == 299 {
            ring.push_back(None);
        }
        if row.row == 1000 {
            ring.extend(std::iter::repeat_n(None, 80));
        }
    }
    ring
}

/// What ticking a core through a ring did.
#[derive(Debug, Default)]
struct Ticked {
    duplicates: u32,
    underruns: u64,
    slowed: u64,
    held: u64,
    ending: Option<Ending>,
    allocations: u64,
}

/// Ticks `core` through `ring` (40 ms, feedback announced at once, the feed at 40 % for
/// ticks 600..900) to the end of the run, counting allocations after 40 ticks of warm-up.
fn tick_through(core: &mut ControllerCore, ring: &mut VecDeque<Option<Setpoint>>) -> Ticked {
    let mut tick = 0u64;
    let mut announced = 0;
    let mut t = Ticked::default();
    let mut step = |core: &mut ControllerCore, t: &mut Ticked| {
        core.begin_tick(TickInput {
            index: tick,
            time_ns: (tick + 1) * 40_000_000,
            lateness_ns: 1_000,
            skipped: 0,
            announced_consumed: announced,
            motion_time_ns: tick * 40_000_000,
            // An override to 40 % for a while: the ramps allocate nothing either.
            feed_percent: Some(if (600..900).contains(&tick) { 40 } else { 100 }),
        });
        tick += 1;
        if core.wants_buffer_state() {
            core.buffer_state(ring.front().is_some_and(Option::is_some));
        }
        while core.wants_setpoint() {
            match ring.pop_front() {
                Some(Some(sp)) => core.offer(&sp, 5_000),
                Some(None) | None => core.ring_empty(),
            }
        }
        let out = core.end_tick(false);
        announced = out.feedback.consumed;
        t.duplicates += out.record.duplicates;
        t.underruns += out.record.underrun as u64;
        t.slowed += out.record.motion.slowed() as u64;
        t.held += out.record.motion.held() as u64;
        black_box(&out);
        if out.ending.is_some() {
            t.ending = out.ending;
            return true;
        }
        false
    };
    for _ in 0..40 {
        step(core, &mut t);
    }
    let mut ended = false;
    t.allocations = allocations_in(|| {
        while !ended {
            ended = step(core, &mut t);
        }
    });
    t
}

fn core(model: &RobotModel) -> ControllerCore {
    ControllerCore::new(
        model,
        ControllerConfig {
            period_ns: 40_000_000,
            lookahead: 64,
            speed_check_period_s: 0.04,
            idle_timeout_ns: 60_000_000_000,
            controller_id: 1,
            feed_percent: 100,
        },
    )
}

#[test]
fn the_controller_core_ticks_a_whole_job_without_allocating() {
    let model = RobotModel::m16ib();
    let mut ring = ring_of_the_job(&model, None);
    let mut core = core(&model);
    let t = tick_through(&mut core, &mut ring);
    assert_eq!(t.ending, Some(Ending::Finished), "the job ran to its end");
    // 32 duplicates queued, the last after the end of the job; 5 + 80 missing deliveries.
    assert_eq!(
        (t.duplicates, t.underruns),
        (31, 85),
        "duplicates and underruns were exercised"
    );
    assert!(t.held > 0 && t.slowed > 0, "a stop and a resume: {t:?}");
    assert_eq!(
        t.allocations, 0,
        "the controller core allocated {} times",
        t.allocations
    );
    assert!(
        allocations_in(|| drop(black_box(vec![1u8; 16]))) > 0,
        "the counter counts"
    );
}

#[test]
fn a_refusal_and_its_stop_on_the_reserve_allocate_nothing() {
    let model = RobotModel::m16ib();
    let mut ring = ring_of_the_job(&model, Some(700));
    let mut core = core(&model);
    let t = tick_through(&mut core, &mut ring);
    assert!(
        matches!(t.ending, Some(Ending::Fault { seq: 700, .. })),
        "{t:?}"
    );
    assert!(t.slowed > 10, "braked before the fault: {t:?}");
    assert_eq!(
        t.allocations, 0,
        "the controller core allocated {} times",
        t.allocations
    );
}

#[test]
fn the_planner_core_streams_a_whole_job_without_allocating() {
    let model = RobotModel::m16ib();
    let mut source = PlanSource::new(&model, job());
    let total = source.total_rows();
    let mut core = PlannerCore::new(
        PlannerConfig {
            service: "deburr/alloc/setpoints".into(),
            total_rows: total,
            fingerprint: source.fingerprint(),
            lookahead: 64,
            controller_timeout_ns: 60_000_000_000,
            resume_from: None,
            refill_below: default_refill_below(64),
        },
        0,
        false,
    )
    .unwrap();
    // The scripted controller takes each setpoint as it is delivered and confirms it.
    let mut fb = ControllerFeedback {
        controller_id: 9,
        job_fingerprint: source.fingerprint(),
        ..ControllerFeedback::default()
    };
    let mut now = 0u64;
    let mut step = |core: &mut PlannerCore, source: &mut PlanSource| -> bool {
        now += 1_000;
        match core.next_action(now) {
            PlannerAction::Plan { row, .. } => {
                source.seek(row);
                let row = source.next_row();
                core.on_row(row.as_ref());
            }
            PlannerAction::Send(sp) => {
                core.on_send(SendOutcome::Delivered, now);
                fb.last_consumed_seq = sp.seq;
                fb.last_executed_seq = sp.seq;
                fb.consumed += 1;
                core.on_feedback(&fb);
            }
            PlannerAction::Wait(_) => {}
            PlannerAction::Finished => return true,
            PlannerAction::GiveUp(e) => panic!("{e}"),
        }
        while core.take_event().is_some() {}
        false
    };
    for _ in 0..100 {
        assert!(!step(&mut core, &mut source));
    }
    let mut finished = false;
    let made = allocations_in(|| {
        while !finished {
            finished = step(&mut core, &mut source);
        }
    });
    assert!(finished);
    assert_eq!(core.sent(), total);
    // Solved in bursts of 33 (from 31 queued back up to 64): the first fill, then one burst
    // every 33 sends.
    assert_eq!(core.bursts(), 1 + (total - 64).div_ceil(33));
    assert_eq!(made, 0, "the planner core allocated {made} times");
}
