//! `ipc_latency`: publish-to-receive time of one `deburr_ipc::Setpoint` between two processes,
//! as a ping-pong. This process (A) stamps CLOCK_MONOTONIC into the setpoint and publishes it on
//! `ping`; a child process (B, this binary re-executed with `--role echo`) busy-polls `ping`,
//! stamps its receive time and publishes the setpoint back on `pong`; A busy-polls `pong`. The
//! clock is shared by both processes, so besides RTT/2 the one-way times A->B and B->A are
//! measured directly. Each send is a full loan + write + send, as deburr's planner does it.
//!
//! Three variants: `raw` (iceoryx2 publish-subscribe services opened here with
//! `deburr_ipc::iceoryx2`, QoS as iceoryx2's own benchmark: buffer 1, safe overflow), `deburr`
//! (deburr-ipc's setpoint service: `SetpointPublisher::send` with its blocking backpressure and
//! liveness check), and `threads` (`raw` with A and B two threads of one process, the set-up of
//! iceoryx2's published benchmark, to tell the machine from the process boundary).
//!
//! ```text
//! cargo run --release -p deburr-bench --bin ipc_latency -- [--iterations 100000]
//!     [--conditions idle,loaded] [--api raw,deburr,threads] [--rt off|on|both]
//! ```

#[path = "../load/mod.rs"]
mod load;

use clap::{Parser, ValueEnum};
use deburr_ipc::iceoryx2::port::publisher::Publisher;
use deburr_ipc::iceoryx2::port::subscriber::Subscriber;
use deburr_ipc::iceoryx2::prelude::{Node, ServiceName};
use deburr_ipc::{
    build_config, create_node, monotonic_ns, open_setpoint_service, IpcService, Namespace, Role,
    Setpoint, SetpointPublisher, SetpointSubscriber,
};
use load::children::{self, WaitError};
use load::stats::{summarize, Summary};
use load::stress::{self, LoadChoice};
use load::{interrupt, machine, us};
use std::process::{Command, ExitCode};
use std::time::{Duration, Instant};

/// Seq that tells the echo process to exit.
const STOP_SEQ: u64 = u64::MAX;
/// Longest wait for one echo (or, in B, for the next ping) before giving up.
const MESSAGE_TIMEOUT: Duration = Duration::from_secs(10);
/// iceoryx2's published one-way figures (mean of a busy-polled ping-pong, ns):
/// i7-13700H 92 (same core, hyper-threads) / 326 (different cores); Ryzen 7 7840S 109 / 222;
/// Ryzen 9 5950X 168 / 173; i7-8565U 270 / 263.
const PUBLISHED: &str = "about 0.1-0.3 µs mean one-way (0.09-0.33 µs over 7 machines)";

