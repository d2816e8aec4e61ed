"""Issue 12, class 8: every error is one line that names the file, in plain words.

A file name with a newline is quoted (the line stays one line); a YAML error is one line,
not a caret drawing; no numpy repr (``np.float64(0.5)``) reaches a message; a CSV with an
extra text column (a ``frame_id``) is read, the column ignored with a note; a text value in
a column that is read, an incomplete quaternion or a column named twice is one line naming
the column.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from controller.errors import InputError, ParameterError
from flightlog.errors import LogFormatError, MissingStreamError, OutputError
from tests.hostile import damage as D
from tests.hostile.harness import (
    assert_clean_failure,
)


@pytest.fixture(scope="module")
def table() -> pd.DataFrame:
    return D.canonical_table(rate=200.0)


@pytest.mark.parametrize("exists", [True, False], ids=["bad-csv", "missing"])
def test_a_file_name_with_a_newline_is_quoted(
    table: pd.DataFrame, tmp_path: Path, exists: bool
) -> None:
    bad = tmp_path / "throw\nday 2.csv"
    if exists:
        table.drop(columns=["gyro_z"]).to_csv(bad, index=False)
    result = D.run_unchanged(["info", str(bad)], tmp_path)
    assert result.code != 0
    lines = result.lines()
    assert len(lines) == 1, result.stderr
    assert repr(str(bad)) in lines[0]  # quoted, with the newline escaped


def test_a_yaml_error_is_one_line(tmp_path: Path) -> None:
    from flightlog.writers.rosbag import Ros2BagWriter

    bag = Ros2BagWriter("sqlite3").write(D.throw_log(), tmp_path / "bag")
    meta = bag / "metadata.yaml"
    meta.write_text(meta.read_text().replace("  message_count: ", "  message_count: [", 1))
    result = D.run_unchanged(["info", str(bag)], tmp_path)
    assert_clean_failure(result, names=bag, reason="metadata.yaml")
    line = result.lines()[0]
    assert "^" not in result.stderr and "<unicode string>" not in line
    assert "(line " in line and ", column " in line


def test_an_extra_text_column_is_ignored_with_a_note(table: pd.DataFrame, tmp_path: Path) -> None:
    plain = tmp_path / "plain.csv"
    table.to_csv(plain, index=False)
    extra = tmp_path / "extra.csv"
    table.assign(frame_id="base_link", note="hand").to_csv(extra, index=False)
    a = json.loads(D.run_unchanged(["info", str(plain), "--json"], tmp_path).stdout)
    b = json.loads(D.run_unchanged(["info", str(extra), "--json"], tmp_path).stdout)
    assert [s["count"] for s in a["streams"]] == [s["count"] for s in b["streams"]]
    assert [s["columns"] for s in a["streams"]] == [s["columns"] for s in b["streams"]]
    note = "column(s) not used by the canonical CSV reader, ignored: frame_id (text), note (text)"
    assert note in b["warnings"]
    result = D.run_unchanged(["replay", str(extra)], tmp_path)
    assert result.code == 0, result.stderr


def test_a_text_value_in_a_used_column(table: pd.DataFrame, tmp_path: Path) -> None:
    df = table.astype({"gyro_y": object})
    df.loc[7, "gyro_y"] = "n/a?"
    bad = tmp_path / "bad.csv"
    df.to_csv(bad, index=False)
    result = D.run_unchanged(["info", str(bad)], tmp_path)
    assert_clean_failure(result, names=bad, reason="column 'gyro_y' at data row 8 holds 'n/a?'")


def test_an_incomplete_quaternion(table: pd.DataFrame, tmp_path: Path) -> None:
    bad = tmp_path / "bad.csv"
    table.drop(columns=["q_y"]).to_csv(bad, index=False)
    result = D.run_unchanged(["info", str(bad)], tmp_path)
    assert_clean_failure(result, names=bad, reason="incomplete quaternion: column(s) q_y missing")


def test_a_column_named_twice(table: pd.DataFrame, tmp_path: Path) -> None:
    bad = tmp_path / "bad.csv"
    table.rename(columns={"q_y": "t"}).to_csv(bad, index=False)
    result = D.run_unchanged(["info", str(bad)], tmp_path)
    assert_clean_failure(result, names=bad, reason="column(s) 't' appear twice")


@pytest.mark.parametrize(
    "make",
    [
        lambda v: ParameterError("gains.kp", f"must be >= 0, got {v!r}"),
        lambda v: InputError("acc", 3, f"got {v!r}"),
        lambda v: LogFormatError("a.csv", f"time {v!r} is odd"),
        lambda v: MissingStreamError("a.csv", "imu", f"only {v!r} samples"),
        lambda v: OutputError("out", f"{v!r} bytes free"),
    ],
    ids=["ParameterError", "InputError", "LogFormatError", "MissingStreamError", "OutputError"],
)
@pytest.mark.parametrize(
    ("value", "plain"),
    [(np.float64(-0.5), "-0.5"), (np.int64(7), "7"), (np.True_, "True"), (np.float32(2.5), "2.5")],
)
def test_no_numpy_repr_reaches_a_message(make: object, value: object, plain: str) -> None:
    text = str(make(value))  # type: ignore[operator]
    assert "np." not in text and plain in text


def test_a_library_message_becomes_one_line() -> None:
    """A multi-line reason (a parser's caret drawing) folded into one line."""
    reason = (
        "while parsing a flow sequence\n"
        '  in "<unicode string>", line 12, column 20:\n'
        "        message_count: [3305\n"
        "                       ^ (line: 12)\n"
        "expected ',' or ']', but got ':'\n"
    )
    err = LogFormatError(Path("bag"), reason)
    assert str(err) == (
        "bag: while parsing a flow sequence (line 12, column 20); expected ',' or ']', but got ':'"
    )
