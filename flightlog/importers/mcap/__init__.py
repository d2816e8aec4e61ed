"""MCAP files: ROS 2 CDR, ROS 1, protobuf (Foxglove schemas) and JSON channels.

- :mod:`.importer` -- the registered importer (``IMPORTER``);
- :mod:`.scan` -- a forward, recovering scan of the records (no summary needed);
- :mod:`.loss` -- what a damaged file lost.

ROS messages are decoded by :mod:`flightlog.importers.ros.decode`.
"""
