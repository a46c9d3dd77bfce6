//! The two threads of a run: the tick (real-time, driven by the robot's statuses) and the link
//! thread (owns fanuc_ucl's driver), and what they share.

use super::{LinkEnd, LinkError, LinkOptions};
use crate::alloc_count::thread_allocations;
use crate::latency::Latencies;
use crate::link::limits::MaxRatios;
use crate::link::session::{Command, CycleSource, Session, SessionCounts, SessionState};
use crate::link::telemetry::Telemetry;
use crate::lock_count::thread_locks;
use crossbeam::queue::ArrayQueue;
use fanuc_ucl::joints::{JointFormat, JointTemplate};
use fanuc_ucl::stmo::proto::MotionCommandPacket;
use fanuc_ucl::stmo::{JointMovementLimits, StmoStats, StreamMotionDriver, StreamMotionError};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};
use std::thread::{self, Thread};
use std::time::{Duration, Instant};

/// Statuses the tick waits for before it starts counting its allocations (warm-up).
const TICK_WARMUP_STATUSES: u64 = 20;

pub(super) enum Control {
    Stream,
    Close,
}

pub(super) enum FromLink {
    Started,
    Limits(Box<JointMovementLimits>),
    Failed(LinkError),
}

/// Shared between the tick, the link thread and the caller while streaming.
pub(super) struct Shared {
    pub(super) telemetry: Arc<Telemetry>,
    /// Commands for the link thread, each with the receive time (ns since the Unix epoch) of the
    /// status whose cycle produced it (0 for the lead produced before any status).
    pub(super) positions: ArrayQueue<(Command, u64)>,
    pub(super) outcome: ArrayQueue<SessionState>,
    pub(super) abort: AtomicBool,
}

/// What the link thread hands back.
pub(super) struct LinkThreadEnd {
    pub(super) rt_refused: Option<String>,
    pub(super) link_end: Option<LinkEnd>,
    pub(super) stats: StmoStats,
    pub(super) turnaround: Latencies,
    pub(super) cycle_time: Latencies,
    pub(super) status_to_queued: Latencies,
}

/// What the tick hands back.
pub(super) struct TickEnd {
    pub(super) state: SessionState,
    pub(super) rt_refused: Option<String>,
    pub(super) counts: SessionCounts,
    pub(super) ratios: MaxRatios,
    pub(super) allocations: Option<u64>,
    /// POSIX mutex locks on the tick thread after warm-up (`None`: it never warmed up).
    pub(super) locks: Option<u64>,
    /// The longest the tick went between two wake-ups (it waits at most `silence / 8`).
    pub(super) longest_pause: Duration,
}

