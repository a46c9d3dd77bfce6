//! In-process tests of the setpoint and feedback services against real iceoryx2 shared memory.

mod common;

use std::time::{Duration, Instant};

use deburr_ipc::iceoryx2::prelude::{ServiceName, ZeroCopySend};
use deburr_ipc::iceoryx2::service::builder::publish_subscribe::{
    PublishSubscribeOpenError, PublishSubscribeOpenOrCreateError,
};
use deburr_ipc::*;

fn setpoint(seq: u64) -> Setpoint {
    let mut sp = Setpoint {
        seq,
        publish_time_ns: monotonic_ns(),
        total_rows: 100,
        job_fingerprint: 0xdeb0_0001,
        solve_ns: 12_345,
        joints: [0.1, -0.2, 0.3, -0.4, 0.5, seq as f64],
        position_error_m: 1e-6,
        orientation_error_rad: 2e-6,
        turn: 1,
        edge: 2,
        index_in_edge: 3,
        iterations: 7,
        ..Setpoint::default()
    };
    sp.set_status(ReachStatusCode::Singular);
    sp.set_end_of_job(seq == 99);
    sp
}

#[test]
fn setpoint_round_trip() {
    let env = common::env("rt");
    let planner = env.node("planner");
    let controller = env.node("controller");
    let ctl = open_setpoint_service(
        &controller,
        &common::ns(),
        DEFAULT_LOOKAHEAD,
        Role::Controller,
    )
    .unwrap();
    let sub = ctl.subscriber().unwrap();
    assert_eq!(sub.buffer_size(), DEFAULT_LOOKAHEAD);
    let pl =
        open_setpoint_service(&planner, &common::ns(), DEFAULT_LOOKAHEAD, Role::Planner).unwrap();
    assert_eq!(pl.name(), "deburr/m16ib/setpoints");
    let publisher = pl.publisher(Duration::from_secs(1)).unwrap();
    assert_eq!(publisher.controller_count(), 1);

    for seq in [0, 1, 99] {
        publisher.send(&setpoint(seq)).unwrap();
    }
    for seq in [0, 1, 99] {
        let got = sub.receive().unwrap().expect("a setpoint");
        let mut want = setpoint(seq);
        want.publish_time_ns = got.publish_time_ns;
        assert_eq!(got, want);
        assert_eq!(got.status(), Ok(ReachStatusCode::Singular));
        assert_eq!(got.is_end_of_job(), Ok(seq == 99));
    }
    assert_eq!(sub.receive().unwrap(), None);
    assert_eq!(sub.planner_count(), 1);
}

#[test]
fn send_without_controller_is_not_delivered() {
    let env = common::env("noctl");
    let planner = env.node("planner");
    let pl = open_setpoint_service(&planner, &common::ns(), 8, Role::Planner).unwrap();
    let publisher = pl.publisher(Duration::from_millis(100)).unwrap();
    let err = publisher.send(&setpoint(0)).unwrap_err();
    assert!(matches!(err, IpcError::NoController { .. }), "{err}");
    assert!(err.is_not_delivered());
    assert!(err.to_string().contains("deburr/m16ib/setpoints"), "{err}");
}

#[test]
fn lookahead_mismatch_is_refused_with_a_clear_error() {
    let env = common::env("qos");
    let controller = env.node("controller");
    let planner = env.node("planner");
    let _ctl = open_setpoint_service(&controller, &common::ns(), 32, Role::Controller).unwrap();

    // Bigger than the existing buffer: iceoryx2 itself refuses (DoesNotSupportRequestedMinBufferSize).
    let err = open_setpoint_service(&planner, &common::ns(), 64, Role::Planner).unwrap_err();
    assert_eq!(
        err.to_string(),
        "the setpoint service deburr/m16ib/setpoints exists with a subscriber buffer of 32; \
         this planner asked for lookahead 64: start both with the same --lookahead (a controller \
         that is not deburr's: its subscriber buffer is the lookahead, see \
         docs/controller-contract.md)"
    );
    // Smaller: iceoryx2 would accept it, we do not.
    let err = open_setpoint_service(&planner, &common::ns(), 16, Role::Planner).unwrap_err();
    assert!(
        matches!(
            err,
            IpcError::LookaheadMismatch {
                existing: 32,
                requested: 16,
                ..
            }
        ),
        "{err}"
    );
    assert!(open_setpoint_service(&planner, &common::ns(), 32, Role::Planner).is_ok());
    assert!(matches!(
        open_setpoint_service(&planner, &common::ns(), 0, Role::Planner),
        Err(IpcError::InvalidLookahead { lookahead: 0 })
    ));
}

