//! `load`: the load benchmark of issues 5 and 13. For each condition (idle; both cores loaded),
//! each period and with and without `--rt`, it runs the real `deburr controller` and `deburr
//! planner` processes for a full job and, at the same time, `cyclictest` at the same period,
//! policy and priority on the tick's CPU as the floor for tick lateness; it repeats each case
//! (`--repeats`, 3) and prints one markdown table per condition with the medians of the runs
//! and the median and spread of the lateness-to-cyclictest ratios at p99 and p99.9, so that one
//! host stall does not decide the verdict.
//!
//! ```text
//! cargo run --release -p deburr-bench --bin load -- [--periods 40,4,1] [--conditions idle,loaded]
//!     [--rt both|on|off] [--repeats 3] [--points-per-edge N] [--turns K] [--quick]
//!     [--load auto|stress-ng|builtin]
//! ```

#[path = "../load/mod.rs"]
mod load;

use clap::{Parser, ValueEnum};
use load::children::{self, WaitError};
use load::cyclictest::{self, CyclicConfig};
use load::stats::Summary;
use load::stress::{self, LoadChoice};
use load::{interrupt, machine, ms, us};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};
use std::time::{Duration, Instant};

/// The plan's time step (SPEC default, s): periods shorter than this check steps over it.
const PLAN_DT_MS: f64 = 40.0;
/// Periods at or above this run one turn with `--quick`.
const QUICK_PERIOD_MS: f64 = 10.0;

