//! The choice of IK branch and tool spin over the whole job, as ROS-Industrial's Descartes makes
//! it: the turn sampled in layers along its arc, each layer's candidates (every closed-form
//! branch; with a free spin also the spin about the tool axis every [`SPIN_STEP_DEG`]), and the
//! cheapest closed walk through the layers, where a step costs the joint motion as a share of
//! each joint's speed, a candidate near a joint limit or the wrist singularity costs more, and
//! the limits, the singularity, the speed at the job's pace and a branch switch are forbidden.
//! The walk found is smoothed into the path's [`SpinProfile`] and checked again, finely, before
//! the planner's reach follows it row by row. Every turn repeats it, so 40 turns cost one.

mod walk;

use super::path::{BlockPath, SpinProfile, SPIN_KNOTS_PER_EDGE};
use super::planner::{JobSpec, Profile};
use crate::kinematics::{
    reach, wrap_pi, wrist_clearance_rad, Branch, ClosedForm, Joints, ReachConfig, ReachStatus,
    RobotModel, TaskMode, JOINTS,
};
use serde::Serialize;
use std::f64::consts::PI;
use std::sync::Mutex;
use walk::{judge, lifts, margin_of, step_cost, walk, Layers, Node};

/// Layers of the search per edge (one per spin knot).
pub const LAYERS_PER_EDGE: usize = SPIN_KNOTS_PER_EDGE;
/// The spin candidates' spacing, degrees.
pub const SPIN_STEP_DEG: f64 = 5.0;
/// Spin candidates per layer, over [-180, 180) degrees.
const SPINS: usize = (360.0 / SPIN_STEP_DEG) as usize;
/// Most spin samples a step from one layer to the next may change.
const MAX_SPIN_STEP: usize = 2;
/// Nearest a plan may come to a joint limit or the controller's stroke, radians.
pub const MIN_MARGIN_RAD: f64 = 0.1;
/// Margin below which a candidate costs more.
const SOFT_MARGIN_RAD: f64 = 0.3;
/// Nearest joint 5 may come to the wrist singularity, degrees.
pub const MIN_WRIST_DEG: f64 = 15.0;
/// Wrist clearance below which a candidate costs more.
const SOFT_WRIST_DEG: f64 = 30.0;
/// The share of a joint's speed a step may ask at the job's mean pace (the ramps of the timing
/// law run faster than the mean; the stops and the override need the rest).
const SPEED_SHARE: f64 = 0.5;
/// Weight of the penalties against the motion cost (speed ratio squared a layer).
const PENALTY_WEIGHT: f64 = 10.0;
/// Points per edge of the final check of the smoothed track.
const CHECK_POINTS_PER_EDGE: usize = 128;

/// Why a candidate (a branch, with its spins) cannot do the job.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "reason", rename_all = "kebab-case")]
pub enum Refusal {
    /// No solution of the pose in this branch: out of the arm's reach.
    OutOfReach,
    /// A joint (0-based) within [`MIN_MARGIN_RAD`] of its limit or stroke (margin in radians,
    /// negative: outside).
    NearLimit {
        /// 0-based joint.
        joint: usize,
        /// Smallest distance to the limit, radians.
        margin_rad: f64,
    },
    /// Joint 5 within [`MIN_WRIST_DEG`] of the wrist singularity.
    NearSingularity {
        /// Joint 5's distance from 0, degrees.
        wrist_deg: f64,
    },
    /// A joint (0-based) would have to move faster than its share of its speed.
    TooFast {
        /// 0-based joint.
        joint: usize,
        /// The step over the allowed step.
        ratio: f64,
    },
    /// A joint sweeps more than its range over the turn.
    SweepsTooFar {
        /// 0-based joint.
        joint: usize,
        /// The sweep, radians.
        sweep_rad: f64,
    },
}

impl std::fmt::Display for Refusal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            Refusal::OutOfReach => write!(f, "the pose is out of reach"),
            Refusal::NearLimit { joint, margin_rad } => write!(
                f,
                "J{} {margin_rad:.3} rad from its limit (at least {MIN_MARGIN_RAD} needed)",
                joint + 1
            ),
            Refusal::NearSingularity { wrist_deg } => write!(
                f,
                "J5 {wrist_deg:.1} deg from the wrist singularity (at least {MIN_WRIST_DEG} needed)"
            ),
            Refusal::TooFast { joint, ratio } => write!(
                f,
                "J{} would move {ratio:.2} x the {SPEED_SHARE} of its speed the plan may use",
                joint + 1
            ),
            Refusal::SweepsTooFar { joint, sweep_rad } => write!(
                f,
                "J{} sweeps {:.0} deg over the turn, more than its range less the margins",
                joint + 1,
                sweep_rad.to_degrees()
            ),
        }
    }
}

