"""`--log-format parquet`: the same run in both formats, the Parquet logs read with pyarrow, hold
the CSV logs' numbers bit for bit, integers as unsigned integers and nulls where a CSV cell is
empty."""

import math
import struct
import subprocess

import pytest

from support import ORCHESTRATOR, need_binaries, read_csv

pq = pytest.importorskip("pyarrow.parquet")
pa = pytest.importorskip("pyarrow")

INTEGERS = {"tick", "robot", "leader", "sent_tick", "age_ticks"}


def simulate(out, *flags):
    need_binaries()
    done = subprocess.run(
        [
            str(ORCHESTRATOR),
            "simulate",
            "--robots",
            "4",
            "--formation",
            "wedge",
            "--duration",
            "2",
            "--link-delay",
            "2",
            "--out",
            str(out),
            *flags,
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr


def bits(x: float) -> bytes:
    return struct.pack("<d", x)


@pytest.mark.parametrize("log", ["trajectory", "adaptation", "link"])
def test_parquet_logs_hold_the_csv_numbers_bit_for_bit(tmp_path, log):
    simulate(tmp_path / "csv")
    simulate(tmp_path / "pq", "--log-format", "parquet")
    rows = read_csv(tmp_path / "csv" / f"{log}.csv")
    parts = sorted((tmp_path / "pq" / f"{log}.parquet").glob("part-*.parquet"))
    assert parts, f"no part in {log}.parquet"
    table = pa.concat_tables([pq.read_table(p) for p in parts])
    assert table.column_names == list(rows[0].keys())
    assert table.num_rows == len(rows)
    for name in table.column_names:
        ty = table.schema.field(name).type
        if name in INTEGERS:
            assert ty in (pa.uint64(), pa.uint32()), f"{name}: {ty}"
        else:
            assert ty == pa.float64(), f"{name}: {ty}"
    nulls = 0
    for name, column in zip(table.column_names, table.columns):
        values = column.to_pylist()
        for i, (row, v) in enumerate(zip(rows, values)):
            text = row[name]
            if text == "":
                assert v is None, f"{log} row {i} {name}: {v!r} for an empty cell"
                nulls += 1
            elif name in INTEGERS:
                assert v == int(text), f"{log} row {i} {name}"
            else:
                assert v is not None and math.isfinite(v)
                assert bits(v) == bits(float(text)), f"{log} row {i} {name}: {v!r} != {text}"
    if log == "trajectory":
        assert nulls > 0, "the leader's sep_err and bearing_err are nulls"
    # The directory reads as one table too, in part order.
    whole = pq.read_table(tmp_path / "pq" / f"{log}.parquet")
    assert whole.column("tick").to_pylist() == table.column("tick").to_pylist()
