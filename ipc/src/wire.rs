//! Wire types: the `#[repr(C)]` payloads that live in shared memory, and the typed views of their
//! integer codes. Nothing here touches iceoryx2 services; it only fixes the bytes.
//!
//! Every field is a plain integer or float: no `bool`, no Rust enum, so that any byte pattern a
//! peer writes is a valid value of the type. Codes are checked when read ([`Setpoint::status`],
//! [`Setpoint::is_end_of_job`], [`ControllerFeedback::state`]) and an unknown value is an error,
//! never a panic.

use iceoryx2::prelude::ZeroCopySend;

/// Layout version of [`Setpoint`]; it is also the `.vN` suffix of its iceoryx2 type name.
///
/// Version 2 dropped `target_position` (nothing could check it; 160 -> 136 bytes). Version 1
/// and version 2 peers cannot connect: their type names differ.
pub const SETPOINT_LAYOUT_VERSION: u32 = 2;
/// iceoryx2 type name of [`Setpoint`]: peers with another name (another layout) cannot connect.
pub const SETPOINT_TYPE_NAME: &str = "deburr.Setpoint.v2";
/// Layout version of [`ControllerFeedback`]; it is also the `.vN` suffix of its iceoryx2 type name.
///
/// Version 2 added `last_executed_seq` (56 -> 64 bytes).
pub const FEEDBACK_LAYOUT_VERSION: u32 = 2;
/// iceoryx2 type name of [`ControllerFeedback`].
pub const FEEDBACK_TYPE_NAME: &str = "deburr.ControllerFeedback.v2";

/// Layout version of [`FeedOverride`]; it is also the `.vN` suffix of its iceoryx2 type name.
pub const FEED_LAYOUT_VERSION: u32 = 1;
/// iceoryx2 type name of [`FeedOverride`].
pub const FEED_TYPE_NAME: &str = "deburr.FeedOverride.v1";
/// Layout version of [`Telemetry`]; it is also the `.vN` suffix of its iceoryx2 type name.
pub const TELEMETRY_LAYOUT_VERSION: u32 = 1;
/// iceoryx2 type name of [`Telemetry`].
pub const TELEMETRY_TYPE_NAME: &str = "deburr.Telemetry.v1";
/// The lowest feed override, % of the plan's speed.
pub const MIN_FEED_PERCENT: u32 = 1;
/// The highest feed override, % of the plan's speed (the plan itself).
pub const MAX_FEED_PERCENT: u32 = 100;

/// Value of [`ControllerFeedback::last_consumed_seq`] before the controller consumed any
/// setpoint, and of [`ControllerFeedback::last_executed_seq`] before the commanded motion reached
/// any.
pub const NO_SEQ_CONSUMED: u64 = u64::MAX;

/// A malformed code in a received message.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum WireError {
    /// `Setpoint::status` holds a value that is not a [`ReachStatusCode`].
    #[error("unknown reach status code {0} in a setpoint (accepted: 0 converged, 1 budget exhausted, 2 singular, 3 outside joint limits)")]
    UnknownReachStatus(u32),
    /// `ControllerFeedback::state` holds a value that is not a [`ControllerState`].
    #[error("unknown controller state code {0} in controller feedback (accepted: 0 waiting, 1 running, 2 holding, 3 finished)")]
    UnknownControllerState(u32),
    /// `FeedOverride::percent` is outside 1..=100.
    #[error("feed override of {0} %; accepted: 1 to 100")]
    FeedOutOfRange(u32),
    /// `Telemetry::state` holds a value that is not a [`MotionPhase`].
    #[error(
        "unknown motion phase code {0} in telemetry (accepted: 0 stopped, 1 running, 2 stopping)"
    )]
    UnknownMotionPhase(u32),
    /// A 0/1 flag field holds another value.
    #[error("flag field `{field}` holds {value}; accepted: 0 or 1")]
    InvalidFlag {
        /// Name of the field.
        field: &'static str,
        /// The value found.
        value: u32,
    },
}

