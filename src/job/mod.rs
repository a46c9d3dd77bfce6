//! The job: the spherical-block path, its timing law, the planner that walks it with the reach
//! step (exact and seed profiles), yielding one solved setpoint at a time, the one check of rows
//! against the path.

pub(crate) mod check;
mod closed_turn;
pub(crate) mod feed_check;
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
pub use feed_check::{feed_report, tool_speeds, FeedReport, FeedStretch, FEED_TOLERANCE};
pub use path::{
    smooth_arc_fraction, BlockPath, EdgeArc, PathError, PathKey, RowPlace, Spacing, SpinProfile,
    MAX_FEED_MM_S,
};
pub use planner::{warm_start_for, JobSpec, PlannedRow, Planner, Profile, POLISH, SEED_GUESS};
pub use search::{
    search, search_cached, Candidate, Configuration, Failure, NoConfiguration, Refusal,
    MIN_MARGIN_RAD, MIN_WRIST_DEG,
};
pub use setting::InvalidValue;
pub use timing::{
    timed_layout, EdgeLaw, FeedLaw, RampChoice, Timing, TimingSummary, ToppLaw, DEFAULT_FEED_MM_S,
    TARGET_RATIO, TARGET_SPEED_RATIO,
};
