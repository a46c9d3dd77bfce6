//! The robot model as data: Denavit-Hartenberg rows, the tool transform, joint limits, speeds,
//! accelerations and jerks, and the controller's joint convention (how the DH angles map to the
//! joint angles a robot controller reads and reports), parsed from TOML and checked, so that
//! another arm or tool is a file rather than code.

use fanuc_ucl::joints::{JointFormat, JointTemplate};
use nalgebra::{Matrix3, Vector3, Vector6};
use serde::Deserialize;
use std::f64::consts::PI;

/// Number of joints of the arms this crate models (a six-axis arm with a spherical wrist).
pub const JOINTS: usize = 6;

/// A joint vector in radians, joint 1 first.
pub type Joints = Vector6<f64>;

/// The seed model shipped with the project, built in as the default (`deploy/robots/m16ib.toml`).
pub const M16IB_TOML: &str = include_str!("../../deploy/robots/m16ib.toml");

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
/// FANUC pendant: `j3_fanuc = q3 - q2`. That last step is `fanuc_ucl`'s `JointFormat` conversion
/// (`AbsRad` to `FanucDeg`), so the wire format and this model agree on it by construction.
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
        let mut q = [0.0f64; 9];
        for i in 0..JOINTS {
            q[i] = self.sign[i] * (theta[i] - self.offset[i]);
        }
        let from = if self.j2_j3_coupled {
            JointFormat::AbsRad
        } else {
            JointFormat::FanucRad
        };
        let deg = JointFormat::FanucDeg.convert_from(from, &JointTemplate::SIX, q);
        std::array::from_fn(|i| deg[i])
    }

    /// The controller's joint angles in degrees back to DH angles (radians). Allocation-free.
    pub fn from_controller_deg(&self, controller: &[f64; JOINTS]) -> Joints {
        let mut deg = [0.0f64; 9];
        deg[..JOINTS].copy_from_slice(controller);
        let to = if self.j2_j3_coupled {
            JointFormat::AbsRad
        } else {
            JointFormat::FanucRad
        };
        let q = to.convert_from(JointFormat::FanucDeg, &JointTemplate::SIX, deg);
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

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelFile {
    name: String,
    start_guess_rad: Option<[f64; JOINTS]>,
    tool: ToolFile,
    controller: ControllerFile,
    joint: Vec<JointFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ControllerFile {
    sign: [i64; JOINTS],
    offset_deg: [f64; JOINTS],
    j2_j3_coupled: bool,
    min_deg: Option<[f64; JOINTS]>,
    max_deg: Option<[f64; JOINTS]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ToolFile {
    translation_m: [f64; 3],
    rpy_deg: [f64; 3],
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct JointFile {
    a_m: f64,
    d_m: f64,
    alpha_deg: f64,
    min_rad: f64,
    max_rad: f64,
    max_speed_deg_s: f64,
    // Optional in serde only, so that a missing limit gets a message naming its joint.
    max_accel_deg_s2: Option<f64>,
    max_jerk_deg_s3: Option<f64>,
}

impl RobotModel {
    /// The seed's FANUC M-16iB (SPEC section 2), the built-in default.
    pub fn m16ib() -> RobotModel {
        RobotModel::from_toml_str(M16IB_TOML, "built-in M-16iB")
            .expect("the built-in model file is valid (checked by a test)")
    }

    /// Parses and checks a model from TOML text; `origin` names the source in error messages.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<RobotModel, ModelError> {
        let err = |message: String| ModelError {
            origin: origin.to_string(),
            message,
        };
        let file: ModelFile = toml::from_str(text).map_err(|e| err(toml_message(text, &e)))?;
        if file.joint.len() != JOINTS {
            return Err(err(format!(
                "has {} [[joint]] tables; a six-axis arm needs exactly {JOINTS}",
                file.joint.len()
            )));
        }
        let finite = |value: f64, key: String| {
            if value.is_finite() {
                Ok(value)
            } else {
                Err(err(format!(
                    "{key} = {value} is not a finite number; every number of a model must be finite (`nan` and `inf` are not accepted)"
                )))
            }
        };
        for (i, v) in file.tool.translation_m.iter().enumerate() {
            finite(*v, format!("tool.translation_m[{i}]"))?;
        }
        // A number in degrees must stay finite in radians too: above about 5.7e307 the
        // conversion overflows to infinity (an infinite speed limit would pass every step).
        let finite_deg = |value: f64, key: String| {
            let value = finite(value, key.clone())?;
            if deg_to_rad(value).is_finite() {
                Ok(value)
            } else {
                Err(err(format!(
                    "{key} = {value:e} is too large: it is not a finite number once converted to radians"
                )))
            }
        };
        for (i, v) in file.tool.rpy_deg.iter().enumerate() {
            finite_deg(*v, format!("tool.rpy_deg[{i}]"))?;
        }
        let mut joints = [DhJoint {
            a: 0.0,
            d: 0.0,
            alpha: 0.0,
            cos_alpha: 1.0,
            sin_alpha: 0.0,
            min: 0.0,
            max: 0.0,
            max_speed: 0.0,
            max_accel: 0.0,
            max_jerk: 0.0,
        }; JOINTS];
        for (i, j) in file.joint.iter().enumerate() {
            let key = |k: &str| format!("joint {} {k}", i + 1);
            let a = finite(j.a_m, key("a_m"))?;
            let d = finite(j.d_m, key("d_m"))?;
            let alpha = deg_to_rad(finite_deg(j.alpha_deg, key("alpha_deg"))?);
            let min = finite(j.min_rad, key("min_rad"))?;
            let max = finite(j.max_rad, key("max_rad"))?;
            let speed = finite_deg(j.max_speed_deg_s, key("max_speed_deg_s"))?;
            let required = |value: Option<f64>, name: &str, unit: &str| {
                value.ok_or_else(|| {
                    err(format!(
                        "joint {}: {name} is missing; every [[joint]] needs it, a number above 0 in {unit} (the built-in M-16iB assumes 2 x max speed per second for acceleration, 10 x max speed per second squared for jerk)",
                        i + 1
                    ))
                })
            };
            let accel = finite_deg(
                required(j.max_accel_deg_s2, "max_accel_deg_s2", "deg/s^2")?,
                key("max_accel_deg_s2"),
            )?;
            let jerk = finite_deg(
                required(j.max_jerk_deg_s3, "max_jerk_deg_s3", "deg/s^3")?,
                key("max_jerk_deg_s3"),
            )?;
            if min >= max {
                return Err(err(format!(
                    "joint {}: min_rad = {min} is not below max_rad = {max}; the limits must satisfy min < max",
                    i + 1
                )));
            }
            if speed <= 0.0 {
                return Err(err(format!(
                    "joint {}: max_speed_deg_s = {speed}; a joint speed limit must be above 0",
                    i + 1
                )));
            }
            for (value, name, what) in [
                (accel, "max_accel_deg_s2", "acceleration"),
                (jerk, "max_jerk_deg_s3", "jerk"),
            ] {
                if value <= 0.0 {
                    return Err(err(format!(
                        "joint {}: {name} = {value}; a joint {what} limit must be above 0",
                        i + 1
                    )));
                }
            }
            joints[i] = DhJoint {
                a,
                d,
                alpha,
                cos_alpha: alpha.cos(),
                sin_alpha: alpha.sin(),
                min,
                max,
                max_speed: deg_to_rad(speed),
                max_accel: deg_to_rad(accel),
                max_jerk: deg_to_rad(jerk),
            };
        }
        let convention = parse_convention(&file.controller, &err)?;
        let start_guess = match file.start_guess_rad {
            None => None,
            Some(guess) => {
                for (i, v) in guess.iter().enumerate() {
                    finite(*v, format!("start_guess_rad[{i}]"))?;
                }
                Some(Joints::from(guess))
            }
        };
        let [roll, pitch, yaw] = file.tool.rpy_deg.map(deg_to_rad);
        let model = RobotModel {
            name: file.name,
            joints,
            tool_rotation: rpy_rotation(roll, pitch, yaw),
            tool_translation: Vector3::from(file.tool.translation_m),
            convention,
            start_guess,
        };
        if let Some(guess) = &model.start_guess {
            if let Some(v) = model.limit_violation(guess) {
                return Err(err(format!(
                    "start_guess_rad: {v}; the start guess must lie inside the limits"
                )));
            }
        }
        Ok(model)
    }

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

/// Checks the `[controller]` table: signs of +-1, finite offsets and limits, min < max.
fn parse_convention(
    file: &ControllerFile,
    err: &impl Fn(String) -> ModelError,
) -> Result<JointConvention, ModelError> {
    let mut sign = [1.0; JOINTS];
    for (i, s) in file.sign.iter().enumerate() {
        sign[i] = match s {
            1 => 1.0,
            -1 => -1.0,
            other => {
                return Err(err(format!(
                    "controller.sign[{i}] = {other}; a joint's sign is 1 or -1"
                )))
            }
        };
    }
    let finite = |value: f64, key: String| {
        if value.is_finite() && value.abs() <= 1e6 {
            Ok(value)
        } else {
            Err(err(format!(
                "{key} = {value} is not a finite angle; accepted: a finite number of degrees up to 1e6 in size"
            )))
        }
    };
    let mut offset = [0.0; JOINTS];
    for (i, v) in file.offset_deg.iter().enumerate() {
        offset[i] = deg_to_rad(finite(*v, format!("controller.offset_deg[{i}]"))?);
    }
    let limits_deg = match (file.min_deg, file.max_deg) {
        (None, None) => None,
        (Some(min), Some(max)) => {
            for i in 0..JOINTS {
                finite(min[i], format!("controller.min_deg[{i}]"))?;
                finite(max[i], format!("controller.max_deg[{i}]"))?;
                if min[i] >= max[i] {
                    return Err(err(format!(
                        "controller J{}: min_deg = {} is not below max_deg = {}; the stroke limits must satisfy min < max",
                        i + 1,
                        min[i],
                        max[i]
                    )));
                }
            }
            Some((min, max))
        }
        _ => {
            return Err(err(
                "the [controller] table has only one of min_deg and max_deg; give both (six degrees each) or neither".into(),
            ))
        }
    };
    Ok(JointConvention {
        sign,
        offset,
        j2_j3_coupled: file.j2_j3_coupled,
        limits_deg,
    })
}

/// Rz(yaw) Ry(pitch) Rx(roll), with exact zeros and ones where an angle is zero.
fn rpy_rotation(roll: f64, pitch: f64, yaw: f64) -> Matrix3<f64> {
    let rx = Matrix3::new(
        1.0,
        0.0,
        0.0,
        0.0,
        roll.cos(),
        -roll.sin(),
        0.0,
        roll.sin(),
        roll.cos(),
    );
    let ry = Matrix3::new(
        pitch.cos(),
        0.0,
        pitch.sin(),
        0.0,
        1.0,
        0.0,
        -pitch.sin(),
        0.0,
        pitch.cos(),
    );
    let rz = Matrix3::new(
        yaw.cos(),
        -yaw.sin(),
        0.0,
        yaw.sin(),
        yaw.cos(),
        0.0,
        0.0,
        0.0,
        1.0,
    );
    rz * ry * rx
}

/// What a model file holds, appended to parse errors so the user sees what would be accepted.
const MODEL_LAYOUT: &str = "a model file has `name`, a [tool] table with \
    `translation_m = [x, y, z]` and `rpy_deg = [roll, pitch, yaw]`, a [controller] table \
    (`sign`, `offset_deg`, `j2_j3_coupled`) and six [[joint]] tables (see \
    deploy/robots/m16ib.toml)";

/// A TOML parser error on one line: `line L, column C: what is wrong; what a model file has`.
fn toml_message(text: &str, e: &toml::de::Error) -> String {
    let message = e
        .message()
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join(" ");
    let place = match e.span() {
        // A missing key has no place of its own (the parser points at the file's start).
        Some(_) if message.starts_with("missing field") => String::new(),
        Some(span) => {
            let mut start = span.start.min(text.len());
            while !text.is_char_boundary(start) {
                start -= 1;
            }
            let before = &text[..start];
            let line = before.matches('\n').count() + 1;
            let column = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
            format!("line {line}, column {column}: ")
        }
        None => String::new(),
    };
    format!("{place}{message}; {MODEL_LAYOUT}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn degrees_that_overflow_in_radians_are_refused() {
        // Found while writing the fuzz/ robot_model checks: 1e308 deg/s became an infinite
        // speed limit, so every step passed the speed check.
        for (from, to, key) in [
            (
                "max_speed_deg_s = 520.0",
                "max_speed_deg_s = 1e308",
                "joint 6 max_speed_deg_s",
            ),
            ("alpha_deg = 0.0", "alpha_deg = -1e308", "joint 2 alpha_deg"),
            (
                "rpy_deg = [0.0, 25.2, 0.0]",
                "rpy_deg = [0.0, 1e308, 0.0]",
                "tool.rpy_deg[1]",
            ),
            (
                "max_accel_deg_s2 = 700.0",
                "max_accel_deg_s2 = 1e308",
                "joint 4 max_accel_deg_s2",
            ),
            (
                "max_jerk_deg_s3 = 1750.0",
                "max_jerk_deg_s3 = 1e308",
                "joint 3 max_jerk_deg_s3",
            ),
        ] {
            let text = M16IB_TOML.replacen(from, to, 1);
            let e = RobotModel::from_toml_str(&text, "m.toml").unwrap_err();
            assert!(e.to_string().contains(key), "{e}");
            assert!(e.to_string().contains("too large"), "{e}");
        }
    }

    #[test]
    fn bad_convention_and_motion_limits_are_refused_with_the_key() {
        for (from, to, want) in [
            (
                "sign = [1, 1, 1, 1, 1, 1]",
                "sign = [1, 1, 2, 1, 1, 1]",
                "controller.sign[2] = 2; a joint's sign is 1 or -1",
            ),
            (
                "offset_deg = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]",
                "offset_deg = [0.0, nan, 0.0, 0.0, 0.0, 0.0]",
                "controller.offset_deg[1] = NaN is not a finite angle",
            ),
            (
                "j2_j3_coupled = false",
                "j2_j3_coupled = false\nmin_deg = [-1.0, -1.0, -1.0, -1.0, -1.0, -1.0]",
                "only one of min_deg and max_deg",
            ),
            (
                "j2_j3_coupled = false",
                "j2_j3_coupled = false\nmin_deg = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\nmax_deg = [1.0, 1.0, 0.0, 1.0, 1.0, 1.0]",
                "controller J3: min_deg = 0 is not below max_deg = 0",
            ),
            (
                "max_accel_deg_s2 = 700.0",
                "max_accel_deg_s2 = 0.0",
                "joint 4: max_accel_deg_s2 = 0; a joint acceleration limit must be above 0",
            ),
            (
                "max_jerk_deg_s3 = 5200.0",
                "max_jerk_deg_s3 = -1.0",
                "joint 6: max_jerk_deg_s3 = -1; a joint jerk limit must be above 0",
            ),
            (
                "max_jerk_deg_s3 = 1650.0\n",
                "",
                "joint 1: max_jerk_deg_s3 is missing",
            ),
            (
                "j2_j3_coupled = false\n",
                "",
                "missing field `j2_j3_coupled`",
            ),
            (
                "name = \"FANUC M-16iB (seed model)\"",
                "name = \"x\"\nstart_guess_rad = [0.0, 0.0, 0.0, 0.0, 0.0, 9.0]",
                "start_guess_rad: joint 6 = 9.000000000 is outside the limits",
            ),
        ] {
            let text = M16IB_TOML.replacen(from, to, 1);
            assert_ne!(text, M16IB_TOML, "{from}");
            let e = RobotModel::from_toml_str(&text, "m.toml").unwrap_err();
            assert!(e.to_string().contains(want), "{e}");
        }
    }

    #[test]
    fn the_seed_models_convention_is_the_identity() {
        let m = RobotModel::m16ib();
        assert_eq!(m.convention, JointConvention::IDENTITY);
        let q = Joints::from([1.8639, -0.70875, -3.381, -0.73032, 1.8847, 2.0493]);
        let deg = m.convention.to_controller_deg(&q);
        for i in 0..JOINTS {
            assert!((deg[i] - q[i].to_degrees()).abs() < 1e-12);
        }
        assert!((m.convention.from_controller_deg(&deg) - q).norm() < 1e-15);
        assert_eq!(m.start_guess, None);
        assert!((m.joints[3].max_accel - 700f64.to_radians()).abs() < 1e-12);
        assert!((m.joints[5].max_jerk - 5200f64.to_radians()).abs() < 1e-12);
    }

    #[test]
    fn built_in_accel_and_jerk_are_2x_and_10x_the_speed() {
        let m = RobotModel::m16ib();
        for (j, (accel, jerk)) in [
            (330.0, 1650.0),
            (330.0, 1650.0),
            (350.0, 1750.0),
            (700.0, 3500.0),
            (680.0, 3400.0),
            (1040.0, 5200.0),
        ]
        .into_iter()
        .enumerate()
        {
            let joint = &m.joints[j];
            assert!(
                (joint.max_accel - deg_to_rad(accel)).abs() < 1e-12,
                "J{}",
                j + 1
            );
            assert!(
                (joint.max_jerk - deg_to_rad(jerk)).abs() < 1e-12,
                "J{}",
                j + 1
            );
            assert!((joint.max_accel - 2.0 * joint.max_speed).abs() < 1e-12);
            assert!((joint.max_jerk - 10.0 * joint.max_speed).abs() < 1e-12);
        }
    }

    #[test]
    fn accel_and_jerk_limits_are_required_finite_and_positive() {
        let cases = [
            (
                "max_accel_deg_s2 = 330.0\n",
                "",
                "joint 1: max_accel_deg_s2 is missing",
            ),
            (
                "max_accel_deg_s2 = 350.0",
                "max_accel_deg_s2 = nan",
                "joint 3 max_accel_deg_s2 = NaN is not a finite number",
            ),
            (
                "max_jerk_deg_s3 = 3500.0",
                "max_jerk_deg_s3 = inf",
                "joint 4 max_jerk_deg_s3 = inf is not a finite number",
            ),
            (
                "max_accel_deg_s2 = 680.0",
                "max_accel_deg_s2 = -2.0",
                "joint 5: max_accel_deg_s2 = -2; a joint acceleration limit must be above 0",
            ),
        ];
        for (from, to, expected) in cases {
            assert!(M16IB_TOML.contains(from), "{from}");
            let text = M16IB_TOML.replacen(from, to, 1);
            let e = RobotModel::from_toml_str(&text, "m.toml").unwrap_err();
            assert!(e.to_string().contains(expected), "{e}");
            assert!(e.to_string().starts_with("robot model m.toml"), "{e}");
        }
    }

    #[test]
    fn built_in_model_matches_spec_table() {
        let m = RobotModel::m16ib();
        assert_eq!(m.joints[0].a, 0.15);
        assert_eq!(m.joints[3].d, 0.740);
        assert_eq!(m.joints[5].max, 7.8540);
        assert!((m.joints[0].max_speed - 165f64.to_radians()).abs() < 1e-12);
        let beta = deg_to_rad(-25.2);
        assert!((m.tool_rotation[(0, 2)] + beta.sin()).abs() < 1e-15);
        assert!((m.tool_rotation[(2, 0)] - beta.sin()).abs() < 1e-15);
        assert_eq!(m.tool_translation, Vector3::new(-0.0785, 0.0, 0.154));
    }
}
