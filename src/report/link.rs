//! The report's `link` section: what the robot link did (robot cycles, commands, statuses lost
//! or late, the robot's faults as the link saw them, how it ended), the histograms of the
//! robot's cycle time (status inter-arrival), of the turnaround (status received to the
//! command of that cycle sent) and of the whole controller path (status received to the command
//! it made queued for the robot), and the commanded motion's largest ratios against the
//! tighter of robot and model limits. The types are defined here (the link fills them): `link`
//! imports `report`, never the reverse.

use super::latency::{HistogramReport, Latencies, LatencySummary};
use serde::{Deserialize, Serialize};

/// The largest measured / limit ratio of each derivative, with where it happened.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MaxRatios {
    /// Largest |velocity| / limit over all axes and cycles.
    pub velocity: f64,
    /// Largest |acceleration| / limit.
    pub acceleration: f64,
    /// Largest |jerk| / limit.
    pub jerk: f64,
}

/// The link's counters and histograms, for the report.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LinkReport {
    /// Stream Motion protocol version the robot reported.
    pub protocol_version: u32,
    /// The robot's cycle, microseconds.
    pub cycle_us: u64,
    /// `$START_MOVE` told to the driver.
    pub start_move: u8,
    /// Commands kept ahead.
    pub lead: u32,
    /// Robot cycles the session saw (statuses, in order).
    pub robot_cycles: u64,
    /// Statuses lost (gaps in the sequence).
    pub statuses_lost: u64,
    /// Statuses that came out of date.
    pub statuses_stale: u64,
    /// Positions produced (approach and job).
    pub commands: u64,
    /// Of those, the approach's.
    pub approach_cycles: u64,
    /// Motion commands on the wire (the driver's refills and fillers included).
    pub commands_sent: u64,
    /// The driver's counters.
    pub driver: DriverCounts,
    /// Largest velocity, acceleration and jerk ratios of the commanded motion (against the
    /// tighter of robot and model limits, at the robot's cycle).
    pub commanded_max_ratio: MaxRatios,
    /// Status received to the command for its cycle sent, ns.
    pub turnaround_ns: LatencySummary,
    /// Status inter-arrival (the robot's cycle as seen here), ns.
    pub cycle_time_ns: LatencySummary,
    /// Status received to the command it made queued in the driver (the whole path through
    /// the tick, its source (the controller core) and the link thread), ns. The command sent in
    /// answer to a status was queued `lead` cycles before (`turnaround_ns`).
    #[serde(default)]
    pub status_to_queued_ns: LatencySummary,
    /// Heap allocations on the tick thread after warm-up (None without the counting allocator).
    pub tick_allocations: Option<u64>,
    /// The longest the tick thread went between two wake-ups, microseconds: at most a cycle or
    /// an eighth of the silence timeout when the host runs it; tens of ms when the host paused
    /// the process (a robot then faults: its queue holds START_MOVE cycles).
    #[serde(default)]
    pub tick_longest_pause_us: u64,
    /// Why the tick's SCHED_FIFO was refused, if it was asked for and refused.
    pub rt_refused: Option<String>,
    /// The job's last position was executed.
    pub finished: bool,
    /// How the link ended, in words.
    pub ending: String,
}

/// `fanuc_ucl`'s driver counters that matter here.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DriverCounts {
    /// Statuses it never received.
    pub lost_statuses: u64,
    /// Cycles it did not answer one by one.
    pub missed_status_cycles: u64,
    /// Commands it sent to refill lost cycles.
    pub catchup_commands: u64,
    /// Statuses it ignored as stale.
    pub stale_statuses: u64,
    /// Hold fillers mid-stream (the queue ran empty: a dead stop).
    pub mid_stream_fillers: u64,
    /// Hold fillers outside a stream.
    pub idle_holds: u64,
    /// Times it believes the robot's queue ran dry.
    pub underruns: u64,
    /// Sends that failed.
    pub send_failures: u64,
    /// Cycles it left unanswered because it believed the robot's queue full.
    pub overflow_skips: u64,
    /// Sends it retried.
    pub send_retries: u64,
}

/// The `link` section of a controller report.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LinkSection {
    /// The link's counters and summaries (its keys at the top of the section).
    #[serde(flatten)]
    pub counts: LinkReport,
    /// The histograms with their percentile distributions, ns.
    pub histograms: LinkHistograms,
}

/// The link's histograms, ns.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LinkHistograms {
    /// Status inter-arrival: the robot's cycle as this host sees it.
    pub cycle_time_ns: HistogramReport,
    /// Status received to the command of that sequence sent (fanuc_ucl's I/O thread answers
    /// from the commands queued `lead` cycles ahead).
    pub turnaround_ns: HistogramReport,
    /// Status received to the command its cycle produced queued for the robot: the robot's
    /// status through the tick, the controller core, the conversion and the link thread.
    pub status_to_queued_ns: HistogramReport,
}

impl LinkSection {
    /// The section of a link run: its counters and its three histograms.
    pub fn new(
        counts: &LinkReport,
        cycle_time: &Latencies,
        turnaround: &Latencies,
        status_to_queued: &Latencies,
    ) -> LinkSection {
        LinkSection {
            counts: counts.clone(),
            histograms: LinkHistograms {
                cycle_time_ns: cycle_time.report(),
                turnaround_ns: turnaround.report(),
                status_to_queued_ns: status_to_queued.report(),
            },
        }
    }

    /// The section as lines of the final table.
    pub fn table(&self) -> String {
        let c = &self.counts;
        let mut s = format!(
            "robot link: protocol v{}  cycle {:.3} ms  START_MOVE {}  lead {}  robot cycles {}  commands {} ({} approach, {} on the wire)  statuses lost {} stale {}  fillers {}  ratios v {:.3} a {:.3} j {:.3}\n",
            c.protocol_version,
            c.cycle_us as f64 / 1e3,
            c.start_move,
            c.lead,
            c.robot_cycles,
            c.commands,
            c.approach_cycles,
            c.commands_sent,
            c.statuses_lost,
            c.statuses_stale,
            c.driver.mid_stream_fillers,
            c.commanded_max_ratio.velocity,
            c.commanded_max_ratio.acceleration,
            c.commanded_max_ratio.jerk,
        );
        let us = |v: u64| format!("{:.1}", v as f64 / 1000.0);
        for (name, h) in [
            ("robot cycle", &self.histograms.cycle_time_ns),
            ("turnaround", &self.histograms.turnaround_ns),
            ("status->queued", &self.histograms.status_to_queued_ns),
        ] {
            let l = &h.summary;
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
        s.push_str(&format!("robot link ending: {}\n", c.ending));
        s
    }
}
