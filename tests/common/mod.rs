//! Helpers shared by the integration tests: the real binary, per-test iceoryx2 isolation, child
//! processes that are always reaped, the planner and controller command lines the process tests
//! start, `deburr plan` rows to compare a stream with, the serial lock of the timing-sensitive
//! suites, the one bad-input harness ([`bad_input`]) and the one way to count allocations
//! ([`alloc`], over the library's counting allocator).

#![allow(dead_code)]

pub mod alloc;
pub mod bad_input;
pub mod observer;
pub mod path;
pub mod stmo;

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

/// Holds the test binary's one lock for the rest of a test: suites that run a 2 ms controller
/// and judge underruns and timing (or share one allocation counter) take turns instead of
/// running side by side on the harness's threads on two cores.
pub fn serial() -> MutexGuard<'static, ()> {
    ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner())
}

/// `flags` (flag, value) whose flag `extra` does not give itself, then `extra`: the command
/// line of a test that overrides some of the defaults.
pub fn unless_given<'a>(defaults: &[(&'a str, &'a str)], extra: &[&'a str]) -> Vec<&'a str> {
    let mut args = Vec::new();
    for (flag, value) in defaults {
        if !extra.contains(flag) {
            args.extend([*flag, *value]);
        }
    }
    args.extend_from_slice(extra);
    args
}

/// The robot model of the process tests' jobs unless a test names another: the seed's table,
/// whose numbers they were written against (the built-in default is the M-16iB/20, planned and
/// streamed by tests/planning/robot_model.rs and tests/link).
pub const TEST_ROBOT: (&str, &str) = ("--robot", "seed");

/// A short job: the smooth timing's 25 rows per edge, 0.16 s apart (0.04 s would ask J4 for
/// more than its acceleration limit, which the controller's gate refuses).
pub const SMOOTH_25_AT_016: &[&str] = &[
    "--timing",
    "smooth",
    "--points-per-edge",
    "25",
    "--dt",
    "0.16",
];

/// A controller at 2 ms periods with steps checked over the plans' 40 ms (a dry run 20x faster
/// than real time) and an idle timeout of 20 s, for [`TEST_ROBOT`], writing `name`.json (its
/// report) and `name`.trj (its record); `extra` follows, and replaces any of those defaults it
/// gives.
pub fn controller(w: &World, name: &str, extra: &[&str]) -> Command {
    let mut c = w.cmd("controller");
    c.env("NO_COLOR", "1");
    c.arg("--report").arg(w.path(&format!("{name}.json")));
    c.arg("--record").arg(w.path(&format!("{name}.trj")));
    let defaults = [
        TEST_ROBOT,
        ("--period-ms", "2"),
        ("--speed-check-period-ms", "40"),
        ("--idle-timeout-s", "20"),
    ];
    c.args(unless_given(&defaults, extra));
    c
}

/// A planner (`-v`, so that it logs where it resumes) of [`TEST_ROBOT`] waiting up to 20 s for a
/// controller and writing `name`.json (its summary); `extra` follows, and replaces the timeout
/// or the robot if it gives one.
pub fn planner(w: &World, name: &str, extra: &[&str]) -> Command {
    let mut c = w.cmd("planner");
    c.env("NO_COLOR", "1");
    c.arg("-v");
    c.arg("--report").arg(w.path(&format!("{name}.json")));
    c.args(unless_given(
        &[TEST_ROBOT, ("--controller-timeout-s", "20")],
        extra,
    ));
    c
}

/// `deburr plan` of the default job on [`TEST_ROBOT`] with the smooth timing at `points` per
/// edge, at the time step that keeps its speeds (4 s per edge: [`plan_dt`]), written to
/// `plan<points>.trj`. A faster plan would be beyond the joints' acceleration and jerk limits,
/// and `plan` exits 1 on it.
pub fn plan_file(w: &World, points: u32) -> PathBuf {
    let out = w.path(&format!("plan{points}.trj"));
    let run = w
        .cmd("plan")
        .args([TEST_ROBOT.0, TEST_ROBOT.1])
        .args([
            "--timing",
            "smooth",
            "--points-per-edge",
            &points.to_string(),
            "--dt",
            &plan_dt(points),
        ])
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", text(&run));
    out
}

/// The time step of [`plan_file`] at `points` per edge (as `--dt` takes it): 4 s per edge,
/// "0.04" at the default 100.
pub fn plan_dt(points: u32) -> String {
    format!("{}", 4.0 / points as f64)
}

/// `deburr plan` of the default job (the feed timing at 66.6 mm/s) on [`TEST_ROBOT`], written
/// to `plan.trj`: the rows a planner of the default job streams.
pub fn default_plan_file(w: &World) -> PathBuf {
    let out = w.path("plan.trj");
    let run = w
        .cmd("plan")
        .args([TEST_ROBOT.0, TEST_ROBOT.1])
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", text(&run));
    out
}

/// The rows of [`default_plan_file`], as the file writes them.
pub fn default_plan_rows(w: &World) -> Vec<String> {
    trj_rows(&default_plan_file(w))
}

/// The rows of `deburr plan` of the smooth timing at `points` per edge, as the file writes them.
pub fn plan_rows(w: &World, points: u32) -> Vec<String> {
    trj_rows(&plan_file(w, points))
}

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

    /// Spawns a command with its output captured as it comes (see [`Proc::wait_stderr`]),
    /// killed and reaped when the guard drops.
    pub fn spawn(&self, cmd: Command) -> Proc {
        Proc::spawn(cmd)
    }
}

