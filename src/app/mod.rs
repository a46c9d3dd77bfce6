//! The process runners: what wires `stream` (the protocols and their loops), `report` (the
//! reporter, the JSON, the verdicts) and the I/O (files, child processes) together, so that the
//! command line, the benches and the tests run the same code.
//!
//! - [`controller`](crate::app::controller): a whole controller run (ports, reporter thread,
//!   tick loop with its feedback thread, the report and its files).
//! - [`link_controller`](crate::app::link_controller): the controller with a robot attached
//!   over Stream Motion (`--robot-link`): the robot's cycle drives the controller core's tick.
//! - [`planner`](crate::app::planner): a whole streaming planner run, solving the job or
//!   replaying a checked file.
//! - [`two_process`](crate::app::two_process): the planner as a child process and the controller
//!   here, as `deburr demo` and `deburr soak` run them.
//! - [`robot_sim_child`](crate::app::robot_sim_child): the robot emulator as a child process
//!   (`demo --robot-sim`, `soak --robot-sim`).
//! - [`files`](crate::app::files): output files written atomically.
//!
//! Arrows: `app` imports `stream`, `report`, `link`, `job`, `kinematics` and `trj`; nothing in the
//! library imports `app` (the command line does).

pub mod controller;
pub mod files;
pub mod link_controller;
pub mod planner;
pub mod robot_sim_child;
pub mod two_process;