/// The tick: woken by each robot status (the driver's thread unparks it), runs the session and
/// hands its commands to the link thread. No allocation, lock, log or I/O in the loop.
pub(super) fn tick_loop<S: CycleSource>(
    mut session: Session<S>,
    shared: &Shared,
    link: Thread,
    silence: Duration,
    rt_priority: Option<u8>,
) -> TickEnd {
    let rt_refused = rt_priority.and_then(|p| fifo(p).err());
    let telemetry = &shared.telemetry;
    telemetry.set_tick(thread::current());
    let mut state = session.start(&mut |c: Command| shared.positions.push((c, 0)).is_ok());
    link.unpark();
    let mut seen = 0u64;
    let mut counted_from: Option<u64> = None;
    let mut locks_from: Option<u64> = None;
    let running = |s: SessionState| matches!(s, SessionState::Running | SessionState::Ending);
    // One clock read a wake-up: the statuses it drains count as received then, and the
    // silence and the pause are measured from it.
    let mut last_wake = Instant::now();
    let mut last_status = last_wake;
    let mut longest_pause = Duration::ZERO;
    while running(state) {
        let woke = Instant::now();
        let pause = woke - last_wake;
        last_wake = woke;
        longest_pause = longest_pause.max(pause);
        if pause > silence / 2 {
            // This thread was not run for longer than it ever waits: the host paused the
            // process (the driver's thread with it, which holds the statuses that came
            // meanwhile). Not the robot's silence: count silence from now.
            last_status = woke;
        }
        let mut any = false;
        while let Some(ev) = telemetry.next_status() {
            any = true;
            seen += 1;
            session
                .source_mut()
                .status_received(ev.received_ns, &ev.view);
            let mut push = |c: Command| shared.positions.push((c, ev.received_ns)).is_ok();
            state = session.on_status(&ev.view, &mut push);
            if !running(state) {
                break;
            }
        }
        if any {
            last_status = woke;
            link.unpark();
            if seen >= TICK_WARMUP_STATUSES && counted_from.is_none() {
                counted_from = thread_allocations();
                locks_from = Some(thread_locks());
            }
        }
        let silent_for = woke - last_status;
        if running(state) && silent_for > silence {
            state = session.on_silence(silent_for);
        }
        if shared.abort.load(Ordering::Acquire) {
            break;
        }
        if running(state) {
            thread::park_timeout(silence / 8);
        }
    }
    let allocations = counted_from.and_then(|from| thread_allocations().map(|now| now - from));
    let locks = locks_from.map(|from| thread_locks() - from);
    let _ = shared.outcome.push(state);
    link.unpark();
    TickEnd {
        state,
        rt_refused,
        counts: session.counts(),
        ratios: session.commanded_ratios(),
        allocations,
        locks,
        longest_pause,
    }
}