/// The load benchmark: real planner and controller processes under idle and loaded CPUs, with
/// cyclictest as the floor.
#[derive(Parser, Debug)]
#[command(name = "load", about, long_about = None)]
struct Args {
    /// Tick periods in ms.
    #[arg(long, value_delimiter = ',', default_value = "40,4,1")]
    periods: Vec<f64>,
    /// Conditions: idle, loaded (all cores busy with stress-ng or the built-in loop).
    #[arg(long, value_enum, value_delimiter = ',', default_value = "idle,loaded")]
    conditions: Vec<Condition>,
    /// Run the controller with --rt, without, or both.
    #[arg(long, value_enum, default_value = "both")]
    rt: RtChoice,
    /// Rows per edge of the job (a turn has 4 x N rows).
    #[arg(long, value_name = "N", default_value_t = 100)]
    points_per_edge: u32,
    /// Turns of the job.
    #[arg(long, value_name = "K", default_value_t = 4)]
    turns: u32,
    /// Turns of the job at periods under 10 ms [default: --turns]; more ticks make the p99.9
    /// figures steadier (10: 6400 ticks, 6.4 s a run at 1 ms, 26 s at 4 ms).
    #[arg(long, value_name = "K")]
    fast_turns: Option<u32>,
    /// One turn only at periods of 10 ms and more (40 ms: 16 s a run instead of 64 s).
    #[arg(long)]
    quick: bool,
    /// SCHED_FIFO priority of the controller's tick and of cyclictest with --rt.
    #[arg(long, value_name = "P", default_value_t = 80)]
    rt_priority: i32,
    /// The controller's `--rt-spin-us` with --rt: it wakes this many µs before each deadline
    /// and spins to it [default: 0, as deburr].
    #[arg(long, value_name = "US", default_value_t = 0)]
    rt_spin_us: u32,
    /// CPU of the tick thread with --rt [default: the last CPU, as deburr].
    #[arg(long, value_name = "N")]
    rt_cpu: Option<usize>,
    /// CPU of cyclictest, which runs beside the controller [default: the tick's]. On the tick's
    /// CPU both meet the same host: on a virtual machine the hypervisor takes one vCPU at a time
    /// for a millisecond or more (the steal the runs print), so a cyclictest on the other CPU
    /// measures another host than the tick's and the ratio swings both ways.
    #[arg(long, value_name = "N")]
    cyclictest_cpu: Option<usize>,
    /// Runs of each case (period, --rt, condition); the table gives their medians and the
    /// spread of the ratios.
    #[arg(long, value_name = "N", default_value_t = 3)]
    repeats: u32,
    /// CPU load of the loaded condition.
    #[arg(long, value_enum, default_value = "auto")]
    load: LoadChoice,
    /// Lookahead passed to planner and controller [default: deburr's].
    #[arg(long, value_name = "N")]
    lookahead: Option<usize>,
    /// Skip cyclictest even when installed.
    #[arg(long)]
    no_cyclictest: bool,
    /// Let cyclictest set /dev/cpu_dma_latency to 0 as it does by default (the controller runs
    /// never get that); by default it runs with --default-system, like the controller.
    #[arg(long)]
    cyclictest_tuned: bool,
    /// The deburr binary [default: target/release/deburr, built first].
    #[arg(long, value_name = "FILE")]
    deburr: Option<PathBuf>,
    /// Do not run `cargo build --release --bin deburr` first.
    #[arg(long)]
    no_build: bool,
    /// Also write the tables into this markdown file, between `<!-- load:begin -->` and
    /// `<!-- load:end -->` (e.g. bench/README.md).
    #[arg(long, value_name = "FILE")]
    readme: Option<PathBuf>,
    /// Keep every run's reports and logs in this directory (default: a temporary one, removed
    /// unless a run failed).
    #[arg(long, value_name = "DIR")]
    keep: Option<PathBuf>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum Condition {
    /// Nothing else started by the benchmark.
    Idle,
    /// Every core busy.
    Loaded,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum RtChoice {
    /// Without and with --rt.
    Both,
    /// With --rt only.
    On,
    /// Without --rt only.
    Off,
}

/// Four percentiles of a histogram of the controller's report, ns.
#[derive(Clone, Copy, Debug, Default)]
struct Pct {
    p50: u64,
    p99: u64,
    p999: u64,
    max: u64,
}

/// What one controller run reported.
#[derive(Debug, Default)]
struct Measured {
    lateness: Pct,
    solve: Pct,
    age: Pct,
    ticks: u64,
    consumed: u64,
    total_rows: u64,
    underruns: u64,
    skipped: u64,
    lost_records: u64,
    finished: bool,
    ending: String,
    rt_notes: Vec<String>,
    observed_rt: Option<String>,
}

/// One run of a case: the controller's report and the cyclictest that ran beside it.
struct Attempt {
    run: Result<Measured, String>,
    cyclic: Option<Result<Summary, String>>,
    /// What the hypervisor took from each CPU during the run (`cpu0 10 ms, cpu1 20 ms`).
    stolen: String,
}

impl Attempt {
    /// Tick lateness over cyclictest's at p99 and p99.9, when both ran.
    fn ratios(&self) -> Option<(f64, f64)> {
        match (&self.run, &self.cyclic) {
            (Ok(m), Some(Ok(c))) => Some((
                m.lateness.p99 as f64 / c.p99.max(1) as f64,
                m.lateness.p999 as f64 / c.p999.max(1) as f64,
            )),
            _ => None,
        }
    }
}

/// One row of a table: a case and its runs.
struct Row {
    period_ms: f64,
    rt: bool,
    rows: u64,
    attempts: Vec<Attempt>,
}

/// The median of `values` (the mean of the middle two for an even count); 0 if empty.
fn median(mut values: Vec<f64>) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}

/// Median, smallest and largest of `values`.
fn spread(values: &[f64]) -> (f64, f64, f64) {
    let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (median(values.to_vec()), lo, hi)
}

/// `median (min..max)` of ratios, for tables.
fn ratio_cell(values: &[f64]) -> String {
    if values.is_empty() {
        return "-".into();
    }
    let (m, lo, hi) = spread(values);
    format!("{m:.2} ({lo:.2}..{hi:.2})")
}

impl Row {
    /// The runs whose controller finished.
    fn good(&self) -> impl Iterator<Item = &Measured> {
        self.attempts.iter().filter_map(|a| a.run.as_ref().ok())
    }

    /// The median over the finished runs of `f` (ns).
    fn median_of(&self, f: impl Fn(&Measured) -> u64) -> u64 {
        median(self.good().map(|m| f(m) as f64).collect()) as u64
    }

    /// The median over the runs with a cyclictest of `f` (ns).
    fn cyclic_median(&self, f: impl Fn(&Summary) -> u64) -> Option<u64> {
        let v: Vec<f64> = self
            .attempts
            .iter()
            .filter_map(|a| match &a.cyclic {
                Some(Ok(c)) => Some(f(c) as f64),
                _ => None,
            })
            .collect();
        (!v.is_empty()).then(|| median(v) as u64)
    }

