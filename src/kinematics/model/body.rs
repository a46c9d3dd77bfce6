//! The robot model's solid shapes as data: the `[[body]]` tables (a collision mesh posed in a DH
//! frame, or capsules along a DH link), the tool's spindle and burr (keys of `[tool]`), and the
//! `allowed_contacts` pairs (an SRDF's disabled collisions). Parsed and checked here; the shapes
//! themselves are built by `geometry` (this room reads no mesh file).

use super::{deg_to_rad, rpy_rotation, ModelError, JOINTS};
use nalgebra::{Matrix3, Vector3};
use serde::Deserialize;

/// Default burr radius, metres (a 6 mm burr).
pub const DEFAULT_BURR_RADIUS_M: f64 = 0.003;
/// Default burr length out of the spindle, metres.
pub const DEFAULT_BURR_LENGTH_M: f64 = 0.025;
/// Default length of the burr's tip zone, the part that may touch the block, metres.
pub const DEFAULT_BURR_TIP_ZONE_M: f64 = 0.010;
/// Default spindle body radius, metres.
pub const DEFAULT_SPINDLE_RADIUS_M: f64 = 0.030;
/// Default spindle body length behind the burr, metres.
pub const DEFAULT_SPINDLE_LENGTH_M: f64 = 0.120;

/// The tool as solids: a burr from the tool point back along the tool's -z, then the spindle
/// body behind it, both cylinders on the tool axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ToolSolids {
    /// Burr radius, metres.
    pub burr_radius: f64,
    /// Burr length from the tool point, metres.
    pub burr_length: f64,
    /// Length of the burr's tip zone (from the tool point) that may touch the block, metres.
    pub burr_tip_zone: f64,
    /// Spindle radius, metres.
    pub spindle_radius: f64,
    /// Spindle length behind the burr, metres.
    pub spindle_length: f64,
}

impl Default for ToolSolids {
    fn default() -> Self {
        ToolSolids {
            burr_radius: DEFAULT_BURR_RADIUS_M,
            burr_length: DEFAULT_BURR_LENGTH_M,
            burr_tip_zone: DEFAULT_BURR_TIP_ZONE_M,
            spindle_radius: DEFAULT_SPINDLE_RADIUS_M,
            spindle_length: DEFAULT_SPINDLE_LENGTH_M,
        }
    }
}

/// What one `[[body]]` is made of.
#[derive(Clone, Debug, PartialEq)]
pub enum BodyShape {
    /// A mesh file (STL, metres; relative to the model file's folder), used as its convex hull,
    /// posed in its DH frame by `rotation` and `translation` (the mesh's own frame, e.g. the
    /// URDF link frame, seen from the DH frame).
    Mesh {
        /// The file as the model names it.
        file: String,
        /// Rotation of the mesh frame in the DH frame.
        rotation: Matrix3<f64>,
        /// Origin of the mesh frame in the DH frame, metres.
        translation: Vector3<f64>,
    },
    /// Capsules along the DH link that ends in the body's frame (its `d` then its `a`).
    DhCapsule {
        /// Capsule radius, metres.
        radius: f64,
    },
}

