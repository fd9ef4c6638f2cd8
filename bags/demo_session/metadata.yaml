rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data: null
  duration:
    nanoseconds: 69262500001
  files:
  - duration:
      nanoseconds: 69262500001
    message_count: 90858
    path: demo_session.mcap
    starting_time:
      nanoseconds_since_epoch: 1767225600000000000
  message_count: 90858
  relative_file_paths:
  - demo_session.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1767225600000000000
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 66
    topic_metadata:
      name: /sts/trial_events
      offered_qos_profiles: []
      serialization_format: cdr
      type: sts_monitor_msgs/msg/TrialEvent
      type_description_hash: 
        RIHS01_77be4ca510e97e02f75c1e5f51d221d8e86e0f3cae937b2070199de1eed514bc
  - message_count: 22698
    topic_metadata:
      name: /sts/markers
      offered_qos_profiles: []
      serialization_format: cdr
      type: sts_monitor_msgs/msg/MarkerSet
      type_description_hash: 
        RIHS01_ac6dd1db85077ef81d775eaa44d2672af8a35152b2a28da6ce27e19b07bae79c
  - message_count: 22698
    topic_metadata:
      name: /sts/com
      offered_qos_profiles: []
      serialization_format: cdr
      type: sts_monitor_msgs/msg/ComState
      type_description_hash: 
        RIHS01_3208fe622487b27fbedf6504dfa2d950a7e0913aeb10f4aaf523e5dee477d133
  - message_count: 22698
    topic_metadata:
      name: /sts/cable_force
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/WrenchStamped
      type_description_hash: 
        RIHS01_8dc3deaf06b2ab281f9f9a742a8961c328ca7cec16e3fd6586d3a5c83fa78f77
  - message_count: 22698
    topic_metadata:
      name: /sts/seat_force
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/WrenchStamped
      type_description_hash: 
        RIHS01_8dc3deaf06b2ab281f9f9a742a8961c328ca7cec16e3fd6586d3a5c83fa78f77
  version: 9
