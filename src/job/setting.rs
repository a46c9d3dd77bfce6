//! The typed validation error of every job setting: which key, the value as given, and what is
//! accepted. Where the value came from (a config file's line, a command-line flag) is added by
//! the caller around it, never by rewriting its text.

use std::fmt;

/// A value refused by a check of the job or its stream settings.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct InvalidValue {
    /// The setting: the job config's dotted key (`dt`, `path.radius`, `stream.period_ms`, and
    /// `reach.gain` or `initial_guess` for values set in code), or the command-line flag
    /// (`--period-ms`) after [`InvalidValue::for_flag`].
    pub key: &'static str,
    /// The value as given (strings quoted).
    pub value: String,
    /// What is wrong and what would be accepted.
    pub accepted: String,
}

impl InvalidValue {
    /// `key = value` refused: `accepted` says what would do.
    pub fn new(key: &'static str, value: impl fmt::Display, accepted: impl Into<String>) -> Self {
        InvalidValue {
            key,
            value: value.to_string(),
            accepted: accepted.into(),
        }
    }

    /// The same refusal, named by the command-line flag that gave the value.
    pub fn for_flag(self, flag: &'static str) -> Self {
        InvalidValue { key: flag, ..self }
    }

    /// Whether the key is a command-line flag.
    pub fn is_flag(&self) -> bool {
        self.key.starts_with("--")
    }
}

impl fmt::Display for InvalidValue {
    /// `path.radius = -1: must be ...` for a key, `--period-ms 0: must be ...` for a flag.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let between = if self.is_flag() { " " } else { " = " };
        write!(f, "{}{between}{}: {}", self.key, self.value, self.accepted)
    }
}

impl std::error::Error for InvalidValue {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_key_reads_as_an_assignment_and_a_flag_as_an_argument() {
        let e = InvalidValue::new("stream.period_ms", 0, "must be at least 0.1");
        assert_eq!(e.to_string(), "stream.period_ms = 0: must be at least 0.1");
        let e = e.for_flag("--period-ms");
        assert_eq!(e.to_string(), "--period-ms 0: must be at least 0.1");
    }
}
