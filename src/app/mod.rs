//! The process runners: what wires `stream` (the protocols and their loops), `report` (the
//! reporter, the JSON, the verdicts) and the I/O (files, child processes) together, so that the
//! command line, the benches and the tests run the same code.
//!
//! - [`run_controller`] (`controller`): a whole controller run (ports, reporter thread, tick
//!   loop with its feedback thread, the report and its files).
//! - [`run_streaming_planner`] (`planner`): a whole streaming planner run, solving the job or
//!   replaying a checked file.
//! - [`run_both`] (`two_process`): the planner as a child process and the controller here, as
//!   `deburr demo` and `deburr soak` run them.
//! - [`write_atomically`] (`files`): output files written atomically.
//!
//! Arrows: `app` imports `stream`, `report`, `job`, `kinematics` and `trj`; nothing in the
//! library imports `app` (the command line does).

pub(crate) mod controller;
pub(crate) mod files;
pub(crate) mod planner;
pub(crate) mod two_process;

pub use controller::{run_controller, ControllerOutputs};
pub use files::{write_atomically, OutputError};
pub use planner::{run_streaming_planner, PlannerInput, PlannerRunError};
pub use two_process::{
    dry_run_speed_check, run_both, PlannerChild, TwoProcessError, TwoProcessRun,
};
