//! `deburr monitor`, the live view (docs/monitor.md): a real demo and a real monitor on an
//! ephemeral port, read by viewers speaking Foxglove's WebSocket protocol (the Python
//! `websockets` package, tests/stream/monitor_client.py): a first viewer gets every advertised
//! channel at the tick rate, a second joining late gets them too, a feed override published from
//! the view reaches the controller (its ticks and its report show it), as a message and as the
//! `/deburr/feed_override` parameter, and bad viewer messages and values are refused without
//! stopping the stream; the tick still allocates nothing and takes no lock.
//! A port in use is a clear error. The viewer test is ignored without python3's `websockets`
//! (build.rs probes; CI installs it and always runs it).

use crate::common::{json, text, World};
use std::net::TcpListener;
use std::path::Path;
use std::process::Command;
use std::time::Duration;

const MINUTE: Duration = Duration::from_secs(60);

/// The channels the monitor advertises.
const TOPICS: [&str; 6] = [
    "/joint_states",
    "/tf",
    "/scene",
    "/deburr/tick",
    "/deburr/setpoint",
    "/deburr/feedback",
];

fn client_script() -> &'static Path {
    Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/stream/monitor_client.py"
    ))
}

/// `deburr monitor` in `w` on port 0; its URL from its listening line.
fn start_monitor(w: &World) -> (crate::common::Proc, String) {
    let mut cmd = w.cmd("monitor");
    cmd.args(["--service", &w.service, "--listen", "127.0.0.1:0"]);
    let monitor = w.spawn(cmd);
    let line = monitor.wait_line("monitor: listening on ws://", MINUTE);
    let url = line
        .split_whitespace()
        .find(|s| s.starts_with("ws://"))
        .expect("a ws:// address")
        .to_string();
    (monitor, url)
}

