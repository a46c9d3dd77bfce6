//! With the workspace's feature set (`default-features = false, features = ["std", "tracing"]`),
//! iceoryx2's own log goes to `tracing`: a capturing subscriber sees iceoryx2's warning.

mod common;

use std::sync::{Arc, Mutex};

use deburr_ipc::iceoryx2::prelude::ServiceName;
use tracing::field::{Field, Visit};
use tracing::span::{Attributes, Id, Record};
use tracing::{Event, Level, Metadata, Subscriber};

#[derive(Clone, Default)]
struct Capture(Arc<Mutex<Vec<(Level, String, String)>>>);

struct MessageVisitor(String);

impl Visit for MessageVisitor {
    fn record_debug(&mut self, field: &Field, value: &dyn std::fmt::Debug) {
        use std::fmt::Write;
        let _ = write!(self.0, "{}={:?} ", field.name(), value);
    }
}

impl Subscriber for Capture {
    fn enabled(&self, _: &Metadata<'_>) -> bool {
        true
    }
    fn new_span(&self, _: &Attributes<'_>) -> Id {
        Id::from_u64(1)
    }
    fn record(&self, _: &Id, _: &Record<'_>) {}
    fn record_follows_from(&self, _: &Id, _: &Id) {}
    fn event(&self, event: &Event<'_>) {
        let mut v = MessageVisitor(String::new());
        event.record(&mut v);
        let m = event.metadata();
        self.0
            .lock()
            .unwrap()
            .push((*m.level(), m.target().to_owned(), v.0));
    }
    fn enter(&self, _: &Id) {}
    fn exit(&self, _: &Id) {}
}

#[test]
fn iceoryx2_log_is_routed_to_tracing() {
    let capture = Capture::default();
    let events = capture.0.clone();
    let env = common::env("log");
    tracing::subscriber::with_default(capture, || {
        let node = env.node("logger");
        // iceoryx2 warns (and corrects it to 1) when asked for a subscriber buffer of 0.
        let _svc = node
            .service_builder(&ServiceName::new("deburr/test/log").unwrap())
            .publish_subscribe::<u64>()
            .subscriber_max_buffer_size(0)
            .open_or_create()
            .unwrap();
    });
    let events = events.lock().unwrap();
    let warning = events
        .iter()
        .find(|(_, _, msg)| msg.contains("buffers size to 0") || msg.contains("buffer size to 0"))
        .unwrap_or_else(|| panic!("no iceoryx2 warning captured; got {events:?}"));
    eprintln!("captured: {warning:?}");
    assert_eq!(warning.0, Level::WARN);
    assert!(warning.1.starts_with("iceoryx2"), "target {}", warning.1);
    assert!(warning.2.contains("origin="), "{}", warning.2);
}
