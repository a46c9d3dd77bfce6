//! The names of the kinematic vocabulary, in one place: each [`TaskMode`]'s name (job config,
//! command line, reports), summary and fingerprint code, parsed back by `str::parse`; each
//! [`ReachStatus`]'s name; and the error of a name that is none of the accepted ones.

use super::reach::{ReachStatus, TaskMode};
use std::fmt;
use std::str::FromStr;

impl TaskMode {
    /// Every task mode, in the order of their codes.
    pub const ALL: [TaskMode; 4] = [
        TaskMode::Full,
        TaskMode::FreeSpin,
        TaskMode::FreePlunge,
        TaskMode::FreeSpinAndPlunge,
    ];

    /// The name in the job config, on the command line and in reports.
    pub const fn name(self) -> &'static str {
        match self {
            TaskMode::Full => "full",
            TaskMode::FreeSpin => "free-spin",
            TaskMode::FreePlunge => "free-plunge",
            TaskMode::FreeSpinAndPlunge => "free-spin-and-plunge",
        }
    }

    /// What the mode leaves free, in a few words (`--help`, the commented job config).
    pub const fn summary(self) -> &'static str {
        match self {
            TaskMode::Full => "the full 6-D task",
            TaskMode::FreeSpin => "spin about the tool axis free (joint-limit gradient there)",
            TaskMode::FreePlunge => "position along the tool axis free",
            TaskMode::FreeSpinAndPlunge => "both free",
        }
    }

    /// The code hashed into a job's fingerprint; stable across versions (never renumber).
    pub const fn code(self) -> u64 {
        match self {
            TaskMode::Full => 0,
            TaskMode::FreeSpin => 1,
            TaskMode::FreePlunge => 2,
            TaskMode::FreeSpinAndPlunge => 3,
        }
    }
}

impl fmt::Display for TaskMode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for TaskMode {
    type Err = UnknownName;

    fn from_str(name: &str) -> Result<TaskMode, UnknownName> {
        UnknownName::find("task", name, &TaskMode::ALL, |t| t.name())
    }
}

/// A name that is none of the accepted ones (of a task mode, a profile, ...).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown {kind}; accepted: {}", quoted(.accepted))]
pub struct UnknownName {
    /// What was named (`task`, `profile`).
    pub kind: &'static str,
    /// The name given.
    pub given: String,
    /// The accepted names, in order.
    pub accepted: Vec<&'static str>,
}

impl UnknownName {
    /// The value of `all` called `given`, or the error listing every name.
    pub fn find<T: Copy>(
        kind: &'static str,
        given: &str,
        all: &[T],
        name: impl Fn(T) -> &'static str,
    ) -> Result<T, UnknownName> {
        all.iter()
            .copied()
            .find(|v| name(*v) == given)
            .ok_or_else(|| UnknownName {
                kind,
                given: given.to_string(),
                accepted: all.iter().map(|v| name(*v)).collect(),
            })
    }
}

/// `"a", "b", "c"`.
fn quoted(names: &[&str]) -> String {
    names
        .iter()
        .map(|n| format!("\"{n}\""))
        .collect::<Vec<_>>()
        .join(", ")
}

impl ReachStatus {
    /// Every status.
    pub const ALL: [ReachStatus; 4] = [
        ReachStatus::Converged,
        ReachStatus::BudgetExhausted,
        ReachStatus::Singular,
        ReachStatus::OutsideJointLimits,
    ];

    /// Short lower-case name for messages and reports.
    pub fn as_str(self) -> &'static str {
        match self {
            ReachStatus::Converged => "converged",
            ReachStatus::BudgetExhausted => "iteration budget exhausted",
            ReachStatus::Singular => "singular",
            ReachStatus::OutsideJointLimits => "outside joint limits",
        }
    }
}

impl fmt::Display for ReachStatus {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn task_names_parse_back_and_codes_are_the_fingerprints() {
        for (i, task) in TaskMode::ALL.into_iter().enumerate() {
            assert_eq!(task.name().parse::<TaskMode>(), Ok(task));
            assert_eq!(task.to_string(), task.name());
            // The fingerprint of every job planned so far hashed these numbers.
            assert_eq!(task.code(), i as u64);
        }
        let e = "Full".parse::<TaskMode>().unwrap_err();
        assert_eq!(
            e.to_string(),
            "unknown task; accepted: \"full\", \"free-spin\", \"free-plunge\", \"free-spin-and-plunge\""
        );
        assert_eq!(e.given, "Full");
        assert_eq!(
            ReachStatus::BudgetExhausted.to_string(),
            "iteration budget exhausted"
        );
    }
}
