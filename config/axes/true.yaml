# Axis description of ballscrew_ros (doc/axis.md): the simulated plant, not the controller's model.
# SI units throughout (kg, m, rad, s, N·m); the unit of each key is in its comment.
# Table 1 mechanics with the Table 2 preset 'true': written from ballscrew_ros/physics/params.py
# (PRESETS) by `python -m ballscrew_ros.physics.axis_file`; test/test_axis_file.py checks this file.
# Copy it to describe your own axis; the chapter gives no torque limit, encoder or backlash.
mechanics:
  J_rot: 0.000212                  # kg·m²: screw + motor inertia J_rot (Table 1; J = J_rot + m·l_p², eqs 4-5)
  m: 62.4                          # kg: moving mass of the table m (Table 1)
  l_p: 0.0015923                   # m/rad: lead pitch l_p (Table 1): table travel x = l_p·θ
  torque_limit: null               # N·m: saturation of the applied torque; null = none (the plant node's max_torque)
friction:
  sigma0: 100000.0                 # N·m/rad: bristle stiffness σ₀ (eq 1)
  sigma1: 316.22776601683796       # N·m·s/rad: bristle damping σ₁ (eq 2)
  sigma2: 0.4                      # N·m·s/rad: viscous coefficient σ₂ (eq 2)
  Fc: 6.24                         # N·m: Coulomb torque F_C (eq 3)
  Fs: 9.36                         # N·m: static (break-away) torque F_S (eq 3), >= F_C
  vs: 0.001                        # rad/s: Stribeck velocity v_s (eq 3)
backlash: null  # optional: the deadband of §2.1 (backlash, asymmetry, stiffness, damping, table_viscous); null = rigid
encoder:
  counts_per_rev: 0.0              # 1/rev: encoder counts per screw revolution (q = 2π/counts rad); 0 = ideal
