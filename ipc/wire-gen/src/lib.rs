//! `deburr-wire-gen`: the C header, the Python ctypes module and the golden byte dumps of
//! deburr's shared-memory wire types, generated from their Rust definitions, so that a foreign
//! controller (C, C++, Python) can mirror the layout without reading the Rust source and without
//! a chance of drifting from it.
//!
//! This crate owns: the table of the wire types ([`STRUCTS`], [`ENUMS`], [`WIRE_CONSTS`], built by
//! `build.rs` from `ipc/src/wire.rs` with `offset_of!`, `size_of` and the crate's own constants),
//! the service constants a peer needs ([`sections`]: names, QoS, iceoryx2 version), the renderers
//! ([`c_header`], [`python_module`], [`golden`], and the tables spliced into
//! `docs/controller-contract.md`: [`splice`]), and the check that the committed files are
//! what the generator makes now ([`stale_files`]). The binary writes or checks them:
//!
//! ```text
//! cargo run -p deburr-wire-gen -- --check   # exit 1 and the list of stale files
//! cargo run -p deburr-wire-gen -- --write   # regenerate after a change to ipc/src
//! ```
//!
//! The table is the compiled layout, not a transcription:
//! ```
//! let setpoint = deburr_wire_gen::STRUCTS.iter().find(|s| s.rust_name == "Setpoint").unwrap();
//! assert_eq!(setpoint.size, core::mem::size_of::<deburr_ipc::Setpoint>());
//! assert_eq!(setpoint.fields[0].name, "seq");
//! assert_eq!(setpoint.fields[0].offset, core::mem::offset_of!(deburr_ipc::Setpoint, seq));
//! ```

#![warn(missing_docs)]

mod c;
mod golden;
mod markdown;
mod python;

use std::path::{Path, PathBuf};

use deburr_ipc::iceoryx2::prelude::{BackpressureStrategy, ZeroCopySend};
use deburr_ipc::wire as w;

pub use c::c_header;
pub use golden::{golden, golden_values, parse_golden, Golden};
pub use markdown::{splice, CONTRACT_PATH};
pub use python::python_module;

/// The scalar type of a wire field (or of each element of an array field).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scalar {
    /// `u32`.
    U32,
    /// `u64`.
    U64,
    /// `f64`.
    F64,
}

/// One field of a wire struct, as compiled.
#[derive(Debug)]
pub struct Field {
    /// Field name, as in Rust.
    pub name: &'static str,
    /// Scalar type (of each element, for an array).
    pub scalar: Scalar,
    /// Array length, `None` for a scalar.
    pub len: Option<usize>,
    /// `offset_of!` the field.
    pub offset: usize,
    /// `size_of` the field's type.
    pub size: usize,
    /// The field's doc comment.
    pub doc: &'static str,
}

impl Field {
    /// Number of scalars in the field (1, or the array length).
    pub fn count(&self) -> usize {
        self.len.unwrap_or(1)
    }
}

/// One `#[repr(C)]` wire struct, as compiled.
#[derive(Debug)]
pub struct Struct {
    /// Rust name, e.g. `Setpoint`.
    pub rust_name: &'static str,
    /// Its doc comment.
    pub doc: &'static str,
    /// `size_of`.
    pub size: usize,
    /// `align_of`.
    pub align: usize,
    /// Its iceoryx2 type name (`ZeroCopySend::type_name`).
    pub type_name: fn() -> &'static str,
    /// The bytes of a value whose field `i` holds `values(i)` (written through the real fields).
    pub encode: fn(&dyn Fn(usize) -> Vec<Num>) -> Vec<u8>,
    /// Its fields in declaration (and memory) order.
    pub fields: &'static [Field],
}

impl Struct {
    /// `Setpoint` -> `setpoint`, `ControllerFeedback` -> `controller_feedback`.
    pub fn snake_name(&self) -> String {
        snake(self.rust_name)
    }
}

/// One variant of a code enum.
#[derive(Debug)]
pub struct Variant {
    /// Rust name, e.g. `Converged`.
    pub name: &'static str,
    /// Its wire code.
    pub value: u32,
    /// Its doc comment.
    pub doc: &'static str,
}

/// One `#[repr(u32)]` code enum of the wire (the values of a `u32` field).
#[derive(Debug)]
pub struct Enum {
    /// Rust name, e.g. `ReachStatusCode`.
    pub rust_name: &'static str,
    /// Its doc comment.
    pub doc: &'static str,
    /// Its variants in declaration order.
    pub variants: &'static [Variant],
}

