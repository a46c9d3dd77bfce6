//! Two-process tests: the test binary re-runs itself as a child process (selected by the
//! `DEBURR_IPC_CHILD` environment variable, with the parent's prefix in `DEBURR_IOX_PREFIX`),
//! and the parent kills the child with SIGKILL at the worst moment.

mod common;

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use deburr_ipc::*;

const CHILD_ENV: &str = "DEBURR_IPC_CHILD";
const LOOKAHEAD: usize = 4;

fn setpoint(seq: u64) -> Setpoint {
    Setpoint {
        seq,
        total_rows: 1000,
        publish_time_ns: monotonic_ns(),
        ..Setpoint::default()
    }
}

/// Kills the child on drop, so that a failing test leaves no process behind.
struct ChildGuard(
    Child,
    Option<std::io::Lines<BufReader<std::process::ChildStdout>>>,
);

impl ChildGuard {
    fn spawn(role: &str, prefix: &str) -> Self {
        let child = Command::new(std::env::current_exe().unwrap())
            .args([
                "--exact",
                "child_process_entry",
                "--nocapture",
                "--test-threads=1",
            ])
            .env(CHILD_ENV, role)
            .env(PREFIX_ENV_VAR, prefix)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .expect("spawn child");
        Self(child, None)
    }

    /// Blocks until the child prints `line` on its own line.
    fn wait_for_line(&mut self, line: &str) {
        let mut lines = match self.1.take() {
            Some(lines) => lines,
            None => BufReader::new(self.0.stdout.take().expect("piped stdout")).lines(),
        };
        loop {
            match lines.next() {
                // libtest prints "test child_process_entry ... " on the same line first.
                Some(Ok(l)) if l.trim_end().ends_with(line) => break,
                Some(Ok(_)) => continue,
                _ => panic!("child exited before printing {line}"),
            }
        }
        self.1 = Some(lines);
    }

    /// Writes `line` to the child's stdin.
    fn say(&mut self, line: &str) {
        use std::io::Write;
        let stdin = self.0.stdin.as_mut().expect("piped stdin");
        writeln!(stdin, "{line}").unwrap();
        stdin.flush().unwrap();
    }

    fn sigkill(&mut self) {
        // SAFETY: plain kill(2) of our own child.
        unsafe { libc::kill(self.0.id() as libc::pid_t, libc::SIGKILL) };
        let _ = self.0.wait();
    }
}

impl Drop for ChildGuard {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Entry point of the child processes; does nothing in a normal test run.
#[test]
fn child_process_entry() {
    let Ok(role) = std::env::var(CHILD_ENV) else {
        return;
    };
    let config = build_config(None, None).unwrap(); // prefix from DEBURR_IOX_PREFIX
    match role.as_str() {
        // A controller that subscribes and connects, then never reads.
        "stuck-controller" => {
            let node = create_node(&config, "stuck-controller").unwrap();
            let svc =
                open_setpoint_service(&node, &Namespace::default(), LOOKAHEAD, Role::Controller)
                    .unwrap();
            let _sub = svc.subscriber().unwrap();
            println!("READY");
            loop {
                std::thread::sleep(Duration::from_secs(1));
            }
        }
        // A planner that publishes three setpoints and is then killed.
        "dying-planner" => {
            let node = create_node(&config, "dying-planner").unwrap();
            let svc = open_setpoint_service(&node, &Namespace::default(), LOOKAHEAD, Role::Planner)
                .unwrap();
            let publisher = svc.publisher(Duration::from_secs(1)).unwrap();
            println!("READY");
            let mut go = String::new();
            std::io::stdin().read_line(&mut go).unwrap();
            for seq in 0..3 {
                publisher.send(&setpoint(seq)).unwrap();
            }
            println!("SENT");
            // SAFETY: SIGKILL ourselves: no destructor runs, like a crash.
            unsafe { libc::kill(libc::getpid(), libc::SIGKILL) };
            unreachable!();
        }
        other => panic!("unknown child role {other}"),
    }
}

#[test]
fn controller_killed_while_the_planner_waits_is_noticed() {
    let env = common::env("kill_ctl");
    let planner = env.node("planner");
    let svc = open_setpoint_service(&planner, &common::ns(), LOOKAHEAD, Role::Planner).unwrap();
    let max_wait = Duration::from_secs(20);
    let publisher = svc.publisher(max_wait).unwrap();

    let mut child = ChildGuard::spawn("stuck-controller", &env.prefix());
    child.wait_for_line("READY");
    assert_eq!(publisher.controller_count(), 1);
    for seq in 0..LOOKAHEAD as u64 {
        publisher.send(&setpoint(seq)).unwrap();
    }

    // The buffer is full: the next send waits. Kill the controller while it does.
    let killer = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(300));
        child.sigkill();
        child
    });
    let start = Instant::now();
    let err = publisher.send(&setpoint(LOOKAHEAD as u64)).unwrap_err();
    let waited = start.elapsed();
    let _child = killer.join().unwrap();
    match &err {
        IpcError::ControllerGone {
            waited: reported, ..
        } => {
            assert!(*reported >= Duration::from_millis(250), "{reported:?}");
        }
        other => panic!("expected ControllerGone, got {other}"),
    }
    assert!(err.is_not_delivered());
    assert!(
        waited < Duration::from_secs(3),
        "noticed only after {waited:?} (max wait {max_wait:?})"
    );
    assert!(err.to_string().contains("went away"), "{err}");

    // The dead controller was cleaned up: a new one can subscribe and the stream goes on.
    assert_eq!(publisher.controller_count(), 0);
    let controller = env.node("controller-2");
    let sub = open_setpoint_service(&controller, &common::ns(), LOOKAHEAD, Role::Controller)
        .unwrap()
        .subscriber()
        .unwrap();
    publisher.send(&setpoint(LOOKAHEAD as u64)).unwrap();
    assert_eq!(
        sub.receive().unwrap().map(|s| s.seq),
        Some(LOOKAHEAD as u64)
    );
}

