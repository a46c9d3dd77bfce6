//! The controller's feedback, published from the tick's side by a small thread of its own.
//!
//! iceoryx2 0.10 puts one reference-counted handle on the heap per loaned sample, so publishing
//! on the tick thread would break the tick's no-allocation rule. The tick hands each tick's
//! feedback to this thread through a lock-free bounded queue (crossbeam's `ArrayQueue`,
//! `force_push`: the newest replaces the oldest when full, and only the newest is published, as
//! the service keeps only the latest value) and wakes it with `Thread::unpark` (a futex wake:
//! no allocation, no lock). The thread publishes at once and records how many takes the
//! published feedback covers; the tick reads that (one atomic load) and does not take a setpoint
//! while its previous take is unannounced (see [`super::controller_core`]).
//!
//! It is not the reporter thread: the planner's resume and accounting depend only on the tick
//! and this thread, never on the histograms, the status line or the files.
//!
//! It measures the time from a take (the tick's `receive` of the setpoint) to the publish that
//! announces it: the window in which a controller killed would leave a take unconfirmed (the
//! planner then stops rather than resend it; see [`super::planner_core`]).

use super::rt::{self, RtRequest};
use crossbeam::queue::ArrayQueue;
use deburr_ipc::{monotonic_ns, ControllerFeedback, FeedbackPublisher};
use hdrhistogram::Histogram;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::thread::{JoinHandle, Thread};
use std::time::Duration;

/// Feedback values the queue holds (the thread publishes only the newest).
const SLOTS: usize = 4;
/// The thread also wakes this often on its own (a missed wake-up costs at most this).
const IDLE_WAKE: Duration = Duration::from_millis(10);

/// One tick's feedback and, if it announces a take, when the setpoint was taken.
#[derive(Clone, Copy)]
struct Handoff {
    feedback: ControllerFeedback,
    took_at_ns: Option<u64>,
}

struct Shared {
    queue: ArrayQueue<Handoff>,
    announced_consumed: AtomicU64,
    published: AtomicU64,
    failed: AtomicU64,
    done: AtomicBool,
}

/// What the feedback thread did, for the report.
#[derive(Clone, Debug)]
pub struct FeedbackStats {
    /// Feedback values published.
    pub published: u64,
    /// Publishes iceoryx2 refused (the first is logged).
    pub failed: u64,
    /// Time from a take to the publish that announced it, ns (1 ns to 100 s, 3 digits).
    pub take_to_announce: Histogram<u64>,
    /// With `--rt`: what the OS granted the feedback thread.
    pub rt_note: Option<String>,
}

/// The tick's end of the feedback thread.
pub struct FeedbackRelay {
    shared: Arc<Shared>,
    waker: Thread,
    handle: JoinHandle<(Histogram<u64>, Option<String>)>,
}

impl FeedbackRelay {
    /// Starts the thread publishing on `publisher`. With `rt` (the tick's real-time request) it
    /// keeps off the tick's CPU and asks SCHED_FIFO one priority below the tick: the tick waits
    /// for its announcements, so it is part of the real-time path.
    pub fn spawn(publisher: FeedbackPublisher, rt: Option<RtRequest>) -> std::io::Result<Self> {
        let shared = Arc::new(Shared {
            queue: ArrayQueue::new(SLOTS),
            announced_consumed: AtomicU64::new(0),
            published: AtomicU64::new(0),
            failed: AtomicU64::new(0),
            done: AtomicBool::new(false),
        });
        let theirs = Arc::clone(&shared);
        let handle = std::thread::Builder::new()
            .name("deburr-feedback".into())
            .spawn(move || {
                let note = rt.map(|request| {
                    rt::keep_off_cpu(0, rt::tick_cpu(request));
                    format!(
                        "feedback thread: {}",
                        rt::fifo((request.priority - 1).max(1))
                    )
                });
                (publish_loop(&theirs, &publisher), note)
            })?;
        Ok(FeedbackRelay {
            waker: handle.thread().clone(),
            shared,
            handle,
        })
    }

    /// Tick side: hands over this tick's feedback (`took_at_ns`: when the setpoint it announces
    /// was taken, if it announces one) and wakes the thread. No allocation, no lock.
    pub fn handoff(&self, feedback: ControllerFeedback, took_at_ns: Option<u64>) {
        let _ = self.shared.queue.force_push(Handoff {
            feedback,
            took_at_ns,
        });
        self.waker.unpark();
    }

    /// Tick side: `consumed` of the newest feedback published so far.
    pub fn announced_consumed(&self) -> u64 {
        self.shared.announced_consumed.load(Ordering::Acquire)
    }

