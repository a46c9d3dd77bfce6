//! The whole layout as one table (docs/architecture.md): for each room of the library, the
//! other rooms and the external crates it may use. A room that uses anything else, or a room
//! the table does not know, fails the test with the file that does.

use super::architecture::{arrows, code_of, room_of, rust_files, ROOMS, ROOT};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// (room, the rooms it may import, the external crates it may use); std and core always.
const TABLE: &[(&str, &[&str], &[&str])] = &[
    (
        "kinematics",
        &[],
        &["nalgebra", "serde", "thiserror", "toml"],
    ),
    ("alloc_count", &[], &[]),
    ("lock_count", &[], &["libc"]),
    ("latency", &[], &["hdrhistogram", "serde"]),
    ("trj", &["kinematics"], &["thiserror"]),
    ("motion", &["kinematics"], &["serde", "thiserror"]),
    (
        "geometry",
        &["kinematics"],
        &["parry3d_f64", "nalgebra", "serde", "thiserror"],
    ),
    (
        "job",
        &["kinematics", "motion", "geometry"],
        &["nalgebra", "serde", "thiserror", "toml", "quanta"],
    ),
    // The job config sits above the rooms whose settings it holds: the job's, the stream's
    // (deburr_ipc's names and limits) and the robot link's address (parsed by the link).
    (
        "config",
        &["job", "kinematics", "geometry", "link"],
        &["deburr_ipc", "serde", "thiserror", "toml"],
    ),
    (
        "stream",
        &[
            "job",
            "kinematics",
            "motion",
            "trj",
            "alloc_count",
            "lock_count",
        ],
        &[
            "deburr_ipc",
            "crossbeam",
            "hdrhistogram",
            "libc",
            "nalgebra",
            "serde",
            "thiserror",
            "tracing",
        ],
    ),
    (
        "link",
        &[
            "kinematics",
            "motion",
            "alloc_count",
            "lock_count",
            "latency",
        ],
        &["fanuc_ucl", "crossbeam", "libc", "serde", "thiserror"],
    ),
    (
        "report",
        &[
            "stream",
            "link",
            "job",
            "kinematics",
            "motion",
            "trj",
            "latency",
        ],
        &[
            "crossbeam",
            "dejavu",
            "hdrhistogram",
            "mcap",
            "nalgebra",
            "plotters",
            "serde",
            "serde_json",
            "thiserror",
        ],
    ),
    (
        "offline",
        &[
            "job",
            "config",
            "report",
            "kinematics",
            "motion",
            "trj",
            "geometry",
        ],
        &["serde", "thiserror"],
    ),
    (
        "app",
        &[
            "stream",
            "report",
            "link",
            "job",
            "config",
            "geometry",
            "kinematics",
            "motion",
            "trj",
        ],
        // foxglove: the live view's WebSocket server (`app::monitor`).
        &[
            "deburr_ipc",
            "crossbeam",
            "foxglove",
            "libc",
            "serde_json",
            "thiserror",
            "tracing",
        ],
    ),
];

/// The package's dependencies as Rust names (`deburr-ipc` is `deburr_ipc`).
fn dependencies() -> Vec<String> {
    let manifest: toml::Table = std::fs::read_to_string(Path::new(ROOT).join("Cargo.toml"))
        .unwrap()
        .parse()
        .unwrap();
    manifest["dependencies"]
        .as_table()
        .expect("a [dependencies] table")
        .keys()
        .map(|k| k.replace('-', "_"))
        .collect()
}

/// Whether `code` names the crate `name`: `name::` not preceded by a word character or a `:`
/// (so `crate::x::name::` and `my_name::` are not it).
fn names_crate(code: &str, name: &str) -> bool {
    let needle = format!("{name}::");
    code.match_indices(&needle).any(|(at, _)| {
        !code[..at]
            .chars()
            .next_back()
            .is_some_and(|c| c.is_alphanumeric() || c == '_' || c == ':')
    })
}

/// For each room, the external crates it names, with the first file that does.
fn crates_used() -> BTreeMap<&'static str, BTreeMap<String, PathBuf>> {
    let src = Path::new(ROOT).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let deps = dependencies();
    let mut used: BTreeMap<&str, BTreeMap<String, PathBuf>> = BTreeMap::new();
    for file in files {
        let Some(room) = room_of(&src, &file) else {
            continue;
        };
        let code = code_of(&file);
        for dep in &deps {
            if names_crate(&code, dep) {
                used.entry(room)
                    .or_default()
                    .entry(dep.clone())
                    .or_insert(file.clone());
            }
        }
    }
    used
}

#[test]
fn every_room_uses_only_what_the_table_allows() {
    let table: BTreeMap<&str, (&[&str], &[&str])> = TABLE
        .iter()
        .map(|(r, rooms, crates)| (*r, (*rooms, *crates)))
        .collect();
    let known: BTreeSet<&str> = ROOMS.iter().copied().collect();
    assert_eq!(
        table.keys().copied().collect::<BTreeSet<_>>(),
        known,
        "the table and the library's rooms differ"
    );
    let mut wrong = Vec::new();
    for (room, tos) in arrows() {
        for (to, file) in tos {
            if !table[room].0.contains(&to) {
                wrong.push(format!("{room} imports room {to} ({})", file.display()));
            }
        }
    }
    let used = crates_used();
    for (room, crates) in &used {
        for (name, file) in crates {
            if !table[room].1.contains(&name.as_str()) {
                wrong.push(format!("{room} uses crate {name} ({})", file.display()));
            }
        }
    }
    assert!(wrong.is_empty(), "outside the table:\n{}", wrong.join("\n"));
    // The check sees crates at all.
    assert!(used["link"].contains_key("fanuc_ucl"), "{used:#?}");
    assert!(names_crate("use serde::Serialize;", "serde"));
    assert!(!names_crate("crate::job::serde::x", "serde"));
}
