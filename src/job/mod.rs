//! The job: the spherical-block path and the planner that walks it with the reach step (exact
//! and seed profiles), yielding one solved setpoint at a time.

pub mod path;
pub mod planner;

pub use path::{BlockPath, PathError, RowPlace};
pub use planner::{JobSpec, PlannedRow, Planner, Profile, SEED_GUESS};