/// Where on the turn a candidate fails, and why.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Failure {
    /// Edge 0..4.
    pub edge: u32,
    /// Fraction of the edge's arc.
    pub fraction: f64,
    /// The job's row nearest that place (first turn).
    pub row: u64,
    /// Why.
    #[serde(flatten)]
    pub refusal: Refusal,
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "row {} (edge {}, {:.0} % along): {}",
            self.row,
            self.edge,
            self.fraction * 100.0,
            self.refusal
        )
    }
}

/// What the search found of one candidate branch.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Candidate {
    /// The branch's index (bit 2 shoulder back, bit 1 elbow down, bit 0 wrist flipped).
    pub branch: u8,
    /// The branch in words.
    #[serde(skip)]
    pub branch_kind: Branch,
    /// Its cost (lower is better), if it can do the job.
    pub cost: Option<f64>,
    /// Its smallest margin to a limit or stroke, radians, if it can do the job.
    pub min_margin_rad: Option<f64>,
    /// Its joint 5 nearest the wrist singularity, degrees, if it can do the job.
    pub min_wrist_deg: Option<f64>,
    /// Where and why it cannot, if it cannot.
    pub failure: Option<Failure>,
}

impl std::fmt::Display for Candidate {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "branch {} ({})", self.branch, self.branch_kind)?;
        match (&self.failure, self.cost) {
            (Some(failure), _) => write!(f, ": {failure}"),
            (None, Some(cost)) => write!(
                f,
                ": cost {cost:.3}, margin {:.3} rad, wrist {:.1} deg",
                self.min_margin_rad.unwrap_or(f64::NAN),
                self.min_wrist_deg.unwrap_or(f64::NAN)
            ),
            (None, None) => Ok(()),
        }
    }
}

/// The configuration the search chose for a job: the branch, the joints the first row starts
/// from, and (free spin) the spin track.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Configuration {
    /// The chosen branch's index.
    pub branch: u8,
    /// The first row's joints, radians (the closed form's, lifted into the limits).
    pub start_rad: [f64; JOINTS],
    /// The spin track (none for the full task).
    #[serde(skip)]
    pub spin: SpinProfile,
    /// Smallest margin to a limit or stroke over the turn, radians (the fine check's).
    pub min_margin_rad: f64,
    /// Joint 5 nearest the wrist singularity over the turn, degrees.
    pub min_wrist_deg: f64,
    /// Every candidate, chosen or not, with its figures or its failure.
    pub candidates: Vec<Candidate>,
}

/// Why no configuration can do a job: every candidate's failure.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum NoConfiguration {
    /// The model's table has no closed form (the planner then starts from the job's guess).
    #[error("{0}")]
    NoClosedForm(String),
    /// Every branch fails somewhere on the turn.
    #[error("no IK branch{} can do this job at block centre {centre:?}: {}", if *.free_spin { " and no spin" } else { "" }, .candidates.iter().map(|c| c.to_string()).collect::<Vec<_>>().join("; "))]
    Unreachable {
        /// The block's centre, metres.
        centre: [f64; 3],
        /// Whether spins were searched too.
        free_spin: bool,
        /// Every candidate's failure.
        candidates: Vec<Candidate>,
    },
}

/// Layer `l`'s place on the turn: (edge, fraction of its arc).
fn place(l: usize) -> (u32, f64) {
    (
        (l / LAYERS_PER_EDGE) as u32,
        (l % LAYERS_PER_EDGE) as f64 / LAYERS_PER_EDGE as f64,
    )
}

/// The row of `job` nearest fraction `u` of edge `e` (first turn; rows are placed by time, so
/// this is the nearest in time at the job's mean pace).
fn row_near(job: &JobSpec, e: u32, u: f64) -> u64 {
    let n = job.path.points_per_edge as u64;
    e as u64 * n + ((u * n as f64).round() as u64).min(n - 1)
}

