# Parameters of the plant node with their defaults:
#   ros2 run ballscrew_ros plant --ros-args --params-file config/plant.yaml
# Written from the node's parameter table by python -m ballscrew_ros.nodes.params_yaml (plant --help
# says the same).
/**/plant:
  ros__parameters:
    # realtime: wall-clock 1 kHz loop; lockstep: step only when answered; one of realtime, lockstep; start-up only
    mode: "realtime"
    # Table 2 friction preset of the simulated axis; one of true, nominal, bound; start-up only
    preset: "true"
    # axis description YAML (doc/axis.md; a path, or a shipped axis: true, nominal, bound): its mechanics,
    #   friction, backlash and encoder replace preset and the coupling and encoder parameters (then left out), its
    #   torque limit sets max_torque; empty = preset and those parameters; start-up only
    axis: ""
    # initial screw angle θ (rad); set while not active; applies at the next ~/reset
    theta0: 0.0
    # initial speed ω (rad/s); set while not active; applies at the next ~/reset
    omega0: 0.0
    # initial bristle deflection z (rad); set while not active; applies at the next ~/reset
    z0: 0.0
    # realtime watchdog: zero torque if no valid command for this long (s); in (0, 10]
    command_timeout: 0.005
    # saturation of the applied torque (N·m); in (0, 1e+06]
    max_torque: 100.0
    # a torque disturbance inside the plant: white noise of this RMS (N·m), a new draw each sample period, added to
    #   the applied torque but not to the effort published (an unmeasured disturbance); 0 = none; in [0, 1000];
    #   start-up only
    torque_noise: 0.0
    # seed of torque_noise's draws; in [0, 2.14748e+09]; start-up only
    noise_seed: 0
    # encoder quantum of θ (rad; the table's scale: l_p times it); 0 = ideal; in [0, 1]; start-up only
    encoder_resolution: 0.0
    # deadband between nut and table, total width (m of travel); > 0 makes the axis two masses (joint_states: screw
    #   and table), 0 = the rigid axis of eq (5); in [0, 0.001]; start-up only
    backlash: 0.0
    # split of the deadband: b± = backlash·(1 ± a)/2; in (-1, 1); start-up only
    backlash_asymmetry: 0.0
    # axial stiffness k_a of screw, nut and bearings (N/m); in (0, 1e+12]; start-up only
    axial_stiffness: 100000000.0
    # damping c_a across the contact (N·s/m); in [0, 1e+09]; start-up only
    contact_damping: 157987.341265052
    # viscous friction c_t of the table's guides (N·s/m); in [0, 1e+09]; start-up only
    table_viscous: 0.0
    # stop after this much simulated time (s); 0 = run until stopped; in [0, 1e+06]; set while not active; applies
    #   at the next ~/reset
    duration: 0.0
    # after duration: exit the process, or deactivate (paused at the end; ~/reset, then activate, starts the next
    #   run: a session's plant); one of exit, deactivate; start-up only
    on_finish: "exit"
    # start only when joint_states has this many subscribers (controller, reference, ...); in [0, 1000]; start-up
    #   only
    wait_for_subscribers: 2
    # comma-separated nodes (/ns/name) that must subscribe to joint_states first; start-up only
    wait_for_nodes: ""
    # realtime: apply a command when it arrives, or from the next tick; one of arrival, tick
    hold: "arrival"
    # realtime: tick from a dedicated sleeping thread or from an executor timer (EventsExecutor); one of thread,
    #   executor; start-up only
    scheduler: "thread"
    # lockstep (and realtime state 0): republish the pending state after this long without an answer (s); in (0,
    #   60]
    resend_period: 0.5
    # realtime: write every command arrival (period, offset ns, sample answered) and watchdog period to this .npz
    #   at the end, for an exact offline replay; empty = off; start-up only
    timing_log: ""
    # realtime: start the wall-clock schedule when state 0 is answered (the loop is closed); start-up only
    wait_for_answer: true
    # rate of /clock in simulated time (Hz; must divide rate_hz); 0 = no /clock (a second axis of a graph); in [0,
    #   100000]; start-up only
    clock_rate_hz: 100.0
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
