//! The robot model as data: Denavit-Hartenberg rows, the tool transform, joint limits, speeds,
//! accelerations and jerks, and the controller's joint convention (how the DH angles map to the
//! joint angles a robot controller reads and reports), parsed from TOML and checked, so that
//! another arm or tool is a file rather than code.

use nalgebra::{Matrix3, Vector3, Vector6};
use std::f64::consts::PI;

/// Number of joints of the arms this crate models (a six-axis arm with a spherical wrist).
pub const JOINTS: usize = 6;

/// A joint vector in radians, joint 1 first.
pub type Joints = Vector6<f64>;

/// The seed's table (SPEC section 2), built in as `seed` (`deploy/robots/m16ib.toml`).
pub const M16IB_TOML: &str = include_str!("../../../deploy/robots/m16ib.toml");

/// The real FANUC M-16iB/20 (ROS-Industrial's `fanuc_m16ib_support`), built in as `m16ib20` and
/// the default model (`deploy/robots/m16ib20.toml`).
pub const M16IB20_TOML: &str = include_str!("../../../deploy/robots/m16ib20.toml");

/// The built-in models' names, the default first: what `--robot` and the job config's `robot`
/// accept besides a model file.
pub const BUILT_IN_MODELS: [&str; 2] = ["m16ib20", "seed"];

/// Degrees to radians, evaluated as `deg * pi / 180` like the 2006 MATLAB program, so the seed
/// profile sees the very same bits.
pub fn deg_to_rad(deg: f64) -> f64 {
    deg * PI / 180.0
}

/// One Denavit-Hartenberg joint with its limits, ready for the inner loop (cos/sin of alpha cached).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DhJoint {
    /// Link length a_i along the new x axis, in metres.
    pub a: f64,
    /// Link offset d_i along the previous z axis, in metres.
    pub d: f64,
    /// Link twist alpha_i about the new x axis, in radians.
    pub alpha: f64,
    /// cos(alpha), cached for forward kinematics.
    pub cos_alpha: f64,
    /// sin(alpha), cached for forward kinematics.
    pub sin_alpha: f64,
    /// Lowest allowed joint angle, in radians.
    pub min: f64,
    /// Highest allowed joint angle, in radians.
    pub max: f64,
    /// Largest allowed joint speed, in radians per second.
    pub max_speed: f64,
    /// Largest allowed joint acceleration, in radians per second squared.
    pub max_accel: f64,
    /// Largest allowed joint jerk, in radians per second cubed.
    pub max_jerk: f64,
}

/// How the model's DH angles map to the robot controller's joint angles (the `[controller]`
/// table of a model file).
///
/// Per joint, `theta_i = sign_i * q_i + offset_i`, where `theta` is the DH angle (radians) and
/// `q` the controller's joint angle measured joint by joint along the chain. When
/// `j2_j3_coupled` is set the controller's own J3 is measured from the ground instead, as on a
/// FANUC pendant: `j3_fanuc = q3 - q2`. That last step is the one `fanuc_ucl`'s `JointFormat`
/// makes (`AbsRad` to `FanucDeg`), in the same operations: the link's tests hold the two equal
/// to the bit, so the wire format and this model agree (this room does no I/O and knows no wire).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointConvention {
    /// +1 or -1 per joint: the direction of the controller's joint against the DH angle.
    pub sign: [f64; JOINTS],
    /// The DH angle at the controller's zero, per joint, in radians.
    pub offset: [f64; JOINTS],
    /// The controller's J3 is measured from the ground (`j3 = q3 - q2`), as FANUC's is.
    pub j2_j3_coupled: bool,
    /// The controller's own joint stroke limits in its convention (degrees, J3 from the ground
    /// when coupled): (lowest, highest) per joint. A limit of a coupled J3 is no box in DH angles,
    /// so the model checks it here, as the controller does.
    pub limits_deg: Option<([f64; JOINTS], [f64; JOINTS])>,
}

impl JointConvention {
    /// The identity: controller joints are the DH angles, J3 measured along the chain.
    pub const IDENTITY: JointConvention = JointConvention {
        sign: [1.0; JOINTS],
        offset: [0.0; JOINTS],
        j2_j3_coupled: false,
        limits_deg: None,
    };

    /// DH angles (radians) to the controller's joint angles in degrees (FANUC's `FanucDeg` when
    /// coupled). Allocation-free.
    pub fn to_controller_deg(&self, theta: &Joints) -> [f64; JOINTS] {
        let mut q: [f64; JOINTS] =
            std::array::from_fn(|i| self.sign[i] * (theta[i] - self.offset[i]));
        if self.j2_j3_coupled {
            q[2] -= q[1];
        }
        q.map(|v| (v * 180.0) / PI)
    }

    /// The controller's joint angles in degrees back to DH angles (radians). Allocation-free.
    pub fn from_controller_deg(&self, controller: &[f64; JOINTS]) -> Joints {
        // J3 back along the chain in degrees, then radians: fanuc_ucl's order of operations.
        let mut deg = *controller;
        if self.j2_j3_coupled {
            deg[2] += deg[1];
        }
        let q = deg.map(|v| (v / 180.0) * PI);
        Joints::from_fn(|i, _| self.sign[i] * q[i] + self.offset[i])
    }

    /// The first controller joint (0-based) outside the controller's stroke limits, with its
    /// angle in degrees, if the convention has limits.
    pub fn first_outside_limits(&self, theta: &Joints) -> Option<(usize, f64)> {
        let (min, max) = self.limits_deg.as_ref()?;
        let deg = self.to_controller_deg(theta);
        (0..JOINTS)
            .find(|&i| !(deg[i] >= min[i] && deg[i] <= max[i]))
            .map(|i| (i, deg[i]))
    }
}