/// One rigid body of the arm, riding on DH frame `frame` (0 = the base, i = after joint i).
#[derive(Clone, Debug, PartialEq)]
pub struct BodySpec {
    /// The body's name, used in reports and `allowed_contacts`.
    pub name: String,
    /// The DH frame it rides on, 0 to 6.
    pub frame: usize,
    /// Its shape.
    pub shape: BodyShape,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct BodyFile {
    name: String,
    frame: i64,
    mesh: Option<String>,
    xyz_m: Option<[f64; 3]>,
    rpy_deg: Option<[f64; 3]>,
    dh_capsule_radius_m: Option<f64>,
}

/// The tool keys of `[tool]` beyond its frame, all optional (in this order).
pub(super) type ToolSolidsFile = [Option<f64>; 5];

const BODY_KEYS: &str = "name, frame (0 to 6), and either mesh = \"FILE.stl\" with optional xyz_m = [x, y, z] and rpy_deg = [r, p, y], or dh_capsule_radius_m";

pub(super) fn parse_tool_solids(
    file: &ToolSolidsFile,
    err: &impl Fn(String) -> ModelError,
) -> Result<ToolSolids, ModelError> {
    let d = ToolSolids::default();
    let positive = |v: Option<f64>, key: &str, default: f64| {
        let v = v.unwrap_or(default);
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(err(format!(
                "tool.{key} = {v}; accepted: a finite length above 0 in metres (default {default})"
            )))
        }
    };
    let t = ToolSolids {
        burr_radius: positive(file[0], "burr_radius_m", d.burr_radius)?,
        burr_length: positive(file[1], "burr_length_m", d.burr_length)?,
        burr_tip_zone: positive(file[2], "burr_tip_zone_m", d.burr_tip_zone)?,
        spindle_radius: positive(file[3], "spindle_radius_m", d.spindle_radius)?,
        spindle_length: positive(file[4], "spindle_length_m", d.spindle_length)?,
    };
    if t.burr_tip_zone > t.burr_length {
        return Err(err(format!(
            "tool.burr_tip_zone_m = {} is longer than tool.burr_length_m = {}; the tip zone is part of the burr",
            t.burr_tip_zone, t.burr_length
        )));
    }
    Ok(t)
}

pub(super) fn parse_bodies(
    files: &[BodyFile],
    err: &impl Fn(String) -> ModelError,
) -> Result<Vec<BodySpec>, ModelError> {
    let mut bodies = Vec::with_capacity(files.len());
    for (i, b) in files.iter().enumerate() {
        let at = |m: String| {
            err(format!(
                "[[body]] {} ({:?}): {m}; a body has {BODY_KEYS}",
                i + 1,
                b.name
            ))
        };
        if b.name.is_empty() || bodies.iter().any(|o: &BodySpec| o.name == b.name) {
            return Err(at(
                "name must be non-empty and unique among the bodies".into()
            ));
        }
        if !(0..=JOINTS as i64).contains(&b.frame) {
            return Err(at(format!("frame = {} is not a DH frame", b.frame)));
        }
        let finite3 = |v: Option<[f64; 3]>, key: &str| match v {
            Some(v) if v.iter().all(|x| x.is_finite()) => Ok(v),
            Some(v) => Err(at(format!("{key} = {v:?} is not three finite numbers"))),
            None => Ok([0.0; 3]),
        };
        let shape = match (&b.mesh, b.dh_capsule_radius_m) {
            (Some(file), None) => {
                let [r, p, y] = finite3(b.rpy_deg, "rpy_deg")?.map(deg_to_rad);
                BodyShape::Mesh {
                    file: file.clone(),
                    rotation: rpy_rotation(r, p, y),
                    translation: Vector3::from(finite3(b.xyz_m, "xyz_m")?),
                }
            }
            (None, Some(radius)) if radius.is_finite() && radius > 0.0 && b.frame > 0 => {
                BodyShape::DhCapsule { radius }
            }
            (None, Some(radius)) => {
                return Err(at(format!(
                    "dh_capsule_radius_m = {radius} on frame {}; accepted: a radius above 0 on frames 1 to 6",
                    b.frame
                )))
            }
            _ => return Err(at("give exactly one of mesh and dh_capsule_radius_m".into())),
        };
        bodies.push(BodySpec {
            name: b.name.clone(),
            frame: b.frame as usize,
            shape,
        });
    }
    Ok(bodies)
}

pub(super) fn check_allowed(
    pairs: &[[String; 2]],
    bodies: &[BodySpec],
    err: &impl Fn(String) -> ModelError,
) -> Result<(), ModelError> {
    let known = |n: &str| bodies.iter().any(|b| b.name == n) || TOOL_BODY_NAMES.contains(&n);
    for [a, b] in pairs {
        for n in [a, b] {
            if !known(n) {
                let mut names: Vec<&str> = bodies.iter().map(|b| b.name.as_str()).collect();
                names.extend(TOOL_BODY_NAMES);
                return Err(err(format!(
                    "collision.allowed_contacts names {n:?}, which is no body; accepted: {}",
                    names.join(", ")
                )));
            }
        }
    }
    Ok(())
}

/// The names of the tool's bodies (usable in `allowed_contacts`).
pub const TOOL_BODY_NAMES: [&str; 3] = ["spindle", "burr", "burr tip"];
