//! The peer comparison: every solver on the same poses of the path, each call timed on its own,
//! each answer checked by deburr's forward kinematics.

use crate::peers::{IkGeoPeer, KPeer};
use crate::{time_per_call, timer_overhead_ns, PathCase, Timings};
use deburr::job::warm_start_for;
use deburr::kinematics::reach;
use deburr::kinematics::seed_reach;
use deburr::kinematics::{Joints, WarmStart};
use std::hint::black_box;

/// The planner's own reach along `case`'s rows in order: the warm start carried from row to
/// row (the path is closed: row 0 follows the last), with the polish of the job's timing.
fn planner_warm_start(case: &PathCase) -> WarmStart {
    let mut warm = WarmStart::new(warm_start_for(case.config.task), *case.start(0));
    for i in 0..case.len() {
        warm.reach(
            &case.model,
            &case.config,
            case.polish.as_ref(),
            &case.targets[i],
        );
    }
    warm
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
    let mut warm = planner_warm_start(case);
    let planner = rows
        .clone()
        .map(|i| {
            Ok(warm
                .reach(
                    &case.model,
                    &case.config,
                    case.polish.as_ref(),
                    &case.targets[i],
                )
                .0
                .joints)
        })
        .collect();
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
            solver: "deburr planner's reach (warm start)",
            joints: planner,
        },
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
    let mut warm = planner_warm_start(case);
    let timings = [
        time_per_call(n, passes, nothing, |i| {
            black_box(warm.reach(model, config, case.polish.as_ref(), &case.targets[i]));
        }),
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

/// The comparison as a markdown table, ratios to the first line (deburr's planner reach: the
/// predicted warm start, with the polish; the other lines solve each row from the previous
/// row's joints).
pub fn format_table(case: &PathCase, lines: &[SolverLine]) -> String {
    let base = lines.first().map_or(1, |l| l.timings.quantile(0.5)).max(1) as f64;
    let mut out =
        format!(
        "{} points per edge, {} poses x {} passes; the planner's reach carries its warm start from row to row (with the smooth timing's polish), every other solve starts from the previous row's joints\n\n",
        case.points_per_edge,
        case.len(),
        lines.first().map_or(0, |l| l.timings.count() / case.len().max(1)),
    );
    out.push_str(
        "| solver | median ns | p99 ns | p99.9 ns | max ns | ratio to deburr's planner reach (median) | max position error m | max orientation error rad | max joint diff from deburr rad | failures |\n",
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
