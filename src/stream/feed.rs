//! The operator's feed override, read from `<ns>/feed` by a small thread of its own and handed
//! to the tick through one atomic.
//!
//! Why a thread: iceoryx2's `receive` connects to a publisher it has not seen yet (each
//! `deburr feed` run is a new one), which opens shared memory and allocates: not work for the
//! tick. The thread polls every [`POLL`], checks each override (1..=100 %), logs it, and stores
//! the newest valid one; the tick reads it with one atomic load (no lock, no allocation) and
//! ramps to it ([`super::controller_core`]). A value outside 1..=100 is refused here, logged and
//! counted, and never reaches the tick.

use deburr_ipc::FeedSubscriber;
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

/// How often the thread looks for a new override (a `deburr feed` run keeps its publisher
/// longer than this, so the reader connects to it in time).
pub const POLL: Duration = Duration::from_millis(10);

/// No override received yet.
const NONE: u32 = 0;

struct Shared {
    percent: AtomicU32,
    received: AtomicU64,
    refused: AtomicU64,
    last_refused: AtomicU32,
    done: AtomicBool,
}

/// What the feed thread saw, for the report.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FeedStats {
    /// Valid overrides received (the tick applies the newest; a repeated value changes nothing).
    pub received: u64,
    /// Overrides refused for a value outside 1..=100.
    pub refused: u64,
    /// The last refused value.
    pub last_refused: Option<u32>,
}

/// The tick's end of the feed thread.
pub struct FeedListener {
    shared: Arc<Shared>,
    handle: JoinHandle<()>,
}

impl FeedListener {
    /// Starts the thread reading `subscriber`; with `avoid_cpu` (the real-time tick's CPU) it
    /// keeps off that CPU, so that the tick never has to preempt it to wake.
    pub fn spawn(
        subscriber: FeedSubscriber,
        avoid_cpu: Option<usize>,
    ) -> std::io::Result<FeedListener> {
        let shared = Arc::new(Shared {
            percent: AtomicU32::new(NONE),
            received: AtomicU64::new(0),
            refused: AtomicU64::new(0),
            last_refused: AtomicU32::new(0),
            done: AtomicBool::new(false),
        });
        let theirs = Arc::clone(&shared);
        let handle = std::thread::Builder::new()
            .name("deburr-feed".into())
            .spawn(move || {
                if let Some(cpu) = avoid_cpu {
                    super::rt::keep_off_cpu(0, cpu);
                }
                read_loop(&theirs, &subscriber)
            })?;
        Ok(FeedListener { shared, handle })
    }

    /// Tick side: the newest valid override, % (`None` before the first). One atomic load.
    pub fn latest(&self) -> Option<u8> {
        match self.shared.percent.load(Ordering::Acquire) {
            NONE => None,
            p => Some(p as u8),
        }
    }

    /// Stops the thread and says what it saw.
    pub fn finish(self) -> FeedStats {
        self.shared.done.store(true, Ordering::Release);
        if self.handle.join().is_err() {
            tracing::error!("the feed thread panicked");
        }
        let refused = self.shared.refused.load(Ordering::Relaxed);
        FeedStats {
            received: self.shared.received.load(Ordering::Relaxed),
            refused,
            last_refused: (refused > 0).then(|| self.shared.last_refused.load(Ordering::Relaxed)),
        }
    }
}

fn read_loop(shared: &Shared, subscriber: &FeedSubscriber) {
    let mut failed = false;
    while !shared.done.load(Ordering::Acquire) {
        match subscriber.latest() {
            Ok(Some(feed)) => match feed.percent() {
                Ok(percent) => {
                    shared.received.fetch_add(1, Ordering::Relaxed);
                    shared.percent.store(percent, Ordering::Release);
                    tracing::info!(percent, sender = feed.sender_id, "feed override");
                }
                Err(e) => {
                    shared.refused.fetch_add(1, Ordering::Relaxed);
                    shared.last_refused.store(feed.percent, Ordering::Relaxed);
                    tracing::warn!(error = %e, sender = feed.sender_id, "feed override refused");
                }
            },
            Ok(None) => {}
            Err(e) => {
                if !failed {
                    tracing::warn!(error = %e, "cannot read the feed override service");
                    failed = true;
                }
            }
        }
        std::thread::sleep(POLL);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use deburr_ipc::{build_config, create_node, open_feed_service, Namespace, Role};

    #[test]
    fn the_listener_hands_the_newest_valid_override_to_the_tick() {
        let prefix = format!("dbu{}_feed_", std::process::id());
        let config = build_config(None, Some(&prefix)).unwrap();
        let node = create_node(&config, "feed-test").unwrap();
        let ns = Namespace::new("deburr/unit/feed").unwrap();
        let service = open_feed_service(&node, &ns, Role::Controller).unwrap();
        let listener = FeedListener::spawn(service.subscriber().unwrap(), None).unwrap();
        assert_eq!(listener.latest(), None);
        let publisher = service.publisher().unwrap();
        let wait_for = |want: Option<u8>| {
            let since = std::time::Instant::now();
            while listener.latest() != want {
                assert!(since.elapsed() < Duration::from_secs(5), "never {want:?}");
                std::thread::sleep(Duration::from_millis(2));
            }
        };
        publisher.send(30).unwrap();
        wait_for(Some(30));
        publisher.send(101).unwrap();
        publisher.send(0).unwrap();
        std::thread::sleep(POLL * 5);
        assert_eq!(
            listener.latest(),
            Some(30),
            "refused values never reach the tick"
        );
        publisher.send(100).unwrap();
        wait_for(Some(100));
        let stats = listener.finish();
        assert_eq!(stats.received, 2);
        assert!(stats.refused >= 1, "{stats:?}");
        assert!(matches!(stats.last_refused, Some(0) | Some(101)));
    }
}
