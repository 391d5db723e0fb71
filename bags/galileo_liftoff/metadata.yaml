rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    gmss_ros.event_info: '{"block_size": 100, "description": "liftoff-like forcing
      at the LV base (node 200), LV modal forces of galileo_lv", "event": "galileo_liftoff",
      "event_file": "config/galileo_event.yaml", "format": "gmss_ros.event_info/1",
      "launch_vehicle": "config/galileo_lv.yaml", "log_time_offset_ns": 0, "model_set":
      "config/galileo.yaml", "n_samples": 20001, "sample_rate_hz": 5000.0, "source":
      "gmss_ros Galileo example (tools/make_galileo.py), deterministic", "spacecraft":
      "config/galileo_sc.yaml", "t_end_s": 4.0, "t_start_s": 0.0, "topics": {"/lv/force":
      {"channels": ["n200_d1", "n200_d2", "n200_d3"], "quantity": "physical force
      F_J", "units": "N"}, "/lv/modal_force": {"channels": ["R1", "R2", "R3", "R4",
      "R5", "R6", "N1", "N2", "N3", "N4", "N5", "N6", "N7", "N8", "N9", "N10", "N11",
      "N12", "N13", "N14", "N15", "N16", "N17", "N18", "N19", "N20", "N21", "N22",
      "N23", "N24", "N25", "N26", "N27", "N28", "N29", "N30", "N31", "N32", "N33",
      "N34", "N35", "N36", "N37", "N38", "N39", "N40", "N41", "N42", "N43", "N44",
      "N45", "N46", "N47", "N48", "N49", "N50", "N51", "N52", "N53", "N54", "N55",
      "N56", "N57"], "quantity": "LV modal force F_l = Phi_lJ F_J", "units": "N"}}}'
  duration:
    nanoseconds: 4000000000
  files:
  - duration:
      nanoseconds: 4000000000
    message_count: 403
    path: galileo_liftoff.mcap
    starting_time:
      nanoseconds_since_epoch: 0
  message_count: 403
  relative_file_paths:
  - galileo_liftoff.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 0
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 1
    topic_metadata:
      name: /lv/event_info
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 1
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
      type: std_msgs/msg/String
      type_description_hash: 
        RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18
  - message_count: 201
    topic_metadata:
      name: /lv/modal_force
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: volatile
        history: keep_all
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: std_msgs/msg/Float64MultiArray
      type_description_hash: 
        RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f
  - message_count: 201
    topic_metadata:
      name: /lv/force
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: volatile
        history: keep_all
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: std_msgs/msg/Float64MultiArray
      type_description_hash: 
        RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f
  version: 9
