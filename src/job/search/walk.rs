//! The search's graph: one branch's candidates layer by layer (a spin and the joints, each lifted
//! by whole turns into its range), their hard checks and penalties, and the cheapest closed walk
//! through the layers.

use super::{
    Refusal, MAX_SPIN_STEP, MIN_MARGIN_RAD, MIN_WRIST_DEG, PENALTY_WEIGHT, SOFT_MARGIN_RAD,
    SOFT_WRIST_DEG,
};
use crate::kinematics::{wrist_clearance_rad, Joints, RobotModel, JOINTS};
use std::f64::consts::PI;

/// One candidate of a layer: a spin, the joints (each lifted by whole turns into its range:
/// one pose may have several such candidates), and its penalty.
#[derive(Clone, Copy)]
pub(super) struct Node {
    pub(super) spin: usize,
    pub(super) q: Joints,
    pub(super) penalty: f64,
}

/// The smallest margin of `q` to the joint limits and the controller's stroke, radians, with the
/// joint.
pub(super) fn margin_of(model: &RobotModel, q: &Joints) -> (f64, usize) {
    let (stroke, dh) = (stroke_margin(model, q), dh_margin(model, q));
    if stroke.0 < dh.0 {
        stroke
    } else {
        dh
    }
}

/// The smallest margin of `q` to the DH joint limits, radians, with the joint.
pub(super) fn dh_margin(model: &RobotModel, q: &Joints) -> (f64, usize) {
    (0..JOINTS)
        .map(|i| {
            let j = &model.joints[i];
            ((q[i] - j.min).min(j.max - q[i]), i)
        })
        .fold((f64::INFINITY, 0), |a, b| if b.0 < a.0 { b } else { a })
}

/// The smallest margin of `q` to the controller's stroke limits, radians, with the joint.
pub(super) fn stroke_margin(model: &RobotModel, q: &Joints) -> (f64, usize) {
    let Some((min, max)) = model.convention.limits_deg.as_ref() else {
        return (f64::INFINITY, 0);
    };
    let deg = model.convention.to_controller_deg(q);
    (0..JOINTS)
        .map(|i| ((deg[i] - min[i]).min(max[i] - deg[i]).to_radians(), i))
        .fold((f64::INFINITY, 0), |a, b| if b.0 < a.0 { b } else { a })
}

/// The hard checks and the penalty of one lifted candidate.
pub(super) fn judge(model: &RobotModel, q: &Joints) -> Result<f64, Refusal> {
    let (margin, joint) = margin_of(model, q);
    let wrist = wrist_clearance_rad(q).to_degrees();
    if margin < MIN_MARGIN_RAD {
        return Err(Refusal::NearLimit {
            joint,
            margin_rad: margin,
        });
    }
    if wrist < MIN_WRIST_DEG {
        return Err(Refusal::NearSingularity { wrist_deg: wrist });
    }
    let soft_margin = (SOFT_MARGIN_RAD - margin).max(0.0) / SOFT_MARGIN_RAD;
    let soft_wrist = (SOFT_WRIST_DEG - wrist).max(0.0) / SOFT_WRIST_DEG;
    Ok(PENALTY_WEIGHT * (soft_margin * soft_margin + soft_wrist * soft_wrist))
}

/// Every lift of `q` (each joint by whole turns) that lies within the joint limits and within
/// [-2 pi, 2 pi], where the reach keeps every angle.
pub(super) fn lifts(model: &RobotModel, q: &Joints, mut each: impl FnMut(Joints)) {
    let mut options = [[0.0f64; 5]; JOINTS];
    let mut counts = [0usize; JOINTS];
    for i in 0..JOINTS {
        let j = &model.joints[i];
        for k in -2..=2 {
            let v = q[i] + k as f64 * 2.0 * PI;
            if v >= j.min && v <= j.max && v.abs() <= 2.0 * PI {
                options[i][counts[i]] = v;
                counts[i] += 1;
            }
        }
        if counts[i] == 0 {
            return;
        }
    }
    let mut index = [0usize; JOINTS];
    loop {
        each(Joints::from_fn(|i, _| options[i][index[i]]));
        let mut i = 0;
        while i < JOINTS {
            index[i] += 1;
            if index[i] < counts[i] {
                break;
            }
            index[i] = 0;
            i += 1;
        }
        if i == JOINTS {
            return;
        }
    }
}

/// Weights of each joint's step in the cost, all alike: weighting the wrist's J4 and J6 2 and 3
/// times was tried, and the spin it chose at [0, 1.3, -0.3] asked J4 1.28 x its jerk limit.
const WRIST_DAMPING: [f64; JOINTS] = [1.0; JOINTS];

/// The steps of one layer (or fine check point) to the next: what a joint's step is measured
/// against in the cost (its share of the speed at the job's pace), and the step refused.
#[derive(Clone, Copy)]
pub(super) struct StepBounds {
    /// Radians a step, per joint, that cost 1.
    pub(super) cost: Joints,
    /// Radians a step, per joint, above which a step is refused.
    pub(super) hard: Joints,
}