/// The spins of a closed walk (radians, one a layer, each within a few samples of the one
/// before) as tracks, smoothed by `passes` of a periodic [1 2 1] / 4 filter of their periodic
/// part: the whole turns they wind, and the knots.
fn smoothed_track(spins_rad: &[f64], passes: usize) -> SpinProfile {
    let n = spins_rad.len();
    let mut unwrapped = Vec::with_capacity(n);
    unwrapped.push(spins_rad[0]);
    for l in 1..n {
        let prev = unwrapped[l - 1];
        unwrapped.push(prev + wrap_pi(spins_rad[l] - prev));
    }
    let end = unwrapped[n - 1] + wrap_pi(spins_rad[0] - unwrapped[n - 1]);
    let winding = ((end - unwrapped[0]) / (2.0 * PI)).round() as i32;
    let ramp = winding as f64 * 2.0 * PI / n as f64;
    let mut s: Vec<f64> = unwrapped
        .iter()
        .enumerate()
        .map(|(l, v)| v - ramp * l as f64)
        .collect();
    for _ in 0..passes {
        let prev = s.clone();
        for i in 0..n {
            s[i] = 0.25 * prev[(i + n - 1) % n] + 0.5 * prev[i] + 0.25 * prev[(i + 1) % n];
        }
    }
    let mut knots = [0.0; 4 * SPIN_KNOTS_PER_EDGE];
    knots.copy_from_slice(&s);
    SpinProfile::from_knots(knots, winding)
}

/// Filter passes tried on a walk's spins, smoothest first: the smoothest track that still
/// passes the fine check is kept (a smoother spin asks less acceleration and jerk of the wrist).
const SMOOTHING_PASSES: [usize; 4] = [64, 16, 4, 0];

/// What the fine check of a branch's track found: its start, margin and wrist clearance.
struct Checked {
    start: Joints,
    min_margin: f64,
    min_wrist_deg: f64,
}

/// Walks the branch along `path` (its spin track applied) at [`CHECK_POINTS_PER_EDGE`] points
/// per edge from `start` (the walk's first joints), following each joint continuously, and
/// checks the margins, the wrist, the speed bound and that the turn closes.
fn check_branch(
    model: &RobotModel,
    ik: &ClosedForm,
    job: &JobSpec,
    path: &BlockPath,
    branch: Branch,
    start: &Joints,
    bound: &Joints,
) -> Result<Checked, Failure> {
    let per_edge = CHECK_POINTS_PER_EDGE;
    let total = 4 * per_edge;
    let at = |i: usize| {
        (
            (i % total / per_edge) as u32,
            (i % per_edge) as f64 / per_edge as f64,
        )
    };
    let fail = |i: usize, refusal: Refusal| {
        let (e, u) = at(i);
        Failure {
            edge: e,
            fraction: u,
            row: row_near(job, e, u),
            refusal,
        }
    };
    let fine_bound = bound * (LAYERS_PER_EDGE as f64 / per_edge as f64);
    let mut prev: Option<Joints> = None;
    let mut min_wrist = f64::INFINITY;
    let mut min_margin = f64::INFINITY;
    for i in 0..=total {
        let (e, u) = at(i);
        let t = path.target_on_edge(e, u);
        let Some(q) = ik.solve(&t.rotation, &t.position, branch) else {
            return Err(fail(i, Refusal::OutOfReach));
        };
        let q = match prev {
            Some(p) => {
                let q = p + Joints::from_fn(|j, _| wrap_pi(q[j] - p[j]));
                if let Err(r) = step_cost(&p, &q, &fine_bound) {
                    return Err(fail(i, r));
                }
                q
            }
            None => *start + Joints::from_fn(|j, _| wrap_pi(q[j] - start[j])),
        };
        if let Err(r) = judge(model, &q) {
            return Err(fail(i, r));
        }
        min_wrist = min_wrist.min(wrist_clearance_rad(&q).to_degrees());
        min_margin = min_margin.min(margin_of(model, &q).0);
        if i == total {
            // A closed turn ends where it began (no joint winds a whole turn).
            let first = *start + Joints::from_fn(|j, _| wrap_pi(q[j] - start[j]));
            if let Some(j) = (0..JOINTS).find(|&j| (q[j] - first[j]).abs() > 1e-6) {
                return Err(fail(
                    0,
                    Refusal::SweepsTooFar {
                        joint: j,
                        sweep_rad: (q[j] - first[j]).abs(),
                    },
                ));
            }
        }
        prev = Some(q);
    }
    // The start itself, as the closed form gives it at the spun first target.
    let t = path.target_on_edge(0, 0.0);
    let q0 = ik
        .solve(&t.rotation, &t.position, branch)
        .ok_or_else(|| fail(0, Refusal::OutOfReach))?;
    Ok(Checked {
        start: *start + Joints::from_fn(|j, _| wrap_pi(q0[j] - start[j])),
        min_margin,
        min_wrist_deg: min_wrist,
    })
}

