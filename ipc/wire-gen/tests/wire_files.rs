//! The generated wire files against the compiled Rust layout: the committed header, module and
//! golden dumps are byte-identical to what the generator makes now; the header compiles as C11
//! and C++17 and the compiler lays the structs out at the Rust offsets; ctypes does the same
//! with the Python module; both decode the golden dumps to the listed values; and a mirror with
//! two fields swapped is refused by each check.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use deburr_wire_gen::{golden, parse_golden, Num, Struct, STRUCTS};

fn root() -> PathBuf {
    deburr_wire_gen::repo_root()
}

fn golden_paths() -> Vec<PathBuf> {
    STRUCTS
        .iter()
        .map(|s| root().join(format!("ipc/golden/{}.txt", s.snake_name())))
        .collect()
}

fn shown(out: &Output) -> String {
    format!(
        "status {:?}\nstdout:\n{}\nstderr:\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

fn run(cmd: &mut Command, what: &str) -> Output {
    cmd.output()
        .unwrap_or_else(|e| panic!("cannot run {what} ({e}); CI installs it (.ci/run)"))
}

/// What the checkers (check_wire.c, check_wire.py) print.
#[derive(Debug, Default)]
struct Report {
    structs: Vec<(String, usize, usize, String)>,
    fields: Vec<(String, String, usize, usize, usize)>,
    decoded: Vec<(String, String, Vec<f64>)>,
    ok: bool,
}

fn parse_report(stdout: &[u8]) -> Report {
    let text = String::from_utf8_lossy(stdout);
    let mut r = Report::default();
    for line in text.lines() {
        let w: Vec<&str> = line.split_whitespace().collect();
        match w.first().copied() {
            Some("struct") => r.structs.push((
                w[1].into(),
                w[3].parse().unwrap(),
                w[5].parse().unwrap(),
                w[7].into(),
            )),
            Some("field") => r.fields.push((
                w[1].into(),
                w[2].into(),
                w[4].parse().unwrap(),
                w[6].parse().unwrap(),
                w[8].parse().unwrap(),
            )),
            Some("decoded") => r.decoded.push((
                w[1].into(),
                w[2].into(),
                w[3..]
                    .iter()
                    .take_while(|v| !v.starts_with('<'))
                    .map(|v| v.parse().unwrap())
                    .collect(),
            )),
            Some("ok") => r.ok = true,
            _ => {}
        }
    }
    r
}

fn as_f64(n: &Num) -> f64 {
    match *n {
        Num::U32(v) => v as f64,
        Num::U64(v) => v as f64,
        Num::F64(v) => v,
    }
}

/// The report a checker must print: the Rust compiler's layout and the golden values.
fn expected_report() -> Report {
    let mut r = Report {
        ok: true,
        ..Report::default()
    };
    for s in STRUCTS {
        r.structs
            .push((s.rust_name.into(), s.size, s.align, (s.type_name)().into()));
        for f in s.fields {
            r.fields.push((
                s.rust_name.into(),
                f.name.into(),
                f.offset,
                f.size,
                f.count(),
            ));
        }
    }
    for s in STRUCTS {
        for (name, values) in golden(s).values {
            r.decoded.push((
                s.rust_name.into(),
                name,
                values.iter().map(as_f64).collect(),
            ));
        }
    }
    r
}

/// The checker's report equals the Rust layout, field by field (u64 values compared as f64
/// here; the checkers themselves compare them exactly against the dump and print `ok`).
fn assert_matches_rust(out: &Output, who: &str) {
    let got = parse_report(&out.stdout);
    let want = expected_report();
    assert!(out.status.success() && got.ok, "{who}: {}", shown(out));
    assert_eq!(got.structs, want.structs, "{who}: struct sizes");
    assert_same(&got.fields, &want.fields, who, "field offsets/sizes");
    assert_same(&got.decoded, &want.decoded, who, "decoded golden values");
}

/// Equal lists, or a failure that lists only the entries that differ.
fn assert_same<T: PartialEq + std::fmt::Debug>(got: &[T], want: &[T], who: &str, what: &str) {
    if got == want {
        return;
    }
    let mut diff = String::new();
    for i in 0..got.len().max(want.len()) {
        if got.get(i) != want.get(i) {
            diff += &format!("  {who}: {:?}\n  rust: {:?}\n", got.get(i), want.get(i));
        }
    }
    panic!("{who}: {what} differ from the Rust compiler's (entry: checker, then Rust):\n{diff}");
}

#[test]
fn committed_files_are_what_the_generator_makes_now() {
    let stale = deburr_wire_gen::stale_files(&root()).unwrap();
    assert!(
        stale.is_empty(),
        "generated wire files out of date (run `cargo run -p deburr-wire-gen -- --write`):\n{}",
        stale.join("\n")
    );
}

#[test]
fn the_table_is_the_compiled_layout() {
    deburr_wire_gen::check_table().unwrap();
    for s in STRUCTS {
        let fields: usize = s.fields.iter().map(|f| f.size).sum();
        assert_eq!(fields, s.size, "{} has padding", s.rust_name);
    }
    let sp = find("Setpoint");
    assert_eq!(sp.size, core::mem::size_of::<deburr_ipc::Setpoint>());
    assert_eq!((sp.type_name)(), deburr_ipc::wire::SETPOINT_TYPE_NAME);
    let fb = find("ControllerFeedback");
    assert_eq!(
        fb.size,
        core::mem::size_of::<deburr_ipc::ControllerFeedback>()
    );
    assert_eq!((fb.type_name)(), deburr_ipc::wire::FEEDBACK_TYPE_NAME);
}

fn find(name: &str) -> &'static Struct {
    STRUCTS.iter().find(|s| s.rust_name == name).unwrap()
}

#[test]
fn golden_dumps_read_back_in_rust_with_the_listed_values() {
    for s in STRUCTS {
        let path = root().join(format!("ipc/golden/{}.txt", s.snake_name()));
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(
            parse_golden(&text, s).unwrap(),
            golden(s),
            "{}",
            path.display()
        );
    }
    // Decoded by the Rust types themselves, by field name.
    let g = golden(find("Setpoint"));
    assert_eq!(g.bytes.len(), core::mem::size_of::<deburr_ipc::Setpoint>());
    // SAFETY: the dump has exactly size_of::<Setpoint>() bytes and any bytes are a valid Setpoint.
    let sp: deburr_ipc::Setpoint = unsafe { core::ptr::read_unaligned(g.bytes.as_ptr().cast()) };
    let value = |name: &str| g.values.iter().find(|(n, _)| n == name).unwrap().1.clone();
    assert_eq!(vec![Num::U64(sp.seq)], value("seq"));
    assert_eq!(
        sp.joints.iter().map(|&j| Num::F64(j)).collect::<Vec<_>>(),
        value("joints")
    );
    assert_eq!(vec![Num::U32(sp.stream_start)], value("stream_start"));
    let g = golden(find("ControllerFeedback"));
    // SAFETY: as above, for ControllerFeedback.
    let fb: deburr_ipc::ControllerFeedback =
        unsafe { core::ptr::read_unaligned(g.bytes.as_ptr().cast()) };
    let value = |name: &str| g.values.iter().find(|(n, _)| n == name).unwrap().1.clone();
    assert_eq!(
        vec![Num::U64(fb.last_consumed_seq)],
        value("last_consumed_seq")
    );
    assert_eq!(vec![Num::U32(fb.controller_id)], value("controller_id"));
    // Every field (every array element) holds its own value.
    for s in STRUCTS {
        let mut all: Vec<String> = golden(s)
            .values
            .iter()
            .flat_map(|(_, v)| v.iter().map(|n| format!("{n:?}")))
            .collect();
        let n = all.len();
        all.sort();
        all.dedup();
        assert_eq!(all.len(), n, "{}: golden values repeat", s.rust_name);
    }
}

/// Compiles `source` with `compiler` and `args`, including the header from `include`.
fn compile(compiler: &str, args: &[&str], include: &Path, source: &Path, exe: &Path) -> Output {
    run(
        Command::new(compiler)
            .args(args)
            .args(["-Wall", "-Wextra", "-Werror", "-pedantic", "-I"])
            .arg(include)
            .arg(source)
            .arg("-o")
            .arg(exe),
        compiler,
    )
}

fn check_c_with(compiler: &str, args: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let exe = dir.path().join("check_wire");
    let out = compile(
        compiler,
        args,
        &root().join("ipc/include"),
        &root().join("ipc/include/check_wire.c"),
        &exe,
    );
    assert!(out.status.success(), "{compiler} {args:?}: {}", shown(&out));
    let out = run(Command::new(&exe).args(golden_paths()), "check_wire");
    assert_matches_rust(&out, compiler);
}

#[test]
#[cfg_attr(
    not(deburr_has_cc),
    ignore = "needs a C compiler `cc` (.ci/run installs gcc)"
)]
fn c_header_compiles_as_c11_and_the_compiler_lays_it_out_as_rust_does() {
    check_c_with("cc", &["-std=c11"]);
}

