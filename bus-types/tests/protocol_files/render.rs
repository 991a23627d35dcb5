//! Renders `bus_types::layout` and the source docs as the tables of docs/protocol.md and as the
//! C header include/formation_bus.h.

use std::fmt::Write as _;

use bus_types::layout::{self, CType, Codes, Payload, Value};
use bus_types::services::{
    schema_value, HISTORY_SIZE, MAX_BORROWED_SAMPLES, SAFE_OVERFLOW, SCHEMA_KEY,
};

use crate::docs::Docs;

/// Prefix of every C name.
const C_PREFIX: &str = "Formation";
/// Prefix of every C macro.
const MACRO_PREFIX: &str = "FORMATION_";

/// How to regenerate, as the generated files say.
pub const REGENERATE: &str = "UPDATE_PROTOCOL=1 cargo test -p bus-types --test protocol_files";

/// `RobotMeasurement` -> `ROBOT_MEASUREMENT`, `TimedOut` -> `TIMED_OUT`.
pub fn screaming(camel: &str) -> String {
    let mut out = String::new();
    let mut prev_lower = false;
    for c in camel.chars() {
        if c.is_ascii_uppercase() && prev_lower {
            out.push('_');
        }
        prev_lower = c.is_ascii_lowercase() || c.is_ascii_digit();
        out.push(c.to_ascii_uppercase());
    }
    out
}

fn c_struct(rust: &str) -> String {
    format!("{C_PREFIX}{rust}")
}

fn c_macro(name: &str) -> String {
    format!("{MACRO_PREFIX}{name}")
}

/// The C macro of variant `variant` of code enum `ty`.
fn c_code(ty: &str, variant: &str) -> String {
    c_macro(&format!("{}_{}", screaming(ty), screaming(variant)))
}

/// A Markdown table cell: `|` escaped.
fn cell(s: &str) -> String {
    s.replace('|', "\\|")
}

/// The C type of a field in a Markdown table: `double[3]`.
fn md_type(c: &CType) -> String {
    let e = c.element.c_name(C_PREFIX);
    match c.len {
        Some(n) => format!("{e}[{n}]"),
        None => e,
    }
}

fn yes(b: bool) -> &'static str {
    if b {
        "yes"
    } else {
        "no"
    }
}

fn md_value(v: Value) -> String {
    match v {
        Value::U32(n) => n.to_string(),
        Value::U64(n) => n.to_string(),
        Value::Count(n) => n.to_string(),
        Value::Str(s) => format!("`\"{s}\"`"),
    }
}

/// `text` wrapped at 100 columns, as one Markdown paragraph followed by a blank line.
fn paragraph(out: &mut String, text: &str) {
    let mut line = String::new();
    for word in text.split_whitespace() {
        if !line.is_empty() && line.len() + 1 + word.len() > 100 {
            writeln!(out, "{line}").unwrap();
            line.clear();
        }
        if !line.is_empty() {
            line.push(' ');
        }
        line.push_str(word);
    }
    writeln!(out, "{line}\n").unwrap();
}

/// The services that carry payload `p`: as their payload, a slice of it, or its user header.
fn carriers(p: &Payload) -> Vec<String> {
    layout::services()
        .into_iter()
        .filter_map(|s| {
            if s.header.as_ref().is_some_and(|h| h.name == p.name) {
                Some(format!("`{}` (user header)", s.name))
            } else if s.payload.name == p.name {
                Some(match s.slice {
                    true => format!("`{}` (a slice)", s.name),
                    false => format!("`{}`", s.name),
                })
            } else {
                None
            }
        })
        .collect()
}

/// A limit as the table shows it: a number, or `nodes` (the run's node count).
fn limit(l: bus_types::services::Limit) -> String {
    match l {
        bus_types::services::Limit::Fixed(n) => n.to_string(),
        bus_types::services::Limit::Nodes => "nodes".to_string(),
    }
}