/// The search for `job` on `model`: the chosen configuration, or every candidate's failure.
/// The job's `initial_guess`, refined by a reach, breaks ties (a branch's lifts, equal costs).
pub fn search(model: &RobotModel, job: &JobSpec) -> Result<Configuration, NoConfiguration> {
    let ik = ClosedForm::of(model).map_err(|e| NoConfiguration::NoClosedForm(e.to_string()))?;
    let free_spin = job.reach.task == TaskMode::FreeSpin;
    let path = BlockPath {
        spin: SpinProfile::NONE,
        ..job.path
    };
    let layers_count = 4 * LAYERS_PER_EDGE;
    // A step from one layer to the next at the job's mean pace.
    let layer_time = job.path.points_per_edge as f64 * job.dt / LAYERS_PER_EDGE as f64;
    let bound = model.max_speeds() * (SPEED_SHARE * layer_time);
    let guess = {
        let full = ReachConfig {
            task: TaskMode::Full,
            ..job.reach
        };
        let out = reach(model, &full, &path.target(0), &job.initial_guess);
        if out.status == ReachStatus::Converged {
            out.joints
        } else {
            job.initial_guess
        }
    };
    let spins = if free_spin { SPINS } else { 1 };
    let spin_of = |k: usize| {
        if free_spin {
            (-180.0 + SPIN_STEP_DEG * k as f64).to_radians()
        } else {
            0.0
        }
    };
    // Each layer's targets at every spin, shared by the branches.
    let targets: Vec<Vec<_>> = (0..layers_count)
        .map(|l| {
            let (e, u) = place(l);
            let t = path.target_on_edge(e, u);
            (0..spins)
                .map(|k| {
                    let (s, c) = spin_of(k).sin_cos();
                    let r = t.rotation;
                    let x = r.column(0) * c + r.column(1) * s;
                    let y = r.column(1) * c - r.column(0) * s;
                    (
                        nalgebra::Matrix3::from_columns(&[x, y, r.column(2).into_owned()]),
                        t.position,
                    )
                })
                .collect()
        })
        .collect();
    // Equal costs go to the start nearest the job's guess (a tie-break, not a cost).
    let towards_guess = |n: &Node| 1e-6 * (n.q - guess).amax();
    let mut candidates = Vec::with_capacity(8);
    let mut best: Option<(f64, Checked, SpinProfile, Branch)> = None;
    for branch in Branch::ALL {
        let mut layers = Layers {
            nodes: Vec::with_capacity(layers_count),
            refusals: Vec::with_capacity(layers_count),
            spins,
        };
        for layer in &targets {
            let mut nodes = Vec::new();
            let mut refusal = None;
            for (k, (r, p)) in layer.iter().enumerate() {
                let Some(q) = ik.solve(r, p, branch) else {
                    refusal.get_or_insert(Refusal::OutOfReach);
                    continue;
                };
                let mut any = false;
                lifts(model, &q, |lifted| {
                    any = true;
                    match judge(model, &lifted) {
                        Ok(penalty) => nodes.push(Node {
                            spin: k,
                            q: lifted,
                            penalty,
                        }),
                        Err(r) => {
                            refusal.get_or_insert(r);
                        }
                    }
                });
                if !any {
                    let (margin, joint) = (0..JOINTS)
                        .map(|i| {
                            let j = &model.joints[i];
                            ((q[i] - j.min).min(j.max - q[i]), i)
                        })
                        .fold((f64::INFINITY, 0), |a, b| if b.0 < a.0 { b } else { a });
                    refusal.get_or_insert(Refusal::NearLimit {
                        joint,
                        margin_rad: margin,
                    });
                }
            }
            layers.nodes.push(nodes);
            layers.refusals.push(refusal);
        }
        let walked = walk(&layers, None, &bound, towards_guess).and_then(|(cost, at)| {
            // The best walk's own start, walked again alone (its closure then exact).
            walk(&layers, Some(at[0]), &bound, towards_guess).map(|single| {
                if single.0 <= cost {
                    single
                } else {
                    (cost, at)
                }
            })
        });
        let mut candidate = Candidate {
            branch: branch.index() as u8,
            branch_kind: branch,
            cost: None,
            min_margin_rad: None,
            min_wrist_deg: None,
            failure: None,
        };
        let (cost, at) = match walked {
            Ok(w) => w,
            Err((l, refusal)) => {
                let (e, u) = place(l);
                candidate.failure = Some(Failure {
                    edge: e,
                    fraction: u,
                    row: row_near(job, e, u),
                    refusal,
                });
                candidates.push(candidate);
                continue;
            }
        };
        let nodes: Vec<&Node> = at
            .iter()
            .enumerate()
            .map(|(l, &i)| &layers.nodes[l][i])
            .collect();
        let tracks: Vec<SpinProfile> = if free_spin {
            let spin_rad: Vec<f64> = nodes.iter().map(|n| spin_of(n.spin)).collect();
            SMOOTHING_PASSES
                .iter()
                .map(|&p| smoothed_track(&spin_rad, p))
                .collect()
        } else {
            vec![SpinProfile::NONE]
        };
        let mut checked = Err(Failure {
            edge: 0,
            fraction: 0.0,
            row: 0,
            refusal: Refusal::OutOfReach,
        });
        let mut track = SpinProfile::NONE;
        for t in tracks {
            let spun = BlockPath { spin: t, ..path };
            let result = check_branch(model, &ik, job, &spun, branch, &nodes[0].q, &bound);
            let done = result.is_ok();
            if done
                || matches!(
                    checked,
                    Err(Failure {
                        refusal: Refusal::OutOfReach,
                        row: 0,
                        ..
                    })
                )
            {
                checked = result;
                track = t;
            }
            if done {
                break;
            }
        }
        match checked {
            Ok(checked) => {
                candidate.cost = Some(cost);
                candidate.min_margin_rad = Some(checked.min_margin);
                candidate.min_wrist_deg = Some(checked.min_wrist_deg);
                if best.as_ref().is_none_or(|(c, ..)| cost < *c) {
                    best = Some((cost, checked, track, branch));
                }
            }
            Err(failure) => candidate.failure = Some(failure),
        }
        candidates.push(candidate);
    }
    match best {
        Some((_, checked, spin, branch)) => Ok(Configuration {
            branch: branch.index() as u8,
            start_rad: std::array::from_fn(|i| checked.start[i]),
            spin,
            min_margin_rad: checked.min_margin,
            min_wrist_deg: checked.min_wrist_deg,
            candidates,
        }),
        None => Err(NoConfiguration::Unreachable {
            centre: job.path.centre,
            free_spin,
            candidates,
        }),
    }
}

