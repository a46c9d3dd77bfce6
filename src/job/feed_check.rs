//! The feed the rows give the tool, measured by forward kinematics of the rows (never from the
//! planner's own numbers): the tool point's speed over each step against the commanded feed of
//! a feed-timed layout, the share of each edge's length within [`FEED_TOLERANCE`] of it, and
//! each stretch where it is below, with the joint and the limit that bound it there (the
//! largest of the rows' speed, acceleration and jerk ratios in the stretch, each over its
//! planning target). `deburr plan`'s summary, `deburr check` and `deburr plot feed` use it.

use super::path::{BlockPath, Spacing};
use super::timing::ramp::{TARGET_RATIO, TARGET_SPEED_RATIO};
use crate::kinematics::{forward, Joints, RobotModel, JOINTS};
use crate::motion::{interpolant_peaks, JointLimits};
use serde::Serialize;

/// How far below the commanded feed a step may be and still count as at the feed: 1 %.
pub const FEED_TOLERANCE: f64 = 0.01;

/// One stretch of steps where the tool is slower than the commanded feed.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FeedStretch {
    /// First row of the stretch (0-based; the file's line is row + 2).
    pub first_row: u64,
    /// Last row of the stretch.
    pub last_row: u64,
    /// The turn of its first row, from 0.
    pub turn: u32,
    /// The edge of its first row, 0..4.
    pub edge: u32,
    /// `ramp from the corner`, `ramp to the corner` (the law rests at each corner), `slowed`
    /// (a dip inside the edge), `whole edge` (the edge never reaches the feed) or `held below
    /// the feed` (a level run inside one of the others: a cap that binds).
    pub kind: &'static str,
    /// The lowest tool speed in it, mm/s.
    pub lowest_mm_s: f64,
    /// The step (its later row) where the speed is lowest.
    pub lowest_row: u64,
    /// The highest tool speed in it, mm/s (for a whole edge below the feed: the edge's best).
    pub highest_mm_s: f64,
    /// The joint that bounds it, 0-based.
    pub joint: usize,
    /// `speed`, `acceleration` or `jerk`.
    pub limit: &'static str,
    /// That joint's largest ratio of that quantity to its limit in the stretch.
    pub ratio: f64,
}

/// The feed of a trajectory against a feed-timed layout.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FeedReport {
    /// The commanded feed, mm/s.
    pub commanded_mm_s: f64,
    /// Per edge run (turn x 4 + edge): the share of its length stepped within
    /// [`FEED_TOLERANCE`] of the commanded feed.
    pub within_share: Vec<f64>,
    /// The smallest of `within_share`.
    pub min_within_share: f64,
    /// Every stretch below the commanded feed, in row order.
    pub stretches: Vec<FeedStretch>,
}

/// The tool point's speed over each step (row k to k + 1), m/s, by forward kinematics.
pub fn tool_speeds(model: &RobotModel, rows: &[Joints], dt: f64) -> Vec<f64> {
    let points: Vec<_> = rows.iter().map(|q| forward(model, q).position).collect();
    points
        .windows(2)
        .map(|p| (p[1] - p[0]).norm() / dt)
        .collect()
}

