//! `deburr-bench`: shared set-up for the benchmarks: the path's target poses with the joints
//! deburr plans for them, a per-call timer with percentiles, and the peer comparison table that
//! runs deburr's reach, the seed profile's reach, `k` and `ik-geo` on the same poses.

#![warn(missing_docs)]

pub mod peers;

use deburr::job::{BlockPath, JobSpec, Planner};
use deburr::kinematics::seed::seed_reach;
use deburr::kinematics::{
    forward, reach, task_errors, Joints, ReachConfig, RobotModel, Target, TaskMode,
};
use peers::{IkGeoPeer, KPeer};
use std::hint::black_box;
use std::time::Instant;

/// The default job (SPEC section 5) at `points_per_edge` and `turns`.
pub fn job(points_per_edge: u32, turns: u32) -> JobSpec {
    JobSpec {
        path: BlockPath {
            points_per_edge,
            turns,
            ..BlockPath::default()
        },
        ..JobSpec::default()
    }
}

/// One turn of the default path: each row's target and the joints deburr plans for it. Row `i`
/// is reached from row `i - 1`'s joints (row 0 from the last row's: the path is closed), which
/// is what a warm-started planner does along the path.
pub struct PathCase {
    /// The built-in M-16iB.
    pub model: RobotModel,
    /// The reach parameters (SPEC section 4 defaults).
    pub config: ReachConfig,
    /// Points per edge of the path.
    pub points_per_edge: u32,
    /// Target pose of each row of one turn.
    pub targets: Vec<Target>,
    /// deburr's planned joints of each row.
    pub joints: Vec<Joints>,
}

impl PathCase {
    /// Plans one turn at `points_per_edge`; fails if any row does not converge.
    pub fn new(points_per_edge: u32) -> Result<PathCase, String> {
        let model = RobotModel::m16ib();
        let job = job(points_per_edge, 1);
        job.validate().map_err(|e| e.to_string())?;
        let mut targets = Vec::new();
        let mut joints = Vec::new();
        for row in Planner::new(&model, job) {
            if !row.is_good() {
                return Err(format!(
                    "row {} did not converge: {}",
                    row.row,
                    row.outcome.status.as_str()
                ));
            }
            targets.push(row.target);
            joints.push(row.outcome.joints);
        }
        Ok(PathCase {
            model,
            config: job.reach,
            points_per_edge,
            targets,
            joints,
        })
    }

    /// Rows in the case (one turn).
    pub fn len(&self) -> usize {
        self.targets.len()
    }

    /// Whether the case has no rows (never, for a valid path).
    pub fn is_empty(&self) -> bool {
        self.targets.is_empty()
    }

    /// The joints row `row` is reached from: the previous row's, cyclically.
    pub fn start(&self, row: usize) -> &Joints {
        &self.joints[(row + self.len() - 1) % self.len()]
    }

    /// Position (m) and orientation (rad) error of joints `q` against row `row`'s target, by
    /// deburr's forward kinematics.
    pub fn pose_error(&self, row: usize, q: &Joints) -> (f64, f64) {
        task_errors(&forward(&self.model, q), &self.targets[row], TaskMode::Full)
    }
}

/// Per-call wall times in nanoseconds, sorted.
#[derive(Clone, Debug)]
pub struct Timings(Vec<u64>);

impl Timings {
    /// The `q` quantile (0..=1), nearest rank.
    pub fn quantile(&self, q: f64) -> u64 {
        let n = self.0.len();
        if n == 0 {
            return 0;
        }
        let rank = ((q * n as f64).ceil() as usize).clamp(1, n);
        self.0[rank - 1]
    }

    /// Number of calls timed.
    pub fn count(&self) -> usize {
        self.0.len()
    }
}

/// Times `call(row)` for every row, `passes` times over, each call on its own with
/// `Instant::now()` either side (as the planner times its reach), after one untimed warm-up pass.
/// `prepare(row)` runs before each call, outside the timed part.
pub fn time_per_call(
    rows: usize,
    passes: usize,
    mut prepare: impl FnMut(usize),
    mut call: impl FnMut(usize),
) -> Timings {
    for row in 0..rows {
        prepare(row);
        call(row);
    }
    let mut ns = Vec::with_capacity(rows * passes);
    for _ in 0..passes {
        for row in 0..rows {
            prepare(row);
            let t0 = Instant::now();
            call(black_box(row));
            ns.push(t0.elapsed().as_nanos() as u64);
        }
    }
    ns.sort_unstable();
    Timings(ns)
}

/// One solver's line of the comparison table.
#[derive(Clone, Debug)]
pub struct SolverLine {
    /// Solver name.
    pub solver: &'static str,
    /// Per-call times.
    pub timings: Timings,
    /// Largest position error of its answers, by deburr's forward kinematics (m).
    pub max_position_error: f64,
    /// Largest orientation error of its answers, by deburr's forward kinematics (rad).
    pub max_orientation_error: f64,
    /// Largest joint difference from deburr's planned joints (rad).
    pub max_joint_difference: f64,
    /// Rows the solver failed on (no answer, or its own error).
    pub failures: usize,
}

/// The answers of every solver on `case`: row `i` from `case.start(i)`.
pub struct Answers {
    /// Solver name.
    pub solver: &'static str,
    /// Each row's joints, or why the solver gave none.
    pub joints: Vec<Result<Joints, String>>,
}