#[test]
fn other_qos_mismatch_names_the_setting() {
    let env = common::env("qos2");
    let other = env.node("other-version");
    let planner = env.node("planner");
    let name = ServiceName::new("deburr/m16ib/setpoints").unwrap();
    // A "previous deburr version" that created the service with two publishers allowed.
    let _svc = other
        .service_builder(&name)
        .publish_subscribe::<Setpoint>()
        .max_publishers(2)
        .max_subscribers(1)
        .subscriber_max_buffer_size(64)
        .history_size(0)
        .subscriber_max_borrowed_samples(1)
        .enable_safe_overflow(false)
        .max_nodes(8)
        .create()
        .unwrap();
    let err = open_setpoint_service(&planner, &common::ns(), 64, Role::Planner).unwrap_err();
    assert!(
        matches!(
            &err,
            IpcError::QosMismatch {
                setting: "max publishers",
                ..
            }
        ),
        "{err}"
    );
    assert!(err.to_string().contains("max publishers = 2"), "{err}");
}

#[test]
fn second_publisher_and_second_subscriber_are_refused() {
    let env = common::env("two");
    let a = env.node("planner-a");
    let b = env.node("planner-b");
    let sa = open_setpoint_service(&a, &common::ns(), 8, Role::Planner).unwrap();
    let sb = open_setpoint_service(&b, &common::ns(), 8, Role::Planner).unwrap();
    let _p = sa.publisher(Duration::from_millis(100)).unwrap();
    let err = sb.publisher(Duration::from_millis(100)).unwrap_err();
    assert_eq!(
        err.to_string(),
        "another planner is already publishing on deburr/m16ib/setpoints; stop it first (only one is accepted)"
    );
    let _s = sa.subscriber().unwrap();
    let err = sb.subscriber().unwrap_err();
    assert!(matches!(err, IpcError::AnotherSubscriber { .. }), "{err}");

    let fa = open_feedback_service(&a, &common::ns(), Role::Controller).unwrap();
    let fb = open_feedback_service(&b, &common::ns(), Role::Controller).unwrap();
    let _fp = fa.publisher().unwrap();
    let err = fb.publisher().unwrap_err();
    assert!(
        err.to_string()
            .starts_with("another controller is already publishing on deburr/m16ib/feedback"),
        "{err}"
    );
}

/// The same service name, another layout: what a peer built from an incompatible deburr sees.
#[derive(Debug, Clone, Copy, Default, ZeroCopySend)]
#[type_name("deburr.Setpoint.v3")]
#[repr(C)]
struct SetpointV3 {
    seq: u64,
    joints: [f64; 7],
}

#[test]
fn layout_mismatch_is_refused() {
    let env = common::env("layout");
    let v3 = env.node("v3-peer");
    let ours = env.node("v2-peer");
    let name = ServiceName::new("deburr/m16ib/setpoints").unwrap();
    let _svc = v3
        .service_builder(&name)
        .publish_subscribe::<SetpointV3>()
        .max_publishers(1)
        .max_subscribers(1)
        .subscriber_max_buffer_size(64)
        .history_size(0)
        .subscriber_max_borrowed_samples(1)
        .enable_safe_overflow(false)
        .max_nodes(8)
        .open_or_create()
        .unwrap();
    let err = open_setpoint_service(&ours, &common::ns(), 64, Role::Controller).unwrap_err();
    match &err {
        IpcError::LayoutMismatch {
            existing_type,
            existing_size,
            expected_type,
            expected_size,
            ..
        } => {
            assert_eq!(existing_type, "deburr.Setpoint.v3");
            assert_eq!(*existing_size, 64);
            assert_eq!(*expected_type, "deburr.Setpoint.v2");
            assert_eq!(*expected_size, 136);
        }
        other => panic!("expected a layout mismatch, got {other}"),
    }
    assert!(
        err.to_string()
            .starts_with("layout version mismatch on deburr/m16ib/setpoints"),
        "{err}"
    );
}

