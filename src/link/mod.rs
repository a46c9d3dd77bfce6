//! The robot side: FANUC Stream Motion (J519) over UDP, with `fanuc_ucl`'s driver and packets.
//! Knows the robot model, never iceoryx2.
//!
//! - `client`: the link client, [`RobotLink`]: connect, read the robot's tables, check that a
//!   job fits, approach, stream, stop and say why.
//! - `session`: the client's protocol logic as a sans-I/O state machine ([`Session`]), run by
//!   the tick.
//! - `emulator`: a robot controller emulated on UDP (`deburr robot-sim`), sans-I/O core
//!   ([`Emulator`]) plus a thin UDP loop ([`serve_emulator`]).
//! - `limits`: velocity / acceleration / jerk limits per controller axis ([`AxisLimits`]) and
//!   the streaming finite-difference check both sides apply ([`MotionCheck`]); `approach`: the
//!   jerk-limited joint move ([`JointMove`]).
//! - `telemetry`: the lock-free bridge from the driver's I/O thread.
//!
//! The submodules are private; what other crates use is re-exported here.
//!
//! # Threads and queues: how the tick stays real-time
//!
//! `fanuc_ucl` allocates per batch (`command_motion` takes a `Vec` and reverses it), runs its
//! own I/O thread (`fanuc-stmo-runner`, which answers each robot status with the next queued
//! command) and talks to it through unbounded channels. None of that may happen on a real-time
//! tick, so a run has three threads:
//!
//! ```text
//!  robot ──status──► fanuc-stmo-runner ──(telemetry sink: ArrayQueue + unpark)──► tick
//!  robot ◄─command── fanuc-stmo-runner ◄──command_motion_with(Vec)── link thread ◄──(ArrayQueue)── tick
//! ```
//!
//! - The **runner** (fanuc_ucl's) calls our telemetry sink for every packet it decodes or sends;
//!   the sink pushes each status into a bounded lock-free queue and unparks the tick (O(1), no
//!   allocation), and measures the turnaround (status received to the command of that sequence
//!   sent) and the status inter-arrival into two more lock-free queues.
//! - The **tick** is driven by the robot's statuses: for each robot cycle a status announces it
//!   asks the job for "the position for cycle k" ([`CycleSource`]), converts it to the
//!   controller's joint degrees with the model's convention and pushes it into a bounded
//!   lock-free queue to the link thread, then unparks it. It allocates nothing, takes no lock,
//!   logs nothing and does no I/O (counted with the counting allocator: `tick_allocations`).
//! - The **link thread** owns the driver: it turns the tick's positions into batches for
//!   `command_motion_with`, keeps the driver's status channel drained (`refresh`), records the
//!   histograms, and watches the driver's health.
//!
//! The robot's cycle is the clock: the tick keeps `lead` commands queued in the driver ahead of
//! the robot and adds exactly one per robot cycle, so host and robot clocks may drift without
//! anything piling up or running dry.
//!
//! # fanuc_ucl 2.0.2's pitfalls, and what is done about each
//!
//! - Its runner answers each status with one queued command and refills up to START_MOVE lost
//!   cycles from the same queue: the driver is given the robot's `$START_MOVE`, and the lead is at
//!   least START_MOVE + 2, so a burst of lost statuses never empties the queue.
//! - With its queue empty it repeats the last position (a dead stop the acceleration and jerk
//!   limits reject): the queue is kept fed every cycle, through the approach and any hold (the
//!   job source gives the held position); a hold filler mid-stream is reported as the link
//!   falling behind and ends the run.
//! - `command_motion` reverses and allocates, applies to statuses received after the call, and
//!   sets its handle when a command is sent, not executed: batches are built on the link thread
//!   only, the lead covers the "after the call", the handle is not used (execution is read from
//!   the robot's statuses), and last-data is set on the final packet here.
//! - `control_loop()` can sleep through a cycle after an early `Timeout`: it is not used.
//! - `fetch_movement_limits` blocks with no timeout: it runs on the link thread and the caller
//!   waits for it with a bound (`limits_timeout`); past it, the link gives up and leaves the
//!   blocked thread to end with the process.
//! - Statuses pile up in an unbounded channel unless `refresh()` is called: the link thread
//!   calls it every loop, also while waiting for the caller's decision.
//! - It always sends to port 60015, from an ephemeral port: `stmo://ADDR` takes no other port,
//!   and the emulator listens on 60015 (tests give each emulator a 127.x.y.z address of its own).
//!   Its socket is connected to the robot's address, so the kernel drops datagrams from any other
//!   sender before the driver sees them.

pub(crate) mod approach;
pub(crate) mod client;
pub(crate) mod emulator;
pub(crate) mod limits;
pub(crate) mod session;
pub(crate) mod telemetry;

pub use approach::{
    Approach, ApproachRequest, ApproachRouter, ApproachSummary, JointMove, RoutedApproach,
    MAX_APPROACH_MOVES,
};
pub use client::{
    parse_robot_link, DriverCounts, LinkEnd, LinkError, LinkOptions, LinkOutcome, LinkReport,
    RobotLink,
};
pub use emulator::udp::{serve as serve_emulator, ServeOptions};
pub use emulator::{DropRule, Emulator, EmulatorConfig, EmulatorReport};
pub use limits::{AxisLimits, MaxRatios, MotionCheck};
pub use session::{CyclePosition, CycleSource, Session, SessionState, StatusView, StopReason};
