//! Reports: latency histograms' JSON and `.hgrm` files (`hgrm`; the histograms are
//! [`crate::latency`]'s), the
//! controller's reporter thread and its report ([`ControllerReport`], in `stream`), the log of
//! stops and feed changes (`motion`), the MCAP recordings of runs and plans ([`mcap`]), the soak run's verdict ([`judge`]) and the pictures
//! ([`plot`]). A trajectory's statistics against its path are the one path check's, in
//! [`crate::job`].
//!
//! Imports go one way: `report` imports `stream` (the tick's records arrive through a queue),
//! never the reverse. The submodules are private but [`plot`] and [`mcap`]; what other crates use is
//! re-exported here.

pub(crate) mod hgrm;
pub(crate) mod link;
pub mod mcap;
pub(crate) mod motion;
pub mod plot;
pub(crate) mod soak;
pub(crate) mod stream;

pub use crate::latency::{self, HistogramReport, Latencies, LatencySummary};
pub use link::{DriverCounts, LinkHistograms, LinkReport, LinkSection, MaxRatios};
pub use soak::{
    distance_to_edges, judge, robot_checks, PlannerExit, SoakCheck, SoakReport, SoakVerdict,
};
pub use stream::ControllerReport;
