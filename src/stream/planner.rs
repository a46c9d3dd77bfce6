//! The streaming planner process's publishing loop: the thin iceoryx2 loop around the
//! [`PlannerCore`]. It reads the controller's feedback, carries
//! out the core's actions (plan a row from the [`SetpointSource`], in bursts; send one; wait and
//! look for a controller) and reports their outcomes back; it counts the allocations of its own
//! work apart from iceoryx2's.

use super::planner_core::{
    PlannerAction, PlannerConfig, PlannerCore, PlannerError, PlannerEvent, SendOutcome, Waiting,
};
use super::signals;
use super::source::SetpointSource;
use crate::alloc_count::thread_allocations;
use deburr_ipc::{
    build_config, create_node, monotonic_ns, open_feedback_service, open_setpoint_service,
    IpcError, Namespace, Role,
};
use serde::Serialize;
use std::path::PathBuf;
use std::time::Duration;

/// How the streaming planner runs.
#[derive(Clone, Debug)]
pub struct PlannerOptions {
    /// Service namespace shared with the controller.
    pub namespace: Namespace,
    /// Setpoints the planner may run ahead (the controller's buffer).
    pub lookahead: usize,
    /// Longest single wait on a full buffer before the controller's health is re-examined.
    pub max_send_wait: Duration,
    /// How long to wait for a controller (at start, or after one went away) before giving up.
    pub controller_timeout: Duration,
    /// Optional iceoryx2 config file.
    pub iox_config: Option<PathBuf>,
    /// Start at this seq (flagged `stream_start`) whatever the feedback says: the operator's
    /// decision after an unaccounted stop.
    pub resume_from: Option<u64>,
    /// Solve a burst once fewer solved setpoints than this wait to be sent (1..=lookahead,
    /// `--refill-below`; default half the lookahead), back up to the lookahead.
    pub refill_below: usize,
    /// Before each burst, do the work of its first row once, untimed by the setpoints' solve
    /// time, so that the burst's reaches start with warm caches (its own time is reported in
    /// `PlannerSummary::warm_up`).
    pub warm_up: bool,
}

/// What the streaming planner did, for its report and the tests.
#[derive(Clone, Debug, Default, Serialize)]
pub struct PlannerSummary {
    /// Rows in the job.
    pub total_rows: u64,
    /// Job fingerprint.
    pub job_fingerprint: u64,
    /// Row the planner started at (0, after the controller's last consumed setpoint, or
    /// `--resume-from`).
    pub resumed_at: u64,
    /// Setpoints delivered (including re-sends after a controller change).
    pub sent: u64,
    /// Times a controller went away and the stream was rewound for its successor.
    pub controller_restarts: u64,
    /// The low-water mark of the queue of solved setpoints (`--refill-below`).
    pub refill_below: u64,
    /// Bursts: refills of that queue from below the mark back up to the lookahead (or the end
    /// of the job), each solving its rows back to back; the first fill included.
    pub bursts: u64,
    /// Rows solved (re-solved rows after a rewind included): `planned / bursts` rows a burst.
    pub planned: u64,
    /// The warm-up before each burst: the first row's work done once, on a planner woken from
    /// a wait with cold caches (what the burst's first reach would otherwise have cost).
    pub warm_up: WarmUpTimes,
    /// Heap allocations after warm-up of the publish loop's own work, planning each setpoint and
    /// filling it in (None if not counted). Should be 0.
    pub publish_loop_allocations: Option<u64>,
    /// Heap allocations after warm-up inside iceoryx2's feedback `receive`.
    pub feedback_allocations: Option<u64>,
    /// Heap allocations inside iceoryx2's `send` after warm-up: iceoryx2 0.10 puts one
    /// reference-counted handle per loaned sample on the heap, and the bounded wait's liveness
    /// check lists the nodes.
    pub send_allocations: Option<u64>,
}

