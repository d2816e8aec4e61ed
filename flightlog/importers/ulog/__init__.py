"""PX4 ULog files, read with pyulog; NED/FRD turned into ENU/FLU at the boundary.

- :mod:`.importer` -- the registered importer (``IMPORTER``);
- :mod:`.file` -- what a ULog says beyond its streams: topics, logged messages, the clock.
"""
