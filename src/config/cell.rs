//! The `[cell]` table of a job config: the floor (`floor_z_m`) and the fixed obstacles
//! (`[[cell.obstacle]]`: `name`, `shape = "box" | "cylinder" | "sphere" | "mesh"`, `centre_m`,
//! optional `rpy_deg`, and `size_m` for a box, `radius_m` and `length_m` for a cylinder,
//! `radius_m` for a sphere, `file` for a mesh), each refusal naming the file and the key.

use super::schema::ConfigError;
use crate::geometry::{read_stl_file, CellConfig, Obstacle, ObstacleShape};
use std::path::Path;
use toml::Value;

/// The keys of `[cell]`.
pub(super) const CELL_KEYS: [&str; 2] = ["floor_z_m", "obstacle"];
/// The keys of a `[[cell.obstacle]]`.
const OBSTACLE_KEYS: [&str; 8] = [
    "name", "shape", "centre_m", "rpy_deg", "size_m", "radius_m", "length_m", "file",
];
/// The accepted shapes with the keys each needs.
const SHAPES: &str = "\"box\" (size_m = [x, y, z], full lengths), \"cylinder\" (radius_m and length_m, along its z), \"sphere\" (radius_m), \"mesh\" (file = \"FILE.stl\", binary or ASCII STL in metres)";

/// Parses the `[cell]` table's value; `origin` names the file, `folder` resolves mesh files.
pub(super) fn parse_cell(
    value: &Value,
    origin: &str,
    folder: &Path,
) -> Result<CellConfig, ConfigError> {
    let err = |key: String, message: String| ConfigError {
        origin: origin.to_string(),
        line: None,
        column: None,
        key: Some(key),
        message,
    };
    let Value::Table(table) = value else {
        return Err(err(
            "cell".into(),
            format!(
                "cell: expected the [cell] table, found {}",
                value.type_str()
            ),
        ));
    };
    let mut cell = CellConfig::default();
    for (key, v) in table {
        match key.as_str() {
            "floor_z_m" => {
                cell.floor_z_m = Some(number(v).filter(|x| x.is_finite()).ok_or_else(|| {
                    err("cell.floor_z_m".into(), format!("cell.floor_z_m = {v}: expected a finite number of metres (the floor's height in the base frame; default: the robot's base plane)"))
                })?);
            }
            "obstacle" => {
                let Value::Array(items) = v else {
                    return Err(err(
                        "cell.obstacle".into(),
                        "cell.obstacle: expected [[cell.obstacle]] tables".into(),
                    ));
                };
                for (i, item) in items.iter().enumerate() {
                    cell.obstacles.push(obstacle(item, i + 1, &err, folder)?);
                }
            }
            other => {
                return Err(err(
                    format!("cell.{other}"),
                    format!(
                        "unknown key cell.{other}; accepted in [cell]: {}",
                        CELL_KEYS.join(", ")
                    ),
                ))
            }
        }
    }
    Ok(cell)
}

