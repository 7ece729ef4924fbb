rosbag2_bagfile_information:
  version: 5
  storage_identifier: sqlite3
  duration:
    nanoseconds: 19800000000
  starting_time:
    nanoseconds_since_epoch: 1700000000000000000
  message_count: 182
  topics_with_message_count:
    - topic_metadata:
        name: /dvl/twist
        type: geometry_msgs/msg/TwistWithCovarianceStamped
        serialization_format: cdr
        offered_qos_profiles: ''
      message_count: 80
    - topic_metadata:
        name: /odom
        type: nav_msgs/msg/Odometry
        serialization_format: cdr
        offered_qos_profiles: ''
      message_count: 100
    - topic_metadata:
        name: /tf_static
        type: tf2_msgs/msg/TFMessage
        serialization_format: cdr
        offered_qos_profiles: ''
      message_count: 2
  compression_format: ''
  compression_mode: ''
  relative_file_paths:
    - split_db3_0.db3
    - split_db3_1.db3
