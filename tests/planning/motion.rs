//! Motion a real controller accepts (issue 11): the smooth timing's plans, through the real binary, keep
//! every joint within its speed, acceleration and jerk limits at 40 ms and after interpolation at
//! 8 and 4 ms (differences recomputed here), stay on their edges, and hold a constant feed over
//! most of each edge; the first version's uniform timing shows the corner figures the issue
//! reported; and a stop from full scale, driven by the jerk-limited time scale through the
//! servo-rate interpolator, stays within the limits and on the path, allocating nothing.

use crate::common;

use common::alloc::allocations_in;
use common::path::rotation_angle;
use deburr::job::{BlockPath, JobSpec, Planner, Spacing, Timing};
use deburr::kinematics::{forward, Joints, RobotModel, JOINTS};
use deburr::motion::{
    interpolant_peaks, JointLimits, PlanMaxima, RatioMeter, ScaleBounds, ServoInterpolator,
    TimeScale, LEAD,
};
use deburr::trj;
use serde_json::Value;
use std::path::Path;
use std::process::{Command, Output};

const DEBURR: &str = env!("CARGO_BIN_EXE_deburr");
const DT: f64 = 0.04;

fn deburr(dir: &Path, args: &[&str]) -> Output {
    Command::new(DEBURR)
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the deburr binary runs")
}