#[test]
fn setpoints_of_a_killed_planner_stay_readable_and_a_new_planner_can_publish() {
    let env = common::env("kill_pl");
    let controller = env.node("controller");
    let svc =
        open_setpoint_service(&controller, &common::ns(), LOOKAHEAD, Role::Controller).unwrap();
    let sub = svc.subscriber().unwrap();

    let mut child = ChildGuard::spawn("dying-planner", &env.prefix());
    child.wait_for_line("READY");
    // The controller is connected to the planner (as it is after its first tick).
    sub.connect().unwrap();
    child.say("GO");
    child.wait_for_line("SENT");
    let status = child.0.wait().unwrap();
    assert!(
        !status.success(),
        "the planner child should have been killed: {status}"
    );
    assert_eq!(
        sub.planner_count(),
        1,
        "the dead planner is still registered until cleaned up"
    );

    assert_eq!(
        sub.receive().unwrap().map(|s| s.seq),
        Some(0),
        "readable after the kill"
    );

    // A restarted planner: creating its node removes the dead one's resources, or, when that
    // look comes too early on a loaded host (iceoryx2 reports the cleanup failed and leaves it),
    // creating its publisher does, finding the dead one's slot taken. Either way its publisher
    // is the only one once it exists.
    let planner = env.node("planner-2");
    let publisher = open_setpoint_service(&planner, &common::ns(), LOOKAHEAD, Role::Planner)
        .unwrap()
        .publisher(Duration::from_secs(1))
        .unwrap();
    assert_eq!(sub.planner_count(), 1, "the dead planner was cleaned up");
    let seqs: Vec<u64> = std::iter::from_fn(|| sub.receive().unwrap())
        .map(|s| s.seq)
        .collect();
    assert_eq!(
        seqs,
        vec![1, 2],
        "still readable after the dead planner was cleaned up"
    );
    sub.connect().unwrap();
    publisher.send(&setpoint(3)).unwrap();
    assert_eq!(sub.receive().unwrap().map(|s| s.seq), Some(3));
}

/// iceoryx2 0.10 surprise, pinned down: a subscriber that never connected to a planner (no
/// `receive`/`connect` while it lived) loses what that planner sent once the dead planner's
/// resources are removed. A controller that ticks (receives) while the planner runs is not
/// affected (previous test).
#[test]
fn setpoints_of_a_killed_planner_are_lost_if_the_controller_never_connected() {
    let env = common::env("kill_pl0");
    let controller = env.node("controller");
    let svc =
        open_setpoint_service(&controller, &common::ns(), LOOKAHEAD, Role::Controller).unwrap();
    let sub = svc.subscriber().unwrap();
    let mut child = ChildGuard::spawn("dying-planner", &env.prefix());
    child.wait_for_line("READY");
    child.say("GO");
    child.wait_for_line("SENT");
    let _ = child.0.wait();
    let _planner = env.node("planner-2"); // removes the dead planner
    assert_eq!(sub.planner_count(), 0);
    assert_eq!(sub.receive().unwrap(), None);
}