/// Outcome of the reach (inverse kinematics) solve of one setpoint, as carried in [`Setpoint::status`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum ReachStatusCode {
    /// The solver converged within tolerance.
    Converged = 0,
    /// The solver ran out of its iteration budget.
    BudgetExhausted = 1,
    /// The arm is at or near a singularity.
    Singular = 2,
    /// The solution lies outside the joint limits.
    OutsideJointLimits = 3,
}

impl ReachStatusCode {
    /// The wire code of this status.
    pub const fn code(self) -> u32 {
        self as u32
    }
}

impl TryFrom<u32> for ReachStatusCode {
    type Error = WireError;
    fn try_from(value: u32) -> Result<Self, WireError> {
        match value {
            0 => Ok(Self::Converged),
            1 => Ok(Self::BudgetExhausted),
            2 => Ok(Self::Singular),
            3 => Ok(Self::OutsideJointLimits),
            v => Err(WireError::UnknownReachStatus(v)),
        }
    }
}

impl From<ReachStatusCode> for u32 {
    fn from(value: ReachStatusCode) -> u32 {
        value.code()
    }
}

/// State of the controller, as carried in [`ControllerFeedback::state`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum ControllerState {
    /// No setpoint consumed yet.
    Waiting = 0,
    /// Consuming setpoints and commanding the motion.
    Running = 1,
    /// The commanded motion is stopping or at rest (the stream ran dry, a setpoint was refused,
    /// the run is ending), or this tick found no setpoint it wanted.
    Holding = 2,
    /// The job is over: the commanded motion reached the end-of-job setpoint (or the planner's
    /// failure marker ended it).
    Finished = 3,
}

impl ControllerState {
    /// The wire code of this state.
    pub const fn code(self) -> u32 {
        self as u32
    }
}

impl TryFrom<u32> for ControllerState {
    type Error = WireError;
    fn try_from(value: u32) -> Result<Self, WireError> {
        match value {
            0 => Ok(Self::Waiting),
            1 => Ok(Self::Running),
            2 => Ok(Self::Holding),
            3 => Ok(Self::Finished),
            v => Err(WireError::UnknownControllerState(v)),
        }
    }
}

impl From<ControllerState> for u32 {
    fn from(value: ControllerState) -> u32 {
        value.code()
    }
}

/// One joint setpoint of the job, published by the planner and consumed once by the controller.
///
/// Field order: all 8-byte fields first, then the 4-byte ones, so the struct has no padding
/// (136 bytes, alignment 8; checked at compile time).
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("deburr.Setpoint.v2")]
#[repr(C)]
pub struct Setpoint {
    /// Sequence number, 0 upwards across the whole job, no gaps.
    pub seq: u64,
    /// Planner's CLOCK_MONOTONIC in ns at publish (see [`crate::clock::monotonic_ns`]).
    pub publish_time_ns: u64,
    /// Number of rows (setpoints) in the whole job.
    pub total_rows: u64,
    /// Hash of the job parameters; a controller refuses setpoints of another job.
    pub job_fingerprint: u64,
    /// Wall time of the reach solve of this setpoint, in ns.
    pub solve_ns: u64,
    /// Joint angles in rad, J1..J6.
    pub joints: [f64; 6],
    /// Position error of the planner's reach solve against the row's target, in m (the
    /// controller reports its largest and mean).
    pub position_error_m: f64,
    /// Orientation error of the planner's reach solve, in rad (reported like the position error).
    pub orientation_error_rad: f64,
    /// Turn (pass) index of the path.
    pub turn: u32,
    /// Edge index within the turn.
    pub edge: u32,
    /// Index of this row within its edge.
    pub index_in_edge: u32,
    /// Iterations the reach solver used (0 for a replayed file; the controller reports mean and max).
    pub iterations: u32,
    /// Reach status code, see [`ReachStatusCode`]; read it with [`Setpoint::status`].
    pub status: u32,
    /// 1 on the last setpoint of the job, else 0; read it with [`Setpoint::is_end_of_job`].
    pub end_of_job: u32,
    /// 1 on the first setpoint a planner sends after it starts or rewinds for a new controller,
    /// else 0; a controller that has not started yet begins only at such a setpoint, so setpoints
    /// meant for a controller that died can never start a new one mid-way. Read it with
    /// [`Setpoint::is_stream_start`].
    pub stream_start: u32,
    /// Explicit padding, always 0.
    pub reserved: u32,
}

