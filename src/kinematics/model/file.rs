//! The robot model file: its TOML layout, parsed and checked into a [`RobotModel`], with
//! messages that name the file, the key and what would be accepted.

use super::*;
use serde::Deserialize;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelFile {
    name: String,
    start_guess_rad: Option<[f64; JOINTS]>,
    tool: ToolFile,
    controller: ControllerFile,
    joint: Vec<JointFile>,
    #[serde(default)]
    body: Vec<body::BodyFile>,
    collision: Option<CollisionFile>,
}

/// `[collision]`: the pairs of bodies that may touch beyond adjacent links.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CollisionFile {
    allowed_contacts: Vec<[String; 2]>,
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
    burr_radius_m: Option<f64>,
    burr_length_m: Option<f64>,
    burr_tip_zone_m: Option<f64>,
    spindle_radius_m: Option<f64>,
    spindle_length_m: Option<f64>,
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
    /// The seed's FANUC M-16iB table (SPEC section 2), built in as `seed`: the model of the
    /// 2006 program and of `--profile seed`.
    pub fn m16ib() -> RobotModel {
        RobotModel::from_toml_str(M16IB_TOML, "built-in seed M-16iB")
            .expect("the built-in model file is valid (checked by a test)")
    }

    /// The real FANUC M-16iB/20 (SPEC sections 9-10), built in as `m16ib20`: the default model.
    pub fn m16ib20() -> RobotModel {
        RobotModel::from_toml_str(M16IB20_TOML, "built-in M-16iB/20")
            .expect("the built-in model file is valid (checked by a test)")
    }

    /// The built-in model called `name` (one of [`BUILT_IN_MODELS`]), if there is one.
    pub fn built_in(name: &str) -> Option<RobotModel> {
        match name {
            "m16ib20" => Some(RobotModel::m16ib20()),
            "seed" => Some(RobotModel::m16ib()),
            _ => None,
        }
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
        let t = &file.tool;
        let tool_solids = body::parse_tool_solids(
            &[
                t.burr_radius_m,
                t.burr_length_m,
                t.burr_tip_zone_m,
                t.spindle_radius_m,
                t.spindle_length_m,
            ],
            &err,
        )?;
        let bodies = body::parse_bodies(&file.body, &err)?;
        let allowed_contacts = file
            .collision
            .map(|c| c.allowed_contacts)
            .unwrap_or_default();
        body::check_allowed(&allowed_contacts, &bodies, &err)?;
        let [roll, pitch, yaw] = file.tool.rpy_deg.map(deg_to_rad);
        let model = RobotModel {
            name: file.name,
            joints,
            tool_rotation: rpy_rotation(roll, pitch, yaw),
            tool_translation: Vector3::from(file.tool.translation_m),
            convention,
            start_guess,
            tool_solids,
            bodies,
            allowed_contacts,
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
pub(super) fn rpy_rotation(roll: f64, pitch: f64, yaw: f64) -> Matrix3<f64> {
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
    `translation_m = [x, y, z]` and `rpy_deg`, a [controller] table, six [[joint]] tables and \
    optional [[body]] and [collision] tables (deploy/robots/m16ib20.toml)";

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