    /// Publishes what was handed over last, stops the thread and says what it did.
    pub fn finish(self) -> FeedbackStats {
        self.shared.done.store(true, Ordering::Release);
        self.waker.unpark();
        let (take_to_announce, rt_note) = self.handle.join().unwrap_or_else(|_| {
            tracing::error!("the feedback thread panicked");
            (delay_histogram(), None)
        });
        FeedbackStats {
            published: self.shared.published.load(Ordering::Relaxed),
            failed: self.shared.failed.load(Ordering::Relaxed),
            take_to_announce,
            rt_note,
        }
    }
}

/// An empty histogram of delays from 1 ns to 100 s at three significant digits.
pub fn delay_histogram() -> Histogram<u64> {
    Histogram::new_with_bounds(1, 100_000_000_000, 3).expect("static histogram bounds are valid")
}

fn publish_loop(shared: &Shared, publisher: &FeedbackPublisher) -> Histogram<u64> {
    let mut delays = delay_histogram();
    let mut unannounced_take = None;
    loop {
        // Read `done` before draining: whatever was handed over before it was set is drained.
        let done = shared.done.load(Ordering::Acquire);
        let mut newest = None;
        while let Some(h) = shared.queue.pop() {
            if h.took_at_ns.is_some() {
                // A later tick's feedback (a hold) may cover this take: it is announced with it.
                unannounced_take = h.took_at_ns;
            }
            newest = Some(h.feedback);
        }
        if let Some(mut fb) = newest {
            fb.publish_time_ns = monotonic_ns();
            match publisher.send(&fb) {
                Ok(_) => {
                    shared.published.fetch_add(1, Ordering::Relaxed);
                    shared
                        .announced_consumed
                        .store(fb.consumed, Ordering::Release);
                    if let Some(took) = unannounced_take.take() {
                        delays.saturating_record(monotonic_ns().saturating_sub(took).max(1));
                    }
                }
                Err(e) => {
                    if shared.failed.fetch_add(1, Ordering::Relaxed) == 0 {
                        tracing::warn!(error = %e, "cannot publish controller feedback; the tick holds until it can");
                    }
                }
            }
        }
        if done {
            return delays;
        }
        std::thread::park_timeout(IDLE_WAKE);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use deburr_ipc::{build_config, create_node, open_feedback_service, Namespace, Role};

    fn feedback(consumed: u64) -> ControllerFeedback {
        ControllerFeedback {
            last_consumed_seq: consumed.wrapping_sub(1),
            last_executed_seq: consumed.wrapping_sub(1),
            consumed,
            controller_id: 77,
            ..ControllerFeedback::default()
        }
    }

    #[test]
    fn the_relay_publishes_each_handoff_and_says_how_far_it_got() {
        // A real iceoryx2 feedback service in a prefix of its own.
        let prefix = format!("dbu{}_relay_", std::process::id());
        let config = build_config(None, Some(&prefix)).unwrap();
        let node = create_node(&config, "relay-test").unwrap();
        let ns = Namespace::new("deburr/unit/relay").unwrap();
        let service = open_feedback_service(&node, &ns, Role::Controller).unwrap();
        let reader = service.subscriber().unwrap();
        let relay = FeedbackRelay::spawn(service.publisher().unwrap(), None).unwrap();
        assert_eq!(relay.announced_consumed(), 0);

        let wait_for = |consumed: u64| {
            let since = std::time::Instant::now();
            while relay.announced_consumed() < consumed {
                assert!(since.elapsed() < Duration::from_secs(5), "not announced");
                std::thread::sleep(Duration::from_micros(100));
            }
        };
        relay.handoff(feedback(1), Some(monotonic_ns()));
        wait_for(1);
        let got = reader.latest().unwrap().expect("published");
        assert_eq!((got.consumed, got.controller_id), (1, 77));
        assert!(got.publish_time_ns > 0, "stamped when published");

        // A burst: only the newest matters, and it is published.
        for c in 2..=9 {
            relay.handoff(feedback(c), Some(monotonic_ns()));
        }
        wait_for(9);
        assert_eq!(reader.latest().unwrap().map(|f| f.consumed), Some(9));

        // The last handoff before `finish` is published before the thread stops.
        relay.handoff(feedback(10), None);
        let stats = relay.finish();
        assert_eq!(reader.latest().unwrap().map(|f| f.consumed), Some(10));
        assert!(stats.published >= 3 && stats.published <= 10, "{stats:?}");
        assert_eq!(stats.failed, 0);
        assert!(stats.take_to_announce.len() >= 2, "{stats:?}");
        assert!(stats.take_to_announce.max() > 0);
    }
}