impl StepBounds {
    /// The same bounds for steps `factor` as long.
    pub(super) fn scaled(&self, factor: f64) -> StepBounds {
        StepBounds {
            cost: self.cost * factor,
            hard: self.hard * factor,
        }
    }
}

/// The cost of a step from `a` to `b` (speed ratio squared, summed over the joints), or the
/// joint that would be too fast. Lifted joints are compared as they are: a step across a lift
/// is a full turn, never taken.
pub(super) fn step_cost(a: &Joints, b: &Joints, bounds: &StepBounds) -> Result<f64, Refusal> {
    let mut cost = 0.0;
    for i in 0..JOINTS {
        let step = (b[i] - a[i]).abs();
        let r = step / bounds.cost[i];
        let weighted = r * WRIST_DAMPING[i];
        if step > bounds.hard[i] {
            return Err(Refusal::TooFast { joint: i, ratio: r });
        }
        cost += weighted * weighted;
    }
    Ok(cost)
}

/// One branch's candidates, layer by layer; with the first refusal seen in each layer.
pub(super) struct Layers {
    pub(super) nodes: Vec<Vec<Node>>,
    pub(super) refusals: Vec<Option<Refusal>>,
    /// Spin samples a layer (the spin is circular: the last sample is next to the first).
    pub(super) spins: usize,
}

impl Layers {
    /// Whether a step between spin samples `a` and `b` is within [`MAX_SPIN_STEP`].
    fn near(&self, a: usize, b: usize) -> bool {
        let d = a.abs_diff(b);
        d.min(self.spins - d) <= MAX_SPIN_STEP
    }
}

/// The cheapest closed walk through `layers` (from a node of layer 0 back to that node), steps
/// within [`MAX_SPIN_STEP`] spins and the speed bound, starting from `only` if given: (cost, the
/// node index per layer), or the layer where every walk dies and why. `start_cost` adds to the
/// cost of each start node (the tie-break towards the job's guess).
pub(super) fn walk(
    layers: &Layers,
    only: Option<usize>,
    bound: &StepBounds,
    start_cost: impl Fn(&Node) -> f64,
) -> Result<(f64, Vec<usize>), (usize, Refusal)> {
    let count = layers.nodes.len();
    let first = &layers.nodes[0];
    let mut cost: Vec<f64> = first
        .iter()
        .enumerate()
        .map(|(i, n)| {
            if only.is_some_and(|o| o != i) {
                f64::INFINITY
            } else {
                n.penalty + start_cost(n)
            }
        })
        .collect();
    let mut origin: Vec<usize> = (0..first.len()).collect();
    if cost.iter().all(|c| c.is_infinite()) {
        return Err((0, layers.refusals[0].unwrap_or(Refusal::OutOfReach)));
    }
    let mut back: Vec<Vec<u32>> = Vec::with_capacity(count);
    back.push(Vec::new());
    for l in 1..count {
        let (prev, here) = (&layers.nodes[l - 1], &layers.nodes[l]);
        let mut next = vec![f64::INFINITY; here.len()];
        let mut next_origin = vec![usize::MAX; here.len()];
        let mut from = vec![u32::MAX; here.len()];
        let mut refusal = layers.refusals[l];
        for (k, n) in here.iter().enumerate() {
            for (j, p) in prev.iter().enumerate() {
                if cost[j].is_infinite() || !layers.near(p.spin, n.spin) {
                    continue;
                }
                match step_cost(&p.q, &n.q, bound) {
                    Ok(step) => {
                        let total = cost[j] + step + n.penalty;
                        if total < next[k] {
                            next[k] = total;
                            next_origin[k] = origin[j];
                            from[k] = j as u32;
                        }
                    }
                    Err(r) => {
                        // A step across a lift is no refusal of the candidate.
                        if (n.q - p.q).amax() < PI {
                            refusal.get_or_insert(r);
                        }
                    }
                }
            }
        }
        cost = next;
        origin = next_origin;
        back.push(from);
        if cost.iter().all(|c| c.is_infinite()) {
            return Err((l, refusal.unwrap_or(Refusal::OutOfReach)));
        }
    }
    // Close the turn: the last layer back to its walk's own start.
    let last = &layers.nodes[count - 1];
    let mut best = (f64::INFINITY, usize::MAX);
    let mut refusal = None;
    for (k, n) in last.iter().enumerate() {
        let o = origin[k];
        if cost[k].is_infinite() || !layers.near(first[o].spin, n.spin) {
            continue;
        }
        match step_cost(&n.q, &first[o].q, bound) {
            Ok(step) if cost[k] + step < best.0 => best = (cost[k] + step, k),
            Ok(_) => {}
            Err(r) => {
                refusal.get_or_insert(r);
            }
        }
    }
    if best.1 == usize::MAX {
        return Err((count - 1, refusal.unwrap_or(Refusal::OutOfReach)));
    }
    let mut path = vec![0usize; count];
    path[count - 1] = best.1;
    for l in (1..count).rev() {
        path[l - 1] = back[l][path[l]] as usize;
    }
    Ok((best.0, path))
}
