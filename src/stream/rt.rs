//! Real-time set-up of the calling thread: SCHED_FIFO, mlockall and CPU affinity. Each step is
//! tried on its own; what the OS refuses is reported and the process goes on.

/// What `--rt` asked for.
#[derive(Clone, Copy, Debug)]
pub struct RtRequest {
    /// SCHED_FIFO priority (1-99).
    pub priority: i32,
    /// CPU to pin the thread to; `None` = the last online CPU.
    pub cpu: Option<usize>,
    /// How long before each deadline the tick wakes and spins on the clock (`--rt-spin-us`; 0:
    /// it sleeps to the deadline).
    pub spin: std::time::Duration,
}

impl Default for RtRequest {
    fn default() -> Self {
        RtRequest {
            priority: 80,
            cpu: None,
            spin: std::time::Duration::ZERO,
        }
    }
}

/// What the OS granted, one line per step, for the log and the report.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct RtOutcome {
    /// SCHED_FIFO granted.
    pub fifo: bool,
    /// mlockall granted.
    pub mlockall: bool,
    /// The CPU the thread is pinned to, if pinning was granted.
    pub pinned_cpu: Option<usize>,
    /// Human-readable lines: granted or refused, with the OS's reason.
    pub notes: Vec<String>,
}

/// Applies `request` to the calling thread (and mlockall to the process).
pub fn apply(request: RtRequest) -> RtOutcome {
    let mut out = RtOutcome::default();
    // SAFETY: plain syscalls on the calling thread/process with valid arguments.
    unsafe {
        let param = libc::sched_param {
            sched_priority: request.priority,
        };
        if libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) == 0 {
            out.fifo = true;
            out.notes
                .push(format!("SCHED_FIFO priority {} granted", request.priority));
        } else {
            out.notes.push(format!(
                "SCHED_FIFO priority {} refused ({}); running with the normal scheduler",
                request.priority,
                std::io::Error::last_os_error()
            ));
        }
        if libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) == 0 {
            out.mlockall = true;
            out.notes
                .push("mlockall granted (no page faults on locked memory)".into());
        } else {
            out.notes.push(format!(
                "mlockall refused ({}); raise LimitMEMLOCK / ulimit -l",
                std::io::Error::last_os_error()
            ));
        }
        let cpu = tick_cpu(request);
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(cpu, &mut set);
        if libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) == 0 {
            out.pinned_cpu = Some(cpu);
            out.notes.push(format!("pinned to CPU {cpu}"));
        } else {
            out.notes.push(format!(
                "pinning to CPU {cpu} refused ({})",
                std::io::Error::last_os_error()
            ));
        }
    }
    if !request.spin.is_zero() {
        out.notes.push(format!(
            "the tick wakes {} us before each deadline and spins to it",
            request.spin.as_micros()
        ));
    }
    out
}

/// Asks SCHED_FIFO at `priority` for the calling thread; says what the OS answered.
pub fn fifo(priority: i32) -> String {
    let param = libc::sched_param {
        sched_priority: priority,
    };
    // SAFETY: a plain syscall on the calling thread with a valid argument.
    if unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) } == 0 {
        format!("SCHED_FIFO priority {priority} granted")
    } else {
        format!(
            "SCHED_FIFO priority {priority} refused ({}); running with the normal scheduler",
            std::io::Error::last_os_error()
        )
    }
}

/// Online CPUs.
fn online_cpus() -> usize {
    // SAFETY: sysconf has no preconditions.
    unsafe { libc::sysconf(libc::_SC_NPROCESSORS_ONLN).max(1) as usize }
}

/// The CPU `request` pins the tick thread to.
pub fn tick_cpu(request: RtRequest) -> usize {
    request.cpu.unwrap_or(online_cpus() - 1)
}

/// Moves a thread or process (`pid`, 0 = the calling thread) off `cpu`, onto every other online
/// CPU, so it does not compete with the tick; does nothing on a single-CPU machine. Returns
/// whether it worked.
pub fn keep_off_cpu(pid: i32, cpu: usize) -> bool {
    let cpus = online_cpus();
    if cpus < 2 {
        return false;
    }
    // SAFETY: a zeroed cpu_set_t is the empty set; the calls touch only the calling thread.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        for other in (0..cpus).filter(|&c| c != cpu) {
            libc::CPU_SET(other, &mut set);
        }
        libc::sched_setaffinity(pid, std::mem::size_of::<libc::cpu_set_t>(), &set) == 0
    }
}
