//! `deburr` plans and streams the joint setpoints of a FANUC M-16iB deburring the four edges of
//! a spherical block: resolved-motion-rate inverse kinematics ahead of time, published over
//! iceoryx2 shared memory to a controller that takes one setpoint per period.
//!
//! The crate map, one line per module:

#![warn(missing_docs)]

/// A counting global allocator that proves the real-time loops allocate nothing.
pub mod alloc_count;
/// The process runners that wire stream, report and I/O: controller, planner, demo/soak's run.
pub mod app;
/// The spherical-block path and the planner that walks it with reach.
pub mod job;
/// Robot model, forward kinematics, Jacobian and the reach step (pure math, no I/O).
pub mod kinematics;
/// The robot link: FANUC Stream Motion over UDP, its client and a robot emulator.
pub mod link;
/// Limit ratios, the C2 servo-rate interpolator and the jerk-limited time scale (pure, no I/O).
pub mod motion;
/// The offline pipelines: a whole job planned into a `.trj` file, any `.trj` file checked.
pub mod offline;
/// Statistics, histograms and reports of plans and streams.
pub mod report;
/// The planner and controller protocols (sans-I/O cores) and their thin iceoryx2 loops.
pub mod stream;
/// The `.trj` trajectory file format, read and write.
pub mod trj;
