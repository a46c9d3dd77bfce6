//! The protocol cores allocate nothing per step: the library's counting allocator as this test's
//! global allocator shows that a controller core ticking through a whole job (prefill,
//! duplicates, underruns) and a planner core streaming one (planning each row with the real
//! planner, the sends' outcomes scripted) make no heap allocation once warmed up. A control
//! allocation inside the same window shows the counter counts.

mod common;

use common::alloc::allocations_in;
use deburr::alloc_count::CountingAllocator;
use deburr::job::JobSpec;
use deburr::kinematics::RobotModel;
use deburr::stream::controller_core::{ControllerConfig, ControllerCore, Ending, TickInput};
use deburr::stream::planner_core::{PlannerAction, PlannerConfig, PlannerCore, SendOutcome};
use deburr::stream::source::{setpoint_of, PlanSource, SetpointSource};
use deburr_ipc::{ControllerFeedback, Setpoint};
use std::collections::VecDeque;
use std::hint::black_box;

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

fn job() -> JobSpec {
    JobSpec::default()
}

#[test]
fn the_controller_core_ticks_a_whole_job_without_allocating() {
    let model = RobotModel::m16ib();
    let job = job();
    let mut source = PlanSource::new(&model, job);
    let total = source.total_rows();
    let fingerprint = source.fingerprint();
    // The ring's contents, made before counting: a duplicate every 50 rows and a gap in
    // delivery (an underrun) every 300.
    let mut ring: VecDeque<Option<Setpoint>> = VecDeque::new();
    while let Some(row) = source.next_row() {
        let mut sp = setpoint_of(&row, total, fingerprint);
        sp.set_stream_start(row.row == 0);
        ring.push_back(Some(sp));
        if row.row % 50 == 49 {
            ring.push_back(Some(sp));
        }
        if row.row % 300 == 299 {
            ring.push_back(None);
        }
    }
    let mut core = ControllerCore::new(
        &model,
        ControllerConfig {
            period_ns: 40_000_000,
            lookahead: 64,
            speed_check_period_s: 0.04,
            idle_timeout_ns: 60_000_000_000,
            controller_id: 1,
        },
    );
    let mut tick = 0u64;
    let mut announced = 0;
    let (mut duplicates, mut underruns, mut finished) = (0u32, 0u64, false);
    let mut step = |core: &mut ControllerCore, ring: &mut VecDeque<Option<Setpoint>>| {
        core.begin_tick(TickInput {
            index: tick,
            time_ns: (tick + 1) * 40_000_000,
            lateness_ns: 1_000,
            skipped: 0,
            announced_consumed: announced,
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
        duplicates += out.record.duplicates;
        underruns += out.record.underrun as u64;
        finished = out.ending == Some(Ending::Finished);
        black_box(&out);
        out.ending.is_some()
    };
    for _ in 0..40 {
        step(&mut core, &mut ring);
    }
    let mut ended = false;
    let made = allocations_in(|| {
        while !ended {
            ended = step(&mut core, &mut ring);
        }
    });
    assert!(ended && finished, "the job ran to its end");
    // 32 duplicates queued, the last after the end of the job; 5 missing deliveries.
    assert_eq!(
        (duplicates, underruns),
        (31, 5),
        "duplicates and underruns were exercised"
    );
    assert_eq!(made, 0, "the controller core allocated {made} times");
    assert!(
        allocations_in(|| drop(black_box(vec![1u8; 16]))) > 0,
        "the counter counts"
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
            PlannerAction::Plan { row } => {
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
    assert_eq!(made, 0, "the planner core allocated {made} times");
}
