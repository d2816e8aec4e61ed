"""ROS logs: ROS 1 ``.bag`` files and ROS 2 bag folders, and the ROS message layer that MCAP shares.

- :mod:`.bags` -- the two registered importers (``ROS1_IMPORTER``, ``ROS2_IMPORTER``), via rosbags;
- :mod:`.decode` -- ROS message types to canonical rows (used by the MCAP importer too);
- :mod:`.fixedblock` -- batched numpy decoding of fixed-layout messages;
- :mod:`.ros2_storage` -- what a ROS 2 bag's sqlite3 storage holds;
- :mod:`.bag1_salvage` and :mod:`.bag1_loss` -- a damaged ROS 1 bag read past its damage, and
  what it lost;
- :mod:`.tf` (the IMU's mounting from ``/tf_static``) and :mod:`.rosout` (``/rosout`` as events).
"""
