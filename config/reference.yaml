# Parameters of the reference node with their defaults:
#   ros2 run ballscrew_ros reference --ros-args --params-file config/reference.yaml
# Written from the node's parameter table by python -m ballscrew_ros.nodes.params_yaml (reference --help
# says the same).
/**/reference:
  ros__parameters:
    # reference shape; one of step, sine, trapezoid
    type: "step"
    # amplitude in mm of table travel, within the axis' travel; in [-100, 100]
    amplitude_mm: 1.0
    # sine frequency (Hz); in (0, 1000]
    frequency_hz: 0.15915494309189535
    # sine phase (rad); in [-1000, 1000]
    phase: 0.0
    # time the step / sine / trapezoid starts (s); in [0, 1e+06]
    start_time: 0.0
    # trapezoid: the plateau speeds in turn (mm/s of table travel, signed; 0 = a dwell); list of >= 1 numbers, each
    #   in [-1000, 1000]
    plateau_speeds_mm_s: [1.0, -1.0]
    # trapezoid: how long each plateau is held (s): one value for all, or one per plateau; list of >= 1 numbers,
    #   each in [0, 1e+06]
    plateau_durations: [1.0]
    # trapezoid: shortest S-curve (cosine) speed change between plateaus (s); in [0, 1000]
    ramp_time: 0.05
    # trapezoid: peak acceleration of a speed change (m/s² of travel; a larger change takes longer than ramp_time);
    #   0 = no limit; in [0, 10000]
    max_acceleration: 0.0
    # a JSON object added to the run description as 'experiment' (what this run is, e.g. a part of `experiment
    #   friction`); empty = none; start-up only
    experiment: ""
    # what the stream follows: the plant's /clock ticks, or every joint_states (a plant with clock_rate_hz:=0 has
    #   no /clock); one of clock, joint_states; start-up only
    follow: "clock"
    # samples sent ahead of the latest tick or state (more than a clock period); in [0, 1000]; start-up only
    lookahead: 100
    # setpoints per reference message (a JointTrajectory of that many points, one per sample); in [1, 1000]; start-
    #   up only
    chunk: 50
    # subscribe to joint_states only when reference has this many subscribers; in [0, 1000]; start-up only
    wait_for_subscribers: 0
    # comma-separated nodes (/ns/name) that must subscribe to reference first; start-up only
    wait_for_nodes: ""
    # axis description YAML (doc/axis.md; a path or a shipped axis's name): its lead l_p turns the mm of travel
    #   into screw angle; '' = Table 1's l_p; start-up only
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
