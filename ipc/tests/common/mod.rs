//! Helpers shared by the integration tests: a unique iceoryx2 prefix per test, so that tests
//! running in parallel (or another engineer's test run on the same machine) never see each
//! other's services.

#![allow(dead_code)]

use std::sync::atomic::{AtomicU32, Ordering};

use deburr_ipc::iceoryx2::config::Config;
use deburr_ipc::iceoryx2::prelude::Node;
use deburr_ipc::{build_config, create_node, IpcService, Namespace};

static COUNTER: AtomicU32 = AtomicU32::new(0);

/// A prefix no other test (nor another run) uses: `dbt<pid>_<n>_<tag>_`.
pub fn unique_prefix(tag: &str) -> String {
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    format!("dbt{}_{n}_{tag}_", std::process::id())
}

/// One test's iceoryx2 domain. Declare it first in a test so that it is dropped last: on drop
/// it removes the 16-byte node-counter segment iceoryx2 0.10 keeps per prefix in /dev/shm
/// (`<prefix>..._node.0_10_0.global_mgmt`), which no node removes by itself.
pub struct Env {
    /// The config with the unique prefix.
    pub config: Config,
}

impl Env {
    /// A node named `name` in this domain.
    pub fn node(&self, name: &str) -> Node<IpcService> {
        create_node(&self.config, name).expect("node")
    }

    /// The prefix of this domain.
    pub fn prefix(&self) -> String {
        deburr_ipc::prefix_of(&self.config)
    }
}

impl Drop for Env {
    fn drop(&mut self) {
        // SAFETY: the prefix is unique to this test and every node of it is gone by now.
        let _ = unsafe {
            deburr_ipc::iceoryx2::testing::remove_global_mgmt_segment::<IpcService>(&self.config)
        };
    }
}

/// A fresh domain for one test.
pub fn env(tag: &str) -> Env {
    Env {
        config: build_config(None, Some(&unique_prefix(tag))).expect("config"),
    }
}

/// The default namespace.
pub fn ns() -> Namespace {
    Namespace::default()
}
