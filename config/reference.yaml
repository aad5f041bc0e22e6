# Parameters of the reference node (mm of table travel at the edge; θ_r in rad on the wire).
/**/reference:
  ros__parameters:
    type: step                # step | sine
    amplitude_mm: 1.0
    frequency_hz: 0.15915494309189535   # sine: 1/(2π) Hz is the chapter's "sin t"
    phase: 0.0
    start_time: 0.0
    rate_hz: 1000.0
    lookahead: 1              # setpoints sent ahead of the latest state
    qos: reliable
    use_sim_time: true        # the plant's /clock (the default of every node but the plant)
    thread_priority: 50       # SCHED_FIFO priority of every thread (1-99); 0 = normal. Needs CAP_SYS_NICE or rtprio
    lock_memory: false        # mlockall; cpu_affinity: [0, 1] pins the process (default: any CPU)
