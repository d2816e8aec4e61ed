rosbag2_bagfile_information:
  compression_format: zstd
  compression_mode: message
  custom_data:
    flightlog.provenance: '{"params":{"airframe":{"acc_range":39.24,"altimeter_cone":0.5235987755982988,"altimeter_range":[0.2,6.0],"altimeter_rate":25.0,"c_tau":0.030106858846918487,"drag":[0.1,0.1,0.15],"esc_startup":1.0,"f_max":2.0,"gyro_range":34.90658503988659,"imu_rate":200.0,"inertia":[0.0022376,0.0029852,0.0048037],"k_f":8.048e-06,"mass":0.429,"motor_spin":[-1.0,-1.0,1.0,1.0],"motor_xy":[[-0.1785,0.1785],[0.1785,-0.1785],[-0.1785,-0.1785],[0.1785,0.1785]],"name":"ardrone2","tau_motor":0.015},"gains":{"K_d1":[0.065,0.065,0.065],"K_d2":[0.0325,0.0325,0.0325],"K_p":[3.5,3.5,2.0],"alpha_Omega":0.7853981633974483,"alpha_a":4.905,"alpha_mu":19.62,"alpha_theta":0.7853981633974483,"beta_Omega":10.0,"beta_R":10.0,"beta_a":10.0,"beta_mu":10.0,"beta_theta":10.0,"k_dz":0.25,"k_pz":0.6,"zeta_mu":10.0},"recovery":{"F_max_fraction":1.0,"F_min_weight":0.6,"cos_min":0.0,"t_land":0.5,"v_land":0.3,"v_zr":0.3,"z_land":0.1,"z_min":1.0},"scaling":{"name":"fl-air","thrust":8.0,"torque":[1.428,1.428,0.2408548707753479]},"variant":"paper-errata-gated"},"params_digest":"3b87f22d4405","plant_airframe":"ardrone2","scenario":"paper-test-1","seed":0,"variant":"paper-errata-gated"}'
    flightlog.roles: '{"imu": "/imu", "attitude": "/attitude", "altitude": "/altitude",
      "pilot": "/pilot", "truth": "/truth"}'
  duration:
    nanoseconds: 18000000000
  files:
  - duration:
      nanoseconds: 18000000000
    message_count: 14855
    path: paper-test-1.ros2-mcap.mcap
    starting_time:
      nanoseconds_since_epoch: 0
  message_count: 14855
  relative_file_paths:
  - paper-test-1.ros2-mcap.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 0
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 3601
    topic_metadata:
      name: /imu
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/Imu
      type_description_hash: 
        RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b
  - message_count: 3601
    topic_metadata:
      name: /attitude
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/QuaternionStamped
      type_description_hash: 
        RIHS01_381add86c6c3160644d228ca342182c7fd6c7fab11c7a85ad817a9cc22dbac6e
  - message_count: 3601
    topic_metadata:
      name: /altitude
      offered_qos_profiles: []
      serialization_format: cdr
      type: nav_msgs/msg/Odometry
      type_description_hash: 
        RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0
  - message_count: 3601
    topic_metadata:
      name: /pilot
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/PoseStamped
      type_description_hash: 
        RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8
  - message_count: 451
    topic_metadata:
      name: /truth
      offered_qos_profiles: []
      serialization_format: cdr
      type: std_msgs/msg/Float64MultiArray
      type_description_hash: 
        RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f
  version: 9
