//! The operator's feed override from the live view: a viewer publishes `{"percent": N}` (JSON)
//! on the client channel `/deburr/feed_override` (Foxglove's `clientPublish`, e.g. its Publish
//! panel), and the monitor sends N to the controller on `<ns>/feed` as `deburr feed N` does
//! (the same service, the same 1-100 % bounds; the controller ramps to it within the joints'
//! limits). A malformed or out-of-range message, or one on another topic, is refused: logged,
//! and told to that viewer as an error status; the streams go on.

use deburr_ipc::{FeedPublisher, MAX_FEED_PERCENT, MIN_FEED_PERCENT};
use foxglove::websocket::{Client, ClientChannel, ServerListener, Status};
use std::sync::atomic::{AtomicU64, Ordering};

/// The client channel a viewer publishes its feed override on.
pub const FEED_TOPIC: &str = "/deburr/feed_override";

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
    if !(i64::from(MIN_FEED_PERCENT)..=i64::from(MAX_FEED_PERCENT)).contains(&n) {
        return Err(FeedRefusal::OutOfRange(n));
    }
    Ok(n as u32)
}

/// The server's listener: takes viewers' feed overrides and sends them to the controller.
pub struct ViewerFeed {
    publisher: FeedPublisher,
    /// Overrides sent to the controller.
    pub sent: AtomicU64,
    /// Messages refused.
    pub refused: AtomicU64,
}

impl ViewerFeed {
    /// A listener sending on `publisher` (an operator's end of `<ns>/feed`).
    pub fn new(publisher: FeedPublisher) -> ViewerFeed {
        ViewerFeed {
            publisher,
            sent: AtomicU64::new(0),
            refused: AtomicU64::new(0),
        }
    }

    fn refuse(&self, client: &Client, message: String) {
        self.refused.fetch_add(1, Ordering::Relaxed);
        eprintln!(
            "monitor: error: viewer {}: {message}",
            u32::from(client.id())
        );
        client.send_status(Status::error(message));
    }
}

impl ServerListener for ViewerFeed {
    fn on_message_data(&self, client: Client, channel: &ClientChannel, payload: &[u8]) {
        let percent = match parse_feed(&channel.topic, payload) {
            Ok(p) => p,
            Err(e) => return self.refuse(&client, e.to_string()),
        };
        match self.publisher.send(percent) {
            Ok(0) => self.refuse(
                &client,
                format!(
                    "feed {percent} % not taken: no controller listens on {}",
                    self.publisher.service()
                ),
            ),
            Ok(_) => {
                self.sent.fetch_add(1, Ordering::Relaxed);
                eprintln!(
                    "monitor: feed {percent} % from viewer {} sent to the controller on {}",
                    u32::from(client.id()),
                    self.publisher.service()
                );
                client.send_status(Status::info(format!("feed {percent} % sent")));
            }
            Err(e) => self.refuse(&client, format!("feed {percent} % not sent: {e}")),
        }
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
}
