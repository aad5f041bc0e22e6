# Parameters of the plant node (ros2 run ballscrew_ros plant --ros-args --params-file config/plant.yaml).
# Names are matched with a wildcard so a namespace (x/, y/) still picks them up.
/**/plant:
  ros__parameters:
    mode: realtime            # realtime (1 kHz wall clock) | lockstep (steps when answered, publishes /clock)
    rate_hz: 1000.0
    preset: "true"            # Table 2 friction of the simulated axis: true | nominal | bound
    axis: ""                  # axis description YAML (doc/axis.md) instead of preset; "" = preset
    theta0: 0.0               # initial state θ (rad), ω (rad/s), z (rad)
    omega0: 0.0
    z0: 0.0
    command_timeout: 0.005    # s without a valid command -> zero torque (realtime watchdog)
    max_torque: 100.0         # N·m, saturation of the applied torque
    encoder_resolution: 0.0   # rad per count; 0 = ideal
    duration: 0.0             # simulated s; 0 = run until stopped
    hold: arrival             # realtime: apply a command when it arrives | from the next tick
    scheduler: thread         # realtime ticks from a sleeping thread | an EventsExecutor timer
    qos: reliable             # reliable | best_effort for the 1 kHz streams
    resend_period: 0.5        # s: republish an unanswered state (lockstep; realtime state 0)
    wait_for_answer: true     # realtime: start the 1 kHz schedule when state 0 is answered (loop closed)
    timing_log: ""            # realtime: .npz of command arrivals + watchdog periods for an exact replay
    clock_rate_hz: 100.0      # /clock rate in simulated time (must divide rate_hz); 0 = none (a second axis)
    thread_priority: 50       # SCHED_FIFO priority of every thread (1-99); 0 = normal. Needs CAP_SYS_NICE or rtprio
    lock_memory: false        # mlockall; cpu_affinity: [0, 1] pins the process (default: any CPU)
