//! Service names: a validated namespace (default `deburr/m16ib`) under which the setpoint,
//! feedback, feed-override and telemetry services live, `<ns>/setpoints`, `<ns>/feedback`,
//! `<ns>/feed` and `<ns>/telemetry`.

use core::fmt;
use core::str::FromStr;

use iceoryx2::prelude::ServiceName;

use crate::IpcError;

/// The namespace used when none is given.
pub const DEFAULT_NAMESPACE: &str = "deburr/m16ib";
/// Longest accepted namespace, in bytes.
pub const MAX_NAMESPACE_LEN: usize = 128;
/// Last segment of the setpoint service name.
pub const SETPOINTS_SUFFIX: &str = "setpoints";
/// Last segment of the feedback service name.
pub const FEEDBACK_SUFFIX: &str = "feedback";
/// Last segment of the feed-override service name.
pub const FEED_SUFFIX: &str = "feed";
/// Last segment of the telemetry service name.
pub const TELEMETRY_SUFFIX: &str = "telemetry";

/// A validated service namespace: `/`-separated segments of ASCII letters, digits, `_`, `-`, `.`.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Namespace(String);

impl Namespace {
    /// Validates `namespace`; the error names it and says what is accepted.
    pub fn new(namespace: &str) -> Result<Self, IpcError> {
        let invalid = |reason| IpcError::InvalidNamespace {
            namespace: namespace.to_owned(),
            reason,
        };
        if namespace.is_empty() {
            return Err(invalid("it is empty"));
        }
        if namespace.len() > MAX_NAMESPACE_LEN {
            return Err(invalid("it is too long"));
        }
        if namespace.starts_with('/') || namespace.ends_with('/') {
            return Err(invalid("it starts or ends with '/'"));
        }
        if namespace.split('/').any(str::is_empty) {
            return Err(invalid("it has an empty segment ('//')"));
        }
        if namespace.split('/').any(|s| s == "." || s == "..") {
            return Err(invalid("a segment is '.' or '..'"));
        }
        if !namespace
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'_' | b'-' | b'.' | b'/'))
        {
            return Err(invalid(
                "it has a character other than ASCII letters, digits, '_', '-', '.', '/'",
            ));
        }
        Ok(Self(namespace.to_owned()))
    }

    /// The namespace as a string.
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// `<ns>/setpoints` as a string.
    pub fn setpoints(&self) -> String {
        format!("{}/{SETPOINTS_SUFFIX}", self.0)
    }

    /// `<ns>/feedback` as a string.
    pub fn feedback(&self) -> String {
        format!("{}/{FEEDBACK_SUFFIX}", self.0)
    }

    /// `<ns>/feed` as a string.
    pub fn feed(&self) -> String {
        format!("{}/{FEED_SUFFIX}", self.0)
    }

    /// `<ns>/telemetry` as a string.
    pub fn telemetry(&self) -> String {
        format!("{}/{TELEMETRY_SUFFIX}", self.0)
    }

    /// The iceoryx2 name of the setpoint service.
    pub fn setpoints_service_name(&self) -> Result<ServiceName, IpcError> {
        to_service_name(&self.setpoints())
    }

    /// The iceoryx2 name of the feedback service.
    pub fn feedback_service_name(&self) -> Result<ServiceName, IpcError> {
        to_service_name(&self.feedback())
    }
}

fn to_service_name(name: &str) -> Result<ServiceName, IpcError> {
    ServiceName::new(name).map_err(|e| IpcError::Service {
        service: name.to_owned(),
        reason: format!("iceoryx2 refuses the name ({e})"),
    })
}

impl Default for Namespace {
    fn default() -> Self {
        Self(DEFAULT_NAMESPACE.to_owned())
    }
}

impl fmt::Display for Namespace {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl FromStr for Namespace {
    type Err = IpcError;
    fn from_str(s: &str) -> Result<Self, IpcError> {
        Self::new(s)
    }
}

impl AsRef<str> for Namespace {
    fn as_ref(&self) -> &str {
        &self.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_names() {
        let ns = Namespace::default();
        assert_eq!(ns.setpoints(), "deburr/m16ib/setpoints");
        assert_eq!(ns.feedback(), "deburr/m16ib/feedback");
        assert_eq!(ns.feed(), "deburr/m16ib/feed");
        assert_eq!(ns.telemetry(), "deburr/m16ib/telemetry");
        assert_eq!(
            ns.setpoints_service_name().unwrap().as_str(),
            "deburr/m16ib/setpoints"
        );
        assert_eq!(Namespace::new(DEFAULT_NAMESPACE).unwrap(), ns);
    }

    #[test]
    fn invalid_namespaces_are_named_in_the_error() {
        for bad in ["", "/a", "a/", "a//b", "a b", "a/../b", "iox2://x", "ü"] {
            let err = Namespace::new(bad).unwrap_err();
            let msg = err.to_string();
            assert!(msg.contains(&format!("\"{bad}\"")), "{msg}");
            assert!(msg.contains("accepted"), "{msg}");
        }
        assert!(Namespace::new(&"a".repeat(MAX_NAMESPACE_LEN + 1)).is_err());
        assert!(Namespace::new("cell-3/m16ib_2.lab").is_ok());
    }
}
