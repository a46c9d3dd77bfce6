//! The free-spin plan streamed by the real processes over real iceoryx2 services, each test in
//! its own iceoryx2 prefix: `deburr soak --task free-spin` at 2 ms passes every check, its
//! on-target check compares the tool point and the tool axis and says the spin used, and what
//! the controller consumed is `deburr plan --task free-spin`'s file; a free-spin planner killed
//! mid-job and restarted resumes where the controller is with the same values (the consumed
//! stream equals the uninterrupted plan), resuming from the start of its turn.

use crate::common;

use common::observer::Observer;
use common::{controller, json, planner, serial, text, trj_rows, World};
use std::time::Duration;

const MINUTE: Duration = Duration::from_secs(60);

/// `deburr plan --task free-spin` rows of the default job.
fn free_spin_plan(w: &World) -> Vec<String> {
    let out = w.path("plan.trj");
    let run = w
        .cmd("plan")
        .args([common::TEST_ROBOT.0, common::TEST_ROBOT.1])
        .args(["--task", "free-spin", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", text(&run));
    trj_rows(&out)
}

#[test]
fn free_spin_soak_at_2_ms_passes_and_reports_the_spin() {
    let _serial = serial();
    let w = World::new("fssoak2ms");
    let expected = free_spin_plan(&w);
    let mut c = w.cmd("soak");
    c.args([common::TEST_ROBOT.0, common::TEST_ROBOT.1]);
    c.args(["--task", "free-spin", "--period-ms", "2", "--report"]);
    c.arg(w.path("soak.json"));
    c.arg("--record").arg(w.path("record.trj"));
    let out = w.spawn(c).wait(MINUTE);
    assert!(out.status.success(), "{}", text(&out));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("soak verdict: PASS (6 checks)"),
        "{}",
        text(&out)
    );
    let on_target = stdout
        .lines()
        .find(|l| l.starts_with("on target"))
        .unwrap_or_else(|| panic!("{}", text(&out)));
    assert!(
        on_target.contains(" PASS ")
            && on_target.contains("free spin: tool point and tool axis compared; spin used"),
        "{on_target}"
    );
    let r = json(&w.path("soak.json"));
    assert_eq!(r["verdict"], "PASS", "{r:#}");
    assert_eq!(r["controller"]["consumed"], expected.len(), "{r:#}");
    assert_eq!(
        trj_rows(&w.path("record.trj")),
        expected,
        "the consumed rows differ from deburr plan --task free-spin's"
    );
    eprintln!("{stdout}");
}

#[test]
fn a_killed_free_spin_planner_resumes_with_the_same_values() {
    let _serial = serial();
    let w = World::new("fsplnkill");
    let expected = free_spin_plan(&w);
    let mut obs = Observer::new(&w);
    let free_spin_planner = |name: &str| planner(&w, name, &["--task", "free-spin"]);
    let c = w.spawn(controller(&w, "controller", &[]));
    let mut p = w.spawn(free_spin_planner("planner0"));
    let mut consumed_at_kill = Vec::new();
    // Mid-turn of turn 2 and just after turn 3 started (four turns of the feed timing's rows).
    let rows = expected.len() as u64;
    let turn = rows / 4;
    for (i, at) in [turn + turn / 2, 2 * turn + 10].into_iter().enumerate() {
        consumed_at_kill.push(obs.wait_consumed(at, MINUTE).last_consumed().unwrap());
        p.signal(libc::SIGKILL);
        let out = p.wait(MINUTE);
        assert!(!String::from_utf8_lossy(&out.stderr).contains("panicked"));
        p = w.spawn(free_spin_planner(&format!("planner{}", i + 1)));
    }
    let c = c.wait(MINUTE);
    let p = p.wait(MINUTE);
    assert!(c.status.success(), "controller: {}", text(&c));
    assert!(p.status.success(), "planner: {}", text(&p));
    let resumed = json(&w.path("planner2.json"))["resumed_at"]
        .as_u64()
        .unwrap();
    assert!(
        resumed > consumed_at_kill[1] && resumed < rows,
        "resumed at {resumed} after seq {} was consumed",
        consumed_at_kill[1]
    );
    let r = json(&w.path("controller.json"));
    assert_eq!(r["finished"], true, "{r:#}");
    assert_eq!(r["first_seq"], 0, "{r:#}");
    assert_eq!(r["consumed"], rows, "{r:#}");
    assert_eq!(r["rejected"], 0, "{r:#}");
    assert_eq!(
        trj_rows(&w.path("controller.trj")),
        expected,
        "the consumed free-spin stream differs from the uninterrupted plan"
    );
    eprintln!(
        "killed after seq {consumed_at_kill:?} consumed; last planner resumed at {resumed}; underruns {}",
        r["underruns"]
    );
}
