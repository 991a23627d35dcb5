//! The generated protocol files: the tables of docs/protocol.md (between its `generated`
//! markers), bus-types/include/formation_bus.h and python/src/formation_agent/bus.py are
//! rendered from `bus_types::layout` and the doc comments of bus-types/src. These tests fail
//! when a committed file differs from what the code gives;
//! `UPDATE_PROTOCOL=1 cargo test -p bus-types --test protocol_files` writes them instead. The
//! header is also compiled with the system C compiler, so that its static asserts check every
//! size and offset, and the Python module is loaded by `python3` (when there is one), which
//! checks every ctypes offset, size and alignment against the Rust layout.

mod docs;
mod python;
mod render;

use std::path::{Path, PathBuf};
use std::process::Command;

use docs::Docs;

const BEGIN: &str = "<!-- generated:begin -->";
const END: &str = "<!-- generated:end -->";

fn crate_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn protocol_md() -> PathBuf {
    crate_dir().join("../docs/protocol.md")
}

fn header() -> PathBuf {
    crate_dir().join("include/formation_bus.h")
}

fn python_module() -> PathBuf {
    crate_dir().join("..").join(python::PATH)
}

/// The layout checker the Python package's tests use too.
fn python_checker() -> PathBuf {
    crate_dir().join("../python/tests/check_layout.py")
}

fn docs() -> Docs {
    Docs::read(&crate_dir().join("src"))
}

fn updating() -> bool {
    std::env::var_os("UPDATE_PROTOCOL").is_some_and(|v| v == "1")
}

/// Writes `text` to `path` whole (through a temporary file), so that a test reading it at the
/// same time never sees half of it.
fn write_atomically(path: &Path, text: &str) {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)
            .unwrap_or_else(|e| panic!("cannot create {}: {e}", dir.display()));
    }
    let tmp = path.with_extension(format!("tmp{}", std::process::id()));
    std::fs::write(&tmp, text).unwrap_or_else(|e| panic!("cannot write {}: {e}", tmp.display()));
    std::fs::rename(&tmp, path)
        .unwrap_or_else(|e| panic!("cannot rename {} to {}: {e}", tmp.display(), path.display()));
}

/// The first line where `want` and `got` differ, for the failure message.
fn first_difference(want: &str, got: &str) -> String {
    let (mut w, mut g) = (want.lines(), got.lines());
    for n in 1.. {
        match (w.next(), g.next()) {
            (Some(a), Some(b)) if a == b => continue,
            (None, None) => break,
            (a, b) => {
                return format!(
                    "first difference at line {n}:\n  committed: {}\n  generated: {}",
                    b.unwrap_or("(end of file)"),
                    a.unwrap_or("(end of file)")
                )
            }
        }
    }
    "the files differ only in line endings".into()
}

/// Compares the committed `path` with `want`, or writes `want` there with `UPDATE_PROTOCOL=1`.
fn check_or_update(path: &Path, shown: &str, committed: &str, want: &str) {
    if committed == want {
        return;
    }
    if updating() {
        write_atomically(path, want);
        eprintln!("wrote {shown}");
        return;
    }
    panic!(
        "{shown} is stale: run `{}`\n{}",
        render::REGENERATE,
        first_difference(want, committed)
    );
}

/// `text` with everything between the markers replaced by `generated`.
fn splice(text: &str, generated: &str) -> String {
    let begin = text
        .find(BEGIN)
        .unwrap_or_else(|| panic!("docs/protocol.md has no line `{BEGIN}`"));
    let after_begin = begin + BEGIN.len();
    let end = text[after_begin..]
        .find(END)
        .map(|i| after_begin + i)
        .unwrap_or_else(|| panic!("docs/protocol.md has no line `{END}` after `{BEGIN}`"));
    format!("{}\n{generated}{}", &text[..after_begin], &text[end..])
}

#[test]
fn protocol_md_tables_are_fresh() {
    let path = protocol_md();
    let committed = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    let want = splice(&committed, &render::markdown(&docs()));
    check_or_update(&path, "docs/protocol.md", &committed, &want);
}

#[test]
fn c_header_is_fresh() {
    let path = header();
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    let want = render::c_header(&docs());
    check_or_update(
        &path,
        "bus-types/include/formation_bus.h",
        &committed,
        &want,
    );
}

#[test]
fn python_module_is_fresh() {
    let path = python_module();
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    let want = python::python_module(&docs());
    check_or_update(&path, python::PATH, &committed, &want);
}

