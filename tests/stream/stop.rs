//! The controlled stop and the feed override with real processes over real iceoryx2 services:
//! the planner SIGSTOPped for longer than ring and braking reserve hold, a setpoint refused
//! mid-job (published by this test as the planner), and `deburr feed` from 100 % to 30 % and
//! back while the job runs. Each judges the controller's `--record-commanded` file itself:
//! velocity, acceleration and jerk by finite differences at its dt and after C2 interpolation
//! at 8 and 4 ms, every commanded pose by forward kinematics against the edge curves, and the
//! consumed record against `deburr plan`.
//!
//! Controllers tick at 2 or 4 ms with steps checked over the plan's 40 ms (a dry run faster
//! than real time: each tick is 40 ms of the commanded motion).

use crate::common;

use common::observer::Observer;
use common::path::distance_to_path;
use common::{
    controller, default_plan_rows, json, planner, poll_until, serial, text, trj_rows, World,
};
use deburr::job::JobSpec;
use deburr::kinematics::{forward, Joints, RobotModel};
use deburr::motion::{servo_ratios, JointLimits, SERVO_CYCLES_S};
use deburr::stream::{setpoint_of, PlanSource, SetpointSource};
use deburr_ipc::{
    build_config, create_node, monotonic_ns, open_setpoint_service, ControllerState, Namespace,
    Role,
};
use std::path::Path;
use std::time::Duration;

const MINUTE: Duration = Duration::from_secs(60);

/// The rows of a .trj file and its dt, read with the library's strict reader.
fn commanded(path: &Path) -> (Vec<Joints>, f64) {
    let t = deburr::trj::read_file(path, None).unwrap();
    (t.rows, t.dt)
}

/// The largest ratio of |difference| / limit of order 1, 2, 3 at `dt`, computed here.
fn difference_ratios(rows: &[Joints], dt: f64, limits: &JointLimits) -> [f64; 3] {
    let mut worst = [0.0f64; 3];
    for (i, q) in rows.iter().enumerate() {
        for j in 0..6 {
            if i >= 1 {
                let v = (q[j] - rows[i - 1][j]) / dt;
                worst[0] = worst[0].max(v.abs() / limits.speed[j]);
            }
            if i >= 2 {
                let a = (q[j] - 2.0 * rows[i - 1][j] + rows[i - 2][j]) / (dt * dt);
                worst[1] = worst[1].max(a.abs() / limits.accel[j]);
            }
            if i >= 3 {
                let k = (q[j] - 3.0 * rows[i - 1][j] + 3.0 * rows[i - 2][j] - rows[i - 3][j])
                    / (dt * dt * dt);
                worst[2] = worst[2].max(k.abs() / limits.jerk[j]);
            }
        }
    }
    worst
}

/// Every ratio of the commanded record at or below 1: at its dt by the differences above, and
/// after interpolation at 8 and 4 ms. Returns them for the log.
fn assert_within_limits(label: &str, rows: &[Joints], dt: f64) -> String {
    let limits = JointLimits::of(&RobotModel::m16ib());
    let at_dt = difference_ratios(rows, dt, &limits);
    let mut words = format!(
        "at {} ms speed {:.3} accel {:.3} jerk {:.3}",
        dt * 1e3,
        at_dt[0],
        at_dt[1],
        at_dt[2]
    );
    assert!(at_dt.iter().all(|r| *r <= 1.0), "{label}: {words}");
    for cycle in SERVO_CYCLES_S {
        let r = servo_ratios(rows, dt, cycle, &limits);
        words.push_str(&format!(
            "; at {} ms speed {:.3} accel {:.3} jerk {:.3}",
            cycle * 1e3,
            r.speed.ratio,
            r.accel.ratio,
            r.jerk.ratio
        ));
        assert!(r.within_limits(), "{label}: {words}");
    }
    words
}

/// Every commanded pose within 1e-4 m of the path; returns the worst.
fn assert_on_path(label: &str, rows: &[Joints]) -> f64 {
    let model = RobotModel::m16ib();
    let path = JobSpec::default().path;
    let worst = rows
        .iter()
        .map(|q| distance_to_path(&path, &forward(&model, q).position))
        .fold(0.0, f64::max);
    assert!(
        worst <= 1e-4,
        "{label}: a commanded pose {worst} m off the path"
    );
    worst
}

