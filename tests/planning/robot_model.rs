//! The real M-16iB/20 model (deploy/robots/m16ib20.toml) against the ROS-Industrial URDF it was
//! derived from, written here independently as the URDF's own chain of transforms (origin xyz,
//! rpy = 0, then a rotation about the joint axis); its joint convention against fanuc_ucl's
//! FANUC joint format; its start guess against a multi-start solve of the first corner; and the
//! default path planned with it, inside every limit, through `deburr plan` and `deburr check`.

use crate::common;

use deburr::job::{BlockPath, JobSpec, Planner};
use deburr::kinematics::{forward, reach, Joints, ReachConfig, ReachStatus, RobotModel, JOINTS};
use nalgebra::{Matrix3, Matrix4, Rotation3, Unit, Vector3};
use std::f64::consts::PI;

const M16IB20: &str = include_str!("../../deploy/robots/m16ib20.toml");

fn m16ib20() -> RobotModel {
    RobotModel::from_toml_str(M16IB20, "deploy/robots/m16ib20.toml").expect("the model parses")
}

/// fanuc_m16ib_support/urdf/m16ib20_macro.xacro, joints 1-6: origin xyz, axis, lower, upper.
#[allow(clippy::approx_constant)] // the URDF's own rounded figures
const URDF: [([f64; 3], [f64; 3], f64, f64); JOINTS] = [
    ([0.0, 0.0, 0.245], [0.0, 0.0, 1.0], -2.9671, 2.9671),
    ([0.15, 0.18759, 0.28], [0.0, 1.0, 0.0], -1.5708, 2.7925),
    ([0.0, -0.18759, 0.77], [0.0, -1.0, 0.0], -2.9671, 5.0615),
    ([0.18425, 0.0, 0.1], [-1.0, 0.0, 0.0], -3.4907, 3.4907),
    ([0.55575, 0.0, 0.0], [0.0, -1.0, 0.0], -2.4435, 2.4435),
    ([0.1, 0.0, 0.0], [-1.0, 0.0, 0.0], -7.8540, 7.8540),
];

/// A homogeneous transform from a rotation and a translation.
fn transform(r: Matrix3<f64>, p: Vector3<f64>) -> Matrix4<f64> {
    let mut t = Matrix4::identity();
    t.fixed_view_mut::<3, 3>(0, 0).copy_from(&r);
    t.fixed_view_mut::<3, 1>(0, 3).copy_from(&p);
    t
}

/// The URDF's `link_6` frame at joint angles `q` (the URDF's own, J3 along the chain):
/// `T = prod_i Trans(xyz_i) * RPY(0) * Rot(axis_i, q_i)`.
fn urdf_link6(q: &[f64; JOINTS]) -> Matrix4<f64> {
    let mut t = Matrix4::identity();
    for (i, (xyz, axis, _, _)) in URDF.iter().enumerate() {
        let rot = Rotation3::from_axis_angle(&Unit::new_normalize(Vector3::from(*axis)), q[i]);
        t *= transform(Matrix3::identity(), Vector3::from(*xyz));
        t *= transform(*rot.matrix(), Vector3::zeros());
    }
    t
}

/// FANUC's faceplate frame on `link_6` (ROS-Industrial's newer `tool0`, rpy = [pi, -pi/2, 0]),
/// then the seed's tool (SPEC section 2) on it.
fn urdf_tool(q: &[f64; JOINTS]) -> Matrix4<f64> {
    let faceplate = Rotation3::from_euler_angles(PI, -PI / 2.0, 0.0);
    let b = (-25.2f64).to_radians();
    #[rustfmt::skip]
    let tool = Matrix4::new(
        b.cos(), 0.0, -b.sin(), -0.0785,
        0.0,     1.0,  0.0,      0.0,
        b.sin(), 0.0,  b.cos(),  0.154,
        0.0,     0.0,  0.0,      1.0,
    );
    urdf_link6(q) * transform(*faceplate.matrix(), Vector3::zeros()) * tool
}

/// The URDF's joint angles as a FANUC controller shows them (degrees, J3 from the ground),
/// written out here rather than taken from the library: `j3_fanuc = q3 - q2`.
fn fanuc_deg(q: &[f64; JOINTS]) -> [f64; JOINTS] {
    let mut d = q.map(f64::to_degrees);
    d[2] = (q[2] - q[1]).to_degrees();
    d
}

/// A small deterministic generator (xorshift64*), so the poses are the same on every run.
struct Rng(u64);