    /// The p99 and p99.9 ratios of every run that has both figures.
    fn ratios(&self) -> (Vec<f64>, Vec<f64>) {
        self.attempts.iter().filter_map(Attempt::ratios).unzip()
    }
}

/// One table.
struct Table {
    condition: Condition,
    load: Option<String>,
    started: String,
    ended: String,
    loadavg: String,
    rows: Vec<Row>,
}

fn main() -> ExitCode {
    if std::env::args().nth(1).as_deref() == Some(stress::SPIN_ARG) {
        stress::spin_forever();
    }
    let args = Args::parse();
    interrupt::install();
    match run(&args) {
        Ok(ok) if ok => ExitCode::SUCCESS,
        Ok(_) => ExitCode::from(1),
        Err(e) => {
            eprintln!("load: {e}");
            ExitCode::from(2)
        }
    }
}

fn run(args: &Args) -> Result<bool, String> {
    if args
        .periods
        .iter()
        .any(|p| !(p.is_finite() && *p >= 0.1 && *p <= 10_000.0))
    {
        return Err(format!(
            "--periods {:?}: accepted 0.1 to 10000 ms each",
            args.periods
        ));
    }
    if !(1..=99).contains(&args.rt_priority) {
        return Err(format!(
            "--rt-priority {}: accepted 1 to 99",
            args.rt_priority
        ));
    }
    let deburr = locate_deburr(args)?;
    let use_cyclictest = !args.no_cyclictest && cyclictest::installed();
    if !args.no_cyclictest && !use_cyclictest {
        eprintln!(
            "load: cyclictest is not installed (apt-get install -y rt-tests): no floor column"
        );
    }
    let rt_cpu = args.rt_cpu.unwrap_or(load::online_cpus() - 1);
    if args.repeats == 0 {
        return Err("--repeats 0: accepted 1 or more".into());
    }
    // cyclictest beside the controller, on the tick's CPU unless asked otherwise.
    let floor_cpu = Some(args.cyclictest_cpu.unwrap_or(rt_cpu));
    let rt_settings: &[bool] = match args.rt {
        RtChoice::Both => &[false, true],
        RtChoice::On => &[true],
        RtChoice::Off => &[false],
    };
    let (work, temporary) = match &args.keep {
        Some(dir) => (dir.clone(), false),
        None => (
            std::env::temp_dir().join(format!("deburr-load-{}", std::process::id())),
            true,
        ),
    };
    std::fs::create_dir_all(&work).map_err(|e| format!("cannot create {}: {e}", work.display()))?;

    let header = machine::describe();
    let total =
        args.conditions.len() * args.periods.len() * rt_settings.len() * args.repeats as usize;
    let mut n = 0;
    let mut tables = Vec::new();
    let mut any_failed = false;
    for &condition in &args.conditions {
        let loadavg = machine::loadavg();
        let started = machine::utc_now();
        let mut cpu_load = match condition {
            Condition::Idle => None,
            Condition::Loaded => Some(stress::start(args.load, load::online_cpus())?),
        };
        let mut rows = Vec::new();
        for &period_ms in &args.periods {
            for &rt in rt_settings {
                let turns = turns_at(args, period_ms);
                let job_rows = 4 * u64::from(args.points_per_edge) * u64::from(turns);
                let mut attempts = Vec::new();
                for repeat in 1..=args.repeats {
                    n += 1;
                    let dir = work.join(format!(
                        "{}-{period_ms}ms-{}-{repeat}",
                        condition_name(condition),
                        if rt { "rt" } else { "nort" }
                    ));
                    std::fs::create_dir_all(&dir)
                        .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
                    eprintln!(
                        "[{n}/{total}] {}, {period_ms} ms, {}, run {repeat} of {}: planner + controller{}, {job_rows} rows (~{:.0} s)",
                        condition_name(condition),
                        if rt { "--rt" } else { "no --rt" },
                        args.repeats,
                        if use_cyclictest { " + cyclictest beside it" } else { "" },
                        job_rows as f64 * period_ms / 1000.0
                    );
                    let cyclic = use_cyclictest.then(|| CyclicConfig {
                        interval_us: (period_ms * 1000.0).round() as u64,
                        loops: job_rows,
                        priority: rt.then_some(args.rt_priority),
                        cpu: floor_cpu,
                        tuned: args.cyclictest_tuned,
                    });
                    if let Some(c) = &cyclic {
                        eprintln!("        cyclictest {}", c.args().join(" "));
                    }
                    let steal_before = machine::steal_ms();
                    let (run, cyclic) =
                        run_job(args, &deburr, &dir, n, period_ms, turns, rt, rt_cpu, cyclic);
                    // What the hypervisor took from each CPU during the run: a guest's stalls
                    // that neither the tick nor cyclictest can do anything about.
                    let stolen: Vec<String> = machine::steal_ms()
                        .iter()
                        .zip(&steal_before)
                        .enumerate()
                        .map(|(cpu, (after, before))| format!("cpu{cpu} {} ms", after - before))
                        .collect();
                    if interrupt::requested() {
                        return Err("interrupted; the CPU load and every child were ended".into());
                    }
                    match &run {
                        Ok(m) => eprintln!(
                            "        finished {}, underruns {}, lateness p99 / p99.9 {} / {} us{}",
                            m.finished,
                            m.underruns,
                            us(m.lateness.p99),
                            us(m.lateness.p999),
                            match &cyclic {
                                Some(Ok(c)) => format!(
                                    ", cyclictest p99 / p99.9 {} / {} us",
                                    us(c.p99),
                                    us(c.p999)
                                ),
                                Some(Err(e)) => format!(", cyclictest failed: {e}"),
                                None => String::new(),
                            }
                        ),
                        Err(e) => eprintln!("        FAILED: {e}"),
                    }
                    if !stolen.is_empty() {
                        eprintln!("        steal during the run: {}", stolen.join(", "));
                    }
                    any_failed |= run.as_ref().map_or(true, |m| !m.finished)
                        || cyclic.as_ref().is_some_and(|c| c.is_err());
                    attempts.push(Attempt {
                        run,
                        cyclic,
                        stolen: stolen.join(", "),
                    });
                }
                rows.push(Row {
                    period_ms,
                    rt,
                    rows: job_rows,
                    attempts,
                });
            }
        }
        let load_description = cpu_load.as_ref().map(|l| l.description.clone());
        if let Some(l) = cpu_load.as_mut() {
            l.stop();
        }
        tables.push(Table {
            condition,
            load: load_description,
            started,
            ended: machine::utc_now(),
            loadavg,
            rows,
        });
    }

    let text = render(args, &header, &tables, use_cyclictest, (rt_cpu, floor_cpu));
    println!("{text}");
    if let Some(path) = &args.readme {
        load::readme::replace_block(path, "load", &text)?;
        eprintln!("load: tables written into {}", path.display());
    }
    if temporary && !any_failed {
        let _ = std::fs::remove_dir_all(&work);
    } else {
        eprintln!(
            "load: reports and logs of every run are in {}",
            work.display()
        );
    }
    Ok(!any_failed)
}

/// Turns of the job at `period_ms`.
fn turns_at(args: &Args, period_ms: f64) -> u32 {
    if period_ms >= QUICK_PERIOD_MS {
        if args.quick {
            1
        } else {
            args.turns
        }
    } else {
        args.fast_turns.unwrap_or(args.turns)
    }
}

fn condition_name(c: Condition) -> &'static str {
    match c {
        Condition::Idle => "idle",
        Condition::Loaded => "loaded",
    }
}

