//! `deburr plan` as a library call: solve the whole job, keep every good row, write the `.trj`
//! (a failed plan keeps the job's row count in its header, so no reader takes it for complete),
//! summarise it by the one path check (errors of the angles as written), and judge it.

use crate::job::check::{trajectory_stats, PathCheck, SpinUsed, Tolerances, TrajectoryStats};
use crate::job::{
    feed_report, search_cached, ClosedTurn, Configuration, FeedReport, JobSpec, NoConfiguration,
    PlannedRow, Planner, Profile, Spacing, TimingSummary,
};
use crate::kinematics::{Joints, RobotModel, TaskMode};
use crate::motion::check::summary as motion_summary;
use crate::motion::{motion_check, RatioSet};
use crate::offline::check::singularity_line;
use crate::report::{Latencies, LatencySummary};
use crate::trj::{self, TrjError};
use serde::Serialize;
use std::path::Path;

/// The most rows [`plan`] accepts (about 0.5 GB of joints in memory, 0.8 GB of file).
pub const MAX_PLAN_ROWS: u64 = 10_000_000;

/// Why a job cannot be planned offline, said before any row is solved.
#[derive(Debug, thiserror::Error)]
pub enum PlanRequestError {
    /// More rows than [`MAX_PLAN_ROWS`].
    #[error("{rows_per_turn} rows a turn ({turn_rows}) x --turns {turns} = {rows} rows: deburr plan keeps every row in memory and writes one file, so it accepts at most {MAX_PLAN_ROWS} rows")]
    TooManyRows {
        /// Rows in a turn.
        rows_per_turn: u64,
        /// Where they come from (`4 x --points-per-edge N`, or the feed law's edges).
        turn_rows: String,
        /// Turns.
        turns: u32,
        /// Rows of the job.
        rows: u64,
    },
    /// No IK branch (and with a free spin no spin) can do the job: every candidate's failure.
    #[error("{0}; move the block (--block-centre, `deburr reach-map` shows where it can go) or free the spin (--task free-spin)")]
    NoConfiguration(NoConfiguration),
    /// A time step the `.trj` header (`%10.5f`) cannot carry exactly.
    #[error("--dt {dt}: the .trj header keeps the time step to 5 decimals (`%10.5f`), so it must be a multiple of 0.00001 s, at least 0.00001 s")]
    DtNotInHeader {
        /// The time step, seconds.
        dt: f64,
    },
}

/// A whole job solved offline: the good rows, in order, up to the first failing one.
pub struct Plan {
    /// The job's row count (the header of the written file).
    pub total_rows: u64,
    /// The time step, seconds.
    pub dt: f64,
    /// The joints of every good row, as solved (not yet rounded to the file's decimals).
    pub rows: Vec<Joints>,
    /// Reach solve times of the solved rows (the seed's unsolved corner rows excluded).
    pub solve: Latencies,
    /// Sum of the reach iterations of the good rows.
    pub iterations_sum: u64,
    /// Most reach iterations of one good row.
    pub iterations_max: u32,
    /// Sum of the smooth timing's polish iterations of the good rows.
    pub polish_sum: u64,
    /// Most polish iterations of one good row.
    pub polish_max: u32,
    /// Sum of the forward-kinematics evaluations of the good rows' reaches.
    pub evaluations_sum: u64,
    /// The first row whose reach failed, if one did (planning stops there).
    pub failure: Option<PlannedRow>,
    /// The free spin's closed turn every turn repeats (`None` for other tasks, or if none was
    /// found).
    pub closed_turn: Option<ClosedTurn>,
    /// The branch (and spin) the search chose (`None`: the seed profile, or a model without a
    /// closed form, planned from the job's guess).
    pub configuration: Option<Configuration>,
}

/// Refuses a time step the `.trj` header cannot carry; cheap, so a caller can ask before the
/// feed law (whose rows a fine step multiplies) is computed.
pub fn check_dt_in_header(dt: f64) -> Result<(), PlanRequestError> {
    match format!("{dt:.5}").parse::<f64>().ok() == Some(dt) {
        true => Ok(()),
        false => Err(PlanRequestError::DtNotInHeader { dt }),
    }
}

