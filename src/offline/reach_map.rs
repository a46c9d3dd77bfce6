//! `deburr reach-map` as a library call: for every block centre of a grid, whether the job plans
//! there (the branch and spin search, the plan, its verdict), why not (the row, the joint, the
//! reason), and how well (the worst speed, acceleration or jerk ratio at dt and at the servo
//! cycles, the smallest joint margin, the wrist's distance from its singularity).

use super::plan::{plan, PlanRequestError};
use crate::job::{JobSpec, NoConfiguration};
use crate::kinematics::RobotModel;
use serde::Serialize;
use std::path::Path;

/// One axis of the grid: from `start` to `end` (included) in steps of `step`, metres.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct GridAxis {
    /// First value, metres.
    pub start: f64,
    /// Last value, metres (included when the steps land on it).
    pub end: f64,
    /// Step, metres (above 0).
    pub step: f64,
}

/// The most grid points one map plans.
pub const MAX_GRID_POINTS: usize = 10_000;

impl GridAxis {
    /// Parses `A:B:STEP` (metres); a single number is an axis of one value.
    pub fn parse(text: &str) -> Result<GridAxis, String> {
        let parts: Vec<&str> = text.split(':').map(str::trim).collect();
        let numbers: Option<Vec<f64>> = parts.iter().map(|p| p.parse::<f64>().ok()).collect();
        let bad = || {
            format!(
                "{text:?} is not a grid axis: give START:END:STEP in metres (STEP above 0, END at or above START), e.g. 0.9:1.25:0.0875, or one number"
            )
        };
        let numbers = numbers.ok_or_else(bad)?;
        let axis = match numbers.as_slice() {
            [v] => GridAxis {
                start: *v,
                end: *v,
                step: 1.0,
            },
            [a, b, s] => GridAxis {
                start: *a,
                end: *b,
                step: *s,
            },
            _ => return Err(bad()),
        };
        let finite = [axis.start, axis.end, axis.step]
            .iter()
            .all(|v| v.is_finite());
        if !finite || axis.step <= 0.0 || axis.end < axis.start {
            return Err(bad());
        }
        Ok(axis)
    }

    /// The axis's values.
    pub fn values(&self) -> Vec<f64> {
        let n = ((self.end - self.start) / self.step + 1e-9).floor() as usize + 1;
        (0..n).map(|i| self.start + i as f64 * self.step).collect()
    }
}

/// What the map found at one block centre.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ReachPoint {
    /// The block's sphere centre, metres.
    pub centre: [f64; 3],
    /// Its distance from joint 1's axis, metres.
    pub radius_m: f64,
    /// Whether the job plans there and its plan passes every check.
    pub plans: bool,
    /// Why not, in words (the search's every candidate, or the plan's fault).
    pub why_not: Option<String>,
    /// The chosen branch's index.
    pub branch: Option<u8>,
    /// Largest speed, acceleration or jerk ratio at dt and at the servo cycles.
    pub worst_ratio: Option<f64>,
    /// Smallest distance of a joint to its limits, radians.
    pub min_margin_rad: Option<f64>,
    /// Joint 5's smallest distance from the wrist singularity, degrees.
    pub min_wrist_deg: Option<f64>,
    /// Largest Jacobian condition number.
    pub max_condition: Option<f64>,
}

/// A whole map: the model, the task and every grid point.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ReachMap {
    /// The robot model's name.
    pub robot: String,
    /// The task's name.
    pub task: String,
    /// The grid's axes.
    pub axes: [GridAxis; 3],
    /// Every point, x fastest, then y, then z.
    pub points: Vec<ReachPoint>,
}

/// Why a map cannot be made.
#[derive(Debug, thiserror::Error)]
pub enum ReachMapError {
    /// Too many grid points.
    #[error("the grid has {points} points; a reach map plans each one and accepts at most {MAX_GRID_POINTS}: use larger steps")]
    TooLarge {
        /// Points asked for.
        points: usize,
    },
}

/// The shortest account of a search's refusal: each candidate's failure, one a line.
fn why_no_configuration(e: &NoConfiguration) -> String {
    match e {
        NoConfiguration::Unreachable { candidates, .. } => candidates
            .iter()
            .map(|c| c.to_string())
            .collect::<Vec<_>>()
            .join("; "),
    }
}

/// Plans `job` on `model` at every centre of the grid `axes`, calling `progress(done, total)`
/// after each.
pub fn reach_map(
    model: &RobotModel,
    job: &JobSpec,
    axes: [GridAxis; 3],
    mut progress: impl FnMut(usize, usize),
) -> Result<ReachMap, ReachMapError> {
    let [xs, ys, zs] = axes.map(|a| a.values());
    let total = xs.len() * ys.len() * zs.len();
    if total > MAX_GRID_POINTS {
        return Err(ReachMapError::TooLarge { points: total });
    }
    let mut points = Vec::with_capacity(total);
    for &z in &zs {
        for &y in &ys {
            for &x in &xs {
                let mut here = *job;
                here.path.centre = [x, y, z];
                points.push(map_point(model, here));
                progress(points.len(), total);
            }
        }
    }
    Ok(ReachMap {
        robot: model.name.clone(),
        task: job.reach.task.to_string(),
        axes,
        points,
    })
}

