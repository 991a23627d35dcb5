"""The ctypes mirrors of formation_agent.bus against the Rust layout.

iceoryx2 compares only a payload's type name, size and alignment when a service is opened, so a
field out of place would go unnoticed: every offset is checked here, twice. Against the `LAYOUT`
table the generator writes from `size_of`, `align_of` and `offset_of!`, and against the tables of
docs/protocol.md (rendered from the same Rust description by another renderer), so that a
hand-edited bus.py or a renderer bug in either shows.
"""

import ctypes
import re

import pytest

from formation_agent import bus

import check_layout
from support import REPO

PROTOCOL_MD = REPO / "docs" / "protocol.md"


def test_every_structure_has_the_rust_layout():
    assert check_layout.mismatches(bus) == []


def test_a_swapped_field_is_caught(monkeypatch):
    class Swapped(ctypes.Structure):
        _fields_ = [(n, t) for n, t in bus.Share._fields_]
        _fields_[1], _fields_[2] = _fields_[2], _fields_[1]

        @staticmethod
        def type_name():
            return "formation::Share"

    monkeypatch.setattr(bus, "Share", Swapped)
    assert check_layout.mismatches(bus) == [
        "Share.robot: offset 12 in ctypes, 8 in Rust",
        "Share._pad: offset 8 in ctypes, 12 in Rust",
    ]


def protocol_tables():
    """`{struct: (type name, size, align, [(offset, size, field)])}` from docs/protocol.md."""
    if not PROTOCOL_MD.exists():
        pytest.skip(f"no {PROTOCOL_MD} (the package is tested outside its repository)")
    text = PROTOCOL_MD.read_text()
    tables = {}
    for m in re.finditer(r"^#### `(\w+)`\n\n(.*?)(?=^#### |^### |\Z)", text, re.S | re.M):
        name, body = m.group(1), m.group(2)
        head = re.search(
            r"Type name `([^`]+)`, (\d+) bytes, alignment (\d+)", body.replace("\n", " ")
        )
        if head is None:
            continue  # a code table
        rows = re.findall(r"^\| (\d+) \| (\d+) \| `(\w+)` \|", body, re.M)
        tables[name] = (
            head.group(1),
            int(head.group(2)),
            int(head.group(3)),
            [(int(o), int(s), f) for o, s, f in rows],
        )
    return tables


def test_every_structure_matches_docs_protocol_md():
    tables = protocol_tables()
    assert set(tables) == set(bus.LAYOUT), "payloads in docs/protocol.md and bus.py"
    for name, (type_name, size, align, rows) in tables.items():
        cls = getattr(bus, name)
        assert (cls.type_name(), ctypes.sizeof(cls), ctypes.alignment(cls)) == (
            type_name,
            size,
            align,
        ), name
        assert [f[0] for f in cls._fields_] == [r[2] for r in rows], f"{name}: field order"
        for offset, field_size, field in rows:
            d = getattr(cls, field)
            assert (d.offset, d.size) == (offset, field_size), f"{name}.{field}"


def test_constants_and_codes_match_docs_protocol_md():
    if not PROTOCOL_MD.exists():
        pytest.skip(f"no {PROTOCOL_MD}")
    text = PROTOCOL_MD.read_text()
    constants = re.findall(r"^\| `([A-Z_]+)` \| `FORMATION_\w+` \| ([^|]+) \|", text, re.M)
    assert len(constants) >= 9, f"constants found in docs/protocol.md: {constants}"
    for name, value in constants:
        value = value.strip()
        want = value[2:-2] if value.startswith('`"') else int(value)
        assert getattr(bus, name) == want, name
    codes = re.findall(r"^\| (\d+) \| `(\w+)` \| `FORMATION_([A-Z_]+)` \|", text, re.M)
    assert codes, "no code tables in docs/protocol.md"
    enums = [
        getattr(bus, n)
        for n in dir(bus)
        if isinstance(getattr(bus, n), type)
        and issubclass(getattr(bus, n), bus.enum.IntEnum)
        and getattr(bus, n) is not bus.enum.IntEnum
    ]
    by_macro = {}
    for e in enums:
        prefix = re.sub(r"(?<=[a-z0-9])(?=[A-Z])", "_", e.__name__).upper()
        for member in e:
            by_macro[f"{prefix}_{member.name}"] = int(member)
    for value, _variant, macro in codes:
        assert by_macro.get(macro) == int(value), macro


def test_service_names_are_the_documented_patterns():
    n = bus.ServiceNames("s1")
    assert n.share(3) == "formation/s1/robot/3/share"
    assert n.agent_node(2) == "formation/s1/robot/2"
    for method, pattern, type_name, _slice, _header, _event in bus.SERVICES:
        args = (7,) if "{id}" in pattern else ()
        assert getattr(n, method)(*args) == pattern.format(sim="s1", id=7)
        assert any(getattr(bus, p).type_name() == type_name for p in bus.LAYOUT)