/// The value of a constant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value {
    /// A `u32`.
    U32(u32),
    /// A `u64`.
    U64(u64),
    /// A `usize`.
    Usize(usize),
    /// A `bool`.
    Bool(bool),
    /// A string.
    Str(&'static str),
}

/// A named constant of the contract.
#[derive(Debug, Clone)]
pub struct Const {
    /// Name, as in Rust (the C header prefixes `DEBURR_`).
    pub name: &'static str,
    /// Its value, read from the crate.
    pub value: Value,
    /// Its doc comment.
    pub doc: &'static str,
}

/// One scalar of a field value (see [`Struct::encode`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Num {
    /// A `u32`.
    U32(u32),
    /// A `u64`.
    U64(u64),
    /// An `f64`.
    F64(f64),
}

impl Num {
    /// The value as `u32` (0 for another kind: the encoders only ask for the field's kind).
    pub fn as_u32(self) -> u32 {
        match self {
            Num::U32(v) => v,
            _ => 0,
        }
    }

    /// The value as `u64`.
    pub fn as_u64(self) -> u64 {
        match self {
            Num::U64(v) => v,
            _ => 0,
        }
    }

    /// The value as `f64`.
    pub fn as_f64(self) -> f64 {
        match self {
            Num::F64(v) => v,
            _ => 0.0,
        }
    }
}

impl std::fmt::Display for Num {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Num::U32(v) => write!(f, "{v}"),
            Num::U64(v) => write!(f, "{v}"),
            // Shortest text that reads back as the same f64 (Python, strtod and Rust agree).
            Num::F64(v) => write!(f, "{v:?}"),
        }
    }
}

fn bytes_of<T: Copy>(v: &T) -> Vec<u8> {
    // SAFETY: `T` is a wire struct without padding (checked by `check_table`), so all of its
    // `size_of::<T>()` bytes are initialised.
    unsafe { core::slice::from_raw_parts((v as *const T).cast::<u8>(), core::mem::size_of::<T>()) }
        .to_vec()
}

include!(concat!(env!("OUT_DIR"), "/wire_table.rs"));

/// A titled group of constants, in the order the generated files list them.
#[derive(Debug, Clone)]
pub struct Section {
    /// Title, e.g. "QoS of <ns>/setpoints".
    pub title: &'static str,
    /// What the group is for.
    pub note: &'static str,
    /// The constants.
    pub consts: Vec<Const>,
}

fn named(name: &'static str, value: Value) -> Const {
    Const {
        name,
        value,
        doc: const_doc(name).unwrap_or_else(|| panic!("no doc comment for {name} in ipc/src")),
    }
}

fn backpressure_name(b: BackpressureStrategy) -> &'static str {
    match b {
        BackpressureStrategy::RetryUntilDelivered => "RetryUntilDelivered",
        BackpressureStrategy::DiscardData => "DiscardData",
    }
}

/// The flag values, read back from the setters of `Setpoint`.
fn flags() -> (u32, u32) {
    let mut sp = w::Setpoint::default();
    sp.set_end_of_job(true);
    let set = sp.end_of_job;
    sp.set_end_of_job(false);
    (set, sp.end_of_job)
}

