//! The geometry against independent arithmetic: the M-16iB/20's mesh poses against the URDF's
//! own chain, distances of simple shapes against their closed forms, the pair exclusions.

use super::*;
use crate::kinematics::{frames, BodyShape, Joints, RobotModel};
use nalgebra::{Matrix3, Matrix4, Rotation3, Vector3};

fn m16ib20() -> RobotModel {
    let text = include_str!("../../deploy/robots/m16ib20.toml");
    RobotModel::from_toml_str(text, "m16ib20.toml").unwrap()
}

fn folder() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("deploy/robots")
}

fn homogeneous(r: Matrix3<f64>, p: Vector3<f64>) -> Matrix4<f64> {
    let mut m = Matrix4::identity();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(&r);
    m.fixed_view_mut::<3, 1>(0, 3).copy_from(&p);
    m
}

/// The URDF's link frames at its joint angles `q`, from m16ib20_macro.xacro's joint origins and
/// axes (nothing of the DH rows).
fn urdf_links(q: &[f64; 6]) -> [Matrix4<f64>; 7] {
    let joints: [([f64; 3], [f64; 3]); 6] = [
        ([0.0, 0.0, 0.525], [0.0, 0.0, 1.0]),
        ([0.150, 0.0, 0.0], [0.0, 1.0, 0.0]),
        ([0.0, 0.0, 0.770], [0.0, -1.0, 0.0]),
        ([0.0, 0.0, 0.100], [-1.0, 0.0, 0.0]),
        ([0.740, 0.0, 0.0], [0.0, -1.0, 0.0]),
        ([0.100, 0.0, 0.0], [-1.0, 0.0, 0.0]),
    ];
    let mut out = [Matrix4::identity(); 7];
    for (i, (origin, axis)) in joints.iter().enumerate() {
        let rot =
            Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(Vector3::from(*axis)), q[i]);
        out[i + 1] = out[i]
            * homogeneous(Matrix3::identity(), Vector3::from(*origin))
            * homogeneous(*rot.matrix(), Vector3::zeros());
    }
    out
}

#[test]
fn the_m16ib20_meshes_ride_on_the_urdf_link_frames() {
    let model = m16ib20();
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut next = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut worst = 0.0f64;
    for _ in 0..200 {
        let q: [f64; 6] = std::array::from_fn(|_| -3.0 + 6.0 * next());
        // The model file's convention, theta = (q1, q2 - 90 deg, -q3, -q4, q5, -q6).
        let c = &model.convention;
        let theta = Joints::from_fn(|i, _| c.sign[i] * q[i] + c.offset[i]);
        let f = frames(&model, &theta);
        let urdf = urdf_links(&q);
        for body in &model.bodies {
            let BodyShape::Mesh {
                rotation,
                translation,
                ..
            } = &body.shape
            else {
                panic!("the M-16iB/20's bodies are meshes");
            };
            let link: usize = body
                .name
                .strip_prefix("link_")
                .map_or(0, |n| n.parse().unwrap());
            assert_eq!(
                body.frame, link,
                "{} rides on its own joint's frame",
                body.name
            );
            let dh = &f.joint_frames[body.frame];
            let posed =
                homogeneous(dh.rotation, dh.position) * homogeneous(*rotation, *translation);
            worst = worst.max((posed - urdf[link]).abs().max());
        }
    }
    assert!(worst < 1e-12, "largest difference {worst:e}");
}

fn scene_with(cell: CellConfig) -> Scene {
    let block = BlockSolid {
        centre: [0.0, 1.0, 0.3],
        radius: 0.25,
        half_width: 0.125,
        bottom_z: 0.0,
    };
    Scene::build(&m16ib20(), Some(&folder()), &block, &cell).unwrap()
}

#[test]
fn adjacent_links_and_the_burr_tip_on_the_block_are_not_checked() {
    let scene = scene_with(CellConfig::default());
    let has = |a: &str, b: &str| {
        scene.pairs.iter().any(|&p| {
            let (x, y) = scene.pair_names(p);
            (x == a && y == b) || (x == b && y == a)
        })
    };
    assert!(!has("link_3", "link_4"));
    assert!(!has("link_6", "spindle"));
    assert!(!has("burr tip", BLOCK));
    assert!(!has("base_link", FLOOR));
    assert!(has("burr", BLOCK));
    assert!(has("spindle", BLOCK));
    assert!(has("link_4", BLOCK));
    assert!(has("link_2", "spindle"));
    assert!(has("link_4", FLOOR));
    assert!(!has(BLOCK, FLOOR), "two fixed bodies");
}