fn text(out: &Output) -> String {
    format!(
        "{}\nstdout:\n{}\nstderr:\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

fn number(v: &Value, path: &str) -> f64 {
    let mut at = v;
    for key in path.split('.') {
        at = match key.parse::<usize>() {
            Ok(i) => &at[i],
            Err(_) => &at[key],
        };
    }
    at.as_f64()
        .unwrap_or_else(|| panic!("report has no number at {path}: {v:#}"))
}

/// The largest |difference of order 1, 2, 3| / limit per joint of positions `h` apart,
/// computed here by the textbook backward differences.
fn ratios_by_differences(q: &[Joints], h: f64, limits: &JointLimits) -> [[f64; JOINTS]; 3] {
    let mut worst = [[0.0f64; JOINTS]; 3];
    for i in 1..q.len() {
        for j in 0..JOINTS {
            let v = (q[i][j] - q[i - 1][j]) / h;
            worst[0][j] = worst[0][j].max(v.abs() / limits.speed[j]);
            if i >= 2 {
                let a = (q[i][j] - 2.0 * q[i - 1][j] + q[i - 2][j]) / (h * h);
                worst[1][j] = worst[1][j].max(a.abs() / limits.accel[j]);
            }
            if i >= 3 {
                let k =
                    (q[i][j] - 3.0 * q[i - 1][j] + 3.0 * q[i - 2][j] - q[i - 3][j]) / (h * h * h);
                worst[2][j] = worst[2][j].max(k.abs() / limits.jerk[j]);
            }
        }
    }
    worst
}

fn largest(per_joint: &[f64; JOINTS]) -> f64 {
    per_joint.iter().fold(0.0f64, |a, &b| a.max(b))
}

/// The rows interpolated every `cycle` seconds from the first row to the last, by pushing them
/// into the library's interpolator as a controller would (at rest before the first row, holding
/// the last).
fn servo_positions(rows: &[Joints], cycle: f64) -> Vec<Joints> {
    let mut interpolator = ServoInterpolator::new(DT, rows[0]);
    let mut pushed = 1;
    let end = (rows.len() - 1) as f64 * DT;
    let mut out = Vec::new();
    let mut m = 0u64;
    loop {
        let t = (m as f64 * cycle).min(end);
        while interpolator.newest() < (t / DT).floor() as i64 + LEAD {
            match rows.get(pushed) {
                Some(q) => interpolator.push(*q),
                None => interpolator.hold(),
            }
            pushed += 1;
        }
        out.push(interpolator.sample(t).unwrap().position);
        if t >= end {
            return out;
        }
        m += 1;
    }
}

/// How far the tool is from edge `e`: the nearest point of the edge curve (in the edge's plane,
/// on the sphere, between its corners) and the tool frame the path wants there.
fn distance_from_edge(path: &BlockPath, e: u32, q: &Joints, model: &RobotModel) -> (f64, f64) {
    let pose = forward(model, q);
    let p = pose.position;
    let c = nalgebra::Vector3::from(path.centre);
    let corner = path.corner_xy(e);
    let next = path.corner_xy(e + 1);
    let fixed = if corner[0] == next[0] { 0 } else { 1 };
    let moving = 1 - fixed;
    let mut in_plane = p;
    in_plane[fixed] = corner[fixed];
    let mut on_edge = c + (in_plane - c) * (path.radius / (in_plane - c).norm());
    let (lo, hi) = (
        corner[moving].min(next[moving]),
        corner[moving].max(next[moving]),
    );
    if on_edge[moving] < lo || on_edge[moving] > hi {
        // Beyond a corner: the nearest point of the edge is that corner.
        let w = if on_edge[moving] < lo { lo } else { hi };
        let mut xy = [0.0; 2];
        xy[fixed] = corner[fixed];
        xy[moving] = w;
        on_edge = path.lift(xy[0], xy[1]);
    }
    let frame = path.orientation_at(&on_edge);
    (
        (p - on_edge).norm(),
        rotation_angle(&(pose.rotation.transpose() * frame)),
    )
}

/// Plans the default job with the smooth timing at `points` per edge through the binary and
/// checks the issue's demands (the feed timing's are tests/cli/feed.rs').
fn default_plan_is_executable(points: u32) {
    let dir = tempfile::tempdir().unwrap();
    let ppe = points.to_string();
    let out = deburr(
        dir.path(),
        &[
            "plan",
            "--robot",
            "seed",
            "--timing",
            "smooth",
            "--points-per-edge",
            &ppe,
            "--out",
            "plan.trj",
            "--report",
            "plan.json",
        ],
    );
    assert!(out.status.success(), "{}", text(&out));
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("plan.json")).unwrap())
            .unwrap();
    let model = RobotModel::m16ib();
    let limits = JointLimits::of(&model);
    let t = trj::read_file(&dir.path().join("plan.trj"), Some(&model)).unwrap();
    let n = points as usize;
    assert_eq!(
        (t.rows.len(), t.dt),
        (16 * n, DT),
        "the job still lasts 16 N x 40 ms"
    );

    // Every ratio at or below 1 at 40 ms, by differences computed here, as the report says.
    let at_dt = ratios_by_differences(&t.rows, DT, &limits);
    for (kind, name) in ["speed", "accel", "jerk"].iter().enumerate() {
        let worst = largest(&at_dt[kind]);
        assert!(
            worst <= 1.0,
            "{name} ratio {worst} at 40 ms: {:?}",
            at_dt[kind]
        );
        let reported = number(&report, &format!("ratios.max_{name}_ratio"));
        assert!(
            (reported - worst).abs() < 1e-9,
            "{name}: report {reported} vs {worst}"
        );
    }
    // And after interpolation at 8 and 4 ms.
    for (i, cycle) in [0.008, 0.004].into_iter().enumerate() {
        let servo = servo_positions(&t.rows, cycle);
        assert_eq!(
            servo.len(),
            (t.rows.len() - 1) * (DT / cycle).round() as usize + 1
        );
        let worst = ratios_by_differences(&servo, cycle, &limits);
        assert_eq!(number(&report, &format!("servo.{i}.cycle_ms")), cycle * 1e3);
        for (kind, name) in ["speed", "accel", "jerk"].iter().enumerate() {
            let w = largest(&worst[kind]);
            assert!(w <= 1.0, "{name} ratio {w} at {cycle} s");
            let reported = number(&report, &format!("servo.{i}.max_{name}_ratio"));
            assert!(
                (reported - w).abs() < 1e-9,
                "{name} at {cycle}: {reported} vs {w}"
            );
        }
        eprintln!(
            "{points} points per edge, {} ms: largest speed {:.3}, acceleration {:.3}, jerk {:.3} of the limits",
            cycle * 1e3,
            largest(&worst[0]),
            largest(&worst[1]),
            largest(&worst[2])
        );
    }

    // Every row on its edge: within 1e-4 m of the edge curve and 1e-3 rad of its surface frame.
    let path = BlockPath {
        points_per_edge: points,
        ..BlockPath::default()
    };
    for (row, q) in t.rows.iter().enumerate() {
        let e = path.place(row as u64).edge;
        let (position, orientation) = distance_from_edge(&path, e, q, &model);
        assert!(position <= 1e-4, "row {row}: {position} m from edge {e}");
        assert!(
            orientation <= 1e-3,
            "row {row}: {orientation} rad from the surface frame"
        );
    }

    // The feed (arc length per second, from the tool positions) within 2 % of its cruise value
    // over at least 70 % of each edge's rows.
    let cruise = number(&report, "timing.cruise_feed_m_s");
    let ramp = number(&report, "timing.ramp_fraction");
    let length = path.edge_arc(0).length();
    assert!((cruise - length / ((1.0 - ramp) * n as f64 * DT)).abs() < 1e-12);
    let tool: Vec<_> = t.rows.iter().map(|q| forward(&model, q).position).collect();
    for edge in 0..(t.rows.len() / n) {
        let first = edge * n;
        let within = (first..first + n)
            .filter(|&r| r + 1 < tool.len())
            .filter(|&r| {
                let feed = (tool[r + 1] - tool[r]).norm() / DT;
                (feed / cruise - 1.0).abs() <= 0.02
            })
            .count();
        let last_edge = first + n == tool.len();
        let needed = (0.7 * n as f64).ceil() as usize - last_edge as usize;
        assert!(
            within >= needed,
            "edge {edge}: only {within} of {n} rows within 2 % of the cruise feed {cruise} m/s"
        );
        if edge == 0 {
            eprintln!(
                "{points} points per edge: {within} of {n} rows of an edge within 2 % of the cruise feed {cruise:.5} m/s (ramps of {:.3} s)",
                ramp * n as f64 * DT
            );
        }
    }

    // `deburr check` agrees, with the servo lines.
    let check = deburr(
        dir.path(),
        &[
            "check",
            "--robot",
            "seed",
            "plan.trj",
            "--timing",
            "smooth",
            "--points-per-edge",
            &ppe,
        ],
    );
    assert!(check.status.success(), "{}", text(&check));
    let stdout = String::from_utf8_lossy(&check.stdout);
    for line in [
        "motion at dt 40",
        "motion at 8 ",
        "motion at 4 ",
        "verdict                 ok",
    ] {
        assert!(stdout.contains(line), "{stdout}");
    }
    assert!(!stdout.contains("MOTION VIOLATION"), "{stdout}");
}

