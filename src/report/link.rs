//! The report's `link` section: what the robot link did (robot cycles, commands, statuses lost
//! or late, the robot's faults as the link saw them, how it ended), the histograms of the
//! robot's cycle time (status inter-arrival), of the turnaround (status received to the
//! command of that cycle sent) and of the whole controller path (status received to the command
//! it made queued for the robot), and the commanded motion's largest ratios against the
//! tighter of robot and model limits. The counters are the link's own types (`link` fills
//! them and knows nothing of `report`); this section reads them.

use crate::latency::{HistogramReport, Latencies};
pub use crate::link::{DriverCounts, LinkReport, MaxRatios};
use serde::{Deserialize, Serialize};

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
        if let Some(a) = &c.approach {
            s.push_str(&format!(
                "robot link approach: {}; smallest clearance {} over {} states (margin {:.1} mm)\n",
                a.route,
                match (a.min_clearance_mm, &a.closest_pair, a.closest_at_s) {
                    (Some(d), Some(pair), Some(t)) => format!("{d:.1} mm, {pair} at t = {t:.2} s"),
                    _ => "none measured".into(),
                },
                a.checked_states,
                a.margin_mm
            ));
        }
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
