//! `cyclictest` (rt-tests) as the floor for tick lateness: one measuring thread at the same
//! period, priority and CPU as the controller's tick, every wake-up latency collected with
//! `-v -N` (ns, one line per loop) and summarised exactly.

use super::children;
use super::stats::{summarize, Summary};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// How to run cyclictest.
#[derive(Clone, Copy, Debug)]
pub struct CyclicConfig {
    /// Interval in µs.
    pub interval_us: u64,
    /// Number of loops.
    pub loops: u64,
    /// SCHED_FIFO priority and CPU, as the controller's `--rt`; `None` = SCHED_OTHER, not
    /// pinned, no mlockall (as the controller without `--rt`).
    pub rt: Option<(i32, usize)>,
    /// Let cyclictest tune the system (`/dev/cpu_dma_latency` = 0) as it does by default;
    /// otherwise `--default-system`, so it runs on the same system settings as the controller.
    pub tuned: bool,
}

/// Whether cyclictest runs on this machine.
pub fn installed() -> bool {
    Command::new("cyclictest")
        .arg("--help")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok()
}

impl CyclicConfig {
    /// The command line arguments.
    pub fn args(&self) -> Vec<String> {
        let mut a: Vec<String> = Vec::new();
        match self.rt {
            Some((priority, cpu)) => {
                a.extend([
                    "-m".into(),
                    "-p".into(),
                    priority.to_string(),
                    "-a".into(),
                    cpu.to_string(),
                ]);
            }
            None => a.push("--policy=normal".into()),
        }
        if !self.tuned {
            a.push("--default-system".into());
        }
        a.extend([
            "-i".into(),
            self.interval_us.to_string(),
            "-l".into(),
            self.loops.to_string(),
            "-v".into(),
            "-N".into(),
        ]);
        a
    }
}

/// Runs cyclictest with `config` (output files in `dir`) and summarises its latencies.
pub fn run(config: &CyclicConfig, dir: &Path) -> Result<Summary, String> {
    let mut cmd = Command::new("cyclictest");
    cmd.args(config.args());
    let mut child = children::spawn("cyclictest", cmd, Some(dir))?;
    let expected = Duration::from_micros(config.interval_us * config.loops);
    let deadline = Instant::now() + expected + Duration::from_secs(30);
    let status = child
        .wait_until(deadline)
        .map_err(|e| format!("cyclictest: {e:?}"))?;
    if !status.success() {
        return Err(format!(
            "cyclictest failed ({status}): {}",
            child.stderr_tail(5)
        ));
    }
    let mut values = parse_verbose(&child.stdout_text());
    if values.is_empty() {
        return Err(format!(
            "cyclictest printed no latencies: {}",
            child.stderr_tail(5)
        ));
    }
    Ok(summarize(&mut values))
}

/// The latencies of `cyclictest -v` lines `thread: loop: value` (other lines are skipped).
pub fn parse_verbose(text: &str) -> Vec<u64> {
    text.lines()
        .filter_map(|line| {
            let mut f = line.split(':').map(str::trim);
            let (t, l, v) = (f.next()?, f.next()?, f.next()?);
            if f.next().is_some() || t.parse::<u32>().is_err() || l.parse::<u64>().is_err() {
                return None;
            }
            v.parse::<u64>().ok()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    #[test]
    fn verbose_lines() {
        let text = "# /dev/cpu_dma_latency set to 0us\nThread 0 Interval: 1500\n       0:       0:   68312\n       0:       1:   34805\nT: 0 ( 4877) P:80 I:1000 C:     20 Min:  20648 Act:   22570\n";
        assert_eq!(super::parse_verbose(text), vec![68312, 34805]);
    }
}
