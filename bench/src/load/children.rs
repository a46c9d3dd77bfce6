//! Child processes that never outlive the benchmark: each starts its own process group, gets
//! SIGTERM if the benchmark dies (`PR_SET_PDEATHSIG`), and when its guard drops (normal end,
//! error or panic) its whole group is sent SIGTERM, then SIGKILL, and the child is reaped.
//! Output goes to files, never to pipes that could fill up.

use std::fs::File;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// A running child process; its process group is ended when this drops.
pub struct Guarded {
    child: Option<Child>,
    name: String,
    stdout: Option<PathBuf>,
    stderr: Option<PathBuf>,
}

/// Why waiting for a child stopped without it exiting.
#[derive(Debug)]
pub enum WaitError {
    /// The deadline passed.
    Timeout,
    /// SIGINT or SIGTERM arrived.
    Interrupted,
}

/// Spawns `cmd` as `name` in its own process group with the parent-death signal set; stdout
/// and stderr go to `<dir>/<name>.out` and `<dir>/<name>.err` when `dir` is given, else nowhere.
pub fn spawn(name: &str, mut cmd: Command, dir: Option<&Path>) -> Result<Guarded, String> {
    let (stdout, stderr) = match dir {
        Some(dir) => (
            Some(dir.join(format!("{name}.out"))),
            Some(dir.join(format!("{name}.err"))),
        ),
        None => (None, None),
    };
    let open = |p: &Option<PathBuf>| -> Result<Stdio, String> {
        match p {
            Some(p) => File::create(p)
                .map(Stdio::from)
                .map_err(|e| format!("cannot create {}: {e}", p.display())),
            None => Ok(Stdio::null()),
        }
    };
    cmd.stdin(Stdio::null())
        .stdout(open(&stdout)?)
        .stderr(open(&stderr)?);
    cmd.process_group(0);
    // SAFETY: prctl is async-signal-safe and touches only the child being set up.
    unsafe {
        cmd.pre_exec(|| {
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    let child = cmd
        .spawn()
        .map_err(|e| format!("cannot start {name} ({:?}): {e}", cmd.get_program()))?;
    Ok(Guarded {
        child: Some(child),
        name: name.to_owned(),
        stdout,
        stderr,
    })
}

impl Guarded {
    /// The process id (also its process group id).
    pub fn pid(&self) -> u32 {
        self.child.as_ref().map_or(0, Child::id)
    }

    /// The name given at spawn.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Whether the process has not exited yet (does not reap it).
    pub fn running(&self) -> bool {
        self.child
            .as_ref()
            .is_some_and(|c| !exited_unreaped(c.id()))
    }

    /// Waits until the process exits, `deadline` passes, or SIGINT/SIGTERM arrives.
    pub fn wait_until(&mut self, deadline: Instant) -> Result<ExitStatus, WaitError> {
        let child = self
            .child
            .as_mut()
            .expect("a guarded child is waited for once");
        loop {
            if exited_unreaped(child.id()) {
                // The group id is still reserved by the zombie: end stragglers of our group.
                kill_group(child.id(), libc::SIGKILL);
                let status = child.wait().expect("waiting for our own child");
                self.child = None;
                return Ok(status);
            }
            if super::interrupt::requested() {
                return Err(WaitError::Interrupted);
            }
            if Instant::now() >= deadline {
                return Err(WaitError::Timeout);
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    /// The captured stdout (empty if none).
    pub fn stdout_text(&self) -> String {
        self.stdout
            .as_ref()
            .and_then(|p| std::fs::read_to_string(p).ok())
            .unwrap_or_default()
    }

    /// The last `lines` lines of the captured stderr.
    pub fn stderr_tail(&self, lines: usize) -> String {
        let text = self
            .stderr
            .as_ref()
            .and_then(|p| std::fs::read_to_string(p).ok())
            .unwrap_or_default();
        let all: Vec<&str> = text.lines().collect();
        all[all.len().saturating_sub(lines)..].join("\n")
    }

    /// Ends the whole process group: SIGTERM, up to `grace` for the leader to exit, then
    /// SIGKILL; reaps the leader. Does nothing if it was already reaped.
    pub fn stop(&mut self, grace: Duration) {
        let Some(mut child) = self.child.take() else {
            return;
        };
        let pid = child.id();
        if !exited_unreaped(pid) {
            kill_group(pid, libc::SIGTERM);
            let until = Instant::now() + grace;
            while !exited_unreaped(pid) && Instant::now() < until {
                std::thread::sleep(Duration::from_millis(10));
            }
        }
        // Leader exited (zombie) or ignored SIGTERM: the group id is still ours either way.
        kill_group(pid, libc::SIGKILL);
        let _ = child.wait();
    }
}

impl Drop for Guarded {
    fn drop(&mut self) {
        self.stop(Duration::from_secs(2));
    }
}

/// Whether our child `pid` has exited, without reaping it (`waitid` with `WNOWAIT`).
fn exited_unreaped(pid: u32) -> bool {
    // SAFETY: waitid on our own child with a zeroed, writable siginfo_t.
    unsafe {
        let mut info: libc::siginfo_t = std::mem::zeroed();
        let rc = libc::waitid(
            libc::P_PID,
            pid as libc::id_t,
            &mut info,
            libc::WEXITED | libc::WNOHANG | libc::WNOWAIT,
        );
        rc == 0 && info.si_pid() != 0
    }
}

fn kill_group(pgid: u32, signal: libc::c_int) {
    // SAFETY: kill(2) on the process group we created for our own child.
    unsafe {
        libc::kill(-(pgid as libc::pid_t), signal);
    }
}
