//! Node and config set-up: the iceoryx2 `Config` (optional TOML file, optional prefix override,
//! `DEBURR_IOX_PREFIX`), and node creation with cleanup of the resources of dead nodes.

use std::path::Path;

use iceoryx2::config::Config;
use iceoryx2::prelude::{FileName, FilePath, Node, NodeBuilder, NodeName, SemanticString};
use iceoryx2::service::Service;

use crate::{IpcError, IpcService};

/// Environment variable that overrides the iceoryx2 prefix when no prefix is passed explicitly.
pub const PREFIX_ENV_VAR: &str = "DEBURR_IOX_PREFIX";
/// Longest accepted iceoryx2 prefix, in bytes.
pub const MAX_PREFIX_LEN: usize = 64;

/// Builds the iceoryx2 `Config`: from `config_file` (an iceoryx2 TOML file) if given, else
/// iceoryx2's built-in defaults (no implicit lookup of `config/iceoryx2.toml`, `~/.config` or
/// `/etc`); then the prefix is `prefix` if given, else `$DEBURR_IOX_PREFIX` if set and non-empty,
/// else the file's (default `iox2_`). Processes talk to each other only with the same prefix.
pub fn build_config(config_file: Option<&Path>, prefix: Option<&str>) -> Result<Config, IpcError> {
    let mut config = match config_file {
        Some(path) => {
            let shown = path.display().to_string();
            let file_path = FilePath::new(path.as_os_str().as_encoded_bytes()).map_err(|e| {
                IpcError::ConfigFile {
                    path: shown.clone(),
                    reason: format!("not a valid file path ({e:?})"),
                }
            })?;
            Config::from_file(&file_path).map_err(|e| IpcError::ConfigFile {
                path: shown,
                reason: format!("{e:?}"),
            })?
        }
        None => Config::default(),
    };
    let env_prefix = std::env::var(PREFIX_ENV_VAR).ok().filter(|p| !p.is_empty());
    let chosen = match (prefix, env_prefix.as_deref()) {
        (Some(p), _) => Some((p, "the prefix argument")),
        (None, Some(p)) => Some((p, "the environment variable DEBURR_IOX_PREFIX")),
        (None, None) => None,
    };
    if let Some((p, source_of_prefix)) = chosen {
        config.global.prefix = validate_prefix(p, source_of_prefix)?;
    }
    // We clean up explicitly in `create_node`, so that it can be logged.
    config.global.node.cleanup_dead_nodes_on_creation = false;
    Ok(config)
}

fn validate_prefix(prefix: &str, source_of_prefix: &'static str) -> Result<FileName, IpcError> {
    let invalid = |reason| IpcError::InvalidPrefix {
        prefix: prefix.to_owned(),
        source_of_prefix,
        reason,
    };
    if prefix.is_empty() {
        return Err(invalid("it is empty"));
    }
    if prefix.len() > MAX_PREFIX_LEN {
        return Err(invalid("it is too long"));
    }
    if !prefix
        .bytes()
        .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'_' | b'-' | b'.'))
    {
        return Err(invalid(
            "it has a character other than ASCII letters, digits, '_', '-', '.'",
        ));
    }
    FileName::new(prefix.as_bytes()).map_err(|_| invalid("iceoryx2 refuses it as a file name"))
}

/// The prefix of a `Config`, as a string (for logs).
pub fn prefix_of(config: &Config) -> String {
    String::from_utf8_lossy(config.global.prefix.as_bytes()).into_owned()
}

/// Creates a node named `name` with `config`, then removes the stale resources of every dead node
/// under the same prefix (a SIGKILLed planner or controller), logging how many were removed.
///
/// The node does not install signal handlers by itself; iceoryx2 installs SIGINT/SIGTERM
/// handlers lazily the first time `Node::wait` or a `WaitSet` with the default
/// `SignalHandlingMode` checks for a termination request.
pub fn create_node(config: &Config, name: &str) -> Result<Node<IpcService>, IpcError> {
    create_node_of::<IpcService>(config, name)
}

/// [`create_node`] of the service flavour `S`: [`crate::TickService`] for ports that live and
/// die on the one thread that made them (the controller's tick), whose port state is not
/// behind a mutex.
pub fn create_node_of<S: Service>(config: &Config, name: &str) -> Result<Node<S>, IpcError> {
    let node_name = NodeName::new(name).map_err(|_| IpcError::InvalidNodeName {
        name: name.to_owned(),
        reason: if name.is_empty() {
            "it is empty"
        } else {
            "it is too long or not accepted by iceoryx2"
        },
    })?;
    let node = NodeBuilder::new()
        .name(&node_name)
        .config(config)
        .create::<S>()
        .map_err(|e| IpcError::NodeCreation {
            name: name.to_owned(),
            reason: format!("{e:?}"),
        })?;
    let cleanup = node.try_cleanup_dead_nodes();
    if cleanup.cleanups > 0 || cleanup.failed_cleanups > 0 {
        tracing::info!(
            node = name,
            prefix = %prefix_of(config),
            removed = cleanup.cleanups,
            failed = cleanup.failed_cleanups,
            "removed the stale iceoryx2 resources of dead nodes"
        );
    }
    Ok(node)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn explicit_prefix_wins_and_is_validated() {
        let c = build_config(None, Some("deburr_test_x")).unwrap();
        assert_eq!(prefix_of(&c), "deburr_test_x");
        let e = build_config(None, Some("bad/prefix"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("\"bad/prefix\"") && e.contains("accepted"),
            "{e}"
        );
        assert!(build_config(None, Some("")).is_err());
    }

    #[test]
    fn missing_config_file_is_a_clear_error() {
        let e = build_config(Some(Path::new("/nonexistent/iceoryx2.toml")), None).unwrap_err();
        assert!(e.to_string().contains("/nonexistent/iceoryx2.toml"), "{e}");
    }

    #[test]
    fn config_file_is_read() {
        let dir = std::env::temp_dir().join(format!("deburr-ipc-cfg-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("iceoryx2.toml");
        std::fs::write(&path, "[global]\nprefix = \"from_file_\"\n").unwrap();
        let c = build_config(Some(&path), None);
        std::fs::remove_dir_all(&dir).unwrap();
        let c = c.unwrap();
        if std::env::var(PREFIX_ENV_VAR).map_or(true, |p| p.is_empty()) {
            assert_eq!(prefix_of(&c), "from_file_");
        }
    }
}