/// Why a joint vector is outside what a model allows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LimitViolation {
    /// A DH angle outside its `[[joint]]` limits.
    Joint {
        /// 0-based joint.
        joint: usize,
        /// The angle, radians.
        value: f64,
        /// The lower limit, radians.
        min: f64,
        /// The upper limit, radians.
        max: f64,
    },
    /// A controller joint outside the `[controller]` stroke limits.
    Controller {
        /// 0-based controller joint.
        joint: usize,
        /// The controller's angle, degrees.
        value_deg: f64,
        /// The lower limit, degrees.
        min_deg: f64,
        /// The upper limit, degrees.
        max_deg: f64,
    },
}

impl LimitViolation {
    /// The 0-based joint concerned.
    pub fn joint(&self) -> usize {
        match *self {
            LimitViolation::Joint { joint, .. } | LimitViolation::Controller { joint, .. } => joint,
        }
    }
}

impl std::fmt::Display for LimitViolation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            LimitViolation::Joint {
                joint,
                value,
                min,
                max,
            } => write!(
                f,
                "joint {} = {value:.9} is outside the limits [{min}, {max}]",
                joint + 1
            ),
            LimitViolation::Controller {
                joint,
                value_deg,
                min_deg,
                max_deg,
            } => write!(
                f,
                "controller joint J{} = {value_deg:.6} deg is outside the controller's stroke limits [{min_deg}, {max_deg}] deg",
                joint + 1
            ),
        }
    }
}

/// A six-axis serial arm: DH rows, limits, speeds and the tool transform after joint 6.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotModel {
    /// Human-readable name, shown in reports.
    pub name: String,
    /// The six joints, base first.
    pub joints: [DhJoint; JOINTS],
    /// Rotation of the tool frame relative to the flange (frame 6).
    pub tool_rotation: Matrix3<f64>,
    /// Position of the tool point in the flange frame, in metres.
    pub tool_translation: Vector3<f64>,
    /// How the DH angles map to the robot controller's joints.
    pub convention: JointConvention,
    /// A starting guess for the first reach of the default path with this arm, if the model
    /// file carries one (`start_guess_rad`); otherwise the job's own guess is used.
    pub start_guess: Option<Joints>,
    /// The tool's spindle and burr as solids (`[tool]`'s sizes, defaults where not given).
    pub tool_solids: ToolSolids,
    /// The arm's collision bodies (`[[body]]`), none if the file has none.
    pub bodies: Vec<BodySpec>,
    /// Pairs of bodies that may touch by design beyond adjacent ones (`allowed_contacts`).
    pub allowed_contacts: Vec<[String; 2]>,
}

/// Why a robot model was rejected; the message names the source and the offending key.
#[derive(Debug, thiserror::Error)]
#[error("robot model {origin}: {message}")]
pub struct ModelError {
    /// Where the model came from (a file path, or `built-in`).
    pub origin: String,
    /// What was wrong and what would be accepted.
    pub message: String,
}

impl RobotModel {
    /// The lower joint limits as a vector.
    pub fn min_limits(&self) -> Joints {
        Joints::from_fn(|i, _| self.joints[i].min)
    }

    /// The upper joint limits as a vector.
    pub fn max_limits(&self) -> Joints {
        Joints::from_fn(|i, _| self.joints[i].max)
    }

    /// The joint speed limits in rad/s as a vector.
    pub fn max_speeds(&self) -> Joints {
        Joints::from_fn(|i, _| self.joints[i].max_speed)
    }

    /// Whether joints 4 to 6 form a spherical wrist (a4 = a5 = d5 = 0: their axes meet at the
    /// origin of frame 4), which lets reach split the 6x6 solve into two 3x3 ones.
    pub fn has_spherical_wrist(&self) -> bool {
        self.joints[3].a == 0.0 && self.joints[4].a == 0.0 && self.joints[4].d == 0.0
    }

    /// The joint accelerations limits in rad/s^2 as a vector.
    pub fn max_accels(&self) -> Joints {
        Joints::from_fn(|i, _| self.joints[i].max_accel)
    }

    /// The joint jerk limits in rad/s^3 as a vector.
    pub fn max_jerks(&self) -> Joints {
        Joints::from_fn(|i, _| self.joints[i].max_jerk)
    }

    /// The first joint (0-based) whose angle lies outside the limits, if any: its DH limits,
    /// or the controller's stroke limits of the `[controller]` table.
    pub fn first_joint_outside_limits(&self, q: &Joints) -> Option<usize> {
        self.limit_violation(q).map(|v| v.joint())
    }

    /// The first limit `q` breaks, DH limits first, then the controller's stroke limits.
    pub fn limit_violation(&self, q: &Joints) -> Option<LimitViolation> {
        if let Some(i) =
            (0..JOINTS).find(|&i| !(q[i] >= self.joints[i].min && q[i] <= self.joints[i].max))
        {
            let j = &self.joints[i];
            return Some(LimitViolation::Joint {
                joint: i,
                value: q[i],
                min: j.min,
                max: j.max,
            });
        }
        let (joint, value_deg) = self.convention.first_outside_limits(q)?;
        let (min, max) = self.convention.limits_deg.as_ref()?;
        Some(LimitViolation::Controller {
            joint,
            value_deg,
            min_deg: min[joint],
            max_deg: max[joint],
        })
    }
}

mod body;
mod file;
pub use body::{BodyShape, BodySpec, ToolSolids, TOOL_BODY_NAMES};
use file::rpy_rotation;
#[cfg(test)]
mod tests;