/// Size of [`Setpoint`] in bytes; part of layout version 2.
pub const SETPOINT_SIZE: usize = 136;
const _: () = assert!(core::mem::size_of::<Setpoint>() == SETPOINT_SIZE);
const _: () = assert!(core::mem::align_of::<Setpoint>() == 8);

impl Setpoint {
    /// The typed reach status, or an error for an unknown code.
    pub fn status(&self) -> Result<ReachStatusCode, WireError> {
        ReachStatusCode::try_from(self.status)
    }

    /// Sets the reach status code.
    pub fn set_status(&mut self, status: ReachStatusCode) {
        self.status = status.code();
    }

    /// Whether this is the last setpoint of the job, or an error if the flag is neither 0 nor 1.
    pub fn is_end_of_job(&self) -> Result<bool, WireError> {
        flag("end_of_job", self.end_of_job)
    }

    /// Sets the end-of-job flag.
    pub fn set_end_of_job(&mut self, value: bool) {
        self.end_of_job = u32::from(value);
    }

    /// Whether a planner (re)starts its stream here, or an error if the flag is neither 0 nor 1.
    pub fn is_stream_start(&self) -> Result<bool, WireError> {
        flag("stream_start", self.stream_start)
    }

    /// Sets the stream-start flag.
    pub fn set_stream_start(&mut self, value: bool) {
        self.stream_start = u32::from(value);
    }
}

/// What the controller reports every tick, read by the planner (latest value only).
///
/// Two positions in the stream: what the controller took from the ring (`last_consumed_seq`)
/// and what the motion it commands has reached (`last_executed_seq`, never later than the
/// consumed one). With a braking reserve between them they differ; a planner resuming for a
/// successor continues after `last_executed_seq`, and the job is over when it is the last row.
///
/// No padding: 64 bytes, alignment 8 (checked at compile time).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[type_name("deburr.ControllerFeedback.v2")]
#[repr(C)]
pub struct ControllerFeedback {
    /// `seq` of the last setpoint taken from the ring, or [`NO_SEQ_CONSUMED`] before the first
    /// one. Published before the next one is taken.
    pub last_consumed_seq: u64,
    /// `seq` of the last setpoint the commanded motion has reached, or [`NO_SEQ_CONSUMED`] before
    /// any: announced in feedback before the arm is commanded past it, so a successor that
    /// continues after it never repeats motion the arm has made.
    pub last_executed_seq: u64,
    /// Number of setpoints consumed so far.
    pub consumed: u64,
    /// Number of ticks that wanted a setpoint and found none (underruns) so far.
    pub underruns: u64,
    /// Fingerprint of the job being executed, 0 before the first setpoint.
    pub job_fingerprint: u64,
    /// Controller tick counter, 0 upwards.
    pub tick: u64,
    /// Controller's CLOCK_MONOTONIC in ns when this feedback was published.
    pub publish_time_ns: u64,
    /// Controller state code, see [`ControllerState`]; read it with [`ControllerFeedback::state`].
    pub state: u32,
    /// Process id of the controller: a planner that sees it change knows a new controller took
    /// over, even before it notices the old one died.
    pub controller_id: u32,
}

/// Size of [`ControllerFeedback`] in bytes; part of layout version 2.
pub const FEEDBACK_SIZE: usize = 64;
const _: () = assert!(core::mem::size_of::<ControllerFeedback>() == FEEDBACK_SIZE);
const _: () = assert!(core::mem::align_of::<ControllerFeedback>() == 8);

impl Default for ControllerFeedback {
    fn default() -> Self {
        Self {
            last_consumed_seq: NO_SEQ_CONSUMED,
            last_executed_seq: NO_SEQ_CONSUMED,
            consumed: 0,
            underruns: 0,
            job_fingerprint: 0,
            tick: 0,
            publish_time_ns: 0,
            state: ControllerState::Waiting.code(),
            controller_id: 0,
        }
    }
}