/// Solves every row of `job` on `model` (which must have passed validation), calling
/// `progress(row)` now and then (every 256 rows).
pub fn plan(
    model: &RobotModel,
    job: JobSpec,
    mut progress: impl FnMut(u64),
) -> Result<Plan, PlanRequestError> {
    let total = job.path.rows();
    if total > MAX_PLAN_ROWS {
        return Err(PlanRequestError::TooManyRows {
            rows_per_turn: job.path.rows_per_turn(),
            turn_rows: match job.path.spacing {
                Spacing::Feed(_) => format!("edges of {}", job.path.turn_rows_words()),
                _ => format!("4 x --points-per-edge {}", job.path.points_per_edge),
            },
            turns: job.path.turns,
            rows: total,
        });
    }
    check_dt_in_header(job.dt)?;
    let configuration = match job.profile {
        Profile::Seed => None,
        Profile::Exact => match search_cached(model, &job) {
            Ok(c) => Some(c),
            Err(e) => return Err(PlanRequestError::NoConfiguration(e)),
        },
    };
    let mut plan = Plan {
        total_rows: total,
        dt: job.dt,
        rows: Vec::with_capacity(total as usize),
        solve: Latencies::new(),
        iterations_sum: 0,
        iterations_max: 0,
        polish_sum: 0,
        polish_max: 0,
        evaluations_sum: 0,
        failure: None,
        closed_turn: None,
        configuration,
    };
    let planner = Planner::new(model, job);
    plan.closed_turn = planner.closed_turn().copied();
    for planned in planner {
        if !planned.is_good() {
            plan.failure = Some(planned);
            break;
        }
        if planned.solve_ns > 0 {
            plan.solve.record(planned.solve_ns);
        }
        plan.iterations_sum += planned.outcome.iterations as u64;
        plan.iterations_max = plan.iterations_max.max(planned.outcome.iterations);
        plan.polish_sum += planned.polish_iterations as u64;
        plan.polish_max = plan.polish_max.max(planned.polish_iterations);
        plan.evaluations_sum += planned.evaluations as u64;
        plan.rows.push(planned.outcome.joints);
        if planned.row % 256 == 0 {
            progress(planned.row);
        }
    }
    Ok(plan)
}

/// Iteration counts of the reaches.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Iterations {
    /// Mean over the good rows.
    pub mean: f64,
    /// Most of one row.
    pub max: u32,
    /// Mean of the smooth timing's polish after each converged reach (0 otherwise).
    pub polish_mean: f64,
    /// Most polish iterations of one row.
    pub polish_max: u32,
    /// Mean evaluations of the forward kinematics a row's reach made, its start's included
    /// (what a row costs: one where the predicted start needs no update; 0 for the seed's
    /// rows, which are not counted).
    pub evaluations_mean: f64,
}

/// The plan summary, printed by `deburr plan` and written by `--report`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PlanReport {
    /// The robot model's name.
    pub robot: String,
    /// The profile's name.
    pub profile: String,
    /// The task mode's name.
    pub task: String,
    /// Rows per edge.
    pub points_per_edge: u32,
    /// Turns.
    pub turns: u32,
    /// Time step, seconds.
    pub dt: f64,
    /// The file written.
    pub out: String,
    /// Good rows written.
    pub rows: usize,
    /// 1 if a row failed, else 0.
    pub reach_errors: usize,
    /// The row that failed.
    pub failed_row: Option<u64>,
    /// Largest position error of the rows as written, metres.
    pub max_position_error_m: f64,
    /// Mean position error, metres.
    pub mean_position_error_m: f64,
    /// Largest orientation error, radians.
    pub max_orientation_error_rad: f64,
    /// Mean orientation error, radians.
    pub mean_orientation_error_rad: f64,
    /// Reach iterations.
    pub iterations: Iterations,
    /// Largest joint step as a fraction of max speed x dt.
    pub max_speed_ratio: f64,
    /// Largest acceleration / limit at the plan's dt (second differences).
    pub max_accel_ratio: f64,
    /// Largest jerk / limit at the plan's dt (third differences).
    pub max_jerk_ratio: f64,
    /// Velocity, acceleration and jerk ratios at the plan's dt, per joint, with the rows.
    pub ratios: RatioSet,
    /// The same after C2 interpolation at the servo cycles (8 and 4 ms).
    pub servo: Vec<RatioSet>,
    /// The timing law of the rows.
    pub timing: TimingSummary,
    /// Feed-timed plans: the tool's feed by FK of the rows, and where it is below the command.
    pub feed: Option<FeedReport>,
    /// Smallest distance to either limit per joint, radians.
    pub joint_limit_margin_rad: [f64; 6],
    /// The same margins, under the name issue 14 gives them.
    pub min_joint_margin_rad: [f64; 6],
    /// Largest speed of each joint over one step, degrees per second.
    pub peak_joint_speed_deg_s: [f64; 6],
    /// The spin about the tool axis the rows use (free spin only).
    pub spin: Option<SpinUsed>,
    /// The closed turn every turn repeats (free spin only).
    pub closed_turn: Option<ClosedTurnReport>,
    /// The IK branch (and spin) the search chose, with every candidate's figures or failure.
    pub configuration: Option<Configuration>,
    /// Reach solve times, ns.
    pub solve_ns: LatencySummary,
    /// Everything the path check found.
    pub trajectory: TrajectoryStats,
    /// The collision check (set by the caller that ran it).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub clearance: Option<crate::offline::ClearanceReport>,
}

