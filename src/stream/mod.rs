//! The two streaming processes: their protocols as sans-I/O state machines with unit tests
//! ([`ControllerCore`] in `controller_core`, [`PlannerCore`] in `planner_core`), the thin
//! iceoryx2 loops around them (`controller`, configured by [`ControllerOptions`]; `planner`,
//! by [`PlannerOptions`]), the controller's feedback thread (`feedback`), the reader of the
//! operator's feed override (`feed`), the observers' telemetry published off the tick from the
//! reporter's thread ([`TelemetryTap`]), the setpoint check (`gate`), where setpoints come from
//! ([`SetpointSource`]: [`PlanSource`] solves the job, [`ReplaySource`] replays a checked
//! `.trj`), the reach status wire codes (`codes`), real-time set-up ([`RtRequest`]) and the stop
//! signals ([`install_stop_handlers`]). The submodules are private; what other crates use is
//! re-exported here.
//!
//! Imports go one way: `stream` never imports `report` (nor `app`, `link` or the command line).
//! The tick hands its [`TickRecord`]s to a queue; the reporter in `report` reads them, so
//! `report` imports `stream`, and `app` wires the two together with the files and the
//! processes.
//!
//! Real-time code: the tick loop (`controller`) with its core, the gate and the command stage,
//! and the planner's per-setpoint work (`planner`, [`PlannerCore`], [`PlanSource`]) allocate
//! nothing once warmed up; the counting allocator of the binary proves it in every report.

pub(crate) mod codes;
pub(crate) mod controller;
pub(crate) mod controller_core;
pub(crate) mod feed;
pub(crate) mod feedback;
pub(crate) mod gate;
pub(crate) mod planner;
pub(crate) mod planner_core;
pub(crate) mod replay;
pub(crate) mod rt;
pub(crate) mod signals;
pub(crate) mod source;
pub(crate) mod telemetry;

pub use controller::ControllerOptions;
pub use controller_core::{
    Command, CommandStage, ControllerConfig, ControllerCore, Ending, MotionState, RobotStatus,
    StopReason, TickInput, TickOutput, TickRecord,
};
pub use planner::PlannerOptions;
pub use planner_core::{
    default_refill_below, Ledger, PlannerAction, PlannerConfig, PlannerCore, PlannerError,
    PlannerEvent, SendOutcome, Unconfirmed, Waiting,
};
pub use replay::{replay_fingerprint, ReplayCheck, ReplayError, ReplaySource};
pub use rt::RtRequest;
pub use signals::{install_stop_handlers, stop_requested};
pub use source::{setpoint_of, PlanSource, SetpointSource};
pub use telemetry::TelemetryTap;
