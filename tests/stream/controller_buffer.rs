//! The planner refuses a controller whose subscriber buffer is not its lookahead, whichever
//! process came first (issue 15): the real `deburr planner` process against a controller that is
//! not deburr's (this test process, subscribing through iceoryx2 itself, as a cell integrator's
//! C++ or Python controller would), each test in its own iceoryx2 prefix. The error names both
//! numbers and points to the contract; nothing reaches the refused controller.

use crate::common;

use common::{poll_until, text, World};
use deburr_ipc::iceoryx2::port::subscriber::Subscriber;
use deburr_ipc::iceoryx2::prelude::{Node, ServiceName};
use deburr_ipc::{build_config, create_node, open_setpoint_service, IpcService, Namespace, Role};
use deburr_ipc::{Setpoint, DEFAULT_LOOKAHEAD};
use std::time::Duration;

const MINUTE: Duration = Duration::from_secs(60);

fn planner(w: &World) -> std::process::Command {
    let mut c = w.cmd("planner");
    c.args(["--lookahead", "64", "--controller-timeout-s", "20"]);
    c
}

/// A subscriber on `w`'s setpoint service with a buffer of `buffer` setpoints, waiting up to a
/// minute for the service to exist.
fn foreign_subscriber(
    w: &World,
    node: &Node<IpcService>,
    buffer: usize,
) -> Subscriber<IpcService, Setpoint, ()> {
    let name = ServiceName::new(&format!("{}/setpoints", w.service)).unwrap();
    let service = poll_until(MINUTE, || {
        node.service_builder(&name)
            .publish_subscribe::<Setpoint>()
            .open()
            .ok()
    })
    .unwrap_or_else(|| panic!("the planner never opened {name}"));
    service
        .subscriber_builder()
        .buffer_size(buffer)
        .create()
        .expect("a subscriber with a buffer below the service's maximum")
}

fn assert_refused_naming_both(out: &std::process::Output) {
    assert_eq!(out.status.code(), Some(1), "{}", text(out));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("a buffer of 32 setpoints")
            && err.contains("lookahead is 64")
            && err.contains("docs/controller-contract.md"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    eprintln!("planner: {}", err.trim());
}

#[test]
fn planner_first_refuses_a_controller_with_a_smaller_buffer() {
    let w = World::new("bufplanner");
    let config = build_config(None, Some(&w.prefix)).unwrap();
    let node = create_node(&config, "foreign-controller").unwrap();
    let p = w.spawn(planner(&w));
    let sub = foreign_subscriber(&w, &node, 32);
    let out = p.wait(MINUTE);
    assert_refused_naming_both(&out);
    assert!(
        sub.receive().unwrap().is_none(),
        "a setpoint reached the refused controller"
    );
}

#[test]
fn controller_first_with_a_smaller_buffer_is_refused_by_the_planner() {
    let w = World::new("bufcontroller");
    let config = build_config(None, Some(&w.prefix)).unwrap();
    let node = create_node(&config, "foreign-controller").unwrap();
    // The service exactly as the contract gives it (lookahead 64), the subscriber asking for 32.
    let ns = Namespace::new(&w.service).unwrap();
    let _service = open_setpoint_service(&node, &ns, DEFAULT_LOOKAHEAD, Role::Controller).unwrap();
    let sub = foreign_subscriber(&w, &node, 32);
    let out = w.spawn(planner(&w)).wait(MINUTE);
    assert_refused_naming_both(&out);
    assert!(sub.receive().unwrap().is_none());
}
