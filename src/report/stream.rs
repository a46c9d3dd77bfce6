//! The controller's reporter thread: drains the tick queue, keeps the HdrHistograms (reach solve
//! time, tick lateness, setpoint age), counts, the planner's reach errors and iterations as the
//! setpoints carry them, the consumed rows for `--record`, the resident memory, hands each
//! record to the MCAP recorder (`--record FILE.mcap`, [`super::mcap`]) and prints a live
//! status line; with a [`TelemetryTap`], publishes each record for observers. Also the
//! controller's JSON report.
//!
//! It reads what `stream` produced ([`TickRecord`]s through the queue, the [`Rejection`]s and
//! endings); `stream` never imports this module. The controller's feedback is the tick's side's
//! business (`stream::feedback`); the telemetry is published from here, off the tick.

use super::mcap::Recorder;
use super::motion::{MotionLog, MotionReport};
use crate::latency::{HistogramReport, Latencies, LatencySummary};

use crate::kinematics::Joints;
use crate::stream::controller_core::TickRecord;
use crate::stream::gate::Rejection;
use crate::stream::TelemetryTap;
use crossbeam::queue::ArrayQueue;
use serde::{Deserialize, Serialize};
use std::io::{IsTerminal, Write};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// What the reporter has gathered by the end of the run.
pub struct ReporterTotals {
    /// Reach solve time of each consumed setpoint.
    pub solve: Latencies,
    /// Wake-up minus deadline of each tick.
    pub lateness: Latencies,
    /// Consumption minus publish time of each consumed setpoint.
    pub age: Latencies,
    /// What the stream did, counted.
    pub counts: StreamCounts,
    /// Every consumed setpoint's joints, in order (for `--record`).
    pub rows: Vec<Joints>,
    /// Every consumed setpoint's sequence number, in order.
    pub seqs: Vec<u64>,
    /// The planner's reach errors and iterations, as the consumed setpoints carry them.
    pub reach: PlannedReach,
    /// Resident memory samples.
    pub rss: RssSamples,
    /// The commanded motion: what the arm was told, the stops, the feed overrides.
    pub motion: MotionLog,
    /// The MCAP recording (`--record FILE.mcap`), to be finished with the report.
    pub recording: Option<Recorder>,
}

/// The planner's reach of the consumed setpoints, from the errors and iterations each carries.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PlannedReach {
    /// Setpoints summarised.
    pub count: u64,
    /// Largest position error of the planner's solve, m.
    pub max_position_error_m: f64,
    /// Mean position error, m.
    pub mean_position_error_m: f64,
    /// Largest orientation error, rad.
    pub max_orientation_error_rad: f64,
    /// Mean orientation error, rad.
    pub mean_orientation_error_rad: f64,
    /// Mean reach iterations (0 for a replayed file).
    pub mean_iterations: f64,
    /// Most reach iterations of one setpoint.
    pub max_iterations: u32,
}

impl PlannedReach {
    /// Takes in one consumed setpoint's figures (means are kept as running means).
    pub fn record(&mut self, position_error_m: f64, orientation_error_rad: f64, iterations: u32) {
        self.count += 1;
        let n = self.count as f64;
        self.max_position_error_m = self.max_position_error_m.max(position_error_m);
        self.max_orientation_error_rad = self.max_orientation_error_rad.max(orientation_error_rad);
        self.max_iterations = self.max_iterations.max(iterations);
        self.mean_position_error_m += (position_error_m - self.mean_position_error_m) / n;
        self.mean_orientation_error_rad +=
            (orientation_error_rad - self.mean_orientation_error_rad) / n;
        self.mean_iterations += (iterations as f64 - self.mean_iterations) / n;
    }
}