impl JobSpec {
    /// The job with the branch search's choice ([`search_cached`]): the first row's start and,
    /// for the free spin, the path's spin track. The seed profile keeps its own start, and a
    /// job the search cannot configure (no closed form, no candidate) keeps the job's guess: its
    /// plan then says where it fails. Idempotent.
    pub fn configured(&self, model: &RobotModel) -> JobSpec {
        if self.profile != Profile::Exact || self.searched_start.is_some() {
            return *self;
        }
        match search_cached(model, self) {
            Ok(c) => JobSpec {
                searched_start: Some(Joints::from(c.start_rad)),
                path: BlockPath {
                    spin: c.spin,
                    ..self.path
                },
                ..*self
            },
            Err(_) => *self,
        }
    }

    /// The joints the first row's reach starts from: the search's start, else the guess.
    pub fn first_guess(&self) -> Joints {
        self.searched_start.unwrap_or(self.initial_guess)
    }

    /// The reach the rows are solved with: the job's, but in the full task where the search
    /// has fixed the free spin as a track (the targets then carry the spin).
    pub fn row_reach(&self) -> ReachConfig {
        ReachConfig {
            task: if self.path.spin.is_active() {
                TaskMode::Full
            } else {
                self.reach.task
            },
            ..self.reach
        }
    }
}

/// How many searches [`search_cached`] keeps.
const SEARCHES_KEPT: usize = 8;

type Remembered = (RobotModel, JobSpec, Result<Configuration, NoConfiguration>);

static SEARCHES: Mutex<Vec<Remembered>> = Mutex::new(Vec::new());

/// [`search`], remembered per process: the same model and job (whatever their path's spacing and
/// spin) give the same answer without a second search.
pub fn search_cached(model: &RobotModel, job: &JobSpec) -> Result<Configuration, NoConfiguration> {
    let key = JobSpec {
        path: BlockPath {
            spacing: Default::default(),
            spin: SpinProfile::NONE,
            ..job.path
        },
        timing: Default::default(),
        ..*job
    };
    let remembered = |list: &Vec<Remembered>| {
        list.iter()
            .find(|(m, j, _)| m == model && *j == key)
            .map(|(_, _, c)| c.clone())
    };
    // A poisoned lock only means another thread panicked while holding it: the list is intact.
    if let Some(c) = remembered(&SEARCHES.lock().unwrap_or_else(|e| e.into_inner())) {
        return c;
    }
    let found = search(model, &key);
    let mut list = SEARCHES.lock().unwrap_or_else(|e| e.into_inner());
    if remembered(&list).is_none() {
        if list.len() == SEARCHES_KEPT {
            drop(list.remove(0));
        }
        list.push((model.clone(), key, found.clone()));
    }
    found
}
