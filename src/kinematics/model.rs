//! The robot model as data: Denavit-Hartenberg rows, the tool transform, joint limits and speeds,
//! parsed from TOML and checked, so that another arm or tool is a file rather than code.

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
    tool: ToolFile,
    joint: Vec<JointFile>,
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
        }; JOINTS];
        for (i, j) in file.joint.iter().enumerate() {
            let key = |k: &str| format!("joint {} {k}", i + 1);
            let a = finite(j.a_m, key("a_m"))?;
            let d = finite(j.d_m, key("d_m"))?;
            let alpha = deg_to_rad(finite_deg(j.alpha_deg, key("alpha_deg"))?);
            let min = finite(j.min_rad, key("min_rad"))?;
            let max = finite(j.max_rad, key("max_rad"))?;
            let speed = finite_deg(j.max_speed_deg_s, key("max_speed_deg_s"))?;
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
            joints[i] = DhJoint {
                a,
                d,
                alpha,
                cos_alpha: alpha.cos(),
                sin_alpha: alpha.sin(),
                min,
                max,
                max_speed: deg_to_rad(speed),
            };
        }
        let [roll, pitch, yaw] = file.tool.rpy_deg.map(deg_to_rad);
        Ok(RobotModel {
            name: file.name,
            joints,
            tool_rotation: rpy_rotation(roll, pitch, yaw),
            tool_translation: Vector3::from(file.tool.translation_m),
        })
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

    /// The first joint (0-based) whose angle lies outside its limits, if any.
    pub fn first_joint_outside_limits(&self, q: &Joints) -> Option<usize> {
        (0..JOINTS).find(|&i| !(q[i] >= self.joints[i].min && q[i] <= self.joints[i].max))
    }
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
const MODEL_LAYOUT: &str = "a model file has `name = \"...\"`, a [tool] table with \
    `translation_m = [x, y, z]` and `rpy_deg = [roll, pitch, yaw]`, and six [[joint]] tables with \
    the numbers `a_m`, `d_m`, `alpha_deg`, `min_rad`, `max_rad` and `max_speed_deg_s` \
    (see deploy/robots/m16ib.toml)";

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
        ] {
            let text = M16IB_TOML.replacen(from, to, 1);
            let e = RobotModel::from_toml_str(&text, "m.toml").unwrap_err();
            assert!(e.to_string().contains(key), "{e}");
            assert!(e.to_string().contains("too large"), "{e}");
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