impl Rng {
    fn unit(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn between(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
}

#[test]
fn forward_kinematics_equals_the_urdf_chain_at_random_poses() {
    let model = m16ib20();
    let mut rng = Rng(0x5eed_1234_abcd_0001);
    for case in 0..500 {
        let q: [f64; JOINTS] = std::array::from_fn(|i| rng.between(URDF[i].2, URDF[i].3));
        let theta = model.convention.from_controller_deg(&fanuc_deg(&q));
        let pose = forward(&model, &theta);
        let want = urdf_tool(&q);
        let dp = (pose.position - want.fixed_view::<3, 1>(0, 3)).norm();
        let dr = (pose.rotation - want.fixed_view::<3, 3>(0, 0)).norm();
        assert!(
            dp < 1e-12 && dr < 1e-12,
            "case {case}: q {q:?}: position off by {dp:e} m, rotation by {dr:e}"
        );
    }
}

#[test]
fn the_zero_pose_is_the_urdfs_and_the_seed_table_is_not() {
    // At the URDF's zero pose the wrist centre is 0.74 m ahead of the elbow and 0.10 m above
    // it: x = 0.15 + 0.74, z = 0.525 + 0.77 + 0.10.
    let model = m16ib20();
    let zero = model.convention.from_controller_deg(&[0.0; JOINTS]);
    assert_eq!(zero.as_slice(), &[0.0, -PI / 2.0, 0.0, 0.0, 0.0, 0.0]);
    let flange = deburr::kinematics::frames(&model, &zero).joint_frames[JOINTS];
    let expect = Vector3::new(0.99, 0.0, 1.395);
    assert!((flange.position - expect).norm() < 1e-12, "{flange:?}");
    // The seed's table, with any per-joint sign and offset of joints 2 and 3 that keeps the
    // upper arm vertical, has its wrist centre 0.2 m lower (its elbow offset points down).
    let seed = RobotModel::m16ib();
    let mut best = f64::INFINITY;
    for t3 in [0.0, PI, -PI, PI / 2.0, -PI / 2.0] {
        let q = Joints::from([0.0, -PI / 2.0, t3, 0.0, 0.0, 0.0]);
        let wrist = deburr::kinematics::frames(&seed, &q).joint_frames[4].position;
        best = best.min((wrist - Vector3::new(0.89, 0.0, 1.395)).norm());
    }
    assert!(best > 0.19, "the seed's wrist centre came within {best} m");
}

#[test]
fn the_convention_goes_through_fanuc_ucls_joint_format() {
    use fanuc_ucl::joints::{JointFormat, JointTemplate};
    let model = m16ib20();
    let mut rng = Rng(7);
    for _ in 0..100 {
        let theta = Joints::from_fn(|i, _| rng.between(model.joints[i].min, model.joints[i].max));
        let deg = model.convention.to_controller_deg(&theta);
        // fanuc_ucl's AbsDeg is J3 along the chain: j3_abs = j3_fanuc + j2.
        let abs = JointFormat::AbsDeg.convert_from(JointFormat::FanucDeg, &JointTemplate::SIX, deg);
        let q = [
            theta[0],
            theta[1] + PI / 2.0,
            -theta[2],
            -theta[3],
            theta[4],
            -theta[5],
        ];
        for i in 0..JOINTS {
            assert!((abs[i] - q[i].to_degrees()).abs() < 1e-9, "joint {}", i + 1);
        }
        let back = model.convention.from_controller_deg(&deg);
        assert!((back - theta).norm() < 1e-12);
    }
}

#[test]
fn the_controllers_j3_stroke_is_checked_from_the_ground() {
    let model = m16ib20();
    // q2 = 150 deg, q3 (along the chain) = 150 deg - 175 deg = -25 deg: j3_fanuc = -175 deg,
    // outside -170..290 although each DH angle is inside its box.
    let deg = [0.0, 150.0, -175.0, 0.0, 0.0, 0.0];
    let theta = model.convention.from_controller_deg(&deg);
    for i in 0..JOINTS {
        assert!(theta[i] >= model.joints[i].min && theta[i] <= model.joints[i].max);
    }
    let v = model.limit_violation(&theta).expect("outside the stroke");
    assert_eq!(v.joint(), 2);
    assert!(v.to_string().contains("controller joint J3 = -175"), "{v}");
    let inside = model
        .convention
        .from_controller_deg(&[0.0, 150.0, -165.0, 0.0, 0.0, 0.0]);
    assert_eq!(model.limit_violation(&inside), None);
}

/// Every converged, in-limit solution of corner 1 from a grid of starts, with its smallest
/// margin to any limit (DH boxes and the controller's strokes), best first.
fn corner_one_solutions(model: &RobotModel) -> Vec<(f64, Joints)> {
    let target = BlockPath::default().target(0);
    let config = ReachConfig {
        max_iterations: 200,
        ..ReachConfig::default()
    };
    let mut rng = Rng(0x00c0_ffee);
    let mut found: Vec<(f64, Joints)> = Vec::new();
    for _ in 0..3000 {
        let start = Joints::from_fn(|i, _| {
            let j = &model.joints[i];
            rng.between(j.min.max(-PI), j.max.min(PI))
        });
        let out = reach(model, &config, &target, &start);
        if out.status != ReachStatus::Converged {
            continue;
        }
        let q = out.joints;
        if found.iter().any(|(_, f)| (f - q).norm() < 1e-2) {
            continue;
        }
        found.push((limit_margin(model, &q), q));
    }
    found.sort_by(|a, b| b.0.total_cmp(&a.0));
    found
}

/// The smallest distance of `q` to any of the model's limits, in radians.
fn limit_margin(model: &RobotModel, q: &Joints) -> f64 {
    let mut margin = f64::INFINITY;
    for i in 0..JOINTS {
        margin = margin
            .min(q[i] - model.joints[i].min)
            .min(model.joints[i].max - q[i]);
    }
    if let Some((min, max)) = model.convention.limits_deg {
        let deg = model.convention.to_controller_deg(q);
        for i in 0..JOINTS {
            margin = margin
                .min((deg[i] - min[i]).to_radians())
                .min((max[i] - deg[i]).to_radians());
        }
    }
    margin
}

/// The default job planned from `guess`: the smallest limit margin over all its rows, or None
/// when a row fails.
fn path_margin(model: &RobotModel, guess: Joints) -> Option<f64> {
    let job = JobSpec {
        initial_guess: guess,
        ..JobSpec::default()
    };
    let mut margin = f64::INFINITY;
    for row in Planner::new(model, job) {
        if !row.is_good() {
            return None;
        }
        margin = margin.min(limit_margin(model, &row.outcome.joints));
    }
    Some(margin)
}

#[test]
#[ignore = "exploration: prints the corner-1 branches and their margins over the whole path"]
fn print_corner_one_branches() {
    let model = m16ib20();
    for (margin, q) in corner_one_solutions(&model) {
        println!(
            "corner margin {margin:.4}  path margin {:?}  q {:?}",
            path_margin(&model, q),
            q.as_slice()
        );
    }
}

#[test]
fn the_search_not_the_start_guess_chooses_the_branch() {
    // The model's start guess lands on the branch that was chosen for the seed's placement
    // by hand (its plan took J5 within 7 deg of the wrist singularity); the search refuses it
    // and takes another.
    let model = m16ib20();
    let guess = model
        .start_guess
        .expect("the model file carries a start guess");
    let job = JobSpec {
        initial_guess: guess,
        ..JobSpec::default()
    };
    let chosen = deburr::job::search(&model, &job).unwrap();
    let target = BlockPath::default().target(0);
    let from_guess = reach(&model, &ReachConfig::default(), &target, &guess);
    assert_eq!(from_guess.status, ReachStatus::Converged);
    let ik = deburr::kinematics::ClosedForm::of(&model).unwrap();
    let guess_branch = ik.branch_of(&model, &from_guess.joints).unwrap();
    let refused = &chosen.candidates[guess_branch.index()];
    assert!(refused.failure.is_some(), "{refused}");
    assert_ne!(chosen.branch as usize, guess_branch.index());
    // Planned from it, every row keeps the margins the search promised.
    let margin = path_margin(&model, guess).unwrap();
    assert!(margin >= 0.1, "a row comes within {margin} rad of a limit");
    assert!(
        (margin - chosen.min_margin_rad).abs() < 0.05,
        "{margin} vs {chosen:?}"
    );
}

#[test]
fn the_default_path_planned_with_it_stays_inside_every_limit() {
    let model = m16ib20();
    let job = JobSpec {
        initial_guess: model.start_guess.unwrap(),
        ..JobSpec::default()
    };
    let mut rows = 0;
    let mut margin = f64::INFINITY;
    let planner = Planner::new(&model, job);
    // The feed timing's rows (the default's): 66.6 mm/s, a little over 4 s an edge.
    let expected = planner.job().path.rows();
    assert!((1600..2000).contains(&expected), "{expected} rows");
    for row in planner {
        assert!(row.is_good(), "row {}: {:?}", row.row, row.outcome.status);
        assert_eq!(model.limit_violation(&row.outcome.joints), None);
        margin = margin.min(limit_margin(&model, &row.outcome.joints));
        rows += 1;
    }
    assert_eq!(rows, expected);
    assert!(margin > 0.1, "a row comes within {margin} rad of a limit");
}

/// `deburr plan` and `deburr check` with the model file, at 60 ms per row: at the default 40 ms
/// this arm's J4 runs at 0.59 of its speed limit along the path (its wrist works harder than the
/// seed model's), and no ramp of the smooth timing keeps its jerk within the model's (assumed)
/// limit in the cruise (2.05 x at a 4 ms servo cycle), so `plan` exits 1; 1.5 x slower the plan
/// is within every limit (jerk 0.61).
#[test]
fn deburr_plan_and_check_pass_with_the_model_file() {
    let dir = tempfile::tempdir().unwrap();
    let robot = concat!(env!("CARGO_MANIFEST_DIR"), "/deploy/robots/m16ib20.toml");
    let trj = dir.path().join("m16ib20.trj");
    let plan = common::deburr()
        .args(["plan", "--robot", robot, "--dt", "0.06", "--out"])
        .arg(&trj)
        .output()
        .unwrap();
    assert!(
        plan.status.success(),
        "{}",
        String::from_utf8_lossy(&plan.stderr)
    );
    let check = common::deburr()
        .args(["check", "--robot", robot])
        .arg(&trj)
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&check.stdout);
    assert!(
        check.status.success(),
        "{out}{}",
        String::from_utf8_lossy(&check.stderr)
    );
    assert!(out.contains("verdict                 ok"), "{out}");
    assert!(out.contains("M-16iB/20"), "{out}");
}

#[test]
fn deburr_check_refuses_a_row_outside_the_controllers_j3_stroke() {
    let model = m16ib20();
    let dir = tempfile::tempdir().unwrap();
    let trj = dir.path().join("stroke.trj");
    // Two rows inside every DH box; the second has j3_fanuc = -175 deg.
    let rows = [
        model
            .convention
            .from_controller_deg(&[0.0, 150.0, -160.0, 0.0, 0.0, 0.0]),
        model
            .convention
            .from_controller_deg(&[0.0, 150.0, -175.0, 0.0, 0.0, 0.0]),
    ];
    deburr::trj::write_file(&trj, 0.04, &rows).unwrap();
    let robot = concat!(env!("CARGO_MANIFEST_DIR"), "/deploy/robots/m16ib20.toml");
    let check = common::deburr()
        .args(["check", "--robot", robot])
        .arg(&trj)
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&check.stdout);
    assert!(!check.status.success(), "{out}");
    assert!(out.contains("LIMIT VIOLATION"), "{out}");
    assert!(out.contains("first at line 3"), "{out}");
}

