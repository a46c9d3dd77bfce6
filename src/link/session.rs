//! The link client's protocol logic as a sans-I/O state machine, run by the tick: each robot
//! status in, the positions to command out, one per robot cycle, and when and why to stop.
//!
//! The robot's cycle is the clock. The session keeps a fixed number of commands (`lead`) queued
//! ahead of the robot in the Stream Motion driver: it produces `lead` positions at the start,
//! then one per robot cycle that a status announces (two when a status was lost, since the
//! driver refills the lost cycle). So exactly one position is produced per robot cycle, whatever
//! the drift between host and robot clocks, and nothing piles up or runs dry.
//!
//! The positions: first the approach (a jerk-limited joint move from where the robot's status
//! says the arm is to the job's first position), then the job's, asked of a [`CycleSource`]
//! cycle by cycle ("the position for job cycle k"), the last one flagged last-data. Everything
//! here is allocation-free, lock-free and I/O-free.

use super::approach::Approach;
use super::limits::{AxisLimits, MaxRatios, MotionCheck};
use crate::kinematics::{JointConvention, Joints, JOINTS};
use std::time::Duration;

/// Status bit: the robot takes commands.
pub const READY_FOR_COMMANDS: u8 = 0b0000_0001;
/// Status bit: servo power on, no e-stop.
pub const SYSRDY: u8 = 0b0000_0100;
/// Status bit: the robot executes commands.
pub const IN_MOTION: u8 = 0b0000_1000;

/// One position of the job for one robot cycle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CyclePosition {
    /// Joint angles in the model's DH radians.
    pub joints: Joints,
    /// The job's last position (sent with the last-data flag).
    pub last: bool,
}

/// The job's motion at the robot's cycle: the tick asks it for job cycle 0, 1, 2, ... in order,
/// once each. It must not allocate, lock, log or do I/O beyond shared memory. While the job is
/// stopped (an underrun, a feed override of 0) it keeps giving the held position, every cycle.
/// (`Send` is needed only by [`super::client::RobotLink::run`], which runs it on a thread of
/// its own; [`super::client::RobotLink::run_here`] runs it on the caller's.)
pub trait CycleSource {
    /// The position for job cycle `k`.
    fn position(&mut self, k: u64) -> CyclePosition;

    /// A robot status (`status`) arrived at `received_unix_ns` (ns since the Unix epoch, the
    /// driver's receive time); the positions it asks for follow. The default ignores it.
    fn status_received(&mut self, received_unix_ns: u64, status: &StatusView) {
        let _ = (received_unix_ns, status);
    }
}

/// A robot status as the session needs it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StatusView {
    /// The robot's cycle counter.
    pub seq: u32,
    /// Status bits.
    pub bits: u8,
    /// Joint positions in the controller's degrees.
    pub joints_deg: [f64; JOINTS],
    /// The robot's own clock at this status, ms (J519's time stamp).
    pub time_stamp_ms: u32,
}

impl StatusView {
    /// The robot's cycle by its own clock, s: the time stamps' advance from `earlier` per
    /// status. `None` when the stamps say nothing (not advancing, or outside 0.5-100 ms a cycle).
    pub fn cycle_since(&self, earlier: &StatusView) -> Option<f64> {
        let statuses = self.seq.wrapping_sub(earlier.seq);
        let ms = self.time_stamp_ms.wrapping_sub(earlier.time_stamp_ms);
        (statuses > 0 && statuses < u32::MAX / 2)
            .then(|| f64::from(ms) / f64::from(statuses) / 1e3)
            .filter(|s| (0.0005..=0.1).contains(s))
    }
}

/// One command for the driver: controller degrees, and the last-data flag.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Command {
    /// Joint angles in the controller's degrees.
    pub deg: [f64; JOINTS],
    /// The final command of the stream.
    pub last: bool,
}

/// Why a session stopped commanding.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StopReason {
    /// A status with the e-stop (SYSRDY cleared).
    EStop {
        /// The status's sequence number.
        seq: u32,
    },
    /// A status with the ready-for-commands bit cleared before the job's end: the robot stopped
    /// taking commands (an alarm).
    NotReady {
        /// The status's sequence number.
        seq: u32,
        /// Its status bits.
        bits: u8,
    },
    /// No status for too long: the robot or the network went away.
    Silent {
        /// The last sequence number seen, if any.
        last_seq: Option<u32>,
        /// How long nothing came, in ms.
        ms: u64,
    },
    /// The driver's queue could not take a command (the link thread fell behind).
    QueueFull {
        /// The command that did not fit (its index in the stream).
        command: u64,
    },
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            StopReason::EStop { seq } => write!(
                f,
                "the robot reports an e-stop (SYSRDY cleared) at cycle {seq}"
            ),
            StopReason::NotReady { seq, bits } => write!(
                f,
                "the robot stopped taking commands at cycle {seq} (status bits {bits:#06b}: not ready; an alarm on the controller?)"
            ),
            StopReason::Silent { last_seq, ms } => match last_seq {
                Some(seq) => write!(
                    f,
                    "the robot went silent: no status for {ms} ms after cycle {seq}"
                ),
                None => write!(f, "the robot sent no status for {ms} ms"),
            },
            StopReason::QueueFull { command } => write!(
                f,
                "the link thread fell behind: command {command} found the queue to the driver full"
            ),
        }
    }
}