/// Every constant the generated files carry, grouped: the layout constants of wire.rs, the flag
/// values, the service names, the QoS of both services, and the iceoryx2 version.
pub fn sections() -> Vec<Section> {
    use Value::{Bool, Str, Usize};
    let (set, clear) = flags();
    let version: &'static str = Box::leak(
        iceoryx2_bb_elementary::package_version::PackageVersion::get()
            .to_string()
            .into_boxed_str(),
    );
    vec![
        Section {
            title: "Layout",
            note: "Layout versions, iceoryx2 type names and sizes of the payloads (ipc/src/wire.rs).",
            consts: WIRE_CONSTS.to_vec(),
        },
        Section {
            title: "Flags",
            note: "Values of the 0/1 flag fields (`end_of_job`, `stream_start`, `has_command`, `took_setpoint`); any other value is malformed.",
            consts: vec![
                Const {
                    name: "FLAG_SET",
                    value: Value::U32(set),
                    doc: "A flag field that is set.",
                },
                Const {
                    name: "FLAG_CLEAR",
                    value: Value::U32(clear),
                    doc: "A flag field that is clear.",
                },
            ],
        },
        Section {
            title: "Service names",
            note: "The services are `<namespace>/setpoints`, `<namespace>/feedback`, `<namespace>/feed` and `<namespace>/telemetry`; processes meet only under the same iceoryx2 prefix.",
            consts: vec![
                named("DEFAULT_NAMESPACE", Str(deburr_ipc::DEFAULT_NAMESPACE)),
                named("MAX_NAMESPACE_LEN", Usize(deburr_ipc::MAX_NAMESPACE_LEN)),
                named("SETPOINTS_SUFFIX", Str(deburr_ipc::SETPOINTS_SUFFIX)),
                named("FEEDBACK_SUFFIX", Str(deburr_ipc::FEEDBACK_SUFFIX)),
                named("FEED_SUFFIX", Str(deburr_ipc::FEED_SUFFIX)),
                named("TELEMETRY_SUFFIX", Str(deburr_ipc::TELEMETRY_SUFFIX)),
                named("PREFIX_ENV_VAR", Str(deburr_ipc::PREFIX_ENV_VAR)),
                named("MAX_PREFIX_LEN", Usize(deburr_ipc::MAX_PREFIX_LEN)),
            ],
        },
        Section {
            title: "QoS of <namespace>/setpoints",
            note: "deburr refuses an existing service whose settings differ; the subscriber buffer is the lookahead.",
            consts: vec![
                named("SETPOINT_MAX_PUBLISHERS", Usize(deburr_ipc::SETPOINT_MAX_PUBLISHERS)),
                named("SETPOINT_MAX_SUBSCRIBERS", Usize(deburr_ipc::SETPOINT_MAX_SUBSCRIBERS)),
                named("DEFAULT_LOOKAHEAD", Usize(deburr_ipc::DEFAULT_LOOKAHEAD)),
                named("MAX_LOOKAHEAD", Usize(deburr_ipc::MAX_LOOKAHEAD)),
                named("SETPOINT_HISTORY_SIZE", Usize(deburr_ipc::SETPOINT_HISTORY_SIZE)),
                named(
                    "SETPOINT_SUBSCRIBER_MAX_BORROWED_SAMPLES",
                    Usize(deburr_ipc::SETPOINT_SUBSCRIBER_MAX_BORROWED_SAMPLES),
                ),
                named("SETPOINT_SAFE_OVERFLOW", Bool(deburr_ipc::SETPOINT_SAFE_OVERFLOW)),
                named(
                    "SETPOINT_BACKPRESSURE",
                    Str(backpressure_name(deburr_ipc::SETPOINT_BACKPRESSURE)),
                ),
                named("MAX_NODES_PER_SERVICE", Usize(deburr_ipc::MAX_NODES_PER_SERVICE)),
            ],
        },
        Section {
            title: "QoS of <namespace>/feedback",
            note: "The controller publishes every tick; readers keep the latest value only.",
            consts: vec![
                named("FEEDBACK_MAX_PUBLISHERS", Usize(deburr_ipc::FEEDBACK_MAX_PUBLISHERS)),
                named("MAX_FEEDBACK_SUBSCRIBERS", Usize(deburr_ipc::MAX_FEEDBACK_SUBSCRIBERS)),
                named(
                    "FEEDBACK_SUBSCRIBER_BUFFER_SIZE",
                    Usize(deburr_ipc::FEEDBACK_SUBSCRIBER_BUFFER_SIZE),
                ),
                named("FEEDBACK_HISTORY_SIZE", Usize(deburr_ipc::FEEDBACK_HISTORY_SIZE)),
                named(
                    "FEEDBACK_SUBSCRIBER_MAX_BORROWED_SAMPLES",
                    Usize(deburr_ipc::FEEDBACK_SUBSCRIBER_MAX_BORROWED_SAMPLES),
                ),
                named("FEEDBACK_SAFE_OVERFLOW", Bool(deburr_ipc::FEEDBACK_SAFE_OVERFLOW)),
                named(
                    "FEEDBACK_BACKPRESSURE",
                    Str(backpressure_name(deburr_ipc::FEEDBACK_BACKPRESSURE)),
                ),
                named(
                    "PUBLISHER_MAX_LOANED_SAMPLES",
                    Usize(deburr_ipc::PUBLISHER_MAX_LOANED_SAMPLES),
                ),
            ],
        },
        Section {
            title: "QoS of <namespace>/feed",
            note: "The operator's feed override: short-lived publishers, the controller reads the latest value.",
            consts: vec![
                named("FEED_MAX_PUBLISHERS", Usize(deburr_ipc::FEED_MAX_PUBLISHERS)),
                named("FEED_MAX_SUBSCRIBERS", Usize(deburr_ipc::FEED_MAX_SUBSCRIBERS)),
                named(
                    "FEED_SUBSCRIBER_BUFFER_SIZE",
                    Usize(deburr_ipc::FEED_SUBSCRIBER_BUFFER_SIZE),
                ),
                named("FEED_HISTORY_SIZE", Usize(deburr_ipc::FEED_HISTORY_SIZE)),
                named(
                    "FEED_SUBSCRIBER_MAX_BORROWED_SAMPLES",
                    Usize(deburr_ipc::FEED_SUBSCRIBER_MAX_BORROWED_SAMPLES),
                ),
                named("FEED_SAFE_OVERFLOW", Bool(deburr_ipc::FEED_SAFE_OVERFLOW)),
                named(
                    "FEED_BACKPRESSURE",
                    Str(backpressure_name(deburr_ipc::FEED_BACKPRESSURE)),
                ),
            ],
        },
        Section {
            title: "QoS of <namespace>/telemetry",
            note: "What each controller tick did, published off the tick for observers (`deburr monitor`); observers come and go, the publisher never waits.",
            consts: vec![
                named("TELEMETRY_MAX_PUBLISHERS", Usize(deburr_ipc::TELEMETRY_MAX_PUBLISHERS)),
                named("TELEMETRY_MAX_SUBSCRIBERS", Usize(deburr_ipc::TELEMETRY_MAX_SUBSCRIBERS)),
                named(
                    "TELEMETRY_SUBSCRIBER_BUFFER_SIZE",
                    Usize(deburr_ipc::TELEMETRY_SUBSCRIBER_BUFFER_SIZE),
                ),
                named("TELEMETRY_HISTORY_SIZE", Usize(deburr_ipc::TELEMETRY_HISTORY_SIZE)),
                named(
                    "TELEMETRY_SUBSCRIBER_MAX_BORROWED_SAMPLES",
                    Usize(deburr_ipc::TELEMETRY_SUBSCRIBER_MAX_BORROWED_SAMPLES),
                ),
                named("TELEMETRY_SAFE_OVERFLOW", Bool(deburr_ipc::TELEMETRY_SAFE_OVERFLOW)),
                named(
                    "TELEMETRY_BACKPRESSURE",
                    Str(backpressure_name(deburr_ipc::TELEMETRY_BACKPRESSURE)),
                ),
            ],
        },
        Section {
            title: "iceoryx2",
            note: "iceoryx2 opens a service only from the exact version that created it.",
            consts: vec![Const {
                name: "ICEORYX2_VERSION",
                value: Str(version),
                doc: "The iceoryx2 version deburr is built with; a peer must use exactly this one.",
            }],
        },
    ]
}

