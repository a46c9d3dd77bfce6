//! The controller process's tick loop: the thin iceoryx2 loop around the
//! [`ControllerCore`]. On absolute deadlines it offers the
//! core the ring's setpoints one by one while the core wants one, gives it the operator's
//! newest feed override (from the feed thread, [`super::feed`]), hands the feedback to the
//! feedback thread ([`super::feedback`]) and each tick's record (with what the arm is told) to
//! the reporter's queue. The tick allocates nothing, takes no lock, logs nothing and does no
//! I/O beyond the shared memory.

use super::controller_core::{
    ControllerConfig, ControllerCore, Ending, ReserveInfo, TickInput, TickOutput, TickRecord,
};
use super::feed::{FeedListener, FeedStats};
use super::feedback::{delay_histogram, FeedbackRelay, FeedbackStats};
use super::rt::{self, RtOutcome, RtRequest};
use super::signals;
use crate::alloc_count::thread_allocations;
use crate::kinematics::RobotModel;
use crate::lock_count::thread_locks;
use crossbeam::queue::ArrayQueue;
use deburr_ipc::iceoryx2::node::Node;
use deburr_ipc::{
    build_config, create_node, create_node_of, monotonic_ns, open_feed_service,
    open_feedback_service, open_setpoint_service, ControllerFeedback, FeedSubscriber,
    FeedbackPublisher, IpcError, IpcService, Namespace, Role, SetpointSubscriber, TickService,
    Ticker,
};
use std::path::PathBuf;
use std::time::Duration;

/// How the controller runs.
#[derive(Clone, Debug)]
pub struct ControllerOptions {
    /// Service namespace shared with the planner.
    pub namespace: Namespace,
    /// Capacity of the setpoint buffer (the lookahead).
    pub lookahead: usize,
    /// Tick period.
    pub period: Duration,
    /// Time over which a step is checked against the joint speed limits (normally the period).
    pub speed_check_period: Duration,
    /// Give up after this long without a setpoint (waiting for the first, or holding).
    pub idle_timeout: Duration,
    /// Real-time set-up for the tick thread, if asked for.
    pub rt: Option<RtRequest>,
    /// Optional iceoryx2 config file.
    pub iox_config: Option<PathBuf>,
    /// The feed the run starts at, % (1..=100; `deburr feed` changes it while it runs).
    pub feed_percent: u8,
    /// Keep every commanded position for the run's record (`--record-commanded`).
    pub keep_commanded: bool,
}

/// Counters of the whole run, from the tick thread and the feedback thread.
#[derive(Clone, Debug)]
pub struct ControllerRun {
    /// How it ended.
    pub ending: Ending,
    /// The real-time set-up's outcome, if asked for.
    pub rt: Option<RtOutcome>,
    /// Tick records the queue had no room for (the reporter fell behind).
    pub lost_records: u64,
    /// Heap allocations of the tick loop after warm-up.
    pub tick_loop_allocations: Option<u64>,
    /// POSIX mutex locks the tick loop took after warm-up ([`crate::lock_count`]); `None` if the
    /// job ended before the warm-up did.
    pub tick_loop_locks: Option<u64>,
    /// The tick period in ns.
    pub period_ns: u64,
    /// What the feedback thread published.
    pub feedback: FeedbackStats,
    /// What the feed thread read.
    pub feed: FeedStats,
    /// The braking reserve and the stop it allows.
    pub reserve: ReserveInfo,
    /// The commanded motion's time per tick, s (the plan's period: real time, or a dry run's).
    pub motion_dt_s: f64,
}

/// Ticks consumed before the allocation count starts (connection set-up may allocate).
const WARM_UP_TICKS: u64 = 8;

/// The setpoint subscriber of the tick: on a [`TickService`] node, its port state not behind a
/// mutex, so that taking a setpoint takes no lock. It stays on the thread that opened it (it is
/// neither `Send` nor `Sync`): the tick's.
pub type TickSubscriber = SetpointSubscriber<TickService>;

/// The controller's iceoryx2 nodes and ports. The tick's subscriber and its node stay on the
/// thread that opened them (the tick's); the feedback and feed ports, on a thread-safe node,
/// move to their own threads.
pub struct ControllerPorts {
    /// Setpoints in.
    pub subscriber: TickSubscriber,
    /// Feedback out (handed to the feedback thread).
    pub feedback: FeedbackPublisher,
    /// The operator's feed override in (read by the feed thread).
    pub feed: FeedSubscriber,
    /// The node of the tick's subscriber; it must outlive the subscriber.
    pub tick_node: Node<TickService>,
    /// The node of the feedback and feed ports; it must outlive them.
    pub node: Node<IpcService>,
}

/// Opens the controller's nodes and ports with the agreed QoS, on the tick's thread (the setpoint
/// subscriber stays on it). The feedback publisher comes first and publishes "waiting, nothing
/// consumed" before the setpoint subscriber exists, so no planner ever delivers a setpoint to
/// this controller before it has heard from it.
pub fn open_ports(options: &ControllerOptions) -> Result<ControllerPorts, IpcError> {
    let config = build_config(options.iox_config.as_deref(), None)?;
    let node = create_node(&config, "deburr-controller")?;
    let feedback =
        open_feedback_service(&node, &options.namespace, Role::Controller)?.publisher()?;
    feedback.send(&ControllerFeedback {
        controller_id: std::process::id(),
        publish_time_ns: monotonic_ns(),
        ..ControllerFeedback::default()
    })?;
    let tick_node = create_node_of::<TickService>(&config, "deburr-controller-tick")?;
    let setpoints = open_setpoint_service(
        &tick_node,
        &options.namespace,
        options.lookahead,
        Role::Controller,
    )?;
    let subscriber = setpoints.subscriber()?;
    let feed = open_feed_service(&node, &options.namespace, Role::Controller)?.subscriber()?;
    Ok(ControllerPorts {
        subscriber,
        feedback,
        feed,
        tick_node,
        node,
    })
}