/// Runs python/tests/check_layout.py on `module` (the text of a bus.py); `None` when there is
/// no `python3`.
fn check_with_python(module: &str, tag: &str) -> Option<std::process::Output> {
    let dir = std::env::temp_dir().join(format!("formation-bus-py-{}-{tag}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("bus.py");
    std::fs::write(&file, module).unwrap();
    let run = Command::new("python3")
        .arg(python_checker())
        .arg(&file)
        .output();
    let _ = std::fs::remove_dir_all(&dir);
    match run {
        Ok(out) => Some(out),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            println!("note: no `python3` on PATH; bus.py was not checked");
            None
        }
        Err(e) => panic!("cannot run python3: {e}"),
    }
}

/// The Python module as generated has, for every structure, ctypes' size, alignment and field
/// offsets equal to Rust's (which iceoryx2 would not notice otherwise).
#[test]
fn python_mirrors_have_the_rust_layout() {
    let Some(out) = check_with_python(&python::python_module(&docs()), "good") else {
        return;
    };
    assert!(
        out.status.success(),
        "python3 check_layout.py rejects bus.py ({}):\n{}{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The check is live: a module with two fields swapped (same size, so iceoryx2 would accept
/// it) is refused, naming the field.
#[test]
fn python_check_catches_a_misplaced_field() {
    let good = python::python_module(&docs());
    let (a, b) = (
        "        (\"robot\", ctypes.c_uint32),\n",
        "        (\"kind\", ctypes.c_uint32),\n",
    );
    let pair = format!("{a}        # A `CommandKind`.\n{b}");
    assert!(good.contains(&pair), "bus.py has no `{pair}`");
    let bad = good.replace(&pair, &format!("{b}        # The robot's id.\n{a}"));
    let Some(out) = check_with_python(&bad, "bad") else {
        return;
    };
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        !out.status.success() && stdout.contains("Command.robot: offset 12"),
        "check_layout.py accepted swapped fields ({}):\n{stdout}",
        out.status
    );
}

/// Compiles a C file that includes `header` twice with `cc -std=c11 -fsyntax-only`, warnings
/// as errors; `None` when there is no `cc`.
fn compile_with_cc(header: &str, tag: &str) -> Option<std::process::Output> {
    let dir = std::env::temp_dir().join(format!("formation-bus-h-{}-{tag}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("formation_bus.h"), header).unwrap();
    // Included twice: `#pragma once` must hold.
    let program = "#include \"formation_bus.h\"\n#include \"formation_bus.h\"\n\
        int main(void) { FormationCommand c = {0}; c.kind = FORMATION_COMMAND_KIND_HELLO; \
        return (int)c.kind - 1; }\n";
    std::fs::write(dir.join("check.c"), program).unwrap();
    let run = Command::new("cc")
        .args([
            "-std=c11",
            "-Wall",
            "-Wextra",
            "-Wpedantic",
            "-Werror",
            "-fsyntax-only",
        ])
        .arg(dir.join("check.c"))
        .output();
    let _ = std::fs::remove_dir_all(&dir);
    match run {
        Ok(out) => Some(out),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            println!("note: no `cc` on PATH; formation_bus.h was not compiled");
            None
        }
        Err(e) => panic!("cannot run cc: {e}"),
    }
}

/// The header as generated compiles as C11 without a warning, so every `_Static_assert` on a
/// size, alignment and offset holds for the system C compiler.
#[test]
fn c_header_compiles_and_its_static_asserts_hold() {
    let Some(out) = compile_with_cc(&render::c_header(&docs()), "good") else {
        return;
    };
    assert!(
        out.status.success(),
        "cc -std=c11 rejects formation_bus.h ({}):\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The static asserts are live: a header that puts one field elsewhere does not compile.
#[test]
fn c_header_static_asserts_catch_a_misplaced_field() {
    let good = render::c_header(&docs());
    let assert = "offsetof(FormationCommand, kind) == 12";
    assert!(good.contains(assert), "the header has no `{assert}`");
    let bad = good.replace(assert, "offsetof(FormationCommand, kind) == 16");
    let Some(out) = compile_with_cc(&bad, "bad") else {
        return;
    };
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && stderr.contains("FormationCommand.kind: offset"),
        "cc accepted a wrong offset ({}):\n{stderr}",
        out.status
    );
}

/// The layout lists each struct's fields in source order, every field and variant quoted in the
/// files has a doc comment, and the enums' discriminants in the source are the values.
#[test]
fn the_sources_document_every_listed_field_and_code() {
    let docs = docs();
    for p in bus_types::layout::payloads() {
        let item = docs.of_type(p.name);
        let source: Vec<&str> = item.members.iter().map(|(m, _, _)| m.as_str()).collect();
        let listed: Vec<&str> = p.fields.iter().map(|f| f.name).collect();
        assert_eq!(
            listed, source,
            "fields of {} in layout.rs and the payload modules",
            p.name
        );
        assert!(!item.doc.is_empty(), "{} has no doc comment", p.name);
        for (m, d, _) in &item.members {
            assert!(!d.is_empty(), "{}::{m} has no doc comment", p.name);
        }
    }
    for c in bus_types::layout::codes() {
        let item = docs.of_type(c.name);
        let source: Vec<(&str, Option<u64>)> = item
            .members
            .iter()
            .map(|(m, _, v)| (m.as_str(), *v))
            .collect();
        let values: Vec<(&str, Option<u64>)> =
            c.variants.iter().map(|(v, n)| (*v, Some(*n))).collect();
        assert_eq!(values, source, "variants of {} in codes.rs", c.name);
        for (m, d, _) in &item.members {
            assert!(!d.is_empty(), "{}::{m} has no doc comment", c.name);
        }
    }
    for c in bus_types::layout::constants() {
        assert!(
            !docs.of_item(c.name).is_empty(),
            "{} has no doc comment",
            c.name
        );
    }
}

#[test]
fn splicing_keeps_the_prose_around_the_markers() {
    let text = format!("intro\n{BEGIN}\nold\n{END}\noutro\n");
    assert_eq!(
        splice(&text, "new\n"),
        format!("intro\n{BEGIN}\nnew\n{END}\noutro\n")
    );
}
