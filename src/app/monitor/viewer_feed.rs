//! The operator's feed override from the live view, in either of Foxglove's two forms:
//! - a message `{"percent": N}` (JSON) on the client channel `/deburr/feed_override`
//!   (Foxglove's `clientPublish`, e.g. its Publish panel);
//! - the parameter `/deburr/feed_override` (an integer, %), which Foxglove's Parameters panel
//!   shows with the controller's feed and sets.
//!
//! Either way the monitor sends N to the controller on `<ns>/feed` as `deburr feed N` does (the
//! same service, the same 1-100 % bounds; the controller ramps to it within the joints' limits).
//! A malformed or out-of-range value, or a message on another topic, is refused: logged, and
//! told to that viewer as an error status; the streams go on.

use deburr_ipc::{FeedPublisher, MAX_FEED_PERCENT, MIN_FEED_PERCENT};
use foxglove::websocket::{
    AnyClient, Client, ClientChannel, GetParametersResponder, Parameter, ParameterHandler,
    ParameterValue, ServerListener, SetParametersResponder, Status,
};
use std::sync::atomic::{AtomicI64, AtomicU32, AtomicU64, Ordering};

/// The client channel a viewer publishes its feed override on.
pub const FEED_TOPIC: &str = "/deburr/feed_override";
/// The parameter a viewer reads the controller's feed from and sets the override with.
pub const FEED_PARAMETER: &str = "/deburr/feed_override";
/// The feed before any telemetry says otherwise: none known.
const FEED_UNKNOWN: u32 = 0;

/// Why a viewer's message was refused.
#[derive(Debug, PartialEq, Eq, thiserror::Error)]
pub enum FeedRefusal {
    /// The message came on a topic the monitor does not take.
    #[error("a message on {topic:?} refused: the monitor takes client messages only on {FEED_TOPIC} ({{\"percent\": {MIN_FEED_PERCENT}..{MAX_FEED_PERCENT}}})")]
    Topic {
        /// The topic the viewer advertised.
        topic: String,
    },
    /// The message is not `{"percent": N}` with N an integer.
    #[error("a feed override on {FEED_TOPIC} refused: {reason}; accepted: JSON {{\"percent\": N}} with N an integer from {MIN_FEED_PERCENT} to {MAX_FEED_PERCENT}")]
    Malformed {
        /// What was wrong.
        reason: String,
    },
    /// N is outside 1..=100.
    #[error("a feed override of {0} % on {FEED_TOPIC} refused; accepted: {MIN_FEED_PERCENT} to {MAX_FEED_PERCENT} %")]
    OutOfRange(i64),
    /// The parameter's value is not an integer.
    #[error("the parameter {FEED_PARAMETER} set to {value} refused; accepted: an integer from {MIN_FEED_PERCENT} to {MAX_FEED_PERCENT} (%)")]
    ParameterType {
        /// The value as the viewer sent it.
        value: String,
    },
}

/// The feed, %, N must be, or why it is refused.
fn in_bounds(n: i64) -> Result<u32, FeedRefusal> {
    if !(i64::from(MIN_FEED_PERCENT)..=i64::from(MAX_FEED_PERCENT)).contains(&n) {
        return Err(FeedRefusal::OutOfRange(n));
    }
    Ok(n as u32)
}

/// The feed, %, a viewer's value of [`FEED_PARAMETER`] asks for, or why it is refused. A
/// whole float (Foxglove's panel may send 50 as 50.0) is taken as that integer.
pub fn parse_feed_parameter(value: Option<&ParameterValue>) -> Result<u32, FeedRefusal> {
    let refuse = |value: String| FeedRefusal::ParameterType { value };
    match value {
        Some(ParameterValue::Integer(n)) => in_bounds(*n),
        Some(ParameterValue::Float64(x)) if x.fract() == 0.0 && x.abs() < 1e9 => {
            in_bounds(*x as i64)
        }
        Some(other) => Err(refuse(format!("{other:?}"))),
        None => Err(refuse("nothing (unset)".into())),
    }
}

