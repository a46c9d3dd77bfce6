//! The two processes over real iceoryx2 services, each test in its own iceoryx2 prefix: the
//! planner and the controller in either start order, replays, the controlled stop and the feed
//! override, the planner's accounting, faults (kills, pauses, peers), foreign controllers, the
//! free-spin stream, the live view (`deburr monitor`) and `deburr soak`. One test binary for
//! the area (each module was a binary of its own); processes start on what the test observes
//! (a feedback, a log line, a service), never after a sleep.

#[path = "../common/mod.rs"]
mod common;

mod accounting;
mod controller_buffer;
mod faults;
mod foreign_controller;
mod freespin_stream;
mod monitor;
mod recording;
mod replay;
mod soak;
mod stop;
mod streaming;