/// Ping-pong latency of one setpoint between two processes over iceoryx2.
#[derive(Parser, Debug)]
#[command(name = "ipc_latency", about, long_about = None)]
struct Args {
    /// Measured round trips per run.
    #[arg(long, value_name = "N", default_value_t = 100_000)]
    iterations: u64,
    /// Round trips before measuring.
    #[arg(long, value_name = "N", default_value_t = 1_000)]
    warmup: u64,
    /// Conditions: idle, loaded (every core busy with stress-ng or the built-in loop).
    #[arg(long, value_enum, value_delimiter = ',', default_value = "idle,loaded")]
    conditions: Vec<Condition>,
    /// APIs: raw (iceoryx2 directly), deburr (deburr-ipc's setpoint service), threads (raw, A
    /// and B threads of one process, as iceoryx2's own benchmark).
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "raw,deburr,threads"
    )]
    api: Vec<Api>,
    /// Run both sides SCHED_FIFO (priority 80), A on CPU 0 and B on CPU 1.
    #[arg(long, value_enum, default_value = "off")]
    rt: RtChoice,
    /// CPU load of the loaded condition.
    #[arg(long, value_enum, default_value = "auto")]
    load: LoadChoice,
    /// Also write the tables into this markdown file, between `<!-- ipc:begin -->` and
    /// `<!-- ipc:end -->` (e.g. bench/README.md).
    #[arg(long, value_name = "FILE")]
    readme: Option<std::path::PathBuf>,
    /// Internal: the role of a child process.
    #[arg(long, hide = true, value_enum)]
    role: Option<ChildRole>,
    /// Internal: the iceoryx2 prefix of the child.
    #[arg(long, hide = true)]
    prefix: Option<String>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum Condition {
    /// Nothing else started by the benchmark.
    Idle,
    /// Every core busy.
    Loaded,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum Api {
    /// iceoryx2 publish-subscribe directly.
    Raw,
    /// deburr-ipc's setpoint service.
    Deburr,
    /// iceoryx2 directly, A and B two threads of this process (as iceoryx2's own benchmark).
    Threads,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum RtChoice {
    /// Normal scheduling.
    Off,
    /// SCHED_FIFO, pinned.
    On,
    /// Both.
    Both,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum ChildRole {
    /// B with the raw API.
    #[value(name = "echo-raw")]
    Raw,
    /// B with the deburr-ipc API.
    #[value(name = "echo-deburr")]
    Deburr,
    /// B with the raw API, SCHED_FIFO on CPU 1.
    #[value(name = "echo-raw-rt")]
    RawRt,
    /// B with the deburr-ipc API, SCHED_FIFO on CPU 1.
    #[value(name = "echo-deburr-rt")]
    DeburrRt,
}

/// One side's ports, either API.
enum Ports {
    Raw {
        publisher: Publisher<IpcService, Setpoint, ()>,
        subscriber: Subscriber<IpcService, Setpoint, ()>,
        _node: Node<IpcService>,
    },
    Deburr {
        publisher: SetpointPublisher,
        subscriber: SetpointSubscriber,
        _node: Node<IpcService>,
    },
}

impl Ports {
    /// Opens `out` for publishing and `inp` for receiving under `prefix`.
    fn open(api: Api, prefix: &str, name: &str, out: &str, inp: &str) -> Result<Ports, String> {
        let config = build_config(None, Some(prefix)).map_err(|e| e.to_string())?;
        let node = create_node(&config, name).map_err(|e| e.to_string())?;
        match api {
            Api::Raw | Api::Threads => {
                let open = |s: &str| {
                    let service_name = ServiceName::new(&format!("deburr/bench/ipc/{s}"))
                        .map_err(|e| format!("{e:?}"))?;
                    node.service_builder(&service_name)
                        .publish_subscribe::<Setpoint>()
                        .max_publishers(1)
                        .max_subscribers(1)
                        .history_size(0)
                        .subscriber_max_buffer_size(1)
                        .enable_safe_overflow(true)
                        .open_or_create()
                        .map_err(|e| format!("service {s}: {e:?}"))
                };
                let (o, i) = (open(out)?, open(inp)?);
                let publisher = o
                    .publisher_builder()
                    .create()
                    .map_err(|e| format!("{e:?}"))?;
                let subscriber = i
                    .subscriber_builder()
                    .create()
                    .map_err(|e| format!("{e:?}"))?;
                Ok(Ports::Raw {
                    publisher,
                    subscriber,
                    _node: node,
                })
            }
            Api::Deburr => {
                let ns = |s: &str| {
                    Namespace::new(&format!("deburr/bench/ipc/{s}")).map_err(|e| e.to_string())
                };
                let (o, i) = (ns(out)?, ns(inp)?);
                let lookahead = deburr_ipc::DEFAULT_LOOKAHEAD;
                let publisher = open_setpoint_service(&node, &o, lookahead, Role::Planner)
                    .and_then(|s| s.publisher(deburr_ipc::DEFAULT_MAX_SEND_WAIT))
                    .map_err(|e| e.to_string())?;
                let subscriber = open_setpoint_service(&node, &i, lookahead, Role::Controller)
                    .and_then(|s| s.subscriber())
                    .map_err(|e| e.to_string())?;
                Ok(Ports::Deburr {
                    publisher,
                    subscriber,
                    _node: node,
                })
            }
        }
    }

    /// Publishes `sp`; `Ok(false)` if nobody subscribes yet.
    fn send(&self, sp: &Setpoint) -> Result<bool, String> {
        match self {
            Ports::Raw { publisher, .. } => {
                let sample = publisher
                    .loan_uninit()
                    .map_err(|e| format!("loan: {e:?}"))?;
                let n = sample
                    .write_payload(*sp)
                    .send()
                    .map_err(|e| format!("send: {e:?}"))?;
                Ok(n > 0)
            }
            Ports::Deburr { publisher, .. } => match publisher.send(sp) {
                Ok(()) => Ok(true),
                Err(deburr_ipc::IpcError::NoController { .. }) => Ok(false),
                Err(e) => Err(e.to_string()),
            },
        }
    }

    /// Takes the next setpoint if one is there.
    #[inline]
    fn try_receive(&self) -> Result<Option<Setpoint>, String> {
        match self {
            Ports::Raw { subscriber, .. } => subscriber
                .receive()
                .map(|s| s.map(|s| *s.payload()))
                .map_err(|e| format!("receive: {e:?}")),
            Ports::Deburr { subscriber, .. } => subscriber.receive().map_err(|e| e.to_string()),
        }
    }

    /// Busy-polls until a setpoint arrives or `timeout` passes.
    #[inline]
    fn receive_spinning(&self, timeout: Duration) -> Result<Setpoint, String> {
        let mut spins = 0u32;
        let mut since: Option<Instant> = None;
        loop {
            if let Some(sp) = self.try_receive()? {
                return Ok(sp);
            }
            spins = spins.wrapping_add(1);
            if spins.is_multiple_of(4096) {
                let t = *since.get_or_insert_with(Instant::now);
                if t.elapsed() > timeout {
                    return Err(format!("nothing received within {timeout:?}"));
                }
                if interrupt::requested() {
                    return Err("interrupted".into());
                }
            }
        }
    }
}

fn main() -> ExitCode {
    if std::env::args().nth(1).as_deref() == Some(stress::SPIN_ARG) {
        stress::spin_forever();
    }
    let args = Args::parse();
    if let Some(role) = args.role {
        return match echo(role, args.prefix.as_deref().unwrap_or("")) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("ipc_latency echo: {e}");
                ExitCode::from(1)
            }
        };
    }
    interrupt::install();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("ipc_latency: {e}");
            ExitCode::from(2)
        }
    }
}

