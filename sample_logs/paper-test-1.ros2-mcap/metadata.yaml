rosbag2_bagfile_information:
  compression_format: zstd
  compression_mode: message
  custom_data:
    flightlog.roles: '{"imu": "/imu", "attitude": "/attitude", "altitude": "/altitude",
      "pilot": "/pilot", "truth": "/truth"}'
  duration:
    nanoseconds: 8500000000
  files:
  - duration:
      nanoseconds: 8500000000
    message_count: 7017
    path: paper-test-1.ros2-mcap.mcap
    starting_time:
      nanoseconds_since_epoch: 0
  message_count: 7017
  relative_file_paths:
  - paper-test-1.ros2-mcap.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 0
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 1701
    topic_metadata:
      name: /imu
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/Imu
      type_description_hash: 
        RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b
  - message_count: 1701
    topic_metadata:
      name: /attitude
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/QuaternionStamped
      type_description_hash: 
        RIHS01_381add86c6c3160644d228ca342182c7fd6c7fab11c7a85ad817a9cc22dbac6e
  - message_count: 1701
    topic_metadata:
      name: /altitude
      offered_qos_profiles: []
      serialization_format: cdr
      type: nav_msgs/msg/Odometry
      type_description_hash: 
        RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0
  - message_count: 1701
    topic_metadata:
      name: /pilot
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/PoseStamped
      type_description_hash: 
        RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8
  - message_count: 213
    topic_metadata:
      name: /truth
      offered_qos_profiles: []
      serialization_format: cdr
      type: std_msgs/msg/Float64MultiArray
      type_description_hash: 
        RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f
  version: 9
