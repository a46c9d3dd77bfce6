//! The job: the spherical-block path, its timing law, the planner that walks it with the reach
//! step (exact and seed profiles), yielding one solved setpoint at a time, the one check of rows
//! against the path, and the job config file.

pub(crate) mod check;
mod closed_turn;
pub(crate) mod config;
pub(crate) mod fingerprint;
pub(crate) mod path;
pub(crate) mod planner;
pub(crate) mod search;
pub(crate) mod setting;
mod spin;
pub(crate) mod timing;
mod turn_table;

pub use check::{
    spin_about_tool_axis, trajectory_stats, whole_turns, PathCheck, PoseError, SpinTrack, SpinUsed,
    Tolerances, TrajectoryStats,
};
pub use closed_turn::ClosedTurn;
pub use config::{
    built_in_name, load_robot_model, parse_stmo_address, ConfigError, JobConfig, RobotLinkConfig,
    StreamConfig, StreamOverrides, STREAM_MOTION_PORT,
};
pub use path::{
    smooth_arc_fraction, BlockPath, EdgeArc, PathError, PathKey, RowPlace, Spacing, SpinProfile,
};
pub use planner::{warm_start_for, JobSpec, PlannedRow, Planner, Profile, POLISH, SEED_GUESS};
pub use search::{
    search, search_cached, Candidate, Configuration, Failure, NoConfiguration, Refusal,
    MIN_MARGIN_RAD, MIN_WRIST_DEG,
};
pub use setting::InvalidValue;
pub use timing::{timed_layout, RampChoice, Timing, TimingSummary};
