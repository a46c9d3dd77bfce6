//! The streaming planner process: publishes each setpoint as soon as the controller's buffer has
//! room, resumes after the last consumed setpoint, waits a bounded time for a controller that
//! went away, and never publishes a setpoint whose reach failed.

use super::signals;
use super::source::{setpoint_of, SetpointSource};
use crate::alloc_count::thread_allocations;
use deburr_ipc::{
    build_config, create_node, monotonic_ns, open_feedback_service, open_setpoint_service,
    ControllerFeedback, ControllerState, FeedbackSubscriber, IpcError, Namespace, Role, Setpoint,
};
use serde::Serialize;
use std::path::PathBuf;
use std::time::{Duration, Instant};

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
}

/// Why the streaming planner stopped without finishing the job.
#[derive(Debug, thiserror::Error)]
pub enum PlannerError {
    /// Service set-up or transport failure.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// No controller consumed setpoints within the timeout.
    #[error("no controller on {service} {what} within {timeout_s} s (waiting to send seq {seq}); start `deburr controller` with the same --service, or raise --controller-timeout")]
    NoController {
        /// The setpoint service.
        service: String,
        /// What the planner waited for.
        what: &'static str,
        /// The timeout in seconds.
        timeout_s: f64,
        /// The next sequence number to send.
        seq: u64,
    },
    /// The controller runs another job.
    #[error("the controller on {service} is executing another job (fingerprint {theirs:#018x}, this planner's is {ours:#018x}); start the planner with the same job options as the running job, or restart the controller")]
    OtherJob {
        /// The setpoint service.
        service: String,
        /// The controller's job fingerprint.
        theirs: u64,
        /// This planner's job fingerprint.
        ours: u64,
    },
    /// A row failed; the job was ended with an end-of-job marker instead.
    #[error("row {row} (turn {turn}, edge {edge}, index {index}) failed: {status}; the job was ended with an end-of-job marker at seq {row} and the failed setpoint was not published")]
    ReachFailed {
        /// Failed row.
        row: u64,
        /// Its turn.
        turn: u32,
        /// Its edge.
        edge: u32,
        /// Its index in the edge.
        index: u32,
        /// Why reach failed.
        status: &'static str,
    },
    /// SIGINT or SIGTERM.
    #[error("stopped by a signal at seq {seq}")]
    Interrupted {
        /// The next sequence number that would have been sent.
        seq: u64,
    },
}

/// What the streaming planner did, for its report and the tests.
#[derive(Clone, Debug, Default, Serialize)]
pub struct PlannerSummary {
    /// Rows in the job.
    pub total_rows: u64,
    /// Job fingerprint.
    pub job_fingerprint: u64,
    /// Row the planner started at (0, or after the controller's last consumed setpoint).
    pub resumed_at: u64,
    /// Setpoints delivered (including re-sends after a controller change).
    pub sent: u64,
    /// Times a controller went away and the stream was rewound for its successor.
    pub controller_restarts: u64,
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

/// Sends of the first setpoints that may allocate (port connection set-up) before counting starts.
const WARM_UP_SENDS: u64 = 8;
/// Poll interval while waiting for a controller or for the end of the job.
const POLL: Duration = Duration::from_millis(2);

/// What the planner knows of the controllers it fed.
#[derive(Default)]
struct Progress {
    /// The newest feedback of the current controller.
    last_feedback: Option<ControllerFeedback>,
    /// The highest sequence number of this job any controller reported consumed.
    consumed_up_to: Option<u64>,
    /// The current controller's process id, once seen.
    controller_id: Option<u32>,
}

impl Progress {
    /// Takes in one feedback; returns whether it comes from another controller than before.
    fn observe(&mut self, fb: ControllerFeedback, ours: u64) -> bool {
        let changed = matches!(self.controller_id, Some(old) if fb.controller_id != 0 && fb.controller_id != old);
        if fb.controller_id != 0 {
            self.controller_id = Some(fb.controller_id);
        }
        if fb.job_fingerprint == ours {
            if let Some(seq) = fb.last_consumed() {
                self.consumed_up_to = Some(self.consumed_up_to.map_or(seq, |c| c.max(seq)));
            }
        }
        self.last_feedback = Some(fb);
        changed
    }

