//! Helpers shared by the integration tests: the real binary, per-test iceoryx2 isolation, and
//! child processes that are always reaped.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// The built `deburr` binary.
pub fn deburr() -> Command {
    Command::new(env!("CARGO_BIN_EXE_deburr"))
}

/// A per-test iceoryx2 world: a unique prefix (so tests never see each other's services) and a
/// temporary directory for files.
pub struct World {
    /// Unique iceoryx2 prefix.
    pub prefix: String,
    /// Service namespace.
    pub service: String,
    /// Temporary directory, removed on drop.
    pub dir: tempfile::TempDir,
}

impl World {
    /// A new world named after the test.
    pub fn new(test: &str) -> World {
        let prefix = format!(
            "dbt{}_{}_",
            std::process::id(),
            test.chars()
                .filter(|c| c.is_ascii_alphanumeric())
                .take(24)
                .collect::<String>()
        );
        World {
            prefix,
            service: format!("deburr/test/{test}"),
            dir: tempfile::tempdir().expect("temp dir"),
        }
    }

    /// A path inside the world's directory.
    pub fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    /// A `deburr` command in this world (prefix in the environment, `--service` appended by the caller).
    pub fn cmd(&self, sub: &str) -> Command {
        let mut c = deburr();
        c.env("DEBURR_IOX_PREFIX", &self.prefix);
        c.arg(sub);
        if sub == "planner" || sub == "controller" || sub == "demo" || sub == "soak" {
            c.arg("--service").arg(&self.service);
        }
        c
    }

    /// Spawns a command with its output captured, killed and reaped when the guard drops.
    pub fn spawn(&self, mut cmd: Command) -> Proc {
        let child = cmd
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn deburr");
        Proc { child: Some(child) }
    }
}

/// A child process that is killed and reaped if the test ends early.
pub struct Proc {
    child: Option<Child>,
}

impl Proc {
    /// The process id.
    pub fn pid(&self) -> u32 {
        self.child.as_ref().expect("running").id()
    }

    /// Sends a signal.
    pub fn signal(&self, sig: i32) {
        // SAFETY: plain kill(2) on our own child.
        unsafe {
            libc::kill(self.pid() as i32, sig);
        }
    }

    /// Waits at most `timeout` for the process to end; kills it past that and panics.
    pub fn wait(mut self, timeout: Duration) -> Output {
        let mut child = self.child.take().expect("running");
        let start = Instant::now();
        loop {
            if let Ok(Some(_)) = child.try_wait() {
                return child.wait_with_output().expect("output");
            }
            if start.elapsed() > timeout {
                let _ = child.kill();
                let out = child.wait_with_output().expect("output");
                panic!(
                    "process did not end within {timeout:?}\nstdout:\n{}\nstderr:\n{}",
                    String::from_utf8_lossy(&out.stdout),
                    String::from_utf8_lossy(&out.stderr)
                );
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// stdout and stderr of an output, for assertion messages.
pub fn text(out: &Output) -> String {
    format!(
        "status {:?}\nstdout:\n{}\nstderr:\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

/// The rows of a .trj file (every line after the header).
pub fn trj_rows(path: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    text.lines().skip(1).map(str::to_string).collect()
}

/// A JSON file.
pub fn json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).expect("valid JSON")
}