/// Sets the calling thread up for the tick: the stop signals' handlers, a 1 ns timer slack and,
/// with `--rt`, the real-time request. Returns what the OS granted.
pub fn prepare_tick_thread(options: &ControllerOptions) -> Option<RtOutcome> {
    signals::install_stop_handlers();
    // SCHED_OTHER threads get 50 µs of timer slack by default, which the kernel may add to every
    // wake-up of the ticker (SCHED_FIFO ignores it); the tick wants its deadline exactly.
    // SAFETY: prctl on the calling thread with an integer argument.
    unsafe {
        libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong);
    }
    options.rt.map(rt::apply)
}

/// One tick of `core` against the ring: begins it with `input`, answers what the core asks
/// (whether the ring holds a setpoint; the ring's setpoints while it wants one) from
/// `subscriber`, and ends it (`stop_requested`: a signal came). Returns the tick's output and
/// when the taken setpoint was received (0: none). Allocation-free, no lock, no log; the
/// only I/O is the shared memory. The controller's tick loop runs it on its ticker's
/// deadlines, a robot link on the robot's cycles.
pub fn run_tick(
    core: &mut ControllerCore,
    input: TickInput,
    subscriber: &TickSubscriber,
    stop_requested: bool,
) -> (TickOutput, u64) {
    core.begin_tick(input);
    if core.wants_buffer_state() {
        match subscriber.has_setpoints() {
            Ok(has) => core.buffer_state(has),
            Err(e) => core.transport_failed(e),
        }
    }
    let mut took_at_ns = 0;
    while core.wants_setpoint() {
        match subscriber.receive() {
            Ok(Some(sp)) => {
                took_at_ns = monotonic_ns();
                core.offer(&sp, took_at_ns)
            }
            Ok(None) => core.ring_empty(),
            Err(e) => core.transport_failed(e),
        }
    }
    (core.end_tick(stop_requested), took_at_ns)
}

/// The tick loop on the calling thread (set up by [`prepare_tick_thread`]), until the job
/// ends: each tick's feedback to `relay`, its record to `records`, the feed override from `feed`.
/// The run's `rt`, `feedback` and `feed` are the runtime's to fill in.
pub fn run_tick_loop(
    model: &RobotModel,
    options: &ControllerOptions,
    subscriber: &TickSubscriber,
    relay: &FeedbackRelay,
    feed: &FeedListener,
    records: &ArrayQueue<TickRecord>,
) -> ControllerRun {
    let mut ticker =
        Ticker::new(options.period).waking_ahead(options.rt.map_or(Duration::ZERO, |r| r.spin));
    let period_ns = ticker.period_ns();
    let mut core = ControllerCore::new(
        model,
        ControllerConfig {
            period_ns,
            lookahead: options.lookahead,
            speed_check_period_s: options.speed_check_period.as_secs_f64(),
            idle_timeout_ns: u64::try_from(options.idle_timeout.as_nanos()).unwrap_or(u64::MAX),
            controller_id: std::process::id(),
            feed_percent: options.feed_percent,
        },
    );
    // The commanded motion's clock: one plan period per tick run (real time when the period is
    // the plan's; a dry run's ticks each stand for one plan period of motion, and a tick the
    // host delayed past whole periods moves the motion on by one period, not by the gap).
    let motion_period_ns = u64::try_from(options.speed_check_period.as_nanos()).unwrap_or(u64::MAX);
    let mut ticks_run = 0u64;
    let mut lost_records = 0u64;
    let mut alloc_start = None;
    let mut locks_start = None;
    let mut ticks_running = 0u64;
    let ending = loop {
        let tick = ticker.wait();
        let input = TickInput {
            index: tick.index,
            time_ns: tick.deadline_ns,
            lateness_ns: tick.lateness_ns,
            skipped: tick.skipped,
            announced_consumed: relay.announced_consumed(),
            motion_time_ns: ticks_run.saturating_mul(motion_period_ns),
            feed_percent: feed.latest(),
        };
        ticks_run += 1;
        let (out, took_at_ns) = run_tick(&mut core, input, subscriber, signals::stop_requested());
        // Announce first: the feedback says what the motion has reached before the arm is
        // commanded past it. Without a robot link (`app::link_controller` wires one) the
        // command (in the record, for `--record-commanded`) is what it would be told.
        let took = out.record.consumed.map(|_| took_at_ns);
        relay.handoff(out.feedback, took);
        if records.push(out.record).is_err() {
            lost_records += 1;
        }
        if core.started() {
            ticks_running += 1;
            if ticks_running == WARM_UP_TICKS {
                alloc_start = thread_allocations();
                locks_start = Some(thread_locks());
            }
        }
        if let Some(end) = out.ending {
            break end;
        }
    };
    let tick_loop_allocations = match (alloc_start, thread_allocations()) {
        (Some(a), Some(b)) => Some(b - a),
        _ => None,
    };
    ControllerRun {
        ending,
        rt: None,
        lost_records,
        tick_loop_allocations,
        tick_loop_locks: locks_start.map(|start| thread_locks() - start),
        period_ns,
        feedback: FeedbackStats {
            published: 0,
            failed: 0,
            take_to_announce: delay_histogram(),
            rt_note: None,
        },
        feed: FeedStats::default(),
        reserve: core.stage().reserve(),
        motion_dt_s: motion_period_ns as f64 / 1e9,
    }
}