/// Makes the calling thread SCHED_FIFO 80 on `cpu`. No mlockall: with a FIFO thread spinning on
/// each core, mlock's per-CPU LRU drain work (kworkers) can starve, and a round trip stalls.
fn go_realtime(cpu: usize) -> Result<(), String> {
    // SAFETY: plain syscalls on the calling thread/process with valid arguments.
    unsafe {
        let param = libc::sched_param { sched_priority: 80 };
        if libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) != 0 {
            return Err(format!(
                "SCHED_FIFO refused: {}",
                std::io::Error::last_os_error()
            ));
        }
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(cpu, &mut set);
        if libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) != 0 {
            return Err(format!(
                "pinning to CPU {cpu} refused: {}",
                std::io::Error::last_os_error()
            ));
        }
    }
    Ok(())
}

/// Back to SCHED_OTHER on every CPU (so that later children do not inherit the pinning).
fn leave_realtime() {
    // SAFETY: plain syscalls on the calling thread with valid arguments.
    unsafe {
        let param = libc::sched_param { sched_priority: 0 };
        libc::sched_setscheduler(0, libc::SCHED_OTHER, &param);
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        for cpu in 0..load::online_cpus() {
            libc::CPU_SET(cpu, &mut set);
        }
        libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set);
    }
}

/// Process B: echoes every ping back on pong with its receive time, until the stop seq.
fn echo(role: ChildRole, prefix: &str) -> Result<(), String> {
    let (api, rt) = match role {
        ChildRole::Raw => (Api::Raw, false),
        ChildRole::Deburr => (Api::Deburr, false),
        ChildRole::RawRt => (Api::Raw, true),
        ChildRole::DeburrRt => (Api::Deburr, true),
    };
    let ports = Ports::open(api, prefix, "ipc-bench-b", "pong", "ping")?;
    if rt {
        go_realtime(1.min(load::online_cpus() - 1))?;
    }
    loop {
        let mut sp = ports.receive_spinning(MESSAGE_TIMEOUT * 3)?;
        let received = monotonic_ns();
        if sp.seq == STOP_SEQ {
            return Ok(());
        }
        sp.solve_ns = received;
        sp.publish_time_ns = monotonic_ns();
        while !ports.send(&sp)? {}
    }
}

/// Process (or thread) B of a run.
enum Peer {
    /// This binary re-executed with `--role`.
    Process(children::Guarded),
    /// A thread of this process running [`echo`].
    Thread(Option<std::thread::JoinHandle<Result<(), String>>>),
}

