"""A CSV pair read through a column map: the map names the second file (issue 12's inputs)."""

from __future__ import annotations

from pathlib import Path

MAP = """\
[time]
column = "time"
unit = "s"

[imu]
acc = { columns = ["ax", "ay", "az"], unit = "m/s^2" }
gyro = { columns = ["wx", "wy", "wz"], unit = "rad/s" }

[altitude]
file = "SECOND"
z = { column = "h", unit = "m" }
"""


def write_mapped_pair(folder: Path, second: str = "{log_dir}/height.csv", rows: int = 300) -> Path:
    """``imu.csv`` (at rest, 100 Hz), ``height.csv`` (10 Hz) and ``map.toml`` naming ``second``."""
    lines = ["time,ax,ay,az,wx,wy,wz"] + [f"{k / 100},0,0,9.81,0,0,0" for k in range(rows)]
    (folder / "imu.csv").write_text("\n".join(lines) + "\n")
    (folder / "height.csv").write_text("time,h\n" + "".join(f"{k / 10},1.0\n" for k in range(30)))
    (folder / "map.toml").write_text(MAP.replace("SECOND", second))
    return folder / "map.toml"