    /// Where the stream continues: after the last setpoint of this job any controller consumed.
    fn resume_seq(&self) -> u64 {
        self.consumed_up_to.map_or(0, |seq| seq + 1)
    }
}

/// Runs the streaming planner until the controller has consumed the end of the job.
pub fn run_planner(
    source: &mut dyn SetpointSource,
    options: &PlannerOptions,
) -> Result<PlannerSummary, PlannerError> {
    signals::install();
    let config = build_config(options.iox_config.as_deref(), None)?;
    let node = create_node(&config, "deburr-planner")?;
    let setpoints =
        open_setpoint_service(&node, &options.namespace, options.lookahead, Role::Planner)?;
    let publisher = setpoints.publisher(options.max_send_wait)?;
    let feedback = open_feedback_service(&node, &options.namespace, Role::Planner)?.subscriber()?;
    let service = setpoints.name().to_string();
    let total = source.total_rows();
    let ours = source.fingerprint();
    let mut progress = Progress::default();
    let mut summary = PlannerSummary {
        total_rows: total,
        job_fingerprint: ours,
        ..PlannerSummary::default()
    };

    // A running controller publishes feedback every tick: give it a moment so a restarted
    // planner resumes where the controller is rather than at row 0.
    if setpoints.controller_count() > 0 {
        let until = Instant::now() + Duration::from_millis(500);
        while progress.last_feedback.is_none() && Instant::now() < until {
            if let Some(fb) = feedback.latest()? {
                check_same_job(&fb, ours, &service)?;
                progress.observe(fb, ours);
            }
            std::thread::sleep(POLL);
        }
    }
    let resume = progress.resume_seq();
    summary.resumed_at = resume;
    if resume > 0 {
        tracing::info!(
            seq = resume,
            "the controller is mid-job: resuming after its last consumed setpoint"
        );
    }
    source.seek(resume);

    let mut pending: Option<Setpoint> = None;
    let mut mark_start = true;
    let mut failure: Option<PlannerError> = None;
    let mut next_seq = resume;
    let mut waiting_since: Option<Instant> = None;
    let mut alloc_start: Option<u64> = None;
    let mut alloc_end: Option<()> = None;
    let mut send_allocations = 0u64;
    let mut plan_allocations = 0u64;
    let mut feedback_allocations = 0u64;
    loop {
        if signals::stop_requested() {
            return Err(PlannerError::Interrupted { seq: next_seq });
        }
        let (latest, n) = allocations_during(|| feedback.latest());
        if alloc_start.is_some() && alloc_end.is_none() {
            feedback_allocations += n;
        }
        if let Some(fb) = latest? {
            check_same_job(&fb, ours, &service)?;
            if progress.observe(fb, ours) {
                // A new controller took over before a send noticed the old one had gone: what
                // was sent since the old one's last consumption went to it, so start again
                // there, marked, so the newcomer ignores what it was handed meanwhile.
                pending = None;
                failure = None;
                next_seq = progress.resume_seq();
                source.seek(next_seq);
                mark_start = true;
                summary.controller_restarts += 1;
                eprintln!("planner: a new controller took over on {service}; continuing at seq {next_seq}");
            }
        }
        if let Some(fb) = progress.last_feedback {
            if fb.job_fingerprint == ours
                && (fb.last_consumed() == Some(total - 1)
                    || (failure.is_some() && fb.state() == Ok(ControllerState::Finished)))
            {
                break;
            }
        }
        if pending.is_none() && failure.is_none() && next_seq < total {
            let before_plan = thread_allocations();
            let Some(row) = source.next_row() else { break };
            let mut sp = setpoint_of(&row, total, ours);
            if !row.is_good() {
                // End the job without the failed joints: the marker carries the last good ones.
                sp.set_end_of_job(true);
                if let Some(prev) = previous_good(source, row.row) {
                    sp.joints = prev;
                }
                failure = Some(PlannerError::ReachFailed {
                    row: row.row,
                    turn: row.place.turn,
                    edge: row.place.edge,
                    index: row.place.index_in_edge,
                    status: row.outcome.status.as_str(),
                });
            }
            sp.set_stream_start(mark_start);
            pending = Some(sp);
            if let (Some(a), Some(b), Some(_)) = (before_plan, thread_allocations(), alloc_start) {
                plan_allocations += b - a;
            }
        }
        let Some(mut sp) = pending else {
            // Everything is sent: wait for the controller to consume the end of the job.
            alloc_end = Some(());
            if setpoints.controller_count() == 0 || setpoints.cleanup_dead_nodes() > 0 {
                // A controller that finished publishes its last feedback just before it leaves.
                if let Some(fb) = feedback.latest()? {
                    progress.observe(fb, ours);
                    continue;
                }
                next_seq = controller_went_away(
                    &mut progress,
                    &mut summary,
                    &service,
                    options,
                    &setpoints,
                    (&feedback, ours),
                    &mut failure,
                )?;
                source.seek(next_seq);
                mark_start = true;
                continue;
            }
            std::thread::sleep(POLL);
            continue;
        };
        sp.publish_time_ns = monotonic_ns();
        let (sent, n) = allocations_during(|| publisher.send(&sp));
        if alloc_start.is_some() {
            send_allocations += n;
        }
        match &sent {
            Ok(()) => {
                pending = None;
                mark_start = false;
                waiting_since = None;
                summary.sent += 1;
                next_seq = sp.seq + 1;
                if summary.sent == WARM_UP_SENDS {
                    alloc_start = thread_allocations();
                    send_allocations = 0;
                    plan_allocations = 0;
                    feedback_allocations = 0;
                }
            }
            // A controller that left cleanly (its subscriber is gone) is handled as a dead one.
            Err(IpcError::NoController { .. } | IpcError::ControllerGone { .. })
                if summary.sent > 0 || matches!(sent, Err(IpcError::ControllerGone { .. })) =>
            {
                pending = None;
                next_seq = controller_went_away(
                    &mut progress,
                    &mut summary,
                    &service,
                    options,
                    &setpoints,
                    (&feedback, ours),
                    &mut failure,
                )?;
                source.seek(next_seq);
                mark_start = true;
            }
            Err(IpcError::NoController { .. }) => {
                let since = *waiting_since.get_or_insert_with(|| {
                    tracing::info!(%service, seq = sp.seq, "waiting for a controller");
                    Instant::now()
                });
                if since.elapsed() > options.controller_timeout {
                    return Err(PlannerError::NoController {
                        service,
                        what: "connected",
                        timeout_s: options.controller_timeout.as_secs_f64(),
                        seq: sp.seq,
                    });
                }
                std::thread::sleep(POLL);
                publisher.connect()?;
            }
            Err(IpcError::ControllerStalled { waited, .. }) => {
                let since = *waiting_since.get_or_insert_with(Instant::now);
                tracing::warn!(%service, seq = sp.seq, waited_ms = waited.as_millis() as u64, "the controller's buffer stayed full; it is alive but not consuming");
                if since.elapsed() > options.controller_timeout {
                    return Err(PlannerError::NoController {
                        service,
                        what: "consuming setpoints",
                        timeout_s: options.controller_timeout.as_secs_f64(),
                        seq: sp.seq,
                    });
                }
            }
            Err(e) => return Err(e.clone().into()),
        }
    }
    if alloc_start.is_some() {
        summary.publish_loop_allocations = Some(plan_allocations);
        summary.send_allocations = Some(send_allocations);
        summary.feedback_allocations = Some(feedback_allocations);
    }
    match failure {
        Some(f) => Err(f),
        None => Ok(summary),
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

/// Refuses feedback of a controller that runs another job.
fn check_same_job(fb: &ControllerFeedback, ours: u64, service: &str) -> Result<(), PlannerError> {
    if fb.job_fingerprint != 0 && fb.job_fingerprint != ours {
        return Err(PlannerError::OtherJob {
            service: service.to_string(),
            theirs: fb.job_fingerprint,
            ours,
        });
    }
    Ok(())
}

/// The joints of the row before `row`, recomputed (used only on the failure path).
fn previous_good(source: &mut dyn SetpointSource, row: u64) -> Option<[f64; 6]> {
    if row == 0 {
        return None;
    }
    source.seek(row - 1);
    let prev = source.next_row()?;
    source.seek(row + 1);
    Some(std::array::from_fn(|i| prev.outcome.joints[i]))
}

/// The controller died: wait (bounded) for a successor and return the row to resume at, the one
/// after the last setpoint the dead controller reported consumed.
fn controller_went_away(
    progress: &mut Progress,
    summary: &mut PlannerSummary,
    service: &str,
    options: &PlannerOptions,
    setpoints: &deburr_ipc::SetpointService,
    (feedback, ours): (&FeedbackSubscriber, u64),
    failure: &mut Option<PlannerError>,
) -> Result<u64, PlannerError> {
    // The feedback read before the send that noticed the death may be older than the dead
    // controller's last: it kept consuming while that send waited. Take the newest.
    if let Some(fb) = feedback.latest()? {
        progress.observe(fb, ours);
    }
    let resume = progress.resume_seq();
    tracing::warn!(%service, resume_seq = resume, timeout_s = options.controller_timeout.as_secs_f64(),
        "the controller went away; waiting for a controller to take over");
    eprintln!(
        "planner: the controller on {service} went away after consuming up to seq {}; waiting up to {:.0} s for a controller to continue at seq {resume}",
        resume as i64 - 1,
        options.controller_timeout.as_secs_f64()
    );
    let since = Instant::now();
    while setpoints.controller_count() == 0 {
        if signals::stop_requested() {
            return Err(PlannerError::Interrupted { seq: resume });
        }
        if since.elapsed() > options.controller_timeout {
            return Err(PlannerError::NoController {
                service: service.to_string(),
                what: "taking over",
                timeout_s: options.controller_timeout.as_secs_f64(),
                seq: resume,
            });
        }
        std::thread::sleep(POLL);
        setpoints.cleanup_dead_nodes();
    }
    summary.controller_restarts += 1;
    // The successor's feedback replaces the dead controller's; its id is not a second change.
    progress.last_feedback = None;
    progress.controller_id = None;
    *failure = None;
    Ok(resume)
}