impl Peer {
    /// Starts B for `api`.
    fn start(api: Api, rt: bool, prefix: &str) -> Result<Peer, String> {
        let role = match (api, rt) {
            (Api::Raw | Api::Threads, false) => ChildRole::Raw,
            (Api::Deburr, false) => ChildRole::Deburr,
            (Api::Raw | Api::Threads, true) => ChildRole::RawRt,
            (Api::Deburr, true) => ChildRole::DeburrRt,
        };
        if api == Api::Threads {
            let prefix = prefix.to_owned();
            let handle = std::thread::Builder::new()
                .name("echo".into())
                .spawn(move || echo(role, &prefix))
                .map_err(|e| format!("cannot start the echo thread: {e}"))?;
            return Ok(Peer::Thread(Some(handle)));
        }
        let exe = std::env::current_exe().map_err(|e| format!("cannot find this binary: {e}"))?;
        let mut cmd = Command::new(exe);
        cmd.arg("--role")
            .arg(
                role.to_possible_value()
                    .expect("no skipped variants")
                    .get_name(),
            )
            .args(["--prefix", prefix]);
        Ok(Peer::Process(children::spawn(
            "echo",
            cmd,
            Some(&work_dir()),
        )?))
    }

    /// Whether B is still running.
    fn running(&self) -> bool {
        match self {
            Peer::Process(p) => p.running(),
            Peer::Thread(h) => h.as_ref().is_some_and(|h| !h.is_finished()),
        }
    }

    /// What B said when it failed.
    fn failure(&self) -> String {
        match self {
            Peer::Process(p) => p.stderr_tail(3),
            Peer::Thread(_) => String::new(),
        }
    }

    /// Waits for B to end after the stop seq.
    fn finish(&mut self) -> Result<(), String> {
        match self {
            Peer::Process(p) => match p.wait_until(Instant::now() + Duration::from_secs(10)) {
                Ok(s) if s.success() => Ok(()),
                Ok(s) => Err(format!(
                    "the echo process failed ({s}): {}",
                    p.stderr_tail(3)
                )),
                Err(WaitError::Timeout) => Err("the echo process did not stop".into()),
                Err(WaitError::Interrupted) => Err("interrupted".into()),
            },
            Peer::Thread(h) => match h.take().map(|h| h.join()) {
                Some(Ok(r)) => r,
                Some(Err(_)) => Err("the echo thread panicked".into()),
                None => Ok(()),
            },
        }
    }
}

/// Latencies of one run, ns.
struct Measured {
    half_rtt: Summary,
    a_to_b: Summary,
    b_to_a: Summary,
}

/// Process A: one run of `iterations` round trips against a fresh echo child.
fn measure(args: &Args, api: Api, rt: bool, n: usize) -> Result<Measured, String> {
    let prefix = format!("dbi{}r{n}_", std::process::id());
    let ports = Ports::open(api, &prefix, "ipc-bench-a", "ping", "pong")?;
    let mut child = Peer::start(api, rt, &prefix)?;

    // Handshake: resend seq 0 until the echo answers (B's ports may not exist yet).
    let mut sp = Setpoint {
        total_rows: 1,
        ..Setpoint::default()
    };
    let until = Instant::now() + Duration::from_secs(20);
    'handshake: loop {
        if Instant::now() > until || interrupt::requested() || !child.running() {
            return Err(format!(
                "the echo process did not answer: {}",
                child.failure()
            ));
        }
        if ports.send(&sp)? {
            let t = Instant::now();
            while t.elapsed() < Duration::from_millis(50) {
                if ports.try_receive()?.is_some() {
                    break 'handshake;
                }
            }
        } else {
            std::thread::sleep(Duration::from_millis(5));
        }
    }
    std::thread::sleep(Duration::from_millis(20));
    while ports.try_receive()?.is_some() {}
    if rt {
        go_realtime(0)?;
    }

    let total = args.warmup + args.iterations;
    let cap = args.iterations as usize;
    let (mut half, mut ab, mut ba) = (
        Vec::with_capacity(cap),
        Vec::with_capacity(cap),
        Vec::with_capacity(cap),
    );
    for i in 1..=total {
        sp.seq = i;
        let t0 = monotonic_ns();
        sp.publish_time_ns = t0;
        if !ports.send(&sp)? {
            return Err(format!(
                "round trip {i}: the echo process is not subscribed (running: {})",
                child.running()
            ));
        }
        let back = loop {
            let r = ports
                .receive_spinning(MESSAGE_TIMEOUT)
                .map_err(|e| format!("round trip {i} of {total}: {e}"))?;
            if r.seq == i {
                break r;
            }
        };
        let t1 = monotonic_ns();
        if i > args.warmup {
            half.push((t1 - t0) / 2);
            ab.push(back.solve_ns.saturating_sub(t0));
            ba.push(t1.saturating_sub(back.publish_time_ns));
        }
        if i.is_multiple_of(16_384) && interrupt::requested() {
            return Err("interrupted".into());
        }
    }
    if rt {
        leave_realtime();
    }
    sp.seq = STOP_SEQ;
    let _ = ports.send(&sp);
    child.finish()?;
    Ok(Measured {
        half_rtt: summarize(&mut half),
        a_to_b: summarize(&mut ab),
        b_to_a: summarize(&mut ba),
    })
}

