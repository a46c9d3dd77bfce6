//! The peer solvers' models are the same arm as deburr's, and on the path's poses every solver
//! lands where deburr's forward kinematics says the target is.

use deburr::kinematics::{forward, Joints, RobotModel};
use deburr_bench::peers::{IkGeoPeer, KPeer};
use deburr_bench::{answers, PathCase};

/// Deterministic in-limit configurations (a small LCG, so the test needs no extra crate).
fn configurations(model: &RobotModel, count: usize) -> Vec<Joints> {
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut next = move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..count)
        .map(|_| {
            Joints::from_fn(|i, _| {
                let j = &model.joints[i];
                j.min + (j.max - j.min) * next()
            })
        })
        .collect()
}

#[test]
fn peer_models_have_deburrs_forward_kinematics() {
    let model = RobotModel::m16ib();
    let k = KPeer::new(&model, &Default::default());
    let geo =
        IkGeoPeer::new(&model).expect("the M-16iB has a spherical wrist and parallel axes 2, 3");
    for q in configurations(&model, 200) {
        let ours = forward(&model, &q);
        for (name, (r, p)) in [("k", k.forward(&q)), ("ik-geo", geo.forward(&q))] {
            assert!(
                (p - ours.position).norm() < 1e-12,
                "{name} position at {q:?}: {p:?} vs {:?}",
                ours.position
            );
            assert!(
                (r - ours.rotation).norm() < 1e-12,
                "{name} rotation at {q:?}"
            );
        }
    }
}

#[test]
fn every_solver_lands_on_the_path_poses() {
    let case = PathCase::new(100).expect("the default path plans");
    for a in answers(&case).expect("peers build") {
        let mut worst = (0.0f64, 0.0f64, 0.0f64);
        for (row, q) in a.joints.iter().enumerate() {
            let q = q
                .as_ref()
                .unwrap_or_else(|e| panic!("{} row {row}: {e}", a.solver));
            let (ep, eo) = case.pose_error(row, q);
            let dq = (q - case.joints[row]).amax();
            worst = (worst.0.max(ep), worst.1.max(eo), worst.2.max(dq));
        }
        let (ep, eo, dq) = worst;
        // The seed profile stops when EITHER tolerance holds, so only its looser bound is checked.
        let both = a.solver != "deburr seed profile";
        assert!(
            (ep <= 1e-4 && eo <= 1e-3) || (!both && (ep <= 1e-4 || eo <= 1e-3)),
            "{}: worst position error {ep} m, orientation error {eo} rad",
            a.solver
        );
        // Same branch as deburr's: within a few tolerances of its joints, not a flipped wrist.
        assert!(
            dq < 0.01,
            "{}: joints differ from deburr's by {dq} rad",
            a.solver
        );
    }
}

#[test]
fn a_model_without_a_spherical_wrist_is_refused_with_the_reason() {
    let mut model = RobotModel::m16ib();
    model.joints[4].a = 0.05;
    let err = IkGeoPeer::new(&model)
        .err()
        .expect("an offset wrist is refused");
    assert!(err.contains("not a spherical wrist"), "{err}");
}