/// The times of the warm-ups before the bursts.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct WarmUpTimes {
    /// Warm-ups done.
    pub count: u64,
    /// Their mean time, ns.
    pub mean_ns: u64,
    /// The longest, ns.
    pub max_ns: u64,
    #[serde(skip)]
    total_ns: u64,
}

impl WarmUpTimes {
    /// Counts one warm-up of `ns` (0: the source had nothing to warm up, not counted).
    fn record(&mut self, ns: u64) {
        if ns == 0 {
            return;
        }
        self.count += 1;
        self.total_ns += ns;
        self.max_ns = self.max_ns.max(ns);
        self.mean_ns = self.total_ns / self.count;
    }
}

/// Sends of the first setpoints that may allocate (port connection set-up) before counting starts.
const WARM_UP_SENDS: u64 = 8;
/// Poll interval while waiting for a controller or for the end of the job.
const POLL: Duration = Duration::from_millis(2);

/// Allocations counted once the first sends are done, until everything is sent.
#[derive(Default)]
struct AllocationCounts {
    counting: bool,
    stopped: bool,
    plan: u64,
    send: u64,
    feedback: u64,
}

/// Runs the streaming planner until the controller has executed the end of the job.
pub fn run_planner(
    source: &mut dyn SetpointSource,
    options: &PlannerOptions,
) -> Result<PlannerSummary, PlannerError> {
    signals::install_stop_handlers();
    let config = build_config(options.iox_config.as_deref(), None)?;
    let node = create_node(&config, "deburr-planner")?;
    let setpoints =
        open_setpoint_service(&node, &options.namespace, options.lookahead, Role::Planner)?;
    let publisher = setpoints.publisher(options.max_send_wait)?;
    let feedback = open_feedback_service(&node, &options.namespace, Role::Planner)?.subscriber()?;
    let service = setpoints.name().to_string();
    let timeout = options.controller_timeout;
    let mut core = PlannerCore::new(
        PlannerConfig {
            service: service.clone(),
            total_rows: source.total_rows(),
            fingerprint: source.fingerprint(),
            lookahead: options.lookahead as u64,
            controller_timeout_ns: u64::try_from(timeout.as_nanos()).unwrap_or(u64::MAX),
            resume_from: options.resume_from,
            refill_below: options.refill_below as u64,
        },
        monotonic_ns(),
        setpoints.controller_count() > 0,
    )?;
    let mut allocs = AllocationCounts::default();
    let mut warm_up = WarmUpTimes::default();
    let result = loop {
        if signals::stop_requested() {
            break Err(PlannerError::Interrupted {
                seq: core.next_seq(),
            });
        }
        let (latest, n) = allocations_during(|| feedback.latest());
        if allocs.counting && !allocs.stopped {
            allocs.feedback += n;
        }
        if let Some(fb) = latest? {
            core.on_feedback(&fb);
        }
        let (action, n) = allocations_during(|| core.next_action(monotonic_ns()));
        if allocs.counting && !allocs.stopped {
            allocs.plan += n;
        }
        match action {
            PlannerAction::Plan {
                row,
                first_of_burst,
            } => {
                // A seek is a no-op on the way; after a rewind it rebuilds the source's state,
                // which is not the steady loop's work.
                source.seek(row);
                let (_, n) = allocations_during(|| {
                    if first_of_burst && options.warm_up {
                        warm_up.record(source.warm_up());
                    }
                    let planned = source.next_row();
                    core.on_row(planned.as_ref());
                });
                if allocs.counting {
                    allocs.plan += n;
                }
            }
            PlannerAction::Send(mut sp) => {
                sp.publish_time_ns = monotonic_ns();
                let (sent, n) = allocations_during(|| publisher.send(&sp));
                if allocs.counting {
                    allocs.send += n;
                }
                let outcome = match sent {
                    Ok(()) => SendOutcome::Delivered,
                    Err(IpcError::NoController { .. }) => SendOutcome::NotConnected,
                    Err(IpcError::ControllerGone { .. }) => SendOutcome::ControllerGone,
                    Err(IpcError::ControllerStalled { waited, .. }) => {
                        tracing::warn!(%service, seq = sp.seq, waited_ms = waited.as_millis() as u64, "the controller's buffer stayed full; it is alive but not consuming");
                        SendOutcome::ControllerStalled
                    }
                    Err(e) => break Err(e.into()),
                };
                if outcome != SendOutcome::Delivered {
                    // The controller kept consuming (and confirming) while this send waited:
                    // read its newest feedback before the core judges what it did.
                    if let Some(fb) = feedback.latest()? {
                        core.on_feedback(&fb);
                    }
                }
                core.on_send(outcome, monotonic_ns());
                if core.sent() == WARM_UP_SENDS && outcome == SendOutcome::Delivered {
                    allocs = AllocationCounts {
                        counting: thread_allocations().is_some(),
                        ..AllocationCounts::default()
                    };
                }
            }
            PlannerAction::Wait(waiting) => {
                if waiting == Waiting::EndOfJob {
                    allocs.stopped = true;
                }
                std::thread::sleep(POLL);
                match waiting {
                    Waiting::StartFeedback => {}
                    Waiting::Connection => publisher.connect()?,
                    Waiting::Successor | Waiting::EndOfJob => {
                        setpoints.cleanup_dead_nodes();
                        let present = setpoints.controller_count() > 0;
                        if !present {
                            // A controller that finished published its last feedback just
                            // before it left: read it before the core judges the departure.
                            if let Some(fb) = feedback.latest()? {
                                core.on_feedback(&fb);
                            }
                        }
                        core.on_presence(present, monotonic_ns());
                    }
                }
            }
            PlannerAction::Finished => break Ok(()),
            PlannerAction::GiveUp(e) => break Err(e),
        }
        while let Some(event) = core.take_event() {
            tell(event, &service, timeout);
        }
    };
    result?;
    let mut summary = PlannerSummary {
        total_rows: source.total_rows(),
        job_fingerprint: source.fingerprint(),
        resumed_at: core.resumed_at(),
        sent: core.sent(),
        controller_restarts: core.controller_restarts(),
        refill_below: options.refill_below as u64,
        bursts: core.bursts(),
        planned: core.planned(),
        warm_up,
        ..PlannerSummary::default()
    };
    if allocs.counting {
        summary.publish_loop_allocations = Some(allocs.plan);
        summary.send_allocations = Some(allocs.send);
        summary.feedback_allocations = Some(allocs.feedback);
    }
    Ok(summary)
}