/// The deburr binary: `--deburr`, else `<target>/release/deburr` next to this benchmark's
/// target directory, built first unless `--no-build`.
fn locate_deburr(args: &Args) -> Result<PathBuf, String> {
    if let Some(p) = &args.deburr {
        return p
            .canonicalize()
            .map_err(|e| format!("--deburr {}: {e}", p.display()));
    }
    let exe = std::env::current_exe().map_err(|e| format!("cannot find this binary: {e}"))?;
    // <target>/<profile>/load -> <target>/release/deburr
    let target = exe
        .parent()
        .and_then(Path::parent)
        .ok_or("cannot find the target directory")?;
    let deburr = target.join("release").join("deburr");
    if !args.no_build {
        let workspace = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        eprintln!("load: cargo build --release -p deburr --bin deburr");
        let status = Command::new(cargo)
            .args([
                "build",
                "--release",
                "-p",
                "deburr",
                "--bin",
                "deburr",
                "--manifest-path",
            ])
            .arg(workspace.join("Cargo.toml"))
            .env("CARGO_TARGET_DIR", target)
            .status()
            .map_err(|e| format!("cannot run cargo: {e}"))?;
        if !status.success() {
            return Err(format!("building deburr failed ({status})"));
        }
    }
    if !deburr.is_file() {
        return Err(format!(
            "{} not found: build it with `cargo build --release --bin deburr` or pass --deburr",
            deburr.display()
        ));
    }
    Ok(deburr)
}

