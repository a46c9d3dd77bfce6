//! `deburr monitor`: the live view of a running controller, as a Foxglove WebSocket server
//! (Foxglove's own SDK, the `foxglove` crate) that any number of viewers open, on this host or
//! across the network. It is an observer of the controller's iceoryx2 services in a process of
//! its own: it reads `<ns>/telemetry` (what each tick did, published off the tick by the
//! controller's reporter) and `<ns>/feedback`, and sends a viewer's feed override on `<ns>/feed`
//! as `deburr feed` does (`viewer_feed`: a client channel, or the `/deburr/feed_override`
//! parameter). The control path stays on the host: only telemetry
//! leaves it, and the feed override, bounded 1-100 %, is the one thing a viewer can send.
//!
//! Nothing here can slow the controller: the controller's telemetry publisher never waits for
//! this process (a full buffer loses its oldest sample), and a viewer that stops reading never
//! blocks this process's reading either: the SDK queues each viewer's messages in a bounded
//! queue (`BACKLOG` messages) that drops the oldest when full, on its own threads.

mod channels;
mod viewer_feed;

pub use channels::LiveChannels;
pub use viewer_feed::{ViewerFeed, FEED_PARAMETER, FEED_TOPIC};

use crate::job::BlockPath;
use crate::kinematics::RobotModel;
use crate::stream::{install_stop_handlers, stop_requested};
use deburr_ipc::{
    build_config, create_node, open_feed_service, open_feedback_service, open_telemetry_service,
    IpcError, Namespace, Role,
};
use foxglove::websocket::Capability;
use foxglove::{Context, WebSocketServer};
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Duration;

/// The default address the live view listens on (Foxglove's own default port).
pub const DEFAULT_LISTEN: &str = "127.0.0.1:8765";
/// Messages queued per viewer before the oldest are dropped (~5 s of a 40 ms run's messages).
const BACKLOG: usize = 1024;
/// How often the monitor reads the services (the telemetry buffer holds 64 ticks).
const POLL: Duration = Duration::from_millis(5);

/// What `deburr monitor` watches and where it listens.
pub struct MonitorOptions {
    /// Address and port the WebSocket server binds (port 0: the OS picks one).
    pub listen: SocketAddr,
    /// The controller's service namespace.
    pub namespace: Namespace,
    /// iceoryx2 config file, as the controller's.
    pub iox_config: Option<PathBuf>,
    /// The arm the joints are of (their names, the link frames).
    pub model: RobotModel,
    /// The job's block, drawn on `/scene`, when known.
    pub block: Option<BlockPath>,
}

/// Why the monitor could not run.
#[derive(Debug, thiserror::Error)]
pub enum MonitorError {
    /// An iceoryx2 service could not be opened.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// The WebSocket server could not listen.
    #[error("cannot listen on {addr}: {reason}; accepted: a free ADDR:PORT this host has (port 0 picks a free one), e.g. --listen 127.0.0.1:8765 or --listen 0.0.0.0:8765")]
    Listen {
        /// The address asked for.
        addr: SocketAddr,
        /// What the SDK and the OS said.
        reason: String,
    },
    /// The channels could not be advertised.
    #[error("the live view's channels could not be made: {0}")]
    Channels(String),
}

/// What a monitor run did, counted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MonitorSummary {
    /// Telemetry samples read.
    pub ticks: u64,
    /// Feedback samples read.
    pub feedbacks: u64,
    /// Feed overrides sent for viewers.
    pub feed_sent: u64,
    /// Viewer messages refused.
    pub refused: u64,
}

/// Runs the monitor until SIGINT or SIGTERM: opens the services, starts the WebSocket server
/// (calls `on_ready` with the bound address), then reads the services and sends their
/// messages to the viewers.
pub fn run_monitor(
    options: &MonitorOptions,
    on_ready: impl FnOnce(SocketAddr),
) -> Result<MonitorSummary, MonitorError> {
    let config = build_config(options.iox_config.as_deref(), None)?;
    let node = create_node(&config, "deburr-monitor")?;
    let ns = &options.namespace;
    let telemetry = open_telemetry_service(&node, ns, Role::Observer)?.subscriber()?;
    let feedback = open_feedback_service(&node, ns, Role::Observer)?.subscriber()?;
    let feed = open_feed_service(&node, ns, Role::Operator)?.publisher()?;
    let viewer_feed = Arc::new(ViewerFeed::new(feed));

    let ctx = Context::new();
    let mut live = LiveChannels::new(&ctx, &options.model, options.block)
        .map_err(|e| MonitorError::Channels(e.to_string()))?;
    let ip = options.listen.ip();
    let host = if ip.is_ipv6() {
        format!("[{ip}]")
    } else {
        ip.to_string()
    };
    let server = WebSocketServer::new()
        .name("deburr monitor")
        .bind(host, options.listen.port())
        .context(&ctx)
        .capabilities([Capability::ClientPublish])
        .supported_encodings(["json"])
        .message_backlog_size(BACKLOG)
        .listener(viewer_feed.clone())
        .parameter_handler(viewer_feed.clone())
        .start_blocking()
        .map_err(|e| MonitorError::Listen {
            addr: options.listen,
            reason: e.to_string(),
        })?;
    install_stop_handlers();
    on_ready(SocketAddr::new(ip, server.port()));

    let mut feed_shown = None;
    let mut read_error_logged = false;
    let mut report = |what: &str, e: IpcError| {
        if !read_error_logged {
            eprintln!("monitor: error: reading {what} failed (the view goes on): {e}");
            read_error_logged = true;
        }
    };
    while !stop_requested() {
        loop {
            match telemetry.receive() {
                Ok(Some(t)) => {
                    live.telemetry(&t);
                    if feed_shown != Some(t.feed_percent) {
                        // The parameter's subscribers see the controller's feed as it ramps.
                        feed_shown = Some(t.feed_percent);
                        viewer_feed.controller_feed_is(t.feed_percent);
                        server.publish_parameter_values(vec![
                            foxglove::websocket::Parameter::integer(
                                FEED_PARAMETER,
                                i64::from(t.feed_percent),
                            ),
                        ]);
                    }
                }
                Ok(None) => break,
                Err(e) => {
                    report("the telemetry", e);
                    break;
                }
            }
        }
        match feedback.latest() {
            Ok(Some(fb)) => live.feedback(&fb),
            Ok(None) => {}
            Err(e) => report("the feedback", e),
        }
        std::thread::sleep(POLL);
    }
    server.stop().wait_blocking();
    Ok(MonitorSummary {
        ticks: live.ticks,
        feedbacks: live.feedbacks,
        feed_sent: viewer_feed.sent.load(Ordering::Relaxed),
        refused: viewer_feed.refused.load(Ordering::Relaxed),
    })
}
