//! The choice of IK branch and tool spin over the whole job, as ROS-Industrial's Descartes makes
//! it: the turn sampled in layers along its arc, each layer's candidates (every closed-form
//! branch; with a free spin also the spin about the tool axis every [`SPIN_STEP_DEG`]), and the
//! cheapest closed walk through the layers, where a step costs the joint motion as a share of
//! each joint's speed, a candidate near a joint limit or the wrist singularity costs more, and
//! the limits, the singularity, the speed at the job's pace and a branch switch are forbidden.
//! The walk found is smoothed into the path's [`SpinProfile`] and checked again, finely, before
//! the planner's reach follows it row by row. Every turn repeats it, so 40 turns cost one.

mod refine;
mod solver;
mod walk;

use super::path::{spun, BlockPath, SpinProfile, SPIN_KNOTS_PER_EDGE};
use super::planner::{JobSpec, Profile};
use crate::kinematics::{
    reach, Branch, Joints, ReachConfig, ReachStatus, RobotModel, TaskMode, JOINTS,
};
use refine::{check_branch, smoothed_track, Checked, SMOOTHING_PASSES};
use serde::Serialize;
use solver::RowSolver;
use std::sync::Mutex;
use walk::{dh_margin, judge, lifts, walk, Layers, Node, StepBounds};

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
/// The smallest step, radians a layer, the search refuses as too fast (a jump, not a speed).
const MIN_HARD_STEP_RAD: f64 = 0.4;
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
        write!(
            f,
            "branch {} ({})",
            self.branch,
            Branch::from_index(self.branch)
        )?;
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
    /// Whether the job's guess, reached at the first row, lands on the chosen start.
    pub guess_agrees: bool,
    /// Whether the candidates are the closed form's solutions (else a numerical multi-start's:
    /// the model's table has no OPW structure).
    pub closed_form: bool,
}

/// Why no configuration can do a job: every candidate's failure.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum NoConfiguration {
    /// Every branch fails somewhere on the turn.
    #[error("no IK branch{} can do this job at block centre {centre:?}: {}", if *.free_spin { " and no spin" } else { "" }, grouped_failures(.candidates))]
    Unreachable {
        /// The block's centre, metres.
        centre: [f64; 3],
        /// Whether spins were searched too.
        free_spin: bool,
        /// Every candidate's failure.
        candidates: Vec<Candidate>,
    },
}

/// The candidates' failures, those that fail alike named together: `branches 0, 1: row 3 ...`.
fn grouped_failures(candidates: &[Candidate]) -> String {
    let mut groups: Vec<(String, Vec<u8>)> = Vec::new();
    for c in candidates {
        let Some(f) = &c.failure else { continue };
        let text = f.to_string();
        match groups.iter_mut().find(|(t, _)| *t == text) {
            Some((_, branches)) => branches.push(c.branch),
            None => groups.push((text, vec![c.branch])),
        }
    }
    groups
        .iter()
        .map(|(text, branches)| {
            let names: Vec<String> = branches.iter().map(u8::to_string).collect();
            let kind = if branches.len() == 1 {
                "branch"
            } else {
                "branches"
            };
            format!("{kind} {}: {text}", names.join(", "))
        })
        .collect::<Vec<_>>()
        .join("; ")
}

/// Layer `l`'s place on the turn: (edge, fraction of its arc).
fn place(l: usize) -> (u32, f64) {
    (
        (l / LAYERS_PER_EDGE) as u32,
        (l % LAYERS_PER_EDGE) as f64 / LAYERS_PER_EDGE as f64,
    )
}

/// The row of `job` nearest fraction `u` of edge `e` (first turn; rows are placed by time, so
/// this is the nearest in time at the job's mean pace). With the feed timing the search comes
/// before the feed law (which times the searched path), so an edge's rows are its arc at the
/// feed over dt: the ramps' few rows left out, the row is a near one.
fn row_near(job: &JobSpec, e: u32, u: f64) -> u64 {
    let n = match job.feed_mm_s() {
        Some(feed) => {
            let seconds = job.path.edge_arc(e).length() / (feed * 1e-3);
            ((seconds / job.dt).round() as u64).max(1)
        }
        None => job.path.points_per_edge as u64,
    };
    e as u64 * n + ((u * n as f64).round() as u64).min(n - 1)
}

