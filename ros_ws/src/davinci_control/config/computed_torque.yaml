# Computed torque (seed §4, eq. 42): tau = n^ + B^ (qdd_d - K_d e_dot - K_p e) with
# K_p = w_n^2, K_d = 2 zeta w_n, w_n = 2 pi natural_frequency_hz.
computed_torque_node:
  ros__parameters:
    model: default               # preset (default | seed) or path to a YAML model file
    mass_scale: 1.0              # estimate = model with masses and inertias times this
    natural_frequency_hz: 50.0   # Hz, one value or [yaw, pitch, insertion]
    damping_ratio: 1.0           # one value or a list of 3
    control_period_s: 0.001      # s; only used for the stability report
    mode: lockstep               # lockstep | realtime
    min_phase_margin_deg: 30.0   # warn below this at start-up
    diagnostics_period_s: 1.0    # s of simulation time