/// The stream's counters: kept by the reporter, flattened into the report's JSON.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StreamCounts {
    /// Setpoints consumed (one per tick at most).
    pub consumed: u64,
    /// First consumed sequence number (None if none).
    pub first_seq: Option<u64>,
    /// Last consumed sequence number.
    pub last_seq: Option<u64>,
    /// Ticks whose reserve wanted a setpoint and found the ring empty, once the job had started
    /// (the motion goes on from the reserve; `motion.held_ticks` and `motion.slowed_ticks` say
    /// what it did).
    pub underruns: u64,
    /// The last sequence number consumed before the first underrun (where the stream ran dry).
    pub first_underrun_after_seq: Option<u64>,
    /// Duplicates dropped (they do not use up a tick).
    pub duplicates: u64,
    /// Setpoints refused.
    pub rejected: u64,
    /// Refusals because a sequence number was missing.
    pub gaps: u64,
    /// Ticks that held because the previous take was not yet announced in published feedback.
    #[serde(default)]
    pub feedback_holds: u64,
    /// Ticks run.
    pub ticks: u64,
    /// Ticks skipped because their deadline had passed (never fired late in a burst).
    pub skipped_ticks: u64,
    /// Rows in the job, from the setpoints.
    pub total_rows: u64,
    /// Job fingerprint, from the setpoints.
    pub job_fingerprint: u64,
}

/// Resident set size of the controller process at key moments, bytes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RssSamples {
    /// When the first setpoint of the second turn was consumed (after the first turn).
    pub after_first_turn: Option<u64>,
    /// At the end of the run.
    pub at_end: u64,
    /// Largest sample.
    pub max: u64,
}

/// Resident set size of this process in bytes, from /proc/self/statm.
pub fn resident_bytes() -> u64 {
    let page = 4096u64;
    std::fs::read_to_string("/proc/self/statm")
        .ok()
        .and_then(|s| s.split_whitespace().nth(1)?.parse::<u64>().ok())
        .map_or(0, |pages| pages * page)
}

/// The reporter thread and its stop flag.
pub struct Reporter {
    done: Arc<AtomicBool>,
    handle: JoinHandle<ReporterTotals>,
}

impl Reporter {
    /// Starts the reporter on `queue`; `status` prints a live status line to stderr.
    /// With `avoid_cpu`, the reporter keeps off that CPU (the real-time tick's). `motion` is
    /// the commanded motion's log to fill (its check made for the run's model and time step;
    /// keeping the commanded rows or not). `recording` takes in every record too, and
    /// `telemetry` publishes each for observers (`deburr monitor`).
    pub fn spawn(
        queue: Arc<ArrayQueue<TickRecord>>,
        status: bool,
        avoid_cpu: Option<usize>,
        motion: MotionLog,
        recording: Option<Recorder>,
        telemetry: Option<TelemetryTap>,
    ) -> Reporter {
        let done = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&done);
        let handle = std::thread::Builder::new()
            .name("deburr-reporter".into())
            .spawn(move || {
                if let Some(cpu) = avoid_cpu {
                    crate::stream::rt::keep_off_cpu(0, cpu);
                }
                drain(&queue, &flag, status, motion, recording, telemetry)
            })
            .expect("spawning the reporter thread");
        Reporter { done, handle }
    }

    /// Stops the reporter after it has drained the queue and returns what it gathered.
    pub fn finish(self) -> ReporterTotals {
        self.done.store(true, Ordering::Release);
        self.handle
            .join()
            .expect("the reporter thread does not panic")
    }
}

