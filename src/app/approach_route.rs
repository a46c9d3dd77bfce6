//! The robot link's approach checked for collisions before anything moves, and routed clear of
//! the block: from where the robot's status says the arm is, first through a via position
//! above the job's first row (the first row's tool pose lifted `lift` along the block's outward
//! normal there, i.e. backed out along the tool's axis, which SPEC section 5 points into the
//! sphere), then straight down onto it; the direct joint move only if that route is not clear
//! (or its via position out of reach). Every robot cycle of a route is a state checked against
//! the scene of the job (`geometry`): every checked pair of bodies, and the burr's tip zone
//! against the block too, except within `lift` of the first row's tool point, where the burr
//! arrives at the edge it cuts. A route whose bodies come closer than the margin is not taken;
//! when none is clear, the approach is refused naming the state (its sample and time), the two
//! bodies and the overlap or clearance, and nothing is commanded.

use crate::geometry::{ClearanceTracker, Collision, PairClearance, Place, Scene, BLOCK, BURR_TIP};
use crate::kinematics::{
    forward, reach, Joints, ReachConfig, ReachStatus, RobotModel, Target, JOINTS,
};
use crate::link::{Approach, ApproachRequest, ApproachRouter, ApproachSummary, RoutedApproach};

/// The default lift of the via position above the first row, millimetres.
pub const DEFAULT_APPROACH_LIFT_MM: f64 = 50.0;

/// How the approach is checked: the job's scene, the clearance margin and the via's lift.
#[derive(Clone)]
pub struct ApproachCheck {
    /// The job's bodies and pairs (the plan check's scene).
    pub scene: Scene,
    /// Closer than this is a collision, metres.
    pub clearance_m: f64,
    /// The via position's lift above the first row, metres (and the radius round the first
    /// row's tool point within which the burr's tip zone may near the block).
    pub lift_m: f64,
    /// The block's sphere centre, metres (base frame): the outward normal at the first row.
    pub block_centre: [f64; 3],
}

impl std::fmt::Debug for ApproachCheck {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ApproachCheck")
            .field("bodies", &self.scene.bodies.len())
            .field("clearance_m", &self.clearance_m)
            .field("lift_m", &self.lift_m)
            .field("block_centre", &self.block_centre)
            .finish()
    }
}

/// What one route's check found.
#[derive(Clone, Debug)]
pub struct RouteCheck {
    /// The route in words.
    pub route: String,
    /// The approach.
    pub approach: Approach,
    /// Its via positions, controller degrees.
    pub vias: Vec<[f64; JOINTS]>,
    /// States checked.
    pub states: u64,
    /// The smallest clearance of every checked pair (`at.row` is the approach's sample).
    pub pairs: Vec<PairClearance>,
    /// The first collision, if any (`at.row` is the approach's sample).
    pub collision: Option<Collision>,
}

impl RouteCheck {
    /// The closest pair over the route.
    pub fn closest(&self) -> Option<&PairClearance> {
        self.pairs
            .iter()
            .filter(|p| p.min_clearance_m.is_finite())
            .min_by(|x, y| x.min_clearance_m.total_cmp(&y.min_clearance_m))
    }

    fn summary(&self, margin_m: f64) -> ApproachSummary {
        let closest = self.closest();
        ApproachSummary {
            route: self.route.clone(),
            via_deg: self.vias.clone(),
            checked_states: self.states,
            margin_mm: margin_m * 1e3,
            min_clearance_mm: closest.map(|p| p.min_clearance_m * 1e3),
            closest_pair: closest.map(|p| format!("{} / {}", p.a, p.b)),
            closest_at_s: closest.map(|p| p.at.time_s),
        }
    }

    fn collision_text(&self) -> Option<String> {
        let c = self.collision.as_ref()?;
        let what = if c.distance_m < 0.0 {
            format!("overlap by {:.1} mm", -c.distance_m * 1e3)
        } else {
            format!("clearance {:.1} mm", c.distance_m * 1e3)
        };
        Some(format!(
            "{}: sample {} of {} (t = {:.3} s): {} and {}: {what}",
            self.route,
            c.at.row,
            self.approach.cycles(),
            c.at.time_s,
            c.a,
            c.b
        ))
    }
}

/// The via position above the job's first row `to_deg`: its tool pose lifted `lift_m` along
/// the block's outward normal at the tool point, reached step by step from the first row (so on
/// its branch) and inside the joint limits; Err says why not.
pub fn via_position(
    model: &RobotModel,
    check: &ApproachCheck,
    to_deg: &[f64; JOINTS],
) -> Result<[f64; JOINTS], String> {
    let q0 = model.convention.from_controller_deg(to_deg);
    let pose = forward(model, &q0);
    let mut normal = pose.position;
    for (n, c) in normal.iter_mut().zip(check.block_centre) {
        *n -= c;
    }
    let normal = normal.normalize();
    let mut q = q0;
    const STEPS: usize = 10;
    for k in 1..=STEPS {
        let target = Target {
            position: pose.position + normal * (check.lift_m * k as f64 / STEPS as f64),
            rotation: pose.rotation,
        };
        let out = reach(model, &ReachConfig::default(), &target, &q);
        if out.status != ReachStatus::Converged {
            return Err(format!(
                "the via position {:.0} mm above the first row is out of reach ({})",
                check.lift_m * 1e3,
                out.status.as_str()
            ));
        }
        q = out.joints;
    }
    if let Some((joint, value)) = model.convention.first_outside_limits(&q) {
        return Err(format!(
            "the via position {:.0} mm above the first row puts J{} at {value:.1} deg, outside the controller's stroke",
            check.lift_m * 1e3,
            joint + 1
        ));
    }
    Ok(model.convention.to_controller_deg(&q))
}

