//! The shipped URDF (deploy/robots/m16ib20/m16ib20.urdf, expanded from ROS-Industrial's xacro)
//! against the robot model and the recording: its joint chain, read from the file, gives the
//! model's link frames (the DH frames with the model's mesh poses) and the `/tf` frames a
//! recording publishes, at random joint angles; its joint names, limits and speeds are the
//! model's; every mesh it names exists beside it.

use super::frames::{FrameSet, LinkTransform, JOINT_NAMES, ROOT_FRAME};
use crate::kinematics::{frames, BodyShape, Joints, RobotModel, JOINTS};
use nalgebra::{Matrix3, Matrix4, Rotation3, Unit, Vector3};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn urdf_folder() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("deploy/robots/m16ib20")
}

fn shipped_urdf() -> String {
    let path = urdf_folder().join("m16ib20.urdf");
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// One XML tag: its name, whether it is an end tag, and its attributes.
struct Tag {
    name: String,
    closing: bool,
    attributes: BTreeMap<String, String>,
}

/// The tags of an XML text, comments and declarations skipped (enough XML for a URDF: no
/// CDATA, no entities in the values read).
fn tags(text: &str) -> Vec<Tag> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(start) = rest.find('<') {
        rest = &rest[start + 1..];
        if let Some(body) = rest.strip_prefix("!--") {
            let end = body.find("-->").expect("a closed comment");
            rest = &body[end + 3..];
            continue;
        }
        let end = rest.find('>').expect("a closed tag");
        let inner = rest[..end].trim_end_matches('/');
        rest = &rest[end + 1..];
        if inner.starts_with('?') {
            continue;
        }
        let closing = inner.starts_with('/');
        let inner = inner.trim_start_matches('/');
        let (name, mut attrs) =
            inner.split_at(inner.find(char::is_whitespace).unwrap_or(inner.len()));
        let mut attributes = BTreeMap::new();
        while let Some(eq) = attrs.find('=') {
            let key = attrs[..eq].trim().to_string();
            let after = attrs[eq + 1..].trim_start();
            let quote = after.chars().next().expect("a quoted value");
            assert!(quote == '"' || quote == '\'', "attribute {key} is quoted");
            let close = after[1..].find(quote).expect("a closed value");
            attributes.insert(key, after[1..1 + close].to_string());
            attrs = &after[close + 2..];
        }
        out.push(Tag {
            name: name.to_string(),
            closing,
            attributes,
        });
    }
    out
}

/// One `<joint>` of the URDF.
#[derive(Debug, Default)]
struct UrdfJoint {
    name: String,
    kind: String,
    parent: String,
    child: String,
    xyz: [f64; 3],
    rpy: [f64; 3],
    axis: [f64; 3],
    limit: Option<(f64, f64, f64)>,
}

fn numbers(text: &str) -> [f64; 3] {
    let v: Vec<f64> = text
        .split_whitespace()
        .map(|n| n.parse().expect("a number"))
        .collect();
    v.try_into().expect("three numbers")
}

/// The URDF's joints (in file order) and the mesh files its links name.
fn read_urdf(text: &str) -> (Vec<UrdfJoint>, Vec<String>) {
    let mut joints = Vec::new();
    let mut meshes = Vec::new();
    let mut current: Option<UrdfJoint> = None;
    for tag in tags(text) {
        let a = |key: &str| tag.attributes.get(key).cloned();
        match (tag.name.as_str(), tag.closing, current.as_mut()) {
            ("joint", false, None) => {
                current = Some(UrdfJoint {
                    name: a("name").expect("a joint name"),
                    kind: a("type").expect("a joint type"),
                    axis: [1.0, 0.0, 0.0],
                    ..UrdfJoint::default()
                })
            }
            ("joint", true, Some(_)) => joints.push(current.take().unwrap()),
            ("origin", false, Some(j)) => {
                j.xyz = numbers(&a("xyz").unwrap_or("0 0 0".into()));
                j.rpy = numbers(&a("rpy").unwrap_or("0 0 0".into()));
            }
            ("axis", false, Some(j)) => j.axis = numbers(&a("xyz").expect("an axis")),
            ("parent", false, Some(j)) => j.parent = a("link").expect("a parent link"),
            ("child", false, Some(j)) => j.child = a("link").expect("a child link"),
            ("limit", false, Some(j)) => {
                let num = |k: &str| a(k).expect(k).parse::<f64>().expect(k);
                j.limit = Some((num("lower"), num("upper"), num("velocity")));
            }
            ("mesh", false, _) => meshes.push(a("filename").expect("a mesh filename")),
            _ => {}
        }
    }
    (joints, meshes)
}

