//! Build script of `deburr`: only tells the foreign-controller tests
//! (tests/stream/foreign_controller.rs) whether python3 with the iceoryx2 0.10.0 bindings is
//! here, as `cfg(deburr_python_iceoryx2)`, and the recording tests (tests/stream/recording.rs)
//! whether python3 with the `mcap` and `jsonschema` packages is, as `cfg(deburr_python_mcap)`,
//! and the live-view tests (tests/stream/monitor.rs) whether python3 with the `websockets`
//! package is, as `cfg(deburr_python_websockets)`,
//! so that without them those tests are `#[ignore]`d with the reason rather than passed
//! silently. Under CI (`CI` set) both cfgs are always on: .ci/run installs the packages, and a
//! missing install then fails the tests instead of hiding them.

use std::process::Command;

/// Prints python's package folder, then exits 0 only if iceoryx2 0.10.0 imports.
const PROBE: &str = "import sysconfig; print(sysconfig.get_paths()['purelib'], flush=True)\n\
                     import importlib.metadata as m, sys, iceoryx2\n\
                     sys.exit(m.version('iceoryx2') != '0.10.0')";

/// Exits 0 only if the `mcap` and `jsonschema` packages import.
const MCAP_PROBE: &str = "import mcap, jsonschema";
/// Exits 0 only if the `websockets` package imports.
const WEBSOCKETS_PROBE: &str = "import websockets";

fn main() {
    println!("cargo::rustc-check-cfg=cfg(deburr_python_iceoryx2)");
    println!("cargo::rustc-check-cfg=cfg(deburr_python_mcap)");
    println!("cargo::rustc-check-cfg=cfg(deburr_python_websockets)");
    println!("cargo::rerun-if-changed=build.rs");
    println!("cargo::rerun-if-env-changed=PATH");
    println!("cargo::rerun-if-env-changed=CI");
    let probe = Command::new("python3").args(["-c", PROBE]).output();
    let found = probe.as_ref().is_ok_and(|o| o.status.success());
    if let Ok(out) = &probe {
        let packages = String::from_utf8_lossy(&out.stdout).trim().to_string();
        if !packages.is_empty() {
            // Probe again when the bindings are upgraded or removed, or (watching the whole
            // package folder only where they are missing) installed.
            let watched = if found {
                format!("{packages}/iceoryx2")
            } else {
                packages
            };
            println!("cargo::rerun-if-changed={watched}");
        }
    }
    let ci = std::env::var_os("CI").is_some();
    if found || ci {
        println!("cargo::rustc-cfg=deburr_python_iceoryx2");
    }
    let mcap = Command::new("python3")
        .args(["-c", MCAP_PROBE])
        .output()
        .is_ok_and(|o| o.status.success());
    if mcap || ci {
        println!("cargo::rustc-cfg=deburr_python_mcap");
    }
    let websockets = Command::new("python3")
        .args(["-c", WEBSOCKETS_PROBE])
        .output()
        .is_ok_and(|o| o.status.success());
    if websockets || ci {
        println!("cargo::rustc-cfg=deburr_python_websockets");
    }
}
