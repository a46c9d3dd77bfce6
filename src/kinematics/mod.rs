//! The kinematic core: the robot model, forward kinematics, the Jacobian and the reach step.
//! Pure math on nalgebra fixed-size types: it imports nothing else of the project and does no
//! I/O, logging or allocation on its hot paths.

pub mod forward;
pub mod model;
mod names;
pub mod reach;
pub mod seed;
mod trig;
pub mod warm_start;

pub use forward::{
    forward, frames, jacobian, joint_axes, pose_and_jacobian, Frames, JointAxes, Pose,
};
pub use model::{DhJoint, JointConvention, Joints, LimitViolation, ModelError, RobotModel, JOINTS};
pub use names::UnknownName;
pub use reach::{reach, task_errors, ReachConfig, ReachOutcome, ReachStatus, Target, TaskMode};
pub use warm_start::{Prediction, WarmStart};