#[test]
#[cfg_attr(
    not(deburr_python_websockets),
    ignore = "needs python3 with the websockets package (pip install websockets; .ci/run installs it)"
)]
fn viewers_get_every_channel_at_the_tick_rate_and_set_the_feed() {
    let w = World::new("monitor_view");
    let (monitor, url) = start_monitor(&w);
    let mut client = Command::new("python3");
    client.arg(client_script()).arg(&url).arg("scenario");
    let viewers = w.spawn(client);
    viewers.wait_line("SUBSCRIBED", MINUTE);
    let report = w.path("report.json");
    let mut demo = w.cmd("demo");
    demo.args(["--turns", "2", "--period-ms", "10", "--report"])
        .arg(&report);
    let demo = w.spawn(demo);
    let result = viewers.wait_line("RESULT ", 3 * MINUTE);
    let result: serde_json::Value = serde_json::from_str(&result["RESULT ".len()..]).unwrap();
    let demo = demo.wait(3 * MINUTE);
    assert!(demo.status.success(), "demo: {}", text(&demo));
    let viewers = viewers.wait(MINUTE);
    assert!(viewers.status.success(), "viewers: {}", text(&viewers));

    for who in ["first", "late"] {
        let v = &result[who];
        for topic in TOPICS {
            assert!(
                v["counts"][topic].as_u64() > Some(0),
                "{who}: no {topic}: {result:#}"
            );
        }
        assert_eq!(v["bad_json"], 0, "{who}: {result:#}");
        assert_eq!(
            v["increasing"], true,
            "{who}: ticks out of order: {result:#}"
        );
        // At the tick rate: a tick message for (nearly) every tick of the window it watched
        // (the monitor's reading is not real-time, so a host that stalls it past the 64-tick
        // telemetry buffer may lose a few, never most).
        let (got, span) = (
            v["tick_messages"].as_f64().unwrap(),
            v["tick_span"].as_f64().unwrap(),
        );
        assert!(
            span >= 20.0 && got >= 0.8 * span,
            "{who}: {got} tick messages over {span} ticks: {result:#}"
        );
    }
    assert!(
        result["late"]["first_tick"].as_u64() > result["first"]["first_tick"].as_u64(),
        "the second viewer joined late: {result:#}"
    );
    // The feed override from the view reached the controller, as `deburr feed 50` does.
    assert_eq!(
        result["feeds_seen"],
        serde_json::json!([50, 80, 100]),
        "{result:#}"
    );
    assert_eq!(
        result["infos"],
        serde_json::json!(["feed 50 % sent"]),
        "{result:#}"
    );
    let r = json(&report);
    let overrides = r["motion"]["feed_overrides"].as_array().unwrap();
    assert_eq!(overrides.len(), 2, "{r:#}");
    assert_eq!(overrides[0]["to_percent"], 50, "{r:#}");
    assert_eq!(overrides[1]["to_percent"], 80, "{r:#}");
    // The parameter: read as the controller's feed (50 %), set to 80 (the viewer watching it
    // sees the controller take it), and 150 refused, the value staying the controller's.
    let p = &result["parameter"];
    assert_eq!(p["read"], serde_json::json!([50]), "{result:#}");
    // (The answer to the set is the controller's feed then: 50, or 80 on a host that held the
    // monitor back past the controller's next tick.)
    assert!(
        [serde_json::json!([50]), serde_json::json!([80])].contains(&p["after_set"]),
        "{result:#}"
    );
    assert!(
        p["updates"]
            .as_array()
            .unwrap()
            .contains(&serde_json::json!(80)),
        "{result:#}"
    );
    assert_eq!(p["after_refusal"], serde_json::json!([80]), "{result:#}");
    assert_eq!(
        p["infos"],
        serde_json::json!(["feed 80 % sent"]),
        "{result:#}"
    );
    let errors = p["errors"].as_array().unwrap();
    assert_eq!(errors.len(), 1, "{result:#}");
    assert!(
        errors[0].as_str().unwrap().contains("150 %")
            && errors[0].as_str().unwrap().contains("accepted: 1 to 100"),
        "{result:#}"
    );
    assert!(p["ticks_after_refusal"].as_u64() >= Some(20), "{result:#}");
    // Refused, each with a reason and what is accepted; the stream went on.
    let errors: Vec<&str> = result["errors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e.as_str().unwrap())
        .collect();
    assert_eq!(errors.len(), 3, "{result:#}");
    assert!(
        errors[0].contains("0 %") && errors[0].contains("accepted: 1 to 100"),
        "{errors:?}"
    );
    assert!(errors[1].contains("not JSON"), "{errors:?}");
    assert!(errors[2].contains("/deburr/other"), "{errors:?}");
    assert!(
        result["ticks_after_refusals"].as_u64() >= Some(20),
        "{result:#}"
    );
    // The telemetry is published off the tick: the tick still allocates nothing, locks nothing.
    assert_eq!(r["tick_loop_allocations"], 0, "{r:#}");
    assert_eq!(r["tick_loop_locks"], 0, "{r:#}");
    assert_eq!(r["lost_records"], 0, "{r:#}");

    monitor.signal(libc::SIGINT);
    let out = monitor.wait(MINUTE);
    assert!(out.status.success(), "monitor: {}", text(&out));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("2 feed overrides sent, 4 viewer messages refused"),
        "{stderr}"
    );
    assert!(
        stderr.contains("monitor: error: viewer"),
        "refusals are logged: {stderr}"
    );
    assert!(
        stderr.contains("monitor: a viewer connected (2 viewing)")
            && stderr.contains("monitor: a viewer left"),
        "viewers coming and going are logged: {stderr}"
    );
}

#[test]
fn a_port_in_use_is_a_clear_error() {
    let w = World::new("monitor_port");
    let taken = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = taken.local_addr().unwrap().to_string();
    let out = w
        .cmd("monitor")
        .args(["--service", &w.service, "--listen", &addr])
        .output()
        .unwrap();
    assert!(!out.status.success(), "{}", text(&out));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains(&format!("cannot listen on {addr}")),
        "{stderr}"
    );
    assert!(stderr.contains("accepted: a free ADDR:PORT"), "{stderr}");
    let out = w
        .cmd("monitor")
        .args(["--listen", "localhost:no"])
        .output()
        .unwrap();
    assert!(!out.status.success(), "{}", text(&out));
    assert!(text(&out).contains("--listen"), "{}", text(&out));
}