/// The block centres issue 22 asks the real arm to work at with the free spin: the seed's, and
/// others a cell would use beside, in front of and behind the robot, below and above the base.
const FREE_SPIN_PLACEMENTS: [&str; 8] = [
    "0,1.0,0.3",
    "0,1.0,0.0",
    "0,1.2,0.0",
    "0,1.3,-0.3",
    "1.25,0,0.25",
    "0,-1.25,0.5",
    "0.9,0,0.5",
    "-0.625,0,0.25",
];

/// Plans with the real arm at `centre` in `task` (2 turns: every turn repeats the first) and
/// returns the plan's exit, its report and the rows written.
fn plan_at(
    dir: &std::path::Path,
    centre: &str,
    task: &str,
) -> (std::process::Output, std::path::PathBuf) {
    let robot = concat!(env!("CARGO_MANIFEST_DIR"), "/deploy/robots/m16ib20.toml");
    let trj = dir.join(format!("{task}_{centre}.trj"));
    let out = common::deburr()
        .args(["plan", "--robot", robot, "--task", task, "--turns", "2"])
        .arg(format!("--block-centre={centre}"))
        .arg("--out")
        .arg(&trj)
        .arg("--report")
        .arg(trj.with_extension("json"))
        .output()
        .unwrap();
    (out, trj)
}

