//! Renders `bus_types::layout` and the source docs as the Python module
//! python/src/formation_agent/bus.py: a `ctypes.Structure` per payload (with the iceoryx2
//! `type_name()`), the constants, the code enums, the service and node names, and the layout as
//! Rust computes it (`size_of`, `align_of`, `offset_of!`) for the Python tests to check ctypes
//! against. iceoryx2 compares only a payload's name, size and alignment, never its fields, so
//! that table is what catches a field out of place.

use std::fmt::Write as _;

use bus_types::layout::{self, CType, Element, Value};
use bus_types::services::schema_value;

use crate::docs::Docs;
use crate::render::{screaming, REGENERATE};

/// Where the module goes, from the repository root.
pub const PATH: &str = "python/src/formation_agent/bus.py";

/// `text` as the body of a Python string literal in double quotes.
fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '\\' => out.push_str("\\\\"),
            '"' => out.push_str("\\\""),
            '\n' => out.push_str("\\n"),
            c => out.push(c),
        }
    }
    out
}

/// `text` as the inside of a triple-quoted Python string: backslashes escaped, and every quote
/// that a quote follows or that ends the text (so that no `"""` can end the string early).
fn escape_docstring(text: &str) -> String {
    let chars: Vec<char> = text.chars().collect();
    let mut out = String::with_capacity(text.len());
    for (i, &c) in chars.iter().enumerate() {
        match c {
            '\\' => out.push_str("\\\\"),
            '"' if chars.get(i + 1).is_none_or(|n| *n == '"') => out.push_str("\\\""),
            c => out.push(c),
        }
    }
    out
}

/// `text` as a docstring indented by `indent`, wrapped at 100 columns.
fn docstring(out: &mut String, indent: &str, text: &str) {
    let width = 100 - indent.len();
    let mut lines: Vec<String> = Vec::new();
    let mut line = String::new();
    for word in text.split_whitespace() {
        // The first line carries the opening quotes.
        let room = if lines.is_empty() { width - 3 } else { width };
        if !line.is_empty() && line.len() + 1 + word.len() > room {
            lines.push(std::mem::take(&mut line));
        }
        if !line.is_empty() {
            line.push(' ');
        }
        line.push_str(word);
    }
    lines.push(line);
    match lines.as_slice() {
        [one] if one.len() + 6 <= width => {
            writeln!(out, "{indent}\"\"\"{}\"\"\"", escape_docstring(one)).unwrap()
        }
        many => {
            writeln!(out, "{indent}\"\"\"{}", escape_docstring(&many[0])).unwrap();
            for l in &many[1..] {
                writeln!(out, "{indent}{}", escape_docstring(l)).unwrap();
            }
            writeln!(out, "{indent}\"\"\"").unwrap();
        }
    }
}

/// `text` as `#` comment lines indented by `indent`, wrapped at 100 columns.
fn comment(out: &mut String, indent: &str, text: &str) {
    let width = 100 - indent.len() - 2;
    let mut line = String::new();
    for word in text.split_whitespace() {
        if !line.is_empty() && line.len() + 1 + word.len() > width {
            writeln!(out, "{indent}# {line}").unwrap();
            line.clear();
        }
        if !line.is_empty() {
            line.push(' ');
        }
        line.push_str(word);
    }
    if !line.is_empty() {
        writeln!(out, "{indent}# {line}").unwrap();
    }
}

fn py_value(v: Value) -> String {
    match v {
        Value::U32(n) => n.to_string(),
        Value::U64(n) => n.to_string(),
        Value::Count(n) => n.to_string(),
        Value::Str(s) => format!("\"{}\"", escape(s)),
    }
}

/// The ctypes type of a field: `ctypes.c_double * 3`, `ctypes.c_uint8 * REQUEST_HOST`.
fn py_type(c: &CType, len_name: Option<&str>) -> String {
    let e = match c.element {
        Element::U8 => "ctypes.c_uint8".to_string(),
        Element::U32 => "ctypes.c_uint32".to_string(),
        Element::U64 => "ctypes.c_uint64".to_string(),
        Element::F64 => "ctypes.c_double".to_string(),
        Element::Struct(name) => name.to_string(),
    };
    match (c.len, len_name) {
        (Some(_), Some(n)) => format!("{e} * {n}"),
        (Some(n), None) => format!("{e} * {n}"),
        (None, _) => e,
    }
}

/// `formation/{sim}/robot/{id}/share` -> the parameters after `sim`: `["id"]`.
fn placeholders(pattern: &str) -> Vec<&str> {
    pattern
        .split('{')
        .skip(1)
        .filter_map(|s| s.split_once('}').map(|(p, _)| p))
        .filter(|p| *p != "sim")
        .collect()
}

/// A method of `ServiceNames` building `pattern`.
fn name_method(out: &mut String, docs: &Docs, method: &str, pattern: &str) {
    let params = placeholders(pattern);
    let args: String = params.iter().map(|p| format!(", {p}: int")).collect();
    let format_args: String = params.iter().map(|p| format!(", {p}={p}")).collect();
    writeln!(out, "\n    def {method}(self{args}) -> str:").unwrap();
    docstring(out, "        ", docs.of_name(method));
    writeln!(
        out,
        "        return \"{pattern}\".format(sim=self.sim{format_args})"
    )
    .unwrap();
}

