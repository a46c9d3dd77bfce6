//! The offline pipelines, as library calls the command line, the benches and the tests share:
//! planning a whole job into a `.trj` file with its summary ([`plan()`]), and checking any `.trj`
//! file against the robot and the path ([`check_trajectory`]), and where a block can stand
//! ([`reach_map()`]). They wire `job`, `report` and `trj`
//! together; nothing of the library imports them.

pub(crate) mod check;
pub(crate) mod collision;
pub(crate) mod plan;
pub(crate) mod reach_map;

pub use check::{check_trajectory, CheckReport};
pub use collision::{
    block_solid, check_collisions, scene_for, ClearanceReport, DEFAULT_CLEARANCE_MM,
    DEFAULT_COLLISION_CYCLE_MS,
};
pub use plan::{
    check_dt_in_header, plan, Plan, PlanFault, PlanReport, PlanRequestError, MAX_PLAN_ROWS,
};
pub use reach_map::{reach_map, GridAxis, ReachMap, ReachMapError, ReachPoint, MAX_GRID_POINTS};
