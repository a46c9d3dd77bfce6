//! `cyclictest` (rt-tests) as the floor for tick lateness: one measuring thread at the same
//! period and priority as the controller's tick, on a CPU of its own, every wake-up latency
//! collected with `-v -N` (ns, one line per loop) and summarised exactly. It can run on its own
//! ([`run`]) or beside the controller ([`start`], then [`Running::finish`]).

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
    /// SCHED_FIFO priority, as the controller's `--rt` (with mlockall); `None` = SCHED_OTHER,
    /// no mlockall (as the controller without `--rt`).
    pub priority: Option<i32>,
    /// The CPU it is pinned to (`None`: not pinned).
    pub cpu: Option<usize>,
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
        match self.priority {
            Some(priority) => a.extend(["-m".into(), "-p".into(), priority.to_string()]),
            None => a.push("--policy=normal".into()),
        }
        if let Some(cpu) = self.cpu {
            a.extend(["-a".into(), cpu.to_string()]);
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

/// A cyclictest started by [`start`].
pub struct Running {
    child: children::Guarded,
    deadline: Instant,
}

/// Starts cyclictest with `config` (output files in `dir`, named `<name>.out`/`.err`).
pub fn start(config: &CyclicConfig, dir: &Path, name: &str) -> Result<Running, String> {
    let mut cmd = Command::new("cyclictest");
    cmd.args(config.args());
    let child = children::spawn(name, cmd, Some(dir))?;
    let expected = Duration::from_micros(config.interval_us * config.loops);
    Ok(Running {
        child,
        deadline: Instant::now() + expected + Duration::from_secs(30),
    })
}

impl Running {
    /// Waits for it to end its loops and summarises its latencies.
    pub fn finish(mut self) -> Result<Summary, String> {
        let status = self
            .child
            .wait_until(self.deadline)
            .map_err(|e| format!("cyclictest: {e:?}"))?;
        if !status.success() {
            return Err(format!(
                "cyclictest failed ({status}): {}",
                self.child.stderr_tail(5)
            ));
        }
        let mut values = parse_verbose(&self.child.stdout_text());
        if values.is_empty() {
            return Err(format!(
                "cyclictest printed no latencies: {}",
                self.child.stderr_tail(5)
            ));
        }
        Ok(summarize(&mut values))
    }
}

/// Runs cyclictest with `config` (output files in `dir`) and summarises its latencies.
pub fn run(config: &CyclicConfig, dir: &Path) -> Result<Summary, String> {
    start(config, dir, "cyclictest")?.finish()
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
