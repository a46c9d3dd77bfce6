//! Which streaming paths allocate: a counting global allocator (counting only on the measuring
//! thread) around the steady-state planner `send`, controller `receive`, feedback publish/read,
//! the Ticker, and a WaitSet interval tick. Also measures how regular a WaitSet tick is.
//! Findings (iceoryx2 0.10): receive paths never allocate; each send allocates once (see below).

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::time::Duration;

use deburr_ipc::iceoryx2::prelude::{CallbackProgression, WaitSetBuilder};
use deburr_ipc::*;

struct Counting;

thread_local! {
    static ARMED: Cell<bool> = const { Cell::new(false) };
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

fn count_one() {
    if ARMED.with(Cell::get) {
        ALLOCATIONS.with(|n| n.set(n.get() + 1));
    }
}

// SAFETY: forwards to the system allocator; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count_one();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count_one();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Number of allocations `f` makes on this thread.
fn allocations_in(f: impl FnOnce()) -> u64 {
    let before = ALLOCATIONS.with(Cell::get);
    ARMED.with(|a| a.set(true));
    f();
    ARMED.with(|a| a.set(false));
    ALLOCATIONS.with(Cell::get) - before
}

#[test]
fn steady_state_streaming_allocations() {
    let env = common::env("alloc");
    let planner = env.node("planner");
    let controller = env.node("controller");
    let publisher = open_setpoint_service(&planner, &common::ns(), 8, Role::Planner)
        .unwrap()
        .publisher(Duration::from_millis(50))
        .unwrap();
    let sub = open_setpoint_service(&controller, &common::ns(), 8, Role::Controller)
        .unwrap()
        .subscriber()
        .unwrap();
    let fb_pub = open_feedback_service(&controller, &common::ns(), Role::Controller)
        .unwrap()
        .publisher()
        .unwrap();
    let fb_sub = open_feedback_service(&planner, &common::ns(), Role::Planner)
        .unwrap()
        .subscriber()
        .unwrap();

    // Warm up: the first send/receive after a peer appeared (re)builds connections.
    let mut sp = Setpoint::default();
    publisher.send(&sp).unwrap();
    sub.receive().unwrap().unwrap();
    fb_pub.send(&ControllerFeedback::default()).unwrap();
    fb_sub.latest().unwrap();

    let (mut sends, mut receives) = (0, 0);
    for seq in 1..=1000u64 {
        sp.seq = seq;
        sends += allocations_in(|| {
            sp.publish_time_ns = monotonic_ns();
            publisher.send(&sp).unwrap();
        });
        let fb = ControllerFeedback {
            last_consumed_seq: seq,
            tick: seq,
            ..ControllerFeedback::default()
        };
        sends += allocations_in(|| {
            fb_pub.send(&fb).unwrap();
        });
        receives += allocations_in(|| {
            let got = sub.receive().unwrap().unwrap();
            assert_eq!(got.seq, seq);
            assert_eq!(fb_sub.latest().unwrap().map(|f| f.tick), Some(seq));
            assert_eq!(sub.receive().unwrap(), None);
            assert_eq!(fb_sub.latest().unwrap(), None);
        });
    }
    eprintln!("allocations in 1000 x (setpoint send + feedback send): {sends}; in 1000 x (receive, latest, empty receive, empty latest): {receives}");
    // Receiving never allocates.
    assert_eq!(receives, 0);
    // iceoryx2 0.10: every `loan_uninit` heap-allocates the sample's shared state (an Arc with
    // a mutex for ipc_threadsafe, an Rc for ipc), freed when the sample is sent: one per send.
    assert!(sends <= 2000, "{sends} allocations in 2000 sends");

    // A send on a full buffer (the backpressure handler runs, then the error is built): this is
    // not a real-time path, so allocation is allowed; report how much.
    for seq in 0..8 {
        publisher.send(&Setpoint { seq, ..sp }).unwrap();
    }
    let mut result = Ok(());
    let n = allocations_in(|| result = publisher.send(&sp));
    assert!(
        matches!(result, Err(IpcError::ControllerStalled { .. })),
        "{result:?}"
    );
    eprintln!("allocations in one send that waited 50 ms and failed: {n}");
}

#[test]
fn ticker_and_clock_do_not_allocate() {
    let mut ticker = Ticker::new(Duration::from_millis(4));
    let mut max_lateness = 0;
    let mut skipped = 0;
    let n = allocations_in(|| {
        for _ in 0..50 {
            let _ = monotonic_ns();
            let tick = ticker.wait();
            max_lateness = max_lateness.max(tick.lateness_ns);
            skipped += tick.skipped;
        }
    });
    eprintln!(
        "Ticker 4 ms: 50 ticks, max lateness {:.3} ms, skipped {skipped}; allocations: {n}",
        max_lateness as f64 / 1e6
    );
    assert_eq!(n, 0);
}

#[test]
fn waitset_interval_tick() {
    let waitset = WaitSetBuilder::new().create::<IpcService>().unwrap();
    let period = Duration::from_millis(4);
    let guard = waitset.attach_interval(period).unwrap();
    let mut stamps = Vec::with_capacity(64);
    // Warm up one tick.
    waitset
        .wait_and_process_once(|id| {
            assert!(id.has_event_from(&guard));
            CallbackProgression::Continue
        })
        .unwrap();
    let n = allocations_in(|| {
        for _ in 0..50 {
            waitset
                .wait_and_process_once(|id| {
                    if id.has_event_from(&guard) {
                        stamps.push(monotonic_ns());
                    }
                    CallbackProgression::Continue
                })
                .unwrap();
        }
    });
    let periods: Vec<f64> = stamps
        .windows(2)
        .map(|w| (w[1] - w[0]) as f64 / 1e6)
        .collect();
    let mean = periods.iter().sum::<f64>() / periods.len() as f64;
    let min = periods.iter().cloned().fold(f64::MAX, f64::min);
    let max = periods.iter().cloned().fold(0.0, f64::max);
    eprintln!(
        "WaitSet interval 4 ms: {} ticks, mean {mean:.3} ms, min {min:.3} ms, max {max:.3} ms; allocations in 50 wait_and_process_once: {n}",
        stamps.len()
    );
    assert_eq!(stamps.len(), 50);
    // Anchored deadlines: no drift on average (loose bound: the machine may be loaded).
    assert!(mean > 3.5 && mean < 8.0, "mean period {mean} ms");
    assert_eq!(n, 0, "a tick-only WaitSet wait allocates");
}
