//! Reports: statistics of a trajectory against its targets, latency histograms and their JSON.

pub mod hgrm;
pub mod latency;
pub mod link;
pub mod motion;
pub mod plot;
pub mod soak;
pub mod stream;
pub mod summary;

pub use latency::{Latencies, LatencySummary};
pub use summary::{trajectory_stats, PathCheck, PoseError, SpinUsed, Tolerances, TrajectoryStats};
