//! The kinematic core: the robot model, forward kinematics, the Jacobian and the reach step.
//! Pure math on nalgebra fixed-size types: it imports nothing else of the project and does no
//! I/O, logging or allocation on its hot paths.

pub(crate) mod forward;
pub(crate) mod inverse;
pub(crate) mod model;
mod names;
pub(crate) mod reach;
pub(crate) mod seed;
mod trig;
pub(crate) mod warm_start;

pub use forward::{
    forward, frames, jacobian, joint_axes, orientation_error_vector, pose_and_jacobian, Frames,
    JointAxes, Pose,
};
pub use inverse::{
    jacobian_condition, wrap_pi, wrist_clearance_rad, Branch, ClosedForm, NoClosedForm,
};
pub use model::{
    BodyShape, BodySpec, DhJoint, JointConvention, Joints, LimitViolation, ModelError, RobotModel,
    ToolSolids, BUILT_IN_MODELS, JOINTS, M16IB20_TOML, M16IB_TOML, TOOL_BODY_NAMES,
};
pub use names::UnknownName;
pub use reach::{
    reach, solve6, task_errors, wrist_split_step, ReachConfig, ReachOutcome, ReachStatus, Target,
    TaskMode,
};
pub use seed::{seed_mgd, seed_reach};
pub use warm_start::{Prediction, WarmStart};
