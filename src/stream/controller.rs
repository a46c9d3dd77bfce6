//! The controller process's tick: on absolute deadlines, take exactly one checked setpoint per
//! period, hold the last good one on an underrun, publish feedback, and hand each tick's
//! measurements to the reporter thread through a lock-free queue. The tick allocates nothing,
//! takes no lock, logs nothing and does no I/O.

use super::gate::{Rejection, SetpointGate, Verdict};
use super::rt::{self, RtOutcome, RtRequest};
use super::signals;
use crate::alloc_count::thread_allocations;
use crate::kinematics::RobotModel;
use crossbeam::queue::ArrayQueue;
use deburr_ipc::iceoryx2::node::Node;
use deburr_ipc::{
    build_config, create_node, monotonic_ns, open_feedback_service, open_setpoint_service,
    ControllerFeedback, ControllerState, FeedbackPublisher, IpcError, IpcService, Namespace, Role,
    Setpoint, SetpointSubscriber, Ticker,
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
    /// Duplicates dropped this tick.
    pub duplicates: u32,
    /// A refused setpoint: its sequence number and why.
    pub rejected: Option<(u64, Rejection)>,
    /// The feedback of this tick, published by the reporter thread (iceoryx2 0.10 allocates per
    /// loaned sample, so publishing stays off the tick).
    pub feedback: ControllerFeedback,
}

/// How the tick loop ended.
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

/// Counters of the whole run, from the tick thread.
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
    /// The tick period in ns.
    pub period_ns: u64,
}

/// How long the first setpoint waits in the buffer before the job starts (at most half the
/// lookahead's worth of ticks).
const PREFILL: Duration = Duration::from_millis(500);
/// Ticks consumed before the allocation count starts (connection set-up may allocate).
const WARM_UP_TICKS: u64 = 8;

/// The controller's iceoryx2 node and ports.
pub struct ControllerPorts {
    /// Setpoints in.
    pub subscriber: SetpointSubscriber,
    /// Feedback out (used by the reporter thread).
    pub feedback: FeedbackPublisher,
    /// The node; it must outlive the ports.
    pub node: Node<IpcService>,
}

/// Opens the controller's node and ports with the agreed QoS.
pub fn open_ports(options: &ControllerOptions) -> Result<ControllerPorts, IpcError> {
    let config = build_config(options.iox_config.as_deref(), None)?;
    let node = create_node(&config, "deburr-controller")?;
    let setpoints = open_setpoint_service(
        &node,
        &options.namespace,
        options.lookahead,
        Role::Controller,
    )?;
    let subscriber = setpoints.subscriber()?;
    let feedback =
        open_feedback_service(&node, &options.namespace, Role::Controller)?.publisher()?;
    Ok(ControllerPorts {
        subscriber,
        feedback,
        node,
    })
}

/// Runs the controller's tick loop on the calling thread until the job ends; every tick's
/// record (with its feedback) goes to `queue`.
pub fn run_tick_loop(
    model: &RobotModel,
    options: &ControllerOptions,
    subscriber: &SetpointSubscriber,
    queue: &ArrayQueue<TickRecord>,
) -> ControllerRun {
    signals::install();
    // SCHED_OTHER threads get 50 µs of timer slack by default, which the kernel may add to every
    // wake-up of the ticker (SCHED_FIFO ignores it); the tick wants its deadline exactly.
    // SAFETY: prctl on the calling thread with an integer argument.
    unsafe {
        libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong);
    }
    let rt = options.rt.map(rt::apply);

    let mut gate = SetpointGate::new(model, options.speed_check_period.as_secs_f64());
    let mut fb = ControllerFeedback {
        controller_id: std::process::id(),
        ..ControllerFeedback::default()
    };
    let mut ticker = Ticker::new(options.period);
    let period_ns = ticker.period_ns();
    let idle_ticks = (options.idle_timeout.as_nanos() as u64 / period_ns).max(1);
    let mut idle = 0u64;
    let mut lost_records = 0u64;
    let mut alloc_start = None;
    let mut ticks_running = 0u64;

    let prefill_ticks = (PREFILL.as_nanos() as u64)
        .div_ceil(period_ns)
        .min(options.lookahead as u64 / 2);
    let mut primed_since: Option<u64> = None;
    let ending = loop {
        let tick = ticker.wait();
        let mut rec = TickRecord {
            tick: tick.index,
            lateness_ns: tick.lateness_ns,
            skipped: tick.skipped,
            ..TickRecord::default()
        };
        let mut end = None;
        // Start moving only once the planner has had time to prime the buffer, so the first
        // ticks of a job do not run it dry.
        let mut take = true;
        if gate.expected_seq().is_none() {
            match subscriber.has_setpoints() {
                Ok(true) => {
                    let since = *primed_since.get_or_insert(tick.index);
                    take = tick.index - since >= prefill_ticks;
                }
                Ok(false) => take = false,
                Err(e) => end = Some(Ending::Ipc(e)),
            }
        }
        while take && end.is_none() {
            match subscriber.receive() {
                Ok(Some(sp)) => match gate.check(&sp) {
                    Verdict::Accept => {
                        gate.accept(&sp);
                        rec.age_ns = monotonic_ns().saturating_sub(sp.publish_time_ns);
                        rec.consumed = Some(sp);
                        if sp.end_of_job == 1 {
                            end = Some(Ending::Finished);
                        }
                        break;
                    }
                    Verdict::Duplicate => rec.duplicates += 1,
                    Verdict::Reject(why) => {
                        rec.rejected = Some((sp.seq, why));
                        end = Some(match why {
                            Rejection::FailedReach { .. } if sp.end_of_job == 1 => {
                                Ending::PlannerAborted { seq: sp.seq, why }
                            }
                            _ => Ending::Fault { seq: sp.seq, why },
                        });
                        break;
                    }
                },
                Ok(None) => break,
                Err(e) => {
                    end = Some(Ending::Ipc(e));
                    break;
                }
            }
        }
        let started = gate.expected_seq().is_some();
        rec.underrun = started && rec.consumed.is_none() && end.is_none();
        idle = if rec.consumed.is_some() { 0 } else { idle + 1 };

        fb.tick = tick.index;
        fb.underruns += rec.underrun as u64;
        if let Some(sp) = &rec.consumed {
            fb.last_consumed_seq = sp.seq;
            fb.consumed += 1;
            fb.job_fingerprint = sp.job_fingerprint;
        }
        let state = match (&end, started, rec.underrun) {
            (Some(Ending::Finished), _, _) | (Some(Ending::PlannerAborted { .. }), _, _) => {
                ControllerState::Finished
            }
            (Some(_), _, _) => ControllerState::Holding,
            (None, false, _) => ControllerState::Waiting,
            (None, true, true) => ControllerState::Holding,
            (None, true, false) => ControllerState::Running,
        };
        fb.set_state(state);
        fb.publish_time_ns = monotonic_ns();
        rec.feedback = fb;

        if queue.push(rec).is_err() {
            lost_records += 1;
        }
        if started {
            ticks_running += 1;
            if ticks_running == WARM_UP_TICKS {
                alloc_start = thread_allocations();
            }
        }
        if let Some(end) = end {
            break end;
        }
        if signals::stop_requested() {
            break Ending::Interrupted;
        }
        if idle >= idle_ticks {
            break Ending::IdleTimeout { started };
        }
    };
    let tick_loop_allocations = match (alloc_start, thread_allocations()) {
        (Some(a), Some(b)) => Some(b - a),
        _ => None,
    };
    ControllerRun {
        ending,
        rt,
        lost_records,
        tick_loop_allocations,
        period_ns,
    }
}