fn drain(
    queue: &ArrayQueue<TickRecord>,
    done: &AtomicBool,
    status: bool,
    motion: MotionLog,
    recording: Option<Recorder>,
    mut telemetry: Option<TelemetryTap>,
) -> ReporterTotals {
    let mut t = ReporterTotals {
        solve: Latencies::new(),
        lateness: Latencies::new(),
        age: Latencies::new(),
        counts: StreamCounts::default(),
        rows: Vec::new(),
        seqs: Vec::new(),
        reach: PlannedReach::default(),
        rss: RssSamples::default(),
        motion,
        recording,
    };
    let terminal = std::io::stderr().is_terminal();
    let status_every = if terminal {
        Duration::from_millis(250)
    } else {
        Duration::from_secs(5)
    };
    let mut last_status = Instant::now();
    let mut last_rss = Instant::now();
    loop {
        let finishing = done.load(Ordering::Acquire);
        while let Some(rec) = queue.pop() {
            if let Some(tap) = &mut telemetry {
                tap.publish(&rec);
            }
            absorb(&mut t, &rec);
        }
        if last_rss.elapsed() > Duration::from_secs(1) {
            t.rss.max = t.rss.max.max(resident_bytes());
            last_rss = Instant::now();
        }
        if status && last_status.elapsed() >= status_every {
            print_status(&t, terminal);
            last_status = Instant::now();
        }
        if finishing {
            break;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    if status && terminal {
        eprintln!();
    }
    t.motion.finish();
    t.rss.at_end = resident_bytes();
    t.rss.max = t.rss.max.max(t.rss.at_end);
    t
}

fn absorb(t: &mut ReporterTotals, rec: &TickRecord) {
    t.motion.absorb(rec);
    if let Some(recording) = &mut t.recording {
        recording.record(rec);
    }
    t.counts.ticks += 1;
    t.lateness.record(rec.lateness_ns);
    t.counts.skipped_ticks += rec.skipped;
    t.counts.duplicates += rec.duplicates as u64;
    t.counts.underruns += rec.underrun as u64;
    t.counts.feedback_holds += rec.feedback_hold as u64;
    if rec.underrun && t.counts.first_underrun_after_seq.is_none() {
        t.counts.first_underrun_after_seq = t.counts.last_seq;
    }
    if let Some((_, why)) = rec.rejected {
        t.counts.rejected += 1;
        t.counts.gaps += matches!(why, Rejection::Gap { .. }) as u64;
    }
    if let Some(sp) = &rec.consumed {
        t.counts.consumed += 1;
        t.counts.first_seq.get_or_insert(sp.seq);
        t.counts.last_seq = Some(sp.seq);
        t.counts.total_rows = sp.total_rows;
        t.counts.job_fingerprint = sp.job_fingerprint;
        t.solve.record(sp.solve_ns);
        t.age.record(rec.age_ns);
        t.reach
            .record(sp.position_error_m, sp.orientation_error_rad, sp.iterations);
        t.rows.push(Joints::from(sp.joints));
        t.seqs.push(sp.seq);
        if sp.turn == 1 && sp.edge == 0 && sp.index_in_edge == 0 && t.rss.after_first_turn.is_none()
        {
            let rss = resident_bytes();
            t.rss.after_first_turn = Some(rss);
            t.rss.max = t.rss.max.max(rss);
        }
    }
}

fn print_status(t: &ReporterTotals, terminal: bool) {
    let line = format!(
        "tick {:>7}  consumed {:>6}/{:<6} seq {:>6}  feed {:>3} %  held {}  slowed {}  underruns {}  duplicates {}  rejected {}  lateness p99 {} us  age p50 {} ms",
        t.counts.ticks,
        t.counts.consumed,
        t.counts.total_rows,
        t.counts.last_seq.map_or("-".to_string(), |s| s.to_string()),
        t.motion.last_feed,
        t.motion.held_ticks,
        t.motion.slowed_ticks,
        t.counts.underruns,
        t.counts.duplicates,
        t.counts.rejected,
        t.lateness.summary().p99 / 1000,
        t.age.summary().p50 / 1_000_000,
    );
    let mut err = std::io::stderr().lock();
    if terminal {
        let _ = write!(err, "\r{line}");
    } else {
        let _ = writeln!(err, "{line}");
    }
    let _ = err.flush();
}

/// The three latency histograms of the report.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ControllerHistograms {
    /// Reach solve time of each consumed setpoint.
    pub solve_ns: HistogramReport,
    /// Tick wake-up minus deadline.
    pub tick_lateness_ns: HistogramReport,
    /// Consumption minus publish time.
    pub age_ns: HistogramReport,
}

/// The controller's JSON report (documented in docs/streaming.md).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ControllerReport {
    /// What the stream did, counted (its keys sit at the top level of the JSON).
    #[serde(flatten)]
    pub counts: StreamCounts,
    /// Whether the end-of-job setpoint was consumed.
    pub finished: bool,
    /// How the run ended, in words.
    pub ending: String,
    /// How the run ended, as a code: `finished`, `planner_aborted`, `refused`, `no_planner`,
    /// `planner_gone`, `transport_failure`, `interrupted`.
    #[serde(default)]
    pub ending_code: String,
    /// Tick period, ns.
    pub period_ns: u64,
    /// Tick records lost because the reporter fell behind (should be 0).
    pub lost_records: u64,
    /// Heap allocations in the tick loop after warm-up (should be 0; None if not counted).
    pub tick_loop_allocations: Option<u64>,
    /// POSIX mutex locks the tick loop took after warm-up (should be 0; None if it never warmed
    /// up).
    #[serde(default)]
    pub tick_loop_locks: Option<u64>,
    /// Feedback values the feedback thread published.
    #[serde(default)]
    pub feedback_published: u64,
    /// Publishes of feedback that failed (each tick then holds until one succeeds).
    #[serde(default)]
    pub feedback_publish_failures: u64,
    /// Time from each take to the published feedback that announced it, ns: the window in
    /// which a killed controller leaves a take unconfirmed.
    #[serde(default)]
    pub take_to_announce_ns: LatencySummary,
    /// The planner's reach of the consumed setpoints (errors and iterations they carry).
    #[serde(default)]
    pub planned_reach: PlannedReach,
    /// What `--rt` was granted, line by line.
    pub rt: Vec<String>,
    /// Resident memory.
    pub rss_bytes: RssSamples,
    /// The latency histograms, ns.
    pub histograms: ControllerHistograms,
    /// The commanded motion: the braking reserve, its ratios, the stops and the feed overrides.
    #[serde(default)]
    pub motion: MotionReport,
    /// The robot link, when the controller streamed to a robot (`--robot-link`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub link: Option<super::link::LinkSection>,
}

