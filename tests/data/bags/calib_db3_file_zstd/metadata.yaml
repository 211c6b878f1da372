rosbag2_bagfile_information:
  compression_format: zstd
  compression_mode: file
  custom_data: null
  duration:
    nanoseconds: 58160000000
  files:
  - duration:
      nanoseconds: 58160000000
    message_count: 1455
    path: calib_db3_file_zstd.db3.zstd
    starting_time:
      nanoseconds_since_epoch: 1700000000003000000
  message_count: 1455
  relative_file_paths:
  - calib_db3_file_zstd.db3.zstd
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1700000000003000000
  storage_identifier: sqlite3
  topics_with_message_count:
  - message_count: 1455
    topic_metadata:
      name: /imu/data_raw
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/Imu
      type_description_hash: 
        RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b
  version: 9
