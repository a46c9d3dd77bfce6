//! The offline pipelines, as library calls the command line, the benches and the tests share:
//! planning a whole job into a `.trj` file with its summary ([`plan()`]), and checking any `.trj`
//! file against the robot and the path ([`check_trajectory`]). They wire `job`, `report` and `trj`
//! together; nothing of the library imports them.

pub(crate) mod check;
pub(crate) mod plan;

pub use check::{check_trajectory, CheckReport};
pub use plan::{plan, Plan, PlanFault, PlanReport, PlanRequestError, MAX_PLAN_ROWS};
