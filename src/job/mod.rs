//! The job: the spherical-block path, its timing law, the planner that walks it with the reach
//! step (exact and seed profiles), yielding one solved setpoint at a time, the one check of rows
//! against the path, and the job config file.

pub mod check;
pub mod config;
pub(crate) mod fingerprint;
pub mod path;
pub mod planner;
pub mod setting;
pub mod timing;

pub use check::{
    spin_about_tool_axis, trajectory_stats, whole_turns, PathCheck, PoseError, SpinTrack, SpinUsed,
    Tolerances, TrajectoryStats,
};
pub use config::{ConfigError, JobConfig, RobotLinkConfig, StreamConfig, StreamOverrides};
pub use path::{BlockPath, EdgeArc, PathError, PathKey, RowPlace, Spacing};
pub use planner::{ClosedTurn, JobSpec, PlannedRow, Planner, Profile, SEED_GUESS};
pub use setting::InvalidValue;
pub use timing::{timed_layout, RampChoice, Timing, TimingSummary};