#[test]
fn a_v3_peer_cannot_open_our_service() {
    let env = common::env("layout2");
    let ours = env.node("v2-peer");
    let v3 = env.node("v3-peer");
    let _ours = open_setpoint_service(&ours, &common::ns(), 64, Role::Controller).unwrap();
    let err = v3
        .service_builder(&ServiceName::new("deburr/m16ib/setpoints").unwrap())
        .publish_subscribe::<SetpointV3>()
        .open_or_create()
        .unwrap_err();
    assert_eq!(
        err,
        PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(
            PublishSubscribeOpenError::IncompatibleTypes
        )
    );
}

#[test]
fn full_buffer_send_waits_then_reports_a_stalled_controller() {
    let env = common::env("bp");
    let planner = env.node("planner");
    let controller = env.node("controller");
    let pl = open_setpoint_service(&planner, &common::ns(), 4, Role::Planner).unwrap();
    let publisher = pl.publisher(Duration::from_millis(300)).unwrap();
    let ctl = open_setpoint_service(&controller, &common::ns(), 4, Role::Controller).unwrap();
    let sub = ctl.subscriber().unwrap(); // connected, never reads until the end

    for seq in 0..4 {
        publisher.send(&setpoint(seq)).unwrap();
    }
    let start = Instant::now();
    let err = publisher.send(&setpoint(4)).unwrap_err();
    let waited = start.elapsed();
    match &err {
        IpcError::ControllerStalled {
            waited: reported, ..
        } => {
            assert!(*reported >= Duration::from_millis(300), "{reported:?}");
        }
        other => panic!("expected a stalled controller, got {other}"),
    }
    assert!(
        waited >= Duration::from_millis(300) && waited < Duration::from_secs(2),
        "{waited:?}"
    );
    assert!(
        err.to_string()
            .starts_with("controller stopped consuming for 3"),
        "{err}"
    );

    // The 5th setpoint was not delivered; the first four are intact, and after reading one the
    // planner can send the 5th again.
    assert_eq!(sub.receive().unwrap().map(|s| s.seq), Some(0));
    publisher.send(&setpoint(4)).unwrap();
    let seqs: Vec<u64> = std::iter::from_fn(|| sub.receive().unwrap())
        .map(|s| s.seq)
        .collect();
    assert_eq!(seqs, vec![1, 2, 3, 4]);
}

#[test]
fn send_does_not_wait_before_the_controller_connected() {
    let env = common::env("bp0");
    let planner = env.node("planner");
    let controller = env.node("controller");
    // Subscriber first: it cannot connect to a publisher that does not exist yet.
    let ctl = open_setpoint_service(&controller, &common::ns(), 4, Role::Controller).unwrap();
    let sub = ctl.subscriber().unwrap();
    let pl = open_setpoint_service(&planner, &common::ns(), 4, Role::Planner).unwrap();
    let publisher = pl.publisher(Duration::from_secs(5)).unwrap();
    for seq in 0..4 {
        publisher.send(&setpoint(seq)).unwrap();
    }
    let start = Instant::now();
    let err = publisher.send(&setpoint(4)).unwrap_err();
    assert!(matches!(err, IpcError::NoController { .. }), "{err}");
    assert!(start.elapsed() < Duration::from_millis(500));
    // The buffered four are delivered once the controller receives (which connects it).
    let seqs: Vec<u64> = std::iter::from_fn(|| sub.receive().unwrap())
        .map(|s| s.seq)
        .collect();
    assert_eq!(seqs, vec![0, 1, 2, 3]);
    publisher.send(&setpoint(4)).unwrap();
    assert_eq!(sub.receive().unwrap().map(|s| s.seq), Some(4));
}

fn feedback(tick: u64) -> ControllerFeedback {
    let mut fb = ControllerFeedback {
        last_consumed_seq: tick,
        consumed: tick + 1,
        underruns: 2,
        job_fingerprint: 0xdeb0_0001,
        tick,
        publish_time_ns: monotonic_ns(),
        ..ControllerFeedback::default()
    };
    fb.set_state(ControllerState::Running);
    fb
}