#[test]
#[cfg_attr(
    not(deburr_has_cxx),
    ignore = "needs a C++ compiler `c++` (.ci/run installs g++)"
)]
fn c_header_compiles_as_cpp17_and_the_compiler_lays_it_out_as_rust_does() {
    check_c_with("c++", &["-std=c++17", "-x", "c++"]);
}

#[test]
#[cfg_attr(not(deburr_has_python3), ignore = "needs python3")]
fn python_module_lays_out_as_rust_does_and_decodes_the_golden_dumps() {
    let out = run(
        Command::new("python3")
            .arg(root().join("ipc/python/check_wire.py"))
            .args(golden_paths()),
        "python3",
    );
    assert_matches_rust(&out, "python3 check_wire.py");
}

/// The header text with the first two field declarations of `deburr_setpoint_t` swapped.
fn header_with_two_fields_swapped() -> String {
    let header = std::fs::read_to_string(root().join("ipc/include/deburr_wire.h")).unwrap();
    let mut lines: Vec<String> = header.lines().map(str::to_string).collect();
    let start = lines
        .iter()
        .position(|l| l.starts_with("typedef struct deburr_setpoint {"))
        .unwrap();
    let decls: Vec<usize> = (start..lines.len())
        .filter(|&i| lines[i].starts_with("    ") && lines[i].trim_end().ends_with(';'))
        .take(2)
        .collect();
    lines.swap(decls[0], decls[1]);
    lines.join("\n") + "\n"
}

