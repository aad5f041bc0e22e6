rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    ballscrew_ros.recorder_stats: '{"path": "/work/main/bags/samples/step_1mm_csmc",
      "topics": {"/joint_states": {"topic": "/joint_states", "received": 2001, "distinct_stamps":
      2001, "duplicates": 0, "first_stamp_ns": 0, "last_stamp_ns": 2000000000, "period_ns":
      1000000, "expected": 2001, "missing": 0}, "/reference": {"topic": "/reference",
      "received": 2002, "distinct_stamps": 2002, "duplicates": 0, "first_stamp_ns":
      0, "last_stamp_ns": 2001000000, "period_ns": 1000000, "expected": 2002, "missing":
      0}, "/torque_command": {"topic": "/torque_command", "received": 2001, "distinct_stamps":
      2001, "duplicates": 0, "first_stamp_ns": 0, "last_stamp_ns": 2000000000, "period_ns":
      1000000, "expected": 2001, "missing": 0}, "/controller_state": {"topic": "/controller_state",
      "received": 2000, "distinct_stamps": 2000, "duplicates": 0, "first_stamp_ns":
      1000000, "last_stamp_ns": 2000000000, "period_ns": 1000000, "expected": 2000,
      "missing": 0}, "/clock": {"topic": "/clock", "received": 2001, "distinct_stamps":
      2001, "duplicates": 0, "first_stamp_ns": 0, "last_stamp_ns": 2000000000, "period_ns":
      1000000, "expected": 2001, "missing": 0}, "/run_description": {"topic": "/run_description",
      "received": 2, "distinct_stamps": 0, "duplicates": 0, "first_stamp_ns": null,
      "last_stamp_ns": null, "period_ns": null, "expected": null, "missing": null},
      "/diagnostics": {"topic": "/diagnostics", "received": 8, "distinct_stamps":
      0, "duplicates": 0, "first_stamp_ns": null, "last_stamp_ns": null, "period_ns":
      null, "expected": null, "missing": null}}, "messages": 10015, "bytes": 788492,
      "wall_s": 8.34783088400036, "max_backlog": 16, "missing": 0}'
    ballscrew_ros.run_description: '[{"node": "reference", "reference": {"type": "step",
      "amplitude_mm": 1.0, "start_time": 0.0}, "version": "0.1.0", "namespace": "/"},
      {"node": "controller", "controller": "csmc", "config": {"lam": 150.0, "eta":
      20.0, "phi": 0.1, "reading": "consistent", "friction_estimate": "auto", "bound_velocity":
      "reference", "sampling_aware": false, "sampling_c": null, "fuzzy_s_scale": 4.0,
      "fuzzy_sc_scale": 4.0, "fuzzy_out_scale": 20.0, "fuzzy_input_mf": [[-1.0, -1.0,
      0.0], [-1.0, 0.0, 1.0], [0.0, 1.0, 1.0]], "fuzzy_output_mf": [[-1.0, -1.0, -0.5],
      [-1.0, -0.5, 0.0], [-0.5, 0.0, 0.5], [0.0, 0.5, 1.0], [0.5, 1.0, 1.0]], "nominal":
      "nominal", "bound": "bound", "inertia": 0.000370210163696, "max_torque": "inf",
      "dt": 0.001}, "z_hat0": 0.0, "switch_sample": -1, "version": "0.1.0", "namespace":
      "/"}]'
  duration:
    nanoseconds: 3765878229
  files:
  - duration:
      nanoseconds: 3765878229
    message_count: 10015
    path: step_1mm_csmc.mcap
    starting_time:
      nanoseconds_since_epoch: 1797160825242994698
  message_count: 10015
  relative_file_paths:
  - step_1mm_csmc.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1797160825242994698
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 2001
    topic_metadata:
      name: /joint_states
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 1000
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: sensor_msgs/msg/JointState
      type_description_hash: 
        RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
  - message_count: 2002
    topic_metadata:
      name: /reference
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 1000
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: trajectory_msgs/msg/JointTrajectory
      type_description_hash: 
        RIHS01_179b33eba59d676f6d967ac71fe35e7ca2f64b2f3928f4a018cec115e213796e
  - message_count: 2001
    topic_metadata:
      name: /torque_command
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 1000
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: sensor_msgs/msg/JointState
      type_description_hash: 
        RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
  - message_count: 2000
    topic_metadata:
      name: /controller_state
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 1000
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: sensor_msgs/msg/JointState
      type_description_hash: 
        RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
  - message_count: 2001
    topic_metadata:
      name: /clock
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 1000
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: rosgraph_msgs/msg/Clock
      type_description_hash: 
        RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564
  - message_count: 2
    topic_metadata:
      name: /run_description
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 1
        durability: transient_local
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: std_msgs/msg/String
      type_description_hash: 
        RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18
  - message_count: 8
    topic_metadata:
      name: /diagnostics
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 100
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: diagnostic_msgs/msg/DiagnosticArray
      type_description_hash: 
        RIHS01_5a8a36efb05fb25070fa0fb3810290c0e6cd4862b54a8fb975a1ee8dc55a333e
  version: 9