/// Checks `approach` (cycle `dt` seconds) against `check`'s scene: every state, the burr's tip
/// zone against the block only where the tool point is farther than the lift from the goal's.
pub fn check_route(
    model: &RobotModel,
    check: &ApproachCheck,
    route: String,
    vias: Vec<[f64; JOINTS]>,
    approach: Approach,
    dt: f64,
) -> RouteCheck {
    let job = &check.scene;
    let away = job
        .with_pair_checked(BURR_TIP, BLOCK)
        .unwrap_or_else(|| job.clone());
    let mut near_goal = ClearanceTracker::new(job, check.clearance_m);
    let mut far = ClearanceTracker::new(&away, check.clearance_m);
    let goal = forward(
        model,
        &model.convention.from_controller_deg(&approach.goal()),
    )
    .position;
    let mut poses = job.poses();
    for n in 0..=approach.cycles() {
        let q = model.convention.from_controller_deg(&approach.at(n));
        let at = Place {
            row: n as usize,
            time_s: n as f64 * dt,
        };
        if (forward(model, &q).position - goal).norm() > check.lift_m {
            away.pose(&q, &mut poses);
            far.observe(&away, &poses, at);
        } else {
            job.pose(&q, &mut poses);
            near_goal.observe(job, &poses, at);
        }
    }
    // Each pair's smallest of the two (the far scene's pairs are the job's and the tip's).
    let mut pairs = far.pairs(&away);
    for p in near_goal.pairs(job) {
        match pairs.iter_mut().find(|x| x.a == p.a && x.b == p.b) {
            Some(x) if p.min_clearance_m < x.min_clearance_m => *x = p,
            Some(_) => {}
            None => pairs.push(p),
        }
    }
    let collision = far
        .collisions(&away)
        .into_iter()
        .chain(near_goal.collisions(job))
        .min_by(|x, y| x.at.time_s.total_cmp(&y.at.time_s));
    RouteCheck {
        route,
        approach,
        vias,
        states: far.states + near_goal.states,
        pairs,
        collision,
    }
}

/// The approach for `request`: through the via position when that route is clear, else the
/// direct move when that is, else Err naming each route's first collision.
pub fn route_approach(
    model: &RobotModel,
    check: &ApproachCheck,
    request: &ApproachRequest,
) -> Result<RoutedApproach, String> {
    let dt = request.cycle.as_secs_f64();
    let (from, to) = (request.from_deg, request.to_deg);
    let mut tried = Vec::new();
    let mut why_not = Vec::new();
    let at_goal = (0..JOINTS).all(|i| (from[i] - to[i]).abs() < 1e-9);
    if !at_goal {
        match via_position(model, check, &to) {
            Ok(via) => tried.push(check_route(
                model,
                check,
                format!(
                    "through the via position {:.0} mm above the first row (along the block's normal), then down onto it",
                    check.lift_m * 1e3
                ),
                vec![via],
                Approach::through(from, &[via], to, &request.limits, dt),
                dt,
            )),
            Err(e) => why_not.push(e),
        }
    }
    tried.push(check_route(
        model,
        check,
        if at_goal {
            "none: the arm is at the job's first position".into()
        } else {
            "direct joint move".into()
        },
        Vec::new(),
        Approach::direct(from, to, &request.limits, dt),
        dt,
    ));
    if let Some(clear) = tried.iter().find(|r| r.collision.is_none()) {
        return Ok(RoutedApproach {
            approach: clear.approach,
            summary: clear.summary(check.clearance_m),
        });
    }
    why_not.extend(tried.iter().filter_map(RouteCheck::collision_text));
    Err(format!(
        "the approach to the job's first position collides (closer than the {:.1} mm clearance margin): {}",
        check.clearance_m * 1e3,
        why_not.join("; ")
    ))
}

/// [`route_approach`] as the link's router.
pub fn approach_router(model: &RobotModel, check: &ApproachCheck) -> ApproachRouter {
    let (model, check) = (model.clone(), check.clone());
    Box::new(move |request| route_approach(&model, &check, request))
}

#[cfg(test)]
#[path = "approach_route_tests.rs"]
mod tests;

/// The job's motion as the robot will execute it (`motion`, one position per robot cycle of
/// `cycle_s`, rows `dt` apart) checked against the job's scene under the margin, as `deburr
/// plan` checks the rows: `Err` names the first collision (its row and time, the two bodies,
/// the overlap or clearance). Runs once, before anything moves.
pub fn check_job_motion(
    check: &ApproachCheck,
    motion: &[Joints],
    cycle_s: f64,
    dt: f64,
) -> Result<(), Collision> {
    let scene = &check.scene;
    let mut tracker = ClearanceTracker::new(scene, check.clearance_m);
    let mut poses = scene.poses();
    for (k, q) in motion.iter().enumerate() {
        scene.pose(q, &mut poses);
        let time_s = k as f64 * cycle_s;
        let row = (time_s / dt + 1e-9).floor() as usize;
        tracker.observe(scene, &poses, Place { row, time_s });
    }
    match tracker.collisions(scene).into_iter().next() {
        Some(c) => Err(c),
        None => Ok(()),
    }
}