/// What the plan report says of the free spin's closed turn.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ClosedTurnReport {
    /// Joints every turn starts with, radians.
    pub start_rad: [f64; 6],
    /// Largest joint difference between that start and the one a further turn would reach, rad.
    pub closure_rad: f64,
    /// Turns the planner's search planned to find it.
    pub search_turns: u32,
}

impl From<&ClosedTurn> for ClosedTurnReport {
    fn from(c: &ClosedTurn) -> Self {
        ClosedTurnReport {
            start_rad: std::array::from_fn(|i| c.start[i]),
            closure_rad: c.closure_rad,
            search_turns: c.search_turns,
        }
    }
}

/// Why a plan that was written must not be used.
#[derive(Debug, thiserror::Error)]
pub enum PlanFault {
    /// A row's reach failed.
    #[error("row {} (turn {}, edge {}, index {}) failed: {} after {} iterations, position error {:.3e} m, orientation error {:.3e} rad; {out} holds only the {good} good rows before it (its header keeps the job's {total} rows, so it does not pass for a complete plan)",
        .row.row, .row.place.turn, .row.place.edge, .row.place.index_in_edge,
        .row.outcome.status, .row.outcome.iterations, .row.outcome.position_error,
        .row.outcome.orientation_error)]
    ReachFailed {
        /// The failed row.
        row: Box<PlannedRow>,
        /// The file written.
        out: String,
        /// Good rows in it.
        good: usize,
        /// The job's rows.
        total: u64,
    },
    /// The rows ask a joint for more acceleration or jerk than its limit, at the plan's dt or
    /// interpolated at a servo cycle.
    #[error("the plan asks more of the joints than their limits: {violations}; {out} is written but must not be streamed: use the feed timing (the default, a lower --feed-mm-s), or with --timing smooth more --points-per-edge, or a longer --dt")]
    OverLimits {
        /// The worst velocity, acceleration and jerk ratio above 1, in words.
        violations: String,
        /// The file written.
        out: String,
    },
    /// A step is faster than a joint's speed limit at the plan's dt.
    #[error("the plan is too fast for its dt of {dt} s: joint {} steps {ratio:.2} x its max speed x dt into row {row} ({steps} steps in all); {out} is written but must not be streamed at this dt: use more --points-per-edge or a longer --dt", .joint + 1)]
    TooFast {
        /// The time step, seconds.
        dt: f64,
        /// 0-based joint.
        joint: usize,
        /// Largest step over max speed x dt.
        ratio: f64,
        /// The step's later row.
        row: usize,
        /// Steps over the limit.
        steps: usize,
        /// The file written.
        out: String,
    },
}

impl Plan {
    /// Writes the rows to `path` (atomically when complete); a failed plan's header keeps the
    /// job's row count.
    pub fn write(&self, path: &Path) -> Result<(), TrjError> {
        if self.failure.is_none() {
            return trj::write_file(path, self.dt, &self.rows);
        }
        let mut text = trj::format_header(self.total_rows as usize, self.dt);
        for q in &self.rows {
            trj::push_row(&mut text, q);
        }
        std::fs::write(path, text).map_err(|source| TrjError::Write {
            origin: path.display().to_string(),
            source,
        })
    }

