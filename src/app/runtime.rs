//! The controller process's runtime, one for both of its loops (the tick loop on its own
//! deadlines, [`super::controller`], and the robot's cycle, [`super::link_controller`]): its
//! iceoryx2 ports, the reporter (which also publishes the telemetry), feedback and feed threads,
//! and the tick thread's set-up (stop
//! signals, timer slack, real time). Started once and finished once; a runtime dropped on an
//! early return still ends its threads in order (its drop guard), so that no error path leaves a
//! thread running or a recording unflushed.

use crate::report::mcap::Recorder;
use crate::report::motion::MotionLog;
use crate::report::stream::{Reporter, ReporterTotals};
use crate::stream::controller::{
    open_ports, prepare_tick_thread, ControllerOptions, TickSubscriber,
};
use crate::stream::controller_core::TickRecord;
use crate::stream::feed::{FeedListener, FeedStats};
use crate::stream::feedback::{delay_histogram, FeedbackRelay, FeedbackStats};
use crate::stream::rt::{self, RtOutcome};
use crate::stream::TelemetryTap;
use crossbeam::queue::ArrayQueue;
use deburr_ipc::iceoryx2::node::Node;
use deburr_ipc::{IpcError, IpcService, TickService};
use std::sync::Arc;

/// Tick records the queue holds before the reporter must have drained it (~160 s at 40 ms).
const QUEUE_CAPACITY: usize = 4096;

/// A running controller's ports and threads. Fields drop in order: the tick's subscriber, the
/// threads (with the feedback and feed ports), then the nodes the ports were made on.
pub(crate) struct ControllerRuntime {
    /// The tick's setpoint subscriber (stays on this thread: the tick's).
    pub(crate) subscriber: TickSubscriber,
    /// The tick records' queue to the reporter.
    pub(crate) queue: Arc<ArrayQueue<TickRecord>>,
    /// What the OS granted the tick thread (`--rt`).
    pub(crate) rt: Option<RtOutcome>,
    threads: Threads,
    _tick_node: Node<TickService>,
    _node: Node<IpcService>,
}

/// What the runtime's threads gathered, when it is finished.
pub(crate) struct RuntimeTotals {
    /// The reporter's totals (histograms, counts, the motion's log, the recording).
    pub(crate) totals: ReporterTotals,
    /// What the feedback thread published.
    pub(crate) feedback: FeedbackStats,
    /// What the feed thread read.
    pub(crate) feed: FeedStats,
}

/// The threads, each ended once: by [`ControllerRuntime::finish`] or, on an early return, by
/// the drop guard.
struct Threads {
    relay: Option<FeedbackRelay>,
    feed: Option<FeedListener>,
    reporter: Option<Reporter>,
}

impl Threads {
    fn end(
        &mut self,
    ) -> (
        Option<FeedbackStats>,
        Option<FeedStats>,
        Option<ReporterTotals>,
    ) {
        let feedback = self.relay.take().map(FeedbackRelay::finish);
        let feed = self.feed.take().map(FeedListener::finish);
        let totals = self.reporter.take().map(Reporter::finish);
        (feedback, feed, totals)
    }
}

impl Drop for Threads {
    fn drop(&mut self) {
        self.end();
    }
}

impl ControllerRuntime {
    /// Opens the ports (on this thread, the tick's), starts the reporter on `motion`, the
    /// feedback and feed threads, and sets this thread up for the tick. `status_line` prints a
    /// live status line to stderr; `recording` is the MCAP recorder the reporter feeds.
    pub(crate) fn start(
        options: &ControllerOptions,
        motion: MotionLog,
        status_line: bool,
        recording: Option<Recorder>,
    ) -> Result<ControllerRuntime, IpcError> {
        let ports = open_ports(options)?;
        let queue = Arc::new(ArrayQueue::<TickRecord>::new(QUEUE_CAPACITY));
        let tick_cpu = options.rt.map(rt::tick_cpu);
        let mut threads = Threads {
            relay: None,
            feed: None,
            reporter: Some(Reporter::spawn(
                Arc::clone(&queue),
                status_line,
                tick_cpu,
                motion,
                recording,
                TelemetryTap::open_or_warn(options),
            )),
        };
        threads.relay = Some(
            FeedbackRelay::spawn(ports.feedback, options.rt).map_err(|e| IpcError::Service {
                service: options.namespace.feedback(),
                reason: format!("cannot start the feedback thread: {e}"),
            })?,
        );
        threads.feed =
            Some(
                FeedListener::spawn(ports.feed, tick_cpu).map_err(|e| IpcError::Service {
                    service: options.namespace.feed(),
                    reason: format!("cannot start the feed thread: {e}"),
                })?,
            );
        let rt = prepare_tick_thread(options);
        Ok(ControllerRuntime {
            subscriber: ports.subscriber,
            queue,
            rt,
            threads,
            _tick_node: ports.tick_node,
            _node: ports.node,
        })
    }

    /// The feedback thread's tick side.
    pub(crate) fn relay(&self) -> &FeedbackRelay {
        self.threads.relay.as_ref().expect("running until finished")
    }

    /// The feed thread's tick side.
    pub(crate) fn feed(&self) -> &FeedListener {
        self.threads.feed.as_ref().expect("running until finished")
    }

    /// Ends the threads (the reporter last, once every record is queued) and closes the ports.
    pub(crate) fn finish(mut self) -> RuntimeTotals {
        let (feedback, feed, totals) = self.threads.end();
        RuntimeTotals {
            totals: totals.expect("started with a reporter"),
            feedback: feedback.unwrap_or_else(|| FeedbackStats {
                published: 0,
                failed: 0,
                take_to_announce: delay_histogram(),
                rt_note: None,
            }),
            feed: feed.unwrap_or_default(),
        }
    }
}