fn homogeneous(r: Matrix3<f64>, p: Vector3<f64>) -> Matrix4<f64> {
    let mut m = Matrix4::identity();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(&r);
    m.fixed_view_mut::<3, 1>(0, 3).copy_from(&p);
    m
}

/// Every link's frame in the root link at the revolute joints' positions `q` (file order):
/// origin (xyz, then rpy as URDF composes it, Rz Ry Rx), then the rotation about the axis.
fn link_frames(joints: &[UrdfJoint], q: &[f64; JOINTS]) -> BTreeMap<String, Matrix4<f64>> {
    let mut out = BTreeMap::from([(ROOT_FRAME.to_string(), Matrix4::identity())]);
    let mut revolute = 0;
    for j in joints {
        let [r, p, y] = j.rpy;
        let origin = Rotation3::from_euler_angles(r, p, y);
        let angle = match j.kind.as_str() {
            "revolute" => {
                revolute += 1;
                q[revolute - 1]
            }
            "fixed" => 0.0,
            other => panic!("joint {} of type {other}", j.name),
        };
        let axis = Unit::new_normalize(Vector3::from(j.axis));
        let motion = Rotation3::from_axis_angle(&axis, angle);
        let parent = *out.get(&j.parent).expect("the parent comes first");
        let frame = parent
            * homogeneous(*origin.matrix(), Vector3::from(j.xyz))
            * homogeneous(*motion.matrix(), Vector3::zeros());
        out.insert(j.child.clone(), frame);
    }
    assert_eq!(revolute, JOINTS, "six revolute joints");
    out
}

/// Each frame of a recording's `/tf` in the root frame, composed from its transforms.
fn tf_frames(ts: &[LinkTransform]) -> BTreeMap<String, Matrix4<f64>> {
    let mut out = BTreeMap::from([(ROOT_FRAME.to_string(), Matrix4::identity())]);
    for t in ts {
        let parent = *out.get(t.parent).expect("the parent comes first");
        let local = homogeneous(*t.rotation.to_rotation_matrix().matrix(), t.translation);
        out.insert(t.child.to_string(), parent * local);
    }
    out
}