/// The longest run of identical consecutive rows (the arm at rest).
fn longest_rest(rows: &[Joints]) -> usize {
    let (mut best, mut run) = (0, 0);
    for w in rows.windows(2) {
        run = if w[0] == w[1] { run + 1 } else { 0 };
        best = best.max(run);
    }
    best
}

#[test]
fn planner_paused_past_ring_and_reserve_the_arm_stops_on_the_path_and_resumes() {
    let _serial = serial();
    let w = World::new("stopdry");
    let expected = default_plan_rows(&w);
    let cmd = w.path("commanded.trj");
    let mut obs = Observer::new(&w);
    let cmd_arg = cmd.to_str().unwrap();
    let c = w.spawn(controller(
        &w,
        "controller",
        &["--lookahead", "16", "--record-commanded", cmd_arg],
    ));
    let p = w.spawn(planner(&w, "planner", &["--lookahead", "16"]));
    obs.wait_consumed(500, MINUTE);
    p.signal(libc::SIGSTOP);
    // 16 setpoints of ring and 35 of reserve last about 100 ms at 2 ms: then it stops.
    let holding = obs.wait_for("the controller holding", MINUTE, |fb| {
        fb.state() == Ok(ControllerState::Holding) && fb.underruns > 0
    });
    // The pause lasts until the controller has held 250 more ticks (0.5 s at 2 ms), as its
    // feedback says: the rest asserted below is seen, however slow the host.
    obs.wait_for("250 ticks held", MINUTE, |fb| {
        fb.underruns >= holding.underruns + 250
    });
    p.signal(libc::SIGCONT);
    let c = c.wait(MINUTE);
    let p = p.wait(MINUTE);
    assert!(c.status.success(), "controller: {}", text(&c));
    assert!(p.status.success(), "planner: {}", text(&p));

    let r = json(&w.path("controller.json"));
    assert_eq!(r["finished"], true, "{r:#}");
    assert_eq!(
        trj_rows(&w.path("controller.trj")),
        expected,
        "consumed = the plan"
    );
    let m = &r["motion"];
    let stops = m["stops"].as_array().unwrap();
    let dry = stops
        .iter()
        .find(|s| s["reason"] == "dry" && !s["braking_s"].is_null())
        .unwrap_or_else(|| panic!("no stop to rest: {m:#}"));
    assert!(dry["held_s"].as_f64().unwrap() > 1.0, "{dry:#}");
    assert!(
        !dry["resumed_s"].is_null() && !dry["back_at_feed_s"].is_null(),
        "{dry:#}"
    );
    assert!(m["held_ticks"].as_u64().unwrap() > 100, "{m:#}");
    assert_eq!(m["commanded"]["within_limits"], true, "{m:#}");

    let (rows, dt) = commanded(&cmd);
    assert_eq!(dt, 0.04, "the commanded record's dt is the plan's");
    assert_eq!(rows.len() as u64, m["commanded_ticks"].as_u64().unwrap());
    let rest = longest_rest(&rows);
    assert!(rest > 100, "held at rest for {rest} ticks");
    let ratios = assert_within_limits("dry stop", &rows, dt);
    let off = assert_on_path("dry stop", &rows);
    let table = String::from_utf8_lossy(&c.stdout);
    assert!(
        table.contains("stop 1 ") && table.contains("the stream ran dry"),
        "{table}"
    );
    eprintln!(
        "planner paused for 250 held ticks: braked {:.2} s to rest at seq {:.1}, held {:.2} s ({rest} ticks), back at feed {:.2} s after it began; {} commanded rows {ratios}; poses within {off:.1e} m of the path",
        dry["braking_s"].as_f64().unwrap(),
        dry["rest_at_seq"].as_f64().unwrap(),
        dry["held_s"].as_f64().unwrap(),
        dry["back_at_feed_s"].as_f64().unwrap() - dry["began_s"].as_f64().unwrap(),
        rows.len(),
    );
}