#[test]
fn feedback_history_reaches_a_late_subscriber() {
    let env = common::env("fb");
    let controller = env.node("controller");
    let planner = env.node("planner");
    let ctl = open_feedback_service(&controller, &common::ns(), Role::Controller).unwrap();
    let publisher = ctl.publisher().unwrap();
    for tick in 0..5 {
        assert_eq!(publisher.send(&feedback(tick)).unwrap(), 0);
    }
    // The planner starts later: it gets the last feedback (tick 4), not the older ones ...
    let pl = open_feedback_service(&planner, &common::ns(), Role::Planner).unwrap();
    let sub = pl.subscriber().unwrap();
    // ... once the controller's publisher has run its connection update (any send or connect).
    assert_eq!(sub.latest().unwrap(), None);
    publisher.connect().unwrap();
    let got = sub.latest().unwrap().expect("history");
    assert_eq!(got.tick, 4);
    assert_eq!(got.state(), Ok(ControllerState::Running));
    assert_eq!(sub.latest().unwrap(), None);
    // Later feedback overwrites older unread feedback (safe overflow, buffer 1).
    for tick in 5..9 {
        publisher.send(&feedback(tick)).unwrap();
    }
    assert_eq!(sub.latest().unwrap().map(|f| f.tick), Some(8));
}

#[test]
fn feedback_history_is_delivered_by_the_next_publish() {
    let env = common::env("fb2");
    let controller = env.node("controller");
    let planner = env.node("planner");
    let publisher = open_feedback_service(&controller, &common::ns(), Role::Controller)
        .unwrap()
        .publisher()
        .unwrap();
    publisher.send(&feedback(41)).unwrap();
    let sub = open_feedback_service(&planner, &common::ns(), Role::Planner)
        .unwrap()
        .subscriber()
        .unwrap();
    publisher.send(&feedback(42)).unwrap();
    assert_eq!(sub.latest().unwrap().map(|f| f.tick), Some(42));
}

#[test]
fn shared_memory_is_owner_only() {
    use std::os::unix::fs::PermissionsExt;
    let env = common::env("perm");
    let planner = env.node("planner");
    let controller = env.node("controller");
    let publisher = open_setpoint_service(&planner, &common::ns(), 4, Role::Planner)
        .unwrap()
        .publisher(Duration::from_millis(100))
        .unwrap();
    let _sub = open_setpoint_service(&controller, &common::ns(), 4, Role::Controller)
        .unwrap()
        .subscriber()
        .unwrap();
    let _fb = open_feedback_service(&controller, &common::ns(), Role::Controller)
        .unwrap()
        .publisher()
        .unwrap();
    publisher.send(&setpoint(0)).unwrap();
    let prefix = env.prefix();
    let mut checked = 0;
    for entry in std::fs::read_dir("/dev/shm").unwrap() {
        let entry = entry.unwrap();
        let name = entry.file_name().to_string_lossy().into_owned();
        if !name.starts_with(&prefix) {
            continue;
        }
        let mode = entry.metadata().unwrap().permissions().mode() & 0o777;
        if name.ends_with(".global_mgmt") {
            // iceoryx2 0.10's per-prefix node counter is created world-accessible on purpose.
            continue;
        }
        assert_eq!(mode & 0o077, 0, "{name} has mode {mode:o}");
        checked += 1;
    }
    assert!(
        checked >= 4,
        "only {checked} shared memory files found for prefix {prefix}"
    );
}

/// A controller that is not deburr's subscribes on the service opened with the QoS of the
/// contract, but asks iceoryx2 for a buffer of its own (iceoryx2 accepts anything up to the
/// service's maximum).
fn foreign_subscriber(
    node: &deburr_ipc::iceoryx2::prelude::Node<IpcService>,
    buffer: usize,
) -> deburr_ipc::iceoryx2::port::subscriber::Subscriber<IpcService, Setpoint, ()> {
    let name = ServiceName::new("deburr/m16ib/setpoints").unwrap();
    node.service_builder(&name)
        .publish_subscribe::<Setpoint>()
        .open()
        .unwrap()
        .subscriber_builder()
        .buffer_size(buffer)
        .create()
        .unwrap()
}

/// `err` refuses a controller buffer of 32 against a lookahead of 64, naming both and the contract.
fn assert_refused_32_of_64(err: &IpcError) {
    assert!(
        matches!(
            err,
            IpcError::ControllerBufferMismatch {
                buffer: 32,
                lookahead: 64,
                ..
            }
        ),
        "{err}"
    );
    assert!(!err.is_not_delivered(), "{err}");
    let shown = err.to_string();
    assert!(
        shown.contains("a buffer of 32 setpoints")
            && shown.contains("lookahead is 64")
            && shown.contains("docs/controller-contract.md"),
        "{shown}"
    );
}

