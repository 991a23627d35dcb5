"""Checks a generated bus.py: every ctypes structure must have the type name, size, alignment,
field order, field offsets and field sizes of the Rust layout (its `LAYOUT` table, written by the
generator from `size_of`, `align_of` and `offset_of!`).

iceoryx2 compares only a payload's type name, size and alignment when a service is opened, so a
field out of place would otherwise go unnoticed. Standalone (plain `python3`, no iceoryx2, no
pytest) so that the Rust test that generates bus.py can run it:

    python3 python/tests/check_layout.py python/src/formation_agent/bus.py

prints one line per mismatch and exits 1 if there is any.
"""

import ctypes
import importlib.util
import sys
from pathlib import Path
from types import ModuleType


def load(path: Path) -> ModuleType:
    """The module in file `path`."""
    spec = importlib.util.spec_from_file_location("formation_bus_under_check", path)
    assert spec is not None and spec.loader is not None, f"cannot load {path}"
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def mismatches(bus: ModuleType) -> list[str]:
    """Every way the structures of `bus` differ from its `LAYOUT`, one line each."""
    bad = []
    for name, (type_name, size, align, fields) in bus.LAYOUT.items():
        cls = getattr(bus, name, None)
        if cls is None:
            bad.append(f"{name}: no such structure")
            continue
        if cls.type_name() != type_name:
            bad.append(f"{name}: type name {cls.type_name()!r} in ctypes, {type_name!r} in Rust")
        if ctypes.sizeof(cls) != size:
            bad.append(f"{name}: size {ctypes.sizeof(cls)} in ctypes, {size} in Rust")
        if ctypes.alignment(cls) != align:
            bad.append(f"{name}: alignment {ctypes.alignment(cls)} in ctypes, {align} in Rust")
        ours = [f[0] for f in cls._fields_]
        theirs = [f[0] for f in fields]
        if sorted(ours) != sorted(theirs):
            bad.append(f"{name}: fields {ours} in ctypes, {theirs} in Rust")
        for field, offset, field_size in fields:
            descriptor = getattr(cls, field, None)
            if descriptor is None:
                continue
            if descriptor.offset != offset:
                bad.append(
                    f"{name}.{field}: offset {descriptor.offset} in ctypes, {offset} in Rust"
                )
            if descriptor.size != field_size:
                bad.append(
                    f"{name}.{field}: size {descriptor.size} in ctypes, {field_size} in Rust"
                )
    return bad


def main(argv: list[str]) -> int:
    """Checks the module named on the command line."""
    if len(argv) != 2:
        print(f"usage: {argv[0]} PATH/TO/bus.py", file=sys.stderr)
        return 2
    bad = mismatches(load(Path(argv[1])))
    for line in bad:
        print(line)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
