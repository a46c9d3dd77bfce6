//! The soak verdict: after a whole streamed job, the checks an operator runs before a real robot
//! moves (every setpoint consumed once and in order, no underrun, forward kinematics of every
//! consumed setpoint within the tolerances of its target, the commanded motion within every
//! joint's speed, acceleration and jerk limits, resident memory flat), each with its figure,
//! and the JSON soak report.

use super::stream::{ControllerReport, ReporterTotals};
use crate::job::check::{PathCheck, SpinTrack, Tolerances};
use crate::job::JobSpec;
use crate::kinematics::RobotModel;
use serde::{Deserialize, Serialize};

/// Largest growth (or shrink) of the controller's resident memory from the first setpoint of the
/// second turn to the end of the run that still counts as flat, bytes.
pub const RSS_FLAT_BYTES: u64 = 1 << 20;

/// One check of the verdict.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SoakCheck {
    /// Short name, e.g. `in order`.
    pub name: String,
    /// Whether it passed.
    pub passed: bool,
    /// The figure behind the verdict, in words.
    pub figure: String,
}

/// The whole verdict: every check passed or not.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SoakVerdict {
    /// All checks passed.
    pub passed: bool,
    /// The checks in the order they are printed.
    pub checks: Vec<SoakCheck>,
}

impl SoakVerdict {
    /// The verdict table as printed at the end of `deburr soak`.
    pub fn table(&self) -> String {
        let width = self
            .checks
            .iter()
            .map(|c| c.name.len())
            .max()
            .unwrap_or(0)
            .max("check".len());
        let mut s = format!("{:<width$}  {:<6} figure\n", "check", "result");
        for c in &self.checks {
            let result = if c.passed { "PASS" } else { "FAIL" };
            s.push_str(&format!("{:<width$}  {:<6} {}\n", c.name, result, c.figure));
        }
        let failed = self.checks.iter().filter(|c| !c.passed).count();
        if self.passed {
            s.push_str(&format!(
                "soak verdict: PASS ({} checks)\n",
                self.checks.len()
            ));
        } else {
            s.push_str(&format!(
                "soak verdict: FAIL ({failed} of {} checks failed)\n",
                self.checks.len()
            ));
        }
        s
    }
}

/// The JSON written by `deburr soak --report`: the job, the verdict and the controller's report.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SoakReport {
    /// `PASS` or `FAIL`.
    pub verdict: String,
    /// Whether every check passed.
    pub passed: bool,
    /// The checks with their figures.
    pub checks: Vec<SoakCheck>,
    /// Rows in the job.
    pub total_rows: u64,
    /// Rows in a turn (4 x points_per_edge, or the feed law's).
    pub rows_per_turn: u64,
    /// The feed the rows are timed by, mm/s (the feed timing); `None`: points_per_edge rows.
    pub feed_mm_s: Option<f64>,
    /// Rows per edge of the smooth and uniform timings and the seed profile (unused by the feed's).
    pub points_per_edge: u32,
    /// Turns around the block.
    pub turns: u32,
    /// The controller's tick period, ms.
    pub period_ms: f64,
    /// How the planner process ended, in words.
    pub planner_exit: String,
    /// The controller's own report.
    pub controller: ControllerReport,
}

impl SoakReport {
    /// The report of a soak of `job` that ended with `verdict`.
    pub fn new(
        job: &JobSpec,
        verdict: &SoakVerdict,
        planner_exit: &str,
        controller: &ControllerReport,
    ) -> Self {
        SoakReport {
            verdict: if verdict.passed { "PASS" } else { "FAIL" }.to_string(),
            passed: verdict.passed,
            checks: verdict.checks.clone(),
            total_rows: job.path.rows(),
            rows_per_turn: job.path.rows_per_turn(),
            feed_mm_s: job.feed_mm_s(),
            points_per_edge: job.path.points_per_edge,
            turns: job.path.turns,
            period_ms: controller.period_ns as f64 / 1e6,
            planner_exit: planner_exit.to_string(),
            controller: controller.clone(),
        }
    }
}

/// How the planner process ended, as the soak saw it.
#[derive(Clone, Debug, PartialEq)]
pub enum PlannerExit {
    /// It exited 0 after the controller consumed the end of the job.
    Success,
    /// It ended otherwise; the words say how.
    Failed(String),
}