    /// The summary of the plan of `job` on `model` written to `out`: the path check of the
    /// angles as written (nine decimals) against the job's path and the reach's tolerances.
    pub fn report(&self, model: &RobotModel, job: &JobSpec, out: &Path) -> PlanReport {
        let written: Vec<Joints> = self.rows.iter().map(trj::as_written).collect();
        let check_layout = job.path_for(model);
        let check = PathCheck::new(
            model,
            check_layout,
            job.reach.task,
            Tolerances::from(&job.reach),
        );
        let stats = trajectory_stats(model, &written, job.dt, Some(&check));
        let motion = motion_check(model, &written, job.dt);
        let mean = |sum: u64| {
            if self.rows.is_empty() {
                0.0
            } else {
                sum as f64 / self.rows.len() as f64
            }
        };
        PlanReport {
            robot: model.name.clone(),
            profile: job.profile.to_string(),
            task: job.reach.task.to_string(),
            points_per_edge: job.path.points_per_edge,
            turns: job.path.turns,
            dt: job.dt,
            out: out.display().to_string(),
            rows: self.rows.len(),
            reach_errors: self.failure.is_some() as usize,
            failed_row: self.failure.map(|f| f.row),
            max_position_error_m: stats.max_position_error_m,
            mean_position_error_m: stats.mean_position_error_m,
            max_orientation_error_rad: stats.max_orientation_error_rad,
            mean_orientation_error_rad: stats.mean_orientation_error_rad,
            iterations: Iterations {
                mean: mean(self.iterations_sum),
                max: self.iterations_max,
                polish_mean: mean(self.polish_sum),
                polish_max: self.polish_max,
                evaluations_mean: mean(self.evaluations_sum),
            },
            max_speed_ratio: stats.max_speed_ratio,
            max_accel_ratio: motion.at_dt.max_accel_ratio,
            max_jerk_ratio: motion.at_dt.max_jerk_ratio,
            ratios: motion.at_dt,
            servo: motion.servo,
            timing: job.timing_summary(model),
            feed: feed_report(model, &written, job.dt, &check_layout),
            joint_limit_margin_rad: stats.joint_limit_margin_rad,
            min_joint_margin_rad: stats.joint_limit_margin_rad,
            peak_joint_speed_deg_s: stats.peak_joint_speed_deg_s,
            spin: stats.spin,
            closed_turn: self.closed_turn.as_ref().map(ClosedTurnReport::from),
            configuration: self.configuration.clone(),
            solve_ns: self.solve.summary(),
            trajectory: stats,
            clearance: None,
        }
    }

    /// Whether the written plan may be used: every row solved, every step within the speeds,
    /// every acceleration and jerk within the limits (at dt and interpolated).
    pub fn verdict(&self, report: &PlanReport) -> Result<(), PlanFault> {
        if let Some(row) = self.failure {
            return Err(PlanFault::ReachFailed {
                row: Box::new(row),
                out: report.out.clone(),
                good: self.rows.len(),
                total: self.total_rows,
            });
        }
        if report.max_speed_ratio > 1.0 {
            let (row, joint) = report.trajectory.max_speed_at;
            return Err(PlanFault::TooFast {
                dt: self.dt,
                joint,
                ratio: report.max_speed_ratio,
                row,
                steps: report.trajectory.speed_violations,
                out: report.out.clone(),
            });
        }
        let (violations, _) = motion_summary(&report.ratios, &report.servo);
        if !violations.is_empty() {
            return Err(PlanFault::OverLimits {
                violations: violations.join(", "),
                out: report.out.clone(),
            });
        }
        Ok(())
    }
}

