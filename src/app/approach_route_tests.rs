//! The approach's route and its collision check on the real models' scenes: from the robot's
//! home the M-16iB/20 goes through the via position with every pair clear of the margin;
//! both models a few degrees off the first row are routed clear; an obstacle on the way is
//! refused naming each route's sample, the bodies and the clearance.

use super::*;
use crate::geometry::{default_floor_z, BlockSolid, CellConfig, Obstacle, ObstacleShape};
use crate::job::{JobSpec, Planner};
use crate::link::AxisLimits;
use std::time::Duration;

const CYCLE: Duration = Duration::from_millis(8);

/// The model's default job's first row (controller degrees) and an approach check of its cell.
fn setup(model: &RobotModel, obstacles: Vec<Obstacle>) -> ([f64; JOINTS], ApproachCheck) {
    let mut job = JobSpec::default();
    if let Some(g) = model.start_guess {
        job.initial_guess = g;
    }
    job.path = job.path_for(model);
    let first = Planner::new(model, job).next().unwrap().outcome.joints;
    let p = job.path;
    let block = BlockSolid {
        centre: p.centre,
        radius: p.radius,
        half_width: p.half_width,
        bottom_z: default_floor_z(p.centre, p.radius, p.half_width),
    };
    let cell = CellConfig {
        floor_z_m: None,
        obstacles,
    };
    let scene = Scene::build(model, None, &block, &cell).unwrap();
    let check = ApproachCheck {
        scene,
        clearance_m: 0.005,
        lift_m: DEFAULT_APPROACH_LIFT_MM * 1e-3,
        block_centre: p.centre,
    };
    (model.convention.to_controller_deg(&first), check)
}

fn request(model: &RobotModel, from_deg: [f64; JOINTS], to_deg: [f64; JOINTS]) -> ApproachRequest {
    ApproachRequest {
        from_deg,
        to_deg,
        limits: AxisLimits::of_model(model).scaled(0.1),
        cycle: CYCLE,
    }
}

/// A sphere obstacle round the tool point halfway along the move from `a` to `b` (degrees).
fn sphere_midway(model: &RobotModel, name: &str, a: [f64; JOINTS], b: [f64; JOINTS]) -> Obstacle {
    let mid: [f64; JOINTS] = std::array::from_fn(|i| (a[i] + b[i]) / 2.0);
    let p = forward(model, &model.convention.from_controller_deg(&mid)).position;
    Obstacle {
        name: name.into(),
        shape: ObstacleShape::Sphere { radius_m: 0.04 },
        centre_m: [p.x, p.y, p.z],
        rpy_deg: [0.0; 3],
    }
}

#[test]
fn the_m16ib20_from_home_goes_through_the_via_position_clear_of_the_margin() {
    let model = RobotModel::m16ib20();
    let (to, check) = setup(&model, Vec::new());
    let home = [0.0; JOINTS];
    let r = route_approach(&model, &check, &request(&model, home, to)).unwrap();
    assert_eq!(r.approach.moves().len(), 2, "{:?}", r.summary);
    assert_eq!((r.approach.start(), r.approach.goal()), (home, to));
    let via = r.summary.via_deg[0];
    assert_eq!(r.approach.at(r.approach.moves()[0].cycles()), via);
    // The via's tool point: 50 mm from the first row's, along the block's normal there.
    let at = |d: &[f64; JOINTS]| forward(&model, &model.convention.from_controller_deg(d));
    let (v, g) = (at(&via), at(&to));
    assert!(((v.position - g.position).norm() - 0.05).abs() < 1e-3);
    let from_centre = |p: &crate::kinematics::Pose| {
        let c = check.block_centre;
        ((p.position.x - c[0]).powi(2)
            + (p.position.y - c[1]).powi(2)
            + (p.position.z - c[2]).powi(2))
        .sqrt()
    };
    assert!((from_centre(&v) - from_centre(&g) - 0.05).abs() < 1e-3);
    assert!((v.rotation - g.rotation).abs().max() < 1e-3);
    let s = &r.summary;
    assert!(s.route.contains("via"), "{s:?}");
    assert!(s.min_clearance_mm.unwrap() >= 5.0, "{s:?}");
    assert_eq!(s.checked_states, r.approach.cycles() + 1);
}

#[test]
fn both_models_from_a_few_degrees_off_the_first_row_are_routed_clear() {
    for model in [RobotModel::m16ib(), RobotModel::m16ib20()] {
        let (to, check) = setup(&model, Vec::new());
        for offset in [
            [2.0, -1.5, 1.0, 3.0, -2.0, 4.0],
            [0.5, -0.5, 0.5, 0.5, -0.5, 0.5],
        ] {
            let from = std::array::from_fn(|i| to[i] + offset[i]);
            let r = route_approach(&model, &check, &request(&model, from, to));
            let r = r.unwrap_or_else(|e| panic!("{}: {e}", model.name));
            assert!(
                r.summary.min_clearance_mm.unwrap() >= 5.0,
                "{:?}",
                r.summary
            );
        }
        // At the first row already: nothing to approach.
        let r = route_approach(&model, &check, &request(&model, to, to)).unwrap();
        assert_eq!(r.approach.cycles(), 0);
    }
}

#[test]
fn an_obstacle_on_both_routes_is_refused_naming_the_sample_the_bodies_and_the_clearance() {
    let model = RobotModel::m16ib20();
    let (to, check) = setup(&model, Vec::new());
    let home = [0.0; JOINTS];
    let via = via_position(&model, &check, &to).unwrap();
    let (_, blocked) = setup(&model, vec![sphere_midway(&model, "beam", home, via)]);
    let err = route_approach(&model, &blocked, &request(&model, home, to)).unwrap_err();
    for part in [
        "collides",
        "through the via position",
        "direct joint move",
        "sample ",
        "(t = ",
        "and obstacle \"beam\"",
    ] {
        assert!(err.contains(part), "{part}: {err}");
    }
    assert!(
        err.contains("overlap by") || err.contains("clearance "),
        "{err}"
    );
}