#[test]
fn the_shipped_urdf_chain_is_the_models_link_frames_and_the_recordings_tf() {
    let model = RobotModel::m16ib20();
    let (joints, _) = read_urdf(&shipped_urdf());
    let mut seed = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let (mut worst_model, mut worst_tf) = (0.0f64, 0.0f64);
    for _ in 0..50 {
        let q: [f64; JOINTS] = std::array::from_fn(|_| -3.0 + 6.0 * next());
        let urdf = link_frames(&joints, &q);
        let c = &model.convention;
        let theta = Joints::from_fn(|i, _| c.sign[i] * q[i] + c.offset[i]);
        let f = frames(&model, &theta);
        // The model's link frames: each body's mesh frame (its URDF link) on its DH frame.
        for body in &model.bodies {
            let BodyShape::Mesh {
                rotation,
                translation,
                ..
            } = &body.shape
            else {
                panic!("the M-16iB/20's bodies are meshes");
            };
            let dh = &f.joint_frames[body.frame];
            let posed =
                homogeneous(dh.rotation, dh.position) * homogeneous(*rotation, *translation);
            let link = urdf.get(&body.name).expect("the URDF has the model's link");
            worst_model = worst_model.max((posed - link).abs().max());
        }
        // The model's flange is the URDF's tool0.
        let flange = &f.joint_frames[JOINTS];
        let tool0 = homogeneous(flange.rotation, flange.position);
        worst_model = worst_model.max((tool0 - urdf["tool0"]).abs().max());
        // A recording's /tf names the URDF's links and puts them where the URDF does.
        let tf = tf_frames(&FrameSet::Urdf.transforms(&model, &theta));
        for (name, frame) in &tf {
            if name == "tool" {
                continue;
            }
            let link = urdf
                .get(name)
                .unwrap_or_else(|| panic!("/tf's {name} in the URDF"));
            worst_tf = worst_tf.max((frame - link).abs().max());
        }
    }
    assert!(worst_model < 1e-9, "model vs URDF: {worst_model:e}");
    assert!(worst_tf < 1e-9, "/tf vs URDF: {worst_tf:e}");
}

#[test]
fn the_shipped_urdf_names_limits_and_speeds_are_the_models() {
    let model = RobotModel::m16ib20();
    let (joints, _) = read_urdf(&shipped_urdf());
    let revolute: Vec<&UrdfJoint> = joints.iter().filter(|j| j.kind == "revolute").collect();
    let names: Vec<&str> = revolute.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, JOINT_NAMES, "the recording's joint names");
    let (min_deg, max_deg) = model.convention.limits_deg.expect("controller limits");
    for (i, j) in revolute.iter().enumerate() {
        let (lower, upper, velocity) = j.limit.expect("a revolute joint's limit");
        // The URDF writes radians to 4 decimals: within 0.01 deg of the model's degrees.
        assert!(
            (lower.to_degrees() - min_deg[i]).abs() < 0.01,
            "{} lower",
            j.name
        );
        assert!(
            (upper.to_degrees() - max_deg[i]).abs() < 0.01,
            "{} upper",
            j.name
        );
        let speed = model.joints[i].max_speed;
        assert!(
            (velocity - speed).abs() < 1e-4,
            "{} speed {velocity} vs {speed}",
            j.name
        );
    }
}

#[test]
fn every_mesh_the_shipped_urdf_names_exists_and_is_the_models() {
    let model = RobotModel::m16ib20();
    let (_, meshes) = read_urdf(&shipped_urdf());
    assert_eq!(
        meshes.len(),
        14,
        "a visual and a collision mesh for each of 7 links"
    );
    for mesh in &meshes {
        assert!(
            !mesh.contains("://") && !mesh.starts_with('/'),
            "{mesh} is relative to the URDF"
        );
        let path = urdf_folder().join(mesh);
        let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        // A binary STL: 80-byte header, a u32 count, 50 bytes a triangle.
        let count = u32::from_le_bytes(bytes[80..84].try_into().unwrap()) as usize;
        assert_eq!(
            bytes.len(),
            84 + 50 * count,
            "{} is a binary STL",
            path.display()
        );
    }
    for body in &model.bodies {
        let BodyShape::Mesh { file, .. } = &body.shape else {
            panic!("the M-16iB/20's bodies are meshes");
        };
        let urdf_name = format!("m16ib20/{}", meshes_of(&meshes, &body.name));
        assert_eq!(file, &urdf_name, "{}'s mesh", body.name);
    }
}

/// The mesh the URDF gives `link` (its file is named after the link).
fn meshes_of<'a>(meshes: &'a [String], link: &str) -> &'a str {
    let name = format!("/{link}.stl");
    meshes
        .iter()
        .find(|m| m.ends_with(&name))
        .unwrap_or_else(|| panic!("a mesh for {link}"))
}
