# Parameters of the controller node. lam / eta / phi left out = the §6 value of the active law
# (SMC λ=150 η=120 φ=0.1; CSMC λ=150 η=20 φ=0.1; FSMC λ=150). Change `controller` at run time to swap, bumpless.
/**/controller:
  ros__parameters:
    controller: smc           # smc | csmc | fsmc
    reading: consistent       # consistent | eta_torque | literal (how the unit-gain law becomes torque)
    friction_estimate: auto   # auto (feedforward; none for SMC below 2 kHz) | none | feedforward | observer
    bound_velocity: reference # reference | measured (the velocity of F̃)
    sampling_aware: false     # widen φ to c·T·K/Ĵ so the 1 kHz loop is not a relay
    sampling_c: 0.0           # 0 = the law's default c
    fuzzy_s_scale: 4.0        # FSMC scaling of s, s_c (rad/s) and of the output (N·m)
    fuzzy_sc_scale: 4.0
    fuzzy_out_scale: 20.0
    nominal: nominal          # Table 2 preset of f̂
    bound: bound              # Table 2 preset of F̃
    max_torque: 0.0           # N·m saturation inside the law; 0 = none
    rate_hz: 1000.0
    qos: reliable
    z_hat0: 0.0               # initial friction-estimate state ẑ (rad); steady z of θ̇_r(0) to start on a sine
    state_depth: 1            # joint_states queue: 1 = answer the newest state, skip a backlog (never answer late)
    max_gap: 0.1              # s: a state-stamp jump forward beyond this (or any jump back) resets the law
    use_sim_time: true        # the plant's /clock (the default of every node but the plant)
    thread_priority: 50       # SCHED_FIFO priority of every thread (1-99); 0 = normal. Needs CAP_SYS_NICE or rtprio
    lock_memory: false        # mlockall; cpu_affinity: [0, 1] pins the process (default: any CPU)
