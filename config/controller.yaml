# Parameters of the controller node with their defaults:
#   ros2 run ballscrew_ros controller --ros-args --params-file config/controller.yaml
# Written from the node's parameter table by python -m ballscrew_ros.nodes.params_yaml (controller --help
# says the same).
/**/controller:
  ros__parameters:
    # active law; switch at run time, bumpless; one of smc, csmc, fsmc
    controller: "smc"
    # λ of eqs (8), (14); unset = §6 value (150) (1/s); in (0, 1e+06]
    # lam: (unset)
    # η of eq (11): rad/s² (consistent) or N·m; unset = §6 value of the law; in [0, 1e+09]
    # eta: (unset)
    # boundary layer φ; unset = §6 value (0.1) (rad/s); in (0, 1e+06]
    # phi: (unset)
    # how the unit-gain law becomes torque; one of consistent, eta_torque, literal
    reading: "consistent"
    # f̂ of eq (10); auto: per law; one of auto, none, feedforward, observer
    friction_estimate: "auto"
    # velocity of F̃; one of reference, measured
    bound_velocity: "reference"
    # widen φ to c·T·K/Ĵ so the sampled loop is no relay
    sampling_aware: false
    # c of the sampling-aware layer; 0 = law default; in [0, 1000]
    sampling_c: 0.0
    # FSMC input scale of s (rad/s); in (0, 1e+06]
    fuzzy_s_scale: 4.0
    # FSMC input scale of s_c (rad/s); in (0, 1e+06]
    fuzzy_sc_scale: 4.0
    # FSMC output scale (N·m); in (0, 1e+06]
    fuzzy_out_scale: 20.0
    # Table 2 preset of f̂ (hat values); one of true, nominal, bound
    nominal: "nominal"
    # Table 2 preset of F̃ (tilde values); one of true, nominal, bound
    bound: "bound"
    # saturation in the law; 0 = none (N·m); in [0, 1e+09]
    max_torque: 0.0
    # what the law is fed back from: the screw's encoder (motor, semi-closed loop) or the table's scale (table:
    #   joint table of joint_states as x/l_p, full-closed); one of motor, table; start-up only
    feedback: "motor"
    # initial friction-estimate state ẑ (rad), e.g. the steady deflection on a moving reference; in [-1, 1]
    z_hat0: 0.0
    # a forward jump of the state stamps by more than this (s) resets the law, like a restart; a stall of this
    #   process for longer resynchronises it; in (0, 1e+06]
    max_gap: 0.1
    # joint_states queue depth; 1 = answer the newest state only (a backlog is skipped, never answered late); in
    #   [1, 1000]; start-up only
    state_depth: 1
    # subscribe to joint_states only when torque_command has this many subscribers; in [0, 1000]; start-up only
    wait_for_subscribers: 0
    # ... and controller_state has this many; in [0, 1000]; start-up only
    wait_for_diag_subscribers: 0
    # comma-separated nodes (/ns/name) that must subscribe to torque_command first; start-up only
    wait_for_nodes: ""
    # comma-separated nodes (/ns/name) that must subscribe to controller_state first; start-up only
    wait_for_diag_nodes: ""
    # axis description YAML (doc/axis.md; a path or a shipped axis's name): its lead l_p turns the table's reading
    #   (feedback:=table) into screw angle and the tracking error into µm; '' = Table 1's l_p; start-up only
    axis: ""
    # sample rate (Hz); every loop node must use the plant's; in [1, 100000]; start-up only
    rate_hz: 1000.0
    # reliability of the 1 kHz streams; one of reliable, best_effort; start-up only
    qos: "reliable"
    # SCHED_FIFO priority of the process's threads (1-99, as ros2_control's controller_manager); 0 = normal
    #   scheduling. Refused without CAP_SYS_NICE or an rtprio limit: then a warning and normal priority; in [0,
    #   99]; start-up only
    thread_priority: 50
    # CPUs the process may run on; empty = any; start-up only
    # cpu_affinity: (unset)
    # lock the process's memory (mlockall) against page faults; start-up only
    lock_memory: false