#[test]
fn the_free_spin_plans_and_passes_check_wherever_a_cell_would_put_the_block() {
    let dir = tempfile::tempdir().unwrap();
    let robot = concat!(env!("CARGO_MANIFEST_DIR"), "/deploy/robots/m16ib20.toml");
    let model = m16ib20();
    for centre in FREE_SPIN_PLACEMENTS {
        let (plan, trj) = plan_at(dir.path(), centre, "free-spin");
        assert!(plan.status.success(), "{centre}: {}", common::text(&plan));
        let report = common::json(&trj.with_extension("json"));
        let t = &report["trajectory"];
        assert!(
            t["max_position_error_m"].as_f64().unwrap() <= 1e-4,
            "{centre}"
        );
        assert!(
            t["max_orientation_error_rad"].as_f64().unwrap() <= 1e-3,
            "{centre}"
        );
        assert!(
            t["min_wrist_clearance_deg"].as_f64().unwrap() >= 15.0,
            "{centre}: {t}"
        );
        for set in std::iter::once(&report["ratios"]).chain(report["servo"].as_array().unwrap()) {
            for key in ["max_speed_ratio", "max_accel_ratio", "max_jerk_ratio"] {
                assert!(set[key].as_f64().unwrap() <= 1.0, "{centre}: {key} {set}");
            }
        }
        let rows = deburr::trj::read_file(&trj, None).unwrap().rows;
        // Two turns of the feed timing's edges, as the report gives them.
        let edges = report["timing"]["edge_rows"]
            .as_array()
            .expect("feed timing");
        let turn: u64 = edges.iter().map(|e| e.as_u64().unwrap()).sum();
        assert!((400..500).contains(&turn), "{centre}: {turn} rows a turn");
        assert_eq!(rows.len() as u64, 2 * turn, "{centre}");
        for q in &rows {
            // The joint limits and the controller's stroke.
            let margin = limit_margin(&model, q);
            assert!(
                margin >= 0.1,
                "{centre}: a joint {margin} rad from its limit"
            );
        }
        let check = common::deburr()
            .args(["check", "--robot", robot, "--task", "free-spin"])
            .arg(format!("--block-centre={centre}"))
            .arg(&trj)
            .output()
            .unwrap();
        assert!(check.status.success(), "{centre}: {}", common::text(&check));
    }
}

