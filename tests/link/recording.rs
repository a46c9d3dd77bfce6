//! A recording of a run with a robot attached (`deburr demo --robot-sim --record FILE.mcap`):
//! the robot's statuses as the ticks answered them and the commands it was sent, in the
//! controller's degrees, beside the ticks; the tick's allocations 0 with the recorder on.

use crate::common::{self, serial, text, World};
use deburr::report::mcap::read_recording;

#[test]
fn a_recording_with_the_emulator_holds_the_robots_statuses_and_the_commands_it_was_sent() {
    let _serial = serial();
    let w = World::new("link_recording");
    let (mcap, report) = (w.path("run.mcap"), w.path("demo.json"));
    let out = w
        .cmd("demo")
        .env("NO_COLOR", "1")
        .args(["--robot-sim", "--turns", "1", "--start-move", "3"])
        .args(["--link-rt-priority", common::stmo::RT_PRIORITY])
        .arg("--record")
        .arg(&mcap)
        .arg("--report")
        .arg(&report)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out));
    let report = common::json(&report);
    assert_eq!(report["tick_loop_allocations"], 0, "{report:#}");
    assert!(report["link"].is_object(), "{report:#}");
    let rec = read_recording(&mcap).unwrap();
    // One turn of the default job (the feed timing), its rows the recording's metadata's.
    let turn: u64 = rec.metadata["rows_per_turn"].parse().unwrap();
    assert_eq!(rec.seqs, (0..turn).collect::<Vec<u64>>());
    let statuses = &rec.robot_statuses;
    assert!(statuses.len() > 1000, "{} statuses", statuses.len());
    assert!(
        statuses.windows(2).all(|p| p[1].0 > p[0].0),
        "each status once, in the robot's order"
    );
    let commands = &rec.robot_commands;
    assert!(!commands.is_empty() && commands.len() <= rec.commanded.len());
    // The arm ends where it was last told to be: the robot's last status is the last command.
    let (last_status, last_command) = (statuses.last().unwrap().1, commands.last().unwrap());
    for j in 0..6 {
        assert!(
            (last_status[j] - last_command[j]).abs() < 1e-3,
            "J{}: robot {last_status:?} vs command {last_command:?}",
            j + 1
        );
    }
}