/// Runs one planner + controller pair for a full job, with `cyclic` (if given) at the same
/// time, and reads the controller's report and cyclictest's latencies.
#[allow(clippy::too_many_arguments)]
fn run_job(
    args: &Args,
    deburr: &Path,
    dir: &Path,
    n: usize,
    period_ms: f64,
    turns: u32,
    rt: bool,
    rt_cpu: usize,
    cyclic: Option<CyclicConfig>,
) -> (Result<Measured, String>, Option<Result<Summary, String>>) {
    let floor = cyclic.map(|c| cyclictest::start(&c, dir, "cyclictest"));
    let run = controller_run(args, deburr, dir, n, period_ms, turns, rt, rt_cpu);
    let summary = floor.map(|f| f.and_then(|running| running.finish()));
    (run, summary)
}

/// The planner + controller pair of [`run_job`].
#[allow(clippy::too_many_arguments)]
fn controller_run(
    args: &Args,
    deburr: &Path,
    dir: &Path,
    n: usize,
    period_ms: f64,
    turns: u32,
    rt: bool,
    rt_cpu: usize,
) -> Result<Measured, String> {
    let prefix = format!("dbl{}r{n}_", std::process::id());
    let service = "deburr/bench/load";
    let report = dir.join("controller.json");
    let mut controller = Command::new(deburr);
    controller
        .env("DEBURR_IOX_PREFIX", &prefix)
        .args(["controller", "--service", service, "--idle-timeout-s", "30"])
        .arg("--period-ms")
        .arg(period_ms.to_string())
        .arg("--report")
        .arg(&report);
    if period_ms < PLAN_DT_MS {
        controller.args(["--speed-check-period-ms", &PLAN_DT_MS.to_string()]);
    }
    if rt {
        controller
            .arg("--rt")
            .args(["--rt-priority", &args.rt_priority.to_string()])
            .args(["--rt-cpu", &rt_cpu.to_string()]);
        if args.rt_spin_us > 0 {
            controller.args(["--rt-spin-us", &args.rt_spin_us.to_string()]);
        }
    }
    let mut planner = Command::new(deburr);
    planner
        .env("DEBURR_IOX_PREFIX", &prefix)
        .args([
            "planner",
            "--service",
            service,
            "--controller-timeout-s",
            "30",
        ])
        // Rows per edge: the smooth timing's (the feed timing, the default, has its own).
        .args(["--timing", "smooth"])
        .args(["--points-per-edge", &args.points_per_edge.to_string()])
        .args(["--turns", &turns.to_string()])
        .arg("--report")
        .arg(dir.join("planner.json"));
    if let Some(l) = args.lookahead {
        controller.args(["--lookahead", &l.to_string()]);
        planner.args(["--lookahead", &l.to_string()]);
    }

    let rows = 4 * u64::from(args.points_per_edge) * u64::from(turns);
    let expected = Duration::from_secs_f64(rows as f64 * period_ms / 1000.0);
    let mut c = children::spawn("controller", controller, Some(dir))?;
    let mut p = children::spawn("planner", planner, Some(dir))?;
    let start = Instant::now();
    let deadline = start + expected + Duration::from_secs(60);

    // Look at the running controller's threads once (does --rt take effect?).
    let mut observed_rt = None;
    let first_look = start + Duration::from_millis(400).min(expected / 4);
    let status = loop {
        let until = if observed_rt.is_none() {
            first_look
        } else {
            deadline
        };
        match c.wait_until(until) {
            Ok(status) => break status,
            Err(WaitError::Timeout) if observed_rt.is_none() => {
                observed_rt = Some(observe_threads(c.pid()));
            }
            Err(WaitError::Timeout) => {
                return Err(format!(
                    "the controller did not finish within {:.0} s: {}",
                    (deadline - start).as_secs_f64(),
                    c.stderr_tail(3)
                ))
            }
            Err(WaitError::Interrupted) => return Err("interrupted".into()),
        }
    };
    let planner_status = match p.wait_until(Instant::now() + Duration::from_secs(15)) {
        Ok(s) => Some(s),
        Err(WaitError::Interrupted) => return Err("interrupted".into()),
        Err(WaitError::Timeout) => None,
    };
    let text = std::fs::read_to_string(&report).map_err(|e| {
        format!(
            "no controller report ({e}); controller {status}: {}",
            c.stderr_tail(3)
        )
    })?;
    let v: Value =
        serde_json::from_str(&text).map_err(|e| format!("{}: not JSON: {e}", report.display()))?;
    let mut m = parse_report(&v);
    m.observed_rt = observed_rt;
    if !status.success() || !m.finished {
        return Err(format!(
            "controller {status}: {}; underruns {}",
            m.ending, m.underruns
        ));
    }
    match planner_status {
        Some(s) if s.success() => Ok(m),
        Some(s) => Err(format!("planner {s}: {}", p.stderr_tail(3))),
        None => Err("the planner did not exit after the controller finished".into()),
    }
}