/// The generated part of docs/protocol.md, without the markers.
pub fn markdown(docs: &Docs) -> String {
    let mut md = String::new();
    let w = &mut md;
    writeln!(
        w,
        "<!-- Generated from bus-types (src/layout.rs and the doc comments of src/) by\n     `{REGENERATE}`: edit those, not this. -->\n"
    )
    .unwrap();

    writeln!(w, "### Constants\n").unwrap();
    writeln!(w, "| constant | C macro | value | meaning |").unwrap();
    writeln!(w, "|---|---|---:|---|").unwrap();
    for c in layout::constants() {
        writeln!(
            w,
            "| `{}` | `{}` | {} | {} |",
            c.name,
            c_macro(c.name),
            md_value(c.value),
            cell(docs.of_item(c.name))
        )
        .unwrap();
    }

    writeln!(w, "\n### Services\n").unwrap();
    let text = format!(
        "`{{sim}}` is the simulation name, `{{id}}` a robot id. Each name is a publish-subscribe \
         service, created by the orchestrator with the attribute `{SCHEMA_KEY}` = `\"{}\"` \
         (every opener requires it), no user header (`()`: 0 bytes, alignment 1) unless the \
         table names one, `max_nodes` *nodes*, `subscriber_max_borrowed_samples` \
         {MAX_BORROWED_SAMPLES}, `history_size` {HISTORY_SIZE} and safe overflow {}. *nodes* is \
         the run's node count, fixed when the orchestrator creates the services: its agent \
         processes + `SYSTEM_NODES` + `MAX_TOOLS` + `MAX_VIEWERS` (a run holds robot ids 0 to \
         `robots - 1`, `spawn --max-robots`; by default the scenario's robots and room for joins, \
         at least `DEFAULT_ROBOTS`). A *slice* payload is an array of the payload type whose \
         length the publisher sets per sample (iceoryx2 `[T]`; the type details name the \
         element). Where *event* says yes, an event service of the same name (*nodes* \
         notifiers, listeners and nodes; no attributes) carries the wake-ups of block mode. \
         *publishers* and *subscribers* are the most ports at once, *buffer* the samples a \
         subscriber queues per publisher.",
        schema_value(),
        if SAFE_OVERFLOW {
            "on (a full subscriber queue drops its oldest sample)"
        } else {
            "off"
        }
    );
    paragraph(w, &text);
    writeln!(
        w,
        "| service | payload type name | size | align | slice | user header | event | publishers | subscribers | buffer | what |"
    )
    .unwrap();
    writeln!(w, "|---|---|---:|---:|---|---|---|---:|---:|---:|---|").unwrap();
    for s in layout::services() {
        let header = match &s.header {
            Some(h) => format!("`{}` ({} bytes)", h.type_name, h.size),
            None => "-".to_string(),
        };
        writeln!(
            w,
            "| `{}` | `{}` | {} | {} | {} | {header} | {} | {} | {} | {} | {} |",
            s.name,
            s.payload.type_name,
            s.payload.size,
            s.payload.align,
            yes(s.slice),
            yes(s.event),
            limit(s.qos.publishers),
            limit(s.qos.subscribers),
            s.qos.buffer,
            cell(docs.of_name(s.method))
        )
        .unwrap();
    }
    writeln!(w, "\n| node | name |").unwrap();
    writeln!(w, "|---|---|").unwrap();
    for (name, method) in layout::nodes() {
        writeln!(w, "| `{name}` | {} |", cell(docs.of_name(method))).unwrap();
    }

    writeln!(w, "\n### Payloads\n").unwrap();
    paragraph(
        w,
        "Little-endian, naturally aligned, no implicit padding (`_pad` fields are explicit and 0). \
         Offsets and sizes in bytes.",
    );
    for p in layout::payloads() {
        writeln!(w, "#### `{}`\n", p.name).unwrap();
        paragraph(w, &docs.of_type(p.name).doc);
        let on = carriers(&p);
        let on = if on.is_empty() {
            "not sent alone".to_string()
        } else {
            format!("on {}", on.join(", "))
        };
        let text = format!(
            "Type name `{}`, {} bytes, alignment {}, C `{}`; {on}.",
            p.type_name,
            p.size,
            p.align,
            c_struct(p.name)
        );
        paragraph(w, &text);
        writeln!(w, "| offset | size | field | C type | meaning |").unwrap();
        writeln!(w, "|---:|---:|---|---|---|").unwrap();
        for f in p.fields {
            writeln!(
                w,
                "| {} | {} | `{}` | `{}` | {} |",
                f.offset,
                f.size,
                f.name,
                md_type(&f.c),
                cell(docs.of_member(p.name, f.name))
            )
            .unwrap();
        }
        writeln!(w).unwrap();
    }

    writeln!(w, "### Codes\n").unwrap();
    for c in layout::codes() {
        let (ty, note) = if c.on_bus {
            ("u32", "on the bus")
        } else {
            ("u8", "exit status")
        };
        writeln!(w, "#### `{}` ({ty}, {note})\n", c.name).unwrap();
        paragraph(w, &docs.of_type(c.name).doc);
        writeln!(w, "| value | variant | C macro | meaning |").unwrap();
        writeln!(w, "|---:|---|---|---|").unwrap();
        for (variant, value) in &c.variants {
            writeln!(
                w,
                "| {value} | `{variant}` | `{}` | {} |",
                c_code(c.name, variant),
                cell(docs.of_member(c.name, variant))
            )
            .unwrap();
        }
        writeln!(w).unwrap();
    }
    md.trim_end().to_string() + "\n"
}