#[test]
#[cfg_attr(
    not(deburr_has_cc),
    ignore = "needs a C compiler `cc` (.ci/run installs gcc)"
)]
fn a_c_mirror_with_two_fields_swapped_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    // The header's static_asserts refuse it at compile time. (The checker is copied beside the
    // bad header: `#include "..."` looks in the source file's own folder first.)
    std::fs::write(
        dir.path().join("deburr_wire.h"),
        header_with_two_fields_swapped(),
    )
    .unwrap();
    std::fs::copy(
        root().join("ipc/include/check_wire.c"),
        dir.path().join("check_wire.c"),
    )
    .unwrap();
    let out = compile(
        "cc",
        &["-std=c11"],
        dir.path(),
        &dir.path().join("check_wire.c"),
        &dir.path().join("check_wire"),
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && stderr.contains("is at offset"),
        "{}",
        shown(&out)
    );

    // A golden dump whose first two fields' bytes are swapped decodes to wrong values.
    let exe = dir.path().join("check_wire_ok");
    let out = compile(
        "cc",
        &["-std=c11"],
        &root().join("ipc/include"),
        &root().join("ipc/include/check_wire.c"),
        &exe,
    );
    assert!(out.status.success(), "{}", shown(&out));
    let bad = golden_with_two_fields_swapped(dir.path());
    let out = run(Command::new(&exe).arg(&bad), "check_wire");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        !out.status.success()
            && stdout.contains("decoded Setpoint seq 144680345676153346   <- MISMATCH"),
        "{}",
        shown(&out)
    );
}

/// The Setpoint golden dump with the bytes of its first two fields swapped, written in `dir`.
fn golden_with_two_fields_swapped(dir: &Path) -> PathBuf {
    let mut g = golden(find("Setpoint"));
    let (a, b) = g.bytes.split_at_mut(8);
    a.swap_with_slice(&mut b[..8]);
    let bad = dir.join("setpoint.txt");
    std::fs::write(&bad, g.to_text()).unwrap();
    bad
}

#[test]
#[cfg_attr(not(deburr_has_python3), ignore = "needs python3")]
fn a_python_mirror_with_two_fields_swapped_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    // The module refuses to import.
    let module = std::fs::read_to_string(root().join("ipc/python/deburr_wire.py")).unwrap();
    let seq = "        (\"seq\", ctypes.c_uint64),\n";
    let second = "        (\"publish_time_ns\", ctypes.c_uint64),\n";
    let swapped = module
        .replacen(second, "", 1)
        .replacen(seq, &format!("{second}{seq}"), 1);
    assert_ne!(swapped, module);
    std::fs::write(dir.path().join("deburr_wire.py"), swapped).unwrap();
    let out = run(
        Command::new("python3")
            .arg("-c")
            .arg("import deburr_wire")
            .current_dir(dir.path()),
        "python3",
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success()
            && stderr.contains("ImportError")
            && stderr.contains("Setpoint.seq is at offset 8"),
        "{}",
        shown(&out)
    );
    // A golden dump whose first two fields' bytes are swapped decodes to wrong values.
    let bad = golden_with_two_fields_swapped(dir.path());
    let out = run(
        Command::new("python3")
            .arg(root().join("ipc/python/check_wire.py"))
            .arg(&bad),
        "python3",
    );
    assert!(
        !out.status.success() && String::from_utf8_lossy(&out.stdout).contains("MISMATCH"),
        "{}",
        shown(&out)
    );
}
