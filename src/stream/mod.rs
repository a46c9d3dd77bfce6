//! The two streaming processes: the planner's publishing loop with resume, and the controller's
//! tick loop with validation and hold, plus their real-time set-up and signal handling.

pub mod codes;
pub mod controller;
pub mod controller_core;
pub mod gate;
pub mod planner;
pub mod planner_core;
pub mod replay;
pub mod rt;
pub mod signals;
pub mod source;

use crate::kinematics::RobotModel;
use crate::report::stream::{ControllerHistograms, ControllerReport, Reporter, ReporterTotals};
use controller::{ControllerOptions, Ending, TickRecord};
use crossbeam::queue::ArrayQueue;
use std::sync::Arc;

/// Tick records the queue holds before the reporter must have drained it (~160 s at 40 ms).
const QUEUE_CAPACITY: usize = 4096;

/// Runs a whole controller: the reporter thread, the tick loop on this thread, then the report.
/// Returns the report and the reporter's totals (consumed rows for `--record`, histograms).
pub fn run_controller(
    model: &RobotModel,
    options: &ControllerOptions,
    status_line: bool,
) -> Result<(ControllerReport, ReporterTotals), deburr_ipc::IpcError> {
    let ports = controller::open_ports(options)?;
    let queue = Arc::new(ArrayQueue::<TickRecord>::new(QUEUE_CAPACITY));
    let tick_cpu = options.rt.map(rt::tick_cpu);
    let reporter = Reporter::spawn(Arc::clone(&queue), status_line, ports.feedback, tick_cpu);
    let run = controller::run_tick_loop(model, options, &ports.subscriber, &queue);
    let totals = reporter.finish();
    let ending = match &run.ending {
        Ending::Finished => "finished: the end-of-job setpoint was consumed".to_string(),
        Ending::PlannerAborted { seq, why } => {
            format!("the planner ended the job at seq {seq}: {why}; the arm holds the last good setpoint")
        }
        Ending::Fault { seq, why } => {
            format!("refused setpoint seq {seq}: {why}; the arm holds the last good setpoint")
        }
        Ending::IdleTimeout { started: false } => format!(
            "no setpoint arrived within {} s; is a planner running on {}?",
            options.idle_timeout.as_secs_f64(),
            options.namespace.setpoints()
        ),
        Ending::IdleTimeout { started: true } => format!(
            "held for {} s without a setpoint after seq {}; the planner is gone",
            options.idle_timeout.as_secs_f64(),
            totals.counts.last_seq.map_or(-1, |s| s as i64)
        ),
        Ending::Ipc(e) => format!("transport failure: {e}"),
        Ending::Interrupted => "stopped by a signal".to_string(),
    };
    let report = ControllerReport {
        counts: totals.counts,
        finished: run.ending == Ending::Finished,
        ending,
        period_ns: run.period_ns,
        lost_records: run.lost_records,
        tick_loop_allocations: run.tick_loop_allocations,
        rt: run.rt.map(|r| r.notes).unwrap_or_default(),
        rss_bytes: totals.rss,
        histograms: ControllerHistograms {
            solve_ns: totals.solve.report(),
            tick_lateness_ns: totals.lateness.report(),
            age_ns: totals.age.report(),
        },
    };
    Ok((report, totals))
}