/// `text` as a C comment indented by `indent`, wrapped at 100 columns.
fn c_comment(out: &mut String, indent: &str, text: &str) {
    let text = text.replace("*/", "* /");
    let width = 100 - indent.len() - 3;
    let mut lines: Vec<String> = Vec::new();
    let mut line = String::new();
    for word in text.split_whitespace() {
        if !line.is_empty() && line.len() + 1 + word.len() > width {
            lines.push(std::mem::take(&mut line));
        }
        if !line.is_empty() {
            line.push(' ');
        }
        line.push_str(word);
    }
    if !line.is_empty() {
        lines.push(line);
    }
    match lines.as_slice() {
        [] => {}
        [one] => writeln!(out, "{indent}/* {one} */").unwrap(),
        many => {
            writeln!(out, "{indent}/* {}", many[0]).unwrap();
            for l in &many[1..] {
                writeln!(out, "{indent} * {l}").unwrap();
            }
            writeln!(out, "{indent} */").unwrap();
        }
    }
}

fn c_value(v: Value) -> String {
    match v {
        Value::U32(n) => format!("UINT32_C({n})"),
        Value::U64(n) => format!("UINT64_C({n})"),
        Value::Count(n) => n.to_string(),
        Value::Str(s) => format!("\"{s}\""),
    }
}

/// `formation/{sim}/robot/{id}/share` -> `formation/%s/robot/%u/share`.
fn printf_pattern(name: &str) -> String {
    name.replace("{sim}", "%s")
        .replace("{id}", "%u")
        .replace("{pid}", "%u")
}

fn c_codes(out: &mut String, docs: &Docs, c: &Codes) {
    let item = docs.of_type(c.name);
    c_comment(out, "", &format!("{}: {}", c.name, item.doc));
    for (variant, value) in &c.variants {
        c_comment(out, "", docs.of_member(c.name, variant));
        let v = if c.on_bus {
            format!("UINT32_C({value})")
        } else {
            value.to_string()
        };
        writeln!(out, "#define {} {v}", c_code(c.name, variant)).unwrap();
    }
    writeln!(out).unwrap();
}