#[test]
fn smooth_plan_at_100_points_is_within_every_limit_on_its_edges_at_constant_feed() {
    default_plan_is_executable(100);
}

#[test]
fn smooth_plan_at_1000_points_is_within_every_limit_on_its_edges_at_constant_feed() {
    default_plan_is_executable(1000);
}

/// The first version's timing, kept as `--timing uniform`: its corners are issue 11's figures
/// (full feed into a 90-degree turn), several times the limits, so `plan` writes it and exits 1.
#[test]
fn the_uniform_timing_shows_the_corner_figures_of_issue_11() {
    let dir = tempfile::tempdir().unwrap();
    let out = deburr(
        dir.path(),
        &[
            "plan", "--robot", "seed", "--timing", "uniform", "--out", "u.trj", "--report",
            "u.json",
        ],
    );
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("the plan asks more of the joints than their limits")
            && err.contains("acceleration 4.379 x (joint 4, line 1401, 4 ms), jerk 60.672 x"),
        "{err}"
    );
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("u.json")).unwrap()).unwrap();
    let model = RobotModel::m16ib();
    let (accel, jerk) = (model.max_accels(), model.max_jerks());
    // Issue 11: 306, 450, 353, 1968, 656, 1638 deg/s^2 and 7.7k, 11k, 8.9k, 50k, 16k, 42k deg/s^3.
    let issue_accel = [306.0, 450.0, 353.0, 1968.0, 656.0, 1638.0];
    let issue_jerk = [7.7e3, 11e3, 8.9e3, 50e3, 16e3, 42e3];
    for j in 0..JOINTS {
        let a = number(&report, &format!("ratios.accel.per_joint.{j}")) * accel[j];
        let k = number(&report, &format!("ratios.jerk.per_joint.{j}")) * jerk[j];
        // Within 2 %: each corner row lies where its reach ended within the tolerances, and the
        // predicted warm start ends a little elsewhere than the first version's start did.
        assert!(
            (a.to_degrees() / issue_accel[j] - 1.0).abs() < 0.02,
            "J{}: {} deg/s^2",
            j + 1,
            a.to_degrees()
        );
        assert!(
            (k.to_degrees() / issue_jerk[j] - 1.0).abs() < 0.05,
            "J{}: {} deg/s^3",
            j + 1,
            k.to_degrees()
        );
    }
    // The rows are uniform, as the first version's (the predicted warm start of issue 13 lands
    // within the same tolerances a little elsewhere, hence 4.379 x where the first version's rows
    // gave 4.325 x): on the library's uniform targets.
    let t = trj::read_file(&dir.path().join("u.trj"), None).unwrap();
    let uniform = BlockPath::default();
    assert_eq!(uniform.spacing, Spacing::Uniform);
    let pose = forward(&model, &t.rows[50]);
    assert!((pose.position - uniform.target(50).position).norm() <= 1e-4);
}

