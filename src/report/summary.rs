//! Statistics of a trajectory as written (computed by the one path check, `job::check`).

pub use crate::job::check::{
    trajectory_stats, PathCheck, PoseError, SpinUsed, Tolerances, TrajectoryStats,
};
