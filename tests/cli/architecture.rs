//! The layout's rules, read from the sources (see "How it fits together" in `src/lib.rs` and
//! /work/shared/ARCHITECTURE.md): the arrows between the library's top-level modules go one way,
//! the forbidden ones do not exist, and no source file of the library or of `deburr-ipc` is
//! over 600 lines.

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};

pub(crate) const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// The library's top-level modules (the binary's `cli` is not one of them).
pub(crate) const ROOMS: [&str; 14] = [
    "alloc_count",
    "app",
    "config",
    "geometry",
    "job",
    "kinematics",
    "latency",
    "link",
    "lock_count",
    "motion",
    "offline",
    "report",
    "stream",
    "trj",
];

pub(crate) fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|x| x == "rs") {
            out.push(path);
        }
    }
}

/// The code of a file without its comments (line comments and doc comments), so that a doc
/// naming another module is not an import.
pub(crate) fn code_of(path: &Path) -> String {
    let text = fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    text.lines()
        .map(|line| match line.find("//") {
            Some(at) => &line[..at],
            None => line,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The room a library file belongs to (`None` for lib.rs, main.rs and the command line).
pub(crate) fn room_of(src: &Path, file: &Path) -> Option<&'static str> {
    let first = file.strip_prefix(src).ok()?.components().next()?;
    let name = first.as_os_str().to_str()?.trim_end_matches(".rs");
    ROOMS.iter().copied().find(|room| *room == name)
}

/// For each room, the other rooms it names by `crate::ROOM`, with the first file that does.
pub(crate) fn arrows() -> BTreeMap<&'static str, BTreeMap<&'static str, PathBuf>> {
    let src = Path::new(ROOT).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let mut arrows: BTreeMap<&str, BTreeMap<&str, PathBuf>> = BTreeMap::new();
    for file in files {
        let Some(room) = room_of(&src, &file) else {
            continue;
        };
        let code = code_of(&file);
        for other in ROOMS {
            let named = code.contains(&format!("crate::{other}::"))
                || code.contains(&format!("crate::{other};"))
                || code.contains(&format!("crate::{other}}}"));
            if other != room && named {
                arrows
                    .entry(room)
                    .or_default()
                    .entry(other)
                    .or_insert(file.clone());
            }
        }
        assert!(
            !code.contains("crate::cli"),
            "{}: the library imports the command line",
            file.display()
        );
    }
    arrows
}

#[test]
fn no_two_top_level_modules_import_each_other() {
    let arrows = arrows();
    let mut both_ways = BTreeSet::new();
    for (from, tos) in &arrows {
        for to in tos.keys() {
            if arrows.get(to).is_some_and(|back| back.contains_key(from)) {
                both_ways.insert(if from < to {
                    (*from, *to)
                } else {
                    (*to, *from)
                });
            }
        }
    }
    assert!(
        both_ways.is_empty(),
        "two-way imports: {both_ways:?} (arrows: {arrows:#?})"
    );
    // The check sees arrows at all (the layout has some).
    assert!(arrows["app"].contains_key("stream"), "{arrows:#?}");
    assert!(arrows["report"].contains_key("stream"), "{arrows:#?}");
}

#[test]
fn the_forbidden_arrows_do_not_exist() {
    let arrows = arrows();
    let imports = |room: &str| -> BTreeSet<&str> {
        arrows
            .get(room)
            .map(|tos| tos.keys().copied().collect())
            .unwrap_or_default()
    };
    assert!(
        imports("kinematics").is_empty(),
        "{:?}",
        arrows.get("kinematics")
    );
    assert_eq!(imports("motion"), BTreeSet::from(["kinematics"]));
    assert!(imports("latency").is_empty(), "{:?}", arrows.get("latency"));
    assert!(
        imports("lock_count").is_empty(),
        "{:?}",
        arrows.get("lock_count")
    );
    // The robot link measures with its own types: it knows neither the reports nor the stream.
    for upper in ["report", "stream"] {
        assert!(
            !imports("link").contains(upper),
            "link imports {upper}: {:?}",
            arrows["link"][upper]
        );
    }
    assert_eq!(imports("geometry"), BTreeSet::from(["kinematics"]));
    // The job config sits above the rooms whose settings it holds: none of them reads it.
    for lower in ["job", "stream", "link", "motion", "geometry", "kinematics"] {
        assert!(
            !imports(lower).contains("config"),
            "{lower} imports config: {:?}",
            arrows[lower]["config"]
        );
    }
    for upper in ["report", "app", "link", "offline"] {
        assert!(
            !imports("stream").contains(upper),
            "stream imports {upper}: {:?}",
            arrows["stream"][upper]
        );
    }
    for (from, tos) in &arrows {
        for top in ["app", "offline"] {
            assert!(
                !tos.contains_key(top),
                "{from} imports {top} ({})",
                tos[top].display()
            );
        }
    }
    // The pure math knows no robot wire: FANUC's joint format lives in the link.
    for room in ["src/kinematics", "src/motion"] {
        let mut files = Vec::new();
        rust_files(&Path::new(ROOT).join(room), &mut files);
        for file in files {
            assert!(
                !code_of(&file).contains("fanuc_ucl"),
                "{}: {room} imports fanuc_ucl",
                file.display()
            );
        }
    }
    let mut link_files = Vec::new();
    rust_files(&Path::new(ROOT).join("src/link"), &mut link_files);
    for file in link_files {
        let code = code_of(&file);
        assert!(
            !code.contains("iceoryx2") && !code.contains("deburr_ipc"),
            "{}: the link knows the shared-memory transport",
            file.display()
        );
    }
    let mut ipc_files = Vec::new();
    rust_files(&Path::new(ROOT).join("ipc/src"), &mut ipc_files);
    for file in ipc_files {
        assert!(
            !code_of(&file).contains("deburr::"),
            "{}: deburr-ipc imports deburr",
            file.display()
        );
    }
}

#[test]
fn no_source_file_is_over_600_lines() {
    let mut files = Vec::new();
    rust_files(&Path::new(ROOT).join("src"), &mut files);
    rust_files(&Path::new(ROOT).join("ipc/src"), &mut files);
    assert!(files.len() > 50, "found only {} files", files.len());
    let long: Vec<_> = files
        .iter()
        .filter_map(|f| {
            let lines = fs::read_to_string(f).unwrap().lines().count();
            (lines > 600).then(|| format!("{} ({lines})", f.display()))
        })
        .collect();
    assert!(long.is_empty(), "over 600 lines: {long:?}");
}