/// This test plays the planner: the default job's setpoints up to row 300, then row 301 with J4
/// 0.3 rad off (a step faster than J4 can go in 40 ms). The controller stops the arm within
/// the limits on its reserve, then faults: exit 1.
#[test]
fn a_refused_setpoint_stops_the_arm_within_the_limits_then_the_controller_faults() {
    let _serial = serial();
    let w = World::new("stoprefuse");
    let cmd = w.path("commanded.trj");
    let c = w.spawn(controller(
        &w,
        "controller",
        &["--record-commanded", cmd.to_str().unwrap()],
    ));
    let model = RobotModel::m16ib();
    let mut source = PlanSource::new(&model, JobSpec::default());
    let (total, fingerprint) = (source.total_rows(), source.fingerprint());
    let config = build_config(None, Some(&w.prefix)).unwrap();
    let node = create_node(&config, "test-planner").unwrap();
    let ns = Namespace::new(&w.service).unwrap();
    // The controller's service first: wait until it is there.
    let publisher = poll_until(MINUTE, || {
        let service = open_setpoint_service(&node, &ns, 64, Role::Planner).ok()?;
        let p = service.publisher(Duration::from_secs(5)).ok()?;
        (p.controller_count() == 1).then_some(p)
    })
    .expect("no controller within a minute");
    while let Some(row) = source.next_row() {
        let mut sp = setpoint_of(&row, total, fingerprint);
        sp.set_stream_start(row.row == 0);
        if row.row == 301 {
            sp.joints[3] += 0.3;
        }
        sp.publish_time_ns = monotonic_ns();
        // As a planner does: a setpoint not delivered (the port not connected to the
        // controller's yet, seen on the first sends) is sent again after a connect.
        let sent = poll_until(MINUTE, || match publisher.send(&sp) {
            Err(e) if e.is_not_delivered() => publisher.connect().ok().and(None),
            sent => Some(sent),
        });
        sent.expect("delivered within a minute").unwrap();
        if row.row == 301 {
            break;
        }
    }
    let c = c.wait(MINUTE);
    assert_eq!(c.status.code(), Some(1), "{}", text(&c));
    let err = String::from_utf8_lossy(&c.stderr);
    assert!(
        err.contains("refused setpoint seq 301: joint 4 steps"),
        "{err}"
    );
    let r = json(&w.path("controller.json"));
    assert_eq!(r["ending_code"], "refused", "{r:#}");
    assert_eq!(
        (r["rejected"].as_u64(), r["last_seq"].as_u64()),
        (Some(1), Some(300))
    );
    let m = &r["motion"];
    let stop = &m["stops"][0];
    assert_eq!(stop["reason"], "refused", "{m:#}");
    let rest_at = stop["rest_at_seq"].as_f64().expect("came to rest");
    assert!(rest_at < 299.0, "stopped on setpoints it had: {stop:#}");
    let (rows, dt) = commanded(&cmd);
    let ratios = assert_within_limits("refusal", &rows, dt);
    let off = assert_on_path("refusal", &rows);
    // The last tick ends the braking: the arm comes to rest on it, a last creep of the plan
    // away from the one before.
    let last_step = (rows[rows.len() - 1] - rows[rows.len() - 2]).amax();
    assert!(last_step < 1e-5, "still moving at the end: {last_step} rad");
    eprintln!(
        "refused seq 301 with the motion at seq {:.1}: braked {:.2} s to rest at seq {rest_at:.1}; {ratios}; poses within {off:.1e} m of the path",
        stop["began_at_seq"].as_f64().unwrap(),
        stop["braking_s"].as_f64().unwrap(),
    );
}

