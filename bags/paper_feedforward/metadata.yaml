rosbag2_bagfile_information:
  version: 9
  storage_identifier: mcap
  duration:
    nanoseconds: 4000898941
  starting_time:
    nanoseconds_since_epoch: 1797276801317720289
  message_count: 8002
  topics_with_message_count:
  - topic_metadata:
      name: /legs/feedforward
      type: sensor_msgs/msg/JointState
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 1000
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
    message_count: 4001
  - topic_metadata:
      name: /legs/effort_command
      type: std_msgs/msg/Float64MultiArray
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 1000
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f
    message_count: 4001
  compression_format: ''
  compression_mode: ''
  relative_file_paths:
  - paper_feedforward_0.mcap
  files:
  - path: paper_feedforward_0.mcap
    starting_time:
      nanoseconds_since_epoch: 1797276801317720289
    duration:
      nanoseconds: 4000898941
    message_count: 8002
  custom_data:
    writer: stewart_dynamics.bags
  ros_distro: jazzy