fn number(v: &Value) -> Option<f64> {
    match v {
        Value::Float(x) => Some(*x),
        Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

fn obstacle(
    item: &Value,
    n: usize,
    err: &impl Fn(String, String) -> ConfigError,
    folder: &Path,
) -> Result<Obstacle, ConfigError> {
    let place = format!("cell.obstacle[{n}]");
    let Value::Table(t) = item else {
        return Err(err(place.clone(), format!("{place}: expected a table")));
    };
    for key in t.keys() {
        if !OBSTACLE_KEYS.contains(&key.as_str()) {
            return Err(err(
                format!("{place}.{key}"),
                format!(
                    "unknown key {place}.{key}; accepted in [[cell.obstacle]]: {}",
                    OBSTACLE_KEYS.join(", ")
                ),
            ));
        }
    }
    let key = |k: &str| format!("{place}.{k}");
    let name = match t.get("name") {
        Some(Value::String(s)) if !s.is_empty() => s.clone(),
        _ => {
            return Err(err(
                key("name"),
                format!(
                    "{}: every obstacle needs a name, a non-empty string",
                    key("name")
                ),
            ))
        }
    };
    let place = format!("{place} ({name:?})");
    let key = |k: &str| format!("{place}.{k}");
    let vec3 = |k: &str, required: bool| -> Result<Option<[f64; 3]>, ConfigError> {
        match t.get(k) {
            None if required => Err(err(
                key(k),
                format!(
                    "{}: missing; expected three numbers [x, y, z] in metres (the base frame)",
                    key(k)
                ),
            )),
            None => Ok(None),
            Some(Value::Array(a)) if a.len() == 3 => {
                let v: Vec<f64> = a
                    .iter()
                    .filter_map(number)
                    .filter(|x| x.is_finite())
                    .collect();
                if v.len() == 3 {
                    Ok(Some([v[0], v[1], v[2]]))
                } else {
                    Err(err(
                        key(k),
                        format!("{} = {}: expected three finite numbers", key(k), t[k]),
                    ))
                }
            }
            Some(v) => Err(err(
                key(k),
                format!("{} = {v}: expected three numbers [x, y, z]", key(k)),
            )),
        }
    };
    let length = |k: &str| -> Result<f64, ConfigError> {
        match t.get(k).and_then(number) {
            Some(x) if x.is_finite() && x > 0.0 => Ok(x),
            Some(x) => Err(err(
                key(k),
                format!(
                    "{} = {x}: a size must be a finite number of metres above 0",
                    key(k)
                ),
            )),
            None => Err(err(
                key(k),
                format!(
                    "{}: missing or not a number; expected a length in metres above 0",
                    key(k)
                ),
            )),
        }
    };
    let shape_name = match t.get("shape") {
        Some(Value::String(s)) => s.as_str(),
        _ => "",
    };
    let (shape, keys): (ObstacleShape, &[&str]) = match shape_name {
        "box" => {
            let size = vec3("size_m", true)?.expect("required");
            if let Some(x) = size.iter().find(|x| **x <= 0.0) {
                return Err(err(
                    key("size_m"),
                    format!(
                        "{} has {x}: every full length must be above 0 metres",
                        key("size_m")
                    ),
                ));
            }
            (ObstacleShape::Box { size_m: size }, &["size_m"])
        }
        "cylinder" => (
            ObstacleShape::Cylinder {
                radius_m: length("radius_m")?,
                length_m: length("length_m")?,
            },
            &["radius_m", "length_m"],
        ),
        "sphere" => (
            ObstacleShape::Sphere {
                radius_m: length("radius_m")?,
            },
            &["radius_m"],
        ),
        "mesh" => {
            let file = match t.get("file") {
                Some(Value::String(s)) if !s.is_empty() => folder.join(s),
                _ => return Err(err(key("file"), format!("{}: missing; a mesh obstacle needs file = \"FILE.stl\" (relative to the config file's folder)", key("file")))),
            };
            (ObstacleShape::Mesh { file }, &["file"])
        }
        other => {
            return Err(err(
                key("shape"),
                format!("{} = {other:?}: accepted shapes: {SHAPES}", key("shape")),
            ));
        }
    };
    for k in ["size_m", "radius_m", "length_m", "file"] {
        if t.contains_key(k) && !keys.contains(&k) {
            return Err(err(
                key(k),
                format!(
                    "{}: a {shape_name} takes no {k}; accepted shapes: {SHAPES}",
                    key(k)
                ),
            ));
        }
    }
    Ok(Obstacle {
        name,
        shape,
        centre_m: vec3("centre_m", true)?.expect("required"),
        rpy_deg: vec3("rpy_deg", false)?.unwrap_or([0.0; 3]),
    })
}

/// Reads every mesh obstacle's file, so that a missing or malformed mesh is refused with the
/// config (`origin`) and the key.
pub(super) fn check_meshes(cell: &CellConfig, origin: &str) -> Result<(), ConfigError> {
    for (i, o) in cell.obstacles.iter().enumerate() {
        if let ObstacleShape::Mesh { file } = &o.shape {
            read_stl_file(file).map_err(|e| ConfigError {
                origin: origin.to_string(),
                line: None,
                column: None,
                key: Some(format!("cell.obstacle[{}] ({:?}).file", i + 1, o.name)),
                message: format!("cell.obstacle[{}] ({:?}).file: {e}", i + 1, o.name),
            })?;
        }
    }
    Ok(())
}

/// The `[cell]` table as TOML, for the commented default (empty when it is the default).
pub(super) fn cell_toml(cell: &CellConfig) -> String {
    if *cell == CellConfig::default() {
        return String::new();
    }
    let v3 = |x: [f64; 3]| {
        format!(
            "[{}, {}, {}]",
            Value::Float(x[0]),
            Value::Float(x[1]),
            Value::Float(x[2])
        )
    };
    let mut out = match cell.floor_z_m {
        Some(z) => format!("\n[cell]\nfloor_z_m = {}\n", Value::Float(z)),
        None => String::new(),
    };
    for o in &cell.obstacles {
        out.push_str(&format!(
            "\n[[cell.obstacle]]\nname = {}\ncentre_m = {}\nrpy_deg = {}\n",
            Value::String(o.name.clone()),
            v3(o.centre_m),
            v3(o.rpy_deg)
        ));
        out.push_str(&match &o.shape {
            ObstacleShape::Box { size_m } => format!("shape = \"box\"\nsize_m = {}\n", v3(*size_m)),
            ObstacleShape::Cylinder { radius_m, length_m } => format!(
                "shape = \"cylinder\"\nradius_m = {}\nlength_m = {}\n",
                Value::Float(*radius_m),
                Value::Float(*length_m)
            ),
            ObstacleShape::Sphere { radius_m } => format!(
                "shape = \"sphere\"\nradius_m = {}\n",
                Value::Float(*radius_m)
            ),
            ObstacleShape::Mesh { file } => format!(
                "shape = \"mesh\"\nfile = {}\n",
                Value::String(file.display().to_string())
            ),
        });
    }
    out
}