#[test]
fn a_sphere_and_the_block_measure_their_closed_form_distance() {
    let cell = CellConfig {
        floor_z_m: None,
        obstacles: vec![Obstacle {
            name: "ball".into(),
            shape: ObstacleShape::Sphere { radius_m: 0.05 },
            centre_m: [0.0, 1.0, 0.3 + 0.25 + 0.15],
            rpy_deg: [0.0; 3],
        }],
    };
    let scene = scene_with(cell);
    let poses = scene.poses();
    let ball = scene
        .bodies
        .iter()
        .position(|b| b.name == "obstacle \"ball\"")
        .unwrap();
    let block = scene.bodies.iter().position(|b| b.name == BLOCK).unwrap();
    // Both fixed: not a checked pair, but the distance is measurable. The block's hull holds
    // the cap, at most the grid's sagitta (0.98 mm) outside it.
    let d = scene.distance((block, ball), &poses);
    let sagitta = 2.0 * (0.25f64 / 8.0).powi(2) / (8.0 * 0.25);
    assert!(d <= 0.10 && d >= 0.10 - sagitta - 1e-9, "{d}");
}

#[test]
fn the_lower_bound_never_exceeds_the_distance() {
    let scene = scene_with(CellConfig::default());
    let model = m16ib20();
    let mut poses = scene.poses();
    for k in 0..50 {
        let q = Joints::from_fn(|i, _| ((k * 7 + i * 3) as f64 * 0.37).sin() * 1.5);
        let _ = &model;
        scene.pose(&q, &mut poses);
        for &pair in &scene.pairs {
            let bound = scene.lower_bound(pair, &poses);
            let d = scene.distance(pair, &poses);
            assert!(
                bound <= d.max(0.0) + 1e-9,
                "{:?}: bound {bound} > distance {d}",
                scene.pair_names(pair)
            );
        }
    }
}

/// Equal to 10 um: both are GJK, stopped at its tolerance (they differ by about 1 um).
#[test]
fn the_warm_started_distance_equals_parrys_distance() {
    let scene = scene_with(CellConfig::default());
    let mut poses = scene.poses();
    let mut axes = vec![parry3d_f64::math::Vector::X; scene.pairs.len()];
    let mut simplex = parry3d_f64::query::gjk::VoronoiSimplex::new();
    for k in 0..200 {
        let q = Joints::from_fn(|i, _| (k as f64 * 0.01 + i as f64).sin() * 1.2);
        scene.pose(&q, &mut poses);
        for (n, &pair) in scene.pairs.iter().enumerate() {
            let cold = scene.distance(pair, &poses);
            let warm = scene.distance_from(pair, &poses, &mut axes[n], &mut simplex);
            assert!(
                (cold - warm).abs() < 1e-5,
                "{:?} at {k}: {cold} vs {warm}",
                scene.pair_names(pair)
            );
        }
    }
}

#[test]
fn the_broad_phase_finds_exactly_the_pairs_under_the_margin() {
    let scene = scene_with(CellConfig::default());
    let mut poses = scene.poses();
    let margin = 0.08;
    let mut hits = 0;
    for k in 0..200 {
        let q = Joints::from_fn(|i, _| (k as f64 * 0.05 + 2.0 * i as f64).sin() * 1.4);
        scene.pose(&q, &mut poses);
        let mut found = Vec::new();
        scene.pairs_within(&mut poses, margin, |pair, _| found.push(pair));
        let brute: Vec<_> = scene
            .pairs
            .iter()
            .copied()
            .filter(|&p| scene.distance(p, &poses) < margin)
            .collect();
        assert_eq!(found, brute, "state {k}");
        hits += brute.len();
    }
    assert!(hits > 50, "the states bring some pairs close: {hits}");
}