/// The feed, %, a viewer's message on `topic` asks for, or why it is refused.
pub fn parse_feed(topic: &str, payload: &[u8]) -> Result<u32, FeedRefusal> {
    if topic != FEED_TOPIC {
        return Err(FeedRefusal::Topic {
            topic: topic.to_string(),
        });
    }
    let malformed = |reason: String| FeedRefusal::Malformed { reason };
    let value: serde_json::Value =
        serde_json::from_slice(payload).map_err(|e| malformed(format!("it is not JSON ({e})")))?;
    let percent = value
        .get("percent")
        .ok_or_else(|| malformed("it has no \"percent\" field".into()))?;
    let n = percent
        .as_i64()
        .ok_or_else(|| malformed(format!("\"percent\" is {percent}, not an integer")))?;
    in_bounds(n)
}

/// The server's listener and parameter handler: takes viewers' feed overrides and sends them
/// to the controller.
pub struct ViewerFeed {
    publisher: FeedPublisher,
    /// The controller's feed, %, as its telemetry last said ([`FEED_UNKNOWN`] before any).
    controller_feed: AtomicU32,
    /// Overrides sent to the controller.
    pub sent: AtomicU64,
    /// Messages refused.
    pub refused: AtomicU64,
    /// Viewers connected now.
    viewers: AtomicI64,
}

impl ViewerFeed {
    /// A listener sending on `publisher` (an operator's end of `<ns>/feed`).
    pub fn new(publisher: FeedPublisher) -> ViewerFeed {
        ViewerFeed {
            publisher,
            controller_feed: AtomicU32::new(FEED_UNKNOWN),
            sent: AtomicU64::new(0),
            refused: AtomicU64::new(0),
            viewers: AtomicI64::new(0),
        }
    }

    /// Notes the controller's feed, %, from its telemetry (what the parameter reads).
    pub fn controller_feed_is(&self, percent: u32) {
        self.controller_feed.store(percent, Ordering::Relaxed);
    }

    /// The parameter as the viewers see it: the controller's feed, unset before any telemetry.
    fn parameter(&self) -> Parameter {
        match self.controller_feed.load(Ordering::Relaxed) {
            FEED_UNKNOWN => Parameter::empty(FEED_PARAMETER),
            percent => Parameter::integer(FEED_PARAMETER, i64::from(percent)),
        }
    }

    /// Logs and counts a refusal; what to tell the viewer.
    fn refusal(&self, viewer: u32, message: String) -> String {
        self.refused.fetch_add(1, Ordering::Relaxed);
        eprintln!("monitor: error: viewer {viewer}: {message}");
        message
    }

    /// Sends `percent` to the controller for `viewer`: what to tell the viewer, as `Ok` (sent)
    /// or `Err` (refused).
    fn take(&self, viewer: u32, percent: u32) -> Result<String, String> {
        match self.publisher.send(percent) {
            Ok(0) => Err(self.refusal(
                viewer,
                format!(
                    "feed {percent} % not taken: no controller listens on {}",
                    self.publisher.service()
                ),
            )),
            Ok(_) => {
                self.sent.fetch_add(1, Ordering::Relaxed);
                eprintln!(
                    "monitor: feed {percent} % from viewer {viewer} sent to the controller on {}",
                    self.publisher.service()
                );
                Ok(format!("feed {percent} % sent"))
            }
            Err(e) => Err(self.refusal(viewer, format!("feed {percent} % not sent: {e}"))),
        }
    }
}

impl ServerListener for ViewerFeed {
    fn on_client_connect(&self) {
        let now = self.viewers.fetch_add(1, Ordering::Relaxed) + 1;
        eprintln!("monitor: a viewer connected ({now} viewing)");
    }

    fn on_client_disconnect(&self) {
        let now = self.viewers.fetch_sub(1, Ordering::Relaxed) - 1;
        eprintln!("monitor: a viewer left ({now} viewing)");
    }

