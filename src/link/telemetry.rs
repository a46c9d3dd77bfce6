//! What the Stream Motion driver's I/O thread tells the link, lock-free: `fanuc_ucl` calls a
//! telemetry sink on its own thread for every packet it decodes and sends. The sink here hands
//! each robot status to the tick (a bounded lock-free queue, then an unpark), keeps the protocol
//! version the robot reported, and measures each turnaround (status received to the command of
//! that sequence sent) and each cycle time (status inter-arrival) into lock-free queues that the
//! link thread drains into histograms. Every hook is O(1) and allocation-free, as the driver
//! requires of them.

use super::session::StatusView;
use crossbeam::queue::ArrayQueue;
use fanuc_ucl::joints::{JointFormat, JointTemplate};
use fanuc_ucl::stmo::proto::{RxPackets, TxPackets};
use fanuc_ucl::TelemetrySink;
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64, Ordering};
use std::sync::{Arc, OnceLock};
use std::thread::Thread;
use std::time::{SystemTime, UNIX_EPOCH};

/// Receive times kept for matching commands to their statuses (by sequence number modulo this).
const RING: usize = 64;
/// Statuses the tick may fall behind by before one is dropped (and counted): 2 s at 8 ms.
const STATUS_QUEUE: usize = 256;
/// Measurements the link thread may fall behind by.
const MEASURE_QUEUE: usize = 4096;

/// A status as the driver's thread received it, with its receive time.
#[derive(Clone, Copy, Debug)]
pub struct StatusEvent {
    /// The status.
    pub view: StatusView,
    /// When it was decoded, ns since the Unix epoch.
    pub received_ns: u64,
}

/// The state shared by the sink (driver thread), the tick and the link thread.
pub struct Telemetry {
    statuses: ArrayQueue<StatusEvent>,
    tick: OnceLock<Thread>,
    version: AtomicU32,
    rx_seq: [AtomicU32; RING],
    rx_ns: [AtomicU64; RING],
    last_rx: AtomicU64,
    last_rx_seq: AtomicU64,
    turnaround_ns: ArrayQueue<u64>,
    cycle_ns: ArrayQueue<u64>,
    /// Statuses decoded.
    pub statuses_received: AtomicU64,
    /// Statuses displaced from the tick's full queue by newer ones (the newest is always kept).
    pub statuses_dropped: AtomicU64,
    /// Motion commands the driver put on the wire (fillers included).
    pub commands_sent: AtomicU64,
    /// Measurements dropped because the link thread fell behind.
    pub measures_dropped: AtomicU64,
    /// The command flagged last-data was sent.
    pub last_data_sent: AtomicBool,
    /// Limit-table replies received.
    pub limit_tables_received: AtomicU64,
}