impl ControllerFeedback {
    /// The typed controller state, or an error for an unknown code.
    pub fn state(&self) -> Result<ControllerState, WireError> {
        ControllerState::try_from(self.state)
    }

    /// Sets the controller state code.
    pub fn set_state(&mut self, state: ControllerState) {
        self.state = state.code();
    }

    /// `seq` of the last consumed setpoint, `None` before the first one.
    pub fn last_consumed(&self) -> Option<u64> {
        (self.last_consumed_seq != NO_SEQ_CONSUMED).then_some(self.last_consumed_seq)
    }

    /// `seq` of the last setpoint the commanded motion has reached, `None` before any.
    pub fn last_executed(&self) -> Option<u64> {
        (self.last_executed_seq != NO_SEQ_CONSUMED).then_some(self.last_executed_seq)
    }

    /// The `seq` this controller takes next: 0 before the first setpoint, else last consumed + 1.
    pub fn next_seq(&self) -> u64 {
        self.last_consumed().map_or(0, |s| s + 1)
    }
}

/// The operator's feed override, published on `<ns>/feed` (by `deburr feed` or a pendant) and
/// read by the controller without blocking: its commanded motion runs at this share of the
/// plan's speed, the change ramped within the joints' limits.
///
/// No padding: 16 bytes, alignment 8 (checked at compile time).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[type_name("deburr.FeedOverride.v1")]
#[repr(C)]
pub struct FeedOverride {
    /// Sender's CLOCK_MONOTONIC in ns when published.
    pub publish_time_ns: u64,
    /// The feed, % of the plan's speed, 1..=100; read it with [`FeedOverride::percent`].
    pub percent: u32,
    /// Process id of the sender.
    pub sender_id: u32,
}

/// Size of [`FeedOverride`] in bytes; part of layout version 1.
pub const FEED_SIZE: usize = 16;
const _: () = assert!(core::mem::size_of::<FeedOverride>() == FEED_SIZE);
const _: () = assert!(core::mem::align_of::<FeedOverride>() == 8);

impl FeedOverride {
    /// The feed in %, or an error when it is outside 1..=100.
    pub fn percent(&self) -> Result<u32, WireError> {
        if (MIN_FEED_PERCENT..=MAX_FEED_PERCENT).contains(&self.percent) {
            Ok(self.percent)
        } else {
            Err(WireError::FeedOutOfRange(self.percent))
        }
    }
}

/// What the commanded motion does, as carried in [`Telemetry::state`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum MotionPhase {
    /// At rest: before the first setpoint, held after a stop, or on the job's last setpoint.
    Stopped = 0,
    /// Moving at the feed, or ramping to it (filling the reserve, resuming, recovering).
    Running = 1,
    /// Slowing to rest (a stop, or the end of the job).
    Stopping = 2,
}

impl MotionPhase {
    /// The wire code of this phase.
    pub const fn code(self) -> u32 {
        self as u32
    }

    /// The phase as a word (`stopped`, `running`, `stopping`).
    pub const fn as_str(self) -> &'static str {
        match self {
            Self::Stopped => "stopped",
            Self::Running => "running",
            Self::Stopping => "stopping",
        }
    }
}

impl TryFrom<u32> for MotionPhase {
    type Error = WireError;
    fn try_from(value: u32) -> Result<Self, WireError> {
        match value {
            0 => Ok(Self::Stopped),
            1 => Ok(Self::Running),
            2 => Ok(Self::Stopping),
            v => Err(WireError::UnknownMotionPhase(v)),
        }
    }
}

