//! The controller's telemetry tap: every [`TickRecord`] the reporter thread drains becomes a
//! [`Telemetry`] published on `<ns>/telemetry` for observers (`deburr monitor`). It runs on the
//! reporter's thread, never on the tick: the tick only pushes its record to the lock-free queue,
//! as it does without observers, so it still allocates nothing and takes no lock. The publisher
//! never waits (a full observer buffer loses its oldest sample), so no observer can slow the run.

use super::controller::ControllerOptions;
use super::controller_core::{MotionState, TickRecord};
use deburr_ipc::iceoryx2::node::Node;
use deburr_ipc::{
    build_config, create_node, monotonic_ns, open_telemetry_service, IpcError, IpcService,
    MotionPhase, Role, Telemetry, TelemetryPublisher,
};

/// The reporter's publisher of `<ns>/telemetry` and what it carries over from tick to tick
/// (the last setpoint taken and its reach figures).
pub struct TelemetryTap {
    publisher: TelemetryPublisher,
    /// The node the publisher's service lives on (kept for the publisher's lifetime).
    _node: Node<IpcService>,
    last: Telemetry,
    failures: u64,
}

impl TelemetryTap {
    /// Opens `<ns>/telemetry` for the controller of `options` (its namespace and iceoryx2
    /// config), on a node of its own.
    pub fn open(options: &ControllerOptions) -> Result<TelemetryTap, IpcError> {
        let config = build_config(options.iox_config.as_deref(), None)?;
        let node = create_node(&config, "deburr-controller-telemetry")?;
        let publisher =
            open_telemetry_service(&node, &options.namespace, Role::Controller)?.publisher()?;
        Ok(TelemetryTap {
            publisher,
            _node: node,
            last: Telemetry {
                feed_percent: u32::from(options.feed_percent),
                ..Telemetry::default()
            },
            failures: 0,
        })
    }

    /// [`TelemetryTap::open`], or `None` with a warning: telemetry is for observers and never
    /// a reason to refuse a run.
    pub fn open_or_warn(options: &ControllerOptions) -> Option<TelemetryTap> {
        match Self::open(options) {
            Ok(tap) => Some(tap),
            Err(e) => {
                tracing::warn!("no telemetry for observers (deburr monitor) in this run: {e}");
                None
            }
        }
    }

    /// Publishes the telemetry of `rec` (on the reporter's thread). A failed send is counted and
    /// the first one logged; the run goes on.
    pub fn publish(&mut self, rec: &TickRecord) {
        self.last = telemetry_of(rec, &self.last);
        self.last.publish_time_ns = monotonic_ns();
        if let Err(e) = self.publisher.send(&self.last) {
            if self.failures == 0 {
                tracing::warn!("publishing telemetry failed (the run goes on): {e}");
            }
            self.failures += 1;
        }
    }

    /// Sends that failed so far.
    pub fn failures(&self) -> u64 {
        self.failures
    }
}

/// The phase of the commanded motion as the wire carries it: running (at the feed or ramping
/// to it), stopping, or stopped.
pub fn phase_of(motion: MotionState) -> MotionPhase {
    match motion {
        MotionState::Filling
        | MotionState::Running
        | MotionState::Resuming
        | MotionState::Recovering => MotionPhase::Running,
        MotionState::Braking(_) | MotionState::Finishing => MotionPhase::Stopping,
        MotionState::Idle | MotionState::Held(_) | MotionState::AtEnd => MotionPhase::Stopped,
    }
}

/// The telemetry of one tick's record, carrying over from `last` the last setpoint taken
/// (its seq, joints and reach figures) when this tick took none.
pub fn telemetry_of(rec: &TickRecord, last: &Telemetry) -> Telemetry {
    let mut t = Telemetry {
        tick: rec.tick,
        publish_time_ns: 0,
        plan_time_ns: rec.motion_time_ns,
        lateness_ns: rec.lateness_ns,
        feed_percent: u32::from(rec.feed_percent),
        state: phase_of(rec.motion).code(),
        skipped: u32::try_from(rec.skipped).unwrap_or(u32::MAX),
        took_setpoint: 0,
        has_command: 0,
        ..*last
    };
    if let Some(sp) = &rec.consumed {
        t.setpoint_seq = sp.seq;
        t.setpoint_solve_ns = sp.solve_ns;
        t.setpoint_joints = sp.joints;
        t.position_error_m = sp.position_error_m;
        t.orientation_error_rad = sp.orientation_error_rad;
        t.setpoint_iterations = sp.iterations;
        t.took_setpoint = 1;
    }
    match &rec.command {
        Some(c) => {
            t.commanded = c.joints;
            t.plan_seq = c.plan_seq;
            t.scale = c.scale;
            t.has_command = 1;
            t.reserve_setpoints = t.setpoint().map_or(0.0, |seq| seq as f64 - c.plan_seq);
        }
        None => {
            t.scale = 0.0;
            t.reserve_setpoints = 0.0;
        }
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stream::controller_core::Command;
    use deburr_ipc::Setpoint;

    #[test]
    fn a_tick_record_becomes_its_telemetry() {
        let mut rec = TickRecord {
            tick: 7,
            lateness_ns: 1234,
            motion_time_ns: 280_000_000,
            feed_percent: 60,
            motion: MotionState::Running,
            consumed: Some(Setpoint {
                seq: 9,
                joints: [0.1, 0.2, 0.3, 0.4, 0.5, 0.6],
                position_error_m: 1e-6,
                iterations: 3,
                solve_ns: 5000,
                ..Setpoint::default()
            }),
            command: Some(Command {
                joints: [1.0; 6],
                at_seq: 5,
                plan_seq: 5.5,
                scale: 0.6,
            }),
            ..TickRecord::default()
        };
        let t = telemetry_of(&rec, &Telemetry::default());
        assert_eq!(
            (t.tick, t.lateness_ns, t.plan_time_ns),
            (7, 1234, 280_000_000)
        );
        assert_eq!(t.setpoint(), Some(9));
        assert_eq!(t.took_setpoint(), Ok(true));
        assert_eq!(t.has_command(), Ok(true));
        assert_eq!(t.commanded, [1.0; 6]);
        assert_eq!(t.reserve_setpoints, 3.5);
        assert_eq!((t.feed_percent, t.setpoint_iterations), (60, 3));
        assert_eq!(t.phase(), Ok(MotionPhase::Running));
        // The next tick takes nothing: the setpoint's figures carry over, the flag does not.
        rec.consumed = None;
        rec.motion = MotionState::Finishing;
        let next = telemetry_of(&rec, &t);
        assert_eq!(next.setpoint(), Some(9));
        assert_eq!(next.took_setpoint(), Ok(false));
        assert_eq!(next.setpoint_joints, t.setpoint_joints);
        assert_eq!(next.phase(), Ok(MotionPhase::Stopping));
    }
}
