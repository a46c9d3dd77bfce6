//! Reports: statistics of a trajectory against its targets, latency histograms and their JSON.

pub(crate) mod hgrm;
pub(crate) mod latency;
pub(crate) mod motion;
pub mod plot;
pub(crate) mod soak;
pub(crate) mod stream;
pub(crate) mod summary;

pub use latency::{HistogramReport, Latencies, LatencySummary};
pub use soak::{judge, PlannerExit, SoakReport, SoakVerdict};
pub use stream::ControllerReport;
pub use summary::{trajectory_stats, PathCheck, PoseError, SpinUsed, Tolerances, TrajectoryStats};
