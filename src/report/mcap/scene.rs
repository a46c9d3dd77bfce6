//! The messages of a recording that draw the arm and the job in Foxglove: the commanded joints
//! (`foxglove.JointStates`, named as the URDF names them), the link frames
//! (`foxglove.FrameTransforms`), and the scene (`foxglove.SceneUpdate`: the block's sphere, its
//! four edges, the tool point and its trail).

use super::file::stamp;
use super::frames::{urdf_positions, FrameSet, JOINT_NAMES, ROOT_FRAME};
use crate::job::BlockPath;
use crate::kinematics::{Joints, RobotModel};
use nalgebra::Vector3;
use serde_json::{json, Value};

/// Points drawn along each edge of the block.
const EDGE_POINTS: u32 = 48;

/// `foxglove.JointStates` of DH angles `theta` at `ns`: the URDF's joint names and positions.
pub fn joint_states(model: &RobotModel, theta: &Joints, ns: u64) -> Value {
    let q = urdf_positions(model, theta);
    let joints: Vec<Value> = JOINT_NAMES
        .iter()
        .zip(q)
        .map(|(name, position)| json!({"name": name, "position": position}))
        .collect();
    json!({"timestamp": stamp(ns), "joints": joints})
}

/// `foxglove.FrameTransforms` of the arm at DH angles `theta` at `ns`.
pub fn transforms(model: &RobotModel, set: FrameSet, theta: &Joints, ns: u64) -> Value {
    let transforms: Vec<Value> = set
        .transforms(model, theta)
        .iter()
        .map(|t| {
            let r = t.rotation.quaternion();
            json!({"timestamp": stamp(ns), "parent_frame_id": t.parent,
                "child_frame_id": t.child,
                "translation": xyz(&t.translation),
                "rotation": {"x": r.i, "y": r.j, "z": r.k, "w": r.w}})
        })
        .collect();
    json!({"transforms": transforms})
}

fn xyz(v: &Vector3<f64>) -> Value {
    json!({"x": v.x, "y": v.y, "z": v.z})
}

fn rgba(r: f64, g: f64, b: f64, a: f64) -> Value {
    json!({"r": r, "g": g, "b": b, "a": a})
}

fn identity_pose() -> Value {
    json!({"position": {"x": 0.0, "y": 0.0, "z": 0.0},
        "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}})
}

/// One entity in the root frame, lasting until replaced.
fn entity(id: &str, ns: u64, spheres: Vec<Value>, lines: Vec<Value>) -> Value {
    json!({"timestamp": stamp(ns), "frame_id": ROOT_FRAME, "id": id,
        "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": false, "metadata": [],
        "arrows": [], "cubes": [], "spheres": spheres, "cylinders": [], "lines": lines,
        "triangles": [], "texts": [], "models": []})
}

fn sphere(centre: &Vector3<f64>, diameter: f64, color: Value) -> Value {
    json!({"pose": {"position": xyz(centre),
        "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}},
        "size": {"x": diameter, "y": diameter, "z": diameter}, "color": color})
}

/// A line through `points`: 0 = strip, 1 = loop.
fn line(kind: u8, points: &[Vector3<f64>], thickness: f64, color: Value) -> Value {
    let points: Vec<Value> = points.iter().map(xyz).collect();
    json!({"type": kind, "pose": identity_pose(), "thickness": thickness,
        "scale_invariant": false, "points": points, "color": color, "colors": [],
        "indices": []})
}

/// The block (its sphere, translucent) and its four edges, as entities `block` and `edges`.
pub fn block_entities(path: &BlockPath, ns: u64) -> Vec<Value> {
    let centre = Vector3::from(path.centre);
    let mut edge: Vec<Vector3<f64>> = Vec::with_capacity(4 * EDGE_POINTS as usize);
    for e in 0..4 {
        for k in 0..EDGE_POINTS {
            edge.push(path.point_on_edge(e, k as f64 / EDGE_POINTS as f64));
        }
    }
    vec![
        entity(
            "block",
            ns,
            vec![sphere(
                &centre,
                2.0 * path.radius,
                rgba(0.6, 0.6, 0.65, 0.35),
            )],
            vec![],
        ),
        entity(
            "edges",
            ns,
            vec![],
            vec![line(1, &edge, 0.002, rgba(0.1, 0.3, 0.9, 1.0))],
        ),
    ]
}

/// The tool point as entity `tool`.
pub fn tool_entity(point: &Vector3<f64>, ns: u64) -> Value {
    entity(
        "tool",
        ns,
        vec![sphere(point, 0.012, rgba(0.9, 0.2, 0.1, 1.0))],
        vec![],
    )
}

/// A piece of the tool's trail as entity `trail-N`.
pub fn trail_entity(n: u64, points: &[Vector3<f64>], ns: u64) -> Value {
    entity(
        &format!("trail-{n}"),
        ns,
        vec![],
        vec![line(0, points, 0.003, rgba(0.9, 0.45, 0.1, 1.0))],
    )
}

/// A `foxglove.SceneUpdate` of `entities`.
pub fn scene_update(entities: Vec<Value>) -> Value {
    json!({"deletions": [], "entities": entities})
}