/// include/formation_bus.h.
pub fn c_header(docs: &Docs) -> String {
    let mut h = String::new();
    let out = &mut h;
    writeln!(
        out,
        "/* formation_bus.h: every message of the formation co-simulation's bus (iceoryx2 0.10.0),\n \
         * bus schema v{}, for agents and tools written in C. docs/protocol.md says how they are used.\n \
         *\n \
         * Generated from the Rust crate bus-types (src/layout.rs and the doc comments of src/) by\n \
         *   {REGENERATE}\n \
         * Do not edit: edit those and regenerate. */",
        bus_types::SCHEMA_VERSION
    )
    .unwrap();
    writeln!(
        out,
        "#pragma once\n\n#include <stddef.h>\n#include <stdint.h>\n"
    )
    .unwrap();

    writeln!(out, "/* ---- Constants ---- */\n").unwrap();
    for c in layout::constants() {
        c_comment(out, "", docs.of_item(c.name));
        writeln!(out, "#define {} {}", c_macro(c.name), c_value(c.value)).unwrap();
    }
    c_comment(out, "", docs.of_item("schema_value"));
    writeln!(
        out,
        "#define {} \"{}\"",
        c_macro("SCHEMA_VALUE"),
        schema_value()
    )
    .unwrap();

    writeln!(
        out,
        "\n/* ---- Service and node names: printf formats, %s the simulation name, %u a robot id\n \
         * (or a pid) ---- */\n"
    )
    .unwrap();
    for s in layout::services() {
        c_comment(out, "", docs.of_name(s.method));
        writeln!(
            out,
            "#define {} \"{}\"",
            c_macro(&format!("SERVICE_{}", s.method.to_ascii_uppercase())),
            printf_pattern(&s.name)
        )
        .unwrap();
    }
    for (name, method) in layout::nodes() {
        c_comment(out, "", docs.of_name(method));
        let role = method.trim_end_matches("_node").to_ascii_uppercase();
        writeln!(
            out,
            "#define {} \"{}\"",
            c_macro(&format!("NODE_{role}")),
            printf_pattern(&name)
        )
        .unwrap();
    }

    writeln!(out, "\n/* ---- Codes ---- */\n").unwrap();
    for c in layout::codes() {
        c_codes(out, docs, &c);
    }

    writeln!(out, "/* ---- Payloads ---- */").unwrap();
    for p in layout::payloads() {
        let name = c_struct(p.name);
        writeln!(out).unwrap();
        c_comment(
            out,
            "",
            &format!(
                "{} iceoryx2 type name \"{}\", {} bytes, alignment {}.",
                docs.of_type(p.name).doc,
                p.type_name,
                p.size,
                p.align
            ),
        );
        writeln!(
            out,
            "#define {} \"{}\"",
            c_macro(&format!("{}_TYPE_NAME", screaming(p.name))),
            p.type_name
        )
        .unwrap();
        writeln!(out, "typedef struct {name} {{").unwrap();
        for f in p.fields {
            c_comment(out, "    ", docs.of_member(p.name, f.name));
            let e = f.c.element.c_name(C_PREFIX);
            let dims = match (f.c.len, f.len_name) {
                (Some(_), Some(n)) => format!("[{}]", c_macro(n)),
                (Some(n), None) => format!("[{n}]"),
                (None, _) => String::new(),
            };
            writeln!(out, "    {e} {}{dims};", f.name).unwrap();
        }
        writeln!(out, "}} {name};").unwrap();
        writeln!(
            out,
            "_Static_assert(sizeof({name}) == {}, \"{name}: size\");",
            p.size
        )
        .unwrap();
        writeln!(
            out,
            "_Static_assert(_Alignof({name}) == {}, \"{name}: alignment\");",
            p.align
        )
        .unwrap();
        for f in p.fields {
            writeln!(
                out,
                "_Static_assert(offsetof({name}, {f}) == {}, \"{name}.{f}: offset\");",
                f.offset,
                f = f.name
            )
            .unwrap();
            writeln!(
                out,
                "_Static_assert(sizeof((({name} *)0)->{f}) == {}, \"{name}.{f}: size\");",
                f.size,
                f = f.name
            )
            .unwrap();
        }
    }
    h
}

#[test]
fn camel_case_becomes_screaming_snake_case() {
    assert_eq!(screaming("RobotMeasurement"), "ROBOT_MEASUREMENT");
    assert_eq!(screaming("TimedOut"), "TIMED_OUT");
    assert_eq!(screaming("Ok"), "OK");
    assert_eq!(
        c_code("OrchestratorExit", "SimNameInUse"),
        "FORMATION_ORCHESTRATOR_EXIT_SIM_NAME_IN_USE"
    );
    assert_eq!(
        printf_pattern("formation/{sim}/robot/{id}/share"),
        "formation/%s/robot/%u/share"
    );
}