/// Judges a finished (or failed) streamed run of `job` on `model`: the controller's `report`
/// and the reporter's `totals` (consumed sequence numbers and rows), and the planner's exit.
pub fn judge(
    model: &RobotModel,
    job: &JobSpec,
    report: &ControllerReport,
    totals: &ReporterTotals,
    planner: &PlannerExit,
) -> SoakVerdict {
    let checks = vec![
        check_finished(report, planner),
        check_in_order(job.path.rows(), &totals.seqs),
        check_underruns(report),
        check_targets(model, job, totals),
        check_commanded_motion(report),
        check_memory(report),
    ];
    SoakVerdict {
        passed: checks.iter().all(|c| c.passed),
        checks,
    }
}

fn check(name: &str, passed: bool, figure: String) -> SoakCheck {
    SoakCheck {
        name: name.to_string(),
        passed,
        figure,
    }
}

fn check_finished(report: &ControllerReport, planner: &PlannerExit) -> SoakCheck {
    let planner_words = match planner {
        PlannerExit::Success => "the planner exited 0".to_string(),
        PlannerExit::Failed(how) => format!("the planner {how}"),
    };
    check(
        "job finished",
        report.finished && report.counts.rejected == 0 && *planner == PlannerExit::Success,
        format!(
            "{}; rejected {}; {planner_words}",
            report.ending, report.counts.rejected
        ),
    )
}

/// Every sequence number 0..total consumed exactly once, in order.
fn check_in_order(total: u64, seqs: &[u64]) -> SoakCheck {
    let first_wrong = seqs
        .iter()
        .zip(0u64..)
        .find(|(seq, i)| **seq != *i)
        .map(|(seq, i)| (i, *seq));
    let consumed = seqs.len() as u64;
    let figure = match first_wrong {
        Some((i, seq)) => format!(
            "consumed {consumed} of {total}; setpoint #{i} consumed was seq {seq}, expected seq {i}"
        ),
        None if consumed == total => {
            format!(
                "consumed {consumed} of {total}: seq 0 .. {} once each, in order",
                total.saturating_sub(1)
            )
        }
        None if consumed < total => format!(
            "consumed {consumed} of {total}: seq {consumed} .. {} were never consumed",
            total - 1
        ),
        None => format!("consumed {consumed}, more than the job's {total} rows"),
    };
    check(
        "once, in order",
        first_wrong.is_none() && consumed == total,
        figure,
    )
}

fn check_underruns(report: &ControllerReport) -> SoakCheck {
    check(
        "no underrun",
        report.counts.underruns == 0,
        format!(
            "{} underruns in {} ticks ({} skipped ticks)",
            report.counts.underruns, report.counts.ticks, report.counts.skipped_ticks
        ),
    )
}

/// The commanded record's ratios at the tick and after interpolation at 8 and 4 ms.
fn check_commanded_motion(report: &ControllerReport) -> SoakCheck {
    let m = &report.motion;
    let figure = match &m.commanded {
        Some(c) => {
            let worst = |pick: fn(&crate::motion::RatioSet) -> f64| {
                std::iter::once(&c.at_dt)
                    .chain(&c.servo)
                    .map(pick)
                    .fold(0.0, f64::max)
            };
            format!(
                "{} ticks: largest speed {:.3}, acceleration {:.3}, jerk {:.3} of the limits (at {} ms and 8/4 ms); {} held, {} slowed",
                m.commanded_ticks,
                worst(|s| s.max_speed_ratio),
                worst(|s| s.max_accel_ratio),
                worst(|s| s.max_jerk_ratio),
                c.at_dt.cycle_ms,
                m.held_ticks,
                m.slowed_ticks
            )
        }
        None => "nothing commanded".to_string(),
    };
    check(
        "commanded motion within the limits",
        m.commanded.is_some() && m.within_limits(),
        figure,
    )
}

