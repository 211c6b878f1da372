rosbag2_bagfile_information:
  compression_format: zstd
  compression_mode: message
  custom_data: null
  duration:
    nanoseconds: 990000000
  files:
  - duration:
      nanoseconds: 990000000
    message_count: 100
    path: still_db3_message_zstd.db3
    starting_time:
      nanoseconds_since_epoch: 1700000000003000000
  message_count: 100
  relative_file_paths:
  - still_db3_message_zstd.db3
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1700000000003000000
  storage_identifier: sqlite3
  topics_with_message_count:
  - message_count: 100
    topic_metadata:
      name: /imu/data_raw
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/Imu
      type_description_hash: 
        RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b
  version: 9