    fn on_message_data(&self, client: Client, channel: &ClientChannel, payload: &[u8]) {
        let viewer = u32::from(client.id());
        let told = match parse_feed(&channel.topic, payload) {
            Ok(percent) => self.take(viewer, percent),
            Err(e) => Err(self.refusal(viewer, e.to_string())),
        };
        client.send_status(match told {
            Ok(info) => Status::info(info),
            Err(error) => Status::error(error),
        });
    }
}

impl ParameterHandler for ViewerFeed {
    fn get(
        &self,
        _client: AnyClient,
        names: Vec<String>,
        _request_id: Option<String>,
        responder: GetParametersResponder,
    ) {
        let asked = names.is_empty() || names.iter().any(|n| n == FEED_PARAMETER);
        responder.respond(if asked {
            vec![self.parameter()]
        } else {
            vec![]
        });
    }

    fn set(
        &self,
        client: AnyClient,
        parameters: Vec<Parameter>,
        _request_id: Option<String>,
        responder: SetParametersResponder,
    ) {
        let viewer = u32::from(client.id());
        for p in &parameters {
            let told = if p.name == FEED_PARAMETER {
                parse_feed_parameter(p.value.as_ref())
                    .map_err(|e| self.refusal(viewer, e.to_string()))
                    .and_then(|percent| self.take(viewer, percent))
            } else {
                Err(self.refusal(
                    viewer,
                    format!(
                        "the parameter {:?} refused: the monitor has one parameter, {FEED_PARAMETER} (an integer from {MIN_FEED_PERCENT} to {MAX_FEED_PERCENT} %)",
                        p.name
                    ),
                ))
            };
            match told {
                Ok(info) => client.send_info(info),
                Err(error) => client.send_error(error),
            }
        }
        // The value the viewer sees stays the controller's until its telemetry shows the ramp.
        responder.respond(vec![self.parameter()]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_an_integer_percent_from_1_to_100_on_the_feed_topic_is_taken() {
        assert_eq!(parse_feed(FEED_TOPIC, br#"{"percent": 50}"#), Ok(50));
        assert_eq!(parse_feed(FEED_TOPIC, br#"{"percent": 1}"#), Ok(1));
        assert_eq!(parse_feed(FEED_TOPIC, br#"{"percent": 100}"#), Ok(100));
        for (payload, needle) in [
            (&br#"{"percent": 0}"#[..], "0 %"),
            (br#"{"percent": 101}"#, "101 %"),
            (br#"{"percent": -5}"#, "-5 %"),
            (br#"{"percent": 50.5}"#, "not an integer"),
            (br#"{"percent": "fast"}"#, "not an integer"),
            (br#"{"feed": 50}"#, "no \"percent\""),
            (b"\xff\x00garbage", "not JSON"),
        ] {
            let e = parse_feed(FEED_TOPIC, payload).unwrap_err().to_string();
            assert!(e.contains(needle), "{e}");
            assert!(e.contains("accepted"), "{e}");
        }
        let e = parse_feed("/other", br#"{"percent": 50}"#).unwrap_err();
        assert!(e.to_string().contains(FEED_TOPIC), "{e}");
    }

    #[test]
    fn the_feed_parameter_takes_a_whole_number_from_1_to_100() {
        use ParameterValue::*;
        assert_eq!(parse_feed_parameter(Some(&Integer(40))), Ok(40));
        assert_eq!(parse_feed_parameter(Some(&Float64(75.0))), Ok(75));
        for (value, needle) in [
            (Some(Integer(0)), "0 %"),
            (Some(Integer(101)), "101 %"),
            (Some(Float64(50.5)), "Float64(50.5)"),
            (Some(String("50".into())), "String"),
            (Some(Bool(true)), "Bool"),
            (None, "unset"),
        ] {
            let e = parse_feed_parameter(value.as_ref())
                .unwrap_err()
                .to_string();
            assert!(e.contains(needle), "{e}");
            assert!(e.contains("accepted"), "{e}");
        }
    }
}