/// Forward kinematics of every consumed row against the target of its sequence number.
fn check_targets(model: &RobotModel, job: &JobSpec, totals: &ReporterTotals) -> SoakCheck {
    let path_check = PathCheck::new(
        model,
        job.path_for(model),
        job.reach.task,
        Tolerances::from(&job.reach),
    );
    let tol = path_check.tolerances();
    let mut worst_p = (0.0f64, 0u64);
    let mut worst_o = (0.0f64, 0u64);
    let mut outside = 0u64;
    let mut first_outside = None;
    let mut spin = SpinTrack::default();
    for (seq, q) in totals.seqs.iter().zip(&totals.rows) {
        if let Some(angle) = path_check.spin(*seq, q) {
            spin.record(angle, job.dt);
        }
        let e = path_check.error(*seq, q);
        let (p, o) = (e.position_m, e.orientation_rad);
        // NaN never passes: the tolerances admit no NaN error.
        if !tol.admit(&e) {
            outside += 1;
            first_outside.get_or_insert(*seq);
        }
        // A NaN error becomes the worst (and stays it), so the figure shows it.
        if p > worst_p.0 || (p.is_nan() && !worst_p.0.is_nan()) {
            worst_p = (p, *seq);
        }
        if o > worst_o.0 || (o.is_nan() && !worst_o.0.is_nan()) {
            worst_o = (o, *seq);
        }
    }
    let n = totals.seqs.len().min(totals.rows.len());
    let mut figure = format!(
        "{n} rows: worst position error {:.3e} m (seq {}) of {:.0e} m, worst orientation error {:.3e} rad (seq {}) of {:.0e} rad",
        worst_p.0, worst_p.1, tol.position_m, worst_o.0, worst_o.1, tol.orientation_rad
    );
    if let Some(used) = spin.used() {
        figure.push_str(&format!(
            " (free spin: tool point and tool axis compared; spin used {:.1} .. {:.1} deg from the path's spin reference)",
            used.min_deg, used.max_deg
        ));
    }
    if let Some(seq) = first_outside {
        figure.push_str(&format!("; {outside} rows outside, the first at seq {seq}"));
    }
    if n == 0 {
        figure = "no setpoint was consumed".to_string();
    }
    check("on target", n > 0 && outside == 0, figure)
}

fn check_memory(report: &ControllerReport) -> SoakCheck {
    let rss = &report.rss_bytes;
    let mib = |b: u64| b as f64 / (1u64 << 20) as f64;
    match rss.after_first_turn {
        None => check(
            "memory flat",
            false,
            "no resident-memory sample after the first turn (the second turn was never reached)"
                .to_string(),
        ),
        Some(after) => {
            let growth = rss.at_end as i64 - after as i64;
            check(
                "memory flat",
                growth.unsigned_abs() <= RSS_FLAT_BYTES,
                format!(
                    "resident {:.2} MiB after the first turn, {:.2} MiB at the end ({:+.3} MiB, limit +/- {:.0} MiB; max {:.2} MiB)",
                    mib(after),
                    mib(rss.at_end),
                    growth as f64 / (1u64 << 20) as f64,
                    mib(RSS_FLAT_BYTES),
                    mib(rss.max)
                ),
            )
        }
    }
}

/// The distance from `p` to the nearest of the path's four edge curves (each a circle: the
/// sphere cut by the plane of one side of the square), m.
pub fn distance_to_edges(path: &crate::job::BlockPath, p: &nalgebra::Vector3<f64>) -> f64 {
    let [cx, cy, cz] = path.centre;
    let h = path.half_width;
    let rc = (path.radius * path.radius - h * h).sqrt();
    let mut best = f64::INFINITY;
    for (axis, side) in [(0, -h), (0, h), (1, -h), (1, h)] {
        let (normal, a, b) = if axis == 0 {
            (p.x - (cx + side), p.y - cy, p.z - cz)
        } else {
            (p.y - (cy + side), p.x - cx, p.z - cz)
        };
        let in_plane = (a * a + b * b).sqrt() - rc;
        best = best.min((normal * normal + in_plane * in_plane).sqrt());
    }
    best
}