/// The search for `job` on `model`: the chosen configuration, or every candidate's failure.
/// The job's `initial_guess`, refined by a reach, breaks ties (a branch's lifts, equal costs).
pub fn search(model: &RobotModel, job: &JobSpec) -> Result<Configuration, NoConfiguration> {
    let free_spin = job.reach.task == TaskMode::FreeSpin;
    let path = BlockPath {
        spin: SpinProfile::NONE,
        ..job.path
    };
    let layers_count = 4 * LAYERS_PER_EDGE;
    // A step from one layer to the next at the job's mean pace.
    let layer_time = job.path.points_per_edge as f64 * job.dt / LAYERS_PER_EDGE as f64;
    let share = model.max_speeds() * (SPEED_SHARE * layer_time);
    // Steps are refused only where they jump (a job too fast for its dt is the plan's to
    // refuse, with its timing); their cost stays the share of the speed.
    let bound = StepBounds {
        cost: share,
        hard: share.map(|b| b.max(MIN_HARD_STEP_RAD)),
    };
    let guess = {
        let full = ReachConfig {
            task: TaskMode::Full,
            ..job.reach
        };
        let out = reach(model, &full, &path.target(0), &job.initial_guess);
        (out.status == ReachStatus::Converged).then_some(out.joints)
    };
    let guess_on_path = guess.is_some();
    let guess = guess.unwrap_or(job.initial_guess);
    let ik = RowSolver::of(model, job, &guess);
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
                .map(|k| (spun(&t.rotation, spin_of(k)), t.position))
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
        // The branch's joints at each spin a layer before: where a numerical solver continues
        // from (at the first layer, from the spin before; the closed form needs none).
        let mut before: Vec<Option<Joints>> = vec![None; spins];
        for layer in &targets {
            let mut nodes = Vec::new();
            let mut refusal = None;
            for (k, (r, p)) in layer.iter().enumerate() {
                let near = before[k].or(if k > 0 { before[k - 1] } else { None });
                let solved = ik.solve(r, p, branch, near.as_ref());
                before[k] = solved.or(before[k]);
                let Some(q) = solved else {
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
                    let (margin, joint) = dh_margin(model, &q);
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
        // The smoothest track that passes; failing all, the smoothest's failure.
        let mut checked = None;
        let mut failure = None;
        for t in tracks {
            let spun_path = BlockPath { spin: t, ..path };
            match check_branch(model, &ik, job, &spun_path, branch, &nodes[0].q, &bound) {
                Ok(c) => {
                    checked = Some((c, t));
                    break;
                }
                Err(f) => {
                    failure.get_or_insert(f);
                }
            }
        }
        match checked {
            Some((checked, track)) => {
                candidate.cost = Some(cost);
                candidate.min_margin_rad = Some(checked.min_margin);
                candidate.min_wrist_deg = Some(checked.min_wrist_deg);
                if best.as_ref().is_none_or(|(c, ..)| cost < *c) {
                    best = Some((cost, checked, track, branch));
                }
            }
            None => candidate.failure = failure,
        }
        candidates.push(candidate);
    }
    match best {
        Some((_, checked, spin, branch)) => Ok(Configuration {
            guess_agrees: guess_on_path && (checked.start - guess).amax() < 1e-2,
            closed_form: ik.is_closed_form(),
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
    /// job the search cannot configure (no candidate) keeps the job's guess: its
    /// plan then says where it fails. Idempotent.
    pub fn configured(&self, model: &RobotModel) -> JobSpec {
        if self.profile != Profile::Exact || self.searched_start.is_some() {
            return *self;
        }
        match search_cached(model, self) {
            Ok(c) => JobSpec {
                // Where the job's own guess lies on the chosen branch and lifts (its reach lands
                // on the search's start), the first row starts from the guess as it always did.
                searched_start: Some(if c.guess_agrees {
                    self.initial_guess
                } else {
                    Joints::from(c.start_rad)
                }),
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
        // The timing stays: the failure rows are counted at its pace (`row_near`).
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::job::Timing;

    #[test]
    fn a_failure_row_is_counted_at_the_pace_of_the_jobs_timing() {
        let smooth = JobSpec {
            timing: Timing::Smooth,
            ..JobSpec::default()
        };
        assert_eq!(row_near(&smooth, 1, 0.5), 150);
        // The feed timing at 66.6 mm/s: an edge of about 0.26 m is about 98 rows of 40 ms at
        // the feed (the law adds its ramps' few).
        let feed = JobSpec::default();
        let n = (feed.path.edge_arc(1).length() / 0.0666 / 0.04).round() as u64;
        assert!((90..110).contains(&n), "{n}");
        assert_eq!(row_near(&feed, 1, 0.5), n + (0.5 * n as f64).round() as u64);
        let mut fast = feed;
        fast.path.feed_mm_s = Some(133.2);
        assert!(row_near(&fast, 1, 0.5) < row_near(&feed, 1, 0.5));
    }
}