/// Where the echo child's stdout and stderr go (removed at the end of a run).
fn work_dir() -> std::path::PathBuf {
    std::env::temp_dir().join(format!("deburr-ipc-latency-{}", std::process::id()))
}

fn run(args: &Args) -> Result<(), String> {
    if args.iterations == 0 {
        return Err("--iterations 0: accepted 1 or more".into());
    }
    let dir = work_dir();
    std::fs::create_dir_all(&dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let result = run_all(args);
    if result.is_ok() {
        let _ = std::fs::remove_dir_all(&dir);
    } else {
        eprintln!(
            "ipc_latency: the echo process's output is in {}",
            dir.display()
        );
    }
    result
}

fn run_all(args: &Args) -> Result<(), String> {
    let rts: &[bool] = match args.rt {
        RtChoice::Off => &[false],
        RtChoice::On => &[true],
        RtChoice::Both => &[false, true],
    };
    let header = machine::describe();
    let mut out = String::new();
    let mut n = 0;
    for &condition in &args.conditions {
        let loadavg = machine::loadavg();
        let started = machine::utc_now();
        let mut cpu_load = match condition {
            Condition::Idle => None,
            Condition::Loaded => Some(stress::start(args.load, load::online_cpus())?),
        };
        let mut rows = String::new();
        for &api in &args.api {
            for &rt in rts {
                n += 1;
                eprintln!(
                    "ipc_latency: {condition:?}, {api:?}, rt {rt}: {} round trips",
                    args.iterations
                );
                let m = measure(args, api, rt, n);
                if rt {
                    leave_realtime();
                }
                let m = m?;
                let cell = |s: &Summary| {
                    format!(
                        "{} / {} / {} / {}",
                        us(s.p50),
                        us(s.p99),
                        us(s.p999),
                        us(s.max)
                    )
                };
                rows.push_str(&format!(
                    "| {} | {} | {} | {:.3} | {} | {} | {} |\n",
                    match api {
                        Api::Raw => "iceoryx2 (raw)",
                        Api::Deburr => "deburr-ipc",
                        Api::Threads => "iceoryx2 (raw), two threads",
                    },
                    if rt {
                        "FIFO 80, A CPU 0, B CPU 1"
                    } else {
                        "normal"
                    },
                    args.iterations,
                    m.half_rtt.mean / 1000.0,
                    cell(&m.half_rtt),
                    cell(&m.a_to_b),
                    cell(&m.b_to_a),
                ));
            }
        }
        let description = cpu_load.as_ref().map(|l| l.description.clone());
        if let Some(l) = cpu_load.as_mut() {
            l.stop();
        }
        out.push_str(&format!(
            "\n#### {} ({}), {started}, load average at start {loadavg}\n\n",
            match condition {
                Condition::Idle => "Idle",
                Condition::Loaded => "Both cores loaded",
            },
            description.as_deref().unwrap_or("no load started"),
        ));
        out.push_str("| API | scheduling | round trips | RTT/2 mean (µs) | RTT/2 p50 / p99 / p99.9 / max (µs) | one-way A→B p50 / p99 / p99.9 / max (µs) | one-way B→A p50 / p99 / p99.9 / max (µs) |\n");
        out.push_str("|---|---|---:|---:|---:|---:|---:|\n");
        out.push_str(&rows);
    }
    let text = format!(
        "{header}\nCommand: `{}`\n\nPayload: one `deburr_ipc::Setpoint` ({} bytes), busy-polled receive, \
         loan + write + send per message; {} warm-up round trips not counted.\n\
         iceoryx2's published figure: {PUBLISHED}.\n{out}",
        load::command_line("ipc_latency"),
        core::mem::size_of::<Setpoint>(),
        args.warmup
    );
    println!("{text}");
    if let Some(path) = &args.readme {
        load::readme::replace_block(path, "ipc", &text)?;
        eprintln!("ipc_latency: tables written into {}", path.display());
    }
    Ok(())
}
