//! The controller process as a whole: its ports, the reporter thread, the tick loop with its
//! feedback thread, then the report and its files.

use super::files::{write_atomically, OutputError};
use crate::kinematics::RobotModel;
use crate::report::hgrm::percentile_distribution;
use crate::report::mcap::{is_mcap, Recorder};
use crate::report::motion::{MotionLog, MotionReport};
use crate::report::stream::{ControllerHistograms, ControllerReport, Reporter, ReporterTotals};
use crate::report::Latencies;
use crate::stream::controller::{self, ControllerOptions, ControllerRun};
use crate::stream::controller_core::{Ending, TickRecord};
use crate::stream::rt;
use crate::stream::TelemetryTap;
use crate::trj;
use crossbeam::queue::ArrayQueue;
use std::path::PathBuf;
use std::sync::Arc;

/// Tick records the queue holds before the reporter must have drained it (~160 s at 40 ms).
const QUEUE_CAPACITY: usize = 4096;

/// Runs a whole controller: the reporter thread, the tick loop on this thread (with the
/// feedback thread), then the report. Returns the report and the reporter's totals (consumed
/// rows for `--record`, histograms, the MCAP `recording` to be finished with the report).
/// `status_line` prints a live status line to stderr.
pub fn run_controller(
    model: &RobotModel,
    options: &ControllerOptions,
    status_line: bool,
    recording: Option<Recorder>,
) -> Result<(ControllerReport, ReporterTotals), deburr_ipc::IpcError> {
    let ports = controller::open_ports(options)?;
    let queue = Arc::new(ArrayQueue::<TickRecord>::new(QUEUE_CAPACITY));
    let tick_cpu = options.rt.map(rt::tick_cpu);
    let motion = MotionLog::new(
        model,
        options.speed_check_period.as_secs_f64(),
        options.keep_commanded,
    );
    let telemetry = TelemetryTap::open_or_warn(options);
    let reporter = Reporter::spawn(
        Arc::clone(&queue),
        status_line,
        tick_cpu,
        motion,
        recording,
        telemetry,
    );
    let run = controller::run(model, options, ports, &queue);
    let totals = reporter.finish();
    let run = run?;
    let report = controller_report(&run, &totals, options);
    Ok((report, totals))
}

/// The report of a finished run.
pub(crate) fn controller_report(
    run: &ControllerRun,
    totals: &ReporterTotals,
    options: &ControllerOptions,
) -> ControllerReport {
    ControllerReport {
        counts: totals.counts,
        finished: run.ending == Ending::Finished,
        ending: ending_text(&run.ending, totals, options),
        ending_code: run.ending.code().to_string(),
        period_ns: run.period_ns,
        lost_records: run.lost_records,
        tick_loop_allocations: run.tick_loop_allocations,
        tick_loop_locks: run.tick_loop_locks,
        feedback_published: run.feedback.published,
        feedback_publish_failures: run.feedback.failed,
        take_to_announce_ns: Latencies::from(run.feedback.take_to_announce.clone()).summary(),
        planned_reach: totals.reach,
        rt: run
            .rt
            .iter()
            .flat_map(|r| r.notes.iter().cloned())
            .chain(run.feedback.rt_note.clone())
            .collect(),
        rss_bytes: totals.rss,
        histograms: ControllerHistograms {
            solve_ns: totals.solve.report(),
            tick_lateness_ns: totals.lateness.report(),
            age_ns: totals.age.report(),
        },
        motion: MotionReport::new(&totals.motion, &run.reserve, run.motion_dt_s, &run.feed),
        link: None,
    }
}

/// How the run ended, in words (the report's `ending`).
pub(crate) fn ending_text(
    ending: &Ending,
    totals: &ReporterTotals,
    options: &ControllerOptions,
) -> String {
    match ending {
        Ending::Finished => {
            "finished: the commanded motion reached the end-of-job setpoint".to_string()
        }
        Ending::PlannerAborted { seq, why } => {
            format!("the planner ended the job at seq {seq}: {why}; the arm was stopped on the setpoints before it")
        }
        Ending::Fault { seq, why } => {
            format!("refused setpoint seq {seq}: {why}; the arm was stopped within its limits on the setpoints before it")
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
    }
}

/// Writes the robot link's histograms as HdrHistogram percentile-distribution files in `dir`.
pub fn write_link_hgrm(
    dir: &std::path::Path,
    outcome: &crate::link::client::LinkOutcome,
) -> Result<(), OutputError> {
    std::fs::create_dir_all(dir).map_err(|source| OutputError::Directory {
        path: dir.to_path_buf(),
        source,
    })?;
    for (name, h) in [
        ("link_cycle_time_ns", &outcome.cycle_time),
        ("link_turnaround_ns", &outcome.turnaround),
        ("link_status_to_queued_ns", &outcome.status_to_queued),
    ] {
        let path = dir.join(format!("{name}.hgrm"));
        write_atomically(&path, percentile_distribution(h.histogram()).as_bytes())?;
    }
    Ok(())
}

/// Where a controller run's outputs go (each optional).
#[derive(Clone, Debug, Default)]
pub struct ControllerOutputs {
    /// The JSON report.
    pub report: Option<PathBuf>,
    /// Every consumed setpoint's angles (.trj, header dt = the period); a `.mcap` name is the
    /// recording's, written as the run goes ([`Recorder`]) and finished here.
    pub record: Option<PathBuf>,
    /// What the arm was told at each tick (.trj, header dt = the commanded motion's time per
    /// tick: the plan's period).
    pub record_commanded: Option<PathBuf>,
    /// One HdrHistogram percentile-distribution file per histogram (values in us).
    pub hgrm_dir: Option<PathBuf>,
}

impl ControllerOutputs {
    /// Prints the `--rt` notes (stderr) and the final table (stdout), writes the files and
    /// finishes the recording with the report.
    pub fn write(
        &self,
        report: &ControllerReport,
        totals: &mut ReporterTotals,
    ) -> Result<(), OutputError> {
        for line in &report.rt {
            eprintln!("rt: {line}");
        }
        print!("{}", report.table());
        if let Some(path) = &self.report {
            let json = serde_json::to_string_pretty(report).expect("the report serialises");
            write_atomically(path, json.as_bytes())?;
        }
        if let Some(path) = self.record.as_ref().filter(|p| !is_mcap(p)) {
            trj::write_file(path, report.period_ns as f64 / 1e9, &totals.rows)?;
        }
        if let Some(path) = &self.record_commanded {
            trj::write_file(path, report.motion.dt_s, &totals.motion.commanded)?;
        }
        if let Some(dir) = &self.hgrm_dir {
            std::fs::create_dir_all(dir).map_err(|source| OutputError::Directory {
                path: dir.clone(),
                source,
            })?;
            for (name, h) in [
                ("solve_ns", &totals.solve),
                ("tick_lateness_ns", &totals.lateness),
                ("age_ns", &totals.age),
            ] {
                let path = dir.join(format!("{name}.hgrm"));
                write_atomically(&path, percentile_distribution(h.histogram()).as_bytes())?;
            }
        }
        // Last: a recording that failed during the run must not keep the other files back.
        if let Some(recording) = totals.recording.take() {
            let path = recording.path().to_path_buf();
            recording.finish(report)?;
            println!("recording           {}", path.display());
        }
        Ok(())
    }
}
