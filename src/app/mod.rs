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
//! - [`run_with_robot`] (`with_robot`): the same with its robot: none, a robot's link, or the
//!   emulator started as a third process with its own temporary folder.
//! - [`run_linked_controller`] (`link_controller`): the controller with a robot attached over
//!   Stream Motion (`--robot-link`): the robot's cycle drives the controller core's tick.
//! - [`route_approach`] (`approach_route`): the robot link's approach checked for collisions
//!   before anything moves and routed through a via position above the block.
//! - [`SimChild`] (`robot_sim_child`): the robot emulator as a child process (`demo
//!   --robot-sim`, `soak --robot-sim`).
//! - `runtime`: the controller's ports and threads, one runtime for both loops above, ended by
//!   a drop guard on every path.
//! - [`run_monitor`] (`monitor`): the live view, a Foxglove WebSocket server fed from the
//!   controller's telemetry and feedback services, taking a viewer's feed override.
//! - [`write_atomically`] (`files`): output files written atomically.
//!
//! Arrows: `app` imports `stream`, `report`, `link`, `job`, `config`, `geometry`, `kinematics`,
//! `motion` and `trj`; nothing in the
//! library imports `app` (the command line does).

pub(crate) mod approach_route;
pub(crate) mod controller;
pub(crate) mod files;
pub(crate) mod link_controller;
pub(crate) mod monitor;
pub(crate) mod planner;
pub(crate) mod robot_sim_child;
pub(crate) mod runtime;
pub(crate) mod two_process;
pub(crate) mod with_robot;

pub use approach_route::{
    approach_router, check_route, route_approach, via_position, ApproachCheck, RouteCheck,
    DEFAULT_APPROACH_LIFT_MM,
};
pub use controller::{run_controller, write_link_hgrm, ControllerOutputs};
pub use files::{write_atomically, OutputError};
pub use link_controller::{
    motion_at_cycle, run_linked_controller, tightened_model, LinkJob, LinkRunError,
};
pub use monitor::{
    run_monitor, MonitorError, MonitorOptions, MonitorSummary, DEFAULT_LISTEN, FEED_TOPIC,
};
pub use planner::{run_streaming_planner, PlannerInput, PlannerRunError};
pub use robot_sim_child::{free_loopback_address, SimChild, SimEnd, SimSetup};
pub use two_process::{
    dry_run_speed_check, run_both, run_both_linked, PlannerChild, PlannerReportFile,
    TwoProcessError, TwoProcessRun,
};
pub use with_robot::{run_with_robot, RobotEnd, RobotRunError, RunJob, RunRobot};
