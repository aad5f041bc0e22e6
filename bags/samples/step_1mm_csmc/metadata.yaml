rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    ballscrew_ros.recorder_stats: '{"path": "/tmp/gen/bags/samples/step_1mm_csmc",
      "topics": {"/joint_states": {"topic": "/joint_states", "received": 2001, "distinct_stamps":
      2001, "duplicates": 0, "first_stamp_ns": 0, "last_stamp_ns": 2000000000, "period_ns":
      1000000, "expected": 2001, "missing": 0, "before_first": 0}, "/reference": {"topic":
      "/reference", "received": 41, "distinct_stamps": 2050, "duplicates": 0, "first_stamp_ns":
      0, "last_stamp_ns": 2049000000, "period_ns": 1000000, "expected": 2050, "missing":
      0, "before_first": 0}, "/torque_command": {"topic": "/torque_command", "received":
      2001, "distinct_stamps": 2001, "duplicates": 0, "first_stamp_ns": 0, "last_stamp_ns":
      2000000000, "period_ns": 1000000, "expected": 2001, "missing": 0, "before_first":
      0}, "/controller_state": {"topic": "/controller_state", "received": 2001, "distinct_stamps":
      2001, "duplicates": 0, "first_stamp_ns": 0, "last_stamp_ns": 2000000000, "period_ns":
      1000000, "expected": 2001, "missing": 0, "before_first": 0}, "/clock": {"topic":
      "/clock", "received": 201, "distinct_stamps": 201, "duplicates": 0, "first_stamp_ns":
      0, "last_stamp_ns": 2000000000, "period_ns": 10000000, "expected": 201, "missing":
      0, "before_first": 0}, "/run_description": {"topic": "/run_description", "received":
      3, "distinct_stamps": 0, "duplicates": 0, "first_stamp_ns": null, "last_stamp_ns":
      null, "period_ns": null, "expected": null, "missing": null, "before_first":
      null}, "/diagnostics": {"topic": "/diagnostics", "received": 6, "distinct_stamps":
      0, "duplicates": 0, "first_stamp_ns": null, "last_stamp_ns": null, "period_ns":
      null, "expected": null, "missing": null, "before_first": null}, "/controller/transition_event":
      {"topic": "/controller/transition_event", "received": 0, "distinct_stamps":
      0, "duplicates": 0, "first_stamp_ns": null, "last_stamp_ns": null, "period_ns":
      null, "expected": null, "missing": null, "before_first": null}, "/plant/transition_event":
      {"topic": "/plant/transition_event", "received": 0, "distinct_stamps": 0, "duplicates":
      0, "first_stamp_ns": null, "last_stamp_ns": null, "period_ns": null, "expected":
      null, "missing": null, "before_first": null}, "/reference/transition_event":
      {"topic": "/reference/transition_event", "received": 0, "distinct_stamps": 0,
      "duplicates": 0, "first_stamp_ns": null, "last_stamp_ns": null, "period_ns":
      null, "expected": null, "missing": null, "before_first": null}}, "messages":
      6254, "bytes": 693196, "wall_s": 4.65755463700043, "max_backlog": 348, "error":
      null, "discarded": 0, "missing": 0, "drops": 0}'
    ballscrew_ros.run_description: '[{"node": "reference", "reference": {"type": "step",
      "amplitude_mm": 1.0, "start_time": 0.0}, "realtime": {"scheduling": "SCHED_OTHER",
      "priority": 0, "cpus": [0, 1], "memory_locked": false}, "version": "0.1.0",
      "namespace": "/"}, {"node": "plant", "mode": "lockstep", "rate_hz": 1000.0,
      "preset": "true", "clock_rate_hz": 100.0, "realtime": {"scheduling": "SCHED_OTHER",
      "priority": 0, "cpus": [0, 1], "memory_locked": false}, "version": "0.1.0",
      "initial_state": {"theta0": 0.0, "omega0": 0.0, "z0": 0.0}, "namespace": "/"},
      {"node": "controller", "controller": "csmc", "config": {"lam": 150.0, "eta":
      20.0, "phi": 0.1, "reading": "consistent", "friction_estimate": "auto", "bound_velocity":
      "reference", "sampling_aware": false, "sampling_c": null, "fuzzy_s_scale": 4.0,
      "fuzzy_sc_scale": 4.0, "fuzzy_out_scale": 20.0, "fuzzy_input_mf": [[-1.0, -1.0,
      0.0], [-1.0, 0.0, 1.0], [0.0, 1.0, 1.0]], "fuzzy_output_mf": [[-1.0, -1.0, -0.5],
      [-1.0, -0.5, 0.0], [-0.5, 0.0, 0.5], [0.0, 0.5, 1.0], [0.5, 1.0, 1.0]], "nominal":
      "nominal", "bound": "bound", "inertia": 0.000370210163696, "max_torque": "inf",
      "dt": 0.001}, "z_hat0": 0.0, "switch_sample": -1, "realtime": {"scheduling":
      "SCHED_OTHER", "priority": 0, "cpus": [0, 1], "memory_locked": false}, "version":
      "0.1.0", "namespace": "/"}]'
  duration:
    nanoseconds: 2000000000
  files:
  - duration:
      nanoseconds: 2000000000
    message_count: 6254
    path: step_1mm_csmc.mcap
    starting_time:
      nanoseconds_since_epoch: 0
  message_count: 6254
  relative_file_paths:
  - step_1mm_csmc.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 0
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
  - message_count: 41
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
  - message_count: 2001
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
  - message_count: 201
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
  - message_count: 3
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
  - message_count: 6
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
  - message_count: 0
    topic_metadata:
      name: /controller/transition_event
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
      type: lifecycle_msgs/msg/TransitionEvent
      type_description_hash: 
        RIHS01_d5f8873a2f0146498f812d7885c7327ce27e463d36811d8792f35ee38c0d6c38
  - message_count: 0
    topic_metadata:
      name: /plant/transition_event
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
      type: lifecycle_msgs/msg/TransitionEvent
      type_description_hash: 
        RIHS01_d5f8873a2f0146498f812d7885c7327ce27e463d36811d8792f35ee38c0d6c38
  - message_count: 0
    topic_metadata:
      name: /reference/transition_event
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
      type: lifecycle_msgs/msg/TransitionEvent
      type_description_hash: 
        RIHS01_d5f8873a2f0146498f812d7885c7327ce27e463d36811d8792f35ee38c0d6c38
  version: 9
