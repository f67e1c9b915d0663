rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data: null
  duration:
    nanoseconds: 16723660306
  files:
  - duration:
      nanoseconds: 16723660306
    message_count: 29831
    path: unstable_480mpm_1mm.mcap
    starting_time:
      nanoseconds_since_epoch: 1797058750044930921
  message_count: 29831
  relative_file_paths:
  - unstable_480mpm_1mm.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1797058750044930921
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 14915
    topic_metadata:
      name: /nip/contact_force
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: geometry_msgs/msg/WrenchStamped
      type_description_hash: 
        RIHS01_8dc3deaf06b2ab281f9f9a742a8961c328ca7cec16e3fd6586d3a5c83fa78f77
  - message_count: 1
    topic_metadata:
      name: /nip/operating_point
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: transient_local
        history: keep_last
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: nip_twin_msgs/msg/OperatingPoint
      type_description_hash: 
        RIHS01_d8c7c6ad9665e0ad9f0075701ff0d2725576f104e6dfdaf1ed3a1b460df4f2e9
  - message_count: 14915
    topic_metadata:
      name: /nip/state
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: nip_twin_msgs/msg/NipState
      type_description_hash: 
        RIHS01_98952ec3cabf40f9ee065c9c78da2a184a6173e71bf55e5992878e37537108fa
  version: 9