/// The robot checks of `soak --robot-sim`, from the emulator's report and record (`approach`:
/// the link's approach cycles, at the start of the record) and the link's own ending.
pub fn robot_checks(
    model: &RobotModel,
    job: &JobSpec,
    sim_report: &serde_json::Value,
    record: Option<&[crate::kinematics::Joints]>,
    approach: usize,
    link_finished: bool,
) -> Vec<SoakCheck> {
    let faults = sim_report["faults"]
        .as_array()
        .map_or(usize::MAX, |f| f.len());
    let mut checks = vec![SoakCheck {
        name: "robot: no fault".into(),
        passed: faults == 0,
        // A late cycle is the host's, not the robot's: it explains a fault without being one.
        figure: format!(
            "faults {}; emulator cycles started late {}",
            sim_report["faults"], sim_report["late_cycles"]
        ),
    }];
    let worst = record.map(|rows| {
        rows.iter()
            .skip(approach)
            .map(|q| distance_to_edges(&job.path, &crate::kinematics::forward(model, q).position))
            .fold(0.0, f64::max)
    });
    checks.push(SoakCheck {
        name: "robot: on the path".into(),
        passed: worst.is_some_and(|w| w <= 1e-4),
        figure: match worst {
            Some(w) => format!("every executed pose within {w:.2e} m of the edges (limit 1e-4 m)"),
            None => "no record from the emulator".into(),
        },
    });
    let ratios: Vec<f64> = ["velocity", "acceleration", "jerk"]
        .iter()
        .map(|k| sim_report["max_ratio"][k].as_f64().unwrap_or(f64::INFINITY))
        .collect();
    checks.push(SoakCheck {
        name: "robot: within limits".into(),
        passed: ratios.iter().all(|r| *r <= 1.0),
        figure: format!(
            "max ratio velocity {:.3} acceleration {:.3} jerk {:.3}",
            ratios[0], ratios[1], ratios[2]
        ),
    });
    let finished = sim_report["finished"] == true && link_finished;
    checks.push(SoakCheck {
        name: "robot: job finished".into(),
        passed: finished,
        figure: format!(
            "robot executed {} of {} commands, last-data {}",
            sim_report["executed"], sim_report["commands"], sim_report["finished"]
        ),
    });
    checks
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn in_order_names_the_first_wrong_setpoint() {
        assert!(check_in_order(3, &[0, 1, 2]).passed);
        let c = check_in_order(4, &[0, 1, 3]);
        assert!(!c.passed);
        assert!(c.figure.contains("#2 consumed was seq 3"), "{}", c.figure);
        let c = check_in_order(4, &[0, 1]);
        assert!(
            !c.passed && c.figure.contains("seq 2 .. 3 were never consumed"),
            "{}",
            c.figure
        );
        let c = check_in_order(2, &[0, 0]);
        assert!(!c.passed, "{}", c.figure);
    }

    #[test]
    fn memory_check_needs_a_sample_and_flatness() {
        let mut r = ControllerReport::default();
        assert!(!check_memory(&r).passed);
        r.rss_bytes.after_first_turn = Some(10 << 20);
        r.rss_bytes.at_end = (10 << 20) + RSS_FLAT_BYTES;
        assert!(check_memory(&r).passed);
        r.rss_bytes.at_end += 1;
        let c = check_memory(&r);
        assert!(!c.passed, "{}", c.figure);
    }

    #[test]
    fn the_table_says_fail_when_one_check_fails() {
        let v = SoakVerdict {
            passed: false,
            checks: vec![
                check("a", true, "fine".into()),
                check("bbb", false, "3 underruns".into()),
            ],
        };
        let t = v.table();
        assert!(t.contains("bbb    FAIL   3 underruns"), "{t}");
        assert!(
            t.contains("soak verdict: FAIL (1 of 2 checks failed)"),
            "{t}"
        );
    }

    #[test]
    fn the_robot_checks_fail_on_a_fault_a_pose_off_the_path_a_ratio_over_one_or_no_finish() {
        let model = RobotModel::m16ib();
        let job = JobSpec::default();
        let rows: Vec<crate::kinematics::Joints> = crate::job::Planner::new(&model, job)
            .take(50)
            .map(|r| r.outcome.joints)
            .collect();
        let good = serde_json::json!({
            "faults": [], "finished": true, "executed": 50, "commands": 50,
            "max_ratio": {"velocity": 0.2, "acceleration": 0.3, "jerk": 0.5}
        });
        let checks = robot_checks(&model, &job, &good, Some(&rows), 0, true);
        assert!(checks.iter().all(|c| c.passed), "{checks:?}");
        let mut bad = good.clone();
        bad["faults"] = serde_json::json!([{"code": "MOTN-611", "cycle": 3, "detail": "J4"}]);
        bad["max_ratio"]["jerk"] = serde_json::json!(1.2);
        bad["finished"] = serde_json::json!(false);
        let mut off = rows.clone();
        off[10][1] += 0.01;
        let checks = robot_checks(&model, &job, &bad, Some(&off), 0, true);
        assert_eq!(checks.iter().filter(|c| !c.passed).count(), 4, "{checks:?}");
        // The approach at the start of the record is not on the path and is skipped.
        let checks = robot_checks(&model, &job, &good, Some(&off), 11, true);
        assert!(checks[1].passed, "{checks:?}");
        let checks = robot_checks(&model, &job, &good, None, 0, false);
        assert!(!checks[1].passed && !checks[3].passed, "{checks:?}");
    }
}