/// Tells the operator (log and stderr) what the core reported.
fn tell(event: PlannerEvent, service: &str, timeout: Duration) {
    match event {
        PlannerEvent::Resumed { seq } => tracing::info!(
            seq,
            "the controller is mid-job: resuming after its last consumed setpoint"
        ),
        PlannerEvent::WaitingForController { seq } => {
            tracing::info!(%service, seq, "waiting for a controller")
        }
        PlannerEvent::ControllerStalled { .. } => {}
        PlannerEvent::ControllerWentAway { resume } => {
            tracing::warn!(%service, resume_seq = resume, timeout_s = timeout.as_secs_f64(),
                "the controller went away; waiting for a controller to take over");
            eprintln!(
                "planner: the controller on {service} went away after consuming up to seq {}; waiting up to {:.0} s for a controller to continue at seq {resume}",
                resume as i64 - 1,
                timeout.as_secs_f64()
            );
        }
        PlannerEvent::ControllerTookOver { resume } => eprintln!(
            "planner: a new controller took over on {service}; continuing at seq {resume}"
        ),
    }
}

/// The value of `f` and the heap allocations the calling thread made during it (0 if uncounted).
fn allocations_during<T>(f: impl FnOnce() -> T) -> (T, u64) {
    let before = thread_allocations();
    let value = f();
    let made = match (before, thread_allocations()) {
        (Some(a), Some(b)) => b - a,
        _ => 0,
    };
    (value, made)
}