/// `deburr feed 30` then `deburr feed 100` while the job runs: the motion ramps within the
/// limits, nothing is lost, no tick is held or slowed, and the job takes longer.
#[test]
fn a_feed_override_from_100_to_30_and_back_keeps_the_limits_and_loses_nothing() {
    let _serial = serial();
    let w = World::new("stopfeed");
    let expected = default_plan_rows(&w);
    let cmd = w.path("commanded.trj");
    let mut obs = Observer::new(&w);
    let c = w.spawn(controller(
        &w,
        "controller",
        &[
            "--period-ms",
            "4",
            "--record-commanded",
            cmd.to_str().unwrap(),
        ],
    ));
    let p = w.spawn(planner(&w, "planner", &[]));
    let feed = |percent: &str| {
        let out = w
            .cmd("feed")
            .arg(percent)
            .arg("--service")
            .arg(&w.service)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "deburr feed {percent}: {}",
            text(&out)
        );
        assert!(
            String::from_utf8_lossy(&out.stdout).contains(&format!("feed {percent} % sent")),
            "{}",
            text(&out)
        );
    };
    obs.wait_consumed(300, MINUTE);
    feed("30");
    obs.wait_consumed(600, MINUTE);
    feed("100");
    let c = c.wait(MINUTE);
    let p = p.wait(MINUTE);
    assert!(c.status.success(), "controller: {}", text(&c));
    assert!(p.status.success(), "planner: {}", text(&p));
    assert_eq!(
        trj_rows(&w.path("controller.trj")),
        expected,
        "nothing lost"
    );
    let r = json(&w.path("controller.json"));
    assert_eq!(r["underruns"], 0, "{r:#}");
    assert_eq!(
        r["tick_loop_allocations"], 0,
        "reading the feed allocates nothing on the tick"
    );
    // The tick's ports are single-threaded ones (no mutex around their state): it takes no
    // POSIX lock either (src/lock_count.rs).
    assert_eq!(r["tick_loop_locks"], 0, "the tick took locks: {r:#}");
    let m = &r["motion"];
    let overrides = m["feed_overrides"].as_array().unwrap();
    assert_eq!(overrides.len(), 2, "{m:#}");
    for (o, (from, to)) in overrides.iter().zip([(100, 30), (30, 100)]) {
        assert_eq!(
            (o["from_percent"].as_u64(), o["to_percent"].as_u64()),
            (Some(from), Some(to))
        );
        assert!(!o["reached_s"].is_null(), "{o:#}");
    }
    // The override never stops the arm. Nor does it slow it: a slowed tick here can only be the
    // reserve being rebuilt (`recovering`, then the ramp back) after takes the host delayed
    // (ticks held for feedback, or skipped), which a loaded machine causes and the core must
    // then do; on a quiet one there is none.
    assert_eq!(m["held_ticks"], 0, "{m:#}");
    assert_eq!(m["stops"].as_array().map(Vec::len), Some(0), "{m:#}");
    let slowed = m["slowed_ticks"].as_u64().unwrap();
    if slowed > 0 {
        let host_delays =
            r["feedback_holds"].as_u64().unwrap() + r["skipped_ticks"].as_u64().unwrap();
        assert!(
            m["recovering_ticks"].as_u64().unwrap() > 0 && host_delays > 0,
            "{slowed} ticks slowed without a delayed take: {m:#}"
        );
        eprintln!(
            "{slowed} ticks slowed rebuilding the reserve after {host_delays} delayed takes (the host's load)"
        );
    }
    // At 30 % for a while: more ticks than rows (the job's + the reserve and the prefill at
    // 100 %).
    let ticks = r["ticks"].as_u64().unwrap();
    let planned = expected.len() as u64;
    assert!(ticks > planned + 200, "{ticks} ticks");
    let (rows, dt) = commanded(&cmd);
    let ratios = assert_within_limits("feed override", &rows, dt);
    let off = assert_on_path("feed override", &rows);
    let table = String::from_utf8_lossy(&c.stdout);
    assert!(
        table.contains("feed override         100 -> 30 %"),
        "{table}"
    );
    eprintln!(
        "feed 100 -> 30 -> 100 %: {ticks} ticks for {planned} rows; ramps {:.2} s and {:.2} s; {ratios}; poses within {off:.1e} m of the path",
        overrides[0]["reached_s"].as_f64().unwrap() - overrides[0]["at_s"].as_f64().unwrap(),
        overrides[1]["reached_s"].as_f64().unwrap() - overrides[1]["at_s"].as_f64().unwrap(),
    );
}

#[test]
fn a_feed_without_a_controller_or_out_of_range_is_refused_clearly() {
    let w = World::new("stopfeedbad");
    let out = w
        .cmd("feed")
        .args(["50", "--service", &w.service])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(&format!("no controller listens on {}/feed", w.service)),
        "{err}"
    );
    for bad in ["0", "101", "fast"] {
        let out = w.cmd("feed").arg(bad).output().unwrap();
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(&format!("invalid value '{bad}'")), "{err}");
    }
}