/// The feed report of `rows` (every `dt`) against `layout`, if its spacing is feed-timed.
pub fn feed_report(
    model: &RobotModel,
    rows: &[Joints],
    dt: f64,
    layout: &BlockPath,
) -> Option<FeedReport> {
    let Spacing::Feed(law) = layout.spacing else {
        return None;
    };
    let feed = law.feed_m_s;
    let speeds = tool_speeds(model, rows, dt);
    let turns = (rows.len() as u64)
        .div_ceil(layout.rows_per_turn().max(1))
        .max(1);
    let mut total = vec![0.0f64; 4 * turns as usize];
    let mut within = vec![0.0f64; 4 * turns as usize];
    let last_run = total.len() - 1;
    let run_of = |row: u64| {
        let p = layout.place(row);
        ((p.turn * 4 + p.edge) as usize).min(last_run)
    };
    for (k, &v) in speeds.iter().enumerate() {
        let r = run_of(k as u64);
        let length = v * dt;
        total[r] += length;
        if (v - feed).abs() <= FEED_TOLERANCE * feed {
            within[r] += length;
        }
    }
    let within_share: Vec<f64> = total
        .iter()
        .zip(&within)
        .map(|(t, w)| if *t > 0.0 { w / t } else { 0.0 })
        .collect();
    let limits = JointLimits::of(model);
    let slow = |k: usize| speeds[k] < (1.0 - FEED_TOLERANCE) * feed;
    let mut stretches = Vec::new();
    let mut k = 0;
    while k < speeds.len() {
        if !slow(k) {
            k += 1;
            continue;
        }
        // Steps first..k (rows first ..= k), never past the end of the first step's edge.
        // (Sorted by first row at the end: a level run is pushed after its stretch.)
        let first = k;
        let run = run_of(first as u64);
        while k < speeds.len() && slow(k) && run_of(k as u64) == run {
            k += 1;
        }
        let (first_row, last_row) = (first as u64, k as u64);
        let (lowest_step, lowest) = (first..k)
            .map(|s| (s, speeds[s]))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .expect("a stretch has a step");
        let place = layout.place(first_row);
        let starts_at_corner = place.index_in_edge == 0;
        let ends_at_corner =
            last_row as usize >= rows.len() - 1 || layout.place(last_row).index_in_edge == 0;
        // What bounds it: a ramp from or to rest, its acceleration and jerk (all its rows); a
        // whole edge below the feed, its fastest rows (where the cap holds it); a dip inside
        // the edge, its slowest rows.
        let peak = (first..k).map(|s| speeds[s]).fold(0.0f64, f64::max);
        let bounding: Vec<u64> = match (starts_at_corner, ends_at_corner) {
            (true, true) => (first..k)
                .filter(|&s| speeds[s] >= 0.9 * peak)
                .map(|s| s as u64 + 1)
                .collect(),
            (false, false) => (first..k)
                .filter(|&s| speeds[s] <= lowest + 0.1 * (peak - lowest))
                .map(|s| s as u64 + 1)
                .collect(),
            _ => (first_row..=last_row).collect(),
        };
        let (joint, limit, ratio) = binding(rows, dt, &limits, &bounding);
        stretches.push(FeedStretch {
            first_row,
            last_row,
            turn: place.turn,
            edge: place.edge,
            kind: match (starts_at_corner, ends_at_corner) {
                (true, true) => "whole edge",
                (true, false) => "ramp from the corner",
                (false, true) => "ramp to the corner",
                (false, false) => "slowed",
            },
            lowest_mm_s: lowest * 1000.0,
            lowest_row: lowest_step as u64 + 1,
            highest_mm_s: peak * 1000.0,
            joint,
            limit,
            ratio,
        });
        // Inside a ramp or a whole edge, a run held level below the feed is a cap that binds
        // (a ramp never holds its speed): its own stretch, with what bounds it there.
        if starts_at_corner || ends_at_corner {
            if let Some((a, b)) = longest_level_run(&speeds[first..k], feed) {
                let (a, b) = (first + a, first + b);
                let held: Vec<u64> = (a..b).map(|s| s as u64 + 1).collect();
                let (joint, limit, ratio) = binding(rows, dt, &limits, &held);
                let (low_step, low) = (a..b)
                    .map(|s| (s, speeds[s]))
                    .min_by(|x, y| x.1.total_cmp(&y.1))
                    .expect("a run has a step");
                stretches.push(FeedStretch {
                    first_row: a as u64,
                    last_row: b as u64,
                    turn: place.turn,
                    edge: place.edge,
                    kind: "held below the feed",
                    lowest_mm_s: low * 1000.0,
                    lowest_row: low_step as u64 + 1,
                    highest_mm_s: (a..b).map(|s| speeds[s]).fold(0.0, f64::max) * 1000.0,
                    joint,
                    limit,
                    ratio,
                });
            }
        }
    }
    stretches.sort_by_key(|s| (s.first_row, s.kind == "held below the feed"));
    Some(FeedReport {
        commanded_mm_s: feed * 1000.0,
        min_within_share: within_share.iter().copied().fold(f64::INFINITY, f64::min),
        within_share,
        stretches,
    })
}

/// The longest run of steps (`a..b`) of `speeds` (m/s) held level (each within 0.5 % of the
/// feed of the one before) between 5 % and 99 % of `feed`, if it is at least 5 steps long.
fn longest_level_run(speeds: &[f64], feed: f64) -> Option<(usize, usize)> {
    let level = |i: usize| {
        i > 0
            && (speeds[i] - speeds[i - 1]).abs() <= 0.005 * feed
            && (0.05 * feed..(1.0 - FEED_TOLERANCE) * feed).contains(&speeds[i])
    };
    let (mut best, mut start) = (None::<(usize, usize)>, None::<usize>);
    for i in 0..=speeds.len() {
        match (i < speeds.len() && level(i), start) {
            (true, None) => start = Some(i),
            (false, Some(a)) => {
                if i - a >= 5 && best.is_none_or(|(x, y)| i - a > y - x) {
                    best = Some((a, i));
                }
                start = None;
            }
            _ => {}
        }
    }
    best
}