fn parse_report(v: &Value) -> Measured {
    let pct = |name: &str| {
        let h = &v["histograms"][name];
        let f = |k: &str| h[k].as_u64().unwrap_or(0);
        Pct {
            p50: f("p50"),
            p99: f("p99"),
            p999: f("p999"),
            max: f("max"),
        }
    };
    let n = |k: &str| v[k].as_u64().unwrap_or(0);
    Measured {
        lateness: pct("tick_lateness_ns"),
        solve: pct("solve_ns"),
        age: pct("age_ns"),
        ticks: n("ticks"),
        consumed: n("consumed"),
        total_rows: n("total_rows"),
        underruns: n("underruns"),
        skipped: n("skipped_ticks"),
        lost_records: n("lost_records"),
        finished: v["finished"].as_bool().unwrap_or(false),
        ending: v["ending"].as_str().unwrap_or("").to_owned(),
        rt_notes: v["rt"]
            .as_array()
            .map(|a| {
                a.iter()
                    .filter_map(|s| s.as_str().map(str::to_owned))
                    .collect()
            })
            .unwrap_or_default(),
        observed_rt: None,
    }
}

/// The scheduling policy, priority and allowed CPUs of each thread of `pid`, from /proc, e.g.
/// `deburr: SCHED_OTHER; deburr: SCHED_FIFO 80 on CPUs 1; ...; VmLck 10240 kB`.
fn observe_threads(pid: u32) -> String {
    let mut out = Vec::new();
    let tasks = format!("/proc/{pid}/task");
    let Ok(entries) = std::fs::read_dir(&tasks) else {
        return "controller already gone".into();
    };
    for entry in entries.flatten() {
        let path = entry.path();
        let Ok(stat) = std::fs::read_to_string(path.join("stat")) else {
            continue;
        };
        let Some((head, rest)) = stat.rsplit_once(") ") else {
            continue;
        };
        let comm = head.split_once(" (").map_or("?", |(_, c)| c);
        let f: Vec<&str> = rest.split_whitespace().collect();
        // Fields after "(comm) " start at field 3 (state): rt_priority is field 40, policy 41.
        let (prio, policy) = (
            f.get(37).copied().unwrap_or("?"),
            f.get(38).copied().unwrap_or("?"),
        );
        let policy = match policy {
            "0" => "SCHED_OTHER".to_owned(),
            "1" => format!("SCHED_FIFO {prio}"),
            "2" => format!("SCHED_RR {prio}"),
            other => format!("policy {other}"),
        };
        let cpus = std::fs::read_to_string(path.join("status"))
            .ok()
            .and_then(|s| {
                s.lines().find_map(|l| {
                    l.strip_prefix("Cpus_allowed_list:")
                        .map(|v| v.trim().to_owned())
                })
            })
            .unwrap_or_default();
        out.push(format!("{comm}: {policy} on CPUs {cpus}"));
    }
    out.sort();
    let locked = std::fs::read_to_string(format!("/proc/{pid}/status"))
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("VmLck:").map(|v| v.trim().to_owned()))
        })
        .unwrap_or_else(|| "?".into());
    format!("{}; VmLck {locked}", out.join("; "))
}