fn ns(at: SystemTime) -> u64 {
    at.duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

impl Telemetry {
    /// Empty telemetry.
    pub fn new() -> Arc<Telemetry> {
        Arc::new(Telemetry {
            statuses: ArrayQueue::new(STATUS_QUEUE),
            tick: OnceLock::new(),
            version: AtomicU32::new(0),
            // Each slot starts with a number that maps to another slot: it matches no command.
            rx_seq: std::array::from_fn(|i| AtomicU32::new(i as u32 + 1)),
            rx_ns: std::array::from_fn(|_| AtomicU64::new(0)),
            last_rx: AtomicU64::new(0),
            last_rx_seq: AtomicU64::new(u64::MAX),
            turnaround_ns: ArrayQueue::new(MEASURE_QUEUE),
            cycle_ns: ArrayQueue::new(MEASURE_QUEUE),
            statuses_received: AtomicU64::new(0),
            statuses_dropped: AtomicU64::new(0),
            commands_sent: AtomicU64::new(0),
            measures_dropped: AtomicU64::new(0),
            last_data_sent: AtomicBool::new(false),
            limit_tables_received: AtomicU64::new(0),
        })
    }

    /// The sink to hand to the driver.
    pub fn sink(self: &Arc<Self>) -> Sink {
        Sink(Arc::clone(self))
    }

    /// Registers the tick thread, woken for each status.
    pub fn set_tick(&self, thread: Thread) {
        let _ = self.tick.set(thread);
    }

    /// The next status for the tick, if any.
    pub fn next_status(&self) -> Option<StatusEvent> {
        self.statuses.pop()
    }

    /// The protocol version the robot reported (0 before its reply).
    pub fn version(&self) -> u32 {
        self.version.load(Ordering::Relaxed)
    }

    /// The next turnaround measurement (ns), for the link thread.
    pub fn next_turnaround(&self) -> Option<u64> {
        self.turnaround_ns.pop()
    }

    /// The next cycle time measurement (ns), for the link thread.
    pub fn next_cycle_time(&self) -> Option<u64> {
        self.cycle_ns.pop()
    }

    fn measured(&self, queue: &ArrayQueue<u64>, value: u64) {
        if queue.push(value).is_err() {
            self.measures_dropped.fetch_add(1, Ordering::Relaxed);
        }
    }
}

/// The `fanuc_ucl` telemetry sink of a [`Telemetry`].
pub struct Sink(Arc<Telemetry>);

impl TelemetrySink<TxPackets, RxPackets> for Sink {
    fn sent(&self, tx: &TxPackets, timestamp: SystemTime) {
        let TxPackets::MotionCommand(cmd) = tx else {
            return;
        };
        let t = &self.0;
        t.commands_sent.fetch_add(1, Ordering::Relaxed);
        if cmd.is_last_command() {
            t.last_data_sent.store(true, Ordering::Release);
        }
        let seq = cmd.seq();
        let slot = seq as usize % RING;
        if t.rx_seq[slot].load(Ordering::Acquire) == seq {
            let at = t.rx_ns[slot].load(Ordering::Relaxed);
            // Once per sequence, and never for a later one in this slot (a catch-up for a lost
            // status has no receive time of its own): `seq - 1` maps to another slot.
            t.rx_seq[slot].store(seq.wrapping_sub(1), Ordering::Release);
            t.measured(&t.turnaround_ns, ns(timestamp).saturating_sub(at));
        }
    }

    fn received(&self, rx: &RxPackets, timestamp: SystemTime) {
        let t = &self.0;
        match rx {
            RxPackets::RobotStatus(status) => {
                let at = ns(timestamp);
                t.statuses_received.fetch_add(1, Ordering::Relaxed);
                let slot = status.seq as usize % RING;
                t.rx_ns[slot].store(at, Ordering::Relaxed);
                t.rx_seq[slot].store(status.seq, Ordering::Release);
                let previous = t.last_rx.swap(at, Ordering::Relaxed);
                let previous_seq = t.last_rx_seq.swap(status.seq as u64, Ordering::Relaxed);
                if previous != 0
                    && previous_seq != u64::MAX
                    && status.seq as u64 == previous_seq + 1
                {
                    t.measured(&t.cycle_ns, at.saturating_sub(previous));
                }
                let deg = status.joints(JointFormat::FanucDeg, JointTemplate::SIX);
                let event = StatusEvent {
                    view: StatusView {
                        seq: status.seq,
                        bits: status.status,
                        joints_deg: std::array::from_fn(|i| deg[i] as f64),
                        time_stamp_ms: status.time_stamp,
                    },
                    received_ns: at,
                };
                if t.statuses.force_push(event).is_some() {
                    t.statuses_dropped.fetch_add(1, Ordering::Relaxed);
                }
                if let Some(tick) = t.tick.get() {
                    tick.unpark();
                }
            }
            RxPackets::VersionNumberResponse(v) => t.version.store(v.version, Ordering::Relaxed),
            RxPackets::ThresholdTableResponse(_) => {
                t.limit_tables_received.fetch_add(1, Ordering::Relaxed);
            }
            RxPackets::CommandPositionResponse(_) => {}
        }
    }
}
