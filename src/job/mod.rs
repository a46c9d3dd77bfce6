//! The job: the spherical-block path and the planner that walks it with the reach step (exact
//! and seed profiles), yielding one solved setpoint at a time, and the job config file.

pub mod config;
pub(crate) mod fingerprint;
pub mod path;
pub mod planner;
pub mod setting;

pub use config::{ConfigError, JobConfig, StreamConfig, StreamOverrides};
pub use path::{BlockPath, PathError, PathKey, RowPlace};
pub use planner::{JobSpec, PlannedRow, Planner, Profile, SEED_GUESS};
pub use setting::InvalidValue;