/// The joint and limit with the largest ratio over its planning target at `at` (rows; backward
/// differences, as the checks take them, the ones ending within three rows, and the C2
/// interpolant's peaks on their segments, which bound every servo cycle's), and that ratio to
/// the limit.
fn binding(
    rows: &[Joints],
    dt: f64,
    limits: &JointLimits,
    at: &[u64],
) -> (usize, &'static str, f64) {
    let mut best = (0usize, "speed", 0.0f64, 0.0f64);
    let q = |i: usize| rows[i];
    let ends = at
        .iter()
        .flat_map(|&r| r as usize..=(r as usize + 3))
        .filter(|&i| i < rows.len());
    for i in ends {
        for j in 0..JOINTS {
            let mut note = |name: &'static str, value: f64, limit: f64, target: f64| {
                let ratio = value.abs() / limit;
                if ratio / target > best.3 {
                    best = (j, name, ratio, ratio / target);
                }
            };
            if i >= 1 {
                note(
                    "speed",
                    (q(i)[j] - q(i - 1)[j]) / dt,
                    limits.speed[j],
                    TARGET_SPEED_RATIO,
                );
            }
            if i >= 2 {
                let a = (q(i)[j] - 2.0 * q(i - 1)[j] + q(i - 2)[j]) / (dt * dt);
                note("acceleration", a, limits.accel[j], TARGET_RATIO);
            }
            if i >= 3 {
                let k = (q(i)[j] - 3.0 * q(i - 1)[j] + 3.0 * q(i - 2)[j] - q(i - 3)[j])
                    / (dt * dt * dt);
                note("jerk", k, limits.jerk[j], TARGET_RATIO);
            }
        }
    }
    // And the C2 interpolant's peaks over the same rows' segments (what the servo cycles see).
    for &r in at {
        let from = (r as usize).saturating_sub(1);
        let p = interpolant_peaks(rows, dt, from, (r as usize + 1).min(rows.len()));
        for j in 0..JOINTS {
            for (name, value, limit, target) in [
                ("speed", p.velocity[j], limits.speed[j], TARGET_SPEED_RATIO),
                (
                    "acceleration",
                    p.acceleration[j],
                    limits.accel[j],
                    TARGET_RATIO,
                ),
                ("jerk", p.jerk[j], limits.jerk[j], TARGET_RATIO),
            ] {
                let ratio = value / limit;
                if ratio / target > best.3 {
                    best = (j, name, ratio, ratio / target);
                }
            }
        }
    }
    (best.0, best.1, best.2)
}

impl FeedReport {
    /// The report's lines as `deburr plan` and `deburr check` print them (stretches of the
    /// first turn; every turn of a job repeats its first).
    pub fn lines(&self) -> Vec<String> {
        let mut out = vec![format!(
            "feed                    {:.1} mm/s commanded: the tool within {:.0} % of it over at least {:.1} % of each edge's length (by FK of the rows)",
            self.commanded_mm_s,
            FEED_TOLERANCE * 100.0,
            self.min_within_share * 100.0
        )];
        let first_turn: Vec<&FeedStretch> = self.stretches.iter().filter(|s| s.turn == 0).collect();
        for s in &first_turn {
            let speed = match s.kind {
                "whole edge" => format!("at most {:.1} mm/s", s.highest_mm_s),
                _ => format!("lowest {:.1} mm/s at row {}", s.lowest_mm_s, s.lowest_row),
            };
            out.push(format!(
                "feed below command      rows {}..{} (edge {}, {}): {speed}; bound by J{} {} at {:.2} of its limit",
                s.first_row,
                s.last_row,
                s.edge,
                s.kind,
                s.joint + 1,
                s.limit,
                s.ratio
            ));
        }
        if self.stretches.len() > first_turn.len() {
            out.push(format!(
                "feed below command      {} stretches in all turns (the first turn's listed)",
                self.stretches.len()
            ));
        }
        out
    }
}