/// Checks what the generated files rely on: every struct without padding, fields in increasing
/// offset order, and the type name ending in the layout version.
pub fn check_table() -> Result<(), String> {
    for s in STRUCTS {
        let mut end = 0;
        for f in s.fields {
            if f.offset != end {
                return Err(format!(
                    "{}.{} is at offset {} but the previous field ends at {end}: wire structs have no padding (make it an explicit `reserved` field)",
                    s.rust_name, f.name, f.offset
                ));
            }
            end = f.offset + f.size;
        }
        if end != s.size {
            return Err(format!(
                "{} is {} bytes but its fields end at {end}: trailing padding",
                s.rust_name, s.size
            ));
        }
        if !(s.type_name)().starts_with("deburr.") {
            return Err(format!(
                "{} has the iceoryx2 type name {:?}; expected deburr.<Name>.v<N>",
                s.rust_name,
                (s.type_name)()
            ));
        }
    }
    Ok(())
}

/// `ControllerFeedback` -> `controller_feedback`.
pub fn snake(name: &str) -> String {
    let mut s = String::new();
    for (i, c) in name.chars().enumerate() {
        if c.is_ascii_uppercase() {
            if i > 0 {
                s.push('_');
            }
            s.push(c.to_ascii_lowercase());
        } else {
            s.push(c);
        }
    }
    s
}