impl PlanReport {
    /// The summary as `deburr plan` prints it.
    pub fn text(&self) -> String {
        let margins: Vec<String> = self
            .joint_limit_margin_rad
            .iter()
            .map(|m| format!("{m:.3}"))
            .collect();
        let speeds: Vec<String> = self
            .peak_joint_speed_deg_s
            .iter()
            .map(|v| format!("{v:.1}"))
            .collect();
        let mut free_spin = String::new();
        if let Some(spin) = &self.spin {
            free_spin.push_str(&format!(
                "  spin used               {:.1} .. {:.1} deg about the tool axis from the path's spin reference, at most {:.1} deg/s\n",
                spin.min_deg, spin.max_deg, spin.peak_rate_deg_s
            ));
        }
        if let Some(c) = &self.configuration {
            let chosen = c.candidates.iter().find(|k| k.branch == c.branch);
            let able = c.candidates.iter().filter(|k| k.failure.is_none()).count();
            free_spin.push_str(&format!(
                "  branch                  {} of the {able} that can do the job ({} searched{}){}\n",
                chosen.map_or_else(|| c.branch.to_string(), |k| k.to_string()),
                c.candidates.len(),
                if c.closed_form {
                    ""
                } else {
                    " by a numerical multi-start: the model has no closed form"
                },
                if c.spin.is_active() {
                    ", the spin searched with it"
                } else {
                    ""
                }
            ));
        }
        free_spin.push_str(&format!("  {}\n", singularity_line(&self.trajectory)));
        if let Some(c) = &self.closed_turn {
            free_spin.push_str(&format!(
                "  closed turn             every turn starts alike; closure {:.1e} rad (found in {} search turns)\n",
                c.closure_rad, c.search_turns
            ));
        } else if self.task == TaskMode::FreeSpin.to_string() {
            free_spin.push_str(
                "  closed turn             none found: each turn starts where the last ended\n",
            );
        }
        let mut polish_and_cost = if self.iterations.polish_max > 0 {
            format!(
                "  (+ polish mean {:.2}  max {})",
                self.iterations.polish_mean, self.iterations.polish_max
            )
        } else {
            String::new()
        };
        if self.iterations.evaluations_mean > 0.0 {
            polish_and_cost.push_str(&format!(
                "  evaluations a row {:.3}",
                self.iterations.evaluations_mean
            ));
        }
        let t = &self.timing;
        let mut motion = match (t.ramp_s, t.cruise_feed_m_s) {
            _ if t.law == "feed" => format!(
                "  timing                  feed-timed: at rest at each corner, time-optimal under the joints' limits where the path is, edges of {} rows, jerk windows {} s\n",
                t.edge_rows.unwrap_or_default().map(|r| r.to_string()).join(" + "),
                t.jerk_window_s.unwrap_or_default().map(|w| format!("{w:.3}")).join(" ")
            ),
            (Some(ramp), Some(feed)) => format!(
                "  timing                  smooth: at rest at each corner, ramps of {ramp:.3} s ({:.1} rows), cruise feed {feed:.4} m/s\n",
                ramp / self.dt
            ),
            _ => format!(
                "  timing                  {}: equal x-y steps, mean feed {:.4} m/s (full feed at the corners)\n",
                t.law, t.mean_feed_m_s
            ),
        };
        motion.push_str(&format!(
            "  motion at dt {:<4} ms    {}\n",
            self.ratios.cycle_ms,
            self.ratios.line()
        ));
        for servo in &self.servo {
            motion.push_str(&format!(
                "  motion at {:<4} ms       {}\n",
                servo.cycle_ms,
                servo.line()
            ));
        }
        for line in self.feed.iter().flat_map(FeedReport::lines) {
            motion.push_str(&format!("  {line}\n"));
        }
        let s = &self.solve_ns;
        format!(
            "plan of {} ({} profile, {} task): {} rows written to {}\n\
             \x20 reach errors            {}\n\
             \x20 position error          max {:.3e} m   mean {:.3e} m (by FK of the angles as written)\n\
             \x20 orientation error       max {:.3e} rad mean {:.3e} rad\n\
             \x20 iterations              mean {:.2}  max {}{polish_and_cost}\n\
             \x20 largest joint step      {:.3} of max speed x dt (joint {}, row {})\n\
             {motion}\
             \x20 joint limit margin rad  {}\n\
             \x20 peak joint speed deg/s  {}\n\
             {free_spin}\
             \x20 reach solve time ns     p50 {}  p99 {}  p99.9 {}  max {}\n",
            self.robot,
            self.profile,
            self.task,
            self.rows,
            self.out,
            self.reach_errors,
            self.max_position_error_m,
            self.mean_position_error_m,
            self.max_orientation_error_rad,
            self.mean_orientation_error_rad,
            self.iterations.mean,
            self.iterations.max,
            self.max_speed_ratio,
            self.trajectory.max_speed_at.1 + 1,
            self.trajectory.max_speed_at.0,
            margins.join("  "),
            speeds.join("  "),
            s.p50,
            s.p99,
            s.p999,
            s.max
        )
    }
}

#[cfg(test)]
#[path = "plan_tests.rs"]
mod tests;