/// A stop from full scale at three moments of the smooth timing's plan (mid-edge at full feed, in the
/// ramp before a corner, and where the plan's own jerk is largest), then a ramp back up: the
/// commanded positions (the interpolated plan at the time scale's plan time, every 4 ms) keep
/// every joint within its limits and the tool within 1e-4 m of the path, the stop covers the plan
/// time `braking_distance` predicted, and the stepping allocates nothing.
#[test]
fn a_stop_from_full_scale_keeps_within_the_limits_on_the_smooth_plan() {
    let model = RobotModel::m16ib();
    let limits = JointLimits::of(&model);
    // The smooth timing: the path between rows is its closed form.
    let job = JobSpec {
        timing: Timing::Smooth,
        ..JobSpec::default()
    };
    let planner = Planner::new(&model, job);
    let path = planner.job().path;
    let Spacing::Smooth { ramp_fraction } = path.spacing else {
        panic!("the job is smooth");
    };
    let rows: Vec<Joints> = planner
        .map(|r| trj::as_written(&r.outcome.joints))
        .collect();
    // The plan's largest derivatives: the interpolant's own peaks bound them at every instant.
    let peaks = interpolant_peaks(&rows, DT, 0, rows.len());
    let plan = PlanMaxima {
        speed: peaks.velocity,
        accel: peaks.acceleration,
        jerk: peaks.jerk,
    };
    // 2 % of headroom for the rounding of the sums; the bounds come from the inequalities alone.
    let bounds = ScaleBounds::for_plan(&limits, &plan, 0.98).unwrap();
    let cycle = 0.004;
    let jerk_peak_row = {
        let mut best = (0.0, 0usize);
        for (i, w) in rows.windows(4).enumerate() {
            let third = (w[3] - w[2] * 3.0 + w[1] * 3.0 - w[0]).abs();
            let k = third.component_div(&limits.jerk).max();
            if k > best.0 {
                best = (k, i + 3);
            }
        }
        best.1
    };
    let n = path.points_per_edge as f64;
    // The path point at plan time tau (the smooth law at a fractional row).
    let on_path = |tau: f64| {
        let row = tau / DT;
        let e = ((row / n).floor() as u64 % 4) as u32;
        let x = (row / n).fract();
        path.point_on_edge(e, deburr::job::smooth_arc_fraction(x, ramp_fraction))
    };
    for stop_row in [50usize, 195, jerk_peak_row] {
        let mut ts = TimeScale::new(bounds, 1.0);
        let mut interpolator = ServoInterpolator::new(DT, rows[0]);
        let mut pushed = 1usize;
        let mut meter = RatioMeter::new(limits, cycle);
        let stop_at = stop_row as f64 * DT;
        let (mut t, mut tau) = (0.0f64, 0.0f64);
        let (mut predicted, mut tau_at_stop, mut tau_at_rest) = (None, 0.0, None);
        let mut worst_off_path = 0.0f64;
        let mut resumed_at = None;
        let mut cycles = 0u64;
        // From just before the stop on (allocated before counting starts).
        let mut samples: Vec<(f64, Joints)> = Vec::with_capacity(8192);
        let allocations = allocations_in(|| {
            while t < stop_at + 4.0 {
                if predicted.is_none() && t >= stop_at {
                    predicted = Some(ts.braking_distance());
                    tau_at_stop = tau;
                    ts.set_target(0.0);
                }
                if tau_at_rest.is_some() && resumed_at.is_none() && ts.settled() {
                    resumed_at = Some(t);
                    ts.set_target(1.0);
                }
                let step = ts.step(cycle);
                tau += step.plan_advance;
                t += cycle;
                cycles += 1;
                if predicted.is_some() && tau_at_rest.is_none() && ts.settled() && ts.scale() == 0.0
                {
                    tau_at_rest = Some(tau);
                }
                while interpolator.newest() < (tau / DT).floor() as i64 + LEAD {
                    match rows.get(pushed) {
                        Some(q) => interpolator.push(*q),
                        None => interpolator.hold(),
                    }
                    pushed += 1;
                }
                let q = interpolator.sample(tau).unwrap().position;
                meter.push(&q);
                if t >= stop_at - 0.2 && samples.len() < samples.capacity() {
                    samples.push((tau, q));
                }
            }
        });
        assert_eq!(
            allocations, 0,
            "{allocations} allocations in {cycles} cycles"
        );
        for (tau, q) in &samples {
            worst_off_path =
                worst_off_path.max((forward(&model, q).position - on_path(*tau)).norm());
        }
        let r = meter.ratios();
        assert!(r.within_limits(), "stop at row {stop_row}: {r:?}");
        let predicted = predicted.unwrap();
        let covered = tau_at_rest.expect("came to rest") - tau_at_stop;
        assert!(
            (covered - predicted).abs() < 1e-9,
            "covered {covered} vs predicted {predicted}"
        );
        assert!(resumed_at.is_some(), "ramped back up");
        assert!(
            worst_off_path <= 1e-4,
            "stop at row {stop_row}: {worst_off_path} m off the path"
        );
        eprintln!(
            "stop at row {stop_row}: braking {:.3} s of plan ({:.1} setpoints) in {:.3} s; largest speed {:.3}, acceleration {:.3}, jerk {:.3} of the limits; {:.1e} m off the path",
            predicted,
            predicted / DT,
            TimeScale::new(bounds, 1.0).braking_time(),
            r.speed.ratio,
            r.accel.ratio,
            r.jerk.ratio,
            worst_off_path
        );
    }
    eprintln!(
        "scale bounds: |ds/dt| <= {:.3} /s, |d2s/dt2| <= {:.3} /s^2",
        bounds.max_rate, bounds.max_accel
    );
}
