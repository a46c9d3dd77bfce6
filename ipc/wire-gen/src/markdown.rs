//! The generated parts of `docs/controller-contract.md`: the QoS table of both services, the
//! field tables of the wire structs, the codes, and every constant, spliced between
//! `<!-- BEGIN deburr-wire-gen NAME -->` and `<!-- END deburr-wire-gen NAME -->` markers so
//! that the numbers in the contract are the crate's, checked like the other generated files.

use std::fmt::Write as _;

use crate::{c::c_type, plain_doc, sections, snake, Const, Scalar, Struct, Value, ENUMS, STRUCTS};

/// The contract, relative to the repository root.
pub const CONTRACT_PATH: &str = "docs/controller-contract.md";

fn find_const(name: &str) -> Const {
    sections()
        .into_iter()
        .flat_map(|s| s.consts)
        .find(|c| c.name == name)
        .unwrap_or_else(|| panic!("no constant {name}"))
}

fn shown(v: Value) -> String {
    match v {
        Value::U32(v) => v.to_string(),
        Value::U64(v) => v.to_string(),
        Value::Usize(v) => v.to_string(),
        Value::Bool(b) => if b { "yes" } else { "no" }.to_string(),
        Value::Str(s) => format!("`{s}`"),
    }
}

fn value(name: &str) -> String {
    shown(find_const(name).value)
}

fn one_line(doc: &str) -> String {
    plain_doc(doc)
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
        .replace('|', "\\|")
}

fn find_struct(name: &str) -> &'static Struct {
    STRUCTS
        .iter()
        .find(|s| s.rust_name == name)
        .unwrap_or_else(|| panic!("no wire struct {name}"))
}

/// The QoS table of both services.
fn services() -> String {
    let sp = find_struct("Setpoint");
    let fb = find_struct("ControllerFeedback");
    let rows: [(&str, String, String); 13] = [
        (
            "service name",
            format!(
                "`<namespace>/{}`",
                value("SETPOINTS_SUFFIX").trim_matches('`')
            ),
            format!(
                "`<namespace>/{}`",
                value("FEEDBACK_SUFFIX").trim_matches('`')
            ),
        ),
        (
            "payload type name",
            format!("`{}`", (sp.type_name)()),
            format!("`{}`", (fb.type_name)()),
        ),
        (
            "payload size, alignment (bytes)",
            format!("{}, {}", sp.size, sp.align),
            format!("{}, {}", fb.size, fb.align),
        ),
        (
            "user header",
            "none (`()`, 0 bytes)".into(),
            "none (`()`, 0 bytes)".into(),
        ),
        (
            "max publishers",
            format!("{} (the planner)", value("SETPOINT_MAX_PUBLISHERS")),
            format!("{} (the controller)", value("FEEDBACK_MAX_PUBLISHERS")),
        ),
        (
            "max subscribers",
            format!("{} (the controller)", value("SETPOINT_MAX_SUBSCRIBERS")),
            format!(
                "{} (the planner and observers)",
                value("MAX_FEEDBACK_SUBSCRIBERS")
            ),
        ),
        (
            "subscriber buffer (service limit and each subscriber's `buffer_size`)",
            format!(
                "= the lookahead, exactly (`--lookahead`, default {}, 1 to {})",
                value("DEFAULT_LOOKAHEAD"),
                value("MAX_LOOKAHEAD")
            ),
            value("FEEDBACK_SUBSCRIBER_BUFFER_SIZE"),
        ),
        (
            "history size",
            value("SETPOINT_HISTORY_SIZE"),
            format!(
                "{} (a subscriber requests it: `history_request({})`)",
                value("FEEDBACK_HISTORY_SIZE"),
                value("FEEDBACK_HISTORY_SIZE")
            ),
        ),
        (
            "subscriber max borrowed samples",
            value("SETPOINT_SUBSCRIBER_MAX_BORROWED_SAMPLES"),
            value("FEEDBACK_SUBSCRIBER_MAX_BORROWED_SAMPLES"),
        ),
        (
            "safe overflow",
            format!(
                "{} (a full buffer makes the planner wait)",
                value("SETPOINT_SAFE_OVERFLOW")
            ),
            format!(
                "{} (a newer feedback replaces an unread one)",
                value("FEEDBACK_SAFE_OVERFLOW")
            ),
        ),
        (
            "max nodes",
            value("MAX_NODES_PER_SERVICE"),
            value("MAX_NODES_PER_SERVICE"),
        ),
        (
            "publisher max loaned samples",
            value("PUBLISHER_MAX_LOANED_SAMPLES"),
            value("PUBLISHER_MAX_LOANED_SAMPLES"),
        ),
        (
            "publisher backpressure",
            format!(
                "{}, bounded by the planner (it notices a controller that died)",
                value("SETPOINT_BACKPRESSURE")
            ),
            format!("{} (never waits)", value("FEEDBACK_BACKPRESSURE")),
        ),
    ];
    let mut t = String::from("| | setpoints | feedback |\n|---|---|---|\n");
    for (what, a, b) in rows {
        writeln!(t, "| {what} | {a} | {b} |").unwrap();
    }
    write!(
        t,
        "\nBoth: iceoryx2 {}, the inter-process service type, namespace default {}, the iceoryx2 prefix of the config unless `${}` replaces it.\n",
        value("ICEORYX2_VERSION").trim_matches('`'),
        value("DEFAULT_NAMESPACE"),
        value("PREFIX_ENV_VAR").trim_matches('`'),
    )
    .unwrap();
    t
}