/// Runs each solver once over `case`'s rows and keeps the answers (no timing).
pub fn answers(case: &PathCase) -> Result<Vec<Answers>, String> {
    let k = KPeer::new(&case.model, &case.config);
    let geo = IkGeoPeer::new(&case.model)?;
    let rows = 0..case.len();
    let deburr = rows
        .clone()
        .map(|i| Ok(reach(&case.model, &case.config, &case.targets[i], case.start(i)).joints))
        .collect();
    let seed = rows
        .clone()
        .map(|i| {
            Ok(seed_reach(
                &case.model,
                &case.targets[i],
                case.start(i),
                case.config.gain,
            )
            .joints)
        })
        .collect();
    let k_answers = rows
        .clone()
        .map(|i| {
            k.set_start(case.start(i))?;
            k.solve(&k.target(&case.targets[i]))
        })
        .collect();
    let geo_answers = rows
        .map(|i| {
            geo.solve(&geo.target(&case.targets[i]), case.start(i))
                .ok_or_else(|| "ik-geo gave no solution".to_string())
        })
        .collect();
    Ok(vec![
        Answers {
            solver: "deburr reach",
            joints: deburr,
        },
        Answers {
            solver: "deburr seed profile",
            joints: seed,
        },
        Answers {
            solver: "k JacobianIkSolver",
            joints: k_answers,
        },
        Answers {
            solver: "ik-geo spherical_two_parallel",
            joints: geo_answers,
        },
    ])
}

/// Times every solver on `case` (`passes` passes over its rows) and checks each answer by
/// deburr's forward kinematics.
pub fn compare(case: &PathCase, passes: usize) -> Result<Vec<SolverLine>, String> {
    let k = KPeer::new(&case.model, &case.config);
    let geo = IkGeoPeer::new(&case.model)?;
    let k_targets: Vec<_> = case.targets.iter().map(|t| k.target(t)).collect();
    let geo_targets: Vec<_> = case.targets.iter().map(|t| geo.target(t)).collect();
    let (model, config) = (&case.model, &case.config);
    let n = case.len();
    let nothing = |_| {};
    let timings = [
        time_per_call(n, passes, nothing, |i| {
            black_box(reach(model, config, &case.targets[i], case.start(i)));
        }),
        time_per_call(n, passes, nothing, |i| {
            black_box(seed_reach(
                model,
                &case.targets[i],
                case.start(i),
                config.gain,
            ));
        }),
        time_per_call(
            n,
            passes,
            |i| {
                let _ = k.set_start(case.start(i));
            },
            |i| {
                let _ = black_box(k.solve(&k_targets[i]));
            },
        ),
        time_per_call(n, passes, nothing, |i| {
            black_box(geo.solve(&geo_targets[i], case.start(i)));
        }),
    ];
    let lines = answers(case)?
        .into_iter()
        .zip(timings)
        .map(|(a, timings)| {
            let mut line = SolverLine {
                solver: a.solver,
                timings,
                max_position_error: 0.0,
                max_orientation_error: 0.0,
                max_joint_difference: 0.0,
                failures: 0,
            };
            for (i, q) in a.joints.iter().enumerate() {
                match q {
                    Ok(q) => {
                        let (ep, eo) = case.pose_error(i, q);
                        line.max_position_error = line.max_position_error.max(ep);
                        line.max_orientation_error = line.max_orientation_error.max(eo);
                        let dq = (q - case.joints[i]).amax();
                        line.max_joint_difference = line.max_joint_difference.max(dq);
                    }
                    Err(_) => line.failures += 1,
                }
            }
            line
        })
        .collect();
    Ok(lines)
}

/// Median cost of the timer itself: an empty call timed the way [`time_per_call`] times one.
pub fn timer_overhead_ns() -> u64 {
    time_per_call(
        1000,
        100,
        |_| {},
        |i| {
            black_box(i);
        },
    )
    .quantile(0.5)
}

/// The comparison as a markdown table, ratios to the first line (deburr's reach).
pub fn format_table(case: &PathCase, lines: &[SolverLine]) -> String {
    let base = lines.first().map_or(1, |l| l.timings.quantile(0.5)).max(1) as f64;
    let mut out =
        format!(
        "{} points per edge, {} poses x {} passes, each solve from the previous row's joints\n\n",
        case.points_per_edge,
        case.len(),
        lines.first().map_or(0, |l| l.timings.count() / case.len().max(1)),
    );
    out.push_str(
        "| solver | median ns | p99 ns | p99.9 ns | max ns | ratio to deburr (median) | max position error m | max orientation error rad | max joint diff from deburr rad | failures |\n",
    );
    out.push_str("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |\n");
    for l in lines {
        let t = &l.timings;
        out.push_str(&format!(
            "| {} | {} | {} | {} | {} | {:.2} | {:.2e} | {:.2e} | {:.2e} | {} |\n",
            l.solver,
            t.quantile(0.5),
            t.quantile(0.99),
            t.quantile(0.999),
            t.quantile(1.0),
            t.quantile(0.5) as f64 / base,
            l.max_position_error,
            l.max_orientation_error,
            l.max_joint_difference,
            l.failures,
        ));
    }
    out.push_str(&format!(
        "\nEach time includes the timer's own median cost of {} ns (an empty call timed the same way).\n",
        timer_overhead_ns()
    ));
    out
}