#[test]
fn a_controller_buffer_other_than_the_lookahead_is_refused_in_either_order() {
    let env = common::env("buffer");
    let planner = env.node("planner");
    let foreign = env.node("foreign-controller");

    // Planner first: the planner's next send refuses the newcomer before delivering anything.
    let svc = open_setpoint_service(&planner, &common::ns(), 64, Role::Planner).unwrap();
    let publisher = svc.publisher(Duration::from_millis(100)).unwrap();
    let sub = foreign_subscriber(&foreign, 32);
    let err = publisher.send(&setpoint(0)).unwrap_err();
    assert_refused_32_of_64(&err);
    assert!(sub.receive().unwrap().is_none(), "a setpoint reached it");
    // It stays refused, send after send.
    assert!(publisher.send(&setpoint(0)).is_err());

    // Replaced by a controller with the right buffer: accepted.
    drop(sub);
    let sub = foreign_subscriber(&foreign, 64);
    publisher.send(&setpoint(0)).unwrap();
    assert_eq!(sub.receive().unwrap().map(|s| s.seq), Some(0));

    // Replaced by a wrong one again, with the planner looking at the count in between.
    drop(sub);
    assert_eq!(svc.controller_count(), 0);
    let _sub = foreign_subscriber(&foreign, 16);
    assert!(matches!(
        publisher.send(&setpoint(1)),
        Err(IpcError::ControllerBufferMismatch { buffer: 16, .. })
    ));
    drop(_sub);
    drop(publisher);
    drop(svc);

    // Controller first: the planner refuses it when it opens the service.
    let _ctl_svc = open_setpoint_service(&foreign, &common::ns(), 64, Role::Controller).unwrap();
    let _sub = foreign_subscriber(&foreign, 32);
    let err = open_setpoint_service(&planner, &common::ns(), 64, Role::Planner).unwrap_err();
    assert_refused_32_of_64(&err);
    // A controller (or observer) opening the service does not judge other subscribers.
    assert!(open_setpoint_service(&foreign, &common::ns(), 64, Role::Controller).is_ok());
}

/// An operator's override reaches the controller's subscriber, the newest of several wins,
/// and a value published by a process-lifetime publisher that has gone (as `deburr feed` does
/// when it exits) is still read.
#[test]
fn a_feed_override_reaches_the_controller_and_survives_its_publisher() {
    let env = common::env("feed");
    let controller = env.node("controller");
    let operator = env.node("operator");
    let sub = open_feed_service(&controller, &common::ns(), Role::Controller)
        .unwrap()
        .subscriber()
        .unwrap();
    assert_eq!(sub.latest().unwrap(), None);
    let service = open_feed_service(&operator, &common::ns(), Role::Operator).unwrap();
    assert_eq!(service.name(), "deburr/m16ib/feed");
    let publisher = service.publisher().unwrap();
    assert_eq!(publisher.send(30).unwrap(), 1, "one controller listening");
    assert_eq!(publisher.send(45).unwrap(), 1);
    let got = sub.latest().unwrap().expect("an override");
    assert_eq!((got.percent(), got.sender_id), (Ok(45), std::process::id()));
    assert!(got.publish_time_ns > 0);
    assert_eq!(sub.latest().unwrap(), None, "read once");
    // A second operator, gone before the controller reads.
    let second = service.publisher().unwrap();
    assert_eq!(sub.latest().unwrap(), None); // connects
    second.send(80).unwrap();
    drop(second);
    drop(publisher);
    assert_eq!(sub.latest().unwrap().map(|f| f.percent), Some(80));
    // Out of range: delivered as sent, refused by the reader's check.
    let third = service.publisher().unwrap();
    third.send(0).unwrap();
    assert_eq!(
        sub.latest().unwrap().unwrap().percent(),
        Err(WireError::FeedOutOfRange(0))
    );
}

#[test]
fn a_feed_with_no_controller_reaches_nobody() {
    let env = common::env("feednoctl");
    let operator = env.node("operator");
    let publisher = open_feed_service(&operator, &common::ns(), Role::Operator)
        .unwrap()
        .publisher()
        .unwrap();
    assert_eq!(publisher.send(50).unwrap(), 0);
}
