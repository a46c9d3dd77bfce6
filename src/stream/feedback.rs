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

use crossbeam::queue::ArrayQueue;
use deburr_ipc::{monotonic_ns, ControllerFeedback, FeedbackPublisher};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::thread::{JoinHandle, Thread};
use std::time::Duration;

/// Feedback values the queue holds (the thread publishes only the newest).
const SLOTS: usize = 4;
/// The thread also wakes this often on its own (a missed wake-up costs at most this).
const IDLE_WAKE: Duration = Duration::from_millis(10);

struct Shared {
    queue: ArrayQueue<ControllerFeedback>,
    announced_consumed: AtomicU64,
    published: AtomicU64,
    failed: AtomicU64,
    done: AtomicBool,
}

/// What the feedback thread did, for the report.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FeedbackStats {
    /// Feedback values published.
    pub published: u64,
    /// Publishes iceoryx2 refused (each logged).
    pub failed: u64,
}

/// The tick's end of the feedback thread.
pub struct FeedbackRelay {
    shared: Arc<Shared>,
    waker: Thread,
    handle: JoinHandle<()>,
}

impl FeedbackRelay {
    /// Starts the thread publishing on `publisher`; with `avoid_cpu`, it keeps off that CPU
    /// (the real-time tick's).
    pub fn spawn(publisher: FeedbackPublisher, avoid_cpu: Option<usize>) -> std::io::Result<Self> {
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
                if let Some(cpu) = avoid_cpu {
                    super::rt::keep_off_cpu(0, cpu);
                }
                publish_loop(&theirs, &publisher);
            })?;
        Ok(FeedbackRelay {
            waker: handle.thread().clone(),
            shared,
            handle,
        })
    }

    /// Tick side: hands over this tick's feedback and wakes the thread. No allocation, no lock.
    pub fn handoff(&self, feedback: ControllerFeedback) {
        let _ = self.shared.queue.force_push(feedback);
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
        if self.handle.join().is_err() {
            tracing::error!("the feedback thread panicked");
        }
        FeedbackStats {
            published: self.shared.published.load(Ordering::Relaxed),
            failed: self.shared.failed.load(Ordering::Relaxed),
        }
    }
}

fn publish_loop(shared: &Shared, publisher: &FeedbackPublisher) {
    loop {
        // Read `done` before draining: whatever was handed over before it was set is drained.
        let done = shared.done.load(Ordering::Acquire);
        let mut newest = None;
        while let Some(fb) = shared.queue.pop() {
            newest = Some(fb);
        }
        if let Some(mut fb) = newest {
            fb.publish_time_ns = monotonic_ns();
            match publisher.send(&fb) {
                Ok(_) => {
                    shared.published.fetch_add(1, Ordering::Relaxed);
                    shared
                        .announced_consumed
                        .store(fb.consumed, Ordering::Release);
                }
                Err(e) => {
                    if shared.failed.fetch_add(1, Ordering::Relaxed) == 0 {
                        tracing::warn!(error = %e, "cannot publish controller feedback; the tick holds until it can");
                    }
                }
            }
        }
        if done {
            return;
        }
        std::thread::park_timeout(IDLE_WAKE);
    }
}