impl ControllerReport {
    /// The final table, as printed at the end of a run.
    pub fn table(&self) -> String {
        let mut s = String::new();
        let h = &self.histograms;
        s.push_str(&format!(
            "{:<18} {:>8} {:>10} {:>10} {:>10} {:>10} {:>10}\n",
            "histogram (us)", "count", "p50", "p90", "p99", "p99.9", "max"
        ));
        for (name, l) in [
            ("reach solve", &h.solve_ns.summary),
            ("tick lateness", &h.tick_lateness_ns.summary),
            ("setpoint age", &h.age_ns.summary),
        ] {
            let us = |v: u64| format!("{:.1}", v as f64 / 1000.0);
            s.push_str(&format!(
                "{:<18} {:>8} {:>10} {:>10} {:>10} {:>10} {:>10}\n",
                name,
                l.count,
                us(l.p50),
                us(l.p90),
                us(l.p99),
                us(l.p999),
                us(l.max)
            ));
        }
        s.push_str(&format!(
            "consumed {} (seq {} .. {}) of {}  underruns {}  duplicates {}  rejected {}  gaps {}  skipped ticks {}  feedback holds {}\n",
            self.counts.consumed,
            self.counts.first_seq.map_or("-".into(), |v| v.to_string()),
            self.counts.last_seq.map_or("-".into(), |v| v.to_string()),
            self.counts.total_rows,
            self.counts.underruns,
            self.counts.duplicates,
            self.counts.rejected,
            self.counts.gaps,
            self.counts.skipped_ticks,
            self.counts.feedback_holds
        ));
        let r = &self.planned_reach;
        s.push_str(&format!(
            "planner's reach       position error max {:.3e} m  mean {:.3e} m  orientation error max {:.3e} rad  mean {:.3e} rad  iterations mean {:.2}  max {}\n",
            r.max_position_error_m,
            r.mean_position_error_m,
            r.max_orientation_error_rad,
            r.mean_orientation_error_rad,
            r.mean_iterations,
            r.max_iterations
        ));
        s.push_str(&self.motion.lines());
        s.push_str(&format!(
            "period {} ms  finished {}  ending: {}  tick-loop allocations {}  locks {}\n",
            self.period_ns as f64 / 1e6,
            self.finished,
            self.ending,
            self.tick_loop_allocations
                .map_or("not counted".into(), |v| v.to_string()),
            self.tick_loop_locks
                .map_or("not counted".into(), |v| v.to_string())
        ));
        if let Some(link) = &self.link {
            s.push_str(&link.table());
        }
        s
    }
}
