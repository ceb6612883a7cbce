# Decentralized PD (seed §3): tau = -K_d qd - K_p (q - q_d) with K_p = B_max w_n^2,
# K_d = 2 B_max zeta w_n, w_n = 2 pi natural_frequency_hz.
pd_controller_node:
  ros__parameters:
    model: default               # preset (default | seed) or path to a YAML model file
    natural_frequency_hz: 50.0   # Hz, one value or [yaw, pitch, insertion]
    damping_ratio: 1.0           # one value or a list of 3
    control_period_s: 0.001      # s; only used for the stability report
    mode: lockstep               # lockstep | realtime
    min_phase_margin_deg: 30.0   # warn below this at start-up
    diagnostics_period_s: 1.0    # s of simulation time
    # b_max: [0.97, 0.97, 3.0]   # override B_max (kg m^2, kg m^2, kg); unset: computed
    # q3_nominal_m: 0.5          # insertion for B_max when unbounded; unset: the model's