/// python/src/formation_agent/bus.py.
pub fn python_module(docs: &Docs) -> String {
    let mut py = String::new();
    let out = &mut py;
    writeln!(
        out,
        "\"\"\"Every message of the formation co-simulation's bus (iceoryx2 0.10.0), bus schema v{}, as\n\
         ctypes structures for agents written in Python. docs/protocol.md says how they are used.\n\
         \n\
         Generated from the Rust crate bus-types (src/layout.rs and the doc comments of src/) by\n\
         \x20   {REGENERATE}\n\
         Do not edit: edit those and regenerate.\n\
         \n\
         iceoryx2 checks only a payload's type name, size and alignment when a service is opened;\n\
         `LAYOUT` holds every field offset as Rust computes it, and the package's tests check each\n\
         structure below against it.\n\
         \"\"\"\n\
         \n\
         import ctypes\n\
         import enum",
        bus_types::SCHEMA_VERSION
    )
    .unwrap();

    writeln!(out, "\n# ---- Constants ----\n").unwrap();
    for c in layout::constants() {
        writeln!(out, "{} = {}", c.name, py_value(c.value)).unwrap();
        docstring(out, "", docs.of_item(c.name));
    }
    writeln!(out, "SCHEMA_VALUE = \"{}\"", schema_value()).unwrap();
    docstring(out, "", docs.of_item("schema_value"));

    writeln!(out, "\n# ---- Codes ----").unwrap();
    for c in layout::codes() {
        let item = docs.of_type(c.name);
        let note = if c.on_bus {
            "a `u32` on the bus"
        } else {
            "a process exit status (`u8`)"
        };
        writeln!(out, "\n\nclass {}(enum.IntEnum):", c.name).unwrap();
        let doc = item.doc.trim_end_matches('.');
        docstring(out, "    ", &format!("{doc}; {note}."));
        for (variant, value) in &c.variants {
            writeln!(out, "\n    {} = {value}", screaming(variant)).unwrap();
            docstring(out, "    ", docs.of_member(c.name, variant));
        }
    }

    writeln!(out, "\n\n# ---- Service and node names ----").unwrap();
    writeln!(
        out,
        "\n\nclass ServiceNames:\n    \"\"\"The names of one simulation's services and nodes, from its `--sim` name.\"\"\"\n\n    \
         def __init__(self, sim: str) -> None:\n        self.sim = sim"
    )
    .unwrap();
    for s in layout::services() {
        name_method(out, docs, s.method, &s.name);
    }
    for (pattern, method) in layout::nodes() {
        name_method(out, docs, method, &pattern);
    }
    writeln!(out, "\n\nSERVICES = (").unwrap();
    comment(
        out,
        "    ",
        "(ServiceNames method, name pattern, payload type name, a slice of it, user header type name or None, has an event service of the same name)",
    );
    let py_bool = |b: bool| if b { "True" } else { "False" };
    for s in layout::services() {
        let header = match &s.header {
            Some(h) => format!("\"{}\"", h.type_name),
            None => "None".to_string(),
        };
        writeln!(
            out,
            "    (\"{}\", \"{}\", \"{}\", {}, {header}, {}),",
            s.method,
            s.name,
            s.payload.type_name,
            py_bool(s.slice),
            py_bool(s.event)
        )
        .unwrap();
    }
    writeln!(out, ")").unwrap();
    docstring(
        out,
        "",
        "Every service of a simulation, as the orchestrator creates them: pub-sub services with the \
         attribute `SCHEMA_KEY` = `SCHEMA_VALUE`; the frame and the commands are slices \
         (`iceoryx2.Slice[...]`), the frame with the user header `FrameHeader`.",
    );

    writeln!(out, "\n# ---- Payloads ----").unwrap();
    for p in layout::payloads() {
        writeln!(out, "\n\nclass {}(ctypes.Structure):", p.name).unwrap();
        docstring(
            out,
            "    ",
            &format!(
                "{} iceoryx2 type name `{}`, {} bytes, alignment {}.",
                docs.of_type(p.name).doc,
                p.type_name,
                p.size,
                p.align
            ),
        );
        writeln!(out, "\n    _fields_ = [").unwrap();
        for f in p.fields {
            comment(out, "        ", docs.of_member(p.name, f.name));
            writeln!(
                out,
                "        (\"{}\", {}),",
                f.name,
                py_type(&f.c, f.len_name)
            )
            .unwrap();
        }
        writeln!(out, "    ]").unwrap();
        writeln!(
            out,
            "\n    @staticmethod\n    def type_name() -> str:\n        \"\"\"The iceoryx2 type name, as Rust's `#[type_name]`.\"\"\"\n        return \"{}\"",
            p.type_name
        )
        .unwrap();
    }

    writeln!(out, "\n\n# ---- The layout as Rust computes it ----\n").unwrap();
    writeln!(out, "LAYOUT = {{").unwrap();
    for p in layout::payloads() {
        writeln!(
            out,
            "    \"{}\": (\"{}\", {}, {}, (",
            p.name, p.type_name, p.size, p.align
        )
        .unwrap();
        for f in p.fields {
            writeln!(out, "        (\"{}\", {}, {}),", f.name, f.offset, f.size).unwrap();
        }
        writeln!(out, "    )),").unwrap();
    }
    writeln!(out, "}}").unwrap();
    docstring(
        out,
        "",
        "Per payload: `(type name, size_of, align_of, ((field, offset_of!, size), ...))`, in \
         bytes, from the Rust types; the structures above must have exactly these.",
    );
    py
}

#[test]
fn placeholders_are_the_parameters_after_sim() {
    assert_eq!(placeholders("formation/{sim}/robot/{id}/share"), ["id"]);
    assert_eq!(placeholders("formation/{sim}/tool/{pid}"), ["pid"]);
    assert!(placeholders("formation/{sim}/commands").is_empty());
    assert_eq!(escape(r#"a "b" \c"#), r#"a \"b\" \\c"#);
    assert_eq!(escape_docstring(r#""a" \ """ b"#), r#""a" \\ \"\"" b"#);
    assert_eq!(escape_docstring(r#"say "hi""#), r#"say "hi\""#);
}