/// Rust doc text made plain for C and Python readers: the pointers to Rust accessors ("read it
/// with [`Setpoint::status`]") go, other intra-doc links ``[`x`]`` become `` `x` ``, and each
/// paragraph is wrapped again at 92 columns.
pub(crate) fn plain_doc(doc: &str) -> String {
    let paragraphs: Vec<String> = doc
        .split("\n\n")
        .map(|para| {
            let mut text = para.split_whitespace().collect::<Vec<_>>().join(" ");
            for (lead, keep) in [
                ("; read it with [`", ""),
                (" Read it with [`", ""),
                (" (see [`", ""),
            ] {
                while let Some(start) = text.find(lead) {
                    let Some(len) = text[start + lead.len()..].find("`]") else {
                        break;
                    };
                    let end = start + lead.len() + len + 2;
                    let rest = if lead.starts_with(" (") {
                        text[end..].strip_prefix(')').unwrap_or(&text[end..])
                    } else if lead.starts_with(' ') {
                        text[end..].strip_prefix('.').unwrap_or(&text[end..])
                    } else {
                        &text[end..]
                    };
                    text = format!("{}{keep}{rest}", &text[..start]);
                }
            }
            let text = text
                .replace("[`crate::", "[`")
                .replace("[`", "`")
                .replace("`]", "`");
            wrap(&text, 92)
        })
        .collect();
    paragraphs.join("\n\n")
}

fn wrap(text: &str, width: usize) -> String {
    let mut out = String::new();
    let mut line_len = 0;
    for word in text.split(' ') {
        if line_len > 0 && line_len + 1 + word.len() > width {
            out.push('\n');
            line_len = 0;
        } else if line_len > 0 {
            out.push(' ');
            line_len += 1;
        }
        out.push_str(word);
        line_len += word.len();
    }
    out
}

/// The repository root (two levels above this crate).
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Where the golden dumps live, relative to the repository root.
pub const GOLDEN_DIR: &str = "ipc/golden";
/// The generated C header, relative to the repository root.
pub const C_HEADER_PATH: &str = "ipc/include/deburr_wire.h";
/// The generated Python module, relative to the repository root.
pub const PYTHON_MODULE_PATH: &str = "ipc/python/deburr_wire.py";

/// Every generated file: (path relative to the repository root, content). The contract under
/// `root` is read and its generated blocks replaced.
pub fn outputs(root: &Path) -> Result<Vec<(String, String)>, String> {
    check_table()?;
    let contract = std::fs::read_to_string(root.join(CONTRACT_PATH))
        .map_err(|e| format!("{CONTRACT_PATH}: {e}"))?;
    let mut files = vec![
        (C_HEADER_PATH.to_string(), c_header()),
        (PYTHON_MODULE_PATH.to_string(), python_module()),
        (CONTRACT_PATH.to_string(), splice(&contract)?),
    ];
    for s in STRUCTS {
        files.push((
            format!("{GOLDEN_DIR}/{}.txt", s.snake_name()),
            golden(s).to_text(),
        ));
    }
    Ok(files)
}

/// The generated files under `root` that are missing or differ from [`outputs`], and golden
/// files no struct makes any more, each with what is wrong.
pub fn stale_files(root: &Path) -> Result<Vec<String>, String> {
    let files = outputs(root)?;
    let mut stale = Vec::new();
    for (path, want) in &files {
        match std::fs::read_to_string(root.join(path)) {
            Ok(have) if have == *want => {}
            Ok(have) => stale.push(format!(
                "{path}: differs ({})",
                first_difference(&have, want)
            )),
            Err(e) => stale.push(format!("{path}: {e}")),
        }
    }
    if let Ok(dir) = std::fs::read_dir(root.join(GOLDEN_DIR)) {
        for entry in dir.flatten() {
            let path = format!("{GOLDEN_DIR}/{}", entry.file_name().to_string_lossy());
            if !files.iter().any(|(p, _)| *p == path) {
                stale.push(format!(
                    "{path}: no wire struct makes it any more (remove it)"
                ));
            }
        }
    }
    Ok(stale)
}

fn first_difference(have: &str, want: &str) -> String {
    for (i, (h, w)) in have.lines().zip(want.lines()).enumerate() {
        if h != w {
            return format!("line {}: committed {h:?}, generated {w:?}", i + 1);
        }
    }
    format!(
        "{} lines committed, {} generated",
        have.lines().count(),
        want.lines().count()
    )
}