#[test]
fn the_full_task_chooses_its_branch_and_a_placement_no_branch_can_do_is_refused_naming_each() {
    let dir = tempfile::tempdir().unwrap();
    // At the seed's placement the start guess's branch passes J5 within 7 deg of the wrist
    // singularity; the search takes another that keeps 15 deg.
    let (plan, trj) = plan_at(dir.path(), "0,1.0,0.3", "full");
    assert!(plan.status.success(), "{}", common::text(&plan));
    let report = common::json(&trj.with_extension("json"));
    assert!(
        report["trajectory"]["min_wrist_clearance_deg"]
            .as_f64()
            .unwrap()
            >= 15.0
    );
    let chosen = report["configuration"]["branch"].as_u64().unwrap();
    let candidates = report["configuration"]["candidates"].as_array().unwrap();
    assert_eq!(candidates.len(), 8);
    assert!(candidates[chosen as usize]["failure"].is_null());
    // In front of the robot below its shoulder every branch fails somewhere, and says where.
    let (refused, trj) = plan_at(dir.path(), "1.0,0,0", "full");
    assert_eq!(refused.status.code(), Some(1), "{}", common::text(&refused));
    let text = common::text(&refused);
    assert!(
        text.contains("no IK branch can do this job at block centre [1.0, 0.0, 0.0]"),
        "{text}"
    );
    // Each candidate named once, those failing alike together ("branches 2, 3: row ...").
    let mut named: Vec<u32> = text
        .split("; ")
        .filter_map(|group| {
            let group = group.split("can do this job at block centre").last()?;
            let start = group.find("branch")?;
            let (names, why) = group[start..].split_once(": ")?;
            assert!(why.starts_with("row "), "{why}");
            Some(
                names
                    .trim_start_matches("branches")
                    .trim_start_matches("branch")
                    .to_string(),
            )
        })
        .flat_map(|names| {
            names
                .split(',')
                .map(|n| n.trim().parse::<u32>().unwrap())
                .collect::<Vec<_>>()
        })
        .collect();
    named.sort();
    assert_eq!(named, (0..8).collect::<Vec<u32>>(), "{text}");
    assert!(!trj.exists(), "a refused placement wrote a plan");
}
