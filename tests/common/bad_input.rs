//! The one bad-input harness: each case runs the real binary in a fresh directory with its files
//! and arguments, and must exit with its code and an error that contains every expected
//! fragment, in one short `error:` line; never panic or hang; and leave no output that looks
//! complete (a named output is absent, or refused by the strict reader) and no `.partial` file.

use super::Proc;
use deburr::trj;
use std::path::Path;
use std::process::Command;
use std::time::Duration;

/// Every case fails while checking its input, long before this.
pub const HANG: Duration = Duration::from_secs(30);
/// Longest accepted `error:` line, in bytes: an error is a sentence, not a page.
pub const MAX_ERROR_LINE: usize = 400;

/// One bad input: files to create in a fresh directory, the arguments, the exit code, fragments
/// stderr must contain, and output files that must be absent or refused by the strict reader.
pub struct Case {
    /// What the case is, for the failure list.
    pub name: &'static str,
    /// Files written into the directory first.
    pub files: Vec<(&'static str, Vec<u8>)>,
    /// The arguments of `deburr`.
    pub args: Vec<&'static str>,
    /// The expected exit code.
    pub code: i32,
    /// Fragments stderr must contain.
    pub stderr: Vec<String>,
    /// Outputs that must not exist afterwards, or (`.trj`) not pass the strict reader.
    pub outputs: Vec<&'static str>,
    /// Whether the `error:` line may be longer than [`MAX_ERROR_LINE`].
    pub long_error: bool,
}

/// A case with `files`, `args`, the exit `code` and the `stderr` fragments, and no outputs.
pub fn case(
    name: &'static str,
    files: Vec<(&'static str, Vec<u8>)>,
    args: &[&'static str],
    code: i32,
    stderr: &[&str],
) -> Case {
    Case {
        name,
        files,
        args: args.to_vec(),
        code,
        stderr: stderr.iter().map(|s| s.to_string()).collect(),
        outputs: vec![],
        long_error: false,
    }
}

impl Case {
    /// The same case, with these outputs that must not look complete afterwards.
    pub fn outputs(mut self, outputs: &[&'static str]) -> Case {
        self.outputs = outputs.to_vec();
        self
    }

    /// The same case, its error allowed to be longer than [`MAX_ERROR_LINE`] (say why).
    pub fn long_error(mut self) -> Case {
        self.long_error = true;
        self
    }

    /// The same case, with these files instead.
    pub fn files(mut self, files: Vec<(&'static str, Vec<u8>)>) -> Case {
        self.files = files;
        self
    }

    /// Runs the case in a fresh directory and returns what was wrong with the outcome.
    pub fn problems(&self) -> Vec<String> {
        let dir = tempfile::tempdir().unwrap();
        let dir = dir.path();
        for (name, bytes) in &self.files {
            std::fs::write(dir.join(name), bytes).unwrap();
        }
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_deburr"));
        cmd.args(&self.args)
            .current_dir(dir)
            .env_remove("RUST_BACKTRACE")
            .env("DEBURR_IOX_PREFIX", format!("dbbad{}_", std::process::id()));
        let (out, hung) = match Proc::spawn(cmd).wait_at_most(HANG) {
            Ok(out) => (out, false),
            Err(out) => (out, true),
        };
        let stderr = String::from_utf8_lossy(&out.stderr);
        let mut problems = Vec::new();
        if hung {
            problems.push(format!("it hung (killed after {HANG:?})"));
        }
        if out.status.code() != Some(self.code) {
            problems.push(format!(
                "exit {:?}, expected {}",
                out.status.code(),
                self.code
            ));
        }
        if stderr.contains("panicked") || stderr.contains("RUST_BACKTRACE") {
            problems.push("it panicked".into());
        }
        for fragment in &self.stderr {
            if !stderr.contains(fragment.as_str()) {
                problems.push(format!("stderr lacks `{fragment}`"));
            }
        }
        // Short: the error is one line, not a page (clap's usage text aside).
        let error_line = stderr
            .lines()
            .find(|l| l.starts_with("error:"))
            .unwrap_or("");
        if error_line.is_empty() {
            problems.push("no `error:` line".into());
        } else if error_line.len() > MAX_ERROR_LINE && !self.long_error {
            problems.push(format!("the error is {} characters long", error_line.len()));
        }
        problems.extend(complete_looking_outputs(dir, &self.outputs));
        if !problems.is_empty() {
            problems.push(format!("stderr: {}", stderr.trim_end()));
        }
        problems
    }
}

/// Outputs that look complete (exist, and for `.trj` pass the strict reader), and `.partial`
/// files left behind.
fn complete_looking_outputs(dir: &Path, outputs: &[&str]) -> Vec<String> {
    let mut problems = Vec::new();
    for name in outputs {
        let path = dir.join(name);
        if !path.exists() {
            continue;
        }
        if name.ends_with(".trj") {
            if let Ok(t) = trj::read_file(&path, None) {
                problems.push(format!(
                    "{name} passes the strict reader ({} rows)",
                    t.rows.len()
                ));
            }
        } else {
            problems.push(format!("{name} was written"));
        }
    }
    for entry in std::fs::read_dir(dir).unwrap() {
        let name = entry.unwrap().file_name().to_string_lossy().to_string();
        if name.ends_with(".partial") {
            problems.push(format!("{name} was left behind"));
        }
    }
    problems
}

/// Runs every case (at least `at_least` of them) and fails listing each one that went wrong.
pub fn assert_each_is_refused_clearly(cases: &[Case], at_least: usize) {
    assert!(cases.len() >= at_least, "{} cases", cases.len());
    let failures: Vec<String> = cases
        .iter()
        .filter_map(|c| {
            let problems = c.problems();
            (!problems.is_empty()).then(|| {
                format!(
                    "{} (deburr {}): {}",
                    c.name,
                    c.args.join(" "),
                    problems.join("; ")
                )
            })
        })
        .collect();
    assert!(
        failures.is_empty(),
        "{} of {} bad-input cases failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}