/// How often [`poll_until`] looks again.
const POLL: Duration = Duration::from_millis(2);

/// The first `Some` of `probe`, asked every 2 ms until `timeout` has passed (then `None`): the
/// one way the tests wait for something they observe (a feedback, a line, a service, an exit).
pub fn poll_until<T>(timeout: Duration, mut probe: impl FnMut() -> Option<T>) -> Option<T> {
    let since = Instant::now();
    loop {
        if let Some(v) = probe() {
            return Some(v);
        }
        if since.elapsed() > timeout {
            return None;
        }
        std::thread::sleep(POLL);
    }
}

/// What a child has written to one of its pipes so far, read by a thread of its own.
#[derive(Clone, Default)]
pub struct Captured(Arc<Mutex<Vec<u8>>>);

impl Captured {
    /// Reads `pipe` to its end into a new buffer; the handle ends with the pipe.
    fn read(mut pipe: impl Read + Send + 'static) -> (Captured, JoinHandle<()>) {
        let captured = Captured::default();
        let buffer = captured.clone();
        let reader = std::thread::spawn(move || {
            let mut chunk = [0u8; 4096];
            while let Ok(n) = pipe.read(&mut chunk) {
                if n == 0 {
                    break;
                }
                buffer.0.lock().unwrap().extend_from_slice(&chunk[..n]);
            }
        });
        (captured, reader)
    }

    /// Everything so far, as text.
    pub fn text(&self) -> String {
        String::from_utf8_lossy(&self.0.lock().unwrap()).into_owned()
    }

    /// The first complete line so far that starts with `prefix`.
    pub fn line(&self, prefix: &str) -> Option<String> {
        let text = self.text();
        let complete = &text[..text.rfind('\n').map_or(0, |i| i + 1)];
        complete
            .lines()
            .find(|l| l.starts_with(prefix))
            .map(str::to_string)
    }

    fn take(&self) -> Vec<u8> {
        std::mem::take(&mut self.0.lock().unwrap())
    }
}

/// A child process whose stdout and stderr are read as they come, killed and reaped if the
/// test ends early.
pub struct Proc {
    child: Option<Child>,
    /// Its stdout so far.
    pub stdout: Captured,
    /// Its stderr so far.
    pub stderr: Captured,
    readers: Vec<JoinHandle<()>>,
}

impl Proc {
    /// Spawns `cmd` with both pipes read by threads of their own.
    pub fn spawn(mut cmd: Command) -> Proc {
        let mut child = cmd
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn deburr");
        let (stdout, out_reader) = Captured::read(child.stdout.take().expect("piped"));
        let (stderr, err_reader) = Captured::read(child.stderr.take().expect("piped"));
        Proc {
            child: Some(child),
            stdout,
            stderr,
            readers: vec![out_reader, err_reader],
        }
    }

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

    /// Waits at most `timeout` for a stderr line containing `needle` (a process saying it is
    /// ready, waiting, or somewhere); fails the test with the output so far past that.
    pub fn wait_stderr(&self, needle: &str, timeout: Duration) {
        let seen = poll_until(timeout, || {
            self.stderr.text().contains(needle).then_some(())
        });
        assert!(
            seen.is_some(),
            "no `{needle}` on stderr within {timeout:?}\nstdout:\n{}\nstderr:\n{}",
            self.stdout.text(),
            self.stderr.text()
        );
    }

    /// Waits at most `timeout` for the first stdout line starting with `prefix`; fails the test
    /// with the output so far past that.
    pub fn wait_line(&self, prefix: &str, timeout: Duration) -> String {
        poll_until(timeout, || self.stdout.line(prefix)).unwrap_or_else(|| {
            panic!(
                "no stdout line `{prefix}` within {timeout:?}\nstdout:\n{}\nstderr:\n{}",
                self.stdout.text(),
                self.stderr.text()
            )
        })
    }

    /// Waits at most `timeout` for the process to end; kills it past that and panics.
    pub fn wait(self, timeout: Duration) -> Output {
        self.wait_at_most(timeout).unwrap_or_else(|out| {
            panic!(
                "process did not end within {timeout:?}\nstdout:\n{}\nstderr:\n{}",
                String::from_utf8_lossy(&out.stdout),
                String::from_utf8_lossy(&out.stderr)
            )
        })
    }

    /// Waits at most `timeout` for the process to end: its output, or (`Err`) what it wrote
    /// before it was killed for taking longer.
    pub fn wait_at_most(mut self, timeout: Duration) -> Result<Output, Output> {
        let mut child = self.child.take().expect("running");
        let ended = poll_until(timeout, || child.try_wait().expect("try_wait"));
        let status = match ended {
            Some(status) => status,
            None => {
                let _ = child.kill();
                child.wait().expect("reaped")
            }
        };
        // The pipes end with the process (and any child it left holding them).
        for reader in self.readers.drain(..) {
            reader.join().expect("pipe reader");
        }
        let out = Output {
            status,
            stdout: self.stdout.take(),
            stderr: self.stderr.take(),
        };
        if ended.is_some() {
            Ok(out)
        } else {
            Err(out)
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

/// The JSON file at `path`, or `Null` when the run that should have written it did not.
pub fn json_if_written(path: &Path) -> serde_json::Value {
    std::fs::read_to_string(path)
        .map(|t| serde_json::from_str(&t).expect("valid JSON"))
        .unwrap_or(serde_json::Value::Null)
}