/// The map's entry for one job.
fn map_point(model: &RobotModel, job: JobSpec) -> ReachPoint {
    let centre = job.path.centre;
    let mut point = ReachPoint {
        centre,
        radius_m: centre[0].hypot(centre[1]),
        plans: false,
        why_not: None,
        branch: None,
        worst_ratio: None,
        min_margin_rad: None,
        min_wrist_deg: None,
        max_condition: None,
    };
    if let Err(e) = job.validate() {
        point.why_not = Some(e.to_string());
        return point;
    }
    let planned = match plan(model, job, |_| {}) {
        Ok(p) => p,
        Err(PlanRequestError::NoConfiguration(e)) => {
            point.why_not = Some(why_no_configuration(&e));
            return point;
        }
        Err(e) => {
            point.why_not = Some(e.to_string());
            return point;
        }
    };
    let report = planned.report(model, &job, Path::new("-"));
    point.branch = planned.configuration.as_ref().map(|c| c.branch);
    let ratios = std::iter::once(&report.ratios).chain(&report.servo);
    point.worst_ratio = Some(
        ratios
            .flat_map(|r| [r.max_speed_ratio, r.max_accel_ratio, r.max_jerk_ratio])
            .fold(0.0, f64::max),
    );
    point.min_margin_rad = Some(
        report
            .joint_limit_margin_rad
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min),
    );
    point.min_wrist_deg = report.trajectory.min_wrist_clearance_deg;
    point.max_condition = Some(report.trajectory.max_condition_number);
    match planned.verdict(&report) {
        Ok(()) if report.trajectory.first_singular_row.is_none() => point.plans = true,
        Ok(()) => {
            point.why_not = Some(format!(
                "row {} near a singularity (Jacobian condition {:.1})",
                report.trajectory.max_condition_row, report.trajectory.max_condition_number
            ))
        }
        Err(fault) => point.why_not = Some(fault.to_string()),
    }
    point
}

impl ReachMap {
    /// The map as text: one line a grid point.
    pub fn text(&self) -> String {
        let mut out = format!(
            "reach map of {} ({} task): {} block centres, {} plan\n",
            self.robot,
            self.task,
            self.points.len(),
            self.points.iter().filter(|p| p.plans).count()
        );
        out.push_str(
            "  centre x,y,z m          from J1 m  plans  branch  worst ratio  margin rad  wrist deg  condition  why not\n",
        );
        for p in &self.points {
            let f = |v: Option<f64>, d: usize| v.map_or("-".to_string(), |v| format!("{v:.d$}"));
            out.push_str(&format!(
                "  {:>6.3},{:>6.3},{:>6.3}    {:>6.3}     {:<5}  {:>6}  {:>11}  {:>10}  {:>9}  {:>9}  {}\n",
                p.centre[0],
                p.centre[1],
                p.centre[2],
                p.radius_m,
                if p.plans { "yes" } else { "no" },
                p.branch.map_or("-".into(), |b| b.to_string()),
                f(p.worst_ratio, 3),
                f(p.min_margin_rad, 3),
                f(p.min_wrist_deg, 1),
                f(p.max_condition, 1),
                p.why_not.as_deref().map_or(String::new(), |w| w.chars().take(160).collect()),
            ));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_axes_parse_and_bad_ones_say_what_is_accepted() {
        let a = GridAxis::parse("0.9:1.25:0.0875").unwrap();
        assert_eq!(a.values().len(), 5);
        assert!((a.values()[4] - 1.25).abs() < 1e-12);
        assert_eq!(GridAxis::parse("0.3").unwrap().values(), vec![0.3]);
        for bad in ["1:0:0.1", "0:1:0", "0:1", "a:b:c", "0:1:-1", "0:inf:1"] {
            let e = GridAxis::parse(bad).unwrap_err();
            assert!(e.contains("START:END:STEP"), "{bad}: {e}");
        }
    }

    #[test]
    fn the_seed_table_plans_at_its_own_placement_and_not_out_of_reach() {
        let model = RobotModel::m16ib();
        let axes = [
            GridAxis::parse("0").unwrap(),
            GridAxis::parse("1.0:2.0:1.0").unwrap(),
            GridAxis::parse("0.3").unwrap(),
        ];
        let map = reach_map(&model, &JobSpec::default(), axes, |_, _| {}).unwrap();
        assert_eq!(map.points.len(), 2);
        assert!(map.points[0].plans, "{:?}", map.points[0]);
        assert!(map.points[0].worst_ratio.unwrap() <= 1.0);
        assert!(!map.points[1].plans);
        let why = map.points[1].why_not.as_deref().unwrap();
        assert!(why.contains("out of reach"), "{why}");
    }
}
