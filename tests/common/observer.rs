//! The tests' own reader of a controller's feedback, in a world's iceoryx2 prefix: what a
//! process test watches to know where the controller is before it kills, stops or feeds.

use super::{poll_until, World};
use deburr_ipc::iceoryx2::node::Node;
use deburr_ipc::{
    build_config, create_node, open_feedback_service, ControllerFeedback, FeedbackSubscriber,
    IpcService, Namespace, Role,
};
use std::time::Duration;

/// A feedback subscriber with the newest feedback it has seen.
pub struct Observer {
    subscriber: FeedbackSubscriber,
    last: Option<ControllerFeedback>,
    // Dropped after the subscriber (fields drop in declaration order).
    _node: Node<IpcService>,
}

impl Observer {
    /// Subscribes to the feedback of `w`'s service as an observer.
    pub fn new(w: &World) -> Observer {
        let config = build_config(None, Some(&w.prefix)).unwrap();
        let node = create_node(&config, "test-observer").unwrap();
        let ns = Namespace::new(&w.service).unwrap();
        let subscriber = open_feedback_service(&node, &ns, Role::Observer)
            .unwrap()
            .subscriber()
            .unwrap();
        Observer {
            subscriber,
            last: None,
            _node: node,
        }
    }

    /// The newest feedback seen so far (reading what arrived since the last call).
    pub fn poll(&mut self) -> Option<ControllerFeedback> {
        if let Some(fb) = self.subscriber.latest().unwrap() {
            self.last = Some(fb);
        }
        self.last
    }

    /// Waits until the controller reports `seq` or later consumed; returns that feedback.
    pub fn wait_consumed(&mut self, seq: u64, timeout: Duration) -> ControllerFeedback {
        self.wait_for(&format!("seq {seq} consumed"), timeout, |fb| {
            fb.last_consumed().is_some_and(|s| s >= seq)
        })
    }

    /// Waits until a controller is ticking (its ports are all open: it publishes feedback from
    /// its tick loop only once its setpoint subscriber exists); returns that feedback.
    pub fn wait_ticking(&mut self, timeout: Duration) -> ControllerFeedback {
        self.wait_for("a controller ticking", timeout, |fb| fb.tick > 0)
    }

    /// Waits until the feedback satisfies `pred`; fails the test naming `what` after `timeout`.
    pub fn wait_for(
        &mut self,
        what: &str,
        timeout: Duration,
        pred: impl Fn(&ControllerFeedback) -> bool,
    ) -> ControllerFeedback {
        poll_until(timeout, || self.poll().filter(|fb| pred(fb))).unwrap_or_else(|| {
            panic!(
                "no feedback with {what} within {timeout:?}; last feedback {:?}",
                self.last
            )
        })
    }
}
