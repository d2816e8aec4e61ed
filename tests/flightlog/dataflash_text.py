"""Test helper: write a binary DataFlash log as ArduPilot's text ``.log`` format.

The text format (what Mission Planner's "convert .bin to .log" writes and
pymavlink's ``DFReader_text`` reads) is one line per record, ``NAME, v1, v2, ...``
with ", " between fields; FMT lines read ``FMT, type, length, name, format,
columns``, and values are already scaled (``c`` fields as degrees, not
centidegrees).  The values come from pymavlink's own ``DFReader_binary`` (the
reference), and floats are written in their shortest round-trip form, so a
reader of the text gives back the binary's values bit for bit.  Used by the
tests to produce text logs in ``tmp_path`` from real ``.bin`` files (which may
not be committed).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any


def _text(v: Any) -> str:
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, bytes):
        v = v.decode("utf-8", errors="replace")
    return str(v).replace("\r", " ").replace("\n", " ")


def bin_to_text(src: Path, dst: Path) -> dict[str, int]:
    """Write ``src`` (binary) as a text log at ``dst``; return the records written per type.

    Left out: types with array (``a``) fields and ``FILE`` records (binary file
    content), which the text format has no form for.  Line breaks inside text
    fields become spaces.
    """
    from pymavlink import DFReader

    reader = DFReader.DFReader_binary(str(src))
    written: dict[str, int] = {}
    lines: list[str] = []
    while True:
        m = reader.recv_msg()
        if m is None:
            break
        fmt = m.fmt
        name = m.get_type()
        if "a" in fmt.format or name == "FILE":
            continue
        if name == "FMT":
            vals = [m.Type, m.Length, m.Name, m.Format, m.Columns]
        else:
            vals = [getattr(m, c) for c in fmt.columns]
        lines.append(", ".join([name, *(_text(v) for v in vals)]))
        written[name] = written.get(name, 0) + 1
    reader.close()
    dst.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return written