/// The link thread: owns the driver (which allocates per batch and runs its own I/O thread),
/// connects and reads the tables, then turns the tick's commands into batches for the driver
/// and keeps its status channel drained, until the session ends or the link fails.
pub(super) fn link_thread(
    options: LinkOptions,
    shared: Arc<Shared>,
    to_caller: mpsc::Sender<FromLink>,
    control: mpsc::Receiver<Control>,
) -> LinkThreadEnd {
    let addr = options.robot;
    let mut end = LinkThreadEnd {
        rt_refused: None,
        link_end: None,
        stats: StmoStats::default(),
        turnaround: Latencies::new(),
        cycle_time: Latencies::new(),
        status_to_queued: Latencies::new(),
    };
    let mut driver = StreamMotionDriver::new_with_telemetry(
        addr,
        options.start_move,
        false,
        shared.telemetry.sink(),
    );
    // The link thread is on the way of every command too: the same priority as the tick.
    end.rt_refused = options.rt_priority.and_then(|p| fifo(p).err());
    let mut runner_options: Vec<fanuc_ucl::ThreadOption> = options
        .rt_priority
        .map(fanuc_ucl::ThreadOption::RtPriority)
        .into_iter()
        .collect();
    // fanuc_ucl picks a free local port and then binds it: another process may take it between
    // the two, so try a few times. A refused SCHED_FIFO fails its connect: then connect without.
    let mut connected = Err(StreamMotionError::NotConnected);
    for _ in 0..5 {
        connected = driver.connect(&runner_options, &[]);
        if connected.is_ok() {
            break;
        }
        if !runner_options.is_empty() {
            if let Err(e) = &connected {
                end.rt_refused.get_or_insert(format!(
                    "SCHED_FIFO for fanuc_ucl's I/O thread refused ({e}); it runs with the normal scheduler"
                ));
            }
            runner_options.clear();
            continue;
        }
        thread::sleep(Duration::from_millis(20));
    }
    if let Err(e) = connected {
        let _ = to_caller.send(FromLink::Failed(LinkError::Connect {
            addr,
            detail: e.to_string(),
        }));
        return end;
    }
    if driver.start(options.connect_timeout.as_secs_f32()).is_err() {
        let _ = to_caller.send(FromLink::Failed(LinkError::NoRobot {
            addr,
            secs: options.connect_timeout.as_secs_f64(),
        }));
        driver.disconnect();
        return end;
    }
    let _ = to_caller.send(FromLink::Started);
    match driver.fetch_movement_limits(0) {
        Ok(tables) => {
            let _ = to_caller.send(FromLink::Limits(Box::new(tables)));
        }
        Err(e) => {
            let _ = to_caller.send(FromLink::Failed(LinkError::Connect {
                addr,
                detail: format!("reading the limit tables: {e}"),
            }));
            driver.disconnect();
            return end;
        }
    }
    // Wait for the caller's decision, keeping fanuc_ucl's status channel drained.
    loop {
        if shared.abort.load(Ordering::Acquire) {
            driver.disconnect();
            return end;
        }
        match control.recv_timeout(Duration::from_millis(10)) {
            Ok(Control::Stream) => break,
            Ok(Control::Close) | Err(mpsc::RecvTimeoutError::Disconnected) => {
                driver.disconnect();
                end.stats = driver.stats();
                return end;
            }
            Err(mpsc::RecvTimeoutError::Timeout) => driver.refresh(),
        }
    }
    let mut batch: Vec<MotionCommandPacket> = Vec::with_capacity(16);
    let mut produced_for: Vec<u64> = Vec::with_capacity(16);
    let mut stream_over = false;
    loop {
        while let Some((c, status_ns)) = shared.positions.pop() {
            produced_for.push(status_ns);
            let mut packet = MotionCommandPacket::try_from_joints(
                JointFormat::FanucDeg,
                JointTemplate::SIX,
                c.deg,
            )
            .expect("six joint values make a joint command");
            packet.set_last_command(c.last);
            batch.push(packet);
            stream_over |= c.last;
        }
        if !batch.is_empty() {
            let commands = std::mem::replace(&mut batch, Vec::with_capacity(16));
            if driver.command_motion_with(commands, !stream_over).is_err() {
                end.link_end = Some(LinkEnd::DriverGone);
            }
            // Status received to its cycle's command queued in the driver: the whole path
            // through the tick (and what it runs: the controller core) and this thread.
            let now = unix_ns();
            for at in produced_for.drain(..).filter(|at| *at != 0) {
                end.status_to_queued.record(now.saturating_sub(at));
            }
        }
        produced_for.clear();
        driver.refresh();
        while let Some(ns) = shared.telemetry.next_turnaround() {
            end.turnaround.record(ns);
        }
        while let Some(ns) = shared.telemetry.next_cycle_time() {
            end.cycle_time.record(ns);
        }
        let stats = driver.stats();
        if end.link_end.is_none() {
            if driver.has_connection_errored() {
                end.link_end = Some(LinkEnd::SendFailed);
            } else if !driver.is_connected() {
                end.link_end = Some(LinkEnd::DriverGone);
            } else if stats.mid_stream_fillers > 0 {
                end.link_end = Some(LinkEnd::FellBehind {
                    fillers: stats.mid_stream_fillers,
                });
            }
        }
        if end.link_end.is_some() {
            shared.abort.store(true, Ordering::Release);
        }
        if shared.outcome.pop().is_some() {
            break;
        }
        thread::park_timeout(Duration::from_millis(2));
    }
    driver.disconnect();
    end.stats = driver.stats();
    end
}

/// Now, ns since the Unix epoch (the telemetry's clock).
fn unix_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

/// SCHED_FIFO at `priority` for the calling thread.
fn fifo(priority: u8) -> Result<(), String> {
    let param = libc::sched_param {
        sched_priority: priority as libc::c_int,
    };
    // SAFETY: sched_setscheduler on the calling thread (0) with a valid parameter.
    if unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) } == 0 {
        Ok(())
    } else {
        Err(format!(
            "SCHED_FIFO priority {priority} refused ({}); the thread runs with the normal scheduler",
            std::io::Error::last_os_error()
        ))
    }
}