fn c_field_type(scalar: Scalar, len: Option<usize>) -> String {
    let base = match scalar {
        Scalar::U32 => "uint32_t",
        Scalar::U64 => "uint64_t",
        Scalar::F64 => "double",
    };
    len.map_or(base.to_string(), |n| format!("{base}[{n}]"))
}

/// The field tables of every wire struct, and the code tables.
fn layout() -> String {
    let mut t = String::new();
    for s in STRUCTS {
        writeln!(
            t,
            "**`{}`** (`{}`, C `{}`, Python `deburr_wire.{}`): {} bytes, alignment {}, no padding.\n",
            s.rust_name,
            (s.type_name)(),
            c_type(s),
            s.rust_name,
            s.size,
            s.align
        )
        .unwrap();
        t.push_str("| offset | size | type | field | meaning |\n|---:|---:|---|---|---|\n");
        for f in s.fields {
            writeln!(
                t,
                "| {} | {} | `{}` | `{}` | {} |",
                f.offset,
                f.size,
                c_field_type(f.scalar, f.len),
                f.name,
                one_line(f.doc)
            )
            .unwrap();
        }
        t.push('\n');
    }
    for e in ENUMS {
        let prefix = snake(e.rust_name).to_uppercase();
        writeln!(t, "**`{}`**: {}\n", e.rust_name, one_line(e.doc)).unwrap();
        t.push_str("| code | C | Python | meaning |\n|---:|---|---|---|\n");
        for v in e.variants {
            let name = snake(v.name).to_uppercase();
            writeln!(
                t,
                "| {} | `DEBURR_{prefix}_{name}` | `{}.{name}` | {} |",
                v.value,
                e.rust_name,
                one_line(v.doc)
            )
            .unwrap();
        }
        t.push('\n');
    }
    t.trim_end().to_string() + "\n"
}

/// Every constant of the generated files.
fn constants() -> String {
    let mut t = String::from(
        "| C `DEBURR_…` / Python `deburr_wire.…` | value | meaning |\n|---|---|---|\n",
    );
    for section in sections() {
        for c in section.consts {
            let v = match c.value {
                Value::Bool(b) => {
                    format!("{} (`{}`)", u8::from(b), if b { "True" } else { "False" })
                }
                other => shown(other),
            };
            writeln!(t, "| `{}` | {v} | {} |", c.name, one_line(c.doc)).unwrap();
        }
    }
    t
}

/// The generated blocks, by marker name.
pub fn blocks() -> Vec<(&'static str, String)> {
    vec![
        ("services", services()),
        ("layout", layout()),
        ("constants", constants()),
    ]
}

/// `doc` with every generated block replaced by what the generator makes now; an error names a
/// marker that is missing.
pub fn splice(doc: &str) -> Result<String, String> {
    let mut out = doc.to_string();
    for (name, content) in blocks() {
        let begin = format!("<!-- BEGIN deburr-wire-gen {name} -->\n");
        let end = format!("<!-- END deburr-wire-gen {name} -->");
        let (Some(b), Some(e)) = (out.find(&begin), out.find(&end)) else {
            return Err(format!(
                "{CONTRACT_PATH}: the markers `{}` and `{end}` of the generated block {name} are missing",
                begin.trim_end()
            ));
        };
        if e < b {
            return Err(format!(
                "{CONTRACT_PATH}: block {name} ends before it begins"
            ));
        }
        out = format!("{}{begin}{content}{}", &out[..b], &out[e..]);
    }
    Ok(out)
}