/// Where a session is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SessionState {
    /// Commanding.
    Running,
    /// The last command was produced; waiting for the robot to execute it.
    Ending,
    /// The robot executed the job's last position and rests there.
    Finished,
    /// Stopped commanding, for this reason.
    Stopped(StopReason),
}

/// Counters of a session.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SessionCounts {
    /// Statuses seen (duplicates and stale ones excluded).
    pub statuses: u64,
    /// Statuses that never arrived (gaps in the sequence numbers).
    pub lost: u64,
    /// Statuses that arrived out of date (a repeat or an older one), ignored.
    pub stale: u64,
    /// Commands produced (approach and job).
    pub commands: u64,
    /// Of those, the approach's.
    pub approach: u64,
}

/// The link client's session (sans-I/O). See the module docs.
pub struct Session<S: CycleSource> {
    convention: JointConvention,
    approach: Approach,
    source: S,
    lead: u32,
    last_seq: Option<u32>,
    produced_last: bool,
    last_command: [f64; JOINTS],
    final_deg: [f64; JOINTS],
    cycles_after_last: u32,
    end_wait: u32,
    first_is_last: bool,
    state: SessionState,
    counts: SessionCounts,
    check: MotionCheck,
}

impl<S: CycleSource> Session<S> {
    /// A session that starts at `status` (the robot's latest, before anything was commanded),
    /// approaches the job's first position at `approach_limits`, and keeps `lead` commands
    /// ahead. `limits` (the tighter of robot and model) measure the commanded motion. `start_move`
    /// is the robot's `$START_MOVE`: how long the end may take to execute.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        convention: JointConvention,
        mut source: S,
        status: &StatusView,
        approach_limits: &AxisLimits,
        limits: AxisLimits,
        cycle: Duration,
        lead: u32,
        start_move: u32,
    ) -> (Session<S>, CyclePosition) {
        let first = source.position(0);
        let to = convention.to_controller_deg(&first.joints);
        let dt = cycle.as_secs_f64();
        let approach = Approach::direct(status.joints_deg, to, approach_limits, dt);
        let session = Session {
            convention,
            approach,
            source,
            lead: lead.max(1),
            last_seq: Some(status.seq),
            produced_last: false,
            last_command: status.joints_deg,
            final_deg: to,
            cycles_after_last: 0,
            end_wait: lead.max(1) + start_move + 50,
            first_is_last: first.last,
            state: SessionState::Running,
            counts: SessionCounts::default(),
            check: MotionCheck::new(limits, dt, status.joints_deg),
        };
        (session, first)
    }

    /// The job's source (e.g. to tell it when a status arrived).
    pub fn source_mut(&mut self) -> &mut S {
        &mut self.source
    }

    /// The approach planned.
    pub fn approach(&self) -> &Approach {
        &self.approach
    }

    /// Replaces the approach (e.g. by one through via positions) before anything is produced:
    /// it must start where the robot's status said the arm is and end at the job's first
    /// position, else it is refused, saying which.
    pub fn set_approach(&mut self, approach: Approach) -> Result<(), String> {
        let apart = |a: [f64; JOINTS], b: [f64; JOINTS]| {
            (0..JOINTS).map(|i| (a[i] - b[i]).abs()).fold(0.0, f64::max)
        };
        if self.counts.commands > 0 {
            return Err("the approach was replaced after commands were produced".into());
        }
        let from = apart(approach.start(), self.last_command);
        if from > 1e-9 {
            return Err(format!(
                "the approach starts {from:.3e} deg from where the robot's status said the arm is"
            ));
        }
        let to = apart(approach.goal(), self.final_deg);
        if to > 1e-9 {
            return Err(format!(
                "the approach ends {to:.3e} deg from the job's first position"
            ));
        }
        self.approach = approach;
        Ok(())
    }

    /// Takes `status`, the robot's latest, as the start instead of the one the session was
    /// made with (after a pause before anything was produced, e.g. the approach's check): the
    /// robot cycles in between are then not counted as cycles to fill. Refused, saying how
    /// far, when the arm is no longer where it was (1e-6 deg).
    pub fn resync(&mut self, status: &StatusView) -> Result<(), String> {
        if self.counts.commands > 0 {
            return Err("the session was resynchronised after commands were produced".into());
        }
        let moved = (0..JOINTS)
            .map(|i| (status.joints_deg[i] - self.last_command[i]).abs())
            .fold(0.0, f64::max);
        if moved > 1e-6 {
            return Err(format!(
                "the arm moved {moved:.3e} deg while its approach was checked"
            ));
        }
        self.last_seq = Some(status.seq);
        Ok(())
    }

    /// Where the session is.
    pub fn state(&self) -> SessionState {
        self.state
    }

    /// Counters.
    pub fn counts(&self) -> SessionCounts {
        self.counts
    }

    /// Largest velocity, acceleration and jerk ratios of the commanded motion (against the
    /// tighter of robot and model limits), by finite differences at the robot's cycle.
    pub fn commanded_ratios(&self) -> MaxRatios {
        self.check.max()
    }

    /// Produces the first `lead` commands (before any status answers them).
    pub fn start(&mut self, out: &mut impl FnMut(Command) -> bool) -> SessionState {
        for _ in 0..self.lead {
            if !self.produce(out) {
                break;
            }
        }
        self.state
    }

    /// One status from the robot: produces a command for each robot cycle it announces.
    pub fn on_status(
        &mut self,
        status: &StatusView,
        out: &mut impl FnMut(Command) -> bool,
    ) -> SessionState {
        if matches!(
            self.state,
            SessionState::Finished | SessionState::Stopped(_)
        ) {
            return self.state;
        }
        let delta = match self.last_seq {
            Some(last) => status.seq.wrapping_sub(last),
            None => 1,
        };
        if delta == 0 || delta > u32::MAX / 2 {
            self.counts.stale += 1;
            return self.state;
        }
        self.last_seq = Some(status.seq);
        self.counts.statuses += 1;
        self.counts.lost += delta as u64 - 1;
        if status.bits & SYSRDY == 0 {
            self.state = SessionState::Stopped(StopReason::EStop { seq: status.seq });
            return self.state;
        }
        if self.produced_last {
            // Ending: the robot executes what it holds, then stops moving at the last position.
            self.cycles_after_last += delta;
            let arrived =
                (0..JOINTS).all(|i| (status.joints_deg[i] - self.final_deg[i]).abs() < 1e-3);
            let still = status.bits & IN_MOTION == 0;
            let not_ready = status.bits & READY_FOR_COMMANDS == 0;
            if still && (not_ready || self.cycles_after_last > self.end_wait) {
                self.state = if arrived {
                    SessionState::Finished
                } else {
                    SessionState::Stopped(StopReason::NotReady {
                        seq: status.seq,
                        bits: status.bits,
                    })
                };
            } else if self.cycles_after_last > 4 * self.end_wait {
                self.state = SessionState::Stopped(StopReason::NotReady {
                    seq: status.seq,
                    bits: status.bits,
                });
            }
            return self.state;
        }
        if status.bits & READY_FOR_COMMANDS == 0 {
            self.state = SessionState::Stopped(StopReason::NotReady {
                seq: status.seq,
                bits: status.bits,
            });
            return self.state;
        }
        for _ in 0..delta {
            if !self.produce(out) {
                break;
            }
        }
        self.state
    }

    /// No status for `silent_for`: the session stops.
    pub fn on_silence(&mut self, silent_for: Duration) -> SessionState {
        if !matches!(
            self.state,
            SessionState::Finished | SessionState::Stopped(_)
        ) {
            self.state = SessionState::Stopped(StopReason::Silent {
                last_seq: self.last_seq,
                ms: silent_for.as_millis() as u64,
            });
        }
        self.state
    }

    /// One more command: the approach's next position, then the job's. False when nothing more
    /// is to be produced or the driver's queue is full.
    fn produce(&mut self, out: &mut impl FnMut(Command) -> bool) -> bool {
        if self.produced_last || self.state != SessionState::Running {
            return false;
        }
        let n = self.counts.commands;
        let command = if n < self.approach.cycles() {
            self.counts.approach += 1;
            Command {
                deg: self.approach.at(n + 1),
                last: false,
            }
        } else if self.first_is_last {
            // A job of one position: the approach's end is all of it.
            Command {
                deg: self.final_deg,
                last: true,
            }
        } else {
            let k = n - self.approach.cycles() + 1;
            let p = self.source.position(k);
            Command {
                deg: self.convention.to_controller_deg(&p.joints),
                last: p.last,
            }
        };
        if !out(command) {
            self.state = SessionState::Stopped(StopReason::QueueFull { command: n });
            return false;
        }
        self.counts.commands += 1;
        self.last_command = command.deg;
        self.check.push(command.deg);
        if command.last {
            self.produced_last = true;
            self.final_deg = command.deg;
            self.state = SessionState::Ending;
        }
        true
    }

    /// The last command produced (controller degrees).
    pub fn last_command(&self) -> [f64; JOINTS] {
        self.last_command
    }
}

#[cfg(test)]
mod tests;