fn render(
    args: &Args,
    header: &str,
    tables: &[Table],
    cyclic: bool,
    (rt_cpu, floor_cpu): (usize, Option<usize>),
) -> String {
    let mut s = String::new();
    s.push_str(header);
    s.push_str(&format!("\nCommand: `{}`\n", load::command_line("load")));
    s.push_str(&format!(
        "\nJob: {} points per edge, {} turns{}{}; plan dt {PLAN_DT_MS} ms (shorter periods check steps \
         over {PLAN_DT_MS} ms: a faster-than-real-time run of the same plan). Lookahead {}. \
         Each case run {} times; the table gives the medians of the runs, and the ratios' median \
         and (smallest..largest). cyclictest {}.\n",
        args.points_per_edge,
        args.turns,
        args.fast_turns.map_or(String::new(), |k| format!(" ({k} turns at periods under 10 ms)")),
        if args.quick { " (1 turn at periods >= 10 ms: --quick)" } else { "" },
        args.lookahead.map_or("deburr's default".to_string(), |l| l.to_string()),
        args.repeats,
        if !cyclic {
            "not run".to_string()
        } else {
            format!(
                "at the same time as each controller run, same period and as many loops as the job has rows, on CPU {} \
                 (the tick's, with --rt, is CPU {}): `-p {} -m` with --rt, `--policy=normal` without; {}",
                floor_cpu.map_or("-".into(), |c| c.to_string()),
                rt_cpu,
                args.rt_priority,
                if args.cyclictest_tuned {
                    "with its default system tuning (/dev/cpu_dma_latency = 0)"
                } else {
                    "`--default-system`"
                }
            )
        }
    ));
    for t in tables {
        s.push_str(&format!(
            "\n#### {} ({}), {} to {}, load average at start {}\n\n",
            match t.condition {
                Condition::Idle => "Idle",
                Condition::Loaded => "Both cores loaded",
            },
            t.load.as_deref().unwrap_or("no load started"),
            t.started,
            t.ended.rsplit(' ').nth(1).unwrap_or(""),
            t.loadavg
        ));
        s.push_str(
            "| period (ms) | --rt | runs | ticks | tick lateness p50 / p99 / p99.9 / max (µs) | cyclictest beside it p50 / p99 / p99.9 / max (µs) | p99 ratio | p99.9 ratio | reach solve p50 / p99.9 (µs) | setpoint age p50 / max (ms) | underruns | skipped ticks |\n",
        );
        s.push_str("|---:|:---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
        let mut notes = Vec::new();
        for r in &t.rows {
            let rt = if r.rt { "yes" } else { "no" };
            let finished = r.good().count();
            let cyc = match r.cyclic_median(|c| c.p50) {
                Some(p50) => format!(
                    "{} / {} / {} / {}",
                    us(p50),
                    us(r.cyclic_median(|c| c.p99).unwrap_or(0)),
                    us(r.cyclic_median(|c| c.p999).unwrap_or(0)),
                    us(r.cyclic_median(|c| c.max).unwrap_or(0))
                ),
                None if cyclic => "failed".into(),
                None => "-".into(),
            };
            let (p99s, p999s) = r.ratios();
            if finished == 0 {
                s.push_str(&format!(
                    "| {} | {rt} | {} | - | failed | {cyc} | - | - | - | - | - | - |\n",
                    r.period_ms,
                    r.attempts.len()
                ));
            } else {
                s.push_str(&format!(
                    "| {} | {rt} | {finished} of {} | {} | {} / {} / {} / {} | {cyc} | {} | {} | {} / {} | {} / {} | {} | {} |\n",
                    r.period_ms,
                    r.attempts.len(),
                    r.median_of(|m| m.ticks),
                    us(r.median_of(|m| m.lateness.p50)),
                    us(r.median_of(|m| m.lateness.p99)),
                    us(r.median_of(|m| m.lateness.p999)),
                    us(r.median_of(|m| m.lateness.max)),
                    ratio_cell(&p99s),
                    ratio_cell(&p999s),
                    us(r.median_of(|m| m.solve.p50)),
                    us(r.median_of(|m| m.solve.p999)),
                    ms(r.median_of(|m| m.age.p50)),
                    ms(r.median_of(|m| m.age.max)),
                    r.good().map(|m| m.underruns).sum::<u64>(),
                    r.good().map(|m| m.skipped).sum::<u64>()
                ));
            }
            if !p999s.is_empty() {
                let each: Vec<String> = r
                    .attempts
                    .iter()
                    .filter_map(|a| {
                        let (p99, p999) = a.ratios()?;
                        Some(if a.stolen.is_empty() {
                            format!("{p99:.2}/{p999:.2}")
                        } else {
                            format!("{p99:.2}/{p999:.2} (steal {})", a.stolen)
                        })
                    })
                    .collect();
                notes.push(format!(
                    "{} ms{}: p99/p99.9 ratio of each run {}",
                    r.period_ms,
                    if r.rt { " --rt" } else { "" },
                    each.join(", ")
                ));
            }
            for (k, a) in r.attempts.iter().enumerate() {
                match &a.run {
                    Ok(m) => {
                        if m.consumed != m.total_rows || m.lost_records > 0 {
                            notes.push(format!(
                                "{} ms{} run {}: consumed {} of {} rows, {} tick records lost",
                                r.period_ms,
                                if r.rt { " --rt" } else { "" },
                                k + 1,
                                m.consumed,
                                m.total_rows,
                                m.lost_records
                            ));
                        }
                        if r.rt && notes.iter().all(|n| !n.starts_with("--rt granted")) {
                            notes.push(format!("--rt granted: {}", m.rt_notes.join("; ")));
                            if let Some(o) = &m.observed_rt {
                                notes.push(format!("--rt seen in /proc while running: {o}"));
                            }
                        }
                    }
                    Err(e) => notes.push(format!(
                        "{} ms{} ({} rows) run {} failed: {e}",
                        r.period_ms,
                        if r.rt { " --rt" } else { "" },
                        r.rows,
                        k + 1
                    )),
                }
                if let Some(Err(e)) = &a.cyclic {
                    notes.push(format!(
                        "{} ms run {} cyclictest failed: {e}",
                        r.period_ms,
                        k + 1
                    ));
                }
            }
        }
        for n in notes {
            s.push_str(&format!("\n- {n}"));
        }
        s.push('\n');
        if t.condition == Condition::Loaded {
            s.push_str(&aims(t));
        }
    }
    s
}

/// The issue's aims for the loaded condition with --rt: zero underruns at every period and tick
/// lateness p99.9 within 1.2x of cyclictest's (running beside it), judged on the median ratio
/// of the runs.
fn aims(t: &Table) -> String {
    let mut s = String::from(
        "\nAims (loaded, --rt): zero underruns; lateness p99.9 <= 1.2 x cyclictest's (median of the runs).\n",
    );
    for r in t.rows.iter().filter(|r| r.rt) {
        let underruns: u64 = r.good().map(|m| m.underruns).sum();
        let failed = r.attempts.len() - r.good().count();
        let (_, p999s) = r.ratios();
        let under = format!(
            "underruns {underruns} ({})",
            if underruns == 0 && failed == 0 {
                "met"
            } else {
                "missed"
            }
        );
        let verdict = if p999s.is_empty() {
            format!("{under}, no cyclictest figure")
        } else {
            let (m, lo, hi) = spread(&p999s);
            format!(
                "{under}, p99.9 ratio median {m:.2} over {} runs ({lo:.2}..{hi:.2}) ({})",
                p999s.len(),
                if m <= 1.2 { "met" } else { "missed" }
            )
        };
        let failures = if failed > 0 {
            format!("; {failed} run(s) failed")
        } else {
            String::new()
        };
        s.push_str(&format!("- {} ms: {verdict}{failures}\n", r.period_ms));
    }
    s
}