/// What one controller tick did, published on `<ns>/telemetry` off the tick (by the reporter
/// thread, from the tick's record) for observers such as `deburr monitor`: never read by the
/// control path, and never waited for (a reader that falls behind loses the oldest samples).
///
/// No padding: 208 bytes, alignment 8 (checked at compile time).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("deburr.Telemetry.v1")]
#[repr(C)]
pub struct Telemetry {
    /// Controller tick counter, 0 upwards (skipped periods count).
    pub tick: u64,
    /// Reporter's CLOCK_MONOTONIC in ns when this telemetry was published.
    pub publish_time_ns: u64,
    /// The commanded motion's clock (plan time), ns.
    pub plan_time_ns: u64,
    /// The tick's wake-up minus its deadline, ns.
    pub lateness_ns: u64,
    /// `seq` of the last setpoint taken, or [`NO_SEQ_CONSUMED`] before the first one.
    pub setpoint_seq: u64,
    /// Wall time of the planner's reach solve of that setpoint, ns.
    pub setpoint_solve_ns: u64,
    /// What the arm is told this tick, rad, J1..J6 (valid when `has_command` is 1).
    pub commanded: [f64; 6],
    /// The joints of the last setpoint taken, rad, J1..J6.
    pub setpoint_joints: [f64; 6],
    /// Where in the plan the command is, in setpoints (seq plus the fraction to the next).
    pub plan_seq: f64,
    /// The time scale: the plan's speed times this (the feed in normal running, 0 at rest).
    pub scale: f64,
    /// The braking reserve: setpoints taken ahead of the commanded position.
    pub reserve_setpoints: f64,
    /// Position error of the planner's reach solve of the last setpoint taken, m.
    pub position_error_m: f64,
    /// Orientation error of that solve, rad.
    pub orientation_error_rad: f64,
    /// Reach iterations of that solve (0 for a replayed file).
    pub setpoint_iterations: u32,
    /// The feed override aimed at, % of the plan's speed (1..=100).
    pub feed_percent: u32,
    /// What the commanded motion does, see [`MotionPhase`]; read it with [`Telemetry::phase`].
    pub state: u32,
    /// 1 when `commanded`, `plan_seq` and `scale` hold this tick's command, else 0.
    pub has_command: u32,
    /// 1 when the tick took the setpoint `setpoint_seq`, else 0.
    pub took_setpoint: u32,
    /// Ticks skipped before this one (their deadlines had passed when the loop asked).
    pub skipped: u32,
}

/// Size of [`Telemetry`] in bytes; part of layout version 1.
pub const TELEMETRY_SIZE: usize = 208;
const _: () = assert!(core::mem::size_of::<Telemetry>() == TELEMETRY_SIZE);
const _: () = assert!(core::mem::align_of::<Telemetry>() == 8);

impl Default for Telemetry {
    fn default() -> Self {
        Self {
            tick: 0,
            publish_time_ns: 0,
            plan_time_ns: 0,
            lateness_ns: 0,
            setpoint_seq: NO_SEQ_CONSUMED,
            setpoint_solve_ns: 0,
            commanded: [0.0; 6],
            setpoint_joints: [0.0; 6],
            plan_seq: 0.0,
            scale: 0.0,
            reserve_setpoints: 0.0,
            position_error_m: 0.0,
            orientation_error_rad: 0.0,
            setpoint_iterations: 0,
            feed_percent: MAX_FEED_PERCENT,
            state: MotionPhase::Stopped.code(),
            has_command: 0,
            took_setpoint: 0,
            skipped: 0,
        }
    }
}

impl Telemetry {
    /// The typed motion phase, or an error for an unknown code.
    pub fn phase(&self) -> Result<MotionPhase, WireError> {
        MotionPhase::try_from(self.state)
    }

    /// Whether the tick commanded the arm, or an error if the flag is neither 0 nor 1.
    pub fn has_command(&self) -> Result<bool, WireError> {
        flag("has_command", self.has_command)
    }

    /// Whether the tick took a setpoint, or an error if the flag is neither 0 nor 1.
    pub fn took_setpoint(&self) -> Result<bool, WireError> {
        flag("took_setpoint", self.took_setpoint)
    }

    /// `seq` of the last setpoint taken, `None` before the first one.
    pub fn setpoint(&self) -> Option<u64> {
        (self.setpoint_seq != NO_SEQ_CONSUMED).then_some(self.setpoint_seq)
    }
}

fn flag(field: &'static str, value: u32) -> Result<bool, WireError> {
    match value {
        0 => Ok(false),
        1 => Ok(true),
        value => Err(WireError::InvalidFlag { field, value }),
    }
}

#[cfg(test)]
#[path = "wire_tests.rs"]
mod tests;
